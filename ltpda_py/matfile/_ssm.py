"""LTPDA ``ssm`` objects to :class:`~ltpda_py.StateSpaceModel`.

LTPDA stores a model block by block: ``amats`` is a cell array (state blocks x state blocks),
``bmats`` (state x input blocks), ``cmats`` (output x state blocks), ``dmats`` (output x input
blocks). Each block ``ssmblock`` has a name, a description and ports (``ssmport``: name, unit,
description). The conversion

1. flattens the ports of the blocks, in order, into our inputs, states and outputs (port names
   as LTPDA wrote them, e.g. ``COMMAND.force``; units converted exactly; descriptions kept);
2. fuses the blocks into A, B, C, D (an empty block is a zero block of the ports' size);
3. reads ``params`` (the symbolic parameters and their values) and ``numparams`` (numeric
   parameters already substituted into the matrices, with units) into one set of values;
4. resolves blocks that are MATLAB ``sym`` objects. LTPDA 2.x saves a ``sym`` as
   ``symobj::fromString("...")``: base64 of a zlib-compressed MuPAD kernel serialisation (a
   ``Dom::Matrix`` whose columns are sparse polynomials). That binary format is undocumented,
   so it is not decoded; such a block is refused with :class:`SymbolicMatrixError` unless the
   caller supplies the matrix as expressions (``symbolic={"A": [["0", "1"], ["-K/M", "-DAMP/M"]]}``),
   which are checked against every numeric entry the file does hold;
5. evaluates the matrices at the stored parameter values, or at ``params`` overrides of the
   symbolic parameters (so a fit can rebuild the model at any ``K``, ``DAMP``).

``timestep`` 0 means continuous (``dt=None``).
"""

from __future__ import annotations

import base64
import re
import zlib
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..core.errors import LtpdaError, ShapeError
from ..core.units import unit_str
from ..ssm.model import make_ssm
from . import _mat
from ._expr import entry_names, evaluate
from ._history import param_info
from ._objects import common_info
from ._units import ltpda_unit

__all__ = ["SymbolicMatrixError", "ssm_parts", "ssm_object", "MATRICES"]

MATRICES = ("A", "B", "C", "D")
_CELLS = {"A": ("amats", "states", "states"), "B": ("bmats", "states", "inputs"),
          "C": ("cmats", "outputs", "states"), "D": ("dmats", "outputs", "inputs")}


class SymbolicMatrixError(LtpdaError, ValueError):
    """An LTPDA model whose symbolic (MATLAB ``sym``) matrices were not supplied as expressions."""


_IDENT = re.compile(rb"\x14\x00\x00\x00\x00\x00\x00\x00\x02\x00\x00\x00(.)\x00\x00\x00(.)", re.S)


def sym_identifiers(blk: Any) -> tuple[str, list[str]]:
    """(serialisation text, identifier names found in it) of a decoded MATLAB ``sym``.

    The MuPAD binary is only scanned for its identifier records (a diagnostic for error
    messages); it is never interpreted or evaluated.
    """
    text = ""
    try:
        text = _mat.text(_mat.props(blk).get("s"))
        found = re.search(r'fromString\("([A-Za-z0-9+/=]+)"\)', text)
        raw = zlib.decompress(base64.b64decode(found.group(1))) if found else b""
    except (TypeError, ValueError, zlib.error):
        return text, []
    names = []
    for m in _IDENT.finditer(raw):
        n = m.group(1)[0]
        if m.group(2)[0] == n:
            names.append(raw[m.end():m.end() + n].decode("latin-1"))
    return text, names


def _blocks(value: Any, where: str) -> list[dict[str, Any]]:
    out = []
    for blk in _mat.objects(value):
        bp = _mat.props(blk)
        bname = _mat.text(bp.get("name"))
        ports = []
        for port in _mat.objects(bp.get("ports")):
            pp = _mat.props(port)
            pname = _mat.text(pp.get("name"))
            uo = pp.get("units")
            unit = ltpda_unit(_mat.props(uo) if _mat.opaque(uo) else None, f"{where} port {pname!r} units")
            ports.append({"name": pname, "units": unit, "description": _mat.text(pp.get("description"))})
        out.append({"name": bname, "description": _mat.text(bp.get("description")), "ports": ports})
    return out


