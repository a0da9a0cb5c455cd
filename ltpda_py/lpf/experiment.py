"""Heater-injection experiments on an LPF Electrode Housing (EH).

A :class:`HeaterExperiment` is a frozen, validated description of one heater run of the
LPF Experiment Master Plan, defaulting to the run of Gibert et al., Table 4:

=================  ==========================================
housing            EH1
heaters            H1 (+X wall) and H2 (−X wall), alternately
period             2000 s
duty cycle         50 %
power              10 mW per heater group (5 mW per physical heater)
heating duration   4000 s (from ``start``)
total signal       20000 s
sampling           1 Hz
=================  ==========================================

It builds the heater power series (plain numpy arrays, W) that drive the thermal network
(:mod:`ltpda_py.lpf.thermal_network`). It does not depend on the ``ltpda_py`` core; a
pipeline turns its arrays into ``TimeSeries`` objects.

Definitions (modelling choices, documented here once)
-----------------------------------------------------
*Alternately.*  With ``n = len(heaters)`` heater groups, each period is split into ``n``
equal slots of ``period / n``; group ``k`` (0-based, in the order given) switches on at the
beginning of slot ``k`` and stays on for ``duty * period``.  For the Table-4 run
(``n = 2``, duty 0.5) this means: H1 is on during the first half of every period, H2
during the second half, so exactly one group is on at any time while heating::

    t [s]   0 ──── 1000 ──── 2000 ──── 3000 ──── 4000 ─────────── 20000
    H1      ████████          ████████
    H2                ████████          ████████

*Duty cycle* is the on-fraction of the period of each group, so alternation requires
``duty <= 1 / n`` (otherwise groups would overlap); ``n = 1`` gives an ordinary square wave.

*Power.*  ``amplitude`` is the total power of the active group in W; it is shared equally
by the ``heaters_per_group`` physical heaters of the group (Table 4: 10 mW → 5 mW each).
Physical heaters are named ``"<group>_<k>"``, ``k = 1 … heaters_per_group``
(``"H1_1"``, ``"H1_2"``), the same names the thermal network uses.

*Sampling.*  Sample ``i`` is at ``t_i = i / fs``, ``i = 0 … total * fs − 1``, relative to the
start of the signal; a sample holds the power applied during ``[t_i, t_i + 1/fs)``
(zero-order hold, which is what a ZOH-discretised state-space model expects).  All
switching instants (``start``, slot and on-time boundaries, end of heating) must fall on
the sample grid; anything else is rejected rather than rounded.

*Heating window.*  The heaters run over ``[start, start + duration)``; a cycle cut by the
end of the window is truncated.  After it the powers are zero until ``total``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["TABLE4", "HeaterExperiment"]

#: Relative tolerance used to decide that a time lies on the sample grid.
_GRID_TOL = 1e-9


def _on_grid(value: float, fs: float) -> bool:
    """Return True if ``value * fs`` is an integer within a relative tolerance."""
    x = value * fs
    return abs(x - round(x)) <= _GRID_TOL * max(1.0, abs(x))


@dataclass(frozen=True)
class HeaterExperiment:
    """Description of one alternating heater run on an Electrode Housing.

    Parameters
    ----------
    housing : str
        Which electrode housing is heated (``"EH1"`` or ``"EH2"``); informational.
    heaters : tuple of str
        Heater groups in switching order; group ``k`` is on in slot ``k`` of each period.
    amplitude : float
        Power of the active group, W (shared equally by its physical heaters).
    heaters_per_group : int
        Number of physical heaters in each group.
    period : float
        Period of the switching pattern, s.
    duty : float
        On-fraction of the period for each group, ``0 < duty <= 1 / len(heaters)``.
    start : float
        Start of heating, s after the start of the signal.
    duration : float
        Heating duration, s.
    total : float
        Total signal length, s (``start + duration <= total``).
    fs : float
        Sampling frequency, Hz.
    name : str
        Label of the run.

    Raises
    ------
    ValueError
        If any parameter is non-finite, out of range or does not fit the sample grid or
        the total duration; the message names the parameter.

    Examples
    --------
    >>> exp = HeaterExperiment()            # the paper's Table-4 run
    >>> p = exp.heater_powers()
    >>> float(p["H1"][0]), float(p["H2"][0]), float(p["H2"][1000])
    (0.01, 0.0, 0.01)
    >>> float(exp.heater_powers(per="heater")["H1_2"][0])
    0.005
    """

    housing: str = "EH1"
    heaters: tuple[str, ...] = ("H1", "H2")
    amplitude: float = 0.010
    heaters_per_group: int = 2
    period: float = 2000.0
    duty: float = 0.5
    start: float = 0.0
    duration: float = 4000.0
    total: float = 20000.0
    fs: float = 1.0
    name: str = "EH1 alternating heater run (Gibert et al., Table 4)"

    def __post_init__(self) -> None:
        if isinstance(self.heaters, str) or not isinstance(self.heaters, tuple | list):
            raise ValueError(f"heaters must be a tuple of heater-group names, got {self.heaters!r}")
        object.__setattr__(self, "heaters", tuple(self.heaters))
        if not self.heaters:
            raise ValueError("heaters must name at least one heater group")
        for h in self.heaters:
            if not isinstance(h, str) or not h:
                raise ValueError(f"heaters must be non-empty strings, got {h!r}")
        if len(set(self.heaters)) != len(self.heaters):
            raise ValueError(f"heaters must be unique, got {self.heaters!r}")
        if not isinstance(self.housing, str) or not self.housing:
            raise ValueError(f"housing must be a non-empty string, got {self.housing!r}")
        if (
            isinstance(self.heaters_per_group, bool)
            or not isinstance(self.heaters_per_group, int | np.integer)
            or self.heaters_per_group < 1
        ):
            raise ValueError(
                f"heaters_per_group must be an integer >= 1, got {self.heaters_per_group!r}"
            )
        for field in ("amplitude", "period", "duty", "start", "duration", "total", "fs"):
            value = getattr(self, field)
            if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
                raise ValueError(f"{field} must be a real number, got {value!r}")
            if not math.isfinite(float(value)):
                raise ValueError(f"{field} must be finite, got {value!r}")
            object.__setattr__(self, field, float(value))
        for field in ("amplitude", "period", "duration", "total", "fs"):
            if getattr(self, field) <= 0.0:
                raise ValueError(f"{field} must be > 0, got {getattr(self, field)!r}")
        if self.start < 0.0:
            raise ValueError(f"start must be >= 0 s, got {self.start!r}")
        n = len(self.heaters)
        if not 0.0 < self.duty <= 1.0 / n:
            raise ValueError(
                f"duty must be in (0, 1/len(heaters)] = (0, {1.0 / n:g}] so that the "
                f"{n} alternating groups do not overlap, got {self.duty!r}"
            )
        if self.start + self.duration > self.total * (1.0 + _GRID_TOL):
            raise ValueError(
                f"duration: heating ends at start + duration = "
                f"{self.start + self.duration:g} s, after the end of the signal "
                f"(total = {self.total:g} s)"
            )
        grid = {
            "total": self.total,
            "start": self.start,
            "duration": self.duration,
            "period": self.period / n,
            "duty": self.duty * self.period,
        }
        for field, value in grid.items():
            if not _on_grid(value, self.fs):
                what = {
                    "period": "period / len(heaters)",
                    "duty": "duty * period",
                }.get(field, field)
                raise ValueError(
                    f"{field}: {what} = {value:g} s is not a whole number of samples at "
                    f"fs = {self.fs:g} Hz"
                )
        for k, h in enumerate(self.heaters):
            if k * self.period / n >= self.duration:
                raise ValueError(
                    f"duration = {self.duration:g} s is too short: heater group {h!r} "
                    f"would switch on only {k * self.period / n:g} s after start"
                )

    # ------------------------------------------------------------------ derived values
    @property
    def n_samples(self) -> int:
        """Number of samples of the signal, ``total * fs``."""
        return round(self.total * self.fs)

    @property
    def stop(self) -> float:
        """End of heating, s (``start + duration``)."""
        return self.start + self.duration

    @property
    def heater_names(self) -> tuple[str, ...]:
        """Physical heater names ``"<group>_<k>"`` in group order."""
        return tuple(f"{g}_{k}" for g in self.heaters for k in range(1, self.heaters_per_group + 1))

    def times(self) -> NDArray[np.float64]:
        """Sample times, s after the start of the signal, ``i / fs``."""
        return np.arange(self.n_samples, dtype=float) / self.fs

    def on_intervals(self, group: str) -> list[tuple[float, float]]:
        """Intervals ``[t_on, t_off)`` (s) during which a heater group is on.

        Parameters
        ----------
        group : str
            One of :attr:`heaters`.

        Returns
        -------
        list of tuple of float
            On intervals in time order, truncated at the end of heating.
        """
        if group not in self.heaters:
            raise ValueError(
                f"group {group!r} is not a heater group of this run; valid: {self.heaters}"
            )
        k = self.heaters.index(group)
        slot = self.period / len(self.heaters)
        on = self.duty * self.period
        intervals: list[tuple[float, float]] = []
        n_cycles = math.ceil(self.duration / self.period) + 1
        for c in range(n_cycles):
            t_on = self.start + c * self.period + k * slot
            if t_on >= self.stop - _GRID_TOL * self.period:
                break
            intervals.append((t_on, min(t_on + on, self.stop)))
        return intervals

    def heater_powers(self, per: str = "group") -> dict[str, NDArray[np.float64]]:
        """Heater power series, W, one array of :attr:`n_samples` per input name.

        Parameters
        ----------
        per : {"group", "heater"}
            ``"group"``: one series per group (``"H1"``, ``"H2"``), the group's total power.
            ``"heater"``: one series per physical heater (``"H1_1"``, ``"H1_2"``, …), each
            ``amplitude / heaters_per_group``.

        Returns
        -------
        dict of str to ndarray
            Read-only float arrays, W, sampled at :meth:`times`.
        """
        if per not in ("group", "heater"):
            raise ValueError(f"per must be 'group' or 'heater', got {per!r}")
        idx = np.arange(self.n_samples)
        groups: dict[str, NDArray[np.float64]] = {}
        for g in self.heaters:
            p = np.zeros(self.n_samples)
            for t_on, t_off in self.on_intervals(g):
                i_on, i_off = round(t_on * self.fs), round(t_off * self.fs)
                p[(idx >= i_on) & (idx < i_off)] = self.amplitude
            groups[g] = p
        if per == "group":
            out = groups
        else:
            out = {
                f"{g}_{k}": groups[g] / self.heaters_per_group
                for g in self.heaters
                for k in range(1, self.heaters_per_group + 1)
            }
        for arr in out.values():
            arr.flags.writeable = False
        return out

    def energy(self) -> float:
        """Total heater energy injected over the run, J."""
        return sum(float(np.sum(p)) for p in self.heater_powers().values()) / self.fs


#: The paper's Table-4 run (the defaults of :class:`HeaterExperiment`).
TABLE4 = HeaterExperiment()
