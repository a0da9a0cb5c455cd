"""Write the v0.1.0 replay fixtures of this directory with the OLD code (commit 5ec80dd).

Run from a checkout of that commit, never with the current code (the fixtures are the
independent record of what version 1 of the spectral operations computed)::

    git worktree add /tmp/old_ltpda 5ec80dd
    PYTHONPATH=/tmp/old_ltpda /work/main/.venv/bin/python tests/data/v0_1/make_fixtures.py
    git worktree remove /tmp/old_ltpda

It writes ``spectral_v1.nc`` (seeded noise and every version-1 spectral estimator with several
option combinations) and ``eh1_v1.nc`` (a small EH1 heater run saved as ``ltpda run`` does).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import ltpda_py as lp

HERE = Path(__file__).resolve().parent
OLD = Path(lp.__file__).resolve().parents[1]


def spectral() -> lp.Collection:
    sp = lp.dsp.spectral
    x = lp.noise.white(fs=10.0, nsecs=123.4, sigma=1.0, units="m", seed=11, name="x")  # N = 1234 (even)
    e = lp.noise.white(fs=10.0, nsecs=123.4, sigma=0.3, units="m", seed=12, name="e")
    y = (x * 0.5 + e).with_name("y")
    xo = lp.noise.white(fs=1.0, nsecs=1233.0, sigma=2.0, units="V", seed=13, name="xo")  # odd length
    eo = lp.noise.white(fs=1.0, nsecs=1233.0, sigma=1.0, units="V", seed=14, name="eo")
    yo = (xo - eo * 0.7).with_name("yo")
    out: dict[str, object] = {"x": x, "y": y, "xo": xo, "yo": yo}
    pairs = {"": (x, y), "_odd": (xo, yo)}
    welch_all = {  # every Welch estimator
        "default": ({}, ""),
        "navs5": ({"navs": 5}, ""),  # N = 1234, navs = 5: the nfft rule of version 1
        "navs10_odd": ({"navs": 10}, "_odd"),  # N = 1233: v1 nfft 305, LTPDA's rule 304
        "nfft256_hann_d1": ({"nfft": 256, "window": "hanning", "detrend_order": 1}, ""),
        "nfft128_d2_median": ({"nfft": 128, "detrend_order": 2, "average": "median"}, "_odd"),
        "nfft300_dneg1_ov0": ({"nfft": 300, "detrend_order": -1, "overlap": 0.0}, "_odd"),
    }
    for tag, (kw, sfx) in welch_all.items():
        a, b = pairs[sfx]
        out[f"psd_{tag}"] = sp.psd(a, **kw)
        out[f"asd_{tag}"] = sp.asd(a, **kw)
        out[f"cpsd_{tag}"] = sp.cpsd(a, b, **kw)
        out[f"tfe_{tag}"] = sp.tfe(a, b, **kw)
        out[f"cohere_{tag}"] = sp.cohere(a, b, **kw)
        out[f"mscohere_{tag}"] = sp.mscohere(a, b, **kw)
    out["psd_nfft200_kaiser"] = sp.psd(x, nfft=200, window="kaiser", psll=150.0)
    out["asd_nfft100_d3_nuttall4b"] = sp.asd(xo, nfft=100, detrend_order=3, window="nuttall4b")
    out["psd_navs4_rect"] = sp.psd(xo, navs=4, window="rectangular")
    out["psd_navs17"] = sp.psd(x, navs=17)  # v1 nfft 193, LTPDA's rule 192
    out["asd_navs5_kaiser"] = sp.asd(x, navs=5, window="kaiser")  # v1 nfft 638, LTPDA's rule 637
    out["tfe_navs8_hann"] = sp.tfe(x, y, navs=8, window="hanning")  # v1 nfft 275, LTPDA's rule 274
    out["psd_winarray"] = sp.psd(x, window=np.hanning(160))
    out["psd_spectrum_navs7_hann"] = sp.psd(xo, navs=7, window="hanning", scaling="spectrum")
    out["cpsd_spectrum_navs5"] = sp.cpsd(xo, yo, navs=5, scaling="spectrum")
    out["cohere_complex_navs5"] = sp.cohere(xo, yo, navs=5, kind="complex")
    lpsd_all = {  # every LPSD estimator
        "small": ({"Kdes": 10, "Jdes": 40}, ""),  # one frequency whose v1 segment starts differ
        "d1_hann": ({"Kdes": 5, "Jdes": 50, "detrend_order": 1, "window": "hanning"}, "_odd"),  # also
        "d2_olap": ({"Kdes": 15, "Jdes": 50, "detrend_order": 2, "olap": 0.3}, ""),
        "paper": ({"Kdes": 20, "Jdes": 30, "grid": "paper", "Kmin": 2}, "_odd"),
    }
    for tag, (kw, sfx) in lpsd_all.items():
        a, b = pairs[sfx]
        out[f"lpsd_{tag}"] = sp.lpsd(a, **kw)
        out[f"lasd_{tag}"] = sp.lasd(a, **kw)
        out[f"lcpsd_{tag}"] = sp.lcpsd(a, b, **kw)
        out[f"ltfe_{tag}"] = sp.ltfe(a, b, **kw)
        out[f"lcohere_{tag}"] = sp.lcohere(a, b, **kw)
    out["lpsd_dneg1_bh92"] = sp.lpsd(xo, Kdes=8, Jdes=30, detrend_order=-1, window="bh92")
    out["lasd_d3_lmin"] = sp.lasd(x, Kdes=10, Jdes=40, detrend_order=3, Lmin=50, bmin=2.0)
    out["lpsd_spectrum"] = sp.lpsd(x, Kdes=20, Jdes=40, scaling="spectrum", psll=120.0)
    out["lcpsd_spectrum"] = sp.lcpsd(xo, yo, Kdes=20, Jdes=40, scaling="spectrum")
    members = [obj if obj.name == key else obj.with_name(key) for key, obj in out.items()]
    return lp.Collection(members, name="spectral_v1")


#: Members of the EH1 fixture: inputs, model, the chain to the v1 ASD and what is made from it
#: (all 65 results of a run would take 2.6 MB; the history DAG is stored whole either way).
EH1_KEEP = ("H1", "H2", "model", "T_EH+X_00", "TS_+X_1", "F_x_RP", "F_x_RM", "F_x", "tau_z", "T_+X_mean",
            "dT_x", "a_x", "asd_a_x", "requirement", "snr_a_x", "P_for_snr")


def eh1(dest: Path) -> None:
    """The EH1 heater experiment at mesh 0.024, 4000 s, saved as ``ltpda run`` saves it
    (a Collection named after the pipeline, members renamed to their keys) but with the
    members EH1_KEEP only."""
    sys.path.insert(0, str(OLD / "pipelines"))
    import eh1_heater_experiment as pipeline

    res = pipeline.run(mesh=0.024, total=4000.0, duration=2000.0)
    members = [res[k] if res[k].name == k else res[k].with_name(k) for k in EH1_KEEP]
    lp.save(lp.Collection(members, name="eh1_heater_experiment"), dest)


if __name__ == "__main__":
    if (OLD / "ltpda_py" / "dsp" / "spectral_v1.py").exists():
        sys.exit("run this with the old code (commit 5ec80dd) on PYTHONPATH, not the current one")
    print("ltpda_py from", OLD, "version", lp.__version__)
    lp.save(spectral(), HERE / "spectral_v1.nc")
    if "--no-eh1" not in sys.argv:
        eh1(HERE / "eh1_v1.nc")
    for f in sorted(HERE.glob("*.nc")):
        print(f.name, f.stat().st_size, "bytes")
