"""Pull study of the EH1 analysis loop: are the quoted uncertainties right?

For ``--n`` seeded realisations of the telemetry at one non-default truth (the pipeline's
``DEFAULT_TRUTH``), run the analysis steps of ``pipelines/eh1_analysis.py`` with the same
settings — thermal ``tdfit`` on the sensor readouts, re-simulated ΔT_x with its propagated
uncertainty, force coefficients from a_x — and collect the pulls (estimate − truth) / σ of

* the four thermal parameters, ``rp_scale``, ``rm_scale`` (degenerate pair, full covariance),
  the best-determined force combination and ``k_x`` (truth: the noise-free projection);
* the re-simulated ΔT_x at t = 1000 s and 5000 s (truth: the true model's ΔT_x).

``--thermal-only``: only the thermal fit (cheap; for the bias check with many seeds), with
``--antithetic`` also the fit to the mirrored data (clean − noise): the mean of the two fits
minus the noise-free fit is the second-order (nonlinearity) bias, free of the noise's
first-order scatter. The noise-free fit itself (printed first) is the deterministic bias of the
estimator (model, taper, whitening, offsets, start values).

What is computed once per worker, not per realisation: the heater inputs, the force gains and
the noise-free telemetry (``lp.lpf.telemetry`` with zero noise), the truth of k_x and ΔT_x, the
start and force models. Per realisation only the noise is synthesised — with exactly the streams
of ``lp.lpf.telemetry`` (``SeedSequence(seed).spawn(n_sensors + 1)``), asserted bit-exact
against ``lp.lpf.telemetry`` for the first seed — and the estimators run.

Reported: wall time, CPU time (this process and the workers), load average, per quantity the
mean, standard deviation and Kolmogorov–Smirnov p-value against N(0, 1), and PASS/MISS of the
wall time against the 15-minute target of issue 11. Exit status 1 if any mean is off by more
than 4 standard errors, a width is outside [0.8, 1.2], or a KS p-value is below 1e-3.

Run: ``python benchmarks/bench_eh1_pulls.py --n 100 --workers 2 --json pulls.json``;
``python benchmarks/bench_eh1_pulls.py --thermal-only --n 200 --seed0 5000 --antithetic``.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from functools import partial
from pathlib import Path

import numpy as np
from scipy import stats

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import ltpda_py as lp  # noqa: E402
from ltpda_py.dsp import _noise  # noqa: E402
from ltpda_py.lpf.telemetry import acceleration_noise_psd, sensor_noise_psd  # noqa: E402
from ltpda_py.pipeline import load_pipeline  # noqa: E402

PIPE = load_pipeline(ROOT / "pipelines" / "eh1_analysis.py")
TRUTH = dict(PIPE.DEFAULT_TRUTH)
MESH = 0.023
TIMES = (1000, 5000)
TARGET_S = 900.0
_STATE: dict = {}


def _setup() -> dict:
    if _STATE:
        return _STATE
    h = lp.lpf.heater_inputs()
    heaters = {"H1": h["H1"], "H2": h["H2"]}
    thermal_truth = {k: TRUTH[k] for k in lp.lpf.families.eh_thermal.family.names}
    force_truth = {k: TRUTH[k] for k in lp.lpf.families.force_effects.family.names}
    true_model = lp.lpf.families.eh_thermal(thermal_truth)
    clean = lp.lpf.telemetry(heaters, truth=TRUTH, seed=0, sensor_noise={"level": 0.0},
                             acceleration_noise={"level": 0.0}, mesh=MESH)
    a_psd = acceleration_noise_psd()
    s_psd = sensor_noise_psd()
    forces = lp.lpf.families.force_effects(mesh=MESH)
    k_true = lp.analysis.force_coefficients(clean["a_x"], heaters, true_model,
                                            lp.lpf.families.force_effects(force_truth, mesh=MESH), noise=a_psd,
                                            propagate=False)["k_x"].values[0]
    facets = [o for o in true_model.outputs if o.startswith("T_EH")]
    combo = PIPE._combinations(facets)["dT_x"]
    true_sim = lp.ssm.simulate(lp.ssm.discretize(true_model, 1.0), heaters)
    dtx = sum(w * true_sim[f].y for f, w in combo.items())
    sensors = [k for k in clean.names if k.startswith("TS_")]
    _STATE.update(heaters=heaters, k_true=k_true, combo=combo, dtx_true=dtx[list(TIMES)], a_psd=a_psd,
                  s_psd=s_psd, start=lp.lpf.families.eh_thermal(), forces=forces, clean=clean, sensors=sensors)
    return _STATE


def _noise_of(seed: int) -> dict[str, np.ndarray]:
    """The noise of ``lp.lpf.telemetry(seed=seed)``: same streams, same synthesis."""
    st = _setup()
    ref = st["clean"]["a_x"]
    n, fs = len(ref), ref.fs
    streams = np.random.SeedSequence(seed).spawn(len(st["sensors"]) + 1)
    psds = [st["s_psd"]] * len(st["sensors"]) + [st["a_psd"]]
    return {k: _noise.coloured_noise(n, fs, lambda f, p=p: lp.dsp.noise.psd_model(p, f),
                                     rng=np.random.Generator(np.random.PCG64(ss)), pad=2)
            for k, p, ss in zip(st["sensors"] + ["a_x"], psds, streams)}


def _data(seed: int, sign: float = 1.0) -> dict[str, lp.TimeSeries]:
    st = _setup()
    noise = _noise_of(seed)
    out = {}
    for k, v in noise.items():
        ref = st["clean"][k]
        out[k] = lp.TimeSeries(ref.y + sign * v, fs=ref.fs, t0=ref.t0, units=ref.units, name=k)
    return out


def check_noise(seed: int) -> None:
    """The synthesised data equal ``lp.lpf.telemetry``'s, bit for bit."""
    st = _setup()
    tel = lp.lpf.telemetry(st["heaters"], truth=TRUTH, seed=seed, mesh=MESH)
    mine = _data(seed)
    for k, ts in mine.items():
        assert np.array_equal(ts.y, tel[k].y), f"noise synthesis differs from lp.lpf.telemetry for {k}"


