"""Physical parameters of the EH thermal network: heaters, sensors, materials, couplings.

:class:`ThermalParameters` holds every number of the network with its unit and bounds
(:data:`_SCALARS`); :meth:`ThermalParameters.default` reads them from
``ltpda_py/lpf/data/eh1_thermal.json`` (each overridable).  :class:`HeaterSpec` and
:class:`SensorSpec` place the heaters and temperature sensors on EH facets.  The modelling
choices behind the values are in :mod:`ltpda_py.lpf.thermal_network`.
"""

from __future__ import annotations

import functools
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from importlib import resources
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

__all__ = ["PACKAGED_N", "STEFAN_BOLTZMANN", "HeaterSpec", "SensorSpec", "ThermalParameters"]

#: Stefan–Boltzmann constant, W m⁻² K⁻⁴ (CODATA 2018, exact).
STEFAN_BOLTZMANN = 5.670374419e-8

_DATA_FILE = "eh1_thermal.json"
#: Facets per edge (``Geometry.n``) of the split the packaged heater and sensor facets are named for.
PACKAGED_N = 2

#: Scalar parameters: JSON key → (unit string, lower bound, lower bound inclusive, upper bound).
_SCALARS: dict[str, tuple[str, float, bool, float]] = {
    "t0": ("K", 0.0, False, math.inf),
    "density": ("kg m-3", 0.0, False, math.inf),
    "specific_heat": ("J kg-1 K-1", 0.0, False, math.inf),
    "conductivity": ("W m-1 K-1", 0.0, False, math.inf),
    "wall_thickness": ("m", 0.0, False, math.inf),
    "joint_conductance_per_length": ("W m-1 K-1", 0.0, False, math.inf),
    "mount_conductance": ("W K-1", 0.0, True, math.inf),
    "outer_emissivity": ("1", 0.0, True, 1.0),
    "eh_emissivity": ("1", 0.0, False, 1.0),
    "tm_emissivity": ("1", 0.0, False, 1.0),
}


# ----------------------------------------------------------------------------- parameters
@dataclass(frozen=True)
class HeaterSpec:
    """One physical heater.

    Parameters
    ----------
    name : str
        Physical heater name, ``"<group>_<k>"`` by convention (``"H1_1"``).
    group : str
        Heater group it belongs to (``"H1"``).
    facet : str
        Name of the EH facet it sits on (``"EH+X_00"``); validated against the geometry.
    """

    name: str
    group: str
    facet: str

    def __post_init__(self) -> None:
        for f in ("name", "group", "facet"):
            v = getattr(self, f)
            if not isinstance(v, str) or not v:
                raise ValueError(f"heater {f} must be a non-empty string, got {v!r}")


@dataclass(frozen=True)
class SensorSpec:
    """One temperature sensor.

    Parameters
    ----------
    name : str
        Sensor name, e.g. ``"TS_+X_1"``; the output name is the same.
    facet : str
        Name of the EH facet it sits on; validated against the geometry.
    position : tuple of float
        Fractional in-plane position ``(a, b)`` in ``[0, 1]²`` within the facet's
        ``(u_range, v_range)``; ``(0.5, 0.5)`` is the facet centre.
    """

    name: str
    facet: str
    position: tuple[float, float] = (0.5, 0.5)

    def __post_init__(self) -> None:
        for f in ("name", "facet"):
            v = getattr(self, f)
            if not isinstance(v, str) or not v:
                raise ValueError(f"sensor {f} must be a non-empty string, got {v!r}")
        if (
            isinstance(self.position, str | bytes | Mapping)
            or not isinstance(self.position, Sequence | np.ndarray)
            or any(
                isinstance(x, bool | np.bool_) or not isinstance(x, int | float | np.integer | np.floating)
                for x in self.position
            )
        ):
            raise ValueError(
                f"sensor {self.name!r} position must be two real numbers in [0, 1], got {self.position!r}"
            )
        pos = tuple(float(x) for x in self.position)
        if len(pos) != 2 or not all(0.0 <= x <= 1.0 for x in pos):
            raise ValueError(
                f"sensor {self.name!r} position must be two fractions in [0, 1], "
                f"got {self.position!r}"
            )
        object.__setattr__(self, "position", pos)


