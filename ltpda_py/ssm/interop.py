"""Interoperability with :mod:`scipy.signal` and python-control.

* :func:`to_scipy` / :func:`to_control` return plain third-party objects (not recorded:
  they are not analysis objects).
* :func:`from_scipy` / :func:`from_control` are registered operations. The foreign system is
  converted to plain data (matrices, ``dt`` and, for python-control, its signal names) before
  it is recorded, so the node holds the matrices as blobs and replays and scripts without the
  foreign object: an exported script calls ``lp.ssm.from_scipy(sys={"A": ..., ...})``.

python-control is optional and imported only when used.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..core.errors import ShapeError
from ..core.normalize import name_arg
from ..core.registry import operation
from ._validate import as_names, check_model, label
from .model import StateSpaceModel, make_ssm, real_matrix, units_arg

__all__ = ["from_control", "from_scipy", "to_control", "to_scipy"]

_KEYS = ("A", "B", "C", "D")


#: normalisers of the port arguments shared by :func:`from_scipy` and :func:`from_control`
_PORT_ARGS = {
    "inputs": as_names,
    "outputs": as_names,
    "states": as_names,
    "input_units": units_arg("input_units"),
    "output_units": units_arg("output_units"),
    "state_units": units_arg("state_units"),
    "name": name_arg,
}


def to_scipy(model: StateSpaceModel) -> Any:
    """The model as :class:`scipy.signal.StateSpace` (continuous, or discrete with ``dt``).

    Port names and units are lost (scipy has none); not recorded.
    """
    import scipy.signal as sig

    check_model(model)
    args = [np.array(model.A), np.array(model.B), np.array(model.C), np.array(model.D)]
    return sig.StateSpace(*args) if model.dt is None else sig.StateSpace(*args, dt=model.dt)


def _plain(value: Mapping[str, Any], argument: str) -> dict[str, Any]:
    missing = [k for k in _KEYS if k not in value]
    if missing:
        raise ShapeError(f"{argument}: expected a system or a dict with keys A, B, C, D (and dt); missing {missing}")
    unknown = sorted(set(value) - {*_KEYS, "dt", "inputs", "outputs", "states", "name"})
    if unknown:
        raise ShapeError(f"{argument}: unknown keys {unknown}")
    out: dict[str, Any] = {}
    for k in _KEYS:
        out[k] = real_matrix(value[k], f"{argument}[{k!r}]")
    dt = value.get("dt")
    if dt is not None:
        if isinstance(dt, bool) or not isinstance(dt, (int, float, np.integer, np.floating)) or not dt > 0:
            raise ShapeError(f"{argument}['dt']: expected a sample time > 0 s or None, got {dt!r}")
        dt = float(dt)
    out["dt"] = dt
    for k in ("inputs", "outputs", "states"):
        if value.get(k) is not None:
            out[k] = list(value[k])
    if value.get("name"):
        out["name"] = name_arg(value["name"])
    return out


def _scipy_sys(value: Any) -> dict[str, Any]:
    """Normaliser: a scipy.signal LTI system (or its plain dict) to plain recorded data."""
    if isinstance(value, Mapping):
        return _plain(value, "sys")
    import scipy.signal as sig

    if not isinstance(value, (sig.lti, sig.dlti)):
        raise TypeError(
            f"sys: expected a scipy.signal LTI system (StateSpace, TransferFunction, "
            f"ZerosPolesGain), "
            f"got {type(value).__name__}"
        )
    ss = value if isinstance(value, (sig.StateSpace,)) else value.to_ss()
    dt = getattr(ss, "dt", None)
    return _plain({"A": ss.A, "B": ss.B, "C": ss.C, "D": ss.D, "dt": dt}, "sys")


def _shape_fix(sys: dict[str, Any]) -> tuple[np.ndarray, ...]:
    A, B, C, D = (sys[k] for k in _KEYS)
    n = A.shape[0] if A.ndim == 2 else 0
    if A.size == 0:
        A = np.zeros((0, 0))
    if B.size == 0 and D.ndim == 2:
        B = np.zeros((n, D.shape[1]))
    if C.size == 0 and D.ndim == 2:
        C = np.zeros((D.shape[0], n))
    return A, B, C, D


@operation(
    "ssm.from_scipy",
    1,
    public_path="lp.ssm.from_scipy",
    normalize={"sys": _scipy_sys, **_PORT_ARGS},
)
def from_scipy(
    sys: Any,
    inputs: list[str] | None = None,
    outputs: list[str] | None = None,
    states: list[str] | None = None,
    input_units: Any = None,
    output_units: Any = None,
    state_units: Any = None,
    name: str = "",
    description: str = "",
) -> StateSpaceModel:
    """A StateSpaceModel from a :mod:`scipy.signal` system (recorded with its matrices).

    Parameters
    ----------
    sys : scipy.signal.StateSpace, TransferFunction, ZerosPolesGain (continuous or discrete)
        The system; transfer functions are converted with ``to_ss()``. A dict
        ``{"A", "B", "C", "D", "dt"}`` is accepted too (that is what is recorded).
    inputs, outputs, states : list of str, optional
        Names (default ``u1.., y1.., x1..``).
    input_units, output_units, state_units : str or list of str, optional
        Units (default dimensionless).

    Raises
    ------
    ShapeError
        As the StateSpaceModel constructor (mis-shaped or non-finite matrices, bad names).
    """
    A, B, C, D = _shape_fix(sys)
    return make_ssm(
        A,
        B,
        C,
        D,
        sys["dt"],
        inputs=inputs,
        outputs=outputs,
        states=states,
        input_units=input_units,
        output_units=output_units,
        state_units=state_units,
        name=name or sys.get("name", ""),
        description=description,
    )


# --------------------------------------------------------------------------- python-control
def _control() -> Any:
    try:
        import control
    except ImportError:  # pragma: no cover - depends on the installation
        raise ImportError("python-control is not installed: pip install control") from None
    return control


def to_control(model: StateSpaceModel) -> Any:
    """The model as :class:`control.StateSpace`, with its port and state names as signal labels.

    ``dt`` is ``0`` for a continuous model. Units are lost (python-control has none); not
    recorded. Needs python-control.

    Raises
    ------
    ShapeError
        An input or output port name contains ``'.'`` (python-control forbids it).
    """
    control = _control()
    check_model(model)
    _check_control_names(model)
    kwargs: dict[str, Any] = dict(
        inputs=list(model.inputs), outputs=list(model.outputs), states=list(model.states) or None
    )
    if kwargs["states"] is None:
        del kwargs["states"]
    if model.name:
        kwargs["name"] = model.name
    return control.ss(
        np.array(model.A),
        np.array(model.B),
        np.array(model.C),
        np.array(model.D),
        0 if model.dt is None else model.dt,
        **kwargs,
    )


def _check_control_names(model: StateSpaceModel) -> None:
    """ShapeError naming the ports whose names python-control refuses (it forbids '.' in
    input and output signal names; state names may contain '.')."""
    for kind, names in (("input", model.inputs), ("output", model.outputs)):
        bad = [nm for nm in names if "." in nm]
        if bad:
            raise ShapeError(
                f"model: {kind} port name(s) {bad} of {label(model)} contain '.', which python-control "
                "forbids in signal names; rename the port(s) before to_control()"
            )


def _generic_control_name(name: str) -> bool:
    """True for the names python-control makes up for unnamed systems (``sys[3]``, ``sys[3]$copy``)."""
    return re.fullmatch(r"sys\[\d+\](\$\w+)*", name) is not None


def _control_sys(value: Any) -> dict[str, Any]:
    """Normaliser: a python-control system (or its plain dict) to plain recorded data."""
    if isinstance(value, Mapping):
        return _plain(value, "sys")
    control = _control()
    if isinstance(value, control.TransferFunction):
        value = control.ss(value)
    if not isinstance(value, control.StateSpace):
        raise TypeError(f"sys: expected a control.StateSpace or TransferFunction, got {type(value).__name__}")
    dt = value.dt
    if dt is True:
        raise ShapeError(
            "sys: the python-control system is discrete with an unspecified sample time (dt=True); give it a numeric dt"
        )
    dt = None if (dt is None or dt == 0) else float(dt)
    return _plain(
        {
            "A": value.A,
            "B": value.B,
            "C": value.C,
            "D": value.D,
            "dt": dt,
            "inputs": list(value.input_labels),
            "outputs": list(value.output_labels),
            "states": list(value.state_labels),
            "name": "" if _generic_control_name(value.name or "") else value.name,
        },
        "sys",
    )


@operation(
    "ssm.from_control",
    1,
    public_path="lp.ssm.from_control",
    normalize={"sys": _control_sys, **_PORT_ARGS},
)
def from_control(
    sys: Any,
    inputs: list[str] | None = None,
    outputs: list[str] | None = None,
    states: list[str] | None = None,
    input_units: Any = None,
    output_units: Any = None,
    state_units: Any = None,
    name: str = "",
    description: str = "",
) -> StateSpaceModel:
    """A StateSpaceModel from a python-control system (recorded with its matrices).

    Port and state names default to the system's signal labels (``u[0]``... unless it was
    built with names), and ``name`` to the system's name (unless python-control made it up:
    ``sys[3]``). ``dt = 0`` (or None) is continuous. Other arguments as
    :func:`from_scipy`; needs python-control only when given a control object.
    """
    A, B, C, D = _shape_fix(sys)
    return make_ssm(
        A,
        B,
        C,
        D,
        sys["dt"],
        inputs=inputs if inputs is not None else sys.get("inputs"),
        outputs=outputs if outputs is not None else sys.get("outputs"),
        states=states if states is not None else sys.get("states"),
        input_units=input_units,
        output_units=output_units,
        state_units=state_units,
        name=name or sys.get("name", ""),
        description=description,
    )