def ssm_parts(obj: Any, where: str) -> dict[str, Any]:
    """Everything of an LTPDA ``ssm`` needed to build models: blocks, matrices, parameters."""
    p = _mat.props(obj)
    name = _mat.text(p.get("name"))
    w = f"{where}: ssm {name!r}"
    blocks = {kind: _blocks(p.get(kind), f"{w} {kind}") for kind in ("inputs", "states", "outputs")}
    sizes = {kind: [len(b["ports"]) for b in blocks[kind]] for kind in blocks}
    mats: dict[str, np.ndarray] = {}
    symbolic: dict[str, list[str]] = {}
    for mname, (cell, rows, cols) in _CELLS.items():
        nr, nc = sum(sizes[rows]), sum(sizes[cols])
        full = np.full((nr, nc), np.nan, dtype=object)
        arr = p.get(cell)
        grid = np.asarray(arr, dtype=object) if isinstance(arr, np.ndarray) and arr.dtype == object else None
        if grid is None or grid.size == 0:
            if nr and nc:
                raise ShapeError(f"{w}: {cell} holds no blocks but the model has {nr} x {nc} entries")
            mats[mname] = np.zeros((nr, nc))
            continue
        if grid.shape != (len(sizes[rows]), len(sizes[cols])):
            raise ShapeError(f"{w}: {cell} has {grid.shape} blocks, expected {(len(sizes[rows]), len(sizes[cols]))} "
                             f"({rows} x {cols} blocks)")
        r0 = 0
        for i, ri in enumerate(sizes[rows]):
            c0 = 0
            for j, cj in enumerate(sizes[cols]):
                blk = grid[i, j]
                label = f"{blocks[rows][i]['name']} x {blocks[cols][j]['name']}"
                if _mat.opaque(blk) and _mat.classname(blk) == "sym":
                    text, idents = sym_identifiers(blk)
                    symbolic.setdefault(mname, {})[label] = {"serialisation": text, "identifiers": idents}
                    full[r0:r0 + ri, c0:c0 + cj] = None
                elif _mat.opaque(blk):
                    raise ShapeError(f"{w}: {cell} block {label} is a {_mat.classname(blk)!r} object, "
                                     "expected numbers or sym")
                else:
                    vals = np.asarray(blk)
                    if vals.size == 0:
                        vals = np.zeros((ri, cj))
                    if vals.shape != (ri, cj) or vals.dtype.kind not in "biuf":
                        raise ShapeError(f"{w}: {cell} block {label} has shape {vals.shape} ({vals.dtype}), "
                                         f"expected real ({ri}, {cj})")
                    full[r0:r0 + ri, c0:c0 + cj] = vals.astype(np.float64)
                c0 += cj
            r0 += ri
        mats[mname] = full
    sym_params = param_info(p.get("params"))
    num_params = param_info(p.get("numparams"))
    values: dict[str, float] = {}
    for par in num_params + sym_params:
        v = par["value"]
        if not isinstance(v, (int, float)) or isinstance(v, bool):
            raise ShapeError(f"{w}: parameter {par['key']!r} has the non-numeric value {v!r}")
        values[par["key"]] = float(v)
    for par in sym_params + num_params:
        par["units"] = unit_str(ltpda_unit(par.pop("units_props"), f"{w} parameter {par['key']!r}"))
    ts = _mat.number(p.get("timestep"))
    return {"name": name, "description": _mat.text(p.get("description")), "blocks": blocks, "matrices": mats,
            "symbolic_blocks": symbolic, "symbolic_params": [q["key"] for q in sym_params],
            "numeric_params": [q["key"] for q in num_params], "param_info": sym_params + num_params,
            "values": values, "dt": None if not ts else float(ts), "where": w}


def _supplied(parts: dict[str, Any], symbolic: Mapping[str, Any] | None, values: Mapping[str, float]
              ) -> dict[str, np.ndarray]:
    w = parts["where"]
    out: dict[str, np.ndarray] = {}
    symbolic = dict(symbolic or {})
    unknown = sorted(set(symbolic) - set(MATRICES))
    if unknown:
        raise ShapeError(f"symbolic: unknown matrices {unknown}; expected some of A, B, C, D")
    missing = [m for m in parts["symbolic_blocks"] if m not in symbolic]
    if missing:
        blocks = "; ".join(f"{m} (blocks {', '.join(parts['symbolic_blocks'][m])})" for m in missing)
        known = set(parts["values"])
        seen = sorted({i for m in missing for b in parts["symbolic_blocks"][m].values() for i in b["identifiers"]
                       if i in known})
        shapes = ", ".join(f"{m!r}: {_template(parts['matrices'][m])}" for m in missing)
        raise SymbolicMatrixError(
            f"{w}: {blocks} {'is a' if len(missing) == 1 else 'are'} MATLAB symbolic matri"
            f"{'x' if len(missing) == 1 else 'ces'} in the parameters {', '.join(parts['symbolic_params']) or '-'} "
            f"(numeric parameters: {', '.join(parts['numeric_params']) or '-'}). LTPDA saved "
            f"them as a MuPAD kernel serialisation, which is not decoded (it names the parameters "
            f"{', '.join(seen) or '-'}). Supply them as expressions: "
            f"lp.read_ltpda(path, symbolic={{{shapes}}}) (see docs/ltpda-import.md)")
    for mname, full in parts["matrices"].items():
        if mname not in symbolic:
            out[mname] = np.asarray(full, dtype=np.float64)
            continue
        rows = symbolic[mname]
        if not isinstance(rows, (list, tuple)) or any(not isinstance(r, (list, tuple)) for r in rows):
            raise ShapeError(f"symbolic[{mname!r}]: expected a list of rows of expressions")
        shape = (len(rows), len(rows[0]) if rows else 0)
        if shape != full.shape or any(len(r) != shape[1] for r in rows):
            raise ShapeError(f"symbolic[{mname!r}]: expected {full.shape[0]} rows of {full.shape[1]} entries "
                             f"(the model's {mname}), got {[len(r) for r in rows]}")
        mat = np.empty(full.shape)
        for i, row in enumerate(rows):
            for j, entry in enumerate(row):
                here = f"symbolic[{mname!r}][{i}][{j}]"
                mat[i, j] = evaluate(entry, values, here)
                stored = full[i, j]
                if stored is not None and not (abs(mat[i, j] - stored) <= 1e-12 * max(1.0, abs(stored))):
                    raise ShapeError(f"{here}: {entry!r} = {mat[i, j]!r} at the stored parameters, but the file "
                                     f"holds the number {stored!r} there")
        out[mname] = mat
    return out


