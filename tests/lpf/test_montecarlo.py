"""Independent Monte-Carlo ray trace against the deterministic exchange solution."""

import functools
import sys

import numpy as np
import pytest

from ltpda_py.lpf.exchange import radiation_pressure_gains, radiometer_gains
from ltpda_py.lpf.geometry import Geometry, SurfaceOptics
from ltpda_py.lpf.montecarlo import (
    radiation_pressure_gains_mc,
    radiometer_gains_mc,
    trace_gains,
)

try:
    import numba
except ImportError:  # the numpy engine is still tested
    numba = None

needs_numba = pytest.mark.skipif(numba is None, reason="numba not installed")
ENGINES = ["numpy", pytest.param("numba", marks=needs_numba)]

G0 = Geometry()
T = G0.facets()
FACETS = [T.index("EH+X_00"), T.index("EH+Y_10"), T.index("TM+X_00")]


def _agree(mc, det, facets, extra):
    """|MC − det| within 4σ plus a deterministic-discretisation allowance (per entry)."""
    for i in facets:
        scale = np.abs(det[:3, i]).max()
        for r in range(3):
            tol = 4 * mc.stderr[r, i] + extra * scale
            assert abs(mc.gains[r, i] - det[r, i]) < tol, (T.names[i], r)


@pytest.mark.parametrize("engine", ENGINES)
def test_black_cavity_matches_direct_exchange(engine):
    """ρ = 0: no multi-reflection, the deterministic gains are the exact direct exchange."""
    black = SurfaceOptics(1.0, 0.0)
    det = radiation_pressure_gains(G0, black, black, mesh=0.024)
    mc = radiation_pressure_gains_mc(G0, black, black, n_rays=40_000, seed=3, facets=FACETS, engine=engine)
    assert mc.engine == engine
    _agree(mc, det, FACETS, extra=2e-3)
    assert mc.mean_bounces == pytest.approx(1.0)


@pytest.mark.parametrize("engine", ENGINES)
def test_grey_cavity_agrees_within_errors(engine):
    grey = SurfaceOptics(0.5, 0.5)
    coarse = radiation_pressure_gains(G0, grey, grey, mesh=0.024)
    det = radiation_pressure_gains(G0, grey, grey)  # default: base 12 mm, extrapolated
    disc = np.max(np.abs(det - coarse)[:3, FACETS]) / np.abs(det[:3, FACETS]).max()
    mc = radiation_pressure_gains_mc(G0, grey, grey, n_rays=30_000, seed=5, facets=FACETS, engine=engine)
    assert mc.engine == engine
    _agree(mc, det, FACETS, extra=disc)


@pytest.mark.parametrize("engine", ENGINES)
def test_radiometer_agrees_within_errors(engine):
    coarse = radiometer_gains(G0, mesh=0.024)
    det = radiometer_gains(G0)
    disc = np.max(np.abs(det - coarse)[:3, FACETS]) / np.abs(det[:3, FACETS]).max()
    mc = radiometer_gains_mc(G0, n_rays=20_000, seed=7, facets=FACETS[:2], engine=engine)
    assert mc.engine == engine
    _agree(mc, det, FACETS[:2], extra=disc)


@pytest.mark.parametrize("engine", ENGINES)
def test_seeded_and_independent_of_facet_selection(engine):
    kw = dict(n_rays=2000, seed=11, engine=engine)
    a = radiation_pressure_gains_mc(G0, facets=[0, 5], **kw)
    b = radiation_pressure_gains_mc(G0, facets=[5], **kw)
    np.testing.assert_array_equal(a.gains[:, 5], b.gains[:, 5])
    assert np.all(a.gains[:, [1, 2, 3]] == 0)
    c = radiation_pressure_gains_mc(G0, facets=[5], n_rays=2000, seed=12, engine=engine)
    assert not np.array_equal(b.gains[:, 5], c.gains[:, 5])
    assert np.all(b.stderr[:3, 5] > 0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"n_rays": 1}, "n_rays must be an int >= 2"),
        ({"n_rays": 10.5}, "n_rays must be an int >= 2"),
        ({"seed": -1}, "seed must be a non-negative int"),
        ({"facets": [48]}, "facets must be indices in"),
        ({"reflectivity": (1.5, 0.0)}, "reflectivity must be in"),
        ({"max_bounces": -1}, "max_bounces must be a non-negative int"),
        ({"engine": "cuda"}, "engine must be one of"),
        ({"engine": None}, "engine must be one of"),
    ],
)
def test_bad_inputs(kwargs, match):
    args = dict(emission_per_kelvin=(1.0, 1.0), reflectivity=(0.0, 0.0), momentum_scale=1.0)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        trace_gains(G0, **args)


