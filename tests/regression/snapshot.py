"""Bit-level fingerprints of representative results (issue 10: refactors change no result).

``python -m tests.regression.snapshot --write`` stores the fingerprints in
``tests/data/regression_fingerprints.json``; the test compares the current code against them.
The fingerprints were written *before* the module split of issue 10, from commit 5ec80dd, so
they are an independent record of what the code computed then, not a copy of what it computes
now. Each fingerprint is the SHA-256 of the float64/complex128 bytes of an array, plus the
history node id where the result is an analysis object.

Bits depend on the numeric platform (:mod:`tests.numeric_platform`: the CPU's SIMD paths in
numpy and numba), so the fingerprints are kept per platform: ``regression_fingerprints.json``
for the platform of the original record, ``regression_fingerprints/<platform>.json`` for
others, each written by ``--write`` on that platform from a commit whose results matched the
original record on its platform (the AVX-512 Zen 5 record: main at 8e8905e). A platform
without a record has nothing to compare bits with, and its test is skipped with that reason.

A record may hold a subset of the fingerprints of a result (the test compares the stored ones).
When ``lpf.force_block`` version 3 changed the default gain scheme (session 8: blended grading,
no edge crossings in the shadow quadrature), the records were pruned, not rewritten: the gains
of the old scheme are computed explicitly and kept under ``gains_*_v2`` (the values stored as
``gains_*_default`` before, unchanged: version 2 still replays bit-exactly), the EH1 results
that depend on the force gains were dropped from the reference record (it cannot be rewritten
off its platform) and the EH1 temperatures keep their data fingerprints without the history
id (which now holds force_block version 3). The Zen 5 record was then completed with
``--write`` from that commit (new ``gains_*_default`` and EH1 entries).

``lpf.force_block`` version 4 (session 14: the economy assembly) was recorded the same way: the
Zen 5 record's ``gains_*_default`` became ``gains_*_v3`` (values unchanged, computed explicitly
with ``economy=False``), its EH1 entries that depend on the force gains were dropped and the
test passed with that record (version 3 and everything else the same bits); ``--write`` then
added the new ``gains_*_default`` and EH1 entries, and a diff of the two records showed no other
change. The reference record holds no force-dependent entries since session 8.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

DATA = Path(__file__).resolve().parents[1] / "data"
REF = DATA / "regression_fingerprints.json"


def reference_file() -> Path:
    """The fingerprint record of this process's numeric platform (it may not exist yet)."""
    from tests import numeric_platform

    if numeric_platform.is_reference():
        return REF
    return DATA / "regression_fingerprints" / (numeric_platform.key().replace(" ", "-") + ".json")


def stored_fingerprints() -> dict[str, Any] | None:
    """This platform's stored fingerprints, or None if it has no record."""
    path = reference_file()
    return json.loads(path.read_text()) if path.is_file() else None


def _h(arr: Any) -> str:
    a = np.ascontiguousarray(np.asarray(arr))
    return hashlib.sha256(str(a.dtype).encode() + str(a.shape).encode() + a.tobytes()).hexdigest()


def fingerprints() -> dict[str, Any]:
    """Compute the fingerprints with the current code."""
    import ltpda_py as lp
    from ltpda_py.lpf.exchange import radiation_pressure_gains, radiometer_gains
    from ltpda_py.lpf.geometry import Geometry

    out: dict[str, Any] = {}
    g = Geometry()
    out["gains_rp_default"] = _h(radiation_pressure_gains(g))
    out["gains_rm_default"] = _h(radiometer_gains(g))
    # the scheme of lpf.force_block version 2 (the default until session 8)
    out["gains_rp_v2"] = _h(radiation_pressure_gains(g, grading="graded", edge_crossings=True, economy=False))
    out["gains_rm_v2"] = _h(radiometer_gains(g, grading="graded", edge_crossings=True, economy=False))
    # the scheme of lpf.force_block version 3 (the default until session 14)
    out["gains_rp_v3"] = _h(radiation_pressure_gains(g, economy=False))
    out["gains_rm_v3"] = _h(radiometer_gains(g, economy=False))

    wn = lp.noise.white(fs=10.0, nsecs=2000.0, sigma=1.0, units="m", seed=7, name="wn")
    p = wn.psd(window="hanning", nfft=2000)
    out["psd"] = {"y": _h(p.y), "f": _h(p.f), "id": p.history.node.id}
    lp_ = wn.lpsd()
    out["lpsd"] = {"y": _h(lp_.y), "f": _h(lp_.f), "id": lp_.history.node.id}

    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "pipelines"))
    import eh1_heater_experiment as eh1

    res = eh1.run(mesh=0.024)
    keys = ("H1", "dT_x", "F_x", "F_x_RP", "F_x_RM", "tau_z", "tau_y_RM", "TS_+X_1", "T_EH+Y_01", "a_x", "asd_a_x",
            "snr_a_x")
    for key in keys:
        if key not in res:
            continue
        obj = res[key]
        arrs = obj._data_arrays()
        out[f"eh1:{key}"] = {"id": obj.history.node.id, **{k: _h(v) for k, v in sorted(arrs.items())}}
    m = res["model"]
    out["eh1:model"] = {"id": m.history.node.id, **{k: _h(v) for k, v in sorted(m._data_arrays().items())}}
    return out


if __name__ == "__main__":
    fp = fingerprints()
    if "--write" in sys.argv:
        out = reference_file()
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(fp, indent=1, sort_keys=True) + "\n")
        print(f"wrote {out}")
    else:
        print(json.dumps(fp, indent=1, sort_keys=True))
