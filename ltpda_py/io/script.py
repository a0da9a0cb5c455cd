"""Export a history as a stand-alone Python script (LTPDA's ``type``/``hist2m``).

The script calls the public API once per history node, parents first, with the node's full
recorded parameters, so running it rebuilds the object bit-identically. Literal arrays are
inlined (exact: Python float ``repr`` round-trips) up to ``inline_limit`` elements; larger ones
are read from the saved file with :func:`ltpda_py.io.read_blob`, which checks their hash.
Variable names come from object names or node ids, never from timestamps.

Nothing read from a file is pasted into the script as text: every value is validated (a
number, a string, a unit, a fraction of two integers, a blob id, an input index...) and
written as the ``repr`` of the validated Python value, so a crafted file cannot make the
exported script run code; an invalid value is a :class:`~ltpda_py.TamperError`.
"""

from __future__ import annotations

import inspect
import keyword
import re
import struct
import unicodedata
from typing import Any

import numpy as np

from ..core.canonical import nonfinite_float
from ..core.errors import HistoryError, TamperError
from ..core.history import History, Node
from ..core.registry import lookup

__all__ = ["history_script"]


def _ident(text: str) -> str:
    """A Python identifier for ``text``, spelt as Python reads it: NFKC-normalised first (the
    parser folds ``µ`` (micro sign) and ``μ`` into one name, ``ﬁ`` into ``fi``), then every
    character that cannot continue an identifier (``²`` after folding is ``2``; ``⁄``, ``-``)
    becomes ``_``."""
    norm = unicodedata.normalize("NFKC", text)
    out = "".join(c if ("_" + c).isidentifier() else "_" for c in norm).strip("_") or "obj"
    if not out.isidentifier():  # a leading digit (or a character valid only inside a name)
        out = "v_" + out
    if not out.isidentifier():
        out = "obj"
    return out + "_" if keyword.iskeyword(out) else out


#: names the script itself uses: modules it imports and the builtins it calls (a variable of
#: that name would shadow them)
_RESERVED = frozenset({"np", "lp", "u", "Fraction", "float", "complex", "struct"})


_NONFINITE = {"nan": "float('nan')", "inf": "float('inf')", "-inf": "float('-inf')"}
_BLOB_ID = re.compile(r"^[0-9a-f]{40}$")


def _num(x: Any) -> str:
    """Source of a plain value: bool, None, int, float, complex or str (``repr``, exact)."""
    if isinstance(x, float) and not np.isfinite(x):
        return _NONFINITE[repr(x)]
    if isinstance(x, complex):
        return f"complex({_num(x.real)}, {_num(x.imag)})"
    if x is None or isinstance(x, (bool, int, float, str)):
        return repr(x)
    raise TamperError(f"history parameter value of type {type(x).__name__} cannot be written to a script")


def _odd_nan(arr: np.ndarray) -> bool:
    """True if a float or complex array holds a NaN other than the one ``float('nan')`` gives
    (a negative NaN, or one with a payload), which the script's literals cannot spell."""
    if arr.dtype.kind not in "fc":
        return False
    parts = np.ascontiguousarray(arr).reshape(-1)
    parts = parts.view(arr.real.dtype) if arr.dtype.kind == "c" else parts
    nan = np.isnan(parts)
    if not nan.any():
        return False
    canonical = np.array(float("nan"), dtype=parts.dtype).tobytes()
    return any(x.tobytes() != canonical for x in parts[nan])


def _nested(values: Any) -> str:
    if isinstance(values, list):
        return "[" + ", ".join(_nested(v) for v in values) + "]"
    return _num(values)


class _Writer:
    def __init__(self, blob_file: str | None, inline_limit: int) -> None:
        self.blob_file = blob_file
        self.inline_limit = inline_limit
        self.imports: set[str] = set()

    def array(self, arr: np.ndarray, bid: str) -> str:
        if arr.size > self.inline_limit and self.blob_file:
            return f"lp.io.read_blob({self.blob_file!r}, {bid!r})"
        if arr.size == 0:
            return f"np.zeros({arr.shape!r}, dtype={arr.dtype.str!r})"
        if _odd_nan(arr):  # repr spells every NaN float('nan'): the bytes themselves, exactly
            raw = np.ascontiguousarray(arr).tobytes().hex()
            return f"np.frombuffer(bytes.fromhex({raw!r}), dtype={arr.dtype.str!r}).reshape({arr.shape!r})"
        return f"np.array({_nested(arr.tolist())}, dtype={arr.dtype.str!r})"

    def value(self, canon: Any, inputs: list[str], node: Node) -> str:
        if isinstance(canon, list):
            return "[" + ", ".join(self.value(v, inputs, node) for v in canon) + "]"
        if isinstance(canon, dict):
            if len(canon) == 1:
                ((key, val),) = canon.items()
                if key.startswith("$"):
                    return self.tag(key, val, inputs, node)
            return "{" + ", ".join(f"{str(k)!r}: {self.value(v, inputs, node)}" for k, v in canon.items()) + "}"
        return _num(canon)

    def tag(self, key: str, val: Any, inputs: list[str], node: Node) -> str:
        bad = TamperError(f"history node {node.id[:12]} ({node.op}): invalid {key} value {str(val)[:60]!r}; "
                          "the file was crafted or edited")
        if key == "$in":
            if isinstance(val, bool) or not isinstance(val, int) or not 0 <= val < len(inputs):
                raise bad
            return inputs[val]
        if key == "$blob":
            if not isinstance(val, str) or not _BLOB_ID.match(val) or val not in node.blobs:
                raise bad
            return self.array(node.blobs[val], val)
        if key == "$float":
            if not isinstance(val, str):
                raise bad
            if val in _NONFINITE:
                return _NONFINITE[val]
            try:
                x = nonfinite_float(val)
            except HistoryError:
                raise bad from None
            # a NaN other than float('nan') (sign or payload): its 64 bits, exactly
            self.imports.add("import struct")
            return f"struct.unpack('>d', bytes.fromhex({struct.pack('>d', x).hex()!r}))[0]"
        if key == "$complex":
            if not isinstance(val, list) or len(val) != 2:
                raise bad
            return f"complex({self.value(val[0], inputs, node)}, {self.value(val[1], inputs, node)})"
        if key == "$unit":
            if not isinstance(val, str):
                raise bad
            self.imports.add("import astropy.units as u")
            return f"u.Unit({val!r})" if val else "u.dimensionless_unscaled"
        if key == "$fraction":
            if (not isinstance(val, list) or len(val) != 2
                    or any(isinstance(v, bool) or not isinstance(v, int) for v in val) or val[1] == 0):
                raise bad
            self.imports.add("from fractions import Fraction")
            return f"Fraction({int(val[0])!r}, {int(val[1])!r})"
        if key == "$tuple":
            if not isinstance(val, list):
                raise bad
            items = [self.value(v, inputs, node) for v in val]
            return "(" + ", ".join(items) + ("," if len(items) == 1 else "") + ")"
        raise TamperError(f"history node {node.id[:12]} ({node.op}): unknown tag {key!r}")


