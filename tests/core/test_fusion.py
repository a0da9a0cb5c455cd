"""Fused arithmetic chains (core/fusion.py, core/_fuse_kernel.py).

Oracles: numpy's own expression on the arrays (the same bits), the node ids and units of the
same expression with fusion switched off, numpy's warnings and errors, and replay.  Each
expression is compiled from source so that its bytecode is a real chain.
"""

from __future__ import annotations

import subprocess
import sys
import threading
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import ltpda_py as lp
from ltpda_py.core import elision, fusion, kernel_gate
from ltpda_py.core.errors import UnitError

N = 40_000  # 320 kB of float64: above elision.MIN_BYTES
pytestmark = pytest.mark.skipif(not elision.enabled(), reason="no fusion on this interpreter")


@pytest.fixture(autouse=True)
def _fuse_small_series(monkeypatch):
    """Fuse from elision's size on (the default threshold is 1 MiB)."""
    monkeypatch.setattr(fusion, "MIN_BYTES", elision.MIN_BYTES)


@pytest.fixture
def runs(monkeypatch):
    """The fused passes: ``True`` for each pass that gave the values, ``False`` for a refusal."""
    calls = []
    real = fusion._run

    def spy(src, steps, arrays):
        out = real(src, steps, arrays)
        calls.append(out is not None)
        return out

    monkeypatch.setattr(fusion, "_run", spy)
    return calls


def _series(seed: int = 0, n: int = N, units: str = "", name: str = "ts", y=None) -> lp.TimeSeries:
    if y is None:
        y = np.random.default_rng(seed).standard_normal(n)
    return lp.TimeSeries(y, fs=10.0, units=units, name=name)


def _eval(expr: str, names: dict, fused: bool = True):
    code = compile(expr, "<chain>", "eval")
    old = fusion._ON
    fusion._ON = fused
    try:
        return eval(code, dict(names))
    finally:
        fusion._ON = old


def _unfused(expr: str, names: dict):
    return _eval(expr, names, fused=False)


# ----------------------------------------------------------------------------- the values
def test_benchmark_chain_is_fused_and_same_as_numpy(runs):
    ts = _series()
    y = np.array(ts.y)
    out = _eval("((ts * 2.0 + 1.0) * ts) - 3.0", {"ts": ts})
    assert runs == [True]
    assert out.y.tobytes() == (((y * 2.0 + 1.0) * y) - 3.0).tobytes()
    ref = _unfused("((ts * 2.0 + 1.0) * ts) - 3.0", {"ts": ts})
    assert out.history.node.id == ref.history.node.id and out.name == ref.name and out.units == ref.units
    assert [n.id for n in out.history.nodes()] == [n.id for n in ref.history.nodes()]
    assert lp.replay(out).y.tobytes() == out.y.tobytes()


_OPS = ("+", "-", "*", "/")
_NUMBERS = st.one_of(st.floats(-1e3, 1e3, allow_nan=False, width=64), st.integers(-2**53, 2**53),
                     st.sampled_from([0.0, -0.0, 1.0, 3, 1e-300, 1e300]))


@st.composite
def _chains(draw):
    """A chain ``first op … op`` of 2-6 operators in source form, with its right operands."""
    names: dict = {}
    k = draw(st.integers(1, 5))
    head = draw(st.sampled_from(["a {op} c0", "c0 {op} a", "a {op} b", "a {op} a"]))
    expr = head.format(op=draw(st.sampled_from(_OPS)))
    names["c0"] = draw(_NUMBERS)
    for i in range(1, k + 1):
        operand = draw(st.sampled_from(["a", "b", f"c{i}"]))
        if operand.startswith("c"):
            names[operand] = draw(_NUMBERS)
        expr = f"({expr}) {draw(st.sampled_from(_OPS))} {operand}"
    return expr, names


