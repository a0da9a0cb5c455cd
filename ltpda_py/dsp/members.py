"""Operations applied member-wise to a Collection, recorded as one history node per call.

LTPDA methods accept arrays of AOs and apply themselves to each element (``psd([a b c])``).
Here :func:`apply` does the same for a :class:`~ltpda_py.Collection`: ``apply(coll, "dsp.psd",
{"nfft": 256})`` runs the registered operation on every member with the same parameters, and
the result — a Collection with the same member names — has a single node that records the
operation's name *and version* and the parameters (defaults included, as the operation's own
normalisation fills them in). Replay re-runs the same version, so it is bit-exact.
"""

from __future__ import annotations

from typing import Any

from ..core.collection import Collection, make_collection
from ..core.errors import ShapeError, UnknownOperationError
from ..core.registry import lookup, operation, registered

__all__ = ["apply"]


def _op_arg(value: Any) -> str:
    """``"name:version"``, the version made explicit (the newest when not given)."""
    spec = getattr(value, "__ltpda_op__", None)
    if spec is not None:
        name, version = spec.name, None
    elif isinstance(value, str):
        name, _, ver = value.partition(":")
        try:
            version = int(ver) if ver else None
        except ValueError:
            raise ShapeError(f"op: expected 'name' or 'name:version', got {value!r}") from None
    else:
        raise ShapeError(f"op: expected a registered operation or its name (e.g. 'dsp.psd'), got {value!r}")
    versions = registered().get(name)
    if not versions:
        raise ShapeError(f"op: {name!r} is not a registered operation")
    version = max(versions) if version is None else version
    try:
        lookup(name, version)
    except UnknownOperationError as exc:
        raise ShapeError(f"op: {exc}") from None
    return f"{name}:{version}"


def _params(value: Any) -> dict[str, Any]:
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise ShapeError(f"params: expected a dict of keyword arguments, got {type(value).__name__}")
    return dict(value)


@operation("dsp.apply", 1, multi_output=True,
           normalize={"op": _op_arg, "params": _params})
def apply(coll: Collection, op: Any, params: dict[str, Any] | None = None) -> Any:
    """Apply a registered operation to every member of ``coll`` (LTPDA's vectorised methods).

    Parameters
    ----------
    coll : Collection
        Members to process; each is passed as the operation's first argument.
    op : str or operation
        The operation, by registered name (``"dsp.psd"``, or ``"dsp.psd:2"`` for a given
        version) or as the function (``lp.dsp.spectral.psd``). Recorded as ``name:version``
        with the newest version when none is given, so a replay runs the same one.
    params : dict, optional
        Keyword arguments for every call (AOs such as a filter are recorded as inputs).

    Returns
    -------
    Collection
        The results, under the members' names; one history node for the whole call.
    """
    if not isinstance(coll, Collection):
        raise TypeError(f"coll: expected a Collection, got {type(coll).__name__}")
    name, _, ver = op.partition(":")
    spec = lookup(name, int(ver))
    if spec.multi_output:
        raise ShapeError(f"op: {name!r} returns several outputs; apply takes single-output operations")
    first = next(iter(spec.signature.parameters.values()))
    if first.name in params:
        raise ShapeError(f"params: {first.name!r} is the member itself and cannot be given")
    try:
        spec.signature.bind(None, **params)
    except TypeError as exc:
        raise ShapeError(f"params: not valid for {name!r}: {exc}") from None
    out = {}
    for key, member in coll.items():
        try:
            out[key] = spec.wrapper(member, **params)
        except (ShapeError, TypeError) as exc:
            raise type(exc)(f"member {key!r}: {exc}") from None
    return make_collection(out, name=f"{name.split('.')[-1]}({coll.name})")
