"""Model families: state-space models with named numeric parameters, rebuilt at any parameter vector.

LTPDA's ``ssm`` objects carry symbolic parameters that ``setParameters`` / ``subsParameters``
replace by numbers. Here the same idea is made traceable:

1. A *family* is a builder function ``build(parameters, **config) -> StateSpaceModel`` with a
   declared list of named numeric parameters (:class:`FamilyParameter`: default, unit,
   bounds, description). :func:`model_family` registers the builder as an ordinary operation
   (name and version as any other), so a model made by a family is a history node whose
   recorded parameters are the *full* parameter vector (defaults filled in) and the
   configuration (geometry, options...).
2. Because that node says which family made the model and with which configuration,
   :func:`family_of` recovers ``(family, config, values)`` from the model alone — also from a
   model loaded from a file — and :func:`rebuild` builds the same family at another parameter
   vector (unrecorded: the inner loop of a fit).
3. :func:`set_parameters` is the recorded version (LTPDA ``setParameters``): a new model from
   the family at new values, whose history points back to the model it came from.
4. A fit (:func:`ltpda_py.analysis.tdfit`) takes such a model as its start point; since the
   model is an input of the fit node, the fit replays, family call included.

Parameter values are validated on the way in: unknown names, non-finite numbers and values
outside the declared bounds are refused with a :class:`~ltpda_py.core.errors.ShapeError` that
names the parameter.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..core.errors import ShapeError
from ..core.registry import operation
from .model import StateSpaceModel

__all__ = ["FamilyParameter", "ModelFamily", "model_family", "family", "families", "family_of", "rebuild",
           "set_parameters"]


@dataclass(frozen=True)
class FamilyParameter:
    """One named numeric parameter of a model family.

    Parameters
    ----------
    name : str
        Identifier (also the key in parameter dicts and estimates).
    default : float
        Nominal value.
    unit : str
        Unit string (``""`` for a dimensionless scale factor).
    lower, upper : float
        Admissible range (inclusive); ``-inf`` / ``inf`` for none.
    description : str
        One line: what the parameter scales or sets.
    """

    name: str
    default: float
    unit: str = ""
    lower: float = -math.inf
    upper: float = math.inf
    description: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.isidentifier():
            raise ValueError(f"family parameter name must be an identifier, got {self.name!r}")
        if not (self.lower <= self.default <= self.upper) or not math.isfinite(self.default):
            raise ValueError(f"family parameter {self.name}: default {self.default!r} outside "
                             f"[{self.lower}, {self.upper}]")


@dataclass(frozen=True)
class ModelFamily:
    """A registered model family (see the module notes).

    Attributes
    ----------
    name, version : str, int
        The registered operation's name and version.
    parameters : tuple of FamilyParameter
        The named numeric parameters, in canonical order.
    build : callable
        The plain builder ``build(parameters: dict, **config) -> StateSpaceModel`` (no history).
    op : callable
        The registered operation (recording wrapper).
    """

    name: str
    version: int
    parameters: tuple[FamilyParameter, ...]
    build: Callable[..., StateSpaceModel]
    op: Callable[..., StateSpaceModel]

    @property
    def names(self) -> tuple[str, ...]:
        """Parameter names in canonical order."""
        return tuple(p.name for p in self.parameters)

    @property
    def defaults(self) -> dict[str, float]:
        """Nominal parameter values."""
        return {p.name: float(p.default) for p in self.parameters}

    def parameter(self, name: str) -> FamilyParameter:
        """The declared parameter ``name`` (KeyError lists the family's parameters)."""
        for p in self.parameters:
            if p.name == name:
                return p
        raise KeyError(f"family {self.name!r} has no parameter {name!r}; its parameters: {list(self.names)}")

    def values(self, parameters: Mapping[str, Any] | None, base: Mapping[str, float] | None = None,
               argument: str = "parameters") -> dict[str, float]:
        """The full, validated parameter dict: ``base`` (default: the nominal values) updated by
        ``parameters``; canonical order, floats.

        Raises
        ------
        ShapeError
            Unknown name, non-number, non-finite value or a value outside the bounds.
        """
        out = dict(self.defaults if base is None else base)
        if parameters is None:
            parameters = {}
        if not isinstance(parameters, Mapping):
            raise ShapeError(f"{argument}: expected a dict name -> value for family {self.name!r}, "
                             f"got {type(parameters).__name__}")
        unknown = sorted(set(parameters) - set(self.names))
        if unknown:
            raise ShapeError(f"{argument}: family {self.name!r} has no parameter(s) {unknown}; "
                             f"its parameters: {list(self.names)}")
        for key, value in parameters.items():
            if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
                raise ShapeError(f"{argument}[{key!r}]: expected a number, got {value!r}")
            out[key] = float(value)
        for p in self.parameters:
            v = out[p.name]
            if not math.isfinite(v) or not (p.lower <= v <= p.upper):
                raise ShapeError(f"{argument}[{p.name!r}]: expected a finite value in [{p.lower:g}, {p.upper:g}] "
                                 f"{p.unit}".rstrip() + f", got {v!r}")
        return {name: out[name] for name in self.names}

    def build_at(self, values: Mapping[str, Any], config: Mapping[str, Any]) -> StateSpaceModel:
        """Build (unrecorded) the family's model at ``values`` with ``config``."""
        return self.build(self.values(values), **dict(config))


_FAMILIES: dict[str, dict[int, ModelFamily]] = {}


def model_family(name: str, version: int, parameters: Sequence[FamilyParameter], *,
                 public_path: str | None = None,
                 normalize: Mapping[str, Callable[[Any], Any]] | None = None) -> Callable[[Callable], Callable]:
    """Register a builder ``build(parameters=None, **config) -> StateSpaceModel`` as a model family.

    The builder's first argument must be ``parameters`` (default None); its other arguments are
    the configuration and must be plain data (numbers, strings, lists, dicts), not analysis
    objects, so that :func:`family_of` can read them back from the history. The returned
    operation fills in and validates the full parameter vector before it is recorded; the
    builder always receives a complete dict.

    Parameters
    ----------
    name, version : str, int
        Registered operation name and version (bump the version when the model changes).
    parameters : sequence of FamilyParameter
        The family's named numeric parameters.
    public_path : str, optional
        How exported scripts call the operation.
    normalize : mapping, optional
        Further argument normalisers (as for :func:`~ltpda_py.core.registry.operation`).
    """
    params = tuple(parameters)
    if len({p.name for p in params}) != len(params):
        raise ValueError(f"family {name}: duplicate parameter names")

    def decorate(builder: Callable[..., StateSpaceModel]) -> Callable[..., StateSpaceModel]:
        import inspect

        first = next(iter(inspect.signature(builder).parameters), None)
        if first != "parameters":
            raise TypeError(f"family {name}: the builder's first argument must be 'parameters'")
        holder: dict[str, ModelFamily] = {}

        def canonical(value: Any) -> dict[str, float]:
            return holder["family"].values(value)

        norm = {"parameters": canonical, **dict(normalize or {})}
        op = operation(name, version, normalize=norm, public_path=public_path)(builder)
        fam = ModelFamily(name, version, params, builder, op)
        holder["family"] = fam
        _FAMILIES.setdefault(name, {})[version] = fam
        op.family = fam  # type: ignore[attr-defined]
        return op

    return decorate


def family(name: str, version: int | None = None) -> ModelFamily:
    """The registered family ``name`` (latest version unless ``version`` is given)."""
    versions = _FAMILIES.get(name)
    if not versions:
        raise KeyError(f"no model family {name!r} is registered; known families: {sorted(_FAMILIES)}")
    if version is None:
        return versions[max(versions)]
    try:
        return versions[version]
    except KeyError:
        raise KeyError(f"model family {name!r} has no version {version}; available: {sorted(versions)}") from None


def families() -> dict[str, list[int]]:
    """Names and versions of every registered model family."""
    return {k: sorted(v) for k, v in sorted(_FAMILIES.items())}


def family_of(model: StateSpaceModel, argument: str = "model") -> tuple[ModelFamily, dict[str, Any], dict[str, float]]:
    """Which family made ``model``, with which configuration and parameter values.

    Returns
    -------
    family : ModelFamily
    config : dict
        The builder's configuration arguments (everything but ``parameters``).
    values : dict
        The full parameter vector the model was built at.

    Raises
    ------
    ShapeError
        If ``model`` is not a StateSpaceModel made directly by a family operation (for
        example a model that was discretised or renamed afterwards: pass the family's model).
    """
    if not isinstance(model, StateSpaceModel):
        raise ShapeError(f"{argument}: expected a StateSpaceModel made by a model family, got {type(model).__name__}")
    hist = model.history
    if hist is None:
        raise ShapeError(f"{argument}: model {model.name!r} has no history; make it with a family operation")
    node = hist.node
    fams = _FAMILIES.get(node.op, {})
    fam = fams.get(node.version)
    if fam is None:
        raise ShapeError(f"{argument}: model {model.name!r} was made by operation {node.op!r}, which is not a "
                         f"model family; pass the model returned by a family (known: {sorted(_FAMILIES)})")
    args = node.call_arguments([])
    values = fam.values(args.pop("parameters"))
    return fam, args, values


def rebuild(model: StateSpaceModel, values: Mapping[str, Any], argument: str = "values") -> StateSpaceModel:
    """The family of ``model`` rebuilt at ``values`` (others as in ``model``); not recorded.

    The inner loop of a fit: no history node is made. Use :func:`set_parameters` for a
    recorded model.
    """
    fam, config, base = family_of(model)
    return fam.build(fam.values(values, base=base, argument=argument), **config)


@operation("ssm.set_parameters", 1, public_path="lp.ssm.set_parameters")
def set_parameters(model: StateSpaceModel, values: dict[str, float], name: str | None = None) -> StateSpaceModel:
    """A model of the same family at new parameter values (LTPDA ``ssm/setParameters``).

    Parameters
    ----------
    model : StateSpaceModel
        A model made by a family operation (see :func:`model_family`).
    values : dict
        Parameter name -> new value; parameters not named keep the value of ``model``.
    name : str, optional
        Name of the new model (default: the family's default name for its configuration).

    Returns
    -------
    StateSpaceModel
        The rebuilt model; its ``params`` hold the new values.
    """
    out = rebuild(model, values)
    return out if name is None else out._replace(name=name)

