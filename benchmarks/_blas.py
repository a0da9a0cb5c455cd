"""Which OpenBLAS kernels a benchmark runs, for its printout (shared by the benchmarks).

Some machines set ``OPENBLAS_CORETYPE`` (and ``OPENBLAS_L2_SIZE``) because older OpenBLAS
builds compute wrong results or crash on their processors; the project machine sets
``Haswell`` on an AMD Zen 5, which slows the AVX-512 BLAS a current numpy brings (measured:
a 1728 × 1728 Cholesky factorisation 36 → 27 ms, ``X Xᵀ`` of 1728 × 768 47 → 28 ms). Its
README says to unset both together in a benchmark command alone, never in tests or CI (the
last bits of BLAS results depend on the kernels). :func:`blas_kernels` says which kernels
run and, if they are forced, which this CPU gets without the variables.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

FORCING = ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE")


def _openblas_architectures(info: list[dict]) -> list[str]:
    return sorted({str(i.get("architecture")) for i in info if i.get("internal_api") == "openblas"})


def _blas_libraries(info: list[dict]) -> str:
    return ", ".join(sorted({f"{i.get('internal_api')} {i.get('version')}" for i in info
                             if i.get("user_api") == "blas"})) or "none found"


def blas_kernels() -> str:
    """One line: the OpenBLAS kernels of this process (threadpoolctl) and, where
    ``OPENBLAS_CORETYPE`` forces them, those of a child process without :data:`FORCING`
    (other BLAS libraries are named; a failed child is said, not raised: this is a printout)."""
    import numpy  # noqa: F401  (loads numpy's and scipy's OpenBLAS for threadpoolctl)
    import scipy.linalg  # noqa: F401
    from threadpoolctl import threadpool_info

    info = threadpool_info()
    here = _openblas_architectures(info)
    if not here:
        return f"BLAS: {_blas_libraries(info)} (not OpenBLAS: OPENBLAS_CORETYPE does not apply)"
    forced = {k: os.environ[k] for k in FORCING if k in os.environ}
    if not forced:
        return f"OpenBLAS kernels: {', '.join(here)} (this CPU's own choice)"
    env = {k: v for k, v in os.environ.items() if k not in forced}
    code = ("import json, numpy, scipy.linalg; from threadpoolctl import threadpool_info; "
            "print(json.dumps(threadpool_info()))")
    try:
        child = subprocess.run([sys.executable, "-c", code], env=env, check=True, capture_output=True,
                               text=True, timeout=120)
        own = ", ".join(_openblas_architectures(json.loads(child.stdout)))
    except (OSError, ValueError, subprocess.SubprocessError) as exc:
        own = f"unknown ({type(exc).__name__})"
    return (f"OpenBLAS kernels: {', '.join(here)}, forced by {forced}; this CPU's own: {own} "
            f"(what a user's machine runs: unset {' and '.join(FORCING)} in the benchmark command)")
