"""A shared object repository in the spirit of LTPDA's: submit, retrieve, search.

Objects are stored as ltpda_py netCDF files (with their whole history) under the repository
folder; an SQL database (SQLite by default, PostgreSQL for a team, through one SQLAlchemy
layer) indexes them: metadata, history nodes and their parameters. Entries are keyed by a
content hash of the object (type, name, units, metadata, history id, output selector and the
SHA-256 of every data array), so submitting the same object twice gives the same entry.

>>> import tempfile, ltpda_py as lp
>>> repo = lp.repo.Repository(tempfile.mkdtemp())
>>> ts = lp.noise.white(fs=1.0, nsecs=16, sigma=1.0, seed=3, name="n")
>>> e = repo.submit(ts, experiment="demo", keywords=["noise"])
>>> repo.submit(ts).id == e.id                       # idempotent
True
>>> [x.name for x in repo.search(op="noise.white", params={"seed": 3})]
['n']
"""

from __future__ import annotations

import datetime as dt
import hashlib
import json
import os
import tempfile
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sqlalchemy import create_engine, event, func, insert, select
from sqlalchemy.engine import Engine
from sqlalchemy.exc import DBAPIError, IntegrityError

from ..core.collection import Collection
from ..core.errors import LtpdaError, TamperError
from ..core.units import unit_str
from ..io.netcdf import load, save
from . import schema

__all__ = ["Entry", "Repository", "RepositoryError", "content_hash"]


class RepositoryError(LtpdaError):
    """A repository request that cannot be served (missing entry, damaged file, bad query)."""


