"""Bit-level fingerprints of representative results (issue 10: refactors change no result).

``python -m tests.regression.snapshot --write`` stores the fingerprints in
``tests/data/regression_fingerprints.json``; the test compares the current code against them.
The fingerprints were written *before* the module split of issue 10, from commit 5ec80dd, so
they are an independent record of what the code computed then, not a copy of what it computes
now. Each fingerprint is the SHA-256 of the float64/complex128 bytes of an array, plus the
history node id where the result is an analysis object.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

REF = Path(__file__).resolve().parents[1] / "data" / "regression_fingerprints.json"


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
        REF.write_text(json.dumps(fp, indent=1, sort_keys=True) + "\n")
        print(f"wrote {REF}")
    else:
        print(json.dumps(fp, indent=1, sort_keys=True))
