"""A small, safe arithmetic expression language for fit models (the traceable stand-in for
LTPDA's MATLAB function strings in ``xfit``).

A model is recorded in history as its *text*, e.g. ``"A*exp(-t/tau) + c"``, never as code.
The text is

1. parsed with :func:`ast.parse` in ``eval`` mode, and every node checked against a short
   whitelist: numbers (real, and imaginary literals such as ``1j``), names, ``+ - * / **``,
   unary ``+ -`` and calls of the functions in :data:`FUNCTIONS` (no attributes, subscripts,
   keywords, comparisons, lambdas...). Anything else is refused with a :class:`ShapeError`
   that names the construct;
2. compiled into a tree of plain tuples, evaluated by a recursive numpy interpreter — never
   by :func:`eval` — in forward-mode automatic differentiation: every node returns its value
   and its exact derivative with respect to each parameter, so fits get analytic Jacobians;
3. checked for units: each parameter has a unit, the axis variable (``t``, ``f`` or ``x``)
   has the data's axis unit, sums need equal units, function arguments must be
   dimensionless, a dimensioned base needs a constant exponent that is a simple fraction
   (denominator at most 1000: ``t**2``, ``t**0.5``, ``f**(1/3)``; ``t**1.0004`` is refused,
   not rounded); the result must be in the data's unit. A conversion factor other than 1 is
   refused (give the parameter in the axis's unit), never silently applied.

The names ``pi`` and ``e`` are constants; every other name that is not the axis variable is
a parameter.
"""

from __future__ import annotations

import ast
from fractions import Fraction
from typing import Any

import astropy.units as u
import numpy as np

from ..core.errors import ShapeError, UnitError
from ..core.units import DIMENSIONLESS, parse_unit, unit_div, unit_mul, unit_pow, unit_str

__all__ = ["Expression", "FUNCTIONS", "parse"]

_MAX_LEN = 4000
_MAX_DEPTH = 60


def _d_abs(a: np.ndarray) -> np.ndarray:
    mag = np.abs(a)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(mag > 0, np.conj(a) / np.where(mag > 0, mag, 1.0), 0.0)


#: Allowed functions: name -> (value, derivative d f / d a as a function of a).
FUNCTIONS: dict[str, tuple[Any, Any]] = {
    "exp": (np.exp, np.exp),
    "log": (np.log, lambda a: 1.0 / a),
    "log10": (np.log10, lambda a: 1.0 / (a * np.log(10.0))),
    "sqrt": (np.sqrt, lambda a: 0.5 / np.sqrt(a)),
    "sin": (np.sin, np.cos),
    "cos": (np.cos, lambda a: -np.sin(a)),
    "tan": (np.tan, lambda a: 1.0 / np.cos(a) ** 2),
    "arctan": (np.arctan, lambda a: 1.0 / (1.0 + a * a)),
    "sinh": (np.sinh, np.cosh),
    "cosh": (np.cosh, np.sinh),
    "tanh": (np.tanh, lambda a: 1.0 - np.tanh(a) ** 2),
    "abs": (np.abs, None),  # real-parameter derivative Re(conj(a) da) / |a|, see _call
}
_CONSTANTS = {"pi": np.float64(np.pi), "e": np.float64(np.e)}
_BINOPS = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.Pow: "**"}