def _call_arguments(sig: inspect.Signature, params: dict[str, Any], render: Any) -> list[str]:
    """Source of the call arguments: positional where the signature needs it, else keywords."""
    kinds = [p.kind for p in sig.parameters.values()]
    has_varargs = inspect.Parameter.VAR_POSITIONAL in kinds
    out: list[str] = []
    for pname, param in sig.parameters.items():
        if pname not in params:
            continue
        value = params[pname]
        if param.kind is param.VAR_POSITIONAL:
            items = value["$tuple"] if isinstance(value, dict) and "$tuple" in value else value
            out.extend(render(v) for v in items)
        elif param.kind is param.POSITIONAL_ONLY or (param.kind is param.POSITIONAL_OR_KEYWORD and has_varargs):
            out.append(render(value))
        else:
            out.append(f"{pname}={render(value)}")
    return out


def _ref(var: str, selector: Any) -> str:
    if selector is not None and (isinstance(selector, bool) or not isinstance(selector, (str, int))):
        raise TamperError(f"output selector {str(selector)[:60]!r} is not a member name or index")
    return var if selector is None else f"{var}[{selector!r}]"


def history_script(hist: History, *, name: str | None = None, blob_file: str | None = None,
                   inline_limit: int = 100_000) -> str:
    """Python source that rebuilds the object whose history is ``hist``.

    Parameters
    ----------
    hist : History
        The history to export.
    name : str, optional
        Variable name of the final object in the script.
    blob_file : str, optional
        netCDF file holding large literal arrays (defaults to the file the object was loaded
        from, if any); arrays with at most ``inline_limit`` elements are inlined.
    inline_limit : int
        Largest literal array (elements) written into the script itself.

    Raises
    ------
    UnknownOperationError
        If the history uses an operation this installation does not know.
    """
    writer = _Writer(blob_file or hist.source, inline_limit)
    nodes = hist.nodes()
    names: dict[str, str] = {}
    used: set[str] = set(_RESERVED)
    body: list[str] = []
    for node in nodes:
        spec = lookup(node.op, node.version)
        inputs = [_ref(names[p.id], sel) for p, sel in node.inputs]
        params = node.params
        if not isinstance(params, dict) or set(params) != set(spec.signature.parameters):
            raise TamperError(f"history node {node.id[:12]} ({node.op} v{node.version}): recorded parameters "
                              f"{sorted(params) if isinstance(params, dict) else params!r} are not those of the "
                              f"operation {sorted(spec.signature.parameters)}")
        args = _call_arguments(spec.signature, params, lambda v, i=inputs, n=node: writer.value(v, i, n))
        given = params.get("name")
        label = given if isinstance(given, str) and given else node.op.split(".")[-1]
        var = _ident(label)
        if var in used:
            var = f"{var}_{node.id[:8]}"
        used.add(var)
        names[node.id] = var
        body.append(f"# {node.op} v{node.version}  node {node.id}")
        body.append(f"{var} = {spec.public_path}({', '.join(args)})")
    final = _ident(name) if name else "result"
    if final in _RESERVED:
        final += "_"
    body.append(f"{final} = {_ref(names[hist.node.id], hist.selector)}")
    # the script proves it rebuilt the same object: the same content id of the final node
    body.append(f"assert {final}.history.id == {hist.node.id!r}, 'the script rebuilt a different object'")
    header = [
        '"""Rebuilds an ltpda_py analysis object from its history (generated by ltpda_py).',
        "",
        f"Final node: {hist.node.id} ({hist.node.op}); {len(nodes)} nodes.",
        'Run it with Python; the object is in the variable named at the end."""',
        "",
        "import numpy as np",
        *sorted(writer.imports),
        "",
        "import ltpda_py as lp",
        "",
    ]
    return "\n".join(header + body) + "\n"
