"""tdfit of the EH thermal model against the same fit with scipy.optimize on a plain scipy.signal.dlsim residual.

Both fit the four thermal-family parameters to the four sensor readouts of one seeded
telemetry realisation (Table-4 run, 20000 s at 1 Hz), from the nominal start, with the same
objective: residuals whitened by the sensor-noise PSD (10 % Tukey taper, weighted mean
removed, DC dropped). The peer builds the same continuous matrices, discretises them with
``scipy.signal.cont2discrete`` (ZOH), simulates with ``scipy.signal.dlsim`` and whitens with
``scipy.fft``; it minimises with ``scipy.optimize.least_squares`` (TRF, 2-point Jacobian), as
tdfit does. Printed: the wall-clock times, their ratio, and the agreement of the estimates
(max |Δθ| / σ) and of the covariances. Correctness assertion: the estimates agree within
0.01 σ and the standard errors within 1 %.

Run: ``python benchmarks/bench_tdfit.py``.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import scipy.fft
from scipy.optimize import least_squares
from scipy.signal import cont2discrete, dlsim
from scipy.signal.windows import tukey

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import ltpda_py as lp
from ltpda_py.dsp.noise import psd_model

TRUTH = {"heat_capacity_scale": 1.08, "joint_conductance_scale": 0.85, "mount_conductance_scale": 1.2,
         "heater_efficiency": 0.97}


def peer_fit(fam, config, U, data, psd, fs):
    """The same fit, plain scipy: cont2discrete + dlsim residual, least_squares."""
    n = data.shape[1]
    f = np.fft.rfftfreq(n, 1.0 / fs)
    s = psd_model(psd, f[1:])
    w = tukey(n, 0.1)
    var = n * fs * s * np.mean(w**2) / 4.0
    var[-1] *= 2.0  # Nyquist (n even)
    re, im = 1.0 / np.sqrt(var), 1.0 / np.sqrt(var[:-1])
    names = list(fam.names)
    model0 = fam.build(fam.defaults, **config)
    rows = [model0.output_index(o) for o in ("TS_+X_1", "TS_+X_2", "TS_-X_1", "TS_-X_2")]

    def residual(theta):
        m = fam.build(dict(zip(names, theta)), **config)
        ad, bd, cd, dd, _ = cont2discrete((m.A, m.B, m.C[rows], m.D[rows]), 1.0 / fs, method="zoh")
        _, y, _ = dlsim((ad, bd, cd, dd, 1.0 / fs), U.T)
        r = y.T - data
        r = r - (r @ w / w.sum())[:, None]
        x = scipy.fft.rfft(w * r, axis=-1)[:, 1:]
        return np.concatenate([x.real * re, x.imag[:, :-1] * im], axis=-1).ravel()

    lower = [fam.parameter(k).lower for k in names]
    upper = [fam.parameter(k).upper for k in names]
    sol = least_squares(residual, np.ones(len(names)), bounds=(lower, upper), method="trf", jac="2-point",
                        x_scale="jac", xtol=1e-10, ftol=1e-10, gtol=1e-12, max_nfev=200)
    _, sv, vt = np.linalg.svd(sol.jac, full_matrices=False)
    return sol.x, (vt.T / sv**2) @ vt, sol.nfev


def main() -> int:
    h = lp.lpf.heater_inputs()
    heaters = {"H1": h["H1"], "H2": h["H2"]}
    tel = lp.lpf.telemetry(heaters, truth=TRUTH, seed=42, mesh=0.046, acceleration_noise={"level": 0.0})
    sensors = {k: tel[k] for k in ("TS_+X_1", "TS_+X_2", "TS_-X_1", "TS_-X_2")}
    psd = lp.lpf.sensor_noise_psd()
    start = lp.lpf.families.eh_thermal()
    fam = lp.lpf.families.eh_thermal.family
    config = {"geometry": None, "thermal": None, "include_tm_outputs": True, "name": "EH1_thermal"}
    U = np.vstack([h["H1"].y, h["H2"].y])
    data = np.vstack([sensors[k].y for k in sensors])

    t = time.perf_counter()
    est = lp.analysis.tdfit(start, sensors, heaters, noise=psd)
    t_ours = time.perf_counter() - t
    t = time.perf_counter()
    theta, cov, nfev = peer_fit(fam, config, U, data, psd, 1.0)
    t_peer = time.perf_counter() - t

    sig = est.errors
    d_theta = np.max(np.abs(est.values - theta) / sig)
    d_sig = np.max(np.abs(np.sqrt(np.diag(cov)) / sig - 1))
    print(f"tdfit (modal lfilter simulation):           {t_ours:7.2f} s  ({est.model['nfev']} evaluations + "
          f"{2 * len(sig)} for the central-difference covariance)")
    print(f"scipy least_squares + cont2discrete + dlsim: {t_peer:7.2f} s  ({nfev} evaluations)")
    print(f"speed ratio peer / tdfit: {t_peer / t_ours:.1f}")
    print(f"agreement: max |Δθ|/σ = {d_theta:.2e}, max |σ_peer/σ - 1| = {d_sig:.2e}")
    for n, v, e in zip(est.names, est.values, sig):
        print(f"  {n:26s} {v:.6f} ± {e:.2e}  (true {TRUTH[n]}, pull {(v - TRUTH[n]) / e:+.2f})")
    assert d_theta < 1e-2, d_theta
    assert d_sig < 1e-2, d_sig
    return 0


if __name__ == "__main__":
    sys.exit(main())