class Expression:
    """A parsed model expression.

    Attributes
    ----------
    text : str
        The source text (what history records).
    variable : str
        The axis variable name.
    params : tuple of str
        Parameter names in order of first appearance.
    """

    __slots__ = ("_tree", "params", "text", "variable")

    def __init__(self, text: str, variable: str, tree: Any, params: tuple[str, ...]) -> None:
        self.text, self.variable, self._tree, self.params = text, variable, tree, params

    # ---------------------------------------------------------------- evaluation
    def evaluate(self, values: dict[str, float], x: np.ndarray, *, jacobian: bool = False) -> Any:
        """The model at ``x`` (and, with ``jacobian``, ``d model / d p`` of shape (k, n)).

        ``values`` maps every parameter name to a float; the Jacobian rows follow
        :attr:`params`.
        """
        x = np.asarray(x, dtype=np.float64)
        if not jacobian:  # parameters may be arrays (e.g. (m, 1) for m parameter vectors at once)
            env = {name: np.asarray(values[name], dtype=np.float64) for name in self.params}
            with np.errstate(all="ignore"):
                v, _ = _eval(self._tree, env, x, {}, 0)
                shape = np.broadcast_shapes(np.shape(v), x.shape, *(np.shape(a) for a in env.values()))
                return np.array(np.broadcast_to(v, shape))
        env = {name: np.float64(values[name]) for name in self.params}
        index = {name: i for i, name in enumerate(self.params)}
        with np.errstate(all="ignore"):
            v, d = _eval(self._tree, env, x, index, len(self.params))
            v = np.broadcast_to(np.asarray(v), x.shape)
            jac = np.zeros((len(self.params),) + x.shape, dtype=np.result_type(v, np.float64))
            if d is not None:
                jac = jac + np.broadcast_to(d, jac.shape)
            return np.array(v), jac

    def bind(self, free: tuple[str, ...], fixed: dict[str, float]) -> Any:
        """``f(p, x, jacobian=False)`` of the free parameter vector ``p`` (order ``free``),
        the other parameters held at ``fixed``; Jacobian rows follow ``free``. A 2-D ``p``
        (one parameter vector per row) gives one model row per vector."""
        rows = [self.params.index(name) for name in free]

        def call(p: np.ndarray, x: np.ndarray, jacobian: bool = False) -> Any:
            p = np.asarray(p, dtype=np.float64)
            if p.ndim == 2:  # a batch of parameter vectors (rows): result (m, n), no Jacobian
                values = {**fixed, **{name: p[:, i : i + 1] for i, name in enumerate(free)}}
                return self.evaluate(values, x)
            values = {**fixed, **dict(zip(free, p))}
            if not jacobian:
                return self.evaluate(values, x)
            v, jac = self.evaluate(values, x, jacobian=True)
            return v, jac[rows]

        return call

    # ---------------------------------------------------------------- units
    def units(self, param_units: dict[str, u.UnitBase], axis_unit: u.UnitBase) -> u.UnitBase:
        """The unit of the expression, or a :class:`UnitError` naming the offending term."""
        return _unit(self._tree, param_units, axis_unit, self.text)


def parse(text: Any, variable: str, argument: str = "model") -> Expression:
    """Parse and check a model expression over parameters and the axis ``variable``.

    Raises
    ------
    ShapeError
        Not a string, too long, a syntax error, or a construct outside the language.
    """
    if not isinstance(text, str) or not text.strip():
        raise ShapeError(f"{argument}: expected a model expression string such as 'a*{variable} + b', got {text!r}")
    if len(text) > _MAX_LEN:
        raise ShapeError(f"{argument}: expression longer than {_MAX_LEN} characters")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise ShapeError(f"{argument}: syntax error in {text!r}: {exc.msg}") from None
    params: list[str] = []
    compiled = _compile(tree.body, variable, params, argument, text, 0)
    return Expression(text, variable, compiled, tuple(params))


