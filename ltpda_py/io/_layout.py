"""Shared layout rules of the file format: versions, group names, object hashes."""

from __future__ import annotations

import hashlib
import re
from typing import Any

from ..core.canonical import dumps

__all__ = ["FORMAT_VERSION", "READABLE_FORMATS", "ROOT", "MAX_DEPTH", "group_name", "legacy_group_name",
           "object_hash", "HASHED_ATTRS"]

#: Format written. 2: CF unit spelling in ``units`` and astropy's in ``ltpda_units``, CF time
#: coordinate, injective group names, member hashes of collections.
FORMAT_VERSION = "2"
#: Formats read. 1: astropy unit strings in ``units``, group names with only "/" escaped.
READABLE_FORMATS = ("1", "2")
ROOT = "data"
#: Deepest nesting of collections a file may have.
MAX_DEPTH = 64
BLOB_RE = re.compile(r'"\$blob":"([0-9a-f]+)"')
BLOB_VAR_RE = re.compile(r"^b[0-9a-f]{40}(_real|_imag)?$")


def group_name(name: str) -> str:
    """The HDF5 group name of a member name: injective percent-encoding.

    ``%`` becomes ``%25`` and ``/`` becomes ``%2F``, so ``a/b`` and ``a%2Fb`` get different
    groups; the names ``.`` and ``..`` (which HDF5 cannot hold) become ``%2E`` and ``%2E%2E``.
    """
    text = name.replace("%", "%25").replace("/", "%2F")
    return text.replace(".", "%2E") if text in (".", "..") else text


def legacy_group_name(name: str) -> str:  # format 1
    return name.replace("/", "%2F")


HASHED_ATTRS = ("ltpda_type", "name", "description", "units", "ltpda_units", "meta", "data_hashes", "dtypes",
                "complex_vars", "history_node", "history_selector", "members", "member_hashes")


def object_hash(attrs: dict[str, Any]) -> str:
    """Hash of everything that defines an object besides its arrays (whose hashes it includes)."""
    text = dumps({k: str(attrs[k]) for k in HASHED_ATTRS if k in attrs})
    return hashlib.sha256(text.encode()).hexdigest()[:40]