def _operands(chain, seed):
    """The chain's expression, its names (series ``a``, ``b`` and the numbers) and numpy's
    values of it."""
    expr, numbers = chain
    rng = np.random.default_rng(seed)
    a, b = _series(y=rng.standard_normal(N) * 10.0), _series(y=rng.uniform(0.5, 2.0, N), name="b")
    with np.errstate(all="ignore"):
        ref = eval(compile(expr, "<numpy>", "eval"), {"a": np.array(a.y), "b": np.array(b.y), **numbers})
    return expr, {"a": a, "b": b, **numbers}, ref


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(chain=_chains(), seed=st.integers(0, 2**32 - 1))
def test_fused_chains_equal_numpy_bit_for_bit(chain, seed, runs, monkeypatch):
    """Random chains: the values are numpy's bits, the history that of the unfused operators,
    and every chain whose values are finite took the fused pass (the gate's fallback proof).
    The general kernel (the shapes' own kernels: test_shape_kernels_equal_numpy_bit_for_bit)."""
    monkeypatch.setattr(fusion, "_SPECIALISE", False)
    expr, names, ref = _operands(chain, seed)
    with np.errstate(all="ignore"):
        runs.clear()
        out = _eval(expr, names)
        unfused = _unfused(expr, names)
    assert out.y.dtype == ref.dtype and out.y.tobytes() == ref.tobytes(), expr
    assert out.history.node.id == unfused.history.node.id and out.units == unfused.units, expr
    assert runs == [bool(np.all(np.isfinite(ref)))], (expr, runs)
    with kernel_gate.gated(lambda name: False):  # the deferred kernel's fallback: no pass, same bits
        runs.clear()
        with np.errstate(all="ignore"):
            refused = _eval(expr, names)
        assert runs == [] and refused.y.tobytes() == ref.tobytes()


def test_units_and_series_operands_follow_the_unfused_operators(runs):
    a, b = _series(1, units="m", name="a"), _series(2, units="s", name="b")
    c = _series(3, units="m s", name="c")
    expr = "((a * 2.0) * b - c) / b / 4"
    out = _eval(expr, {"a": a, "b": b, "c": c})
    ref = _unfused(expr, {"a": a, "b": b, "c": c})
    assert runs and all(runs)  # one chain, or two where the units of c are another object than a·b's
    assert out.units == ref.units and out.history.node.id == ref.history.node.id
    ya, yb, yc = (np.array(x.y) for x in (a, b, c))
    assert out.y.tobytes() == ((((ya * 2.0) * yb - yc) / yb) / 4).tobytes()


def test_what_the_chain_reads_from_the_bytecode():
    ts = _series()

    def plan(src):
        code = compile(src, "<p>", "eval")
        first = next(i for i in __import__("dis").get_instructions(code) if i.opname == "BINARY_OP")
        return [(op.__name__, load, arg) for op, load, arg in fusion._plan(code, first.offset)]

    assert plan("((ts * 2.0 + 1.0) * ts) - 3.0") == [
        ("add", "LOAD_CONST", 1.0), ("multiply", "LOAD_NAME", "ts"), ("subtract", "LOAD_CONST", 3.0)]
    assert plan("ts * 2.0 + f(x)") == []  # a call is not a plain operand
    assert plan("ts * 2.0 + o.a") == []  # nor an attribute (its descriptor may run code)
    assert plan("3.0 - ts * 2.0") == []  # the chain's value on the right: not followed
    assert plan("(ts * 2.0 + 1.0) ** 2") == [("add", "LOAD_CONST", 1.0)]
    assert ts is not None


def test_lone_operators_small_series_and_uncertain_series_are_not_fused(runs):
    ts, small = _series(), _series(n=1000)
    _eval("ts * 2.0", {"ts": ts})
    _eval("(small * 2.0 + 1.0) * small", {"small": small})
    dy = lp.TimeSeries(np.ones(N), fs=10.0, dy=np.full(N, 0.1), name="dy")
    out = _eval("(dy * 2.0 + 1.0) - 3.0", {"dy": dy})
    assert runs == [] and out.dy is not None


# ---------------------------------------------------------------- when the prediction fails
def _tracer_rebinding(frame_code, name: str, value, namespace: dict):
    """A tracer that rebinds ``namespace[name]`` at the first opcode event of ``frame_code``
    after the first binary operator (between the operators of the chain)."""
    seen = {"ops": 0}

    def trace(frame, event, arg):
        if frame.f_code is not frame_code:
            return None
        frame.f_trace_opcodes = True
        if event == "opcode":
            op = frame.f_code.co_code[frame.f_lasti]
            if __import__("dis").opname[op] == "BINARY_OP":
                seen["ops"] += 1
            elif seen["ops"] == 1 and name in namespace:
                namespace[name] = value
        return trace

    return trace


