"""Accuracy of Richardson schemes for the force gains: gradings, level sets, error models.

Computes the level gains of both effects on the refinements M = 1 … 6 of the 12 mm base mesh
with the ``"graded"`` (default) and the ``"blended"`` grading (operators from the on-disk
store where it has them), then, for each scheme
(levels, powers of 1/M in the error model), the extrapolated gains, their cost (Σ N² of the
levels against the default's: the operators scale as the square of the sub-patch count N) and
their error
``max|G − G_ref| / max|G_ref|`` over the force rows and the torque rows against the 4-level
reference (3, 4, 5, 6) with powers (2, 4, 6) of each grading (both converge to the same
limit; their difference is printed as the uncertainty of the references).  The default scheme (2, 3, 4) with (2, 4) must
reproduce ``radiation_pressure_gains`` bit for bit (correctness assertion).  With both
gradings it also fits one limit shared by both (each grading its own error coefficients,
least squares over M = 4 … top, :func:`joint_limit`) and compares every scheme with it too.  The agreement
of the reference with the 3-level (4, 5, 6) is printed as its own uncertainty.

``--edge-crossings`` uses the shadow quadrature with the edge-crossing split points (that of
``lpf.force_block`` version 2; the public default scheme is then not asserted).

Run: ``PYTHONPATH=. python benchmarks/study_extrapolation.py [--gradings graded blended] [--fine]
[--edge-crossings]``
(about a minute per grading with the operator store filled; a few without it).  ``--fine``
adds M = 7, 8 (61 152 and 79 872 sub-patches) and takes the references from (5, 6, 7, 8).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from ltpda_py.lpf import exchange
from ltpda_py.lpf.exchange.effects import _rm_params, _rp_params
from ltpda_py.lpf.exchange.mesh import DEFAULT_GRADING, DEFAULT_H
from ltpda_py.lpf.exchange.richardson import _level_gains
from ltpda_py.lpf.geometry import Geometry

SCHEMES = [((2, 3, 4), (2, 4)), ((2, 3, 4), (2, 3)), ((2, 3, 4), (2, 6)), ((1, 2, 3), (2, 4)),
           ((1, 2, 3, 4), (2, 4, 6)), ((3, 4), (2,)), ((3, 4, 5), (2, 4)), ((2, 3, 4, 5), (2, 4, 6))]


def extrapolate(levels_gains: np.ndarray, levels: tuple[int, ...], powers: tuple[float, ...]) -> np.ndarray:
    """``G∞`` of ``G(M) = G∞ + Σ c_j M^(−p_j)`` through the given levels (1-based M)."""
    k = np.asarray(levels, dtype=float)
    V = np.stack([k**0] + [k ** (-p) for p in powers], axis=1)
    w = np.linalg.solve(V.T, np.eye(len(levels))[0])
    return np.tensordot(w, levels_gains[[m - 1 for m in levels]], axes=1)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gradings", nargs="+", default=["graded", "blended"], choices=["graded", "blended"])
    ap.add_argument("--fine", action="store_true",
                    help="also M = 7, 8 and the references (5, 6, 7, 8) (2-3 min per grading, ~9 GB)")
    ap.add_argument("--edge-crossings", action="store_true",
                    help="the shadow quadrature with the edge crossings (lpf.force_block version 2)")
    args = ap.parse_args()
    g = Geometry()
    for name, params, public in (("radiation pressure", _rp_params(), exchange.radiation_pressure_gains),
                                 ("radiometer", _rm_params(), exchange.radiometer_gains)):
        levels, refs = {}, {}
        for grading in args.gradings:
            t = time.perf_counter()
            top = 8 if args.fine else 6
            G, sizes = _level_gains(g, DEFAULT_H, grading, tuple(range(1, top + 1)), "symmetric", params,
                                    args.edge_crossings)
            print(f"{name}, {grading}: level gains M = 1 … {top} ({[int(n) for n in sizes]} sub-patches) in "
                  f"{time.perf_counter() - t:.0f} s")
            if grading == DEFAULT_GRADING and not args.edge_crossings:
                assert np.array_equal(extrapolate(G, (2, 3, 4), (2, 4)), public(g)), \
                    "the default scheme does not reproduce the public gains"
            ref_levels = (5, 6, 7, 8) if args.fine else (3, 4, 5, 6)
            levels[grading], refs[grading] = G, extrapolate(G, ref_levels, (2, 4, 6))
            own = exchange._rel(refs[grading] - extrapolate(G, ref_levels[1:], (2, 4)), refs[grading])
            print(f"  its reference {ref_levels} vs {ref_levels[1:]}: forces {own[0]:.1e}, torques {own[1]:.1e}")
        if len(refs) == 2:
            a, b = refs.values()
            cross = exchange._rel(a - b, a)
            print(f"  the two gradings' references differ by: forces {cross[0]:.1e}, torques {cross[1]:.1e}")
            top_levels = tuple(range(4, top + 1))
            for powers in ((2, 4), (2, 4, 6), (2, 3, 4)):
                lim, resid = joint_limit(levels["graded"], levels["blended"], top_levels, powers)
                refs[f"joint {powers}"] = lim
                print(f"  joint limit of both gradings, levels {top_levels}, powers {powers}: largest residual "
                      f"forces {resid[0]:.1e}, torques {resid[1]:.1e}")
        for grading, G in levels.items():
            for lv, powers in SCHEMES:
                cost = _cost(lv)
                errs = ", ".join(f"vs {r}: forces {e[0]:.1e}, torques {e[1]:.1e}" for r, e in
                                 ((r, exchange._rel(extrapolate(G, lv, powers) - ref, ref)) for r, ref in refs.items()))
                print(f"  {grading:<8} levels {lv!s:<13} powers {powers!s:<10} cost {cost:4.2f}x: {errs}")


def joint_limit(Ga: np.ndarray, Gb: np.ndarray, levels: tuple[int, ...],
                powers: tuple[float, ...]) -> tuple[np.ndarray, tuple[float, float]]:
    """The limit shared by two gradings, each with its own error coefficients, by least squares
    over ``levels`` of both (``G_g(M) = G∞ + Σ c_gj M^(−p_j)``); returns the limit and the
    largest residual relative to it (forces, torques): a small residual says one limit and
    the error model describe both gradings' sequences."""
    p, n = len(powers), len(levels)
    A = np.zeros((2 * n, 1 + 2 * p))
    A[:, 0] = 1.0
    for gi in range(2):
        for j, m in enumerate(levels):
            A[gi * n + j, 1 + gi * p:1 + (gi + 1) * p] = [float(m) ** (-q) for q in powers]
    Y = np.concatenate([Ga[[m - 1 for m in levels]], Gb[[m - 1 for m in levels]]]).reshape(2 * n, -1)
    sol = np.linalg.lstsq(A, Y, rcond=None)[0]
    lim = sol[0].reshape(Ga.shape[1:])
    res = (A @ sol - Y).reshape((2 * n,) + Ga.shape[1:])
    worst = [exchange._rel(r, lim) for r in res]
    return lim, (max(w[0] for w in worst), max(w[1] for w in worst))


def _cost(levels: tuple[int, ...]) -> float:
    """Σ N² of the levels against the default's (the operators scale as N², N sub-patches)."""
    n = {m: (1248 * m * m) for m in range(1, 9)}  # N = 1248 M² on the default base mesh
    return sum(n[m] ** 2 for m in levels) / sum(n[m] ** 2 for m in (2, 3, 4))


if __name__ == "__main__":
    main()
