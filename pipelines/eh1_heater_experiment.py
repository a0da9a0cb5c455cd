"""EH1 heater experiment of LISA Pathfinder (Gibert et al., Table 4), end to end.

heater powers H1, H2 (alternating, 10 mW, period 2000 s, 50 % duty, 4000 s in a 20000 s run)
→ EH1 thermal state-space model (W → K) → EH facet and sensor temperatures, face means and
differences ΔT_x, ΔT_y, ΔT_z → radiation-pressure and radiometer force/torque blocks (K → N, N m)
assembled with the thermal model by port name → forces and torques per effect and in total
→ TM acceleration F / m → its amplitude spectral density against the LPF requirement, the
matched-filter SNR in 1–30 mHz, and the heater power that would give SNR 50.

Every result is made by registered operations, so ``ltpda replay results.nc`` re-creates it
from the file alone. Run with ``ltpda run pipelines/eh1_heater_experiment.py --out out``;
change any parameter with ``--set name=value``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import ltpda_py as lp
from ltpda_py.lpf.forces import AXES, force_block
from ltpda_py.lpf.requirement import requirement_asd, snr
from ltpda_py.lpf.thermal_model import heater_inputs, thermal_model

WALLS = ("+X", "-X", "+Y", "-Y", "+Z", "-Z")
EFFECTS = {"RP": "radiation pressure", "RM": "radiometer", "": "total"}
TORQUE_SPEC = 1.1e-11  # N m, DC torque specification
KERNELS = ("lpf.gains",)  # compiled kernels of the force gains: compiled in parallel on a first run


def run(
    amplitude: float = 0.010,
    period: float = 2000.0,
    duty: float = 0.5,
    duration: float = 4000.0,
    total: float = 20000.0,
    fs: float = 1.0,
    side: float = 0.046,
    gaps: tuple = (4.0e-3, 2.9e-3, 3.5e-3),
    n: int = 2,
    mesh: float = 0.012,
    wall_thickness: float = 0.015,
    thermal: dict | None = None,
    pressure: float = 1e-5,
    optics: dict | None = None,
    radiometer_variant: str = "accommodation",
    tm_mass: float = 1.96,
    fmin: float = 1e-3,
    fmax: float = 3e-2,
    snr_target: float = 50.0,
) -> dict[str, Any]:
    """Run the experiment; returns the named results.

    Parameters
    ----------
    amplitude : float
        Heater power of the active heater group, W (5 mW per physical heater at 10 mW).
    period, duty, duration, total : float
        Switching period (s), duty cycle of each group, heating duration (s), run length (s).
    fs : float
        Sampling frequency, Hz.
    side, gaps, n : float, tuple, int
        TM side (m), TM–EH gaps along x, y, z (m), facets per wall edge.
    mesh : float
        Base radiosity-mesh size for the force gains, m (the gains are extrapolated over its
        refinements 2, 3, 4; see ``ltpda_py.lpf.exchange``).
    wall_thickness : float
        EH wall thickness in the thermal network, m.
    thermal : dict, optional
        Further thermal-network overrides (``ThermalParameters`` fields, SI units), e.g.
        ``--set "thermal={'mount_conductance': 0.03}"``.
    pressure : float
        Residual gas pressure for the radiometer effect, Pa.
    optics : dict, optional
        Optical / accommodation overrides (``eps_tm, rho_tm, eps_eh, rho_eh`` for radiation
        pressure; ``rm_rho_tm, rm_rho_eh, rm_eps_tm, rm_eps_eh`` for the radiometer; ``T0``), e.g.
        ``--set "optics={'rho_eh': 0.9, 'eps_eh': 0.1}"``.
    radiometer_variant : str
        ``"accommodation"`` (default) or ``"paper_equivalent_emissivity"``.
    tm_mass : float
        Test-mass mass, kg.
    fmin, fmax : float
        Band of the SNR, Hz.
    snr_target : float
        SNR for which the required heater power is reported.
    """
    geometry = {"side": side, "gaps": list(gaps), "n": n}
    heaters = heater_inputs(amplitude=amplitude, period=period, duty=duty, duration=duration, total=total, fs=fs)
    thermal_block = thermal_model(geometry=geometry, parameters={"wall_thickness": wall_thickness, **(thermal or {})})
    surface = {"p": pressure, **(optics or {})}
    blocks = [force_block(effect, geometry=geometry, optics=surface, mesh=mesh, variant=radiometer_variant)
              for effect in ("radiation_pressure", "radiometer", "total")]
    model = lp.assemble([thermal_block, *blocks], name="EH1_heaters_to_TM_forces")
    sim = model.discretize(dt=1.0 / fs).simulate({"H1": heaters["H1"], "H2": heaters["H2"]})

    res: dict[str, Any] = {"H1": heaters["H1"], "H2": heaters["H2"], "model": model}
    for key in sim.names:
        if key.startswith("T_TM"):
            continue  # the TM is held at T0: these outputs are identically zero
        res[key] = sim[key]
    means = {}
    for wall in WALLS:
        facets = [sim[k] for k in sim.names if k.startswith(f"T_EH{wall}_")]
        acc = facets[0]
        for f in facets[1:]:
            acc = acc + f
        means[wall] = (acc / len(facets)).with_name(f"T_{wall}_mean")
        res[means[wall].name] = means[wall]
    for axis in "XYZ":
        res[f"dT_{axis.lower()}"] = (means[f"+{axis}"] - means[f"-{axis}"]).with_name(f"dT_{axis.lower()}")
    mass = lp.Constant(tm_mass, units="kg", name="m_TM")
    for axis in "xyz":
        res[f"a_{axis}"] = (sim[f"F_{axis}"] / mass).to("m s-2").with_name(f"a_{axis}")
    a_x = res["a_x"]
    res["asd_a_x"] = lp.dsp.spectral.asd(a_x, window="bh92", nfft=int(min(len(a_x), 10000 * fs)),
                                         detrend_order=1).with_name("asd_a_x")
    res["requirement"] = requirement_asd(fmin=fmin, fmax=fmax)
    res["snr_a_x"] = snr(a_x, fmin=fmin, fmax=fmax, name="snr_a_x")
    power = lp.Constant(amplitude, units="W", name="P_heater")
    res["P_for_snr"] = (lp.Constant(snr_target, name="snr_target") / res["snr_a_x"] * power).with_name("P_for_snr")
    return res


def _peak(series: lp.TimeSeries, unit: str) -> float:
    """max |y| in ``unit`` (converted, or UnitError: a label's unit is never assumed)."""
    return float(abs(series.to(unit).y).max())


def _scalar(c: lp.Constant, unit: str) -> float:
    return float(c.to(unit).value)


def summary(results: lp.Collection) -> dict[str, Any]:
    """Peak forces and torques per axis and effect, torque margin, SNR, power for the target SNR."""
    out: dict[str, Any] = {}
    for sfx, label in EFFECTS.items():
        tag = f"_{sfx}" if sfx else ""
        out[f"peak |F| {label} [N]"] = {a: _peak(results[a + tag], "N") for a in AXES[:3]}
        out[f"peak |tau| {label} [N m]"] = {a: _peak(results[a + tag], "N m") for a in AXES[3:]}
    peak_tau = max(out["peak |tau| total [N m]"].values())
    out["torque spec [N m]"] = TORQUE_SPEC
    out["max peak |tau| / spec"] = peak_tau / TORQUE_SPEC
    out["peak |dT| [K]"] = {k: _peak(results[k], "K") for k in ("dT_x", "dT_y", "dT_z")}
    out["SNR a_x (1-30 mHz)"] = _scalar(results["snr_a_x"], "")
    out["heater power for SNR target [W]"] = _scalar(results["P_for_snr"], "W")
    return out


def figures(results: lp.Collection, outdir: Path) -> list[Path]:
    """Inputs; wall temperatures and differences; forces and torques per effect; ASD vs requirement."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    outdir = Path(outdir)
    paths = []

    fig, ax = plt.subplots(figsize=(9, 3.2))
    for key in ("H1", "H2"):
        ax.plot(results[key].t, results[key].to("mW").y, label=key)
    ax.set(xlabel="t [s]", ylabel="P [mW]", title="Heater inputs (EH1)")
    ax.legend()
    paths.append(_save(fig, outdir / "heater_inputs.png"))

    fig, axes = plt.subplots(1, 3, figsize=(14, 3.8), sharex=True)
    for ax, axis in zip(axes, "XYZ"):
        for sign in "+-":
            ts = results[f"T_{sign}{axis}_mean"]
            ax.plot(ts.t, ts.to("mK").y, label=f"{sign}{axis} wall (mean)")
        d = results[f"dT_{axis.lower()}"]
        ax.plot(d.t, d.to("mK").y, "k--", label=f"ΔT_{axis.lower()}")
        ax.set(xlabel="t [s]", ylabel="T − T0 [mK]", title=f"±{axis} walls")
        ax.legend(fontsize=8)
    paths.append(_save(fig, outdir / "temperatures.png"))

    fig, axes = plt.subplots(2, 3, figsize=(14, 6.5), sharex=True)
    for ax, a in zip(axes.ravel(), AXES):
        for sfx, label in EFFECTS.items():
            tag = f"_{sfx}" if sfx else ""
            ts = results[a + tag]
            unit = "N" if a.startswith("F") else "N m"
            ax.plot(ts.t, ts.to(unit).y, label=label, lw=1.6 if not sfx else 1.0)
        ax.set(title=a, ylabel=unit, xlabel="t [s]")
        ax.legend(fontsize=7)
    paths.append(_save(fig, outdir / "forces_torques.png"))

    fig, ax = plt.subplots(figsize=(7, 4.5))
    asd, req = results["asd_a_x"], results["requirement"]
    band = asd.f > 0
    asd_unit = "m s-2 Hz(-1/2)"
    ax.loglog(asd.f[band], asd.to(asd_unit).y[band], label="ASD of a_x (heater signal)")
    ax.loglog(req.f, req.to(asd_unit).y, "r", label="LPF requirement")
    ax.set(xlabel="f [Hz]", ylabel="m s$^{-2}$ Hz$^{-1/2}$",
           title=f"TM acceleration, SNR(1–30 mHz) = {float(results['snr_a_x'].value):.3g}")
    ax.legend()
    paths.append(_save(fig, outdir / "acceleration_asd.png"))
    return paths


def _save(fig: Any, path: Path) -> Path:
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    for ax in fig.axes:
        if ax.get_xscale() == "linear":
            ax.xaxis.set_major_locator(MaxNLocator(5))
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
