"""A parameterised model family from an LTPDA ``ssm`` file, for simulation and fitting.

``fam = ssm_family(path, symbolic=...)`` reads the file once and offers

* ``fam.names`` / ``fam.defaults`` / ``fam.units`` / ``fam.descriptions``: the symbolic
  parameters, their stored values, units (as LTPDA stored them; ``""`` when it stored none) and
  descriptions;
* ``fam.matrices(K=..., DAMP=...)``: plain numpy ``(A, B, C, D)`` at those values, not recorded
  (for the inner loop of an estimator);
* ``fam(K=..., DAMP=...)``: the recorded :class:`~ltpda_py.StateSpaceModel` at those values (an
  ``ltpda.read_mat`` import with ``params``), replayable like any import.

Values not given keep their stored values.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..core.errors import FileFormatError
from . import _mat
from ._ssm import ssm_matrices, ssm_parts
from .read import _entries, _path_arg, _symbolic_arg, read_ltpda

__all__ = ["SsmFamily", "ssm_family"]


class SsmFamily:
    """LTPDA state-space model as a function of its symbolic parameters (see module docstring)."""

    __slots__ = ("_parts", "path", "sha256", "symbolic")

    def __init__(self, path: str, sha256: str, parts: dict[str, Any], symbolic: dict[str, Any] | None) -> None:
        self.path = path
        self.sha256 = sha256
        self._parts = parts
        self.symbolic = symbolic
        ssm_matrices(parts, symbolic, None)  # fails now, not in a fit, if the model is incomplete

    @property
    def names(self) -> tuple[str, ...]:
        """Symbolic parameter names (the ones a fit may vary)."""
        return tuple(self._parts["symbolic_params"])

    @property
    def defaults(self) -> dict[str, float]:
        """Stored values of the symbolic parameters."""
        return {k: self._parts["values"][k] for k in self.names}

    @property
    def units(self) -> dict[str, str]:
        """Units of the symbolic parameters as stored by LTPDA (``""`` if none was stored)."""
        info = {q["key"]: q["units"] for q in self._parts["param_info"]}
        return {k: info.get(k, "") for k in self.names}

    @property
    def descriptions(self) -> dict[str, str]:
        """Descriptions of the symbolic parameters."""
        info = {q["key"]: q["description"] for q in self._parts["param_info"]}
        return {k: info.get(k, "") for k in self.names}

    def matrices(self, **values: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(A, B, C, D)`` at ``values`` (unrecorded numpy arrays)."""
        mats, _ = ssm_matrices(self._parts, self.symbolic, values)
        return mats["A"], mats["B"], mats["C"], mats["D"]

    def __call__(self, **values: float) -> Any:
        """The recorded StateSpaceModel at ``values``."""
        return read_ltpda(self.path, self.sha256, symbolic=self.symbolic, params=values or None)

    def __repr__(self) -> str:
        return f"<SsmFamily {self._parts['name']!r} params={self.defaults}>"


def ssm_family(path: str | os.PathLike[str], symbolic: Mapping[str, Any] | None = None) -> SsmFamily:
    """The parameterised model of the single ``ssm`` in ``path`` (see the module docstring)."""
    full = _path_arg(path)
    mf = _mat.read_matfile(full)
    entries = _entries(mf)
    models = [(w, o) for w, o in entries if _mat.classname(o) == "ssm"]
    if len(models) != 1 or len(entries) != 1:
        raise FileFormatError(f"{full}: expected exactly one ssm object, found classes "
                              f"{[_mat.classname(o) for _, o in entries]}")
    where, obj = models[0]
    return SsmFamily(full, mf.sha256, ssm_parts(obj, where), _symbolic_arg(symbolic))
