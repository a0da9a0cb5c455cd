"""State-space operations on analysis objects, against independent oracles.

Oracles: :func:`scipy.linalg.expm` of the augmented matrix and
:func:`scipy.signal.cont2discrete` (discretisation), closed-form transfer functions
evaluated by hand (Bode, series, parallel, feedback, step, impulse), direct
:math:`C(sI-A)^{-1}B + D` solves, and :func:`numpy.linalg.eigvals`.
"""

from __future__ import annotations

import astropy.units as u
import numpy as np
import pytest
import scipy.linalg as sla
import scipy.signal as sig

import ltpda_py as lp
from ltpda_py.core.errors import ShapeError, UnitError


def _tf(model, s):
    """C (sI - A)^-1 B + D at one complex point, by a dense solve (independent of the kernels)."""
    n = model.n_states
    return model.C @ np.linalg.solve(s * np.eye(n) - model.A, model.B) + model.D


def _rand_model(seed=0, n=4, m=2, p=3, **kw):
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n)) - 3.0 * np.eye(n)
    args = dict(
        inputs=[f"u{k}" for k in range(m)],
        outputs=[f"y{k}" for k in range(p)],
        input_units="W",
        output_units="K",
        state_units="K",
        name=f"rand{seed}",
    )
    args.update(kw)
    return lp.StateSpaceModel(
        A,
        rng.standard_normal((n, m)),
        rng.standard_normal((p, n)),
        rng.standard_normal((p, m)),
        **args,
    )


def _siso(a, b, c, d, inp, out, input_units, output_units, **kw):
    """First-order block c b / (s - a) + d from port ``inp`` to port ``out``."""
    return lp.StateSpaceModel(
        [[a]], [[b]], [[c]], [[d]], inputs=[inp], outputs=[out], input_units=input_units,
        output_units=output_units, **kw
    )


def _gain(d, inp, out, input_units, output_units, **kw):
    """Static gain block (no states) from port ``inp`` to port ``out``."""
    return lp.StateSpaceModel(
        np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[d]], states=[], inputs=[inp],
        outputs=[out], input_units=input_units, output_units=output_units, **kw
    )


def _second_order(w0=2 * np.pi * 0.1, zeta=0.05, gain=3.0):
    """H(s) = gain w0^2 / (s^2 + 2 zeta w0 s + w0^2): input force in N, output position in m."""
    A = [[0.0, 1.0], [-(w0**2), -2 * zeta * w0]]
    return lp.StateSpaceModel(
        A,
        [[0.0], [gain * w0**2]],
        [[1.0, 0.0]],
        [[0.0]],
        inputs=["F"],
        outputs=["x"],
        states=["x", "v"],
        input_units="N",
        output_units="m",
        state_units=["m", "m/s"],
        name="osc",
    )


# ----------------------------------------------------------------------------- discretize
def test_discretize_zoh_matches_expm_of_augmented_matrix():
    m = _rand_model()
    dt = 0.7
    md = lp.ssm.discretize(m, dt)
    n, k = m.B.shape
    M = np.zeros((n + k, n + k))
    M[:n, :n], M[:n, n:] = m.A * dt, m.B * dt
    E = sla.expm(M)
    np.testing.assert_allclose(md.A, E[:n, :n], rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(md.B, E[:n, n:], rtol=1e-13, atol=1e-15)
    assert np.array_equal(md.C, m.C) and np.array_equal(md.D, m.D)
    assert (
        md.dt == dt and md.inputs == m.inputs and md.outputs == m.outputs and md.states == m.states
    )
    assert md.output_units == m.output_units and md.name == m.name
    assert md.history.op == "ssm.discretize" and md.history.node.params["method"] == "zoh"


@pytest.mark.parametrize("method", ["zoh", "foh", "tustin", "impulse"])
def test_discretize_matches_cont2discrete(method):
    m = _rand_model(seed=3)
    if method == "impulse":  # impulse invariance needs a strictly proper model
        m = lp.StateSpaceModel(
            m.A, m.B, m.C, np.zeros_like(m.D), inputs=list(m.inputs), outputs=list(m.outputs)
        )
    md = lp.ssm.discretize(m, 0.25, method=method.upper() if method == "foh" else method)
    ref = sig.cont2discrete((m.A, m.B, m.C, m.D), 0.25, method=method)
    for got, want in zip((md.A, md.B, md.C, md.D), ref[:4]):
        np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-12)
    assert md.history.node.params["method"] == method  # normalised to lower case