def test_bad_physical_inputs():
    with pytest.raises(ValueError, match=r"T0 .* must be finite and > 0"):
        radiation_pressure_gains_mc(G0, T0=-1.0)
    with pytest.raises(ValueError, match=r"p .* must be finite and >= 0"):
        radiometer_gains_mc(G0, p=-1.0)


def _rect_nodes(lo, hi, xg, wg):
    """Gauss-Legendre nodes (n², 3) and weights (m²) on the flat rectangle [lo, hi]."""
    ax = [j for j in range(3) if hi[j] > lo[j]]
    fixed = next(j for j in range(3) if j not in ax)
    u = 0.5 * (lo[ax[0]] + hi[ax[0]]) + 0.5 * (hi[ax[0]] - lo[ax[0]]) * xg
    v = 0.5 * (lo[ax[1]] + hi[ax[1]]) + 0.5 * (hi[ax[1]] - lo[ax[1]]) * xg
    uu, vv = np.meshgrid(u, v, indexing="ij")
    pts = np.empty((xg.size**2, 3))
    pts[:, fixed] = lo[fixed]
    pts[:, ax[0]] = uu.ravel()
    pts[:, ax[1]] = vv.ravel()
    w = np.outer(wg, wg).ravel() * 0.25 * (hi[ax[0]] - lo[ax[0]]) * (hi[ax[1]] - lo[ax[1]])
    return pts, w


@functools.cache
def _direct_black_gains(geometry, i, nq=32):
    """Direct momentum and moment on the TM from EH facet ``i`` per unit emission (black
    cavity), by 4-D Gauss-Legendre quadrature: ∫∫ cosθ cosθ' / (π r²) (d, x' × d) dA dA' over
    the emitter and the parts of the TM faces it sees (units m², m³); independent of
    :mod:`.viewfactors` and :mod:`.exchange`."""
    t = geometry.facets()
    lo, hi = (c[i] for c in t.corners())
    nrm = t.normal[i]
    a = geometry.half
    xg, wg = np.polynomial.legendre.leggauss(nq)
    out = np.zeros(6)
    for k in range(3):
        for s in (1.0, -1.0):
            # the TM face s e_k is seen from the emitter points with s p_k > a
            elo, ehi = lo.copy(), hi.copy()
            if lo[k] == hi[k]:
                if s * lo[k] <= a:
                    continue
            elif s > 0:
                elo[k] = max(elo[k], a)
            else:
                ehi[k] = min(ehi[k], -a)
            if elo[k] > ehi[k] or (lo[k] != hi[k] and elo[k] == ehi[k]):
                continue
            pe, we = _rect_nodes(elo, ehi, xg, wg)
            tlo, thi = np.full(3, -a), np.full(3, a)
            tlo[k] = thi[k] = s * a
            pt, wt = _rect_nodes(tlo, thi, xg, wg)
            rv = pt[None, :, :] - pe[:, None, :]
            r2 = np.einsum("ijk,ijk->ij", rv, rv)
            d = rv / np.sqrt(r2)[..., None]
            kern = (rv @ nrm) * (-s * rv[..., k]) / (np.pi * r2 * r2) * np.outer(we, wt)
            dj = np.einsum("ij,ijk->jk", kern, d)  # per target node
            out[:3] += dj.sum(axis=0)
            out[3:] += np.cross(pt, dj).sum(axis=0)
    out.flags.writeable = False
    return out


