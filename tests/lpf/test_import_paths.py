"""The module split of issue 10 keeps every import path that existed before it.

The name lists are the ``__all__`` of ``viewfactors.py``, ``exchange.py`` and
``thermal_network.py`` at commit f977ff7 (before the split), plus the private helpers that
tests/ and benchmarks/ imported from those paths then.
"""

from __future__ import annotations

import importlib

import pytest

BEFORE = {
    "ltpda_py.lpf.viewfactors": [
        "FaceGrid", "gauss_rectangle", "grid_view_factors", "obstructed_grid_view_factors",
        "point_vector_view_factors", "rect_to_cube_vector_view_factors", "shadowed_point_view_factors",
        "obstructed_view_factors", "rectangle_view_factors", "segments_blocked", "vector_moment_view_factors",
        "view_factor_parallel", "view_factor_perpendicular",
    ],
    "ltpda_py.lpf.exchange": [
        "DEFAULT_GRADING", "DEFAULT_H", "DEFAULT_LEVELS", "EH_OPTICS", "TM_OPTICS", "ExchangeOperators",
        "GainEstimate", "RadiosityMesh", "build_mesh", "exchange_gains", "exchange_operators", "gain_estimate",
        "radiation_pressure_gains", "radiometer_gains",
        # private, imported by tests/lpf/test_exchange.py and benchmarks/bench_lpf_gains.py
        "_rp_params", "_rm_params", "_rel", "_richardson_weights", "_extrapolate_levels", "_spd_solve",
        "_symmetric_operators",
    ],
    "ltpda_py.lpf.thermal_network": [
        "STEFAN_BOLTZMANN", "HeaterSpec", "SensorSpec", "ThermalNetwork", "ThermalParameters",
        "TransferFunctionSamples", "build_network", "sample_transfer_functions",
    ],
}


@pytest.mark.parametrize("module", sorted(BEFORE))
def test_old_names_import_from_old_paths(module):
    mod = importlib.import_module(module)
    missing = [n for n in BEFORE[module] if not hasattr(mod, n)]
    assert not missing, missing
    public = [n for n in BEFORE[module] if not n.startswith("_")]
    assert sorted(mod.__all__) == sorted(public)
    for name in public:  # the re-export is the object itself, not a copy
        obj = getattr(mod, name)
        home = getattr(obj, "__module__", None)
        if home is not None and home.startswith(module + "."):
            assert getattr(importlib.import_module(home), name) is obj


def test_switches_live_in_one_place():
    """Module switches are patched where they live; the packages do not carry stale copies
    (``monkeypatch.setattr`` on the package then raises instead of silently doing nothing)."""
    from ltpda_py.lpf import exchange, viewfactors
    from ltpda_py.lpf.exchange import face_pairs
    from ltpda_py.lpf.viewfactors import shadows

    assert shadows._USE_KERNEL is True and not hasattr(viewfactors, "_USE_KERNEL")
    assert face_pairs._ASSEMBLY_THREADS >= 1 and not hasattr(exchange, "_ASSEMBLY_THREADS")
