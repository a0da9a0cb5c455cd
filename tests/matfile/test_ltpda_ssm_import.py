"""The LTPDA harmonic oscillator: ports, units, parameters, symbolic A, LTPDA's discretisation,
and the simulation that reproduces LTPDA's stored output."""

from __future__ import annotations

from pathlib import Path

import astropy.units as u
import numpy as np
import pytest
import scipy.linalg as sla
import scipy.signal as ss

matio = pytest.importorskip("matio")

import ltpda_py as lp  # noqa: E402
from ltpda_py.core.errors import ShapeError  # noqa: E402
from ltpda_py.matfile import SymbolicMatrixError  # noqa: E402

DATA = Path(__file__).resolve().parents[1] / "data" / "ltpda"
OSC = DATA / "harmonic_osc.mat"
A_EXPR = {"A": [["0", "1"], ["-K/M", "-DAMP/M"]]}


def raw():
    return matio.load_from_mat(str(OSC))["objs"].properties


def test_symbolic_a_is_refused_naming_matrix_and_parameters():
    with pytest.raises(SymbolicMatrixError) as err:
        lp.read_ltpda(OSC)
    msg = str(err.value)
    for word in ("harmonic_osc.mat", "HARMONIC_OSC_1D", "A (blocks", "K", "DAMP", "numeric parameters: M",
                 "symbolic=", "it names the parameters DAMP, K"):
        assert word in msg


def test_oscillator_ports_units_params():
    m = lp.read_ltpda(OSC, symbolic=A_EXPR)
    r = raw()
    assert m.name == "HARMONIC_OSC_1D" and m.dt is None
    assert m.inputs == ("COMMAND.force", "NOISE.readout")
    assert m.outputs == ("HARMONIC_OSC_1D.position",)
    assert m.states == ("HARMONIC_OSC_1D.x", "HARMONIC_OSC_1D.xdot")
    assert m.input_units == (u.kg * u.m / u.s**2, u.m)
    assert m.state_units == (u.m, u.m / u.s) and m.output_units == (u.m,)
    assert m.input_descriptions == ("Force applied to the point-like particle", "readout noise")
    assert m.state_descriptions == ("Position", "Velocity")
    # parameters as stored: symbolic K, DAMP from params, numeric M from numparams
    sym = {str(p.properties["key"][0]): p.properties["val"][0, 0] for p in r["params"].properties["params"].ravel()}
    num = r["numparams"].properties["params"].properties
    assert m.params == {"K": sym["K"], "DAMP": sym["DAMP"], "M": num["val"].properties["options"][0, 0][0, 0]}
    # numeric blocks bit for bit; A evaluated at the stored values
    assert np.array_equal(m.B, np.hstack([r["bmats"][0, 0], r["bmats"][0, 1]]))
    assert np.array_equal(m.C, r["cmats"][0, 0])
    assert np.array_equal(m.D, np.hstack([r["dmats"][0, 0], r["dmats"][0, 1]]))
    assert np.array_equal(m.A, [[0.0, 1.0], [-0.1, -0.1]])
    info = m.history.node.provenance["ltpda_objects"][0]
    assert info["symbolic_params"] == ["K", "DAMP"] and info["numeric_params"] == ["M"]
    assert {p["key"]: p["units"] for p in info["parameters"]}["M"] == "kg"
    assert [b["name"] for b in info["blocks"]["inputs"]] == ["COMMAND", "NOISE"]
    sym = info["symbolic_blocks"]["A"]["HARMONIC_OSC_1D x HARMONIC_OSC_1D"]
    assert sym["serialisation"] == str(r["amats"][0, 0].properties["s"][0])  # kept verbatim
    assert {"K", "DAMP", "_mult"} <= set(sym["identifiers"]) and "M" not in sym["identifiers"]
    assert [s["method"] for s in info["history"]["steps"]] == ["ssm", "setParameters"]
    assert info["history"]["steps"][1]["plist"] == {"NAMES": {"$cell": [[1, 2], ["DAMP", "K"]]},
                                                   "VALUES": {"$matrix": [[1, 2], [0.1, 0.1]]}}


def test_supplied_expressions_must_match_the_stored_numbers():
    bad = {**A_EXPR, "B": [["0", "0"], ["2/M", "0"]]}
    with pytest.raises(ShapeError, match=r"symbolic\['B'\]\[1\]\[0\].*holds the number 1.0"):
        lp.read_ltpda(OSC, symbolic=bad)
    with pytest.raises(ShapeError, match="not parameters of the model"):
        lp.read_ltpda(OSC, symbolic={"A": [["0", "1"], ["-K/MASS", "-DAMP"]]})
    with pytest.raises(ShapeError, match="expected 2 rows of 2"):
        lp.read_ltpda(OSC, symbolic={"A": [["0", "1"]]})
    for evil in ("__import__('os').system('true')", "K.real", "[K][0]", "(lambda: 1)()", "K if K else 1"):
        with pytest.raises(ShapeError, match="not allowed|cannot parse"):
            lp.read_ltpda(OSC, symbolic={"A": [["0", "1"], [evil, "-DAMP"]]})


