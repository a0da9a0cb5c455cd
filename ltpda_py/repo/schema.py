"""The repository's tables (SQLAlchemy Core; the same schema on SQLite and PostgreSQL).

* ``objects``: one row per submitted object — content hash (unique: a duplicate submit is the
  same entry), name, type, units, history id, metadata (experiment, keywords, author,
  description), submission time, and the stored netCDF file with its SHA-256.
* ``nodes``: every history node of every submitted object, once (node id = content hash).
* ``node_params``: the scalar parameters of each node, flattened (key, number or text), for
  searches by parameter value. An integer is also kept exactly as decimal text
  (``value_int``); its ``value_num`` is set only when the float is exactly that integer, so a
  search compares integers exactly (``2**53 + 1`` is not ``2**53``) and any size is stored.
* ``object_nodes``: which nodes each object's history contains (the history-aware view:
  every stored result derived from a given input).
* ``object_keywords``: one row per keyword of an object, indexed (a search by keyword is an
  index lookup, not a scan of the ``keywords`` text of every entry).
* ``ltpda_schema``: the schema version (:data:`VERSION`). A database without it was made by
  version 1; :func:`upgrade` brings an older database up to date when a repository opens it.

Versions: 1 — the tables above without ``value_int``; 2 — ``node_params.value_int`` (exact
integers; rows of version 1 whose integer was rounded, ``|value| >= 2**53``, are re-indexed
from the nodes' stored parameters).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

from sqlalchemy import (
    Column,
    DateTime,
    Float,
    ForeignKey,
    Index,
    Integer,
    MetaData,
    String,
    Table,
    Text,
    UniqueConstraint,
    bindparam,
    insert,
    inspect,
    or_,
    select,
    text,
    update,
)

VERSION = 2

metadata = MetaData()

objects = Table(
    "ltpda_objects", metadata,
    Column("id", Integer, primary_key=True, autoincrement=True),
    Column("content_hash", String(64), nullable=False, unique=True),
    Column("name", Text, nullable=False),
    Column("type", String(64), nullable=False),
    Column("units", Text, nullable=False),
    Column("history_id", String(40), nullable=False),
    Column("selector", Text, nullable=False),
    Column("experiment", Text, nullable=False, default=""),
    Column("keywords", Text, nullable=False, default=""),
    Column("author", Text, nullable=False, default=""),
    Column("description", Text, nullable=False, default=""),
    Column("submitted", DateTime(timezone=True), nullable=False),
    Column("path", Text, nullable=False),
    Column("file_sha256", String(64), nullable=False),
)
Index("ix_ltpda_objects_name", objects.c.name)
Index("ix_ltpda_objects_type", objects.c.type)
Index("ix_ltpda_objects_history", objects.c.history_id)
Index("ix_ltpda_objects_experiment", objects.c.experiment)
Index("ix_ltpda_objects_author", objects.c.author)
Index("ix_ltpda_objects_submitted", objects.c.submitted)

nodes = Table(
    "ltpda_nodes", metadata,
    Column("node_id", String(40), primary_key=True),
    Column("op", Text, nullable=False),
    Column("version", Integer, nullable=False),
    Column("params_json", Text, nullable=False),
)
Index("ix_ltpda_nodes_op", nodes.c.op)

node_params = Table(
    "ltpda_node_params", metadata,
    Column("node_id", String(40), ForeignKey("ltpda_nodes.node_id"), nullable=False),
    Column("key", Text, nullable=False),
    Column("value_num", Float, nullable=True),
    Column("value_text", Text, nullable=True),
    Column("value_int", Text, nullable=True),
    UniqueConstraint("node_id", "key", name="uq_ltpda_node_param"),
)
Index("ix_ltpda_node_params_key_num", node_params.c.key, node_params.c.value_num)
Index("ix_ltpda_node_params_key_text", node_params.c.key, node_params.c.value_text)
ix_params_int = Index("ix_ltpda_node_params_key_int", node_params.c.key, node_params.c.value_int)

object_nodes = Table(
    "ltpda_object_nodes", metadata,
    Column("object_id", Integer, ForeignKey("ltpda_objects.id"), nullable=False),
    Column("node_id", String(40), ForeignKey("ltpda_nodes.node_id"), nullable=False),
    UniqueConstraint("object_id", "node_id", name="uq_ltpda_object_node"),
)
Index("ix_ltpda_object_nodes_node", object_nodes.c.node_id)

object_keywords = Table(
    "ltpda_object_keywords", metadata,
    Column("object_id", Integer, ForeignKey("ltpda_objects.id"), nullable=False),
    Column("keyword", Text, nullable=False),
    UniqueConstraint("object_id", "keyword", name="uq_ltpda_object_keyword"),
)
Index("ix_ltpda_object_keywords_keyword", object_keywords.c.keyword)

schema_info = Table(
    "ltpda_schema", metadata,
    Column("key", String(64), primary_key=True),
    Column("value", Text, nullable=False),
)


def exact_float(value: int) -> float | None:
    """``float(value)`` when that float is exactly ``value``, else None.

    >>> exact_float(2**53), exact_float(2**53 + 1), exact_float(10**400)
    (9007199254740992.0, None, None)
    """
    try:
        f = float(value)
    except OverflowError:
        return None
    return f if int(f) == value else None


def flat_params(params: Mapping[str, Any]) -> list[tuple[str, float | None, str | None, str | None]]:
    """Scalar parameters of a node as ``(key, number, text, integer text)`` rows.

    Nested dicts give dotted keys; a bool is number and text (``1.0, "true"``); an integer is
    its exact decimal text, with the number only when it is exact (:func:`exact_float`).
    """
    out: list[tuple[str, float | None, str | None, str | None]] = []

    def walk(prefix: str, value: Any) -> None:
        if isinstance(value, bool):
            out.append((prefix, float(value), str(value).lower(), None))
        elif isinstance(value, int):
            out.append((prefix, exact_float(value), None, str(value)))
        elif isinstance(value, float):
            out.append((prefix, value, None, None))
        elif isinstance(value, str):
            out.append((prefix, None, value, None))
        elif isinstance(value, dict) and not any(k.startswith("$") for k in value):
            for k, v in value.items():
                walk(f"{prefix}.{k}", v)
        elif isinstance(value, dict) and set(value) == {"$unit"}:
            out.append((prefix, None, str(value["$unit"]), None))

    for key, value in params.items():
        walk(key, value)
    return out


def stored_version(conn: Any) -> int | None:
    """The schema version recorded in the database (None: made by version 1)."""
    value = conn.execute(select(schema_info.c.value).where(schema_info.c.key == "version")).scalar()
    return None if value is None else int(value)


def upgrade(conn: Any) -> None:
    """Bring a database of an earlier version to :data:`VERSION`, in one transaction.

    Safe to repeat: on SQLite the ``ALTER TABLE`` commits on its own, so an upgrade that was
    interrupted is simply done again at the next opening (the version row comes last).
    """
    if "value_int" not in {c["name"] for c in inspect(conn).get_columns(node_params.name)}:
        conn.execute(text(f"ALTER TABLE {node_params.name} ADD COLUMN value_int TEXT"))
    ix_params_int.create(conn, checkfirst=True)
    _reindex_rounded_ints(conn)
    conn.execute(insert(schema_info).values(key="version", value=str(VERSION)))


def _reindex_rounded_ints(conn: Any) -> None:
    """Re-index the integers that version 1 rounded to a float (``|value| >= 2**53``)."""
    p, n = node_params, nodes
    big = float(2**53)
    stale = (select(n.c.node_id, n.c.params_json).where(n.c.node_id.in_(
        select(p.c.node_id).where(p.c.value_int.is_(None), p.c.value_text.is_(None),
                                  or_(p.c.value_num >= big, p.c.value_num <= -big)))))
    rows = [{"nid": r.node_id, "k": key, "num": num, "int": whole}
            for r in conn.execute(stale) for key, num, _, whole in flat_params(json.loads(r.params_json))
            if whole is not None]
    if rows:
        conn.execute(update(p).where(p.c.node_id == bindparam("nid"), p.c.key == bindparam("k"))
                     .values(value_num=bindparam("num"), value_int=bindparam("int")), rows)
