"""Temporary elision (core/elision.py): results reuse only buffers that nobody can observe.

Oracles: numpy's own expression (same bits), byte snapshots of every object a user holds
(taken before, compared after), node ids with elision switched off, and replay.
"""

from __future__ import annotations

import functools
import hashlib
import operator
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import ltpda_py as lp
from ltpda_py.core import arithmetic, elision, fusion, operators
from ltpda_py.core.buffers import is_locked

N = 40_000  # 320 kB of float64: above elision.MIN_BYTES
pytestmark = pytest.mark.skipif(not elision.enabled(), reason="no temporary elision on this interpreter")


@pytest.fixture(autouse=True)
def _no_fusion(monkeypatch):
    """These tests are about the buffers of the operator-by-operator path: fused chains
    (core/fusion.py, tests/core/test_fusion.py) would leave no temporary to reuse."""
    monkeypatch.setattr(fusion, "_ON", False)


@pytest.fixture
def into_calls(monkeypatch):
    """Count the results written into a reused buffer."""
    calls = []
    real = arithmetic._into

    def spy(fn, ya, yb, buf):
        calls.append(id(buf))  # not buf itself: a reference would make it observable
        return real(fn, ya, yb, buf)

    monkeypatch.setattr(arithmetic, "_into", spy)
    return calls


def _series(seed: int = 0, n: int = N, **kw) -> lp.TimeSeries:
    y = np.random.default_rng(seed).standard_normal(n)
    return lp.TimeSeries(y, fs=10.0, units=kw.pop("units", ""), name=kw.pop("name", "ts"), **kw)


def _digest(obj) -> str:
    return hashlib.sha256(b"".join(a.tobytes() for a in obj._data_arrays().values())).hexdigest()


def test_chain_same_bits_as_numpy_and_reuses_buffers(into_calls):
    ts = _series()
    y = np.array(ts.y)
    out = ((ts * 2.0 + 1.0) * ts) - 3.0
    assert out.y.tobytes() == (((y * 2.0 + 1.0) * y) - 3.0).tobytes()
    assert len(into_calls) == 3  # numpy too elides three of the four temporaries
    assert lp.replay(out).y.tobytes() == out.y.tobytes()


def test_reused_result_is_locked(into_calls):
    ts = _series()
    out = (ts * 2.0) + 1.0
    assert len(into_calls) == 1
    assert not out.y.flags.writeable and is_locked(out.y)
    with pytest.raises(ValueError):
        out.y.setflags(write=True)
    with pytest.raises(ValueError):
        out.y[0] = 1.0


def test_same_node_ids_with_and_without_elision(monkeypatch, into_calls):
    ts, other = _series(1), _series(2, name="o")

    def chain():
        return ((2.0 - (ts * other + 1.0)) / 4.0 * ts) - (other * 3.0)

    with_elision = chain()
    assert len(into_calls) > 0
    monkeypatch.setattr(operators, "_ELIDE", False)
    n = len(into_calls)
    without = chain()
    assert len(into_calls) == n
    assert with_elision.y.tobytes() == without.y.tobytes()
    assert [node.id for node in with_elision.history] == [node.id for node in without.history]


def test_named_intermediates_are_never_written(into_calls):
    ts = _series()
    x = ts * 2.0
    before = _digest(x)
    z = x + 1.0
    w = 1.0 - x
    assert _digest(x) == before and len(into_calls) == 0
    assert z.y.tobytes() == (np.array(x.y) + 1.0).tobytes() and w.y.tobytes() == (1.0 - np.array(x.y)).tobytes()


def test_held_by_containers_and_c_callers_never_written(into_calls):
    ts = _series()
    held = [ts * 2.0]
    box = {"k": ts * 3.0}
    objs = np.empty(2, dtype=object)
    objs[0], objs[1] = ts * 4.0, ts * 5.0
    part = functools.partial(operator.add, ts * 6.0)
    digests = [_digest(o) for o in (held[0], box["k"], objs[0], objs[1], part.args[0])]
    held[0] + 1.0
    box["k"] + 1.0
    objs + 1.0  # numpy calls each element's __add__ from C with borrowed references
    (objs * 1.0) + 1.0
    part(1.0)
    functools.reduce(operator.add, [ts * 7.0, 1.0, 2.0])
    sum([ts * 8.0, ts * 9.0])
    assert [_digest(o) for o in (held[0], box["k"], objs[0], objs[1], part.args[0])] == digests