def _compile(node: ast.AST, var: str, params: list[str], argument: str, text: str, depth: int) -> Any:
    if depth > _MAX_DEPTH:
        raise ShapeError(f"{argument}: expression nested deeper than {_MAX_DEPTH} levels")
    rec = lambda n: _compile(n, var, params, argument, text, depth + 1)  # noqa: E731
    if isinstance(node, ast.Constant) and type(node.value) in (int, float, complex):
        try:
            value = np.complex128(node.value) if isinstance(node.value, complex) else np.float64(node.value)
        except OverflowError:
            raise ShapeError(f"{argument}: number {node.value!r} is too large") from None
        return ("num", value)
    if isinstance(node, ast.Name):
        if node.id == var or node.id == "x":
            return ("var",)
        if node.id in _CONSTANTS:
            return ("num", _CONSTANTS[node.id])
        if node.id in FUNCTIONS:
            raise ShapeError(f"{argument}: {node.id!r} is a function; call it as {node.id}(...)")
        if node.id not in params:
            params.append(node.id)
        return ("par", node.id)
    if isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
        return ("bin", _BINOPS[type(node.op)], rec(node.left), rec(node.right))
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        inner = rec(node.operand)
        return ("neg", inner) if isinstance(node.op, ast.USub) else inner
    if isinstance(node, ast.Call):
        name = node.func.id if isinstance(node.func, ast.Name) else None
        if name not in FUNCTIONS:
            raise ShapeError(f"{argument}: unknown function in {text!r}; allowed: {', '.join(sorted(FUNCTIONS))}")
        if node.keywords or len(node.args) != 1:
            raise ShapeError(f"{argument}: {name}() takes exactly one positional argument")
        return ("call", name, rec(node.args[0]))
    what = type(node).__name__
    raise ShapeError(f"{argument}: {what} is not allowed in a model expression ({text!r}); use numbers, parameter "
                     f"names, {var}, + - * / ** and {', '.join(sorted(FUNCTIONS))}")


def _eval(node: Any, env: dict[str, float], x: np.ndarray, index: dict[str, int], k: int) -> tuple[Any, Any]:
    """(value, derivative or None) of ``node``; derivatives have a leading axis of length k."""
    kind = node[0]
    if kind == "num":
        return node[1], None
    if kind == "var":
        return x, None
    if kind == "par":
        name = node[1]
        if not index:
            return env[name], None
        d = np.zeros(k)
        d[index[name]] = 1.0
        return env[name], d.reshape((k,) + (1,) * x.ndim)
    if kind == "neg":
        v, d = _eval(node[1], env, x, index, k)
        return -v, None if d is None else -d
    if kind == "call":
        fn, dfn = FUNCTIONS[node[1]]
        a, da = _eval(node[2], env, x, index, k)
        v = fn(a)
        if da is None:
            return v, None
        if node[1] == "abs":
            return v, np.real(_d_abs(a) * da)
        return v, dfn(a) * da
    op = node[1]
    a, da = _eval(node[2], env, x, index, k)
    b, db = _eval(node[3], env, x, index, k)
    if op == "+":
        return a + b, _add(da, db)
    if op == "-":
        return a - b, _add(da, None if db is None else -db)
    if op == "*":
        return a * b, _add(None if da is None else da * b, None if db is None else a * db)
    if op == "/":
        v = a / b
        return v, _add(None if da is None else da / b, None if db is None else -v * db / b)
    v = a**b  # "**"
    t1 = None if da is None else b * a ** (b - 1) * da
    t2 = None if db is None else v * np.log(a) * db
    return v, _add(t1, t2)


def _add(a: Any, b: Any) -> Any:
    if a is None:
        return b
    if b is None:
        return a
    return a + b


def _const_value(node: Any) -> float | complex | None:
    """The value of a subtree without parameters or the axis variable, else None."""
    if node[0] == "num":
        return node[1]
    if node[0] in ("var", "par"):
        return None
    if node[0] == "neg":
        v = _const_value(node[1])
        return None if v is None else -v
    if node[0] == "call":
        v = _const_value(node[2])
        return None if v is None else FUNCTIONS[node[1]][0](v)
    a, b = _const_value(node[2]), _const_value(node[3])
    if a is None or b is None:
        return None
    op = node[1]
    try:
        if op == "+":
            return a + b
        if op == "-":
            return a - b
        if op == "*":
            return a * b
        return a / b if op == "/" else a**b
    except (ZeroDivisionError, OverflowError):
        return None


def _is_dimensionless(unit: u.UnitBase) -> bool:
    return unit == DIMENSIONLESS or (unit.physical_type == "dimensionless" and unit.decompose().scale == 1.0)


