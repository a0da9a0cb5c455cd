"""The two thermal effects as parameters of the linear exchange.

Radiation pressure emits ``dE = 4 ε σ T0³ A dT`` with momentum scale ``1/c``; the radiometer
effect (free-molecular gas) 'emits' ``(1 − ρ) A dT`` (or the paper's equivalent emissivities)
with momentum scale ``3 p / (8 T0)``, so that two infinite plates give PHYSICS.md Eq. 3.
:func:`_rp_params` and :func:`_rm_params` turn the physical inputs into the
``(emission_per_kelvin, reflectivity, momentum_scale)`` of
:func:`~.solve.exchange_gains`, with the input checks.
"""

from __future__ import annotations

import numpy as np
from scipy.constants import c as SPEED_OF_LIGHT
from scipy.constants import sigma as STEFAN_BOLTZMANN

from ..geometry import SurfaceOptics

__all__ = ["EH_OPTICS", "TM_OPTICS"]

#: Paper Table 2 optics (radiation pressure): TM and EH.
TM_OPTICS: SurfaceOptics = SurfaceOptics(0.02, 0.98)
EH_OPTICS: SurfaceOptics = SurfaceOptics(0.05, 0.95)


def _rp_params(tm: SurfaceOptics = TM_OPTICS, eh: SurfaceOptics = EH_OPTICS,
               T0: float = 293.0):
    T0 = _check_T0(T0)
    k = 4.0 * STEFAN_BOLTZMANN * T0**3
    return ((k * eh.emissivity, k * tm.emissivity), (eh.reflectivity, tm.reflectivity),
            1.0 / SPEED_OF_LIGHT)


def _rm_params(p: float = 1e-5, T0: float = 293.0, rho_tm: float = 0.8, rho_eh: float = 0.8,
               variant: str = "accommodation", *, eps_tm: float = 0.02, eps_eh: float = 0.05):
    T0 = _check_T0(T0)
    if not (np.isfinite(p) and p >= 0):
        raise ValueError(f"p (pressure, Pa) must be finite and >= 0, got {p!r}")
    for name, v in (("rho_tm", rho_tm), ("rho_eh", rho_eh), ("eps_tm", eps_tm),
                    ("eps_eh", eps_eh)):
        if not (0.0 <= v <= 1.0):
            raise ValueError(f"{name} must be in [0, 1], got {v!r}")
    if variant == "accommodation":
        emis = (1.0 - rho_eh, 1.0 - rho_tm)
    elif variant == "paper_equivalent_emissivity":
        if eps_tm + rho_tm > 1 or eps_eh + rho_eh > 1:
            raise ValueError("eps + rho must be <= 1 for each surface")
        emis = (eps_eh, eps_tm)
    else:
        raise ValueError(
            "variant must be 'accommodation' or 'paper_equivalent_emissivity', "
            f"got {variant!r}"
        )
    return emis, (rho_eh, rho_tm), 3.0 * p / (8.0 * T0)


def _check_T0(T0: float) -> float:
    if not (np.isfinite(T0) and T0 > 0):
        raise ValueError(f"T0 (temperature, K) must be finite and > 0, got {T0!r}")
    return float(T0)
