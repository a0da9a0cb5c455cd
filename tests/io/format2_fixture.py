"""The objects of ``tests/data/format2/format2_sample.nc`` (a file written by format 2).

:func:`build` makes them from seeds; ``python tests/io/format2_fixture.py`` wrote the file with
the format-2 writer (commit 08a0aee, before format 3). ``tests/io/test_storage.py`` loads the
committed file with the current code and compares it with a fresh :func:`build`: the same data
bit for bit and the same history ids (the oracle is the old writer's file).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import ltpda_py as lp

FILE = Path(__file__).resolve().parents[1] / "data" / "format2" / "format2_sample.nc"


def build() -> lp.Collection:
    """A collection touching every stored kind: epoch series, complex spectrum, blobs, nesting."""
    x = lp.noise.white(fs=10.0, nsecs=300.0, sigma=1.0, units="m", seed=21, name="x")
    y = lp.TimeSeries(np.arange(500.0) ** 0.5, fs=2.0, t0=3.5, units="V", name="y",
                      epoch="2016-03-01T12:00:00Z")
    scaled = (x * 2.0 + x).with_name("scaled")
    spec = lp.spectral.tfe(x, scaled, navs=4).with_name("tfe")  # complex, with dy
    lit = lp.TimeSeries(np.linspace(-1.0, 1.0, 64), fs=1.0, units="K", name="lit")
    windowed = lp.spectral.psd(x, window=np.hanning(128)).with_name("psd_win")  # literal array blob
    inner = lp.Collection({"a/b": y.with_name("a/b"), "100%": lit.with_name("100%")}, name="inner")
    return lp.Collection({"x": x, "scaled": scaled, "tfe": spec, "psd_win": windowed, "inner": inner},
                         name="format2_sample")


if __name__ == "__main__":  # pragma: no cover - run once with the format-2 writer
    FILE.parent.mkdir(parents=True, exist_ok=True)
    lp.save(build(), FILE)
    print(FILE, FILE.stat().st_size)
