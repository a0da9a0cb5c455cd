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


def blas_kernels() -> str:
    """One line: the OpenBLAS kernels of this process (threadpoolctl) and, where
    ``OPENBLAS_CORETYPE`` forces them, those of a child process without :data:`FORCING`."""
    import numpy  # noqa: F401  (loads numpy's and scipy's OpenBLAS for threadpoolctl)
    import scipy.linalg  # noqa: F401
    from threadpoolctl import threadpool_info

    here = _openblas_architectures(threadpool_info())
    forced = {k: os.environ[k] for k in FORCING if k in os.environ}
    if not forced:
        return f"OpenBLAS kernels: {', '.join(here)} (this CPU's own choice)"
    env = {k: v for k, v in os.environ.items() if k not in forced}
    code = ("import json, numpy, scipy.linalg; from threadpoolctl import threadpool_info; "
            "print(json.dumps(threadpool_info()))")
    child = subprocess.run([sys.executable, "-c", code], env=env, check=True, capture_output=True, text=True)
    own = _openblas_architectures(json.loads(child.stdout))
    return (f"OpenBLAS kernels: {', '.join(here)}, forced by {forced}; this CPU's own: {', '.join(own)} "
            f"(what a user's machine runs: unset {' and '.join(FORCING)} in the benchmark command)")
