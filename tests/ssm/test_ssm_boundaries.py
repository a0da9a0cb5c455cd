"""Boundary checks of the state-space layer: bad input gets a library error naming the
argument, never a silently wrong result (units kept, complex data refused, member names
unique). Oracles are computed by hand, with scipy.signal or with python-control."""

import astropy.units as u
import numpy as np
import pytest
import scipy.signal as sig
from hypothesis import given, settings
from hypothesis import strategies as st

import ltpda_py as lp
from ltpda_py.core.errors import ShapeError, UnitError
from ltpda_py.ssm.model import make_ssm

S = lp.StateSpaceModel


def _heater():
    return S([[-0.01]], [[0.5]], [[1.0]], [[0.0]], inputs=["P"], outputs=["T"], states=["T"],
             input_units="W", output_units="K", state_units="K", name="heater")


def _gain(D, inputs, outputs):
    D = np.asarray(D, dtype=float)
    return S(np.zeros((0, 0)), np.zeros((0, D.shape[1])), np.zeros((D.shape[0], 0)), D,
             inputs=inputs, outputs=outputs, states=[])


# --- 1. Quantities for f, t and x0 --------------------------------------------------------
def test_bode_converts_a_quantity_frequency_to_hz():
    fr = _heater().bode(np.array([1.0, 2.0]) * u.mHz)["T/P"]
    f = np.array([1e-3, 2e-3])
    np.testing.assert_allclose(fr.f, f, rtol=1e-15)
    np.testing.assert_allclose(fr.y, 0.5 / (2j * np.pi * f + 0.01), rtol=1e-12)  # by hand


def test_step_converts_a_quantity_time_grid_to_seconds():
    st_ = _heater().step(t=np.arange(3) * u.ms)["T/P"]
    t = np.arange(3) * 1e-3
    assert st_.fs == pytest.approx(1000.0, rel=1e-12)
    np.testing.assert_allclose(st_.y, 50.0 * (1.0 - np.exp(-0.01 * t)), rtol=1e-9, atol=1e-15)


@pytest.mark.parametrize("call", [lambda m: m.bode(np.array([1.0]) * u.s),
                                  lambda m: m.step(t=np.arange(3) * u.Hz),
                                  lambda m: m.impulse(t=np.arange(3) * u.m)])
def test_quantity_of_the_wrong_dimension_is_a_unit_error(call):
    with pytest.raises(UnitError, match=r"^(f|t): .*cannot be converted"):
        call(_heater())


def test_x0_quantity_is_refused_not_stripped():
    md = _heater().discretize(1.0)
    p = lp.TimeSeries(np.zeros(4), fs=1.0, units="W", name="P")
    with pytest.raises(UnitError, match=r"x0: .*Quantity.*state_units"):
        md.simulate({"P": p}, x0=np.array([1.0]) * u.mK)
    y = md.simulate({"P": p}, x0=[1e-3])["T"].y  # plain values in the state unit still work
    np.testing.assert_allclose(y, 1e-3 * np.exp(-0.01 * np.arange(4)), rtol=1e-12)


# --- 2. {port: unit} mappings ---------------------------------------------------------------
def test_units_mapping_is_keyed_by_port_name():
    m = S([[-1.0, 0.0], [0.0, -2.0]], np.eye(2), np.eye(2), np.zeros((2, 2)), inputs=["P", "Q"],
          outputs=["T", "F"], input_units={"Q": "mW", "P": "W"}, output_units={"T": "K", "F": "N"},
          state_units={"x1": "K", "x2": "m"})
    assert m.input_units == (u.W, u.mW) and m.output_units == (u.K, u.N) and m.state_units == (u.K, u.m)
    back = lp.replay(m)
    assert back.input_units == m.input_units


