"""Crafting files whose hashes are all valid again after an edit (what an attacker can do).

The content hashes of a file are not signatures: anyone can recompute them. Tests use
:func:`reseal` to make an edited file pass every hash check at load, so that what they test is
the defence behind the hashes (script quoting, replay limits, member/name ties...).
"""

from __future__ import annotations

import json

import h5py
import numpy as np

from ltpda_py.core.canonical import blob_id
from ltpda_py.core.history import node_id

try:
    from ltpda_py.io._layout import object_hash
except ImportError:  # the release before format 2 (used to show that the new tests fail there)
    from ltpda_py.io.netcdf import _object_hash as object_hash


def _attrs(group) -> dict:
    out = {}
    for k, v in group.attrs.items():
        if isinstance(v, bytes):
            v = v.decode()
        elif isinstance(v, np.ndarray) and v.size == 1:
            v = v.reshape(()).item()
        out[k] = v
    return out


def _strings(ds) -> list[str]:
    return [v.decode() if isinstance(v, bytes) else str(v) for v in ds[()]]


def reseal_history(f: h5py.File) -> dict[str, str]:
    """Recompute every node id (parents first) and the references to them; return old -> new."""
    h = f["history"]
    ids, ops, params, inputs = (_strings(h[k]) for k in ("id", "op", "params", "inputs"))
    renamed: dict[str, str] = {}
    for i in range(len(ids)):
        try:  # rows the test made unreadable on purpose are left as they are
            version = int(h["version"][i])
            ins = [[renamed.get(p, p), s] for p, s in json.loads(inputs[i])]
        except (ValueError, TypeError):
            continue
        inputs[i] = json.dumps(ins, separators=(",", ":"))
        new = node_id(ops[i], version, params[i], tuple((p, s) for p, s in ins))
        renamed[ids[i]] = new
        ids[i] = new
    h["id"][...] = np.array(ids, dtype=object)
    h["inputs"][...] = np.array(inputs, dtype=object)
    return renamed


def reseal_group(group, renamed: dict[str, str] | None = None) -> str:
    """Recompute data hashes, member hashes and the object hash of an object group (recursively)."""
    attrs = _attrs(group)
    if renamed and attrs.get("history_node") in renamed:
        group.attrs["history_node"] = renamed[attrs["history_node"]]
    try:
        names = json.loads(attrs["members"]) if attrs.get("ltpda_type") == "Collection" else None
    except ValueError:  # left unreadable on purpose
        names = None
    if isinstance(names, list):
        hashes = {n: reseal_group(group[n.replace("%", "%25").replace("/", "%2F")], renamed) for n in names}
        group.attrs["member_hashes"] = json.dumps(hashes, sort_keys=True, separators=(",", ":"))
    elif "data_hashes" in attrs:
        dtypes = json.loads(attrs.get("dtypes", "{}"))
        complex_vars = set(json.loads(attrs.get("complex_vars", "[]")))
        hashes = {}
        for key in json.loads(attrs["data_hashes"]):
            if key in complex_vars:
                arr = np.empty(group[f"{key}_real"].shape, dtype=dtypes.get(key, "<c16"))
                arr.real, arr.imag = group[f"{key}_real"][()], group[f"{key}_imag"][()]
            else:
                arr = np.ascontiguousarray(group[key][()], dtype=dtypes.get(key))
            hashes[key] = blob_id(arr)
        group.attrs["data_hashes"] = json.dumps(hashes, sort_keys=True, separators=(",", ":"))
        if "data_checksums" in attrs:  # format 3: the storage checksums of the stored variables
            group.attrs["data_checksums"] = json.dumps(storage_checksums(group, hashes, complex_vars),
                                                       sort_keys=True, separators=(",", ":"))
    new = object_hash(_attrs(group))
    group.attrs["object_hash"] = new
    return new


def storage_checksums(group, keys, complex_vars) -> dict[str, str]:
    """The format-3 storage checksums of an object group's variables, computed anew."""
    from ltpda_py.io._checksum import checksum

    names = [n for k in keys for n in ([f"{k}_real", f"{k}_imag"] if k in complex_vars else [k])]
    out = {n: checksum(group[n][()]) for n in names}
    return {n: c for n, c in out.items() if c is not None}


def reseal(path) -> None:
    """Make every hash of the file at ``path`` valid again."""
    with h5py.File(path, "r+") as f:
        renamed = reseal_history(f)
        reseal_group(f["data"], renamed)
