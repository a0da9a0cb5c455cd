"""``lp.read_ltpda``: LTPDA's MAT-files as our objects, with LTPDA's history as provenance.

The import is one recorded operation, ``ltpda.read_mat``, whose node is the root of the
imported object's history:

1. :func:`read_ltpda` hashes the file (SHA-256) and calls the operation with the absolute path
   and that hash, so both are recorded parameters (they make the node's identity);
2. the operation reads the file, checks the hash (a file changed since the import is a clear
   error, at import and at every replay), decodes it with mat-io and maps each LTPDA object to
   ours (:mod:`._objects`, :mod:`._ssm`);
3. :func:`read_ltpda` then attaches, as provenance of the node (not part of its id; the hash
   already pins the content), the LTPDA class, UUID and name of each object and LTPDA's whole
   history tree (:func:`ltpda_py.matfile._history.history_tree`);
4. a file with several objects (several variables, or an object array) gives a Collection
   whose members are the node's outputs by name; a lone plist gives a plain dict (parameters
   are not analysis objects, so nothing is recorded).

Everything done to the result afterwards records and replays as usual; replay re-reads the
file and verifies its hash.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..core.errors import FileFormatError, ShapeError
from ..core.history import History, Node
from ..core.registry import operation
from . import _mat
from ._history import plist_dict
from ._objects import ao_object, collection_object, pest_object
from ._ssm import MATRICES, ssm_object

__all__ = ["read_ltpda", "read_mat", "LTPDA_CLASSES", "SUPPORTED", "OP_NAME"]

OP_NAME = "ltpda.read_mat"

#: LTPDA user classes this reader converts.
SUPPORTED = ("ao", "ssm", "pest", "collection", "plist")

#: Other LTPDA classes (recognised, so their files get "not supported", not "not LTPDA").
LTPDA_CLASSES = SUPPORTED + ("smodel", "mfir", "miir", "filterbank", "pzmodel", "parfrac", "rational", "timespan",
                             "matrix", "MCMC", "ssmblock", "ssmport", "history", "minfo", "param", "paramValue",
                             "unit", "time", "provenance", "tsdata", "fsdata", "xydata", "cdata", "specwin",
                             "LTPDAprefs", "LTPDAworkbench", "mcmc")

_local = threading.local()


def _path_arg(value: Any) -> str:
    if not isinstance(value, (str, os.PathLike)):
        raise ShapeError(f"path: expected a file path, got {type(value).__name__}")
    return str(Path(value).expanduser().resolve())


def _sha_arg(value: Any) -> str:
    if not isinstance(value, str) or len(value) != 64 or any(c not in "0123456789abcdef" for c in value):
        raise ShapeError(f"sha256: expected 64 lower-case hex digits, got {value!r}")
    return value


def _symbolic_arg(value: Any) -> Any:
    if value is None:
        return None
    if not isinstance(value, Mapping):
        raise ShapeError("symbolic: expected a dict {'A': [[expr, ...], ...], ...}")
    out = {}
    for key, rows in value.items():
        if key not in MATRICES:
            raise ShapeError(f"symbolic: unknown matrix {key!r}; expected some of A, B, C, D")
        if not isinstance(rows, (list, tuple)):
            raise ShapeError(f"symbolic[{key!r}]: expected a list of rows")
        out[key] = [[_entry(e, f"symbolic[{key!r}][{i}][{j}]") for j, e in enumerate(row)]
                    for i, row in enumerate(rows)]
    return out


def _entry(value: Any, where: str) -> Any:
    if isinstance(value, bool):
        raise ShapeError(f"{where}: expected an expression or a number, got {value!r}")
    if isinstance(value, (int, float, str)):
        return value
    if hasattr(value, "free_symbols"):  # a sympy expression: recorded as its text
        return str(value)
    raise ShapeError(f"{where}: expected an expression string, a number or a sympy expression, "
                     f"got {type(value).__name__}")


def _params_arg(value: Any) -> Any:
    if value is None:
        return None
    if not isinstance(value, Mapping):
        raise ShapeError("params: expected a dict of parameter name -> value")
    return {str(k): float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else v
            for k, v in value.items()}


def _convert(obj: Any, where: str, symbolic: Any = None, params: Any = None) -> tuple[Any, dict[str, Any]]:
    cls = _mat.classname(obj)
    if cls == "ao":
        return ao_object(obj, where)
    if cls == "ssm":
        return ssm_object(obj, where, symbolic, params)
    if cls == "pest":
        return pest_object(obj, where)
    if cls == "collection":
        return collection_object(obj, where, lambda o, w: _convert(o, w, symbolic, params))
    if cls == "plist":
        raise FileFormatError(f"{where}: a plist inside other objects is not an analysis object; read it alone")
    if cls in LTPDA_CLASSES:
        raise FileFormatError(f"{where}: LTPDA class {cls!r} is not supported (supported: {', '.join(SUPPORTED)})")
    raise FileFormatError(f"{where}: MATLAB class {cls!r} is not an LTPDA object")


def _entries(mf: _mat.MatFile) -> list[tuple[str, Any]]:
    """(where, object) for every object of the file, in order; refuses non-LTPDA content."""
    if not mf.variables:
        raise FileFormatError(f"{mf.path}: the MAT-file holds no variables (not an LTPDA file)")
    out = []
    for var, value in mf.variables.items():
        objs = _mat.objects(value)
        if not objs:
            kind = type(value).__name__ if not hasattr(value, "dtype") else f"{value.dtype} array"
            raise FileFormatError(f"{mf.path}: variable {var!r} is plain MATLAB data ({kind}), not an LTPDA object; "
                                  "this is not a MAT-file written by LTPDA (use scipy.io.loadmat for plain data)")
        for i, obj in enumerate(objs):
            out.append((f"{mf.path}: {var}" + (f"({i + 1})" if len(objs) > 1 else ""), obj))
    return out


def _member_key(conv: Any, var_where: str, used: set[str]) -> str:
    key = conv.name or var_where.rsplit(": ", 1)[-1]
    while key in used:  # also when the disambiguated key is itself another object's name
        key = f"{key} [{var_where.rsplit(': ', 1)[-1]}]"
    used.add(key)
    return key


@operation(OP_NAME, 1, public_path="lp.matfile.read_mat", multi_output=True,
           normalize={"path": _path_arg, "sha256": _sha_arg, "symbolic": _symbolic_arg, "params": _params_arg})
def read_mat(path: str, sha256: str, symbolic: Any = None, params: Any = None) -> Any:
    """The recorded import (use :func:`read_ltpda`, which computes ``sha256``)."""
    mf = _mat.read_matfile(path, expect_sha256=sha256)
    entries = _entries(mf)
    converted = []
    for where, obj in entries:
        if _mat.classname(obj) == "plist":
            raise FileFormatError(f"{where}: a plist is not an analysis object (read_ltpda returns it as a dict)")
        converted.append((where, *_convert(obj, where, symbolic, params)))
    infos = [info for _, _, info in converted]
    _local.infos = infos
    if len(converted) == 1:
        _no_nesting(converted[0][0], converted[0][1], top=True)
        return converted[0][1]
    for where, conv, _ in converted:
        _no_nesting(where, conv, top=False)
    from ..core.collection import make_collection

    used: set[str] = set()
    members = {_member_key(conv, where, used): conv for where, conv, _ in converted}
    return make_collection(members, name=Path(path).stem)


def _no_nesting(where: str, obj: Any, top: bool) -> None:
    """Import outputs are the top object or its members: collections may not nest below that."""
    from ..core.collection import Collection

    inner = list(obj.values()) if (top and isinstance(obj, Collection)) else [obj]
    if any(isinstance(m, Collection) for m in inner) and (top or isinstance(obj, Collection)):
        raise FileFormatError(f"{where}: nested collections (a collection inside a collection, or a collection "
                              "beside other objects in one file) are not supported; save them in separate files")


def _provenance(mf_path: str, sha: str, infos: list[dict[str, Any]]) -> dict[str, Any]:
    return {"ltpda_file": {"path": mf_path, "sha256": sha}, "ltpda_objects": infos}


def read_ltpda(path: str | os.PathLike[str], sha256: str | None = None, symbolic: Mapping[str, Any] | None = None,
               params: Mapping[str, float] | None = None) -> Any:
    """Read a MAT-file written by LTPDA (MATLAB) as ltpda_py objects.

    Parameters
    ----------
    path
        The MAT-file (v5/v7, as LTPDA's ``save`` writes it).
    sha256
        Expected SHA-256 of the file; computed from the file when omitted (the value is
        recorded, and replay checks it).
    symbolic
        For an ``ssm`` whose matrices LTPDA stored symbolically (MATLAB ``sym``): the full
        matrices as expressions in the model's parameters, e.g.
        ``{"A": [["0", "1"], ["-K/M", "-DAMP/M"]]}`` (strings with ``+ - * / ** ^``, ``sqrt``,
        ``exp``... or sympy expressions; recorded as text). Entries the file holds as numbers
        must agree with them.
    params
        Values of the model's symbolic parameters to use instead of the stored ones (``{"K":
        0.2}``): the model is rebuilt at those values (recorded; see :func:`ssm_family`).

    Returns
    -------
    The analysis object (TimeSeries, FrequencySeries, XYData, Constant, StateSpaceModel,
    ParameterEstimate, Collection), a Collection when the file holds several objects, or a
    dict of parameters for a file holding one LTPDA plist.

    Raises
    ------
    FileFormatError
        Not a MAT-file, not LTPDA's, an unsupported LTPDA class, a v7.3 (HDF5) file, a truncated
        or corrupt file, or a file that differs from ``sha256``.
    SymbolicMatrixError
        An ``ssm`` with symbolic matrices and no ``symbolic`` expressions for them.
    UnitError, ShapeError
        A unit without an exact astropy equivalent; inconsistent data (uneven time axis...).

    Examples
    --------
    >>> import ltpda_py as lp
    >>> ts = lp.read_ltpda("tests/data/ltpda/in.mat")        # doctest: +SKIP
    >>> ts.fs, len(ts), ts.epoch                             # doctest: +SKIP
    (10.0, 16000, '2012-01-17T16:47:31.529Z')
    """
    from ..core.inputs import note_input

    full = _path_arg(path)
    note_input(full)
    mf = _mat.read_matfile(full, expect_sha256=None if sha256 is None else _sha_arg(sha256))
    entries = _entries(mf)
    if all(_mat.classname(o) == "plist" for _, o in entries):
        dicts = [plist_dict(o) for _, o in entries]
        return dicts[0] if len(dicts) == 1 else dicts
    _local.infos = None
    result = read_mat(full, mf.sha256, symbolic, params)
    infos = getattr(_local, "infos", None)
    _local.infos = None
    if infos is None or getattr(result, "history", None) is None:  # inside another operation: not recorded
        return result
    node = result.history.node
    prov = dict(node.provenance)
    prov.update(_provenance(full, mf.sha256, infos))
    rich = Node(node.op, node.version, node.params_json, node.inputs, node.blobs, provenance=prov, id=node.id)
    if hasattr(result, "_with_members") and result.history.selector is None:
        members = {k: v._with_history(History(rich, k)) for k, v in result.items()}
        return result._with_members(members)._with_history(History(rich, None))
    return result._with_history(History(rich, result.history.selector))