@pytest.mark.parametrize("units", [{"P": "W", "X": "K"}, {}, {"Q": "W"}])
def test_units_mapping_must_name_exactly_the_ports(units):
    with pytest.raises(ShapeError, match=r"input_units: .*exactly the ports \['P'\]"):
        S([[-1.0]], [[1.0]], [[1.0]], [[0.0]], inputs=["P"], input_units=units)


# --- 3. complex, boolean and string matrices -------------------------------------------------
@pytest.mark.parametrize("bad", [np.array([[-1.0 + 5.0j]]), np.array([[-1.0 + 0.0j]]), np.array([[True]]),
                                 [["-1"]], np.array([["-1"]])])
def test_non_real_matrices_are_refused(bad):
    with pytest.raises(ShapeError, match=r"^A: expected a real numeric matrix"):
        S(bad, [[1.0]], [[1.0]], [[0.0]])
    with pytest.raises(ShapeError, match=r"^D: expected a real numeric matrix"):
        S([[-1.0]], [[1.0]], [[1.0]], bad)


def test_from_scipy_refuses_a_complex_system():
    s = sig.StateSpace(np.array([[-1.0 + 5.0j]]), np.array([[1.0]]), np.array([[1.0]]), np.array([[0.0]]))
    with pytest.raises(ShapeError, match=r"sys\['A'\]: expected a real numeric matrix, got complex"):
        lp.ssm.from_scipy(s)
    with pytest.raises(ShapeError, match=r"sys\['B'\]: .*boolean"):
        lp.ssm.from_scipy({"A": [[-1.0]], "B": np.array([[True]]), "C": [[1.0]], "D": [[0.0]]})


# --- 4. '/' in port names ------------------------------------------------------------------------
def test_colliding_member_names_are_refused():
    m = _gain([[1.0, 2.0], [3.0, 4.0]], ["c", "b/c"], ["a/b", "a"])
    for call in (lambda: m.bode(np.array([0.0])), m.dcgain, lambda: m.step(nsecs=2, fs=1.0),
                 lambda: m.impulse(nsecs=2, fs=1.0)):
        with pytest.raises(ShapeError, match=r"'a/b'.*'c'.*'a'.*'b/c'.*'a/b/c'"):
            call()
    fr = m.bode(np.array([0.0]), inputs=["c"])  # a selection without collision is fine
    assert {k: fr[k].y[0].real for k in fr.keys()} == {"a/b/c": 1.0, "a/c": 3.0}


_PORT = st.text(alphabet="ab/", min_size=1, max_size=3)


@settings(max_examples=60, deadline=None)
@given(st.lists(_PORT, min_size=1, max_size=3, unique=True), st.lists(_PORT, min_size=1, max_size=3, unique=True))
def test_member_names_are_unique_or_refused(ins, outs):
    D = np.arange(1.0, 1.0 + len(outs) * len(ins)).reshape(len(outs), len(ins))
    m = _gain(D, ins, outs)
    keys = [f"{o}/{i}" for o in outs for i in ins]
    if len(set(keys)) < len(keys):
        with pytest.raises(ShapeError, match="member name"):
            m.dcgain()
        return
    dc = m.dcgain()
    assert list(dc.keys()) == keys
    for a, o in enumerate(outs):
        for b, i in enumerate(ins):
            assert dc[f"{o}/{i}"].value == D[a, b]  # a static gain: G(0) = D by hand


# --- 5. state series vs output ports -------------------------------------------------------------
def test_state_series_cannot_overwrite_an_output():
    m = S([[0.5]], [[1.0]], [[2.0]], [[0.0]], dt=1.0, inputs=["u"], outputs=["x:T"], states=["T"])
    p = lp.TimeSeries(np.ones(4), fs=1.0, name="u")
    with pytest.raises(ShapeError, match=r"states: .*output port named 'x:T'.*state 'T'"):
        m.simulate({"u": p}, states=True)
    _, y, x = sig.dlsim((m.A, m.B, m.C, m.D, 1.0), np.ones(4))
    np.testing.assert_allclose(m.simulate({"u": p})["x:T"].y, y[:, 0], rtol=1e-14)
    ok = S([[0.5]], [[1.0]], [[2.0]], [[0.0]], dt=1.0, inputs=["u"], outputs=["y"], states=["T"])
    np.testing.assert_allclose(ok.simulate({"u": p}, states=True)["x:T"].y, x[:, 0], rtol=1e-14)