def test_discretize_discrete_model():
    md = _rand_model().discretize(1.0)
    same = md.discretize(1.0)
    assert np.array_equal(same.A, md.A) and same.dt == 1.0
    with pytest.raises(
        ShapeError, match=r"already discrete with dt = 1.0 s.*dt = 0.5 s.*to_continuous"
    ):
        md.discretize(0.5)
    with pytest.raises(ShapeError, match="method: expected one of"):
        _rand_model().discretize(1.0, method="euler")
    with pytest.raises(ShapeError, match="dt: expected a finite number > 0"):
        _rand_model().discretize(-1.0)


def test_to_continuous_inverts_discretize():
    m = _rand_model(seed=5)
    for method in ("zoh", "tustin"):
        back = lp.ssm.to_continuous(lp.ssm.discretize(m, 0.1, method), method)
        assert back.dt is None and back.inputs == m.inputs
        for attr in "ABCD":
            np.testing.assert_allclose(getattr(back, attr), getattr(m, attr), rtol=1e-8, atol=1e-10)
    with pytest.raises(ShapeError, match="already continuous"):
        m.to_continuous()


# ----------------------------------------------------------------------------- ports
def test_select_reorders_ports_and_lists_unknown_names():
    m = _rand_model(output_units=["K", "mK", "W"])
    s = m.select(inputs=["u1"], outputs=["y2", "y0"])
    assert s.inputs == ("u1",) and s.outputs == ("y2", "y0") and s.output_units == (u.W, u.K)
    np.testing.assert_array_equal(s.C, m.C[[2, 0]])
    np.testing.assert_array_equal(s.D, m.D[[2, 0]][:, [1]])
    np.testing.assert_array_equal(s.A, m.A)
    with pytest.raises(KeyError, match="has no output 'F'; its outputs are: y0, y1, y2"):
        m.select(outputs=["F"])
    with pytest.raises(KeyError, match="has no input 'H3'; its inputs are: u0, u1"):
        m.select(inputs=["H3"])
    with pytest.raises(ShapeError, match="more than once"):
        m.select(outputs=["y0", "y0"])


def test_append_is_block_diagonal():
    a = _rand_model(seed=1, n=2, m=1, p=1, inputs=["a"], outputs=["ya"])
    b = _rand_model(seed=2, n=3, m=2, p=1, inputs=["b1", "b2"], outputs=["yb"])
    c = lp.ssm.append([a, b])
    np.testing.assert_array_equal(c.A, sla.block_diag(a.A, b.A))
    np.testing.assert_array_equal(c.B, sla.block_diag(a.B, b.B))
    np.testing.assert_array_equal(c.D, sla.block_diag(a.D, b.D))
    assert c.inputs == ("a", "b1", "b2") and c.outputs == ("ya", "yb")
    assert c.states == (
        "rand1.x1",
        "rand1.x2",
        "rand2.x1",
        "rand2.x2",
        "x3",
    )  # clashing names qualified
    with pytest.raises(ShapeError, match="input 'a' exists in both"):
        lp.ssm.append([a, a.select()])


def test_series_by_name_with_unit_conversion():
    g1 = _siso(-1.0, 1.0, 2.0, 0.0, "P", "T", "W", "mK", name="g1")
    g2 = _siso(-3.0, 1.0, 1.0, 0.5, "T", "F", "K", "N", name="g2")
    s = lp.ssm.series(g1, g2)
    assert s.inputs == ("P",) and s.outputs == ("F",) and s.n_states == 2
    for f in (0.0, 0.05, 0.3):
        z = 2j * np.pi * f
        want = (1.0 / (z + 3.0) + 0.5) * 1e-3 * (2.0 / (z + 1.0))  # mK -> K factor 1e-3
        np.testing.assert_allclose(_tf(s, z)[0, 0], want, rtol=1e-13)
    g3 = _siso(-3.0, 1.0, 1.0, 0.0, "temp", "F", "K", "N")
    assert lp.ssm.series(g1, g3, connections={"temp": "T"}).n_states == 2
    with pytest.raises(KeyError, match="has no output 'temp'; its outputs are: T"):
        lp.ssm.series(g1, g3)
    bad = lp.StateSpaceModel(
        [[-3.0]], [[1.0]], [[1.0]], [[0.0]], inputs=["T"], outputs=["F"], input_units="W"
    )
    with pytest.raises(
        UnitError,
        match=r"output 'T' of model 'g1' \(first\) is in \[mK\] but input 'T' of second is in "
        r"\[W\]",
    ):
        lp.ssm.series(g1, bad)


