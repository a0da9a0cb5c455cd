"""The numeric platform of this process: what decides the last bits of floating-point results.

The same code, numpy, numba and inputs give the same bits only on CPUs with the same SIMD
paths: numpy dispatches its transcendental and reduction loops on the CPU's SIMD features
(AVX2 or AVX-512), and numba compiles its kernels for the host CPU. Results from CPUs with
other paths differ in the last bits (≈ 1e-12 relative for the EH1 chain; see
docs/reproducibility.md). Bit-level reference data are therefore kept per platform:
:data:`REFERENCE` is the platform the stored fixtures (``tests/data/v0_1``,
``tests/data/regression_fingerprints.json``) were written on.
"""

from __future__ import annotations

import platform

#: the platform of the fixtures written in sessions 1–4 (2-core AMD EPYC Zen 3 VMs: AVX2, no AVX-512)
REFERENCE = "x86_64 X86_V3 znver3"


def key() -> str:
    """``"<machine> <numpy's widest SIMD group found> <LLVM host CPU>"``, e.g. ``x86_64 X86_V4 znver5``."""
    import llvmlite.binding as llvm
    from numpy._core._multiarray_umath import __cpu_features__ as features

    groups = [g for g in ("X86_V4", "X86_V3", "X86_V2") if features.get(g)]
    return f"{platform.machine()} {groups[0] if groups else 'none'} {llvm.get_host_cpu_name()}"


def is_reference() -> bool:
    """True on the platform the stored bit-level fixtures were written on."""
    return key() == REFERENCE