# --- 6. bad unit, params and dt values --------------------------------------------------------------
@pytest.mark.parametrize("kw, err, arg", [
    (dict(input_units=1 * u.W), UnitError, "input_units"),
    (dict(input_units=u.dB(u.mW)), UnitError, "input_units"),
    (dict(input_units=[u.dB(u.mW)]), UnitError, "input_units"),
    (dict(output_units=5), UnitError, "output_units"),
    (dict(state_units=[None, 3]), UnitError, "state_units"),
    (dict(params={"tau": "100"}), ShapeError, "params"),
])
def test_bad_port_units_and_params_get_library_errors(kw, err, arg):
    with pytest.raises(err, match=arg):
        S([[-1.0]], [[1.0]], [[1.0]], [[0.0]], **kw)


def test_make_ssm_refuses_a_string_dt():
    with pytest.raises(ShapeError, match=r"^dt: "):
        make_ssm([[-1.0]], [[1.0]], [[1.0]], [[0.0]], dt="1")


# --- 7. / 8. python-control ---------------------------------------------------------------------
def test_to_control_refuses_a_dot_in_a_port_name():
    m = S([[-1.0]], [[1.0]], [[1.0]], [[0.0]], inputs=["u"], outputs=["F.x"])
    with pytest.raises(ShapeError, match=r"'F\.x'.*python-control"):
        m.to_control()
    ok = S([[-1.0]], [[1.0]], [[1.0]], [[0.0]], inputs=["u"], outputs=["F"], states=["blk.x"])
    c = ok.to_control()  # '.' in a state name is allowed by python-control
    assert list(c.state_labels) == ["blk.x"] and complex(c(1j)) == pytest.approx(1 / (1j + 1))


def test_from_control_keeps_the_system_name():
    import control

    m = S([[-1.0]], [[1.0]], [[1.0]], [[0.0]], inputs=["P"], outputs=["T"], name="heater")
    back = lp.ssm.from_control(m.to_control())
    assert back.name == "heater" and lp.replay(back).name == "heater"
    assert lp.ssm.from_control(m.to_control(), name="other").name == "other"
    assert lp.ssm.from_control(control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])).name == ""  # made-up 'sys[k]'


# --- 9. fit dt vs the responses' fs -------------------------------------------------------------
def test_fit_refuses_a_dt_that_disagrees_with_the_data():
    md = S([[-0.01]], [[0.5]], [[1.0]], [[0.0]], inputs=["P"], outputs=["T"]).discretize(1.0)
    fr = md.bode(np.geomspace(1e-4, 0.2, 40))
    with pytest.raises(ShapeError, match=r"dt: 2\.0 s .*fs = 1\.0 Hz"):
        lp.ssm.fit(fr, order=1, dt=2.0, input_name="P")
    fd = lp.ssm.fit(fr, order=1, dt=1.0, input_name="P")
    assert fd.poles().value[0].real == pytest.approx(np.exp(-0.01), rel=1e-9)  # zoh pole by hand


# --- 10. descriptions and numpy port names ----------------------------------------------------------
def test_none_description_is_empty_and_numpy_names_are_accepted():
    m = S([[-1.0]], [[1.0]], [[1.0]], [[0.0]], inputs=np.array(["P"]), outputs=np.array(["T"]),
          states=np.array(["x"]), input_descriptions=[None], output_descriptions={"T": None})
    assert m.inputs == ("P",) and m.outputs == ("T",) and m.states == ("x",)
    assert m.input_descriptions == ("",) and m.output_descriptions == ("",)
    assert lp.replay(m).inputs == ("P",)