def test_operand_rebound_in_the_middle_computes_the_actual_expression(runs):
    ts, other = _series(1), _series(2, name="other")
    code = compile("((ts * 2.0 + 1.0) * u) - 3.0", "<chain>", "eval")
    ns = {"ts": ts, "u": ts}
    sys.settrace(_tracer_rebinding(code, "u", other, ns))
    try:
        out = eval(code, ns)
    finally:
        sys.settrace(None)
    y, yo = np.array(ts.y), np.array(other.y)
    assert out.y.tobytes() == (((y * 2.0 + 1.0) * yo) - 3.0).tobytes()
    assert runs == []  # predicted u is ts, got other: no fused pass, the pending data were computed


def test_pending_intermediate_seen_in_a_traceback_has_its_values():
    ts, metres = _series(1), _series(2, units="m", name="metres")
    code = compile("((ts * 2.0 + 1.0) + u) - 3.0", "<chain>", "eval")
    ns = {"ts": ts, "u": ts}
    sys.settrace(_tracer_rebinding(code, "u", metres, ns))
    try:
        with pytest.raises(UnitError) as info:
            eval(code, ns)
    finally:
        sys.settrace(None)
    tb, seen = info.tb, []
    while tb is not None:
        s = tb.tb_frame.f_locals.get("self")
        if isinstance(s, lp.TimeSeries) and s.name == "((ts * 2.0) + 1.0)":
            seen.append(s)
        tb = tb.tb_next
    assert seen, "the intermediate result is in the traceback"
    y = np.array(ts.y)
    assert seen[0].y.tobytes() == (y * 2.0 + 1.0).tobytes() and not seen[0].y.flags.writeable


def test_abandoned_chain_is_freed_with_its_intermediate_results():
    """An error in the middle of a chain: once the intermediate results are gone, the chain
    holds nothing (the source array goes with its series)."""
    import gc
    import weakref

    ts, metres = _series(11), _series(2, units="m", name="metres")
    source = weakref.ref(ts._yv)
    code = compile("((ts * 2.0 + 1.0) + u) - 3.0", "<chain>", "eval")
    ns = {"ts": ts, "u": ts}
    sys.settrace(_tracer_rebinding(code, "u", metres, ns))
    try:
        with pytest.raises(UnitError):
            eval(code, ns)
    finally:
        sys.settrace(None)
    del ts
    ns.clear()
    gc.collect()
    assert source() is None and fusion._chain() is None


def test_pending_intermediate_read_by_an_observer_has_its_values():
    """A tracer finds the chain's first intermediate result (pending) through the garbage
    collector between two operators and reads it: the values are those of ``ts * 2.0``, and
    the chain still gives numpy's bits."""
    import dis
    import gc

    ts = _series(8)
    code = compile("((ts * 2.0 + 1.0) * ts) - 3.0", "<chain>", "eval")
    found = []

    def trace(frame, event, arg):
        if frame.f_code is not code:
            return None
        frame.f_trace_opcodes = True
        if event == "opcode" and not found and dis.opname[frame.f_code.co_code[frame.f_lasti]] == "LOAD_CONST" \
                and frame.f_lasti > 4:
            for obj in gc.get_objects():
                if type(obj) is lp.TimeSeries and type(obj._yv) is fusion.Pending:
                    found.append((obj.name, obj.y.tobytes(), obj.y.flags.writeable))
        return trace

    sys.settrace(trace)
    try:
        out = eval(code, {"ts": ts})
    finally:
        sys.settrace(None)
    y = np.array(ts.y)
    assert found == [("(ts * 2.0)", (y * 2.0).tobytes(), False)]
    assert out.y.tobytes() == (((y * 2.0 + 1.0) * y) - 3.0).tobytes()


# ---------------------------------------------------------------- floating-point errors
def test_overflow_warns_like_numpy_and_gives_numpy_bits(runs):
    ts = _series(4)
    y = np.array(ts.y)
    with pytest.warns(RuntimeWarning, match="overflow encountered in multiply"):
        ref = ((y * 1e300) * 1e300) + 1.0
    with pytest.warns(RuntimeWarning, match="overflow encountered in multiply"):
        out = _eval("((ts * 1e300) * 1e300) + 1.0", {"ts": ts})
    assert runs == [False] and out.y.tobytes() == ref.tobytes()
    with np.errstate(over="raise"), pytest.raises(FloatingPointError, match="overflow"):
        _eval("((ts * 1e300) * 1e300) + 1.0", {"ts": ts})


