"""Safe arithmetic for symbolic matrix entries (``"-K/M"``, ``"sqrt(K)*2"``), never ``eval``.

An entry is parsed with :func:`ast.parse` in ``eval`` mode and every node checked against a
whitelist: numbers, parameter names, ``+ - * / **`` (``^`` is read as power, as in MATLAB),
unary ``+ -`` and calls of :data:`FUNCTIONS`. Anything else (attributes, subscripts, keywords,
lambdas, comparisons...) is refused. The checked tree is evaluated by a small recursive
interpreter on Python floats.
"""

from __future__ import annotations

import ast
import math
from collections.abc import Mapping

from ..core.errors import ShapeError

__all__ = ["FUNCTIONS", "CONSTANTS", "entry_names", "evaluate"]

FUNCTIONS = {"sqrt": math.sqrt, "exp": math.exp, "log": math.log, "sin": math.sin, "cos": math.cos,
             "tan": math.tan, "abs": abs}
CONSTANTS = {"pi": math.pi}
_MAX_LEN = 2000

_BINOPS = {ast.Add: lambda a, b: a + b, ast.Sub: lambda a, b: a - b, ast.Mult: lambda a, b: a * b,
           ast.Div: lambda a, b: a / b, ast.Pow: lambda a, b: a**b, ast.BitXor: lambda a, b: a**b}


def _parse(text: str, where: str) -> ast.AST:
    if not isinstance(text, str):
        raise ShapeError(f"{where}: expected an expression string or a number, got {type(text).__name__}")
    if len(text) > _MAX_LEN:
        raise ShapeError(f"{where}: expression longer than {_MAX_LEN} characters")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise ShapeError(f"{where}: cannot parse {text!r} ({exc.msg})") from None
    for node in ast.walk(tree):
        ok = isinstance(node, (ast.Expression, ast.BinOp, ast.UnaryOp, ast.Name, ast.Load, ast.UAdd, ast.USub,
                               ast.Call)) or type(node) in _BINOPS
        if isinstance(node, ast.Constant):
            ok = isinstance(node.value, (int, float)) and not isinstance(node.value, bool)
        if isinstance(node, ast.Call):
            ok = isinstance(node.func, ast.Name) and node.func.id in FUNCTIONS and not node.keywords \
                and len(node.args) == 1
        if not ok:
            raise ShapeError(f"{where}: {type(node).__name__} is not allowed in {text!r} (numbers, parameter names, "
                             f"+ - * / ** ^ and {', '.join(FUNCTIONS)} only)")
    return tree


def entry_names(text: str | float | int, where: str = "entry") -> set[str]:
    """Parameter names used by an entry (functions and constants excluded)."""
    if isinstance(text, (int, float)) and not isinstance(text, bool):
        return set()
    tree = _parse(text, where)
    called = {n.func.id for n in ast.walk(tree) if isinstance(n, ast.Call)}
    return {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)} - called - set(CONSTANTS)


def evaluate(text: str | float | int, values: Mapping[str, float], where: str = "entry") -> float:
    """Value of an entry at the parameter ``values``.

    Raises
    ------
    ShapeError
        A disallowed construct, an unknown parameter, or a non-finite result.
    """
    if isinstance(text, (int, float)) and not isinstance(text, bool):
        return float(text)
    tree = _parse(text, where)

    def run(node: ast.AST) -> float:
        if isinstance(node, ast.Expression):
            return run(node.body)
        if isinstance(node, ast.Constant):
            return float(node.value)
        if isinstance(node, ast.Name):
            if node.id in values:
                return float(values[node.id])
            if node.id in CONSTANTS:
                return CONSTANTS[node.id]
            raise ShapeError(f"{where}: unknown parameter {node.id!r} in {text!r} (known: {', '.join(sorted(values))})")
        if isinstance(node, ast.UnaryOp):
            v = run(node.operand)
            return -v if isinstance(node.op, ast.USub) else v
        if isinstance(node, ast.BinOp):
            return _BINOPS[type(node.op)](run(node.left), run(node.right))
        if isinstance(node, ast.Call):
            return float(FUNCTIONS[node.func.id](run(node.args[0])))
        raise ShapeError(f"{where}: {type(node).__name__} is not allowed")  # pragma: no cover - checked in _parse

    try:
        out = run(tree)
    except (ZeroDivisionError, OverflowError, ValueError) as exc:
        if isinstance(exc, ShapeError):
            raise
        raise ShapeError(f"{where}: {text!r} cannot be evaluated at {dict(values)} ({exc})") from None
    if isinstance(out, complex) or not math.isfinite(out):
        raise ShapeError(f"{where}: {text!r} is not a finite real number at {dict(values)}")
    return float(out)
