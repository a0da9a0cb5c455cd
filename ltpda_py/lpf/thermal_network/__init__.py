r"""Lumped thermal network of an LPF Electrode Housing (EH1 by default).

This is our stand-in for the ESATAN model of Gibert et al.: a network of isothermal EH
facet nodes written as

.. math::

    \mathsf{C}\,\dot T = -\mathsf{K}\,T + \mathsf{B}_q\,q, \qquad
    \dot T = A\,T + B\,q,\quad A = -\mathsf{C}^{-1}\mathsf{K},\quad B = \mathsf{C}^{-1}\mathsf{B}_q,

with :math:`T` the temperature deviation from :math:`T_0` (K), :math:`q` the heater powers
(W), :math:`\mathsf{C}` the diagonal matrix of node heat capacities (J/K) and
:math:`\mathsf{K}` the symmetric positive-definite conductance matrix (W/K). Outputs are
the facet temperatures ``T_<facet>`` and the sensor temperatures ``TS_<wall>_<k>`` (K).
Everything is plain numpy; a later step wraps the matrices into a ``StateSpaceModel``.

Modelling choices (all parameters live in ``data/eh1_thermal.json``, each overridable)
--------------------------------------------------------------------------------------
* **Nodes.** One node per EH facet of the geometry (``6 N²``); each wall is a molybdenum
  plate of thickness ``wall_thickness`` over the facet's (inner) area, so a node's heat
  capacity is ``density * specific_heat * wall_thickness * area``. Corner and edge volume
  beyond the inner area, electrodes and insulators are not modelled separately.
* **TM.** Held at constant temperature :math:`T_0`, as in the paper: it is not a state;
  its radiative coupling to each EH facet is a conductance to the fixed node,
  ``4 σ T0³ A / (1/ε_EH + 1/ε_TM − 1)`` (parallel grey plates over the facet area).
* **In-wall conduction.** Finite-volume conduction through the plate between facets that
  share an edge of length ``L``: ``G = k t L / (d_i + d_j)``, ``d`` the in-plane distance of
  each facet centre to the shared edge.
* **Wall-to-wall joints.** Facets of adjacent walls that share a cavity edge are joined
  through the plate (same half-paths) in series with a contact conductance
  ``joint_conductance_per_length * L`` (a bolted joint): ``G = L / ((d_i + d_j)/(k t) + 1/h)``.
  The joints dominate the internal resistance; they are tuned, not measured, so that the
  walls equalise within about 1000 s as in the paper.
* **Surroundings at T0.** Each facet couples to fixed nodes at :math:`T_0` through (a) the
  conductive mount, ``mount_conductance`` spread over the facets by area; (b) radiation from
  the outer face, ``4 σ T0³ ε_out A`` (outer area taken equal to the inner area); (c) the TM
  term above. Radiation between EH facets across the gap and gas conduction at 1e-5 Pa are
  neglected (EH–EH radiation ≈ 1e-4 W/K per facet pair, ≲ 1 % of the joint
  conductances; free-molecular gas conduction smaller still).
* **Heaters.** Each physical heater deposits its power uniformly over its host facet.
  Inputs are either the heater groups (``"H1"``, ``"H2"``; a group's power is shared equally
  by its physical heaters, as in the paper's 10 mW → 2 × 5 mW) or the physical heaters
  (``"H1_1"``, …).
* **Sensors.** A sensor reads its host facet (isothermal) in the coarse network. Its
  position is a fractional point ``(a, b)`` of the facet's in-plane ranges; in a refined
  network it reads the mean of the sub-nodes whose closure contains that point.
* **Finer network (ESATAN stand-in).** :func:`build_network` with ``subdivisions=M`` (or
  :meth:`ThermalNetwork.refined`) splits every facet into ``M × M`` sub-nodes with the same
  physics; facet outputs are the area-weighted means of their sub-nodes. It converges to
  the coarse network at low frequency and resolves the local heating at high frequency;
  :func:`sample_transfer_functions` gives its node-to-node (heater → facet/sensor)
  frequency responses, the input to vector fitting.

Default tuning and what it gives (Table-4 run, 10 mW alternately on H1/H2 for 4000 s)
-------------------------------------------------------------------------------------
Physical values: molybdenum (ρ = 10220 kg/m³, c = 251 J/kg/K, k = 138 W/m/K), 15 mm walls
→ 2.58 kg, 647 J/K. Tuned values: joints 1.6 W/m/K (0.085 W/K per 53 mm edge), mount
0.020 W/K; with outer radiation (4.8 mW/K) and the TM term (1.4 mW/K) the housing couples to
T0 through 26.2 mW/K. Modes: whole housing 24 700 s; wall dipoles 321–327 s (x, y, z);
quadrupoles 215 s; in-wall modes ≤ 7 s. On the Table-4 run (N = 2, face means):
+X reaches 36 mK after the first H1 pulse while −X reaches 7 mK; +X falls only to 23 mK
while H2 heats; both keep climbing (−X peaks at 78 mK at 4000 s); ``|T(+X) − T(−X)|`` peaks
at 29 mK, falls to 2 % of the mean 1000 s after the heaters stop and below 0.5 % after
1500 s; the common temperature then decays to 30 mK at 20000 s. The amplitude follows
from energy: the run injects 40 J and, with a decay time ≫ 4000 s, almost all of it is still
in the housing when the heaters stop (ΔT ≈ 40 J / C ≈ 60 mK for C = 647 J/K). PHYSICS.md
specifies only the qualitative features, not amplitudes; a heavier housing (more thermal
mass through the mount and electrode structure) would scale ΔT down in proportion. Scale
``wall_thickness`` (or the heater power) to explore that; the qualitative behaviour depends
only on the time constants.

Node numbering follows the geometry's facet table (EH facets only, in table order); within
a refined facet, sub-node ``(a, b)`` (first in-plane index slowest) is state
``"<facet>.<a>.<b>"``.

Where each part lives
---------------------
:mod:`.parameters` (what the numbers are: :class:`ThermalParameters`, heaters, sensors),
:mod:`.network` (the network and its builder: :func:`build_network`,
:class:`ThermalNetwork`), :mod:`.responses` (sampled frequency responses:
:func:`sample_transfer_functions`).  All public names are re-exported here.
"""

from __future__ import annotations

from .network import ArrayLikeFloat as ArrayLikeFloat
from .network import ThermalNetwork, build_network
from .parameters import STEFAN_BOLTZMANN, HeaterSpec, SensorSpec, ThermalParameters
from .responses import TransferFunctionSamples, sample_transfer_functions

__all__ = [
    "STEFAN_BOLTZMANN",
    "HeaterSpec",
    "SensorSpec",
    "ThermalNetwork",
    "ThermalParameters",
    "TransferFunctionSamples",
    "build_network",
    "sample_transfer_functions",
]
