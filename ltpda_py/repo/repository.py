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
import numbers
import os
import tempfile
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sqlalchemy import create_engine, event, func, insert, select
from sqlalchemy.engine import Engine
from sqlalchemy.exc import DBAPIError, IntegrityError
from sqlalchemy.sql.elements import ColumnElement

from ..core.collection import Collection
from ..core.errors import LtpdaError, TamperError
from ..core.inputs import file_sha256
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
        self._open_schema()
        self._index_old_keywords()

    def _open_schema(self) -> None:
        """Create missing tables; upgrade a database made by an earlier version (see ``schema``)."""
        for attempt in range(3):  # several processes opening a new (or older) repository at once
            try:
                schema.metadata.create_all(self.engine)
                with self.engine.begin() as conn:
                    version = schema.stored_version(conn)
                    if version is None or version < schema.VERSION:
                        schema.upgrade(conn)
                break
            except DBAPIError:  # another process created a table (or upgraded) at the same moment
                if attempt == 2:
                    raise
        if version is not None and version > schema.VERSION:
            raise RepositoryError(f"url: the database {_db_name(self.engine)} has schema version {version}; "
                                  f"this ltpda_py reads up to version {schema.VERSION} (upgrade ltpda_py)")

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
        try:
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
        except BaseException:
            self._discard([row for _, row in todo.values()])
            raise
        if todo:
            known = self._by_hashes(set(hashes))
        return [known[h] for h in hashes]

    def _discard(self, rows: list[dict[str, Any]]) -> None:
        """Remove the stored files of ``rows`` that no entry refers to (a submit that failed).

        If the database cannot tell, the files stay: a concurrent submitter of the same object
        may have indexed the same file, and an orphan is better than a missing file.
        """
        try:
            kept = {e.path for e in self._by_hashes({r["content_hash"] for r in rows}).values()}
        except Exception:
            return
        for row in rows:
            if row["path"] not in kept:
                (self.root / row["path"]).unlink(missing_ok=True)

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
            fsha = file_sha256(tmp_path)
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
            params = [{"node_id": n.id, "key": k, "value_num": num, "value_text": text, "value_int": whole}
                      for n in new for k, num, text, whole in schema.flat_params(n.params)]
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
        """The entry for an id, a content hash, a history id (or a unique prefix), or a name.

        Parameters
        ----------
        key : int or str
            An int is an entry id. A string is tried in this order, the first that matches
            wins: an entry id (a string of ASCII digits only, e.g. ``"12"``), a content hash,
            a name, a unique prefix (8 or more lowercase hex digits) of a history id, then of a
            content hash. So ``"83085728"`` finds the history id ``83085728...`` when no entry
            has id 83085728, and an object named ``"1"`` is found by that name when no entry
            has id 1 (otherwise find it with ``search(name="1")``).

        Raises
        ------
        RepositoryError
            If ``key`` is neither an int nor a str, nothing matches, or a name or prefix
            matches several entries.
        """
        if isinstance(key, bool) or not isinstance(key, int | str):
            raise RepositoryError(f"key: expected an entry id (int) or a str (hash, history id or name), "
                                  f"got {key!r}")
        with self.engine.connect() as conn:
            rows = self._lookup(conn, key)
        if not rows:
            raise RepositoryError(f"key: no stored object with id, hash or name {key!r}")
        if len(rows) > 1:
            raise RepositoryError(f"key: {key!r} matches {len(rows)} entries (ids "
                                  f"{', '.join(str(r.id) for r in rows[:10])}); give an id or hash")
        return _entry(rows[0])

    def _lookup(self, conn: Any, key: int | str) -> list[Any]:
        """Rows matching ``key`` by the rule of :meth:`entry` (the first kind that matches)."""
        o = schema.objects
        top = 2**31 - 1 if self.engine.dialect.name == "postgresql" else 2**63 - 1  # id column range
        if isinstance(key, int):
            return conn.execute(select(o).where(o.c.id == key)).all() if 0 < key <= top else []
        if key.isascii() and key.isdigit() and len(key) < 20 and 0 < int(key) <= top:
            rows = conn.execute(select(o).where(o.c.id == int(key))).all()
            if rows:
                return rows
        rows = conn.execute(select(o).where(o.c.content_hash == key)).all() or \
            conn.execute(select(o).where(o.c.name == key)).all()
        if not rows and len(key) >= 8 and all(c in "0123456789abcdef" for c in key):
            rows = conn.execute(select(o).where(o.c.history_id.like(f"{key}%"))).all() or \
                conn.execute(select(o).where(o.c.content_hash.like(f"{key}%"))).all()
        return rows

    def get(self, key: int | str) -> Any:
        """The stored object (verified: the file's SHA-256, then every hash inside it)."""
        e = self.entry(key)
        path = self.root / e.path
        if not path.is_file():
            raise RepositoryError(f"entry {e.id} ({e.name!r}): its file {e.path} is missing")
        with self.engine.connect() as conn:
            fsha = conn.execute(select(schema.objects.c.file_sha256).where(schema.objects.c.id == e.id)).scalar_one()
        if file_sha256(path) != fsha:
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
            Exact, case-sensitive matches on the entry. In ``name``, ``*`` matches any run of
            characters (also none); every other character, ``_``, ``%``, ``?`` and ``[``
            included, matches only itself, the same on SQLite and PostgreSQL.
        op : str, optional
            The object's history contains an operation of this name (e.g. ``"noise.white"``).
        params : dict, optional
            Parameter values of a history node (with ``op``: of a node of that operation):
            numbers compare numerically (integers exactly, of any size: ``2**53 + 1`` does not
            match ``2**53``), strings exactly; nested dicts as dotted keys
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
            q = q.where(_name_match(o.c.name, name, self.engine.dialect.name))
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
        elif isinstance(value, numbers.Integral):
            nq = nq.where(_int_match(alias, key, int(value)))
        elif isinstance(value, float):
            nq = nq.where(alias.c.value_num == value)
        elif isinstance(value, str):
            nq = nq.where(alias.c.value_text == value)
        else:
            raise RepositoryError(f"params[{key!r}]: expected a number, string or bool, got {value!r}")
    return nq


def _int_match(alias: Any, key: str, value: int) -> ColumnElement[bool]:
    """An integer parameter equal to ``value``: a float that is exactly it, or its exact text.

    Integers are indexed with their float only when it is exact (``schema.flat_params``), so
    comparing that float is exact too; beyond it, only an integer's text can be equal.
    """
    f = schema.exact_float(value)
    if f is not None:
        return alias.c.value_num == f
    try:
        return alias.c.value_int == str(value)
    except ValueError:  # more digits than Python prints; no history can hold such a number
        raise RepositoryError(f"params[{key!r}]: integer too large to search for") from None


def _name_match(col: Any, pattern: str, dialect: str) -> ColumnElement[bool]:
    """``col`` matches ``pattern``, where only ``*`` is a wildcard (case-sensitive everywhere).

    SQLite's LIKE ignores ASCII case, so there the pattern becomes a GLOB (``?`` and ``[``
    escaped as one-character sets); elsewhere a LIKE with ``\\``, ``%`` and ``_`` escaped.
    """
    if "*" not in pattern:
        return col == pattern
    parts = pattern.split("*")
    if dialect == "sqlite":
        return col.op("GLOB")("*".join(p.replace("[", "[[]").replace("?", "[?]") for p in parts))
    like = [p.replace("\\", "\\\\").replace("%", "\\%").replace("_", "\\_") for p in parts]
    return col.like("%".join(like), escape="\\")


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

        @event.listens_for(engine, "handle_error")
        def _damaged(ctx: Any) -> None:  # a corrupt file: RepositoryError, not sqlite3's message
            name = getattr(ctx.original_exception, "sqlite_errorname", "")
            if name.startswith(("SQLITE_CORRUPT", "SQLITE_NOTADB")):
                raise RepositoryError(f"url: the database {_db_name(engine)} is damaged or not an SQLite "
                                      f"database ({ctx.original_exception}); restore it from a backup "
                                      "(the stored objects are the files under objects/)") from ctx.original_exception

        return engine
    return create_engine(url, pool_pre_ping=True)


def _db_name(engine: Engine) -> str:
    """The database file (SQLite) or the URL without its password, for messages."""
    if engine.dialect.name == "sqlite":
        return str(engine.url.database)
    return engine.url.render_as_string(hide_password=True)


def _insert_ignore(engine: Engine, table: Any) -> Any:
    """INSERT ... ON CONFLICT DO NOTHING in the engine's dialect (idempotent node indexing)."""
    if engine.dialect.name == "postgresql":
        from sqlalchemy.dialects.postgresql import insert as pg_insert

        return pg_insert(table).on_conflict_do_nothing()
    if engine.dialect.name == "sqlite":
        from sqlalchemy.dialects.sqlite import insert as sqlite_insert

        return sqlite_insert(table).on_conflict_do_nothing()
    raise RepositoryError(f"url: unsupported database {engine.dialect.name!r} (SQLite or PostgreSQL)")