def test_parallel_matches_by_name():
    a = _rand_model(seed=7, n=2, m=2, p=2)
    b0 = _rand_model(seed=8, n=3, m=2, p=2, output_units="mK")
    b = b0.select(inputs=["u1", "u0"], outputs=["y1", "y0"])
    p = lp.ssm.parallel(a, b, sign=-1.0)
    assert p.inputs == a.inputs and p.outputs == a.outputs and p.output_units == (u.K, u.K)
    z = 2j * np.pi * 0.1
    np.testing.assert_allclose(_tf(p, z), _tf(a, z) - 1e-3 * _tf(b0, z), rtol=1e-12)
    with pytest.raises(ShapeError, match="same outputs"):
        lp.ssm.parallel(a, b.select(outputs=["y0"]))



@pytest.mark.parametrize("compose", ["series", "parallel"])
def test_chained_compositions_of_unnamed_models_get_unique_state_names(compose, tmp_path):
    # issue 12, defect 2: the fourth link raised "duplicate state names" (a generated
    # prefix "block1.x1" met the "block1.x1" an earlier link had made)
    poles = [1.0, 2.0, 3.0, 5.0, 7.0, 11.0]
    links = [
        lp.StateSpaceModel([[-a]], [[1.0]], [[a]], [[0.0]], inputs=["u"], outputs=["u"])
        for a in poles
    ]
    chain = links[0]
    for link in links[1:]:
        chain = getattr(lp.ssm, compose)(chain, link)
    assert chain.n_states == len(poles) and len(set(chain.states)) == len(poles)
    for f in (0.0, 0.07, 0.4):
        s = 2j * np.pi * f
        terms = [a / (s + a) for a in poles]  # each link: a / (s + a)
        want = np.prod(terms) if compose == "series" else np.sum(terms)
        np.testing.assert_allclose(_tf(chain, s)[0, 0], want, rtol=1e-12)
    again = links[0]
    for link in links[1:]:
        again = getattr(lp.ssm, compose)(again, link)
    assert again.states == chain.states  # deterministic
    assert again.history.node.id == chain.history.node.id
    lp.save(chain, tmp_path / "chain.nc")
    back = lp.load(tmp_path / "chain.nc")
    assert back.states == chain.states
    np.testing.assert_array_equal(lp.replay(back).A, chain.A)


def test_valid_compositions_keep_their_state_names():
    # the naming that worked before the fix of defect 2 is unchanged: shared names are
    # qualified by the block name, or by the block index when the names are equal too
    a = _rand_model(seed=1, n=2, m=1, p=1, inputs=["u"], outputs=["u"], output_units="W")
    b = _rand_model(seed=2, n=2, m=1, p=1, inputs=["u"], outputs=["u"], output_units="W")
    assert lp.ssm.series(a, b).states == ("rand1.x1", "rand1.x2", "rand2.x1", "rand2.x2")
    assert lp.ssm.parallel(a, a).states == ("block0.x1", "block0.x2", "block1.x1", "block1.x2")
    g = lp.StateSpaceModel([[-1.0]], [[1.0]], [[1.0]], [[0.0]], inputs=["u"], outputs=["u"])
    two = lp.ssm.series(g, g)
    assert two.states == ("block0.x1", "block1.x1")
    assert lp.ssm.series(two, g).states == ("block0.x1", "block1.x1", "x1")