def _show(unit: u.UnitBase) -> str:
    return f"[{unit_str(unit) or '1'}]"


def _unit(node: Any, pu: dict[str, u.UnitBase], axis: u.UnitBase, text: str) -> u.UnitBase:
    kind = node[0]
    if kind == "num":
        return DIMENSIONLESS
    if kind == "var":
        return axis
    if kind == "par":
        return pu.get(node[1], DIMENSIONLESS)
    if kind == "neg":
        return _unit(node[1], pu, axis, text)
    if kind == "call":
        inner = _unit(node[2], pu, axis, text)
        if node[1] == "abs":
            return inner
        if node[1] == "sqrt":
            return unit_pow(inner, Fraction(1, 2))
        if not _is_dimensionless(inner):
            raise UnitError(f"model {text!r}: the argument of {node[1]}() is in {_show(inner)}; it must be "
                            "dimensionless (check the parameter units)")
        return DIMENSIONLESS
    op = node[1]
    ua, ub = _unit(node[2], pu, axis, text), _unit(node[3], pu, axis, text)
    if op in ("+", "-"):
        if ua == ub or (_is_dimensionless(ua) and _is_dimensionless(ub)):
            return ua
        if ua.is_equivalent(ub) and float(ua.to(ub)) == 1.0:
            return ua
        raise UnitError(f"model {text!r}: cannot {'add' if op == '+' else 'subtract'} {_show(ua)} and {_show(ub)} "
                        "(terms of a sum need the same unit; give the parameters matching units)")
    if op == "*":
        return unit_mul(ua, ub)
    if op == "/":
        return unit_div(ua, ub)
    if not _is_dimensionless(ub):
        raise UnitError(f"model {text!r}: an exponent must be dimensionless, got {_show(ub)}")
    if _is_dimensionless(ua):
        return DIMENSIONLESS
    p = _const_value(node[3])
    if p is None or isinstance(p, complex) or not np.isfinite(p):
        raise UnitError(f"model {text!r}: a base in {_show(ua)} needs a constant real exponent")
    return unit_pow(ua, _exact_exponent(p, ua, text))


def _exact_exponent(p: Any, base: u.UnitBase, text: str) -> Fraction:
    """The exponent of a dimensioned base as an exact fraction with denominator <= 1000, when
    the float ``p`` is exactly that fraction's nearest float (``2``, ``0.5``, ``1/3``, ``0.1``);
    anything else (``1.0004``) is refused, never rounded to a nearby fraction."""
    exact = Fraction(float(p))
    q = exact.limit_denominator(1000)
    if q != exact and float(q) != float(p):
        raise UnitError(f"model {text!r}: a base in {_show(base)} needs an exponent that is a fraction with a "
                        f"denominator of at most 1000 (such as 2, 1/2, 1/3), got {float(p)!r}; its unit would "
                        "not be exact")
    return q


def check_units(expr: Expression, param_units: dict[str, Any], axis_unit: u.UnitBase, data_unit: u.UnitBase,
                argument: str = "model") -> dict[str, u.UnitBase]:
    """Parse the parameter units and check that ``expr`` is in ``data_unit``; returns the units.

    Raises
    ------
    UnitError
        A unit that does not parse, a unit for an unknown parameter, or a model whose unit is
        not the data's (the message gives both).
    """
    given = dict(param_units or {})
    unknown = sorted(set(given) - set(expr.params))
    if unknown:
        raise UnitError(f"units: no parameter {unknown} in {argument} {expr.text!r}; parameters: {list(expr.params)}")
    pu = {name: parse_unit(given.get(name), f"units[{name!r}]") for name in expr.params}
    got = expr.units(pu, axis_unit)
    same = got == data_unit or (got.is_equivalent(data_unit) and float(got.to(data_unit)) == 1.0)
    if not same:
        raise UnitError(f"{argument}: {expr.text!r} is in {_show(got)} but the data are in {_show(data_unit)} "
                        "(give each parameter its unit with units={...})")
    return pu