@dataclass(frozen=True)
class Entry:
    """One stored object: its index row (the object itself comes from :meth:`Repository.get`)."""

    id: int
    content_hash: str
    name: str
    type: str
    units: str
    history_id: str
    selector: str
    experiment: str
    keywords: tuple[str, ...]
    author: str
    description: str
    submitted: dt.datetime
    path: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe form (``ltpda repo search --json``)."""
        d = dict(self.__dict__)
        d["keywords"] = list(self.keywords)
        d["submitted"] = self.submitted.isoformat()
        return d


def _array_hash(arr: Any) -> str:
    import numpy as np

    a = np.ascontiguousarray(arr)
    return hashlib.sha256(f"{a.dtype.str}{a.shape}".encode() + a.tobytes()).hexdigest()


def content_hash(obj: Any) -> str:
    """SHA-256 of everything that defines an object: type, name, units, metadata, history, data."""
    h = hashlib.sha256()
    parts: dict[str, Any] = {"type": type(obj).__name__, "name": obj.name, "description": obj.description}
    if isinstance(obj, Collection):
        parts["members"] = [[k, content_hash(m)] for k, m in obj.items()]
    else:
        units = getattr(obj, "units", None)
        parts["units"] = unit_str(units) if hasattr(units, "to_string") else str(units)
        parts["meta"] = json.loads(json.dumps(obj._meta(), default=str))
        parts["data"] = {k: _array_hash(v) for k, v in sorted(obj._data_arrays().items())}
    hist = obj.history
    parts["history"] = [hist.node.id, repr(hist.selector)] if hist is not None else None
    h.update(json.dumps(parts, sort_keys=True).encode())
    return h.hexdigest()


def _file_sha(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _flat_params(params: Mapping[str, Any]) -> list[tuple[str, float | None, str | None]]:
    """Scalar parameters of a node as (key, number, text); nested dicts as dotted keys."""
    out: list[tuple[str, float | None, str | None]] = []

    def walk(prefix: str, value: Any) -> None:
        if isinstance(value, bool):
            out.append((prefix, float(value), str(value).lower()))
        elif isinstance(value, int | float):
            out.append((prefix, float(value), None))
        elif isinstance(value, str):
            out.append((prefix, None, value))
        elif isinstance(value, dict) and not any(k.startswith("$") for k in value):
            for k, v in value.items():
                walk(f"{prefix}.{k}", v)
        elif isinstance(value, dict) and set(value) == {"$unit"}:
            out.append((prefix, None, str(value["$unit"])))

    for key, value in params.items():
        walk(key, value)
    return out


class Repository:
    """An object repository: a folder of netCDF files indexed by an SQL database.

    Parameters
    ----------
    root : str or Path
        Folder for the stored files (created if missing); shared by everyone using the
        repository.
    url : str, optional
        SQLAlchemy database URL. Default: SQLite in ``root/repository.sqlite``. A team
        server: ``postgresql+psycopg://user@host/dbname``.
    """

    def __init__(self, root: str | os.PathLike[str], url: str | None = None) -> None:
        self.root = Path(root)
        (self.root / "objects").mkdir(parents=True, exist_ok=True)
        self.url = url or f"sqlite:///{(self.root / 'repository.sqlite').resolve()}"
        self.engine = _engine(self.url)
        for attempt in range(3):  # several processes opening a new (or older) repository at once
            try:
                schema.metadata.create_all(self.engine)
                break
            except DBAPIError:  # another process created a table between the check and the CREATE
                if attempt == 2:
                    raise
        self._index_old_keywords()

    def _index_old_keywords(self) -> None:
        """Fill the keyword index for entries of a repository made before it existed."""
        o, k = schema.objects, schema.object_keywords
        with self.engine.begin() as conn:
            if conn.execute(select(k.c.object_id).limit(1)).first() is not None:
                return
            rows = conn.execute(select(o.c.id, o.c.keywords).where(o.c.keywords != "")).all()
            links = [{"object_id": r.id, "keyword": w} for r in rows for w in r.keywords.split(",") if w]
            if links:
                conn.execute(_insert_ignore(self.engine, k), links)

    def close(self) -> None:
        """Close the database connections (the repository can be opened again)."""
        self.engine.dispose()

    def __enter__(self) -> Repository:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"<Repository {self.root} ({self.engine.dialect.name}, {len(self)} objects)>"

    def __len__(self) -> int:
        with self.engine.connect() as conn:
            return int(conn.execute(select(func.count()).select_from(schema.objects)).scalar_one())

    # --- submit -----------------------------------------------------------------------
    def submit(self, obj: Any, *, experiment: str = "", keywords: Iterable[str] = (), author: str = "",
               description: str = "") -> Entry:
        """Store one analysis object with its history and metadata; returns its entry.

        Submitting an object whose content hash is already stored returns the existing entry
        (idempotent, also under concurrent submitters).
        """
        return self.submit_many([obj], experiment=experiment, keywords=keywords, author=author,
                                description=description)[0]

    def submit_many(self, objs: Sequence[Any], *, experiment: str = "", keywords: Iterable[str] = (),
                    author: str = "", description: str = "") -> list[Entry]:
        """Store several objects with the same metadata in one database transaction.

        Each object still gets its own file and entry (as with :meth:`submit`, which this
        generalises); their history nodes are indexed once for the whole batch. Objects already
        stored (or repeated in ``objs``) return their existing entry. If another process
        submits one of them at the same moment, the batch falls back to one transaction per
        object, so nothing is lost or duplicated.

        Returns
        -------
        list of Entry
            One per object, in the order given.
        """
        objs = list(objs)
        for obj in objs:
            if obj is None or getattr(obj, "history", None) is None:
                raise RepositoryError(f"obj: expected an analysis object with a history, got {type(obj).__name__}")
        kws = ",".join(_keywords(keywords))
        hashes = [content_hash(obj) for obj in objs]
        known = self._by_hashes(set(hashes))
        todo: dict[str, tuple[Any, dict[str, Any]]] = {}
        for obj, chash in zip(objs, hashes):
            if chash not in known and chash not in todo:
                todo[chash] = (obj, self._store_file(obj, chash, experiment, kws, author, description))
        if todo:
            try:
                with self.engine.begin() as conn:
                    self._insert(conn, list(todo.values()))
            except IntegrityError:  # a concurrent submitter won a race: one transaction per object
                for obj, row in todo.values():
                    self._insert_one(obj, row)
            known = self._by_hashes(set(hashes))
        return [known[h] for h in hashes]

    def _store_file(self, obj: Any, chash: str, experiment: str, keywords: str, author: str,
                    description: str) -> dict[str, Any]:
        """Save ``obj`` atomically under its content hash; returns its index row."""
        folder = self.root / "objects" / chash[:2] / chash
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=".submit.", suffix=".nc")
        os.close(fd)
        tmp_path = Path(tmp)
        try:
            save(obj, tmp_path)
            fsha = _file_sha(tmp_path)
            final = folder / f"{fsha[:16]}.nc"
            os.replace(tmp_path, final)
        finally:
            tmp_path.unlink(missing_ok=True)
        return {"content_hash": chash, "name": obj.name, "type": type(obj).__name__,
                "units": _units(obj), "history_id": obj.history.node.id, "selector": repr(obj.history.selector),
                "experiment": experiment, "keywords": keywords, "author": author, "description": description,
                "submitted": dt.datetime.now(dt.UTC), "path": str(final.relative_to(self.root)),
                "file_sha256": fsha}

    def _insert_one(self, obj: Any, row: dict[str, Any]) -> None:
        try:
            with self.engine.begin() as conn:
                self._insert(conn, [(obj, row)])
        except IntegrityError:
            winner = self._by_hash(row["content_hash"])
            if winner is None:  # pragma: no cover - an integrity error without a row is a real failure
                raise
            if winner.path != row["path"]:
                (self.root / row["path"]).unlink(missing_ok=True)

    def _insert(self, conn: Any, items: list[tuple[Any, dict[str, Any]]]) -> None:
        """Insert the rows and index the histories of ``items`` (nodes shared in the batch once)."""
        nodes: dict[str, Any] = {}
        links = []
        for obj, row in items:
            oid = conn.execute(insert(schema.objects).values(**row)).inserted_primary_key[0]
            words = list(dict.fromkeys(w for w in row["keywords"].split(",") if w))
            if words:
                conn.execute(insert(schema.object_keywords), [{"object_id": oid, "keyword": w} for w in words])
            anc = obj.history.node.ancestors()
            for n in anc:
                nodes.setdefault(n.id, n)
            links.extend({"object_id": oid, "node_id": n.id} for n in anc)
        known = set()
        ids = list(nodes)
        for i in range(0, len(ids), 500):  # skip nodes (and their parameters) indexed before
            chunk = ids[i:i + 500]
            known.update(conn.execute(select(schema.nodes.c.node_id).where(schema.nodes.c.node_id.in_(chunk)))
                         .scalars())
        new = [n for k, n in nodes.items() if k not in known]
        if new:
            conn.execute(_insert_ignore(self.engine, schema.nodes),
                         [{"node_id": n.id, "op": n.op, "version": n.version, "params_json": n.params_json}
                          for n in new])
            params = [{"node_id": n.id, "key": k, "value_num": num, "value_text": text}
                      for n in new for k, num, text in _flat_params(n.params)]
            if params:
                conn.execute(_insert_ignore(self.engine, schema.node_params), params)
        conn.execute(insert(schema.object_nodes), links)

    def submit_file(self, path: str | os.PathLike[str], **metadata: Any) -> list[Entry]:
        """Submit every object of a saved file (the members of a saved Collection)."""
        obj = load(path)
        members = list(obj.values()) if isinstance(obj, Collection) else [obj]
        return self.submit_many(members, **metadata)

    # --- retrieve ---------------------------------------------------------------------
    def entry(self, key: int | str) -> Entry:
        """The entry for an id (int), a content hash, a history id (or a unique prefix), or a name.

        Raises
        ------
        RepositoryError
            If nothing matches, or a name or prefix matches several entries.
        """
        o = schema.objects
        with self.engine.connect() as conn:
            if isinstance(key, int) or (isinstance(key, str) and key.isdigit()):
                rows = conn.execute(select(o).where(o.c.id == int(key))).all()
            else:
                rows = conn.execute(select(o).where(o.c.content_hash == key)).all() or \
                    conn.execute(select(o).where(o.c.name == key)).all()
                if not rows and len(key) >= 8 and all(c in "0123456789abcdef" for c in key):
                    rows = conn.execute(select(o).where(o.c.history_id.like(f"{key}%"))).all() or \
                        conn.execute(select(o).where(o.c.content_hash.like(f"{key}%"))).all()
        if not rows:
            raise RepositoryError(f"key: no stored object with id, hash or name {key!r}")
        if len(rows) > 1:
            raise RepositoryError(f"key: {key!r} matches {len(rows)} entries (ids "
                                  f"{', '.join(str(r.id) for r in rows[:10])}); give an id or hash")
        return _entry(rows[0])

    def get(self, key: int | str) -> Any:
        """The stored object (verified: the file's SHA-256, then every hash inside it)."""
        e = self.entry(key)
        path = self.root / e.path
        if not path.is_file():
            raise RepositoryError(f"entry {e.id} ({e.name!r}): its file {e.path} is missing")
        with self.engine.connect() as conn:
            fsha = conn.execute(select(schema.objects.c.file_sha256).where(schema.objects.c.id == e.id)).scalar_one()
        if _file_sha(path) != fsha:
            raise TamperError(f"entry {e.id} ({e.name!r}): stored file {e.path} is damaged (SHA-256 differs)")
        obj = load(path)
        if content_hash(obj) != e.content_hash:
            raise TamperError(f"entry {e.id} ({e.name!r}): stored object does not match its content hash")
        return obj

    # --- search -----------------------------------------------------------------------
    def search(self, *, type: str | None = None, name: str | None = None, op: str | None = None,
               params: Mapping[str, Any] | None = None, experiment: str | None = None,
               keyword: str | None = None, author: str | None = None, since: dt.datetime | None = None,
               until: dt.datetime | None = None, derived_from: Any = None,
               nodes: Sequence[Mapping[str, Any]] | None = None, limit: int | None = None) -> list[Entry]:
        """Entries matching every given criterion, newest first.

        Parameters
        ----------
        type, name, experiment, author : str, optional
            Exact matches on the entry (``name`` may contain ``*`` wildcards).
        op : str, optional
            The object's history contains an operation of this name (e.g. ``"noise.white"``).
        params : dict, optional
            Parameter values of a history node (with ``op``: of a node of that operation):
            numbers compare numerically, strings exactly; nested dicts as dotted keys
            (``{"thermal.mount_conductance": 0.03}``).
        keyword : str, optional
            One of the entry's keywords.
        since, until : datetime, optional
            Submission time bounds (UTC).
        derived_from : analysis object, Entry or node id, optional
            Only results whose history contains that object's node (every stored result
            derived from a given input).
        nodes : list of dict, optional
            Further node criteria ``{"op": ..., "params": {...}}``, each met by some node of
            the history (not necessarily the same one), e.g. a sweep member by settings that
            enter different operations: ``[{"op": "lpf.heater_inputs", "params": {"amplitude":
            a}}, {"op": "lpf.force_block", "params": {"optics.eps_eh": e}}]``.
        """
        o, on = schema.objects, schema.object_nodes
        q = select(o)
        for col, value in (("type", type), ("experiment", experiment), ("author", author)):
            if value is not None:
                q = q.where(getattr(o.c, col) == value)
        if name is not None:
            q = q.where(o.c.name.like(name.replace("*", "%")) if "*" in name else o.c.name == name)
        if keyword is not None:
            kw = schema.object_keywords
            q = q.where(o.c.id.in_(select(kw.c.object_id).where(kw.c.keyword == keyword)))
        if since is not None:
            q = q.where(o.c.submitted >= since)
        if until is not None:
            q = q.where(o.c.submitted <= until)
        criteria = ([{"op": op, "params": params}] if op is not None or params else []) + list(nodes or [])
        for crit in criteria:
            if not isinstance(crit, Mapping) or set(crit) - {"op", "params"}:
                raise RepositoryError(f"nodes: expected {{'op': ..., 'params': {{...}}}} per node, got {crit!r}")
            q = q.where(o.c.id.in_(_node_query(crit.get("op"), crit.get("params"))))
        if derived_from is not None:
            q = q.where(o.c.id.in_(select(on.c.object_id).where(on.c.node_id == _node_id(self, derived_from))))
        q = q.order_by(o.c.submitted.desc(), o.c.id.desc())
        if limit is not None:
            q = q.limit(int(limit))
        with self.engine.connect() as conn:
            return [_entry(r) for r in conn.execute(q).all()]

    def ls(self, limit: int | None = None) -> list[Entry]:
        """All entries, newest first."""
        return self.search(limit=limit)

    def _by_hashes(self, hashes: set[str]) -> dict[str, Entry]:
        out: dict[str, Entry] = {}
        hs = sorted(hashes)
        with self.engine.connect() as conn:
            for i in range(0, len(hs), 500):
                rows = conn.execute(select(schema.objects).where(schema.objects.c.content_hash.in_(hs[i:i + 500])))
                out.update((r.content_hash, _entry(r)) for r in rows)
        return out

    def _by_hash(self, chash: str) -> Entry | None:
        with self.engine.connect() as conn:
            row = conn.execute(select(schema.objects).where(schema.objects.c.content_hash == chash)).first()
        return None if row is None else _entry(row)


def _node_query(op: str | None, params: Mapping[str, Any] | None) -> Any:
    """Ids of the objects whose history has a node of ``op`` (any op if None) with ``params``."""
    on, n, p = schema.object_nodes, schema.nodes, schema.node_params
    nq = select(on.c.object_id).join(n, n.c.node_id == on.c.node_id)
    if op is not None:
        nq = nq.where(n.c.op == op)
    for i, (key, value) in enumerate((params or {}).items()):
        alias = p.alias(f"p{i}")
        nq = nq.join(alias, alias.c.node_id == n.c.node_id).where(alias.c.key == key)
        if isinstance(value, bool):
            nq = nq.where(alias.c.value_text == str(value).lower())
        elif isinstance(value, int | float):
            nq = nq.where(alias.c.value_num == float(value))
        elif isinstance(value, str):
            nq = nq.where(alias.c.value_text == value)
        else:
            raise RepositoryError(f"params[{key!r}]: expected a number, string or bool, got {value!r}")
    return nq


def _node_id(repo: Repository, ref: Any) -> str:
    if isinstance(ref, Entry):
        return ref.history_id
    if isinstance(ref, str):
        return ref
    hist = getattr(ref, "history", None)
    if hist is None:
        raise RepositoryError(f"derived_from: expected an analysis object, an Entry or a node id, got {ref!r}")
    return hist.node.id


def _units(obj: Any) -> str:
    units = getattr(obj, "units", None)
    if hasattr(units, "to_string"):
        return unit_str(units) or "1"
    if isinstance(units, Sequence) and not isinstance(units, str):
        return ",".join(unit_str(x) or "1" for x in units)
    return ""


def _keywords(keywords: Iterable[str]) -> list[str]:
    if isinstance(keywords, str):
        keywords = [k for k in keywords.split(",") if k.strip()]
    out = []
    for k in keywords:
        if not isinstance(k, str) or "," in k or not k.strip():
            raise RepositoryError(f"keywords: expected non-empty strings without commas, got {k!r}")
        out.append(k.strip())
    return out


def _entry(row: Any) -> Entry:
    submitted = row.submitted if row.submitted.tzinfo else row.submitted.replace(tzinfo=dt.UTC)
    return Entry(id=row.id, content_hash=row.content_hash, name=row.name, type=row.type, units=row.units,
                 history_id=row.history_id, selector=row.selector, experiment=row.experiment,
                 keywords=tuple(k for k in row.keywords.split(",") if k), author=row.author,
                 description=row.description, submitted=submitted, path=row.path)


def _engine(url: str) -> Engine:
    if url.startswith("sqlite"):
        engine = create_engine(url, connect_args={"timeout": 60})

        @event.listens_for(engine, "connect")
        def _pragmas(dbapi_conn: Any, _record: Any) -> None:  # WAL: readers never block the writer
            cur = dbapi_conn.cursor()
            cur.execute("PRAGMA journal_mode=WAL")
            cur.execute("PRAGMA busy_timeout=60000")
            cur.close()

        return engine
    return create_engine(url, pool_pre_ping=True)


def _insert_ignore(engine: Engine, table: Any) -> Any:
    """INSERT ... ON CONFLICT DO NOTHING in the engine's dialect (idempotent node indexing)."""
    if engine.dialect.name == "postgresql":
        from sqlalchemy.dialects.postgresql import insert as pg_insert

        return pg_insert(table).on_conflict_do_nothing()
    if engine.dialect.name == "sqlite":
        from sqlalchemy.dialects.sqlite import insert as sqlite_insert

        return sqlite_insert(table).on_conflict_do_nothing()
    raise RepositoryError(f"url: unsupported database {engine.dialect.name!r} (SQLite or PostgreSQL)")