@pytest.mark.parametrize("engine", ENGINES)
def test_black_cavity_matches_quadrature(engine):
    """ρ = 0 everywhere: EH facets deliver only their direct flux (compared with quadrature,
    all 6 components); a TM facet only its expected emission recoil −(2/3) n e A, exactly."""
    eh = [T.index("EH+X_11"), T.index("EH+Y_01"), T.index("EH-Z_10")]
    tm = T.index("TM-Y_01")
    mc = trace_gains(G0, (1.0, 3.0), (0.0, 0.0), 1.0, n_rays=40_000, seed=13, facets=eh + [tm],
                     symmetry=False, engine=engine)
    assert mc.mean_bounces == 1.0
    for i in eh:
        q = _direct_black_gains(G0, i)
        tol = 4 * mc.stderr[:, i] + 1e-4 * np.abs(q[:3]).max() * np.r_[1.0, 1.0, 1.0, G0.half, G0.half, G0.half]
        assert np.all(np.abs(mc.gains[:, i] - q) < tol), (T.names[i], (mc.gains[:, i] - q) / mc.stderr[:, i])
    np.testing.assert_allclose(mc.gains[:3, tm], -(2.0 / 3.0) * 3.0 * T.area[tm] * T.normal[tm], rtol=1e-12,
                               atol=1e-300)
    assert np.all(mc.stderr[:3, tm] == 0)


# ---------------------------------------------------------------- numba engine


def _within(a, b, k=4.0):
    """Two independent MC estimates agree within ``k`` combined standard errors (all entries)."""
    cols = a.facets
    sig = np.hypot(a.stderr[:, cols], b.stderr[:, cols])
    assert np.all(sig > 0)
    z = np.abs(a.gains[:, cols] - b.gains[:, cols]) / sig
    assert np.all(z < k), z


@needs_numba
def test_engines_agree_radiation_pressure():
    """Table-2 optics (many bounces); the two engines draw from different streams."""
    kw = dict(n_rays=6000, seed=21, facets=FACETS)
    a = radiation_pressure_gains_mc(G0, engine="numba", **kw)
    b = radiation_pressure_gains_mc(G0, engine="numpy", **kw)
    assert (a.engine, b.engine) == ("numba", "numpy")
    assert not np.array_equal(a.gains, b.gains)
    _within(a, b)
    assert a.mean_bounces == pytest.approx(b.mean_bounces, rel=0.05)
    assert a.mean_bounces > 10


@needs_numba
def test_engines_agree_radiometer_without_symmetry():
    kw = dict(n_rays=8000, seed=22, facets=[T.index("EH-Z_01"), T.index("TM-Y_10")], symmetry=False)
    a = radiometer_gains_mc(G0, engine="numba", **kw)
    b = radiometer_gains_mc(G0, engine="numpy", **kw)
    np.testing.assert_array_equal(a.traced, np.sort(kw["facets"]))
    _within(a, b)
    assert a.mean_bounces == pytest.approx(b.mean_bounces, rel=0.05)


@needs_numba
def test_engines_agree_with_bounce_cap():
    """The cap is per ray in both engines: at most ``max_bounces`` hits, same truncated gains."""
    tm_facet = T.index("TM+Z_11")
    args = dict(emission_per_kelvin=(1.0, 2.0), reflectivity=(0.9, 0.9), momentum_scale=1.0,
                n_rays=8000, seed=4, facets=[tm_facet, T.index("EH+Y_01")])
    a = trace_gains(G0, max_bounces=2, engine="numba", **args)
    b = trace_gains(G0, max_bounces=2, engine="numpy", **args)
    assert 1.0 < a.mean_bounces <= 2.0
    assert a.mean_bounces == pytest.approx(b.mean_bounces, rel=0.02)
    _within(a, b)
    # no transport at all: only the expected emission recoil -(2/3) n of the TM facet
    c = trace_gains(G0, max_bounces=0, engine="numba", **args)
    d = trace_gains(G0, max_bounces=0, engine="numpy", **args)
    assert c.mean_bounces == d.mean_bounces == 0.0
    np.testing.assert_allclose(c.gains[:3], d.gains[:3], rtol=1e-12, atol=1e-30)  # forces: exact
    assert c.gains[2, tm_facet] == pytest.approx(-(2.0 / 3.0) * 2.0 * T.area[tm_facet])
    assert c.gains[0, tm_facet] == 0.0 and np.all(c.stderr[:3] == 0)
    # torques depend on the random start point on the facet
    sig = np.hypot(c.stderr[3:5, tm_facet], d.stderr[3:5, tm_facet])
    assert np.all(np.abs(c.gains[3:5, tm_facet] - d.gains[3:5, tm_facet]) < 4 * sig)


