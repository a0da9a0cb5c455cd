"""Save + load of a 1e7-sample series with ltpda_py against raw h5py, in the same run.

What is timed (best of N, the two alternating so that both see the same machine):

* ltpda_py: ``lp.save(ts, path)`` then ``lp.load(path)`` of a 1e7-sample float64 TimeSeries
  (80 MB), with every integrity check of the format (storage checksum of every array,
  node ids, object hashes, the user block's CRC-32 of the metadata). Each repeat saves a new
  object (made before the timer starts), so the save computes its checksums (a second save of
  the same object would reuse them);
* raw h5py: ``create_dataset("y", data=y)`` in a new file, then ``f["y"][()]``: no checksum,
  no metadata, no atomic replace.

Correctness: the loaded series is bit-identical to the saved one with the same history id,
and a byte flipped in the stored data afterwards makes ``lp.load`` raise TamperError naming
the object (so the timed loads really verified the data).

Target (issue 15): ltpda_py at least 0.5x the speed of raw h5py (time ratio h5py / ltpda_py).

Run: ``python benchmarks/bench_storage.py [--repeats N] [--n SAMPLES]`` from the repository root.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import ltpda_py as lp

try:
    from ltpda_py.io import _checksum
except ImportError:  # the format-2 code (run with PYTHONPATH=<old checkout> to compare)
    _checksum = None

TARGET = 0.5


def main() -> None:
    import h5py

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--n", type=int, default=10_000_000)
    args = parser.parse_args()

    y = np.random.default_rng(2).standard_normal(args.n)
    tmp = Path(tempfile.mkdtemp(prefix="bench_storage_"))
    path, raw = tmp / "big.nc", tmp / "raw.h5"

    def lib() -> tuple[float, float, lp.TimeSeries]:
        nonlocal ts
        # a new object each time (not timed): its first save computes its storage checksums
        ts = lp.TimeSeries(y, fs=10.0, units="m", name="big")
        t0 = time.perf_counter()
        lp.save(ts, path)
        t1 = time.perf_counter()
        back = lp.load(path)
        return t1 - t0, time.perf_counter() - t1, back

    def h5() -> tuple[float, float, np.ndarray]:
        t0 = time.perf_counter()
        with h5py.File(raw, "w") as f:
            f.create_dataset("y", data=y)
        t1 = time.perf_counter()
        with h5py.File(raw, "r") as f:
            out = f["y"][()]
        return t1 - t0, time.perf_counter() - t1, out

    ts = None
    load_before = os.getloadavg()
    lib(), h5()  # warm up (imports, page cache)
    best_lib, best_h5 = (np.inf, 0.0, 0.0), (np.inf, 0.0, 0.0)
    for _ in range(args.repeats):  # alternating
        s, r, back = lib()
        if s + r < best_lib[0]:
            best_lib = (s + r, s, r)
        s, r, out = h5()
        if s + r < best_h5[0]:
            best_h5 = (s + r, s, r)
    load_after = os.getloadavg()

    # correctness: bit-identical, same history, and the load really verifies the data
    assert back.y.tobytes() == ts.y.tobytes() and back.history.id == ts.history.id
    assert out.tobytes() == y.tobytes()
    with h5py.File(path, "r") as f:
        fmt = f.attrs["ltpda_py_format"]
        dset = f["data/y"]
        offset = dset.id.get_offset() if dset.chunks is None else dset.id.get_chunk_info(0).byte_offset
    with open(path, "r+b") as fh:
        fh.seek(offset + 8 * (args.n // 2 if dset.chunks is None else 10))
        byte = fh.read(1)
        fh.seek(-1, 1)
        fh.write(bytes([byte[0] ^ 0x01]))
    try:
        lp.load(path)
    except lp.TamperError as exc:
        assert "big" in str(exc), exc
    except lp.FileFormatError as exc:  # format 2: fletcher32 fails in the probe, unnamed
        assert fmt == "2", exc
    else:
        raise AssertionError("a flipped data byte was not detected")

    ratio = best_h5[0] / best_lib[0]
    size = path.stat().st_size / 1e6
    mb = y.nbytes / 1e6
    print(f"save + load of {args.n:.0e} float64 samples ({mb:.0f} MB), best of {args.repeats}, alternating")
    print(f"  load average before {load_before[0]:.2f}, after {load_after[0]:.2f} (1 min); {os.cpu_count()} cores")
    kind = "blake3" if _checksum is not None and _checksum.available() else "none (SHA-256 content ids)"
    print(f"  ltpda_py {lp.__file__}, file format {fmt}, storage checksums: {kind}")
    print(f"  ltpda_py : {best_lib[0]:.3f} s (save {best_lib[1]:.3f} s, load {best_lib[2]:.3f} s), file {size:.1f} MB")
    print(f"  raw h5py : {best_h5[0]:.3f} s (write {best_h5[1]:.3f} s, read {best_h5[2]:.3f} s), "
          f"file {raw.stat().st_size / 1e6:.1f} MB")
    print(f"  ratio (h5py time / ltpda_py time): {ratio:.2f}x  target >= {TARGET}x  "
          f"{'MET' if ratio >= TARGET else 'NOT MET'}")
    print("  correctness: loaded data bit-identical, same history id; a flipped data byte raises TamperError")
    for p in (path, raw):
        p.unlink(missing_ok=True)
    tmp.rmdir()


if __name__ == "__main__":
    main()