def test_feedback_equals_closed_loop_formula():
    # G(s) = 2/(s+1) (W -> K), H = 0.5 W/K: closed loop G/(1 + G H) = 2/(s + 2)
    g = _siso(-1.0, 2.0, 1.0, 0.0, "P", "T", "W", "K", name="g")
    h = _gain(0.5, "T", "P", "K", "W", name="h")
    cl = lp.ssm.feedback(g, h)
    for f in (0.0, 0.1, 1.0):
        z = 2j * np.pi * f
        np.testing.assert_allclose(_tf(cl, z)[0, 0], 2.0 / (z + 2.0), rtol=1e-14)
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(cl.A)), [-2.0])
    pos = lp.ssm.feedback(g, h, sign=1.0)  # positive feedback: 2/(s+1-1) = 2/s
    np.testing.assert_allclose(pos.A, [[0.0]], atol=1e-15)
    unity = lp.ssm.feedback(lp.StateSpaceModel([[-1.0]], [[1.0]], [[1.0]], [[0.0]]))
    np.testing.assert_allclose(unity.A, [[-2.0]])
    stray = lp.StateSpaceModel(
        np.zeros((0, 0)),
        np.zeros((0, 1)),
        np.zeros((1, 0)),
        [[0.5]],
        states=[],
        inputs=["X"],
        outputs=["P"],
    )
    with pytest.raises(
        KeyError, match=r"input 'X'.*is not an output of model 'g'; its outputs are: T"
    ):
        lp.ssm.feedback(g, stray)
    wrong_units = _gain(0.5, "T", "P", "K", "N")
    with pytest.raises(
        UnitError,
        match=r"output 'P' of controller is in \[N\] but input 'P' of model 'g' \(plant\) is in "
        r"\[W\]",
    ):
        lp.ssm.feedback(g, wrong_units)


def test_minreal_removes_uncontrollable_and_unobservable_states():
    # states: x1 controllable+observable, x2 uncontrollable, x3 unobservable
    A = np.diag([-1.0, -2.0, -3.0])
    m = lp.StateSpaceModel(
        A, [[1.0], [0.0], [1.0]], [[1.0, 1.0, 0.0]], [[0.0]], state_units="K", name="nm"
    )
    r = lp.ssm.minreal(m)
    assert r.n_states == 1 and r.states == ("xm1",) and r.state_units == (u.K,)
    np.testing.assert_allclose(r.A, [[-1.0]], atol=1e-12)
    z = 2j * np.pi * 0.2
    np.testing.assert_allclose(_tf(r, z), _tf(m, z), rtol=1e-12)
    minimal = _rand_model()
    same = lp.ssm.minreal(minimal)
    assert same.states == minimal.states and np.array_equal(same.A, minimal.A)


def test_balred_error_within_hankel_bounds():
    m = _rand_model(seed=11, n=6, m=1, p=1)
    r = lp.ssm.balred(m, order=3)
    assert r.n_states == 3 and r.states == ("xb1", "xb2", "xb3")
    lo, hi = r.params["balred_hsv_next"], r.params["balred_error_bound"]
    f = np.logspace(-3, 2, 400)
    err = max(abs(_tf(m, 2j * np.pi * x) - _tf(r, 2j * np.pi * x))[0, 0] for x in f)
    assert lo * (1 - 1e-6) <= err * (1 + 1e-3) and err <= hi * (1 + 1e-9)
    assert lp.ssm.balred(m, tol=1e-300).n_states == 6
    with pytest.raises(ShapeError, match=r"balred.*stable"):
        lp.ssm.balred(lp.StateSpaceModel([[1.0]], [[1.0]], [[1.0]], [[0.0]]))


