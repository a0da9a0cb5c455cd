"""Sampled heater → facet/sensor frequency responses of a thermal network (ESATAN route).

:func:`sample_transfer_functions` evaluates ``H(f) = C (2πif − A)⁻¹ B + D`` exactly through
the symmetric eigen-decomposition of ``C^{-1/2} K C^{-1/2}``; the samples are the input to
vector fitting (:func:`ltpda_py.ssm.fit.fit`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import astropy.units as u
import numpy as np
from numpy.typing import NDArray

from ltpda_py.core.errors import ShapeError, UnitError

from .network import ArrayLikeFloat, ThermalNetwork, _symmetric_eig

__all__ = ["TransferFunctionSamples", "sample_transfer_functions"]


# ----------------------------------------------------------------------------- responses
@dataclass(frozen=True, eq=False)
class TransferFunctionSamples:
    """Sampled node-to-node frequency responses of a thermal network.

    Attributes
    ----------
    f : ndarray
        Frequencies, Hz, shape ``(nf,)``.
    response : ndarray
        Complex responses ``H[o, i, k] = Y_o / Q_i`` at ``f[k]``, K/W,
        shape ``(n_outputs, n_inputs, nf)``.
    output_names, input_names : tuple of str
        Port names of the axes of :attr:`response`.
    units : str
        ``"K/W"``.
    """

    f: NDArray[np.float64]
    response: NDArray[np.complex128]
    output_names: tuple[str, ...]
    input_names: tuple[str, ...]
    units: str = "K/W"

    def get(self, output: str, input: str) -> NDArray[np.complex128]:
        """Response of one output to one input, K/W, shape ``(nf,)``."""
        for what, name, pool in (
            ("output", output, self.output_names),
            ("input", input, self.input_names),
        ):
            if name not in pool:
                raise ValueError(f"no {what} {name!r}; valid: {list(pool)}")
        return self.response[self.output_names.index(output), self.input_names.index(input)]


def _names(argument: str, names: object) -> tuple[str, ...]:
    """A tuple of port names; refuses one string (it would be split into characters) and repeats."""
    if isinstance(names, str | bytes) or not isinstance(names, Sequence | np.ndarray):
        raise ShapeError(f"{argument}: expected a list of names such as ['TS_+X_1'] or ['H1'], got {names!r}")
    out = tuple(names)
    dup = sorted({str(n) for n in out if out.count(n) > 1})
    if dup:
        raise ShapeError(f"{argument}: names given more than once: {dup}")
    return out


def sample_transfer_functions(
    network: ThermalNetwork,
    f: ArrayLikeFloat,
    *,
    outputs: Sequence[str] | None = None,
    inputs: Sequence[str] | None = None,
) -> TransferFunctionSamples:
    r"""Sample the heater → facet/sensor frequency responses of a network.

    .. math:: H(f) = C\,(2\pi i f\,I - A)^{-1} B + D,

    evaluated exactly through the symmetric eigen-decomposition of
    :math:`\mathsf{C}^{-1/2}\mathsf{K}\mathsf{C}^{-1/2}`.

    Parameters
    ----------
    network : ThermalNetwork
        Coarse or refined network.
    f : array_like
        Frequencies, Hz, finite and >= 0.
    outputs, inputs : sequence of str, optional
        Subsets of the network's output and input names (all if omitted).

    Returns
    -------
    TransferFunctionSamples
        Responses in K/W.
    """
    if isinstance(f, u.Quantity):
        try:
            f = f.to_value(u.Hz)
        except u.UnitConversionError:
            raise UnitError(f"f: expected frequencies in Hz (or a unit convertible to Hz), got unit {f.unit}") from None
    fr = np.atleast_1d(np.asarray(f, dtype=float))
    if fr.ndim != 1 or fr.size == 0 or not np.all(np.isfinite(fr)) or np.any(fr < 0):
        raise ValueError("f must be a non-empty 1-D array of finite frequencies >= 0 Hz")
    out_names = _names("outputs", network.output_names if outputs is None else outputs)
    in_names = _names("inputs", network.input_names if inputs is None else inputs)
    rows = [network.output_index(o) for o in out_names]
    cols = [network.input_index(i) for i in in_names]
    lam, v = _symmetric_eig(network.capacitance, network.conductance)
    s = 1.0 / np.sqrt(network.capacitance)
    left = network.C[rows] @ (s[:, None] * v)  # (no, n)
    right = v.T @ (s[:, None] * network.heat_input[:, cols])  # (n, ni)
    w = 2j * np.pi * fr
    modal = 1.0 / (w[None, :] + lam[:, None])  # (n, nf)
    resp = (
        np.einsum("on,nk,ni->oik", left, modal, right) + network.D[np.ix_(rows, cols)][:, :, None]
    )
    resp.flags.writeable = False
    fr.flags.writeable = False
    return TransferFunctionSamples(
        f=fr, response=resp, output_names=out_names, input_names=in_names
    )