def _thermal(data: dict) -> lp.ParameterEstimate:
    st = _setup()
    return lp.analysis.tdfit(st["start"], {k: data[k] for k in st["sensors"]}, st["heaters"], noise=st["s_psd"])


def noise_free_fit() -> dict[str, float]:
    """(fit to the noise-free data − truth) / σ of that fit's σ: the deterministic bias."""
    st = _setup()
    est = _thermal({k: st["clean"][k] for k in st["sensors"]})
    return {n: (v - TRUTH[n]) / e for n, v, e in zip(est.names, est.values, est.errors)}


def thermal_realisation(seed: int, antithetic: bool = False) -> dict[str, float]:
    """Thermal pulls of one realisation (and the mirrored-noise fit with ``antithetic``)."""
    est = _thermal(_data(seed))
    out = {n: (v - TRUTH[n]) / e for n, v, e in zip(est.names, est.values, est.errors)}
    out["thermal chi2/dof"] = est.chi2 / est.dof
    if antithetic:
        mirror = _thermal(_data(seed, -1.0))
        for n, v, vm, e in zip(est.names, est.values, mirror.values, est.errors):
            out[f"antithetic:{n}"] = (0.5 * (v + vm) - TRUTH[n]) / e
    return out


def realisation(seed: int) -> dict[str, float]:
    """Pulls of one seeded realisation (the whole loop)."""
    st = _setup()
    tel = _data(seed)
    est = _thermal(tel)
    out = {n: (v - TRUTH[n]) / e for n, v, e in zip(est.names, est.values, est.errors)}
    pred = lp.analysis.predict(est, st["heaters"], outputs=list(st["combo"]), combinations={"dT_x": st["combo"]})
    d = pred["dT_x"]
    for t, true in zip(TIMES, st["dtx_true"]):
        out[f"dT_x(t={t} s)"] = (d.y[t] - true) / d.dy[t]
    fc = lp.analysis.force_coefficients(tel["a_x"], st["heaters"], est, st["forces"], noise=st["a_psd"])
    eff = fc["effects"]
    for n, v, e in zip(eff.names, eff.values, eff.errors):
        out[n] = (v - TRUTH[n]) / e
    info = eff.model
    w = info["best_combination_weights"]
    out["force_scale_combination"] = (info["best_combination_value"] - sum(w[n] * TRUTH[n] for n in w)) / \
        info["best_combination_sigma"]
    k, sk = fc["k_x"]["k_x"]
    out["k_x"] = (k - st["k_true"]) / sk
    out["thermal chi2/dof"] = est.chi2 / est.dof
    out["force chi2/dof"] = eff.chi2 / eff.dof
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=100, help="number of realisations")
    ap.add_argument("--seed0", type=int, default=1000, help="first seed")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--thermal-only", action="store_true", help="only the thermal fit")
    ap.add_argument("--antithetic", action="store_true", help="with --thermal-only: also fit the mirrored noise")
    ap.add_argument("--json", type=Path, default=None, help="write the pulls and the summary here")
    args = ap.parse_args()
    load0 = os.getloadavg()
    t0, c0 = time.perf_counter(), time.process_time()
    check_noise(args.seed0)
    bias0 = noise_free_fit() if args.thermal_only else {}
    seeds = list(range(args.seed0, args.seed0 + args.n))
    work = partial(thermal_realisation, antithetic=args.antithetic) if args.thermal_only else realisation
    if args.workers > 1:
        with ProcessPoolExecutor(args.workers) as pool:
            rows = list(pool.map(work, seeds))
    else:
        rows = [work(s) for s in seeds]
    elapsed = time.perf_counter() - t0
    cpu = time.process_time() - c0 + resource.getrusage(resource.RUSAGE_CHILDREN).ru_utime + \
        resource.getrusage(resource.RUSAGE_CHILDREN).ru_stime
    load1 = os.getloadavg()
    keys = [k for k in rows[0] if "chi2" not in k]
    report: dict = {"n": args.n, "seed0": args.seed0, "truth": TRUTH, "elapsed_s": elapsed, "cpu_s": cpu,
                    "workers": args.workers, "load_start": load0, "load_end": load1, "thermal_only": args.thermal_only,
                    "noise_free_fit_bias_sigma": bias0, "pulls": {}}
    ok = True
    print(f"{args.n} realisations (seeds {seeds[0]}..{seeds[-1]}) in {elapsed:.0f} s wall, {cpu:.0f} s CPU "
          f"({args.workers} workers; load average {load0[0]:.1f} at start, {load1[0]:.1f} at end)")
    print(f"per realisation: {cpu / args.n:.2f} s CPU")
    if bias0:
        print("noise-free fit, (estimate - truth) / sigma: " + ", ".join(f"{k} {v:+.2e}" for k, v in bias0.items()))
    print(f"{'quantity':34s} {'mean':>8s} {'± se':>6s} {'std':>7s} {'KS p':>8s}")
    for k in keys:
        p = np.array([r[k] for r in rows])
        mean, std = float(p.mean()), float(p.std(ddof=1))
        se = std / np.sqrt(p.size)
        if k.startswith("antithetic:"):  # a bias estimate, not a pull: no unit-normal test
            report["pulls"][k] = {"mean": mean, "se": se, "std": std}
            print(f"{k:34s} {mean:8.4f} {se:6.4f} {std:7.4f}   (second-order bias, sigma units)")
            continue
        ks = float(stats.kstest(p, "norm").pvalue)
        good = abs(mean) < 4 / np.sqrt(p.size) and 0.8 < std < 1.2 and ks > 1e-3
        ok &= good
        report["pulls"][k] = {"mean": mean, "se": se, "std": std, "ks_pvalue": ks, "ok": bool(good)}
        print(f"{k:34s} {mean:8.3f} {se:6.3f} {std:7.3f} {ks:8.3g} {'' if good else '  <-- FAIL'}")
    for k in [k for k in rows[0] if "chi2" in k]:
        v = np.array([r[k] for r in rows])
        report[k] = {"mean": float(v.mean()), "std": float(v.std(ddof=1))}
        print(f"{k:34s} {v.mean():8.4f} ± {v.std(ddof=1):.4f}")
    if args.json:
        report["rows"] = rows
        args.json.write_text(json.dumps(report, indent=1))
    print("pulls: PASS" if ok else "pulls: FAIL")
    if not args.thermal_only:
        scaled = elapsed * 100 / args.n
        verdict = "PASS" if scaled < TARGET_S else "MISS"
        print(f"time: {elapsed:.0f} s for {args.n} = {scaled:.0f} s per 100 realisations against the "
              f"{TARGET_S:.0f} s target: {verdict} (ratio {scaled / TARGET_S:.2f}; load average {load1[0]:.1f})")
        idle = cpu * 100 / args.n / max(args.workers, 1)
        print(f"CPU-bound estimate on {args.workers} idle cores: {idle:.0f} s per 100 realisations "
              f"(ratio {idle / TARGET_S:.2f} to the target; the wall-clock line above is the measurement)")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