def test_nan_data_take_numpys_path(runs):
    y = np.random.default_rng(5).standard_normal(N)
    y[::7] = np.nan
    ts = _series(y=y)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # numpy raises no flag for quiet NaNs: neither may we
        out = _eval("(ts * 2.0 - 1.0) / 3.0", {"ts": ts})
    assert runs == [False] and out.y.tobytes() == ((y * 2.0 - 1.0) / 3.0).tobytes()


def test_underflow_reported_by_numpy_switches_fusion_off(runs):
    ts = _series(6)
    y = np.array(ts.y)
    with np.errstate(under="warn"), pytest.warns(RuntimeWarning, match="underflow"):
        out = _eval("(ts * 1e-300) * 1e-300 + 0.0", {"ts": ts})
    assert runs == []
    with np.errstate(under="ignore"):
        assert out.y.tobytes() == ((y * 1e-300) * 1e-300 + 0.0).tobytes()


# ---------------------------------------------------------------------- around the chain
def test_threads_each_fuse_their_own_chains():
    series = [_series(s) for s in range(4)]
    errors, barrier = [], threading.Barrier(4)

    def work(ts):
        barrier.wait()
        y = np.array(ts.y)
        for k in range(20):
            out = _eval("((ts * 2.0 + 1.0) * ts) - k", {"ts": ts, "k": float(k)})
            if out.y.tobytes() != (((y * 2.0 + 1.0) * y) - float(k)).tobytes():
                errors.append(k)

    threads = [threading.Thread(target=work, args=(ts,)) for ts in series]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []


def test_saved_fused_result_loads_with_its_values_and_history(tmp_path):
    ts = _series(7)
    out = _eval("((ts - 1.0) * ts + 0.5) / 2.0", {"ts": ts})
    lp.save(out, tmp_path / "fused.nc")
    back = lp.load(tmp_path / "fused.nc")
    assert back.y.tobytes() == out.y.tobytes() and back.history.node.id == out.history.node.id


def test_series_below_the_threshold_are_not_fused(monkeypatch, runs):
    ts = _series()
    monkeypatch.setattr(fusion, "MIN_BYTES", ts.y.nbytes + 8)
    _eval("(ts * 2.0 + 1.0) - 3.0", {"ts": ts})
    assert runs == []
    monkeypatch.setattr(fusion, "MIN_BYTES", ts.y.nbytes)
    _eval("(ts * 2.0 + 1.0) - 3.0", {"ts": ts})
    assert runs == [True]


def test_failing_kernel_switches_fusion_off_and_numpy_computes(monkeypatch, caplog):
    ts = _series(9)
    y = np.array(ts.y)

    def broken(src, steps, arrays):
        raise RuntimeError("no compiler today")

    monkeypatch.setattr(fusion, "_run", broken)
    monkeypatch.setattr(fusion, "_ON", True)
    with caplog.at_level("WARNING"):
        out = eval(compile("(ts * 2.0 + 1.0) - 3.0", "<chain>", "eval"), {"ts": ts})
    assert out.y.tobytes() == ((y * 2.0 + 1.0) - 3.0).tobytes()
    assert fusion._ON is False and "switched off" in caplog.text and "no compiler today" in caplog.text


def test_step_codes_are_the_kernels():
    from ltpda_py.core import _fuse_kernel as k

    assert (fusion._RIGHT, fusion._LEFT, fusion._ARRAY) == (k.KIND_RIGHT, k.KIND_LEFT, k.KIND_ARRAY)
    assert {fn.__name__: code for fn, code in fusion._CODES.items()} == {
        name: code for name, code in k.OPS.items() if name != "true_divide"}


