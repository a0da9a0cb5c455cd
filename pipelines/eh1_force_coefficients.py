"""Force coefficients of EH1: ΔT_x → F_x per effect, for Monte-Carlo studies of their spread.

The coefficient of each effect is the force along x per kelvin of temperature difference
between the +X and −X EH walls (+0.5 K on every +X facet, −0.5 K on every −X facet, the other
facets at T0), computed by the effect's static force block. Every number is made by recorded
operations, so a sweep of this pipeline (``ltpda sweep``) replays from its files. The worked
example of docs/scale-out.md varies the EH emissivity and the residual gas pressure:

    ltpda sweep pipelines/eh1_force_coefficients.py --samples 20 --seed 1 \\
        --vary optics.eps_eh=uniform:0.03:0.07 --vary pressure=normal:1e-5:2e-6 --out mc
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import ltpda_py as lp
from ltpda_py.lpf.forces import force_block

EFFECTS = {"RP": "radiation_pressure", "RM": "radiometer", "": "total"}


def run(pressure: float = 1e-5, optics: dict | None = None, mesh: float = 0.024, n: int = 2,
        nsecs: float = 4.0) -> dict[str, Any]:
    """ΔT_x → F_x coefficients (N/K) of radiation pressure, radiometer effect and their total.

    Parameters
    ----------
    pressure : float
        Residual gas pressure, Pa.
    optics : dict, optional
        Optical overrides (``eps_tm, rho_tm, eps_eh, rho_eh``, ``rm_*``), as in the EH1 pipeline.
    mesh : float
        Base radiosity-mesh size of the gains, m.
    n : int
        Facets per wall edge.
    nsecs : float
        Length of the constant test input, s (any length gives the same static coefficient).
    """
    geometry = {"n": n}
    surface = {"p": pressure, **(optics or {})}
    res: dict[str, Any] = {}
    for tag, effect in EFFECTS.items():
        block = force_block(effect, geometry=geometry, optics=surface, mesh=mesh)
        inputs = {}
        for port in block.inputs:
            if port.startswith(("T_EH+X_", "T_EH-X_")):
                level = 0.5 if port.startswith("T_EH+X_") else -0.5
                inputs[port] = lp.waveform.step(fs=1.0, nsecs=nsecs, at=0.0, amplitude=level, units="K", name=port)
        out = block.discretize(dt=1.0).simulate(inputs, zero_missing=True)
        fx = f"F_x_{tag}" if tag else "F_x"
        key = f"k_x_{tag}" if tag else "k_x"
        res[key] = (out[fx].mean() / lp.Constant(1.0, units="K", name="dT_x")).with_name(key)
    return res


def summary(results: lp.Collection) -> dict[str, Any]:
    """The coefficients in N/K (negative: a warmer +X wall pushes the TM towards −X)."""
    return {k: float(results[k].value) for k in results.names}


def figures(results: lp.Collection, outdir: Path) -> list[Path]:
    """No per-member figures (the sweep plots the spread)."""
    return []
