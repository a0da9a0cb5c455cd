"""Noise projection: output PSDs of a state-space model from input noise PSDs (LTPDA
``ssm/psd`` and ``ssm/cpsd``).

Version 2 (the default) takes and returns cross spectra in the convention of
:func:`ltpda_py.dsp.spectral.cpsd` version 2 and LTPDA, :math:`[S]_{ab} = \\langle U_a
\\overline{U_b} \\rangle`, so ``cpsd(a, b)`` goes straight in and ``"y,z"`` is what ``cpsd(y, z)``
of the simulated outputs estimates. Version 1 (kept so that its histories replay) used
:math:`\\langle \\overline{U_a} U_b \\rangle`, the convention of ``cpsd`` version 1 and
scipy; given version 2's ``cpsd`` it gave wrong PSDs (the conjugated cross terms).
Internally (both versions) with
:math:`[S_u]_{ab} = \\langle \\overline{U_a} U_b \\rangle`,
and the model's frequency response :math:`H(f)` (outputs × inputs; continuous
:math:`\\sigma = 2\\pi i f`, discrete :math:`\\sigma = e^{2\\pi i f\\,dt}`), the outputs have

.. math::

    S_y(f) = \\overline{H(f)}\\, S_u(f)\\, H(f)^T, \\qquad
    [S_y]_{ii} = \\sum_a |H_{ia}|^2 [S_u]_{aa}
    + 2 \\sum_{a<b} \\mathrm{Re}\\big(\\overline{H_{ia}} [S_u]_{ab} H_{ib}\\big)

(``|H|² S`` for a single input: this is ``H S H^†`` written for the ``conj(X) Y``
convention). Inputs without a PSD are noise-free; inputs without a cross-spectrum are
uncorrelated. Every PSD is converted to its port's ``unit²/Hz`` (a unit that does not convert
is refused) and all must be on the same frequency grid. The model is exact for stationary
inputs; ``tests/analysis/test_noise_projection.py`` compares it with simulation + Welch and
with hand-derived cases.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import astropy.units as u
import numpy as np

from ..core.ao import frozen
from ..core.collection import Collection, make_collection
from ..core.errors import ShapeError, UnitError
from ..core.normalize import name_arg
from ..core.registry import operation
from ..core.series import FrequencySeries
from ..core.units import conversion_factor, unit_div, unit_mul, unit_str
from ..ssm import _analysis
from ..ssm.model import StateSpaceModel

__all__ = ["noise_projection"]

_HZ = u.Hz


def _pairs(value: Any, argument: str) -> list[tuple[str, Any]]:
    if value is None:
        return []
    if isinstance(value, (Mapping, Collection)):
        return list(value.items())
    if isinstance(value, (list, tuple)):
        return [(getattr(v, "name", ""), v) for v in value]
    raise ShapeError(f"{argument}: expected a dict {{input name: FrequencySeries}} or a Collection, "
                     f"got {type(value).__name__}")


def _port(model: StateSpaceModel, key: str, argument: str) -> int:
    if key not in model.inputs:
        raise KeyError(f"{argument}: model {model.name!r} has no input {key!r}; its inputs are: "
                       f"{', '.join(model.inputs)}")
    return model.inputs.index(key)


def _spectrum(spec: Any, want: u.UnitBase, f: np.ndarray | None, argument: str, real: bool) -> np.ndarray:
    if not isinstance(spec, FrequencySeries):
        raise TypeError(f"{argument}: expected a FrequencySeries, got {type(spec).__name__}")
    if f is not None and not np.array_equal(np.asarray(spec.f), f):
        raise ShapeError(f"{argument}: {spec.name!r} is not on the frequency grid of the other spectra")
    try:
        factor = conversion_factor(spec.units, want)
    except UnitError:
        raise UnitError(f"{argument}: {spec.name!r} is in [{unit_str(spec.units) or '1'}], expected "
                        f"[{unit_str(want) or '1'}] for this port") from None
    y = np.asarray(spec.y)
    if not np.all(np.isfinite(y)):
        raise ShapeError(f"{argument}: {spec.name!r} contains NaN or inf")
    if real and (y.dtype.kind == "c" or np.any(y < 0)):
        raise ShapeError(f"{argument}: {spec.name!r} must be a real PSD >= 0")
    return y * factor


@operation("analysis.noise_projection", 2, public_path="lp.analysis.estimators.noise_projection",
           multi_output=True, normalize={"name": name_arg})
def noise_projection(model: StateSpaceModel, inputs: Any, cross: Any = None, outputs: list[str] | None = None,
                     output_cross: bool = False, name: str = "") -> Collection:
    """Output PSDs of a state-space model driven by input noise (LTPDA ``ssm/psd``).

    Parameters
    ----------
    model : StateSpaceModel
        Continuous or discrete model (a discrete one only up to its Nyquist frequency
        ``1/(2 dt)``).
    inputs : dict or Collection
        ``{input port: one-sided PSD}``, each a real FrequencySeries in (port unit)²/Hz (or
        convertible), all on one frequency grid (Hz). Ports not given carry no noise.
    cross : dict, optional
        ``{"a,b": CPSD}``: complex cross spectra ``⟨U_a conj(U_b)⟩`` in [a][b]/Hz between
        two given inputs, the convention of ``lp.dsp.spectral.cpsd(a, b)`` (and LTPDA's);
        ``"b,a"`` is the conjugate and must not be given too. Pairs not given are uncorrelated.
    outputs : list of str, optional
        Output ports to project (default all).
    output_cross : bool
        Also return the output cross spectra ``"<o1>,<o2>"`` (complex).
    name : str
        Collection name (default ``noise_projection(<model name>)``).

    Returns
    -------
    Collection
        One real FrequencySeries per output, named by the port, in (output unit)²/Hz; with
        ``output_cross`` also complex ``"<o1>,<o2>"`` (``⟨Y_o1 conj(Y_o2)⟩``, what ``cpsd`` of
        the two outputs estimates) for each pair of outputs.

    Raises
    ------
    KeyError
        An input or output name the model does not have.
    UnitError
        A spectrum whose unit does not convert to its port's.
    ShapeError
        Different frequency grids, negative or non-finite PSDs, a cross spectrum for an input
        without a PSD, a cross-spectral matrix that is not positive semi-definite, frequencies
        above the Nyquist frequency of a discrete model.
    """
    return _project(model, inputs, cross, outputs, output_cross, name, ltpda_convention=True)


@operation("analysis.noise_projection", 1, public_path="lp.analysis.estimators.noise_projection_v1",
           multi_output=True, normalize={"name": name_arg})
def noise_projection_v1(model: StateSpaceModel, inputs: Any, cross: Any = None, outputs: list[str] | None = None,
                        output_cross: bool = False, name: str = "") -> Collection:
    """Version 1 of :func:`noise_projection` (replay only): cross spectra ``⟨conj(U_a) U_b⟩``,
    the convention of ``cpsd`` version 1 and scipy, in and out."""
    return _project(model, inputs, cross, outputs, output_cross, name, ltpda_convention=False)


def _project(model, inputs, cross, outputs, output_cross, name, *, ltpda_convention):
    """Both versions; internally ``[S_u]_ab = ⟨conj(U_a) U_b⟩``. With ``ltpda_convention`` the
    given cross spectra and the returned output cross spectra are conjugated (exactly: a
    sign flip of the imaginary part), so they are ``⟨U_a conj(U_b)⟩``."""
    if not isinstance(model, StateSpaceModel):
        raise TypeError(f"model: expected a StateSpaceModel, got {type(model).__name__}")
    pairs = _pairs(inputs, "inputs")
    if not pairs:
        raise ShapeError("inputs: give at least one input PSD")
    m = len(model.inputs)
    f = np.asarray(pairs[0][1].f) if isinstance(pairs[0][1], FrequencySeries) else None
    su = None
    given = set()
    for key, spec in pairs:
        j = _port(model, key, f"inputs[{key!r}]")
        if j in given:
            raise ShapeError(f"inputs: input {key!r} is given twice")
        want = unit_div(unit_mul(model.input_units[j], model.input_units[j]), _HZ)
        y = _spectrum(spec, want, f, f"inputs[{key!r}]", real=True)
        if su is None:
            su = np.zeros((f.size, m, m), dtype=np.complex128)
        su[:, j, j] = y
        given.add(j)
    for key, spec in _pairs(cross, "cross"):
        parts = key.split(",") if isinstance(key, str) else []
        if len(parts) != 2:
            raise ShapeError(f"cross: keys are 'a,b' (two input names), got {key!r}")
        a, b = (_port(model, p.strip(), f"cross[{key!r}]") for p in parts)
        if a == b or a not in given or b not in given:
            raise ShapeError(f"cross[{key!r}]: needs two different inputs that both have a PSD in inputs")
        if np.any(su[:, a, b]):
            raise ShapeError(f"cross[{key!r}]: the pair is given twice")
        want = unit_div(unit_mul(model.input_units[a], model.input_units[b]), _HZ)
        y = _spectrum(spec, want, f, f"cross[{key!r}]", real=False)
        if ltpda_convention:
            y = np.conj(y)
        su[:, a, b] = y
        su[:, b, a] = np.conj(y)
    if len(given) > 1:
        lam = np.linalg.eigvalsh(su)
        if np.any(lam[:, 0] < -1e-9 * np.maximum(lam[:, -1], 0)):
            raise ShapeError("cross: the input cross-spectral matrix is not positive semi-definite at some frequency "
                             "(|S_ab|² > S_aa S_bb: coherence above 1)")
    if outputs is not None and (isinstance(outputs, str) or not isinstance(outputs, (list, tuple))):
        raise ShapeError(f"outputs: expected a list of output names, got {outputs!r}")
    outs = list(model.outputs) if outputs is None else list(outputs)
    oi = []
    for o in outs:
        if o not in model.outputs:
            raise KeyError(f"outputs: model {model.name!r} has no output {o!r}; its outputs are: "
                           f"{', '.join(model.outputs)}")
        oi.append(model.outputs.index(o))
    if model.dt is not None and np.any(f > 0.5 / model.dt * (1.0 + 1e-12)):
        raise ShapeError(f"inputs: the spectra reach {float(np.max(f)):g} Hz, above the Nyquist frequency "
                         f"{0.5 / model.dt:g} Hz of the discrete model {model.name!r} (dt = {model.dt:g} s); its "
                         "response there is an alias of a lower frequency (cut the spectra at fs/2)")
    try:
        h = _analysis.frequency_response(model.A, model.B, model.C[oi, :], model.D[oi, :], f, model.dt)
    except ValueError as exc:
        raise ShapeError(f"model: {exc}") from None
    hf = np.moveaxis(h, -1, 0)  # (nf, p, m)
    sy = np.einsum("fia,fab,fjb->fij", np.conj(hf), su, hf)
    ff = frozen(np.array(f))
    fs = None if model.dt is None else 1.0 / model.dt
    members = {}
    for a, i in enumerate(oi):
        units = unit_div(unit_mul(model.output_units[i], model.output_units[i]), _HZ)
        members[outs[a]] = FrequencySeries._make(
            f=ff, y=frozen(np.ascontiguousarray(np.maximum(sy[:, a, a].real, 0.0))), dy=None, units=units, enbw=None,
            navs=None, fs=fs, name=outs[a], description=f"noise projection to {outs[a]} of {model.name}")
    if output_cross:
        for a in range(len(oi)):
            for b in range(a + 1, len(oi)):
                key = f"{outs[a]},{outs[b]}"
                units = unit_div(unit_mul(model.output_units[oi[a]], model.output_units[oi[b]]), _HZ)
                y = np.conj(sy[:, a, b]) if ltpda_convention else sy[:, a, b]
                what = f"{outs[a]} conj({outs[b]})" if ltpda_convention else f"conj({outs[a]}) {outs[b]}"
                members[key] = FrequencySeries._make(
                    f=ff, y=frozen(np.ascontiguousarray(y)), dy=None, units=units, enbw=None, navs=None,
                    fs=fs, name=key, description=f"projected cross spectrum {what}")
    return make_collection(members, name=name or f"noise_projection({model.name})")
