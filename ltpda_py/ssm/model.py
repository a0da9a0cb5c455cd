"""The :class:`StateSpaceModel` analysis object: A, B, C, D with named, unit-carrying ports.

.. math::

    \\dot x = A x + B u, \\quad y = C x + D u            (continuous, ``dt`` is None)

    x_{k+1} = A x_k + B u_k, \\quad y_k = C x_k + D u_k  (discrete, sample time ``dt`` s)

Inputs, outputs and states each have a unique non-empty name, a unit and an optional
description. Ports connect by name (:func:`ltpda_py.assemble`) and units are checked wherever
they connect. Optional named numeric parameters (``params``) record the physical values the
matrices were built from.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import astropy.units as u
import numpy as np

from ..core.ao import AnalysisObject
from ..core.errors import ShapeError
from ..core.normalize import name_arg
from ..core.registry import operation
from ..core.units import parse_unit, unit_str

__all__ = ["StateSpaceModel", "make_ssm"]


def real_matrix(value: Any, argument: str) -> np.ndarray:
    """``value`` as a new float64 array; ShapeError naming ``argument`` unless its entries are
    real numbers (complex, boolean, string and other non-numeric data are refused, never cast)."""
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError):
        raise ShapeError(f"{argument}: expected a real numeric matrix") from None
    kind = raw.dtype.kind
    if kind not in "iufO":
        what = {"c": "complex", "b": "boolean", "U": "string", "S": "bytes"}.get(kind, str(raw.dtype))
        raise ShapeError(f"{argument}: expected a real numeric matrix, got {what} entries (dtype {raw.dtype}); "
                         "a real state-space model needs real numbers (convert explicitly if intended)")
    try:
        return np.array(raw, dtype=np.float64)
    except (TypeError, ValueError):
        raise ShapeError(f"{argument}: expected a real numeric matrix") from None


def _matrix(value: Any, argument: str, shape: tuple[int | None, int | None]) -> np.ndarray:
    arr = real_matrix(value, argument)
    if arr.ndim != 2:
        raise ShapeError(f"{argument}: expected a 2-D matrix, got shape {arr.shape}")
    for axis, want in enumerate(shape):
        if want is not None and arr.shape[axis] != want:
            raise ShapeError(f"{argument}: expected shape {tuple('?' if s is None else s for s in shape)}, "
                             f"got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ShapeError(f"{argument}: matrix entries must be finite (found NaN or inf)")
    arr.setflags(write=False)
    return arr


def str_list(value: Any) -> Any:
    """A 1-D numpy array of str becomes a list of str (other values pass unchanged)."""
    if isinstance(value, np.ndarray) and value.dtype.kind == "U" and value.ndim == 1:
        return [str(v) for v in value]
    return value


def _names(value: Any, n: int, argument: str, default_prefix: str) -> tuple[str, ...]:
    if value is None:
        return tuple(f"{default_prefix}{i + 1}" for i in range(n))
    value = str_list(value)
    if isinstance(value, str) or not isinstance(value, Sequence):
        raise ShapeError(f"{argument}: expected a list of {n} names")
    names = tuple(value)
    if len(names) != n:
        raise ShapeError(f"{argument}: expected {n} names (one per {argument[:-1]}), got {len(names)}")
    for nm in names:
        if not isinstance(nm, str) or not nm.strip():
            raise ShapeError(f"{argument}: names must be non-empty strings, got {nm!r}")
    dup = sorted({nm for nm in names if names.count(nm) > 1})
    if dup:
        raise ShapeError(f"{argument}: duplicate names {dup}")
    return names


def _units(value: Any, names: tuple[str, ...], argument: str) -> tuple[u.UnitBase, ...]:
    n = len(names)
    if isinstance(value, Mapping):
        _check_port_keys(value, names, argument)
        return tuple(parse_unit(value[nm], f"{argument}[{nm!r}]") for nm in names)
    if not _is_unit_list(value):
        return (parse_unit(value, argument),) * n
    units = tuple(parse_unit(v, f"{argument}[{k}]") for k, v in enumerate(value))
    if len(units) != n:
        raise ShapeError(f"{argument}: expected {n} units, got {len(units)}")
    return units


def _is_unit_list(value: Any) -> bool:
    """True for a list/tuple (or 1-D array) of units; False for one unit (or a non-unit)."""
    return isinstance(value, (list, tuple)) or (isinstance(value, np.ndarray) and value.ndim == 1
                                                and not isinstance(value, u.Quantity))


def _check_port_keys(value: Mapping[Any, Any], names: tuple[str, ...], argument: str) -> None:
    """A ``{port: unit}`` mapping must name exactly the ports ``names``."""
    unknown = [k for k in value if k not in names]
    missing = [nm for nm in names if nm not in value]
    if unknown or missing:
        raise ShapeError(f"{argument}: a mapping must give a unit for exactly the ports {list(names)}; "
                         f"unknown keys {unknown}, missing ports {missing}")


def _descriptions(value: Any, names: tuple[str, ...], argument: str) -> tuple[str, ...]:
    if value is None:
        return ("",) * len(names)
    if isinstance(value, Mapping):
        unknown = sorted(set(value) - set(names))
        if unknown:
            raise ShapeError(f"{argument}: unknown port names {unknown}")
        return tuple(_text(value.get(n)) for n in names)
    out = tuple(_text(v) for v in value)
    if len(out) != len(names):
        raise ShapeError(f"{argument}: expected {len(names)} descriptions, got {len(out)}")
    return out


def _text(value: Any) -> str:
    """A description: None means none (``""``), anything else its ``str``."""
    return "" if value is None else str(value)


class StateSpaceModel(AnalysisObject):
    """A linear time-invariant state-space model with named ports and units.

    Parameters
    ----------
    A, B, C, D : array_like
        System matrices, shapes (n, n), (n, m), (p, n), (p, m); real and finite.
    dt : float or None
        Sample time in s for a discrete model; None for continuous time.
    inputs, outputs, states : list of str
        Unique, non-empty port and state names (default ``u1.., y1.., x1..``).
    input_units, output_units, state_units : str, unit, list or dict
        One unit for all ports, one unit per port (a list), or ``{port name: unit}`` naming
        exactly the ports. Function units (``dB(mW)``) are refused.
    input_descriptions, output_descriptions, state_descriptions : list or dict, optional
        Free text per port (None means no description).
    params : dict, optional
        Named numeric parameters the model was built from (recorded and stored).
    name, description : str
        Object name and description.

    Examples
    --------
    >>> import ltpda_py as lp
    >>> m = lp.StateSpaceModel([[-1.0]], [[1.0]], [[1.0]], [[0.0]], inputs=["P"], outputs=["T"],
    ...                        states=["T"], input_units="W", output_units="K", state_units="K")
    >>> m.inputs, m.output_units[0]
    (('P',), Unit("K"))
    """

    __slots__ = ("_A", "_B", "_C", "_D", "_dt", "_input_descriptions", "_input_units", "_inputs",
                 "_output_descriptions", "_output_units", "_outputs", "_params", "_state_descriptions",
                 "_state_units", "_states")
    _fields = ("A", "B", "C", "D", "dt", "inputs", "outputs", "states", "input_units", "output_units",
               "state_units", "input_descriptions", "output_descriptions", "state_descriptions", "params")

    # --- matrices and ports ---------------------------------------------------------------
    A = property(lambda self: self._A, doc="State matrix (n × n).")
    B = property(lambda self: self._B, doc="Input matrix (n × m).")
    C = property(lambda self: self._C, doc="Output matrix (p × n).")
    D = property(lambda self: self._D, doc="Feed-through matrix (p × m).")
    dt = property(lambda self: self._dt, doc="Sample time in s, or None for continuous time.")
    inputs = property(lambda self: self._inputs, doc="Input port names.")
    outputs = property(lambda self: self._outputs, doc="Output port names.")
    states = property(lambda self: self._states, doc="State names.")
    input_units = property(lambda self: self._input_units, doc="Units of each input.")
    output_units = property(lambda self: self._output_units, doc="Units of each output.")
    state_units = property(lambda self: self._state_units, doc="Units of each state.")
    input_descriptions = property(lambda self: self._input_descriptions, doc="Input descriptions.")
    output_descriptions = property(lambda self: self._output_descriptions, doc="Output descriptions.")
    state_descriptions = property(lambda self: self._state_descriptions, doc="State descriptions.")
    params = property(lambda self: dict(self._params), doc="Named numeric parameters.")

    @property
    def is_discrete(self) -> bool:
        """True for a discrete-time model."""
        return self._dt is not None

    @property
    def n_states(self) -> int:
        """Number of states."""
        return self._A.shape[0]

    def input_index(self, name: str) -> int:
        """Index of input ``name`` (error lists the model's inputs)."""
        return _index(self._inputs, name, "input", self._name)

    def output_index(self, name: str) -> int:
        """Index of output ``name`` (error lists the model's outputs)."""
        return _index(self._outputs, name, "output", self._name)

    @property
    def rms_error(self) -> float | None:
        """RMS relative error of the vector fit that made this model (:func:`ltpda_py.ssm.fit`,
        ``params["rms_error"]``), or None for a model not made by a fit."""
        return self._params.get("rms_error")

    # --- thin methods: the logic (and the recorded operation) is in ltpda_py.ssm ----------
    def discretize(self, dt: float, method: str = "zoh") -> StateSpaceModel:
        """Discretised model (:func:`ltpda_py.ssm.discretize`; zero-order hold by default)."""
        from .timebase import discretize

        return discretize(self, dt, method)

    def to_continuous(self, method: str = "zoh") -> StateSpaceModel:
        """Continuous equivalent of a discrete model (:func:`ltpda_py.ssm.to_continuous`)."""
        from .timebase import to_continuous

        return to_continuous(self, method)

    def simulate(self, inputs: Any, x0: Any = None, zero_missing: bool = False, states: bool = False,
                 name: str = "") -> Any:
        """Collection of output TimeSeries for input series by port name (:func:`ltpda_py.ssm.simulate`)."""
        from .simulation import simulate

        return simulate(self, inputs, x0=x0, zero_missing=zero_missing, states=states, name=name)

    def frequency_response(self, f: Any, inputs: Any = None, outputs: Any = None) -> Any:
        """Collection of complex FrequencySeries ``"<output>/<input>"``
        (:func:`ltpda_py.ssm.frequency_response`)."""
        from .responses import frequency_response

        return frequency_response(self, f, inputs=inputs, outputs=outputs)

    bode = frequency_response

    def step(self, nsecs: float | None = None, fs: float | None = None, t: Any = None, inputs: Any = None,
             outputs: Any = None) -> Any:
        """Step responses (:func:`ltpda_py.ssm.step`)."""
        from .responses import step

        return step(self, nsecs=nsecs, fs=fs, t=t, inputs=inputs, outputs=outputs)

    def impulse(self, nsecs: float | None = None, fs: float | None = None, t: Any = None, inputs: Any = None,
                outputs: Any = None) -> Any:
        """Impulse responses (:func:`ltpda_py.ssm.impulse`)."""
        from .responses import impulse

        return impulse(self, nsecs=nsecs, fs=fs, t=t, inputs=inputs, outputs=outputs)

    def select(self, inputs: Any = None, outputs: Any = None) -> StateSpaceModel:
        """Sub-model between the named ports (:func:`ltpda_py.ssm.select`)."""
        from .interconnect import select

        return select(self, inputs=inputs, outputs=outputs)

    def poles(self) -> Any:
        """Poles as a complex Constant (:func:`ltpda_py.ssm.poles`)."""
        from .analysis import poles

        return poles(self)

    def zeros(self) -> Any:
        """Transmission zeros as a complex Constant (:func:`ltpda_py.ssm.zeros`)."""
        from .analysis import zeros

        return zeros(self)

    def dcgain(self) -> Any:
        """DC gains per (output, input) pair (:func:`ltpda_py.ssm.dcgain`)."""
        from .analysis import dcgain

        return dcgain(self)

    def is_stable(self) -> bool:
        """True when asymptotically stable (:func:`ltpda_py.ssm.is_stable`; not recorded)."""
        from .analysis import is_stable

        return is_stable(self)

    def minreal(self, tol: float = 1e-9) -> StateSpaceModel:
        """Minimal realisation (:func:`ltpda_py.ssm.minreal`)."""
        from .reduction import minreal

        return minreal(self, tol)

    def balred(self, order: int | None = None, tol: float | None = None) -> StateSpaceModel:
        """Balanced truncation (:func:`ltpda_py.ssm.balred`)."""
        from .reduction import balred

        return balred(self, order=order, tol=tol)

    def to_scipy(self) -> Any:
        """As :class:`scipy.signal.StateSpace` (:func:`ltpda_py.ssm.to_scipy`; not recorded)."""
        from .interop import to_scipy

        return to_scipy(self)

    def to_control(self) -> Any:
        """As :class:`control.StateSpace` (:func:`ltpda_py.ssm.to_control`; not recorded)."""
        from .interop import to_control

        return to_control(self)

    def to_xarray(self) -> Any:
        """An :class:`xarray.Dataset` of A, B, C, D labelled by state, input and output names.

        Coordinates ``state``/``state_to``, ``input``, ``output`` carry the port names and
        their units (``state_units``, ``input_units``, ``output_units``); ``dt`` (s, or NaN for
        continuous time) and the name are attributes. Not recorded.
        """
        import xarray as xr

        states, ins, outs = list(self._states), list(self._inputs), list(self._outputs)
        return xr.Dataset(
            {"A": (("state_to", "state"), np.array(self._A)), "B": (("state_to", "input"), np.array(self._B)),
             "C": (("output", "state"), np.array(self._C)), "D": (("output", "input"), np.array(self._D))},
            coords={"state": states, "state_to": states, "input": ins, "output": outs,
                    "state_units": ("state", [unit_str(x) or "1" for x in self._state_units]),
                    "input_units": ("input", [unit_str(x) or "1" for x in self._input_units]),
                    "output_units": ("output", [unit_str(x) or "1" for x in self._output_units])},
            attrs={"name": self._name, "dt": np.nan if self._dt is None else float(self._dt)})

    def _summary(self) -> str:
        kind = f"dt={self._dt:g} s" if self._dt is not None else "continuous"
        def ports(names: tuple[str, ...], units: tuple[Any, ...], most: int = 4) -> str:
            shown = [f"{n} [{unit_str(x)}]" if unit_str(x) else n for n, x in zip(names[:most], units)]
            return ", ".join(shown + (["…"] if len(names) > most else []))

        return (f"{self.n_states} states, {len(self._inputs)} in ({ports(self._inputs, self._input_units)}), "
                f"{len(self._outputs)} out ({ports(self._outputs, self._output_units)}), {kind}")

    # --- storage ---------------------------------------------------------------------------
    def _data_arrays(self) -> dict[str, np.ndarray]:
        return {"A": self._A, "B": self._B, "C": self._C, "D": self._D}

    def _meta(self) -> dict[str, Any]:
        return {
            "dt": self._dt,
            "inputs": list(self._inputs), "outputs": list(self._outputs), "states": list(self._states),
            "input_units": [unit_str(x) for x in self._input_units],
            "output_units": [unit_str(x) for x in self._output_units],
            "state_units": [unit_str(x) for x in self._state_units],
            "input_descriptions": list(self._input_descriptions),
            "output_descriptions": list(self._output_descriptions),
            "state_descriptions": list(self._state_descriptions),
            "params": dict(self._params),
        }

    @classmethod
    def _from_stored(cls, arrays: dict[str, np.ndarray], meta: dict[str, Any], units: str, name: str,
                     description: str) -> StateSpaceModel:
        return cls._make(
            A=arrays["A"], B=arrays["B"], C=arrays["C"], D=arrays["D"], dt=meta["dt"],
            inputs=tuple(meta["inputs"]), outputs=tuple(meta["outputs"]), states=tuple(meta["states"]),
            input_units=tuple(parse_unit(x) for x in meta["input_units"]),
            output_units=tuple(parse_unit(x) for x in meta["output_units"]),
            state_units=tuple(parse_unit(x) for x in meta["state_units"]),
            input_descriptions=tuple(meta["input_descriptions"]),
            output_descriptions=tuple(meta["output_descriptions"]),
            state_descriptions=tuple(meta["state_descriptions"]),
            params=dict(meta["params"]), name=name, description=description)


def _index(names: tuple[str, ...], name: str, kind: str, model: str) -> int:
    try:
        return names.index(name)
    except ValueError:
        raise KeyError(f"model {model!r} has no {kind} {name!r}; its {kind}s are: {', '.join(names)}") from None


def make_ssm(A: Any, B: Any, C: Any, D: Any, dt: float | None = None, *, inputs: Any = None, outputs: Any = None,
             states: Any = None, input_units: Any = None, output_units: Any = None, state_units: Any = None,
             input_descriptions: Any = None, output_descriptions: Any = None, state_descriptions: Any = None,
             params: Mapping[str, float] | None = None, name: str = "", description: str = "") -> StateSpaceModel:
    """Validate and build a StateSpaceModel (internal: no history)."""
    a = _matrix(A, "A", (None, None))
    n = a.shape[0]
    if a.shape[1] != n:
        raise ShapeError(f"A: expected a square matrix, got shape {a.shape}")
    b = _matrix(B, "B", (n, None))
    c = _matrix(C, "C", (None, n))
    d = _matrix(D, "D", (c.shape[0], b.shape[1]))
    if dt is not None:
        if not _is_number(dt) or not np.isfinite(dt) or dt <= 0:
            raise ShapeError(f"dt: expected a sample time > 0 s or None (continuous), got {dt!r}")
        dt = float(dt)
    ins = _names(inputs, b.shape[1], "inputs", "u")
    outs = _names(outputs, c.shape[0], "outputs", "y")
    sts = _names(states, n, "states", "x")
    prm = {}
    for key, value in (params or {}).items():
        if not isinstance(key, str) or not _is_number(value) or not np.isfinite(value):
            raise ShapeError(f"params: expected name -> finite number, got {key!r}: {value!r}")
        prm[key] = float(value)
    return StateSpaceModel._make(
        A=a, B=b, C=c, D=d, dt=dt, inputs=ins, outputs=outs, states=sts,
        input_units=_units(input_units, ins, "input_units"),
        output_units=_units(output_units, outs, "output_units"),
        state_units=_units(state_units, sts, "state_units"),
        input_descriptions=_descriptions(input_descriptions, ins, "input_descriptions"),
        output_descriptions=_descriptions(output_descriptions, outs, "output_descriptions"),
        state_descriptions=_descriptions(state_descriptions, sts, "state_descriptions"),
        params=prm, name=name, description=description)


def _is_number(value: Any) -> bool:
    """A real number (not a bool, str or Quantity): what ``dt`` and ``params`` values must be."""
    if isinstance(value, (bool, np.bool_, u.Quantity)):
        return False
    if isinstance(value, np.ndarray):
        return value.ndim == 0 and value.dtype.kind in "iuf"
    return isinstance(value, (int, float, np.integer, np.floating))


def _canonical_units(value: Any, argument: str = "units") -> Any:
    """Canonical recorded form of a ``*_units`` argument (a unit string, a list, or a dict)."""
    if isinstance(value, Mapping):
        for key in value:
            if not isinstance(key, str):
                raise ShapeError(f"{argument}: mapping keys must be port names (str), got {key!r}")
        return {k: unit_str(parse_unit(v, f"{argument}[{k!r}]")) for k, v in value.items()}
    if _is_unit_list(value):
        return [unit_str(parse_unit(v, f"{argument}[{k}]")) for k, v in enumerate(value)]
    return unit_str(parse_unit(value, argument))


def units_arg(argument: str):
    """Normaliser of the ``*_units`` argument ``argument`` (:func:`_canonical_units`)."""

    def norm(value: Any) -> Any:
        return _canonical_units(value, argument)

    return norm


def _canonical_dt(value: Any) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ShapeError(f"dt: expected a sample time in s or None, got {value!r}")
    return float(value)


def _matrix_arg(argument: str):
    """Normaliser: refuse a non-real numpy matrix (ShapeError naming ``argument``) before it is
    recorded; any other value passes unchanged (so what is recorded does not change)."""

    def check(value: Any) -> Any:
        if isinstance(value, np.ndarray) and value.dtype.kind not in "iufO":
            real_matrix(value, argument)
        return value

    return check


def _as_list(value: Any) -> Any:
    value = str_list(value)
    return list(value) if isinstance(value, tuple) else value


@operation("StateSpaceModel", 1, public_path="lp.StateSpaceModel",
           normalize={"A": _matrix_arg("A"), "B": _matrix_arg("B"), "C": _matrix_arg("C"), "D": _matrix_arg("D"),
                      "dt": _canonical_dt, "input_units": units_arg("input_units"),
                      "output_units": units_arg("output_units"), "state_units": units_arg("state_units"),
                      "inputs": _as_list, "outputs": _as_list, "states": _as_list,
                      "name": name_arg})
def _statespace(A: Any, B: Any, C: Any, D: Any, dt: float | None = None, inputs: Any = None, outputs: Any = None,
                states: Any = None, input_units: Any = None, output_units: Any = None, state_units: Any = None,
                input_descriptions: Any = None, output_descriptions: Any = None, state_descriptions: Any = None,
                params: Any = None, name: str = "", description: str = "") -> StateSpaceModel:
    return make_ssm(A, B, C, D, dt, inputs=inputs, outputs=outputs, states=states, input_units=input_units,
                    output_units=output_units, state_units=state_units, input_descriptions=input_descriptions,
                    output_descriptions=output_descriptions, state_descriptions=state_descriptions,
                    params=params, name=name, description=description)


StateSpaceModel._constructor = _statespace