def _as_heater(h: Any) -> HeaterSpec:
    if isinstance(h, HeaterSpec):
        return h
    if isinstance(h, Mapping):
        return HeaterSpec(
            name=h.get("name", ""), group=h.get("group", ""), facet=h.get("facet", "")
        )
    raise ValueError(f"heaters must be HeaterSpec or mappings, got {h!r}")


def _as_sensor(s: Any) -> SensorSpec:
    if isinstance(s, SensorSpec):
        return s
    if isinstance(s, Mapping):
        return SensorSpec(
            name=s.get("name", ""),
            facet=s.get("facet", ""),
            position=s.get("position", (0.5, 0.5)),
        )
    raise ValueError(f"sensors must be SensorSpec or mappings, got {s!r}")


@dataclass(frozen=True)
class ThermalParameters:
    """Physical parameters of the EH thermal network (SI units).

    Build the defaults with :meth:`default` (which reads ``data/eh1_thermal.json``);
    override any field there or later with :meth:`replace`. Units and one-line provenance of
    every default are in :meth:`units` and :attr:`provenance`.

    Parameters
    ----------
    t0 : float
        Reference temperature of EH, TM and surroundings, K.
    density : float
        EH material density, kg m⁻³.
    specific_heat : float
        EH material specific heat, J kg⁻¹ K⁻¹.
    conductivity : float
        EH material thermal conductivity, W m⁻¹ K⁻¹.
    wall_thickness : float
        EH wall (plate) thickness, m.
    joint_conductance_per_length : float
        Contact conductance of the wall-to-wall joints per unit edge length, W m⁻¹ K⁻¹.
    mount_conductance : float
        Total conductance of the EH mount to the surroundings at T0, W K⁻¹ (spread by area).
    outer_emissivity : float
        Effective emissivity of the outer EH surface towards the surroundings.
    eh_emissivity, tm_emissivity : float
        Inner EH and TM emissivities (EH–TM radiative coupling across the gap).
    heaters : tuple of HeaterSpec
        Physical heaters (mappings with ``name``, ``group``, ``facet`` are accepted).
    sensors : tuple of SensorSpec
        Temperature sensors (mappings with ``name``, ``facet``, ``position`` accepted).
    provenance : mapping
        One-line justification per parameter (informational; not part of equality).

    Raises
    ------
    ValueError
        Naming the parameter, for a non-finite or out-of-range value, duplicate heater or
        sensor names, or a model with no heater.
    """

    t0: float
    density: float
    specific_heat: float
    conductivity: float
    wall_thickness: float
    joint_conductance_per_length: float
    mount_conductance: float
    outer_emissivity: float
    eh_emissivity: float
    tm_emissivity: float
    heaters: tuple[HeaterSpec, ...]
    sensors: tuple[SensorSpec, ...]
    provenance: Mapping[str, str] = field(
        default_factory=lambda: MappingProxyType({}), compare=False, repr=False
    )

    def __post_init__(self) -> None:
        for name, (_, lo, lo_incl, hi) in _SCALARS.items():
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float | np.integer | np.floating):
                raise ValueError(f"{name} must be a real number, got {v!r}")
            v = float(v)
            if not math.isfinite(v):
                raise ValueError(f"{name} must be finite, got {v!r}")
            if (v < lo) or (v == lo and not lo_incl) or v > hi:
                lo_s = "[" if lo_incl else "("
                raise ValueError(f"{name} must be in {lo_s}{lo:g}, {hi:g}], got {v!r}")
            object.__setattr__(self, name, v)
        if isinstance(self.heaters, str | Mapping) or not isinstance(self.heaters, Sequence):
            raise ValueError(f"heaters must be a sequence of heaters, got {self.heaters!r}")
        if isinstance(self.sensors, str | Mapping) or not isinstance(self.sensors, Sequence):
            raise ValueError(f"sensors must be a sequence of sensors, got {self.sensors!r}")
        heaters = tuple(_as_heater(h) for h in self.heaters)
        sensors = tuple(_as_sensor(s) for s in self.sensors)
        if not heaters:
            raise ValueError("heaters must contain at least one heater")
        for what, items in (("heaters", heaters), ("sensors", sensors)):
            names = [x.name for x in items]
            dup = sorted({n for n in names if names.count(n) > 1})
            if dup:
                raise ValueError(f"{what} names must be unique; duplicated: {dup}")
        groups = {h.group for h in heaters}
        clash = sorted(groups & {h.name for h in heaters})
        if clash:
            raise ValueError(f"heaters: group names clash with heater names: {clash}")
        object.__setattr__(self, "heaters", heaters)
        object.__setattr__(self, "sensors", sensors)
        object.__setattr__(self, "provenance", MappingProxyType(dict(self.provenance)))

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_json(cls, path: str | Path | None = None, **overrides: Any) -> ThermalParameters:
        """Load parameters from a JSON file (default: the packaged EH1 file).

        Parameters
        ----------
        path : str or Path, optional
            JSON file with ``parameters`` (``{key: {value, unit, source}}``), ``heaters`` and
            ``sensors``; the packaged ``data/eh1_thermal.json`` if omitted.
        **overrides
            Field values replacing those of the file.

        Raises
        ------
        ValueError
            For a missing parameter, a unit that differs from the expected one, an unknown
            override, or any invalid value.
        """
        if path is None:
            text = resources.files("ltpda_py.lpf").joinpath("data", _DATA_FILE).read_text()
            origin = f"ltpda_py/lpf/data/{_DATA_FILE}"
        else:
            text = Path(path).read_text()
            origin = str(path)
        doc = json.loads(text)
        params = doc.get("parameters", {})
        kwargs: dict[str, Any] = {}
        prov: dict[str, str] = {}
        for key, (unit, *_rest) in _SCALARS.items():
            if key not in params:
                raise ValueError(f"{origin}: parameter {key!r} is missing")
            entry = params[key]
            if entry.get("unit") != unit:
                raise ValueError(
                    f"{origin}: parameter {key!r} must be given in {unit!r}, "
                    f"got {entry.get('unit')!r}"
                )
            kwargs[key] = entry["value"]
            prov[key] = entry.get("source", "")
        unknown = sorted(set(params) - set(_SCALARS))
        if unknown:
            raise ValueError(f"{origin}: unknown parameters {unknown}")
        kwargs["heaters"] = tuple(doc.get("heaters", ()))
        kwargs["sensors"] = tuple(doc.get("sensors", ()))
        for h in kwargs["heaters"]:
            prov[f"heater {h.get('name')}"] = h.get("source", "")
        for s in kwargs["sensors"]:
            prov[f"sensor {s.get('name')}"] = s.get("source", "")
        prov["modelling_choice"] = doc.get("modelling_choice", "")
        valid = {f.name for f in fields(cls)} - {"provenance"}
        bad = sorted(set(overrides) - valid)
        if bad:
            raise ValueError(f"unknown ThermalParameters field(s) {bad}; valid: {sorted(valid)}")
        kwargs.update(overrides)
        return cls(**kwargs, provenance=prov)

    @classmethod
    def default(cls, **overrides: Any) -> ThermalParameters:
        """The packaged EH1 defaults, with optional field overrides."""
        return cls.from_json(None, **overrides)

    def replace(self, **changes: Any) -> ThermalParameters:
        """Return a copy with some fields replaced (validated again)."""
        valid = {f.name for f in fields(self)}
        bad = sorted(set(changes) - valid)
        if bad:
            raise ValueError(f"unknown ThermalParameters field(s) {bad}; valid: {sorted(valid)}")
        return replace(self, **changes)

    @staticmethod
    def units() -> Mapping[str, str]:
        """Unit string of each scalar field."""
        return MappingProxyType({k: v[0] for k, v in _SCALARS.items()})

    # ------------------------------------------------------------------ derived values
    @property
    def groups(self) -> tuple[str, ...]:
        """Heater groups in order of first appearance."""
        return tuple(dict.fromkeys(h.group for h in self.heaters))

    @property
    def radiative_conductance_per_area(self) -> float:
        """Linearised black-body exchange coefficient ``4 σ T0³``, W m⁻² K⁻¹."""
        return 4.0 * STEFAN_BOLTZMANN * self.t0**3

    @property
    def tm_effective_emissivity(self) -> float:
        """Parallel-plate effective emissivity ``1 / (1/ε_EH + 1/ε_TM − 1)``."""
        return 1.0 / (1.0 / self.eh_emissivity + 1.0 / self.tm_emissivity - 1.0)


@functools.lru_cache(maxsize=1)
def _packaged_placements() -> tuple[tuple[HeaterSpec, ...], tuple[SensorSpec, ...]]:
    """The heaters and sensors of the packaged data file (placed on the ``n = 2`` facets)."""
    p = ThermalParameters.default()
    return p.heaters, p.sensors