def test_switch_off_and_threshold_by_environment(monkeypatch):
    monkeypatch.delenv("LTPDA_FUSION_MIN_BYTES", raising=False)
    assert fusion._min_bytes() == 256 * 1024 == elision.MIN_BYTES
    monkeypatch.setenv("LTPDA_FUSION_MIN_BYTES", "4096")
    assert fusion._min_bytes() == 4096
    for bad in ("1e6", "-1", "big"):
        monkeypatch.setenv("LTPDA_FUSION_MIN_BYTES", bad)
        with pytest.raises(ValueError, match="LTPDA_FUSION_MIN_BYTES must be a number of bytes"):
            fusion._min_bytes()
    code = "from ltpda_py.core import fusion; print(fusion._ON)"  # read at import: a new process
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env={"PATH": "/usr/bin:/bin", "LTPDA_NO_FUSION": "1"})
    assert out.stdout.strip() == "False"


# ------------------------------------------------------------ kernels written for one shape
def _fresh_codegen(monkeypatch, folder, *, sync: bool, after: int | None = None):
    """The shape-kernel builder with no kernels, counts or failures, compiling into ``folder``
    (None: unchanged) in this thread (``sync``) or in a child process, after ``after`` fusions."""
    from ltpda_py.core import _fuse_codegen as cg

    assert cg.wait(120)  # no build left from an earlier test
    if folder is not None:
        monkeypatch.setenv("LTPDA_FUSION_CACHE", str(folder))
    monkeypatch.setattr(cg, "SYNC", sync)
    if after is not None:
        monkeypatch.setattr(cg, "AFTER", after)
    for name in ("_ready", "_seen"):
        monkeypatch.setattr(cg, name, {})
    for name in ("_failed", "_waiting"):
        monkeypatch.setattr(cg, name, set())
    return cg


@pytest.fixture
def specialised(monkeypatch, tmp_path):
    """Shape kernels built at the first fusion, in the calling thread, into a fresh folder; the
    general kernel raises, so a chain that did not take the shape's kernel fails the test."""
    from ltpda_py.core import _fuse_kernel

    cg = _fresh_codegen(monkeypatch, tmp_path, sync=True, after=1)

    def general(*args):
        raise AssertionError("the general kernel ran")

    monkeypatch.setattr(_fuse_kernel, "_fused", general)
    return cg


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(chain=_chains(), seed=st.integers(0, 2**32 - 1))
def test_shape_kernels_equal_numpy_bit_for_bit(chain, seed, runs, specialised):
    """Random chains through the kernel generated for their shape: numpy's bits, and numpy's
    path (no pass) exactly when a value is not finite."""
    expr, names, ref = _operands(chain, seed)
    with np.errstate(all="ignore"):
        runs.clear()
        out = _eval(expr, names)
    assert out.y.tobytes() == ref.tobytes(), expr
    assert runs == [bool(np.all(np.isfinite(ref)))], (expr, runs)


def test_shape_kernel_is_compiled_by_a_child_after_two_fusions(monkeypatch, tmp_path, runs):
    from ltpda_py.core import _fuse_kernel

    cg = _fresh_codegen(monkeypatch, tmp_path, sync=False)
    started = []
    real_start = cg._start
    monkeypatch.setattr(cg, "_start", lambda key: started.append(key) or real_start(key))
    ts = _series(3)
    y = np.array(ts.y)
    ref = (((y * 2.0 + 1.0) * y) - 3.0).tobytes()
    expr = "((ts * 2.0 + 1.0) * ts) - 3.0"
    assert _eval(expr, {"ts": ts}).y.tobytes() == ref and not started  # first: general kernel
    assert _eval(expr, {"ts": ts}).y.tobytes() == ref  # second: general kernel, child started
    key = ((2, 0, 0), (0, 0, 0), (2, 2, 0), (1, 0, 0))
    assert started == [key] and list(cg._running) == [key]
    assert cg.wait(120) and list(cg._ready) == [key]
    assert len(list(tmp_path.glob("chain_*.py"))) == 1
    assert cg._ready[key].stats.cache_hits  # compiled by the child, loaded here

    def general(*args):
        raise AssertionError("the general kernel ran")

    monkeypatch.setattr(_fuse_kernel, "_fused", general)
    assert _eval(expr, {"ts": ts}).y.tobytes() == ref  # third: the shape's kernel
    assert runs == [True, True, True]