# ----------------------------------------------------------------------------- queries
def test_poles_and_zeros_are_constants_with_units():
    # (s + 2) / ((s + 1)(s + 3)) in controllable canonical form
    m = lp.StateSpaceModel(
        [[0.0, 1.0], [-3.0, -4.0]], [[0.0], [1.0]], [[2.0, 1.0]], [[0.0]], name="pz"
    )
    p = lp.ssm.poles(m)
    assert isinstance(p, lp.Constant) and p.units == u.rad / u.s and p.value.dtype == complex
    np.testing.assert_allclose(p.value, [-3.0, -1.0], atol=1e-12)
    z = lp.ssm.zeros(m)
    np.testing.assert_allclose(z.value, [-2.0], atol=1e-10)
    pd = lp.ssm.poles(m.discretize(0.1))
    assert pd.units == u.dimensionless_unscaled
    np.testing.assert_allclose(np.sort(pd.value.real), np.exp([-0.3, -0.1]), rtol=1e-12)
    rand = _rand_model(seed=4, n=5)
    np.testing.assert_allclose(
        np.sort_complex(lp.ssm.poles(rand).value),
        np.sort_complex(np.linalg.eigvals(rand.A)),
        rtol=1e-12,
    )
    assert lp.ssm.is_stable(rand) and not lp.ssm.is_stable(
        lp.StateSpaceModel([[0.1]], [[1.0]], [[1.0]], [[0.0]])
    )


def test_dcgain_collection():
    m = _rand_model(seed=2, output_units=["K", "mK", "N"])
    g = lp.ssm.dcgain(m)
    assert isinstance(g, lp.Collection) and g.names[:3] == ("y0/u0", "y0/u1", "y1/u0")
    want = m.D - m.C @ np.linalg.solve(m.A, m.B)
    for i, o in enumerate(m.outputs):
        for j, nm in enumerate(m.inputs):
            c = g[f"{o}/{nm}"]
            assert c.value.shape == ()  # a scalar Constant
            np.testing.assert_allclose(c.value, want[i, j], rtol=1e-12)
            assert c.units == m.output_units[i] / u.W
            assert c.history.selector == f"{o}/{nm}"
    gd = lp.ssm.dcgain(m.discretize(0.3))  # the zero-order hold keeps the DC gain
    np.testing.assert_allclose(gd["y2/u1"].value, want[2, 1], rtol=1e-10)
    with pytest.raises(ShapeError, match="pole at s = 0"):
        lp.ssm.dcgain(lp.StateSpaceModel([[0.0]], [[1.0]], [[1.0]], [[0.0]]))


def test_bode_of_second_order_system_matches_closed_form():
    w0, zeta, gain = 2 * np.pi * 0.1, 0.05, 3.0
    m = _second_order(w0, zeta, gain)
    f = np.logspace(-3, 1, 300)
    fr = lp.ssm.bode(m, f)
    assert fr.names == ("x/F",)
    h = fr["x/F"]
    assert isinstance(h, lp.FrequencySeries) and h.units == u.m / u.N and h.fs is None
    s = 2j * np.pi * f
    want = gain * w0**2 / (s**2 + 2 * zeta * w0 * s + w0**2)
    np.testing.assert_allclose(h.y, want, rtol=1e-12)
    np.testing.assert_array_equal(h.f, f)
    k = np.argmin(abs(f - 0.1))
    assert abs(h.y[k]) > 5 * gain  # resonance peak ~ gain/(2 zeta) = 30
    assert h.history.op == "ssm.frequency_response" and h.history.selector == "x/F"
    # discrete model: G(z) at z = exp(2 pi i f dt), by dense solves
    md = m.discretize(0.5)
    fd = np.linspace(0.0, 0.99, 50)
    hd = md.frequency_response(fd)["x/F"]
    ref = [_tf(md, np.exp(2j * np.pi * x * 0.5))[0, 0] for x in fd]
    np.testing.assert_allclose(hd.y, ref, rtol=1e-10)
    assert hd.fs == 2.0 and hd.units == u.m / u.N
    # ZOH preserves the DC gain
    np.testing.assert_allclose(hd.y[0], gain, rtol=1e-10)


