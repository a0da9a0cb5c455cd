"""Pull study of the EH1 analysis loop: are the quoted uncertainties right?

For ``--n`` seeded realisations of the telemetry at one non-default truth (the pipeline's
``DEFAULT_TRUTH``), run the analysis steps of ``pipelines/eh1_analysis.py`` with the same
settings — thermal ``tdfit`` on the sensor readouts, re-simulated ΔT_x with its propagated
uncertainty, force coefficients from a_x — and collect the pulls (estimate − truth) / σ of

* the four thermal parameters, ``rp_scale``, ``rm_scale`` (degenerate pair, full covariance),
  the best-determined force combination and ``k_x`` (truth: the noise-free projection);
* the re-simulated ΔT_x at t = 1000 s and 5000 s (truth: the true model's ΔT_x).

Reported per quantity: mean, standard deviation and the Kolmogorov–Smirnov p-value against
N(0, 1). Exit status 1 if any mean is off by more than 4 standard errors, a width is outside
[0.8, 1.2], or a KS p-value is below 1e-3.

Run: ``python benchmarks/bench_eh1_pulls.py --n 100 --workers 2 --json pulls.json``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from scipy import stats

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import ltpda_py as lp  # noqa: E402
from ltpda_py.lpf.telemetry import acceleration_noise_psd, sensor_noise_psd  # noqa: E402
from ltpda_py.pipeline import load_pipeline  # noqa: E402

PIPE = load_pipeline(ROOT / "pipelines" / "eh1_analysis.py")
TRUTH = dict(PIPE.DEFAULT_TRUTH)
MESH = 0.023
TIMES = (1000, 5000)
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
    k_true = lp.analysis.force_coefficients(clean["a_x"], heaters, true_model,
                                            lp.lpf.families.force_effects(force_truth, mesh=MESH), noise=a_psd,
                                            propagate=False)["k_x"].values[0]
    facets = [o for o in true_model.outputs if o.startswith("T_EH")]
    combo = PIPE._combinations(facets)["dT_x"]
    true_sim = lp.ssm.simulate(lp.ssm.discretize(true_model, 1.0), heaters)
    dtx = sum(w * true_sim[f].y for f, w in combo.items())
    _STATE.update(heaters=heaters, k_true=k_true, combo=combo, dtx_true=dtx[list(TIMES)], a_psd=a_psd,
                  s_psd=sensor_noise_psd(), start=lp.lpf.families.eh_thermal(),
                  forces=lp.lpf.families.force_effects(mesh=MESH))
    return _STATE


def realisation(seed: int) -> dict[str, float]:
    """Pulls of one seeded realisation."""
    st = _setup()
    tel = lp.lpf.telemetry(st["heaters"], truth=TRUTH, seed=seed, mesh=MESH)
    sensors = {k: tel[k] for k in tel.names if k.startswith("TS_")}
    est = lp.analysis.tdfit(st["start"], sensors, st["heaters"], noise=st["s_psd"])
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
    ap.add_argument("--json", type=Path, default=None, help="write the pulls and the summary here")
    args = ap.parse_args()
    t0 = time.perf_counter()
    seeds = list(range(args.seed0, args.seed0 + args.n))
    if args.workers > 1:
        with ProcessPoolExecutor(args.workers) as pool:
            rows = list(pool.map(realisation, seeds))
    else:
        rows = [realisation(s) for s in seeds]
    elapsed = time.perf_counter() - t0
    keys = [k for k in rows[0] if "chi2" not in k]
    report: dict = {"n": args.n, "truth": TRUTH, "elapsed_s": elapsed, "workers": args.workers, "pulls": {}}
    ok = True
    print(f"{args.n} realisations in {elapsed:.0f} s ({args.workers} workers)")
    print(f"{'quantity':28s} {'mean':>8s} {'std':>7s} {'KS p':>8s}")
    for k in keys:
        p = np.array([r[k] for r in rows])
        mean, std = float(p.mean()), float(p.std(ddof=1))
        ks = float(stats.kstest(p, "norm").pvalue)
        good = abs(mean) < 4 / np.sqrt(p.size) and 0.8 < std < 1.2 and ks > 1e-3
        ok &= good
        report["pulls"][k] = {"mean": mean, "std": std, "ks_pvalue": ks, "ok": bool(good)}
        print(f"{k:28s} {mean:8.3f} {std:7.3f} {ks:8.3g} {'' if good else '  <-- FAIL'}")
    for k in ("thermal chi2/dof", "force chi2/dof"):
        v = np.array([r[k] for r in rows])
        report[k] = {"mean": float(v.mean()), "std": float(v.std(ddof=1))}
        print(f"{k:28s} {v.mean():8.4f} ± {v.std(ddof=1):.4f}")
    if args.json:
        report["rows"] = rows
        args.json.write_text(json.dumps(report, indent=1))
    print("PASS" if ok else "FAIL")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