def test_failing_child_leaves_the_general_kernel(monkeypatch, tmp_path, caplog, runs):
    cg = _fresh_codegen(monkeypatch, tmp_path, sync=False, after=1)
    monkeypatch.setattr(cg, "_CHILD", "import sys; sys.exit('compiler crashed')")
    ts = _series(4)
    y = np.array(ts.y)
    with caplog.at_level("WARNING"):
        for _ in range(3):
            assert _eval("(ts - 1.0) * 2.0", {"ts": ts}).y.tobytes() == ((y - 1.0) * 2.0).tobytes()
            cg.wait(120)
    assert not cg._ready and len(cg._failed) == 1 and runs == [True, True, True]
    assert "exited with 1" in caplog.text and "compiler crashed" in caplog.text
    for bad in ("thread", "1"):
        monkeypatch.setenv("LTPDA_FUSION_BUILD", bad)
        with pytest.raises(ValueError, match="LTPDA_FUSION_BUILD must be one of child, here, off"):
            cg._build_mode()


def test_shape_kernel_is_loaded_from_the_cache_and_works_without_one(monkeypatch, tmp_path, specialised):
    key = ((0, 1, 0), (3, 2, 1), (1, 0, 0))  # c0 + src, / a1, - c2
    src, a1 = np.linspace(1.0, 2.0, 1000), np.linspace(3.0, 4.0, 1000)
    for a in (src, a1):
        a.flags.writeable = False
    ref = ((7.0 + src) / a1) - 0.5
    consts = np.array([7.0, 0.0, 0.5])

    def run(fn):
        out = np.empty(1000)
        assert fn(src, src, a1, src, src, consts, out) is True
        return out.tobytes()

    first = specialised._compile(key)
    assert run(first) == ref.tobytes()
    assert "v = c0 + src[i]" in specialised.source(key) and "v = v / a1[i]" in specialised.source(key)
    again = specialised._compile(key)  # a new module object, as in a new process
    assert again is not first and again.stats.cache_hits and run(again) == ref.tobytes()
    monkeypatch.setenv("LTPDA_FUSION_CACHE", "off")  # in memory, for the process only
    assert run(specialised._compile(key)) == ref.tobytes()
    bad = np.array(src)
    bad[500] = np.inf
    bad.flags.writeable = False
    assert first(bad, bad, a1, bad, bad, consts, np.empty(1000)) is False
    for wrong in ((), ((4, 0, 0),), ((0, 3, 0),), ((0, 2, 4),), ((0.0, 0, 0),), ("x",)):
        with pytest.raises(ValueError, match="key must be a tuple of"):
            specialised.source(wrong)


def test_failing_shape_kernel_leaves_the_general_kernel(monkeypatch, caplog, runs):
    cg = _fresh_codegen(monkeypatch, None, sync=True, after=1)
    tried = []

    def broken(key):
        tried.append(key)
        raise RuntimeError("no compiler today")

    monkeypatch.setattr(cg, "_compile", broken)
    ts = _series(5)
    y = np.array(ts.y)
    with caplog.at_level("WARNING"):
        for _ in range(3):
            assert _eval("(ts * 2.0 + 1.0) - 3.0", {"ts": ts}).y.tobytes() == ((y * 2.0 + 1.0) - 3.0).tobytes()
    assert len(tried) == 1 and runs == [True, True, True] and fusion._ON
    assert "no specialised kernel" in caplog.text and "no compiler today" in caplog.text


def test_one_child_at_a_time_and_the_others_follow(monkeypatch, tmp_path):
    cg = _fresh_codegen(monkeypatch, tmp_path, sync=False, after=1)
    keys = [((2, 0, 0), (k, 0, 0)) for k in range(4)]
    assert [cg.kernel_for(k) for k in keys] == [None] * 4
    assert list(cg._running) == keys[:1] and cg._waiting == set(keys[1:])
    assert cg.wait(120) and not cg._running and not cg._waiting
    assert set(cg._ready) == set(keys)
    src = np.linspace(-1.0, 1.0, 64)
    src.flags.writeable = False
    for k in keys:  # src * 3.0, then + - * / 0.25
        out = np.empty(64)
        assert cg._ready[k](src, src, src, src, src, np.array([3.0, 0.25]), out)
        ref = [src * 3.0 + 0.25, src * 3.0 - 0.25, src * 3.0 * 0.25, src * 3.0 / 0.25][k[1][0]]
        assert out.tobytes() == ref.tobytes()