def test_views_and_shared_buffers_never_written(into_calls):
    ts = _series()
    x = ts * 2.0
    renamed = x.with_name("r")  # shares x's buffer
    view = x.y[:]
    del x
    snapshot = np.array(view)
    renamed + 1.0
    (renamed * 1.0) + 1.0  # a fresh temporary: may be reused, renamed's buffer not
    assert np.array_equal(view, snapshot) and renamed.y.tobytes() == snapshot.tobytes()


def test_result_cache_objects_never_written(tmp_path, into_calls):
    from ltpda_py.exec import ResultCache, using_cache

    ts = _series()
    with using_cache(ResultCache(tmp_path, min_seconds=0.0)) as cache:
        first = ((ts * 2.0 + 1.0) * ts) - 3.0
        digest = _digest(first)
        again = ((ts * 2.0 + 1.0) * ts) - 3.0
        assert cache.hits >= 1
    assert _digest(first) == digest and _digest(again) == digest


def test_uncertainty_complex_and_small_series_are_not_reused(into_calls):
    ts = _series()
    (ts.with_name("n") * 1.0 + lp.TimeSeries(np.zeros(N), fs=10.0, dy=0.1)) + 1.0  # dy: general path
    c = lp.TimeSeries(np.ones(N) * (1 + 2j), fs=10.0)
    (c * 2.0) + 1.0  # complex: numpy's loops for in-place complex may differ
    small = _series(n=100)
    (small * 2.0) + 1.0
    assert len(into_calls) == 0


_OPS = st.sampled_from(["+", "-", "*", "/"])
_LEAVES = st.sampled_from(["a", "b", "2.5", "-1.0", "3", "0.5"])


@st.composite
def _expressions(draw, depth: int = 3) -> str:
    if depth == 0 or draw(st.booleans()):
        return draw(_LEAVES)
    return f"({draw(_expressions(depth - 1))} {draw(_OPS)} {draw(_expressions(depth - 1))})"


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(expr=_expressions(), seed=st.integers(0, 2**16))
def test_random_expressions_same_bits_and_inputs_untouched(expr, seed):
    """Any expression of series and numbers gives numpy's bits; no operand changes."""
    if "a" not in expr and "b" not in expr:
        expr = f"({expr} * a)"
    rng = np.random.default_rng(seed)
    ya, yb = rng.standard_normal(N), rng.standard_normal(N) + 3.0
    a = lp.TimeSeries(ya, fs=1.0, name="a")
    b = lp.TimeSeries(yb, fs=1.0, name="b")
    held = a * 1.0  # a user-held result of the library (a locked owner array)
    digests = [_digest(o) for o in (a, b, held)]
    code = compile(expr, "<expr>", "eval")
    with np.errstate(all="ignore"):
        try:
            want = eval(code, {"a": ya, "b": yb})
        except ZeroDivisionError:  # Python numbers divided by zero (``2.5 / (2.5 - 2.5)``): the same error
            with pytest.raises(ZeroDivisionError):
                eval(code, {"a": a, "b": b})
            return
        got = eval(code, {"a": a, "b": b})
        again = eval(code, {"a": held, "b": b})
    assert got.y.tobytes() == np.asarray(want, dtype=float).tobytes()
    assert again.y.tobytes() == got.y.tobytes()
    assert [_digest(o) for o in (a, b, held)] == digests


def test_switch_off_by_environment():
    code = ("import ltpda_py.core.elision as e, numpy as np, ltpda_py as lp; "
            "ts = lp.TimeSeries(np.ones(40000), fs=1.0); "
            "print(e.enabled(), ((ts * 2.0 + 1.0) * ts - 3.0).y[0])")
    out = subprocess.run([sys.executable, "-c", code], env={"LTPDA_NO_ELISION": "1", "PATH": ""},
                         capture_output=True, text=True, check=True, cwd=lp.__file__.rsplit("/ltpda_py/", 1)[0])
    assert out.stdout.split() == ["False", "0.0"]


def test_site_analysis_of_bytecode():
    def left(x, y):
        return (x * 2.0) + y

    def right(x, y):
        return y - (x * 2.0)

    def named(x, y):
        t = x * 2.0
        return t + y

    for fn, expect in ((left, (True, False)), (right, (False, True)), (named, (False, False))):
        import dis

        ops = [i for i in dis.get_instructions(fn) if i.opname == "BINARY_OP"]
        sites = elision._site(fn.__code__, ops[-1].offset)
        assert (sites[0] >= 0, sites[1] >= 0) == expect, fn.__name__