def test_frequency_response_port_selection_and_errors():
    m = _rand_model(output_units=["K", "mK", "N"])
    fr = m.frequency_response([0.0, 0.1], inputs=["u1"], outputs=["y2", "y0"])
    assert fr.names == ("y2/u1", "y0/u1")
    assert fr["y2/u1"].units == u.N / u.W
    np.testing.assert_allclose(fr["y0/u1"].y[1], _tf(m, 2j * np.pi * 0.1)[0, 1], rtol=1e-12)
    with pytest.raises(KeyError, match="its outputs are: y0, y1, y2"):
        m.bode([0.1], outputs=["T"])
    with pytest.raises(ShapeError, match="strictly increasing"):
        m.bode([0.2, 0.1])
    with pytest.raises(ShapeError, match="finite"):
        m.bode([0.1, np.nan])
    with pytest.raises(ShapeError, match="coincides with a pole"):
        lp.StateSpaceModel([[0.0]], [[1.0]], [[1.0]], [[0.0]]).bode([0.0, 1.0])


def test_step_and_impulse_of_first_order_system():
    tau, K = 20.0, 0.5
    m = lp.StateSpaceModel(
        [[-1 / tau]],
        [[K / tau]],
        [[1.0]],
        [[0.0]],
        inputs=["P"],
        outputs=["T"],
        input_units="W",
        output_units="K",
        name="lag",
    )
    st = lp.ssm.step(m, nsecs=100.0, fs=2.0)["T/P"]
    t = np.arange(200) / 2.0
    assert st.units == u.K / u.W and st.fs == 2.0 and st.t0 == 0.0
    np.testing.assert_allclose(st.y, K * (1 - np.exp(-t / tau)), rtol=1e-12, atol=1e-15)
    im = lp.ssm.impulse(m, t=t)["T/P"]
    assert im.units == u.K / (u.W * u.s)
    np.testing.assert_allclose(im.y, K / tau * np.exp(-t / tau), rtol=1e-12)
    md = m.discretize(0.5)
    sd = md.step(nsecs=100.0)["T/P"]
    np.testing.assert_allclose(sd.y, st.y, rtol=1e-12, atol=1e-15)  # ZOH of a step is exact
    idr = md.impulse(nsecs=5.0)["T/P"]
    assert idr.units == u.K / u.W
    np.testing.assert_allclose(
        idr.y[1:], md.C[0, 0] * md.A[0, 0] ** np.arange(9) * md.B[0, 0], rtol=1e-12
    )
    with pytest.raises(ShapeError, match="fs: a continuous model"):
        m.step(nsecs=10.0)
    with pytest.raises(ShapeError, match="does not match the sample time"):
        md.step(nsecs=10.0, fs=1.0)
    with pytest.raises(ShapeError, match="exactly one of nsecs"):
        m.step()


def test_unique_state_names_property():
    # whatever the block names and state names (including ones that look generated), the
    # stacked names are unique, one per state, and each ends with its original state name
    from hypothesis import given, settings
    from hypothesis import strategies as st

    from ltpda_py.ssm._validate import unique_state_names

    atoms = st.sampled_from(["x1", "x2", "block0.x1", "block1.x1", "a.x1", "block0.block1.x1"])
    block = st.tuples(st.sampled_from(["", "a", "block0", "b"]), st.sets(atoms, min_size=1, max_size=3))

    @settings(max_examples=200, deadline=None)
    @given(st.lists(block, min_size=1, max_size=5))
    def check(spec):
        models = [
            lp.StateSpaceModel(
                -np.eye(len(states)),
                np.zeros((len(states), 0)),
                np.zeros((0, len(states))),
                np.zeros((0, 0)),
                states=sorted(states),
                name=name,
            )
            for name, states in spec
        ]
        out = unique_state_names(models)
        originals = [s for m in models for s in m.states]
        assert len(out) == len(originals) and len(set(out)) == len(out)
        assert all(o == s or o.endswith("." + s) for o, s in zip(out, originals))
        assert unique_state_names(models) == out

    check()


def test_pre_split_import_path_still_works():
    # issue 10 split ops.py by concept; the old module re-exports the same operations
    import ltpda_py.ssm.ops as ops

    names = {"append", "balred", "bode", "dcgain", "discretize", "feedback", "frequency_response", "impulse",
             "is_stable", "minreal", "parallel", "poles", "select", "series", "simulate", "step",
             "to_continuous", "zeros"}
    assert set(ops.__all__) == names
    for nm in names:
        assert getattr(ops, nm) is getattr(lp.ssm, nm)
    assert callable(ops._rebuild) and callable(ops._frozen) and callable(ops._qualified)
