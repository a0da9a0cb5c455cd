"""LTPDA's MCMC test on LTPDA's own files (issue 16, "check it on the real files", third check).

LTPDA's test (gulbrillo/LTPDA ``matlab/classes/@MCMC/tests``) fits ``DAMP`` and ``K`` of the
harmonic oscillator to ``out``, given the injection ``in`` and the noise record ``noise``, in the
frequency domain: band 1e-4 to 0.5 Hz, noise PSD with ``Navs`` 5, start (0.1, 0.1), range
[-3, 3], 1200 samples. LTPDA's likelihood is ``-1/2 sum |Y - H U|^2 / S_n`` (``ssm/loglikelihood_core``,
``utils.math.loglikelihood``): here ``analysis.etfe`` (the DFT ratio with the error from the
noise PSD), ``analysis.fdfit`` of the complex estimate and ``analysis.mcmc``.

The model is the frequency response of LTPDA's discretisation of the oscillator (the one that
reproduces ``out`` to 4e-15, ``modifyTimeStep`` "internal": ZOH states, output averaged over the
step), written in the expression language. The oracles: the response of the discretised
state-space matrices (``ltpda_discretize`` of the imported model), the noise-free simulation, and
the parameters the data were made with (K = DAMP = 0.1, stored in the file).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import ltpda_py as lp
from ltpda_py.analysis.estimators import etfe, fdfit, mcmc
from ltpda_py.core.errors import ShapeError, UnitError
from ltpda_py.testing.pulls import check_pulls

pytest.importorskip("matio")

DATA = Path(__file__).resolve().parents[1] / "data" / "ltpda"
SYMBOLIC = {"A": [["0", "1"], ["-K", "-DAMP"]]}
DT = 0.1
TRUTH = {"K": 0.1, "DAMP": 0.1}
BOUNDS = {"K": [-3.0, 3.0], "DAMP": [-3.0, 3.0]}
UNITS = {"K": "kg s^-2", "DAMP": "kg s^-1", "M": "kg", "dt": "s"}
FIXED = {"M": 1.0, "dt": DT}


def oscillator_tf() -> str:
    """Force -> position response of x'' = -(K/M) x - (DAMP/M) x' + F/M, discretised as LTPDA.

    ``Ad = expm(A dt)`` in closed form (``w = sqrt(k - d²/4)``, complex for an overdamped
    oscillator), ``Bd = A⁻¹(Ad - I) B``, ``H_zoh(z) = C (zI - Ad)⁻¹ Bd``; LTPDA's output averaging
    ``y_k = C (x_k + x_{k+1})/2`` multiplies it by ``(1 + z)/2``; ``z = exp(2πi f dt)``.
    """
    k, d = "(K/M)", "(DAMP/M)"
    w = f"(({k} - {d}**2/4)*(1 + 0j))**0.5"
    c, s, e = f"cos({w}*dt)", f"(sin({w}*dt)/{w})", f"exp(-{d}*dt/2)"
    a12, a22 = f"({e}*{s})", f"({e}*({c} - {d}/2*{s}))"
    b1 = f"((1 - {a22} - {d}*{a12})/{k})"
    z = "exp(2j*pi*f*dt)"
    return f"(1 + {z})/2*(({z} - {a22})*{b1} + {a12}**2)/M/({z}**2 - 2*{e}*{c}*{z} + {e}**2)"


MODEL = oscillator_tf()


def _bound_model():
    from ltpda_py.analysis import _expression

    return _expression.parse(MODEL, "f").bind(("K", "DAMP"), FIXED)


def _state_space_response(K: float, DAMP: float, f: np.ndarray) -> np.ndarray:
    fam = lp.matfile.ssm_family(DATA / "harmonic_osc.mat", symbolic=SYMBOLIC)
    md = lp.matfile.ltpda_discretize(fam(K=K, DAMP=DAMP), DT)
    Ad, Bd, Cd, Dd = (np.asarray(m) for m in (md.A, md.B, md.C, md.D))
    zs = np.exp(2j * np.pi * f * DT)
    return np.array([(Cd @ np.linalg.solve(z * np.eye(2) - Ad, Bd[:, :1]) + Dd[:, :1])[0, 0] for z in zs])


@pytest.fixture(scope="module")
def files():
    return {n: lp.read_ltpda(DATA / f"{n}.mat") for n in ("in", "noise", "out")}


@pytest.fixture(scope="module")
def tf(files):
    noise_psd = lp.dsp.spectral.psd(files["noise"], navs=5, detrend_order=1)  # LTPDA: Navs 5, ORDER 1, BH92
    return etfe(files["in"], files["out"], noise_psd, fmin=1e-4, fmax=0.5, input_units="kg m s^-2",
                noise_units="m")


@pytest.fixture(scope="module")
def fit(tf):
    return fdfit(tf, MODEL, p0={"K": 0.1, "DAMP": 0.1}, units=UNITS, fixed=FIXED, bounds=BOUNDS, weights="data")


def test_the_stored_parameters_are_the_truth():
    fam = lp.matfile.ssm_family(DATA / "harmonic_osc.mat", symbolic=SYMBOLIC)
    assert fam.defaults == TRUTH
    assert fam(K=0.1, DAMP=0.1).params["M"] == 1.0


@pytest.mark.parametrize(("K", "DAMP"), [(0.1, 0.1), (0.3, 0.02), (2.0, 1.5), (0.05, 1.0), (-0.2, 0.4)])
def test_the_expression_is_the_discretised_models_response(K, DAMP):
    """Against the frequency response of ltpda_discretize's matrices (under- and overdamped,
    and a negative spring: the range LTPDA searches)."""
    f = np.linspace(1e-3, 0.5, 60)
    want = _state_space_response(K, DAMP, f)
    got = _bound_model()(np.array([K, DAMP]), f)
    np.testing.assert_allclose(got, want, rtol=2e-11, atol=0)


def test_the_continuous_form_is_close_in_this_band(fit, tf):
    """The continuous response 1/(K - M ω² + iω DAMP) differs from the discretised one by 2.6e-3
    relative at the injection (0.2 Hz), but the information sits at the resonance (0.05 Hz,
    ω dt = 0.03): fitted with it, K and DAMP move by less than 0.1 σ (measured 0.04 σ, 0.05 σ)."""
    fam = lp.matfile.ssm_family(DATA / "harmonic_osc.mat", symbolic=SYMBOLIC)
    A, B, C, D = fam.matrices()
    cont = (C @ np.linalg.solve(2j * np.pi * 0.2 * np.eye(2) - A, B[:, :1]) + D[:, :1])[0, 0]
    disc = _state_space_response(0.1, 0.1, np.array([0.2]))[0]
    assert 2e-3 < abs(cont - disc) / abs(disc) < 3e-3
    other = fdfit(tf, "1/(K - M*(2*pi*f)**2 + 2j*pi*f*DAMP)", p0={"K": 0.1, "DAMP": 0.1},
                  units={k: UNITS[k] for k in ("K", "DAMP", "M")}, fixed={"M": 1.0}, bounds=BOUNDS, weights="data")
    sig = dict(zip(fit.names, np.sqrt(np.diag(np.asarray(fit.cov)))))
    for p in ("K", "DAMP"):
        shift = abs(other.values[list(other.names).index(p)] - fit.values[list(fit.names).index(p)]) / sig[p]
        assert 1e-3 < shift < 0.1, (p, shift)


def test_etfe_of_the_noise_free_response_is_the_frequency_response(files):
    """The simulation without noise, divided by the input in the DFT, is H(f) at every bin: the
    oscillator is at rest before the injection and has decayed (e^-15) 300 s after it; the rest
    of the ring-down wraps round the DFT (measured: 8.5e-6 relative at most where the input's
    DFT is above 1e-3 of its peak, 4e-9 at the peak; |y| 1e-6 at the end, 2.76 at most)."""
    osc = lp.read_ltpda(DATA / "harmonic_osc.mat", symbolic=SYMBOLIC)
    md = lp.matfile.ltpda_discretize(osc, DT)
    quiet = files["noise"] * 0.0
    clean = lp.matfile.ltpda_simulate(md, {"COMMAND.force": files["in"], "NOISE.readout": quiet})
    flat = lp.FrequencySeries(np.linspace(0.0, 5.0, 11), np.full(11, 1e-3), units="m2 / Hz", name="flat")
    h = etfe(files["in"], clean["HARMONIC_OSC_1D.position"], flat, fmin=0.01, fmax=0.5, input_units="kg m s^-2")
    want = _bound_model()(np.array([0.1, 0.1]), np.asarray(h.f))
    u = np.abs(np.fft.rfft(np.asarray(files["in"].y)))[np.isin(np.fft.rfftfreq(16000, DT), h.f)]
    strong = u > 1e-3 * u.max()
    np.testing.assert_allclose(np.asarray(h.y)[strong], want[strong], rtol=3e-5)
    peak = np.argmax(u)
    assert abs(h.y[peak] / want[peak] - 1) < 1e-7


def test_ltpdas_window_would_bias_damp(files, fit):
    """Why no window: LTPDA's preprocess multiplies input and output by its default window (BH92
    over the whole record) before the DFT. A window does not commute with the oscillator (decay
    time 20 s), so the ratio is no longer H: the same fit then gives DAMP = 0.10818, 17 σ of the
    unwindowed fit from the truth (K 0.10017, 1.2 σ). Unwindowed, the ratio is H to 8.5e-6
    (test above)."""
    from ltpda_py.dsp.windows import get_window

    w = get_window("bh92", len(files["in"]))
    grid = {"fs": 10.0, "t0": files["in"].t0, "epoch": files["in"].epoch}
    win_in = lp.TimeSeries(np.asarray(files["in"].y) * w, name="in*w", **grid)
    win_out = lp.TimeSeries(np.asarray(files["out"].y) * w, units="m", name="out*w", **grid)
    noise_psd = lp.dsp.spectral.psd(files["noise"], navs=5, detrend_order=1)
    h = etfe(win_in, win_out, noise_psd, fmin=1e-4, fmax=0.5, input_units="kg m s^-2", noise_units="m")
    biased = fdfit(h, MODEL, p0={"K": 0.1, "DAMP": 0.1}, units=UNITS, fixed=FIXED, bounds=BOUNDS, weights="data")
    j, i = list(biased.names).index("DAMP"), list(fit.names).index("DAMP")
    sig = np.sqrt(fit.cov[i][i])
    assert (biased.values[j] - TRUTH["DAMP"]) / sig > 10
    assert abs(fit.values[i] - TRUTH["DAMP"]) < 3 * sig


def test_etfe_errors_are_calibrated_by_pulls():
    """Output = white noise of known σ and input = a burst: Re and Im of Ĥ/(dy/√2) are unit
    normal over the bins (the exact PSD 2σ²/fs given as a flat spectrum). Measured over 3998
    values: mean 0.01, std 1.004, KS p 0.63."""
    fs, n, sigma = 10.0, 4000, 0.3
    t = np.arange(n) / fs
    u = np.where((t > 50) & (t < 250), np.sin(2 * np.pi * 0.2 * t) + 0.1 * np.sin(2 * np.pi * 1.3 * t), 0.0)
    inp = lp.TimeSeries(u, fs=fs, units="N", name="u")
    rng = np.random.default_rng(16)
    out = lp.TimeSeries(sigma * rng.standard_normal(n), fs=fs, units="m", name="n")
    f = np.linspace(0.0, 5.0, 11)
    flat = lp.FrequencySeries(f, np.full(f.size, 2 * sigma**2 / fs), units="m2 / Hz", name="S")
    h = etfe(inp, out, flat)
    z = np.asarray(h.y) / (np.asarray(h.dy) / np.sqrt(2.0))
    check_pulls(np.concatenate([z.real, z.imag]), label="etfe")


def test_fit_converges_from_ltpdas_start_and_recovers_the_truth(fit, tf):
    names = list(fit.names)
    sig = np.sqrt(np.diag(np.asarray(fit.cov)))
    pulls = {p: (fit.values[i] - TRUTH[p]) / sig[i] for i, p in enumerate(names)}
    # measured: DAMP = 0.099556 ± 0.000470 (pull -0.95), K = 0.099720 ± 0.000144 (pull -1.95)
    assert all(abs(v) < 3.0 for v in pulls.values()), pulls
    assert fit.model["at_bound"] == []
    assert abs(fit.chi2 - fit.dof) < 4 * np.sqrt(2 * fit.dof)  # χ² consistent with its dof
    # LTPDA's own Fisher covariance of this test (test_MCMC_input_types 'cov'): σ_DAMP 4.2e-4,
    # σ_K 1.3e-4 (same data, BH92-windowed DFTs); ours within 25 %
    assert sig[names.index("DAMP")] == pytest.approx(np.sqrt(1.74203263643076e-07), rel=0.25)
    assert sig[names.index("K")] == pytest.approx(np.sqrt(1.66273793345002e-08), rel=0.25)
    for start in ({"K": 1.0, "DAMP": 1.0}, {"K": 0.5, "DAMP": 0.01}):
        other = fdfit(tf, MODEL, p0=start, units=UNITS, fixed=FIXED, bounds=BOUNDS, weights="data")
        np.testing.assert_allclose(other.values, fit.values, rtol=1e-7)


def test_mcmc_posterior_agrees_with_the_fit_and_replays(fit, tf, tmp_path):
    post = mcmc(fit, tf, nwalkers=16, nsteps=1200, seed=16, bounds=BOUNDS)
    p = post["posterior"]
    sig = np.sqrt(np.diag(np.asarray(fit.cov)))
    # the MC error of the mean is ~ sigma/sqrt(n_eff) ~ 0.04 sigma here
    assert np.all(np.abs(np.asarray(p.values) - np.asarray(fit.values)) < 0.25 * sig)
    np.testing.assert_allclose(np.sqrt(np.diag(np.asarray(p.cov))), sig, rtol=0.15)
    assert 0.3 < p.model["acceptance_fraction"] < 0.9
    tau = np.asarray(p.model["autocorr_time"], dtype=float)
    assert np.all(np.isfinite(tau)) and np.all(tau < 1200 / 20)
    # replay from a saved file, through the import node that re-reads and hashes the MAT-files
    lp.save(post, tmp_path / "post.nc")
    back = lp.load(tmp_path / "post.nc")
    again = lp.replay(back)
    assert np.asarray(again["chain:K"].value).tobytes() == np.asarray(post["chain:K"].value).tobytes()
    assert np.asarray(again["posterior"].values).tobytes() == np.asarray(p.values).tobytes()
    ops = {n.op for n in back["posterior"].history.nodes()}
    assert {"ltpda.read_mat", "dsp.psd", "analysis.etfe", "analysis.fdfit", "analysis.mcmc"} <= ops


def test_fit_replays_bit_exactly(fit):
    again = lp.replay(fit)
    assert np.asarray(again.values).tobytes() == np.asarray(fit.values).tobytes()
    assert np.asarray(again.cov).tobytes() == np.asarray(fit.cov).tobytes()


def test_etfe_refuses_bad_input(files):
    noise_psd = lp.dsp.spectral.psd(files["noise"], navs=5)
    with pytest.raises(ShapeError, match="time grid"):
        etfe(files["in"], files["noise"], noise_psd)  # noise starts 1000 s later, at another epoch
    with pytest.raises(UnitError, match="noise PSD"):
        etfe(files["in"], files["out"], noise_psd)  # a dimensionless PSD for an output in m
    with pytest.raises(UnitError, match="input_units"):
        etfe(files["out"], files["out"], noise_psd, input_units="N", noise_units="m")  # m is not N
    with pytest.raises(ShapeError, match="no DFT bin"):
        etfe(files["in"], files["out"], noise_psd, fmin=6.0, noise_units="m")
    zero = files["in"] * 0.0
    with pytest.raises(ShapeError, match="zero"):
        etfe(zero, files["out"], noise_psd, noise_units="m")
    with pytest.raises(TypeError, match="noise_psd"):
        etfe(files["in"], files["out"], files["noise"])
