"""EH1 heater experiment, analysed: from noisy telemetry back to the thermal model and the force coefficients.

The loop of Gibert et al.'s data analysis, on simulated data:

heater commands H1, H2 (Table 4) → **telemetry** simulated at injected "true" parameters
(``truth``: thermal-network scale factors, heater efficiency, per-effect force scales): the
four temperature-sensor readouts (sensor noise, flat + 1/f) and the TM acceleration a_x
(noise at the LPF requirement) → **identify the thermal model** (``tdfit`` of the EH thermal
family to the sensor readouts given the heater commands, residuals whitened by the sensor-noise
PSD, starting from the nominal parameters) → **re-simulate the non-observable facet
temperatures** and ΔT_x, ΔT_y, ΔT_z with the identified model, uncertainty propagated
(linearised, checked by sampling) → **force coefficients** from a_x: radiation-pressure and
radiometer scale factors (with their degeneracy reported) and the total ΔT_x → F_x
coefficient, thermal uncertainty propagated → **posteriors** of the thermal and the force fit by
emcee (seeded; chains, acceptance and autocorrelation times kept; corner plots from the chains).

Every number is made by registered operations: ``ltpda replay DIR/results.nc`` re-creates it
from the file alone. Run ``ltpda run pipelines/eh1_analysis.py --out out_analysis``; inject
other values with ``--set "truth={'heat_capacity_scale': 1.2, 'rp_scale': 0.8}" --set seed=7``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

import ltpda_py as lp
from ltpda_py.lpf.telemetry import DEFAULT_ACCELERATION_NOISE, DEFAULT_SENSOR_NOISE, TRUTH_NAMES

#: Injected by default: values other than the fit's start (the family's nominal 1.0).
DEFAULT_TRUTH: dict[str, float] = {
    "heat_capacity_scale": 1.08, "joint_conductance_scale": 0.85, "mount_conductance_scale": 1.2,
    "heater_efficiency": 0.97, "rp_scale": 1.1, "rm_scale": 0.9,
}
WALLS = ("+X", "-X", "+Y", "-Y", "+Z", "-Z")


def run(
    seed: int = 1,
    truth: dict | None = None,
    fit: tuple = ("heat_capacity_scale", "joint_conductance_scale", "mount_conductance_scale", "heater_efficiency"),
    amplitude: float = 0.010,
    period: float = 2000.0,
    duty: float = 0.5,
    duration: float = 4000.0,
    total: float = 20000.0,
    fs: float = 1.0,
    sensor_noise: dict | None = None,
    acceleration_noise: dict | None = None,
    mesh: float = 0.023,
    tm_mass: float = 1.96,
    n_samples: int = 200,
    mcmc_walkers: int = 12,
    mcmc_steps: int = 800,
    mcmc_force_steps: int = 3000,
) -> dict[str, Any]:
    """Simulate the telemetry and analyse it; returns the named results.

    Parameters
    ----------
    seed : int
        Seed of the telemetry noise.
    truth : dict, optional
        Injected parameters (any of ``ltpda_py.lpf.telemetry.TRUTH_NAMES``), merged over
        :data:`DEFAULT_TRUTH`; the fit starts from the nominal values (all 1).
    fit : tuple of str
        Thermal-family parameters fitted (the others are held at their nominal value).
    amplitude, period, duty, duration, total, fs : float
        Heater run (W, s, fraction, s, s, Hz); defaults: the paper's Table 4.
    sensor_noise : dict, optional
        ``{"level": K/√Hz, "corner": Hz}`` (default 1e-5 K/√Hz, 1 mHz).
    acceleration_noise : dict, optional
        ``{"level", "f_knee", "scale"}`` (default: the LPF requirement).
    mesh : float
        Radiosity-mesh size of the force gains, m (0.023 m: gains within 0.1 % of 0.012 m,
        3× faster; truth and analysis use the same gains).
    tm_mass : float
        TM mass, kg.
    n_samples : int
        Parameter draws of the sampling check of the propagated uncertainty (0: none).
    mcmc_walkers, mcmc_steps : int
        emcee walkers and steps of the thermal-fit posterior (seed ``seed``; the likelihood is
        tdfit's whitened objective with the model rebuilt at every sample).
    mcmc_force_steps : int
        Steps of the force-coefficient posterior (32 walkers, seed ``seed``; a quadratic form).
    """
    inject = {**DEFAULT_TRUTH, **(truth or {})}
    thermal_truth = {k: v for k, v in inject.items() if k in lp.lpf.families.eh_thermal.family.names}
    force_truth = {k: v for k, v in inject.items() if k in lp.lpf.families.force_effects.family.names}
    heaters = lp.lpf.heater_inputs(amplitude=amplitude, period=period, duty=duty, duration=duration, total=total, fs=fs)
    h = {"H1": heaters["H1"], "H2": heaters["H2"]}
    tel = lp.lpf.telemetry(h, truth=inject, seed=seed, sensor_noise=sensor_noise,
                           acceleration_noise=acceleration_noise, mesh=mesh, tm_mass=tm_mass)
    sensors = [k for k in tel.names if k.startswith("TS_")]
    s_spec = {**DEFAULT_SENSOR_NOISE, **(sensor_noise or {})}
    a_spec = {**DEFAULT_ACCELERATION_NOISE, **(acceleration_noise or {})}
    s_psd = lp.lpf.sensor_noise_psd(s_spec["level"], s_spec["corner"])
    a_psd = lp.lpf.acceleration_noise_psd(a_spec["level"], a_spec["f_knee"], a_spec["scale"])

    start = lp.lpf.families.eh_thermal()
    readouts = {k: tel[k] for k in sensors}
    est = lp.analysis.tdfit(start, readouts, h, fit=list(fit), noise=s_psd, name="thermal_fit")
    names = [k for k in TRUTH_NAMES if k in inject]
    res: dict[str, Any] = {"H1": h["H1"], "H2": h["H2"], "thermal_start": start, "thermal_fit": est,
                           "truth": lp.ParameterEstimate([inject[k] for k in names], np.zeros((len(names),) * 2),
                                                         names, name="truth")}
    for k in tel.names:
        res[k] = tel[k]

    fitted = lp.analysis.predict(est, h, outputs=sensors, uncertainty=False, name="sensor_fit")
    for k in sensors:
        res[f"fit:{k}"] = fitted[k].with_name(f"fit:{k}")
        res[f"res:{k}"] = (tel[k] - fitted[k]).with_name(f"res:{k}")
        res[f"asd:res:{k}"] = lp.dsp.spectral.asd(res[f"res:{k}"], nfft=int(4000 * fs), window="bh92",
                                                  detrend_order=1).with_name(f"asd:res:{k}")

    facets = [o for o in start.outputs if o.startswith("T_EH")]
    combos = _combinations(facets)
    resim = lp.analysis.predict(est, h, outputs=facets, combinations=combos, n_samples=n_samples, seed=seed,
                                name="resimulated")
    for k in resim.names:
        res[f"resim:{k}"] = resim[k].with_name(f"resim:{k}")
    true_model = lp.lpf.families.eh_thermal(thermal_truth, name="EH1_thermal_true")
    true_sim = lp.ssm.simulate(lp.ssm.discretize(true_model, 1.0 / fs), h)
    for k in combos:
        acc = None
        for facet, w in combos[k].items():
            term = true_sim[facet] * lp.Constant(w)
            acc = term if acc is None else acc + term
        res[f"true:{k}"] = acc.with_name(f"true:{k}")
    res["thermal_true"] = true_model
    res["mcmc_thermal"] = lp.analysis.estimators.mcmc(est, [readouts, h], nwalkers=mcmc_walkers, nsteps=mcmc_steps,
                                                      seed=seed, name="mcmc_thermal")

    forces = lp.lpf.families.force_effects(mesh=mesh)
    fc = lp.analysis.force_coefficients(tel["a_x"], h, est, forces, tm_mass=tm_mass, noise=a_psd)
    res["forces_model"] = forces
    res["force_effects"] = fc["effects"].with_name("force_effects")
    res["k_x"] = fc["k_x"]
    res["fit:a_x"] = fc["fit:a_x"]
    res["mcmc_forces"] = lp.analysis.estimators.mcmc(fc["effects"], [tel["a_x"], h, est, forces], nwalkers=32,
                                                     nsteps=mcmc_force_steps, seed=seed, name="mcmc_forces")
    res["res:a_x"] = (tel["a_x"] - fc["fit:a_x"]).with_name("res:a_x")
    res["asd:res:a_x"] = lp.dsp.spectral.asd(res["res:a_x"], nfft=int(4000 * fs), window="bh92",
                                             detrend_order=1).with_name("asd:res:a_x")
    clean = lp.lpf.telemetry(h, truth=inject, seed=0, sensor_noise={"level": 0.0}, acceleration_noise={"level": 0.0},
                             mesh=mesh, tm_mass=tm_mass)
    true_fc = lp.analysis.force_coefficients(clean["a_x"], h, true_model, lp.lpf.families.force_effects(
        force_truth, mesh=mesh), tm_mass=tm_mass, noise=a_psd, propagate=False)
    res["truth:k_x"] = true_fc["k_x"].with_name("truth:k_x")
    return res


def _combinations(facets: list[str]) -> dict[str, dict[str, float]]:
    """Face means of the six walls and the differences ΔT_x, ΔT_y, ΔT_z as facet weights."""
    out: dict[str, dict[str, float]] = {}
    for axis in "XYZ":
        up = [f for f in facets if f.startswith(f"T_EH+{axis}_")]
        down = [f for f in facets if f.startswith(f"T_EH-{axis}_")]
        out[f"dT_{axis.lower()}"] = {**{f: 1.0 / len(up) for f in up}, **{f: -1.0 / len(down) for f in down}}
    for wall in WALLS:
        members = [f for f in facets if f.startswith(f"T_EH{wall}_")]
        out[f"T_{wall}_mean"] = {f: 1.0 / len(members) for f in members}
    return out


def _param(name: str, true: float, est: float, sigma: float) -> dict[str, float]:
    return {"true": float(true), "estimate": float(est), "sigma": float(sigma),
            "pull": float((est - true) / sigma) if sigma > 0 else float("nan")}


def summary(results: lp.Collection) -> dict[str, Any]:
    """Estimates against the injected truth, fit quality, degeneracies, propagation check."""
    est = results["thermal_fit"]
    eff = results["force_effects"]
    truth = dict(zip(results["truth"].names, results["truth"].values.tolist()))
    true_thermal = true_force = truth
    params: dict[str, Any] = {}
    for n, v, e in zip(est.names, est.values, est.errors):
        params[n] = _param(n, true_thermal[n], v, e)
    for n, v, e in zip(eff.names, eff.values, eff.errors):
        params[n] = _param(n, true_force[n], v, e)
    k, sk = results["k_x"]["k_x"]
    params["k_x"] = _param("k_x", float(results["truth:k_x"].values[0]), k, sk)
    info = eff.model
    w = info["best_combination_weights"]
    params["force_scale_combination"] = _param(
        "force_scale_combination", sum(w[n] * true_force[n] for n in w), info["best_combination_value"],
        info["best_combination_sigma"])
    lin = [results[k] for k in results.names if k.startswith("resim:") and not k.startswith("resim:sigma_mc:")]
    mcs = [results[f"resim:sigma_mc:{ts.name[len('resim:'):]}"].y for ts in lin]
    floor = 1e-3 * max(float(mc.max()) for mc in mcs)  # channels at rounding level (ΔT_y = 0 by symmetry) excluded
    ratio = [abs(float(np.sqrt(np.mean(ts.dy[mc > floor] ** 2) / np.mean(mc[mc > floor] ** 2))) - 1.0)
             for ts, mc in zip(lin, mcs) if np.any(mc > floor)]
    mcmc = {key: _mcmc_check(results[f"mcmc_{key}"], results[est_key])
            for key, est_key in (("thermal", "thermal_fit"), ("forces", "force_effects"))}
    dtx = results["resim:dT_x"]
    pulls_dtx = (dtx.y - results["true:dT_x"].y) / np.where(dtx.dy > 0, dtx.dy, np.inf)
    return {
        "parameters": params,
        "thermal_fit": {"chi2/dof": est.chi2 / est.dof, "correlation": est.model["correlation"],
                        "names": list(est.names), "condition_number": est.model["condition_number"],
                        "nfev": est.model["nfev"]},
        "forces": {"chi2/dof": eff.chi2 / eff.dof, "degenerate": info["degenerate"],
                   "max_abs_correlation": info["max_abs_correlation"],
                   "degenerate_direction": info["degenerate_direction"],
                   "sigma_along_degenerate_direction": info["sigma_along_degenerate_direction"],
                   "best_combination_weights": w,
                   "k_x chi2/dof": results["k_x"].chi2 / results["k_x"].dof},
        "mcmc": mcmc,
        "propagation": {"max over channels |rms(sigma_linear) / rms(sigma_sampled) - 1|": max(ratio),
                        "median over channels |rms(sigma_linear) / rms(sigma_sampled) - 1|": float(np.median(ratio)),
                        "dT_x: rms of (resim - true) / sigma": float(np.sqrt(np.mean(pulls_dtx**2)))},
    }


def _mcmc_check(mc: lp.Collection, est: Any) -> dict[str, Any]:
    """Posterior against the fit: (mean − estimate)/σ, σ_posterior/σ, the Monte-Carlo error of the
    posterior mean in units of σ (sqrt(τ / (walkers · kept steps))) and the sampler diagnostics."""
    post = mc["posterior"]
    info = post.model
    kept = (info["nsteps"] - info["burn"]) // info["thin"]
    tau = np.array([np.nan if t is None else t for t in info["autocorr_time"]], dtype=float)
    return {"names": list(post.names),
            "seed": info["seed"], "nwalkers": info["nwalkers"], "nsteps": info["nsteps"], "burn": info["burn"],
            "acceptance_fraction": info["acceptance_fraction"], "autocorr_time": info["autocorr_time"],
            "autocorr_reliable (chain > 50 tau)": info["autocorr_reliable"],
            "(posterior mean - estimate) / sigma": ((post.values - est.values) / est.errors).tolist(),
            "posterior sigma / sigma": (post.errors / est.errors).tolist(),
            "mc error of the mean / sigma": np.sqrt(tau / (info["nwalkers"] * kept)).tolist()}


def figures(results: lp.Collection, outdir: Path) -> list[Path]:
    """Data vs model, residuals, their ASD against the noise models, re-simulated ΔT, corner plots."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    outdir = Path(outdir)
    sensors = [k for k in results.names if k.startswith("TS_")]
    paths = []
    fig, axes = plt.subplots(2, len(sensors) // 2 + 1, figsize=(15, 6.5))
    for ax, k in zip(axes.ravel(), sensors + ["a_x"]):
        data, model = results[k], results[f"fit:{k}"]
        unit = "mK" if k.startswith("TS_") else "pm s-2"  # converted: a label's unit is never assumed
        ax.plot(data.t, data.to(unit).y, lw=0.6, label="data")
        ax.plot(model.t, model.to(unit).y, "k", lw=1.0, label="fitted model")
        ax.set(title=k, xlabel="t [s]", ylabel="mK" if k.startswith("TS_") else "1e-12 m s$^{-2}$")
        ax.legend(fontsize=7)
    for ax in axes.ravel()[len(sensors) + 1:]:
        ax.axis("off")
    paths.append(_save(fig, outdir / "data_vs_model.png"))

    fig, axes = plt.subplots(1, 2, figsize=(13, 4))
    for k in sensors:
        r = results[f"res:{k}"]
        axes[0].plot(r.t, r.to("uK").y, lw=0.5, label=k)
    axes[0].set(title="sensor residuals", xlabel="t [s]", ylabel="µK")
    axes[0].legend(fontsize=7)
    r = results["res:a_x"]
    axes[1].plot(r.t, r.to("m s-2").y, lw=0.4)
    axes[1].set(title="a_x residual", xlabel="t [s]", ylabel="m s$^{-2}$")
    paths.append(_save(fig, outdir / "residuals.png"))

    fig, axes = plt.subplots(1, 2, figsize=(13, 4.5))
    s_noise = results["thermal_fit"].model["noise"][sensors[0]]
    for k in sensors:
        a = results[f"asd:res:{k}"]
        axes[0].loglog(a.f[1:], a.y[1:], lw=0.8, label=f"ASD res:{k}")
    f = results[f"asd:res:{sensors[0]}"].f[1:]
    axes[0].loglog(f, np.sqrt(lp.dsp.noise.psd_model(s_noise, f)), "k--", label="sensor-noise model")
    axes[0].set(xlabel="f [Hz]", ylabel="K Hz$^{-1/2}$", title="sensor residuals")
    axes[0].legend(fontsize=7)
    a = results["asd:res:a_x"]
    a_noise = results["force_effects"].model["noise"]
    axes[1].loglog(a.f[1:], a.y[1:], lw=0.8, label="ASD res:a_x")
    axes[1].loglog(a.f[1:], np.sqrt(lp.dsp.noise.psd_model(a_noise, a.f[1:])), "r--", label="LPF requirement")
    axes[1].set(xlabel="f [Hz]", ylabel="m s$^{-2}$ Hz$^{-1/2}$", title="acceleration residual")
    axes[1].legend(fontsize=7)
    paths.append(_save(fig, outdir / "residual_asd.png"))

    fig, axes = plt.subplots(1, 3, figsize=(15, 4))
    for ax, axis in zip(axes, "xyz"):
        p, t = results[f"resim:dT_{axis}"], results[f"true:dT_{axis}"]
        ax.plot(p.t, p.to("mK").y, label="re-simulated (identified model)")
        ax.plot(t.t, t.to("mK").y, "k--", lw=0.8, label="truth (not observable)")
        ax2 = ax.twinx()
        ax2.plot(p.t, p.to("uK").dy, "g", lw=0.7, label="σ (linear)")
        ax2.plot(p.t, results[f"resim:sigma_mc:dT_{axis}"].to("uK").y, "m:", lw=0.9, label="σ (sampled)")
        ax2.set_ylabel("σ [µK]")
        ax.set(title=f"ΔT_{axis}", xlabel="t [s]", ylabel="mK")
        ax.legend(fontsize=7, loc="upper left")
        ax2.legend(fontsize=7, loc="upper right")
    paths.append(_save(fig, outdir / "resimulated_dT.png"))
    truth = dict(zip(results["truth"].names, results["truth"].values.tolist()))
    paths.append(_corner(results["mcmc_thermal"], truth, outdir / "corner_thermal.png"))
    paths.append(_corner(results["mcmc_forces"], truth, outdir / "corner_forces.png"))
    return paths


def _corner(mc: lp.Collection, truth: dict[str, float], path: Path) -> Path:
    """Corner plot of the recorded emcee chains (after burn-in), truth marked."""
    post = mc["posterior"]
    fig = lp.analysis.estimators.corner_plot(mc, truths={k: truth[k] for k in post.names if k in truth})
    info = post.model
    fig.suptitle(f"{mc.name}: emcee posterior\n({info['nwalkers']} walkers x {info['nsteps']} steps, burn "
                 f"{info['burn']}, acceptance {info['acceptance_fraction']:.2f}; blue: truth)", fontsize=9)
    return _save(fig, path)


def _save(fig: Any, path: Path) -> Path:
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
