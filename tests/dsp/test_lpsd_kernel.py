"""Compiled LPSD kernels (ltpda_py.dsp._lpsd_numba) against the numpy/BLAS path and exact sums."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import ltpda_py as lp
from ltpda_py.dsp import _lpsd_kernel, _lpsd_numba
from ltpda_py.dsp._lpsd import lcohere, lcpsd, lpsd, ltfe
from ltpda_py.dsp._lpsd_kernel import _columns, _segment_products, _Work
from ltpda_py.dsp._lpsd_plan import _segment_starts, lpsd_frequencies
from ltpda_py.dsp._uncertainty import lpsd_relvar
from ltpda_py.dsp.windows import get_window, kaiser_alpha, kaiser_rov

pytestmark = pytest.mark.skipif(not _lpsd_numba.HAVE_NUMBA, reason="numba not importable")

OLAP = kaiser_rov(kaiser_alpha(200.0))


@pytest.fixture(scope="module")
def data() -> np.ndarray:
    return np.random.default_rng(5).normal(3.0, 1.0, 40000)  # with an offset: detrending matters


def _cases(n: int, grid: str, order: int):
    plan = lpsd_frequencies(n, 10.0, OLAP if grid == "ltpda" else 0.5, Jdes=200, grid=grid)
    work = _Work()
    for j in np.linspace(0, plan.f.size - 1, 40).astype(int):
        L = int(plan.L[j])
        starts = _segment_starts(n, L, OLAP if grid == "ltpda" else 0.5, grid)
        yield starts, _columns(float(plan.m[j]), L, "kaiser", 200.0, order, work).cols.copy()


@pytest.mark.parametrize("grid", ["ltpda", "paper"])
@pytest.mark.parametrize("order", [-1, 0, 2])
def test_segment_products_agree_with_blas_and_exact_sums(data, grid, order) -> None:
    for starts, cols in _cases(data.size, grid, order):
        zn = _lpsd_numba.segment_products(data, starts, cols)
        zb = _segment_products(data, starts, cols)
        L = cols.shape[1]
        # Cauchy-Schwarz scale of each sum: |Z| <= ||x_seg|| ||row||
        seg_norm = np.sqrt([np.sum(data[s : s + L] ** 2) for s in starts])
        scale = seg_norm[:, None] * np.sqrt(np.sum(cols**2, axis=1))[None, :]
        assert np.all(np.abs(zn - zb) <= 1e-12 * scale)
        for k in sorted({0, starts.size // 2, starts.size - 1}):  # exact oracle: math.fsum
            seg = data[starts[k] : starts[k] + L]
            for c in range(2):
                exact = math.fsum((seg * cols[c]).tolist())
                assert abs(zn[k, c] - exact) <= 1e-13 * scale[k, c]


def test_segment_products_segment_counts_not_multiple_of_four(data) -> None:
    cols = np.random.default_rng(1).normal(size=(2, 37))
    for k in range(1, 10):
        starts = np.arange(k, dtype=np.int64) * 11
        zn = _lpsd_numba.segment_products(data, starts, cols)
        ref = np.array([[math.fsum((data[s : s + 37] * cols[c]).tolist()) for c in range(2)] for s in starts])
        np.testing.assert_allclose(zn, ref, rtol=1e-13, atol=1e-13)


def test_segment_products_refuses_segments_outside_the_data(data) -> None:
    with pytest.raises(ValueError, match="do not fit"):
        _lpsd_numba.segment_products(data[:100], np.array([0, 90]), np.ones((2, 20)))


@pytest.mark.parametrize("psll", [30.0, 100.0, 200.0, 300.0])
def test_compiled_kaiser_is_bit_identical_to_get_window(psll) -> None:
    alpha = kaiser_alpha(psll)
    for n in [2, 3, 4, 5, 16, 17, 255, 256, 257, 1000, 4097, 12345, 100001]:
        np.testing.assert_array_equal(_lpsd_numba.kaiser(n, alpha), get_window("kaiser", n, psll=psll))


@pytest.mark.parametrize("grid", ["ltpda", "paper"])
@pytest.mark.parametrize("order", [-1, 0, 1])
def test_compiled_relvar_agrees_with_lpsd_relvar(data, grid, order) -> None:
    for starts, cols in _cases(data.size, grid, order):
        a = _lpsd_numba.relvar(cols, starts)
        b = lpsd_relvar(cols, starts)
        assert a == pytest.approx(b, rel=1e-12)


@pytest.mark.parametrize("order", [-1, 0, 1, 3])
def test_estimators_agree_between_paths(data, order, monkeypatch) -> None:
    """Zero-mean data: with a large offset both paths lose digits to the cancellation in the
    detrended sums alike (bounded above against exact sums, scaled by Cauchy-Schwarz)."""
    x = data[:20000] - 3.0
    y = np.roll(x, 7) + np.random.default_rng(9).normal(0, 0.5, x.size)
    fns = [lambda: lpsd(x, 10.0, detrend_order=order),
           lambda: lpsd(x, 10.0, detrend_order=order, window="hanning", grid="paper", olap=0.5),
           lambda: lcpsd(x, y, 10.0, detrend_order=order), lambda: ltfe(x, y, 10.0, detrend_order=order),
           lambda: lcohere(x, y, 10.0, detrend_order=order)]  # fmt: skip
    for fn in fns:
        monkeypatch.setattr(_lpsd_kernel, "_USE_NUMBA", True)
        a = fn()
        monkeypatch.setattr(_lpsd_kernel, "_USE_NUMBA", False)
        b = fn()
        np.testing.assert_array_equal(a.f, b.f)
        np.testing.assert_array_equal(a.navs, b.navs)
        np.testing.assert_allclose(a.values, b.values, rtol=1e-12, atol=0)
        if b.relvar is not None:
            np.testing.assert_allclose(a.relvar, b.relvar, rtol=1e-12, atol=0)


def test_numpy_path_keeps_the_stored_fingerprint_and_compiled_path_is_within_1e12(monkeypatch) -> None:
    """The numpy path is the pre-kernel arithmetic, bit for bit (the ``lpsd`` fingerprint as it
    was stored before the compiled kernels, below); the compiled path is the stored fingerprint
    now (on a numeric platform with a fingerprint record: the compiled kernels' last bits depend
    on the CPU, tests/numeric_platform.py) and agrees with the numpy path to 1e-12 relative,
    values and dy, everywhere."""
    from tests.regression.snapshot import REF, _h, stored_fingerprints

    here = stored_fingerprints()
    stored = json.loads(REF.read_text())["lpsd"]  # the numpy path and f: the same bits on every platform seen
    before_kernels = "c0e3866d56ba011b45d41fae91a04758a77d3823db2448290527852cf4abe69e"  # y hash, numpy path
    wn = lp.noise.white(fs=10.0, nsecs=2000.0, sigma=1.0, units="m", seed=7, name="wn")
    monkeypatch.setattr(_lpsd_kernel, "_USE_NUMBA", False)
    ref = wn.lpsd()
    assert _h(ref.y) == before_kernels and _h(ref.f) == stored["f"]
    monkeypatch.setattr(_lpsd_kernel, "_USE_NUMBA", True)
    new = wn.lpsd()
    assert new.history.node.id == stored["id"]
    if here is not None:
        assert _h(new.y) == here["lpsd"]["y"]
    np.testing.assert_array_equal(np.asarray(new.f), np.asarray(ref.f))
    np.testing.assert_allclose(np.asarray(new.y), np.asarray(ref.y), rtol=1e-12, atol=0)
    np.testing.assert_allclose(np.asarray(new.dy), np.asarray(ref.dy), rtol=1e-12, atol=0)


@pytest.mark.parametrize("order", [-1, 0])
def test_compiled_kernel_rows_agree_with_numpy_rows(order, monkeypatch) -> None:
    """Phase by angle addition above 4096 samples, directly below; window and mean removal."""
    for length, m in [(7, 1.0), (4096, 3.7), (4097, 12.25), (50000, 1.5), (123457, 40.9)]:
        monkeypatch.setattr(_lpsd_kernel, "_USE_NUMBA", True)
        a = _columns(m, length, "kaiser", 200.0, order, _Work()).cols.copy()
        monkeypatch.setattr(_lpsd_kernel, "_USE_NUMBA", False)
        b = _columns(m, length, "kaiser", 200.0, order, _Work()).cols.copy()
        # independent oracle: the definition, with numpy's exp of the exact-integer phase
        w = get_window("kaiser", length, psll=200.0)
        e = w * np.exp(2j * np.pi * m * np.arange(length) / length)
        ref = np.stack([e.real, e.imag])
        if order == 0:
            ref -= ref.mean(axis=1, keepdims=True)
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-13)
        np.testing.assert_allclose(a, ref, rtol=0, atol=1e-11)


def test_threads_change_no_bit_of_the_spectrum_or_its_errors(data, monkeypatch) -> None:
    """Frequencies taken by two threads (each the next one not yet taken): the same operations per
    frequency, so values and relative variances are bit-identical to one thread."""
    from ltpda_py.dsp import _lpsd

    x = data[:30000] - 3.0
    one = lpsd(x, 10.0, Jdes=300)
    monkeypatch.setattr(_lpsd, "_workers", lambda nf: 2)
    two = lpsd(x, 10.0, Jdes=300)
    assert one.values.tobytes() == two.values.tobytes() and one.relvar.tobytes() == two.relvar.tobytes()
    assert one.navs.tobytes() == two.navs.tobytes() and one.enbw.tobytes() == two.enbw.tobytes()


def test_numpy_path_reaches_the_worker_threads(data, monkeypatch) -> None:
    """``numpy_path()`` is thread-local; the frequency loop's worker threads must use the caller's
    path (version 1 files replay on it bit for bit, whatever LTPDA_NUM_THREADS is)."""
    from ltpda_py.dsp import _lpsd

    x = data[:30000] - 3.0
    compiled = lpsd(x, 10.0, Jdes=300)
    with _lpsd_kernel.numpy_path():
        ref = lpsd(x, 10.0, Jdes=300)
    assert compiled.values.tobytes() != ref.values.tobytes()  # the two paths differ in the last bits
    monkeypatch.setattr(_lpsd, "_workers", lambda nf: 2)
    with _lpsd_kernel.numpy_path():
        threaded = lpsd(x, 10.0, Jdes=300)
    assert threaded.values.tobytes() == ref.values.tobytes() and threaded.relvar.tobytes() == ref.relvar.tobytes()


def test_scalar_round_half_up_is_the_array_rounding() -> None:
    """The float fast path of ``_round_half_up`` (plan and segment counts) against the array path,
    at and next to the halves, where rounding up or down is decided."""
    from ltpda_py.dsp._lpsd_plan import _round_half_up

    halves = np.arange(0, 4000) * 0.5
    vals = np.concatenate([halves, np.nextafter(halves, -1.0), np.nextafter(halves, 10.0 ** 9),
                           np.random.default_rng(2).uniform(0, 1e7, 5000), [1e15 + 0.5, 2.0 ** 52 - 0.5]])  # fmt: skip
    scalar = np.array([_round_half_up(float(v)) for v in vals])
    assert all(isinstance(_round_half_up(float(v)), float) for v in vals[:10])
    np.testing.assert_array_equal(scalar, _round_half_up(vals))
    assert _round_half_up(2.5) == 3.0 and _round_half_up(np.nextafter(2.5, 0.0)) == 2.0