def _template(full: np.ndarray) -> str:
    rows = []
    for row in full:
        rows.append("[" + ", ".join("'?'" if v is None else repr(str(float(v))) for v in row) + "]")
    return "[" + ", ".join(rows) + "]"


def check_symbolic(symbolic: Mapping[str, Any] | None, parts: dict[str, Any]) -> None:
    """Every name in the supplied expressions must be a parameter of the model."""
    known = set(parts["values"])
    for mname, rows in (symbolic or {}).items():
        for i, row in enumerate(rows):
            for j, entry in enumerate(row):
                bad = entry_names(entry, f"symbolic[{mname!r}][{i}][{j}]") - known
                if bad:
                    raise ShapeError(f"symbolic[{mname!r}][{i}][{j}]: {entry!r} uses {sorted(bad)}, which are not "
                                     f"parameters of the model ({', '.join(sorted(known))})")


def model_values(parts: dict[str, Any], params: Mapping[str, float] | None) -> dict[str, float]:
    """Stored parameter values with ``params`` overrides (symbolic parameters only)."""
    values = dict(parts["values"])
    for key, val in (params or {}).items():
        if key not in parts["symbolic_params"]:
            raise ShapeError(
                f"params: {key!r} is not a symbolic parameter of {parts['where']} (symbolic: "
                f"{', '.join(parts['symbolic_params']) or '-'}; numeric parameters such as "
                f"{', '.join(parts['numeric_params']) or '-'} are already substituted into the stored matrices)")
        if isinstance(val, bool) or not isinstance(val, (int, float)) or not np.isfinite(val):
            raise ShapeError(f"params[{key!r}]: expected a finite number, got {val!r}")
        values[key] = float(val)
    return values


def ssm_matrices(parts: dict[str, Any], symbolic: Mapping[str, Any] | None, params: Mapping[str, float] | None
                 ) -> tuple[dict[str, np.ndarray], dict[str, float]]:
    """(A, B, C, D by name, parameter values) of the model at ``params``."""
    check_symbolic(symbolic, parts)
    values = model_values(parts, params)
    if params and not parts["symbolic_blocks"] and not symbolic:
        raise ShapeError(f"params: {parts['where']} is numeric; its matrices do not depend on {sorted(params)}")
    return _supplied(parts, symbolic, values), values


def ssm_object(obj: Any, where: str, symbolic: Mapping[str, Any] | None = None,
               params: Mapping[str, float] | None = None) -> tuple[Any, dict[str, Any]]:
    """Convert an LTPDA ``ssm``; see the module docstring."""
    parts = ssm_parts(obj, where)
    info = common_info(obj, where)
    mats, values = ssm_matrices(parts, symbolic, params)
    ports = {kind: [pt for b in parts["blocks"][kind] for pt in b["ports"]] for kind in ("inputs", "states", "outputs")}
    model = make_ssm(
        mats["A"], mats["B"], mats["C"], mats["D"], parts["dt"],
        inputs=[pt["name"] for pt in ports["inputs"]], outputs=[pt["name"] for pt in ports["outputs"]],
        states=[pt["name"] for pt in ports["states"]],
        input_units=[pt["units"] for pt in ports["inputs"]], output_units=[pt["units"] for pt in ports["outputs"]],
        state_units=[pt["units"] for pt in ports["states"]],
        input_descriptions=[pt["description"] for pt in ports["inputs"]],
        output_descriptions=[pt["description"] for pt in ports["outputs"]],
        state_descriptions=[pt["description"] for pt in ports["states"]],
        params=values, name=parts["name"], description=parts["description"])
    info["blocks"] = {kind: [{"name": b["name"], "description": b["description"],
                              "ports": [pt["name"] for pt in b["ports"]]} for b in parts["blocks"][kind]]
                      for kind in parts["blocks"]}
    info["parameters"] = [{k: v for k, v in q.items()} for q in parts["param_info"]]
    info["symbolic_params"] = parts["symbolic_params"]
    info["numeric_params"] = parts["numeric_params"]
    info["symbolic_blocks"] = parts["symbolic_blocks"]
    info["timestep"] = parts["dt"] or 0.0
    return model, info