@needs_numba
def test_numba_bit_identical_for_same_seed():
    kw = dict(n_rays=9000, seed=31, facets=FACETS, engine="numba")
    a = radiation_pressure_gains_mc(G0, **kw)
    b = radiation_pressure_gains_mc(G0, **kw)
    np.testing.assert_array_equal(a.gains, b.gains)
    np.testing.assert_array_equal(a.stderr, b.stderr)
    assert a.mean_bounces == b.mean_bounces


@needs_numba
def test_numba_independent_of_thread_count():
    """Chunks (several per facet here) are summed in a fixed order: same bits on 1 or 2 threads."""
    from ltpda_py.lpf._mc_kernel import CHUNK

    kw = dict(n_rays=2 * CHUNK + 123, seed=32, facets=[T.index("EH+X_11"), T.index("TM+Y_00")],
              symmetry=False, engine="numba")
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = radiometer_gains_mc(G0, **kw)
        numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
        two = radiometer_gains_mc(G0, **kw)
    finally:
        numba.set_num_threads(before)
    np.testing.assert_array_equal(one.gains, two.gains)
    np.testing.assert_array_equal(one.stderr, two.stderr)
    assert one.mean_bounces == two.mean_bounces


@needs_numba
def test_numba_chunk_seeding():
    """Chunk k of facet i is seeded from SeedSequence([seed, i, k]) whatever n_rays is."""
    from ltpda_py.lpf import _mc_kernel as kern

    st = kern.chunk_states(8, 3, 2)
    assert st.dtype == np.uint64 and st.shape == (2, 4)
    np.testing.assert_array_equal(st[:1], kern.chunk_states(8, 3, 1))
    np.testing.assert_array_equal(st[1], np.random.SeedSequence([8, 3, 1]).generate_state(4, np.uint64))
    assert not np.array_equal(st[0], kern.chunk_states(8, 4, 1)[0])
    # the sums of a run are the chunk sums added in chunk order: chunk k traced alone (one
    # chunk, same state) gives exactly its share
    lo, hi = T.corners()
    common = (np.array([T.axis[3]], dtype=np.int64), T.normal[[3], T.axis[3]].copy(), np.array([False]))
    box = np.asarray(G0.eh_half, float)

    def run(states):
        nc = states.shape[0]
        return kern.trace_facets(lo[[3]].copy(), hi[[3]].copy(), *common, nc * kern.CHUNK, np.zeros(nc, np.int64),
                                 np.arange(nc, dtype=np.int64) * kern.CHUNK, states, box, G0.half, 0.5, 0.5, 100)

    both, first, second = run(st), run(st[:1]), run(st[1:])
    for k in range(3):
        np.testing.assert_array_equal(both[k], first[k] + second[k])
    assert first[2][0] > kern.CHUNK and not np.array_equal(first[0], second[0])
    np.testing.assert_array_equal(st, kern.chunk_states(8, 3, 2))  # the input states are not modified


def test_engine_recorded_and_auto(monkeypatch):
    kw = dict(n_rays=100, seed=1, facets=[0])
    auto = radiometer_gains_mc(G0, **kw)
    assert auto.engine == ("numpy" if numba is None else "numba")
    assert radiometer_gains_mc(G0, engine="numpy", **kw).engine == "numpy"
    monkeypatch.setitem(sys.modules, "numba", None)  # `import numba` now raises ImportError
    assert radiometer_gains_mc(G0, **kw).engine == "numpy"
    with pytest.raises(ImportError, match="engine='numba' needs the numba package"):
        radiometer_gains_mc(G0, engine="numba", **kw)


def test_bad_engine_named_in_error():
    with pytest.raises(ValueError, match=r"^engine must be one of \('auto', 'numba', 'numpy'\), got 'fast'"):
        radiation_pressure_gains_mc(G0, n_rays=10, engine="fast")
    with pytest.raises(ValueError, match="engine"):
        radiometer_gains_mc(G0, n_rays=10, engine="NUMBA")


