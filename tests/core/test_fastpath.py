"""The cheaper recorded call (issue 15) changes nothing: ids, parameters, bits, errors.

Oracles: the general arithmetic path (``_fast_binary`` and the operators' short road switched off), the generic encoder
(``dumps`` of ``Encoder.encode``), and the node-id recipe :func:`ltpda_py.core.history.node_id`.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import ltpda_py as lp
from ltpda_py.core import arithmetic, operators
from ltpda_py.core.canonical import ArgumentLayout, Encoder, dumps
from ltpda_py.core.history import Node, node_id
from ltpda_py.core.registry import _is_ao

SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                             HealthCheck.function_scoped_fixture])


def _state(obj) -> tuple:
    """Everything an object shows: class, slots (arrays as bytes), history id and parameters."""
    out = [type(obj).__name__]
    for slot in type(obj)._slot_names:
        value = getattr(obj, slot)
        out.append((slot, value.dtype.str, value.tobytes()) if isinstance(value, np.ndarray) else (slot, str(value)))
    out.append((obj.history.node.id, obj.history.node.params_json))
    return tuple(out)


def _both(monkeypatch, fn):
    """``fn()`` through the direct path and through the general path: (state or error) each."""
    def run():
        try:
            with np.errstate(all="ignore"):
                return _state(fn())
        except Exception as exc:  # the same error, word for word
            return (type(exc).__name__, str(exc))

    fast = run()
    with monkeypatch.context() as m:
        m.setattr(arithmetic, "_fast_binary", lambda *a: None)
        m.setattr(operators, "_ON", False)  # the operators' short road (core/operators.py) too
        general = run()
    return fast, general


_UNITS = st.sampled_from(["", "K", "W", "mK", "K", "m s-2"])
_SCALARS = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-2**60, 2**60),
                     st.sampled_from([0, 1, -0.0, 2**53, 2**53 + 1, 2**64, True, 1.5 + 2j, np.float64(2.5)]))


@st.composite
def _series(draw, n: int):
    kind = draw(st.sampled_from(["ts", "ts", "fs", "xy"]))
    y = np.asarray(draw(st.lists(st.floats(-1e6, 1e6), min_size=n, max_size=n)), dtype=float)
    units = draw(_UNITS)
    dy = 0.5 if draw(st.integers(0, 5)) == 0 else None
    name = draw(st.sampled_from(["", "a", "b"]))
    if kind == "ts":
        return lp.TimeSeries(y, fs=draw(st.sampled_from([1.0, 2.0])), t0=draw(st.sampled_from([0.0, 1.0])),
                             units=units, dy=dy, name=name,
                             epoch=draw(st.sampled_from([None, "2020-01-01T00:00:00Z", "2021-01-01T00:00:00Z"])))
    if kind == "fs":
        return lp.FrequencySeries(np.arange(n, dtype=float), y, units=units, dy=dy, name=name)
    return lp.XYData(np.arange(n, dtype=float) * 2.0, y, xunits="s", units=units, dy=dy, name=name)


@SETTINGS
@given(data=st.data(), op=st.sampled_from(["+", "-", "*", "/", "**"]))
def test_direct_path_equals_general_path(monkeypatch, data, op):
    n = data.draw(st.integers(1, 6))
    a = data.draw(_series(n))
    b = data.draw(st.one_of(_series(n), _series(n + 1), _SCALARS, st.just(a)))
    fn = {"+": lambda: a + b, "-": lambda: a - b, "*": lambda: a * b, "/": lambda: a / b, "**": lambda: a ** b}[op]
    rfn = {"+": lambda: b + a, "-": lambda: b - a, "*": lambda: b * a, "/": lambda: b / a, "**": lambda: b ** a}[op]
    fast, general = _both(monkeypatch, fn)
    assert fast == general
    fast, general = _both(monkeypatch, rfn)
    assert fast == general


def test_direct_path_is_taken():
    a = lp.TimeSeries(np.arange(1.0, 5.0), fs=1.0, units="K", name="a")
    b = lp.TimeSeries(np.arange(1.0, 5.0), fs=1.0, units="W", name="b")
    for ufunc, x, y in (("multiply", a, b), ("add", a, a), ("multiply", a, 2.0), ("multiply", 3, a),
                        ("divide", b, a), ("subtract", a, a)):
        assert arithmetic._fast_binary(ufunc, x, y) is not None, ufunc
    assert arithmetic._fast_binary("add", a, b) is None  # K + W: the general path refuses it
    assert arithmetic._fast_binary("add", a, 1.0) is None  # K + 1: the same
    assert arithmetic._fast_binary("power", a, 2.0) is None


_PLAIN = st.one_of(st.none(), st.booleans(), st.integers(-2**70, 2**70), st.floats(), st.text(max_size=8))
_VALUES = st.recursive(_PLAIN, lambda inner: st.one_of(st.lists(inner, max_size=3),
                                                       st.tuples(inner, inner),
                                                       st.dictionaries(st.text("abc", max_size=3), inner, max_size=3)),
                       max_leaves=6)


@SETTINGS
@given(values=st.lists(st.one_of(_VALUES, st.sampled_from(["AO1", "AO2", "AO1b"])), min_size=0, max_size=5),
       names=st.lists(st.text("abcxyz_", min_size=1, max_size=4), min_size=5, max_size=5, unique=True))
def test_argument_json_equals_generic_encoder(values, names):
    """Direct JSON text == dumps of the generic encoding; inputs found in the same order."""
    ao1 = lp.TimeSeries([1.0, 2.0], fs=1.0, name="x")
    ao1b = (ao1 * 2.0).with_name("x")
    ao2 = ao1b * 1.0
    ao1b_again = (ao1 * 2.0).with_name("x")  # another node object with the same id as ao1b
    objects = {"AO1": ao1, "AO2": ao2, "AO1b": ao1b}
    values = [objects.get(v, v) if isinstance(v, str) else v for v in values] + [ao1b_again]
    keys = names[: len(values)] if len(values) <= 5 else names + [f"k{i}" for i in range(len(values) - 5)]
    wheres = {k: f"op({k}=...)" for k in keys}
    generic = Encoder(_is_ao)
    canon = {k: generic.encode(v, wheres[k])[0] for k, v in zip(keys, values, strict=True)}
    direct = Encoder(_is_ao)
    text = direct.encode_arguments(dict(zip(keys, values, strict=True)), ArgumentLayout(tuple(keys), wheres))
    assert text == dumps(canon)
    assert [id(o) for o in direct.inputs] == [id(o) for o in generic.inputs]


def test_json_of_special_floats_and_strings():
    enc = Encoder(_is_ao)
    args = {"a": math.nan, "b": -math.inf, "c": -0.0, "d": "é\n\"", "e": 10**30, "f": 1e-310}
    text = enc.encode_arguments(dict(args), ArgumentLayout(tuple(args), {k: k for k in args}))
    assert text == dumps({k: Encoder(_is_ao).encode(v, k)[0] for k, v in args.items()})
    assert '"a":{"$float":"nan"}' in text and '"c":-0.0' in text


def test_lazy_id_equals_recipe_and_needs_no_recursion():
    leaf = lp.TimeSeries(np.arange(3.0), fs=1.0, name="leaf")
    x = leaf
    for _ in range(3000):  # deeper than the recursion limit; no id is computed on the way
        x = x * 1.0
    assert x.history.node._id is None
    node = x.history.node
    assert node.id == node_id(node.op, node.version, node.params_json,
                              tuple((p.id, s) for p, s in node.inputs))
    assert len({n.id for n in x.history}) == 3001


def test_stored_id_still_checked():
    from ltpda_py.core.errors import TamperError

    leaf = lp.TimeSeries(np.arange(3.0), fs=1.0).history.node
    good = Node("core.ufunc", 1, '{"a":{"$in":0}}', ((leaf, None),))
    assert Node("core.ufunc", 1, '{"a":{"$in":0}}', ((leaf, None),), id=good.id).id == good.id
    with pytest.raises(TamperError, match="does not match"):
        Node("core.ufunc", 1, '{"a":{"$in":1}}', ((leaf, None),), id=good.id)


def test_same_computation_twice_is_one_input():
    a = lp.TimeSeries(np.arange(3.0), fs=1.0, name="a")
    out = (a * 2.0) + (a * 2.0)
    assert out.history.node.params_json == '{"a":{"$in":0},"b":{"$in":0},"ufunc":"add"}'
    assert len(out.history.node.inputs) == 1