def test_sympy_expressions_are_recorded_as_text():
    sympy = pytest.importorskip("sympy")
    K, DAMP, M = sympy.symbols("K DAMP M")
    m = lp.read_ltpda(OSC, symbolic={"A": [[0, 1], [-K / M, -DAMP / M]]})
    assert m.history.node.params["symbolic"]["A"][1] == ["-K/M", "-DAMP/M"]
    assert np.array_equal(m.A, [[0.0, 1.0], [-0.1, -0.1]])


def test_ltpda_discretisation_against_independent_formulas():
    m = lp.read_ltpda(OSC, symbolic=A_EXPR)
    md = lp.matfile.ltpda_discretize(m, 0.1)
    Ad, Bd, _, _, _ = ss.cont2discrete((m.A, m.B, m.C, m.D), 0.1, method="zoh")
    assert np.allclose(md.A, sla.expm(m.A * 0.1), rtol=0, atol=1e-15)
    assert np.allclose(md.B, Bd, rtol=0, atol=1e-15)  # LTPDA's series = exact ZOH here
    assert np.allclose(md.C, m.C @ (np.eye(2) + Ad) / 2, rtol=0, atol=1e-15)
    assert np.allclose(md.D, m.D + m.C @ Bd / 2, rtol=0, atol=1e-15)
    plain = lp.matfile.ltpda_discretize(m, 0.1, output_anti_alias=False)
    assert np.array_equal(plain.C, m.C) and np.array_equal(plain.D, m.D)
    assert md.inputs == m.inputs and md.dt == 0.1
    lp.replay(md)


def test_simulation_reproduces_ltpdas_stored_output():
    m = lp.read_ltpda(OSC, symbolic=A_EXPR)
    force, noise, out = (lp.read_ltpda(DATA / f"{n}.mat") for n in ("in", "noise", "out"))
    md = lp.matfile.ltpda_discretize(m, 1.0 / force.fs)
    sim = lp.matfile.ltpda_simulate(md, {"COMMAND.force": force, "NOISE.readout": noise})
    y = sim["HARMONIC_OSC_1D.position"]
    err = np.max(np.abs(y.y - out.y))
    assert err <= 1e-14 * np.max(np.abs(out.y))  # measured 3.9e-15 (1.4e-15 relative)
    assert y.units == out.units and y.t0 == out.t0 and y.epoch == out.epoch
    # the plain zero-order hold (our default) does not reproduce it: LTPDA averaged the output
    zoh = lp.matfile.ltpda_simulate(m.discretize(0.1), {"COMMAND.force": force, "NOISE.readout": noise})
    assert np.max(np.abs(zoh["HARMONIC_OSC_1D.position"].y - out.y)) > 1e-2 * np.max(np.abs(out.y))
    # and the strict simulate refuses LTPDA's unitless, time-shifted inputs instead of guessing
    with pytest.raises(ShapeError, match="t0 = 0.0 s, but inputs\\['COMMAND.force'\\] starts at t0 = -1000.0"):
        md.simulate({"COMMAND.force": force, "NOISE.readout": noise})
    again = lp.replay(y)
    assert again.y.tobytes() == y.y.tobytes()


def test_family_rebuilds_the_model_at_any_parameters():
    fam = lp.matfile.ssm_family(OSC, symbolic=A_EXPR)
    assert fam.names == ("K", "DAMP") and fam.defaults == {"K": 0.1, "DAMP": 0.1}
    assert fam.descriptions["DAMP"] == "Viscous friction coefficient"
    A, B, C, D = fam.matrices(K=0.3, DAMP=0.02)
    assert np.array_equal(A, [[0.0, 1.0], [-0.3, -0.02]])
    assert np.array_equal(B, [[0.0, 0.0], [1.0, 0.0]]) and np.array_equal(C, [[1.0, 0.0]])
    assert np.array_equal(D, [[0.0, 1.0]])
    assert np.array_equal(fam.matrices()[0], [[0.0, 1.0], [-0.1, -0.1]])
    m = fam(K=0.3)
    assert np.array_equal(m.A, [[0.0, 1.0], [-0.3, -0.1]]) and m.params["K"] == 0.3
    assert m.history.node.params["params"] == {"K": 0.3}
    lp.replay(m)
    with pytest.raises(ShapeError, match="not a symbolic parameter.*already substituted"):
        fam.matrices(M=2.0)
    with pytest.raises(SymbolicMatrixError):
        lp.matfile.ssm_family(OSC)