_MASK = (1 << 64) - 1


class _ReplayRng:
    """Stands in for numpy's Generator in ``montecarlo._trace_batch`` with a single ray: serves
    the draws of the numba kernel's xoshiro256** stream (reference implementation in Python
    ints) in the order the kernel consumes them."""

    def __init__(self, state):
        self.s = [int(v) for v in state]

    def _u(self):
        s0, s1, s2, s3 = self.s
        rot = lambda x, k: ((x << k) | (x >> (64 - k))) & _MASK  # noqa: E731
        result = (rot((s1 * 5) & _MASK, 7) * 9) & _MASK
        t = (s1 << 17) & _MASK
        s2 ^= s0
        s3 ^= s1
        s1 ^= s2
        s0 ^= s3
        s2 ^= t
        self.s = [s0, s1, s2, rot(s3, 45)]
        return (result >> 11) * 2.0**-53

    def random(self, shape):
        if isinstance(shape, tuple) and shape[0] == 2:  # Malley pairs: fill up to the first accepted one
            out = np.ones(shape)  # 1.0 -> t = 1: rejected
            for j in range(shape[1]):
                out[0, j], out[1, j] = self._u(), self._u()
                t1, t2 = out[0, j] * 2.0 - 1.0, out[1, j] * 2.0 - 1.0
                if t1 * t1 + t2 * t2 <= 1.0:
                    break
            return out
        return np.array([self._u() for _ in range(int(np.prod(shape)))]).reshape(shape)


@needs_numba
def test_xoshiro_known_answer():
    from ltpda_py.lpf._mc_kernel import _uniform

    s = np.array([1, 2, 3, 4], dtype=np.uint64)
    # xoshiro256** reference outputs for the state (1, 2, 3, 4): 11520, 0, 1509978240, ...
    assert [_uniform(s) for _ in range(3)] == [(11520 >> 11) * 2.0**-53, 0.0, (1509978240 >> 11) * 2.0**-53]
    rng = _ReplayRng([1, 2, 3, 4])
    assert [rng._u() for _ in range(3)] == [(11520 >> 11) * 2.0**-53, 0.0, (1509978240 >> 11) * 2.0**-53]


@needs_numba
@pytest.mark.parametrize(("names", "rho", "n"), [(("EH+X_01", "TM+Z_10", "EH-Y_11"), (0.95, 0.98), 30),
                                                 (("TM-X_00", "EH+Z_00"), (0.6, 0.3), 40)])
def test_numba_kernel_replays_numpy_kernel(names, rho, n):
    """Fed the same random numbers, the numpy kernel and the numba kernel give the same rays:
    per-ray tallies equal to the last bit and the same number of hits (same slab tests,
    tie-breaks, snapping, normals, roulette, recoils)."""
    from ltpda_py.lpf import _mc_kernel as kern
    from ltpda_py.lpf.montecarlo import _trace_batch

    lo, hi = T.corners()
    box = np.asarray(G0.eh_half, float)
    n_hits = 0
    for name in names:
        i = T.index(name)
        is_tm = T.surface[i] == "TM"
        states = kern.chunk_states(5, i, n)
        # n copies of the facet, one single-ray chunk each: one row of sums per ray
        rows = np.full(n, i)
        s1, s2, hits = kern.trace_facets(
            lo[rows], hi[rows], T.axis[rows].astype(np.int64), T.normal[rows, T.axis[i]].copy(),
            np.full(n, is_tm), 1, np.arange(n, dtype=np.int64), np.zeros(n, np.int64), states,
            box, G0.half, rho[0], rho[1], 10_000)
        for c in range(n):
            tally, hits_np = _trace_batch(_ReplayRng(states[c]), 1, lo[i], hi[i], T.normal[i], is_tm, box,
                                          G0.half, rho, 10_000)
            np.testing.assert_array_equal(s1[c], tally[0])
            np.testing.assert_array_equal(s2[c], tally[0] ** 2)
            assert hits[c] == hits_np
            n_hits += hits_np
    assert n_hits > len(names) * n * (10 if rho[0] > 0.9 else 1.2)  # many re-emissions replayed
