"""Model families of the LPF thermal chain: the EH thermal network and the per-effect force block.

Both are registered model families (:mod:`ltpda_py.ssm.family`): operations with named numeric
parameters, so that a fit can rebuild them at any parameter vector and replay.

``lpf.families.eh_thermal`` (W → K)
    The lumped EH thermal network of :mod:`.thermal_network` with four dimensionless
    parameters, all 1 at the packaged EH1 defaults:

    ========================= ====================================================================
    ``heat_capacity_scale``   multiplies every node heat capacity (the specific heat)
    ``joint_conductance_scale`` multiplies the wall-to-wall joint contact conductance per length
    ``mount_conductance_scale`` multiplies the conductance of the mount to the surroundings at T0
    ``heater_efficiency``     fraction of the commanded heater power deposited in the EH
    ========================= ====================================================================

    The in-wall conduction and the radiative couplings (outer surface, TM) stay at their
    physical values. Degeneracy (measured in ``docs/analysis.md``): scaling all heat
    capacities, all conductances and the heater power by one factor leaves every temperature
    unchanged, so only the fixed radiative and in-wall terms separate the common scale of
    the four parameters; their correlations are ≈ 0.999 on the Table-4 run. With the heater
    efficiency fixed, the other three are nearly uncorrelated.

``lpf.families.force_effects`` (K → N, N m)
    The static force/torque block ``D = rp_scale · G_RP + rm_scale · G_RM`` of
    :mod:`.forces`, with inputs ``T_<facet>`` and outputs ``F_x ... tau_z``: per-effect scale
    factors of the radiation-pressure and radiometer gain matrices (both 1 nominally). The
    family is linear in its parameters (see :func:`ltpda_py.analysis.forces.force_coefficients`).
    Version 3 uses the gains of ``lpf.force_block`` version 4; version 2
    (:func:`force_effects_v2`) those of version 3 and version 1 (:func:`force_effects_v1`)
    those of version 2, both kept for replay (:data:`.forces.SCHEMES`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..core.errors import ShapeError
from ..ssm.family import FamilyParameter, model_family
from ..ssm.model import StateSpaceModel, make_ssm
from .exchange import DEFAULT_H
from .forces import AXES, gain_matrix
from .thermal_model import geometry_from
from .thermal_network import ThermalParameters, build_network

__all__ = ["eh_thermal", "force_effects", "force_effects_v1", "force_effects_v2", "THERMAL_PARAMETERS",
           "FORCE_PARAMETERS"]

THERMAL_PARAMETERS = (
    FamilyParameter("heat_capacity_scale", 1.0, "", 1e-3, 1e3, "scale of every EH node heat capacity"),
    FamilyParameter("joint_conductance_scale", 1.0, "", 1e-3, 1e3, "scale of the wall-to-wall joint conductance"),
    FamilyParameter("mount_conductance_scale", 1.0, "", 0.0, 1e3, "scale of the mount conductance to T0"),
    FamilyParameter("heater_efficiency", 1.0, "", 1e-3, 10.0, "deposited / commanded heater power"),
)

FORCE_PARAMETERS = (
    FamilyParameter("rp_scale", 1.0, "", -1e6, 1e6, "scale of the radiation-pressure gain matrix"),
    FamilyParameter("rm_scale", 1.0, "", -1e6, 1e6, "scale of the radiometer gain matrix"),
)


def _thermal_base(thermal: dict[str, Any] | None) -> ThermalParameters:
    try:
        return ThermalParameters.default(**(thermal or {}))
    except (TypeError, ValueError) as exc:
        raise ShapeError(f"thermal: {exc}") from None


@model_family("lpf.families.eh_thermal", 1, THERMAL_PARAMETERS, public_path="lp.lpf.families.eh_thermal")
def eh_thermal(
    parameters: dict[str, float] | None = None,
    geometry: dict[str, Any] | None = None,
    thermal: dict[str, Any] | None = None,
    include_tm_outputs: bool = True,
    name: str = "EH1_thermal",
) -> StateSpaceModel:
    """The EH thermal network as a model family (continuous, W in, K out).

    Parameters
    ----------
    parameters : dict, optional
        Values of ``heat_capacity_scale``, ``joint_conductance_scale``,
        ``mount_conductance_scale``, ``heater_efficiency`` (dimensionless; others nominal, 1).
    geometry : dict, optional
        ``{"side", "gaps", "n"}`` (m, m, facets per edge), as :func:`~ltpda_py.lpf.thermal_model`.
    thermal : dict, optional
        Overrides of the base :class:`~ltpda_py.lpf.thermal_network.ThermalParameters`
        (SI units) to which the scale factors apply.
    include_tm_outputs : bool
        Also output the (zero) TM facet temperatures, so the force blocks assemble completely.
    name : str
        Model name.

    Returns
    -------
    StateSpaceModel
        Inputs the heater groups (``H1``, ``H2``, W); outputs ``T_<facet>`` and the sensors
        ``TS_<wall>_<k>`` (K, relative to T0); ``params`` the four family parameters.
    """
    p = dict(parameters or {})
    base = _thermal_base(thermal)
    try:
        prm = base.replace(
            specific_heat=base.specific_heat * p["heat_capacity_scale"],
            joint_conductance_per_length=base.joint_conductance_per_length * p["joint_conductance_scale"],
            mount_conductance=base.mount_conductance * p["mount_conductance_scale"],
        )
        net = build_network(geometry_from(geometry), prm, include_tm_outputs=include_tm_outputs)
    except (TypeError, ValueError) as exc:
        raise ShapeError(f"eh_thermal: {exc}") from None
    return make_ssm(net.A, net.B * p["heater_efficiency"], net.C, net.D, None, inputs=list(net.input_names),
                    outputs=list(net.output_names), states=list(net.state_names),
                    input_units=list(net.input_units), output_units=list(net.output_units),
                    state_units=list(net.state_units), params=p, name=name,
                    description="LPF EH thermal network family (scaled capacities, joints, mount; heater "
                                "efficiency), T relative to T0")


@model_family("lpf.families.force_effects", 3, FORCE_PARAMETERS, public_path="lp.lpf.families.force_effects")
def force_effects(
    parameters: dict[str, float] | None = None,
    geometry: dict[str, Any] | None = None,
    optics: dict[str, Any] | None = None,
    mesh: float = DEFAULT_H,
    variant: str = "accommodation",
    name: str = "forces_scaled",
) -> StateSpaceModel:
    """Static force/torque block with one scale factor per thermal effect.

    ``D = rp_scale · G_RP + rm_scale · G_RM`` (rows ``F_x, F_y, F_z`` in N/K and
    ``tau_x, tau_y, tau_z`` in N m/K; columns the facets).

    Parameters
    ----------
    parameters : dict, optional
        ``rp_scale``, ``rm_scale`` (dimensionless, nominal 1).
    geometry, optics, mesh, variant
        As for :func:`~ltpda_py.lpf.forces.force_block`.
    name : str
        Model name.

    Returns
    -------
    StateSpaceModel
        No states; inputs ``T_<facet>`` (K); outputs ``F_x ... tau_z`` (N, N m).
    """
    return _force_effects(parameters, geometry, optics, mesh, variant, name, 4)


@model_family("lpf.families.force_effects", 2, FORCE_PARAMETERS, public_path="lp.lpf.families.force_effects_v2")
def force_effects_v2(
    parameters: dict[str, float] | None = None,
    geometry: dict[str, Any] | None = None,
    optics: dict[str, Any] | None = None,
    mesh: float = DEFAULT_H,
    variant: str = "accommodation",
    name: str = "forces_scaled",
) -> StateSpaceModel:
    """Version 2 of :func:`force_effects`: the gains of ``lpf.force_block`` version 3. Kept so
    that files holding version 2 replay bit-exactly; use :func:`force_effects`."""
    return _force_effects(parameters, geometry, optics, mesh, variant, name, 3)


@model_family("lpf.families.force_effects", 1, FORCE_PARAMETERS, public_path="lp.lpf.families.force_effects_v1")
def force_effects_v1(
    parameters: dict[str, float] | None = None,
    geometry: dict[str, Any] | None = None,
    optics: dict[str, Any] | None = None,
    mesh: float = DEFAULT_H,
    variant: str = "accommodation",
    name: str = "forces_scaled",
) -> StateSpaceModel:
    """Version 1 of :func:`force_effects`: the gains of ``lpf.force_block`` version 2. Kept so
    that files holding version 1 replay bit-exactly; use :func:`force_effects`."""
    return _force_effects(parameters, geometry, optics, mesh, variant, name, 2)


def _force_effects(parameters: dict[str, float] | None, geometry: dict[str, Any] | None,
                   optics: dict[str, Any] | None, mesh: float, variant: str, name: str,
                   version: int) -> StateSpaceModel:
    p = dict(parameters or {})
    g_rp = gain_matrix("radiation_pressure", geometry, optics, mesh, variant, version=version)
    g_rm = gain_matrix("radiometer", geometry, optics, mesh, variant, version=version)
    d = p["rp_scale"] * np.asarray(g_rp) + p["rm_scale"] * np.asarray(g_rm)
    names = [f"T_{n}" for n in geometry_from(geometry).facets().names]
    return make_ssm(np.zeros((0, 0)), np.zeros((0, len(names))), np.zeros((6, 0)), d, None, inputs=names,
                    outputs=list(AXES), states=[], input_units="K", output_units=["N"] * 3 + ["N m"] * 3,
                    params=p, name=name,
                    description="LPF TM force/torque gains, radiation pressure and radiometer scaled per effect")
