"""The repository's tables (SQLAlchemy Core; the same schema on SQLite and PostgreSQL).

* ``objects``: one row per submitted object — content hash (unique: a duplicate submit is the
  same entry), name, type, units, history id, metadata (experiment, keywords, author,
  description), submission time, and the stored netCDF file with its SHA-256.
* ``nodes``: every history node of every submitted object, once (node id = content hash).
* ``node_params``: the scalar parameters of each node, flattened (key, number or text), for
  searches by parameter value.
* ``object_nodes``: which nodes each object's history contains (the history-aware view:
  every stored result derived from a given input).
* ``object_keywords``: one row per keyword of an object, indexed (a search by keyword is an
  index lookup, not a scan of the ``keywords`` text of every entry).
"""

from __future__ import annotations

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
)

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
    UniqueConstraint("node_id", "key", name="uq_ltpda_node_param"),
)
Index("ix_ltpda_node_params_key_num", node_params.c.key, node_params.c.value_num)
Index("ix_ltpda_node_params_key_text", node_params.c.key, node_params.c.value_text)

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
