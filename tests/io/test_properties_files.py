"""Property tests of files (issue 9): random series survive save -> load exactly; random
byte-level corruption of a saved file either loads the identical content or raises the
library's own error; it never returns different data and never crashes the process.

Oracles: the in-memory object (data bytes, units, name, description, history ids); for the
corruptions, the uncorrupted load. Corruptions run in a subprocess batch first (a segfault in
HDF5 would kill only that process and fail the test with its exit status), then a smaller
batch in-process under hypothesis.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import ltpda_py as lp

_UNITS = ["", "K", "mK", "m s-2", "m / (Hz(1/2) s2)", "K2/Hz", "N m", "uV", "Hz(-1/3)", "kg m2 / s3", "Jy", "ct"]

_names = st.text(st.characters(codec="utf-8", exclude_characters="\x00"), min_size=0, max_size=300).filter(
    lambda s: s not in (".", ".."))
_values = st.floats(allow_nan=True, allow_infinity=True, width=64)


@st.composite
def series(draw):
    n = draw(st.integers(0, 1000))
    kind = draw(st.sampled_from(["float", "complex", "int"]))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    if kind == "float":
        y = rng.standard_normal(n) * 10.0 ** draw(st.integers(-300, 300))
        special = draw(st.lists(st.tuples(st.integers(0, max(n - 1, 0)), _values), max_size=5))
        for i, v in special:
            if n:
                y[i] = v
    elif kind == "complex":
        y = rng.standard_normal(n) + 1j * rng.standard_normal(n)
        for i, re, im in draw(st.lists(st.tuples(st.integers(0, max(n - 1, 0)), _values, _values), max_size=5)):
            if n:
                y[i] = complex(re, im)
    else:
        y = rng.integers(-(2**40), 2**40, n).astype(float)
    fs = draw(st.floats(1e-6, 1e6, allow_nan=False))
    t0 = draw(st.floats(-1e9, 1e9, allow_nan=False))
    dy = None if kind == "complex" or not draw(st.booleans()) else np.abs(rng.standard_normal(n))
    epoch = draw(st.sampled_from([None, "2016-03-01T00:00:00Z", "1999-12-31T23:59:59.5+01:00"]))
    return lp.TimeSeries(y, fs=fs, t0=t0, units=draw(st.sampled_from(_UNITS)), dy=dy, epoch=epoch,
                         name=draw(_names), description=draw(_names))


def _same(a, b):
    assert type(a) is type(b)
    assert a.name == b.name and a.description == b.description
    assert a.units == b.units and a._meta() == b._meta()
    assert a._data_arrays().keys() == b._data_arrays().keys()
    for k, arr in a._data_arrays().items():
        other = b._data_arrays()[k]
        assert arr.dtype == other.dtype and arr.shape == other.shape and arr.tobytes() == other.tobytes()
    assert [n.id for n in a.history.nodes()] == [n.id for n in b.history.nodes()]
    assert a.history.selector == b.history.selector


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                 HealthCheck.too_slow])
@given(ts=series(), wrap=st.booleans())
def test_random_series_round_trip(ts, wrap, tmp_path):
    path = tmp_path / "p.nc"
    if wrap:  # through a collection, with a derived member
        member = ts if ts.name else ts.with_name("unnamed")
        derived = (lp.split(member, samples=[0, len(member) // 2]) if len(member) >= 2 else member).with_name("part")
        coll = lp.Collection([member, derived], name="c")
        back = lp.load(lp.save(coll, path))
        assert back.names == coll.names
        for key in coll.names:
            _same(coll[key], back[key])
        return
    _same(ts, lp.load(lp.save(ts, path)))


# ------------------------------------------------------------------ byte-level corruption

_CORRUPTOR = r"""
import json, sys, traceback
import numpy as np
import ltpda_py as lp

src, work, seed, count = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
orig = lp.load(src)
ref = [(m.name, {k: a.tobytes() for k, a in m._data_arrays().items()}, str(m.units), m.history.id)
       for m in orig]
data = bytearray(open(src, "rb").read())
rng = np.random.default_rng(seed)
out = {"same": 0, "refused": 0, "bad": []}
for i in range(count):
    buf = bytearray(data)
    mode = i % 4
    if mode == 0:  # flip a few random bits
        for pos in rng.integers(0, len(buf), rng.integers(1, 4)):
            buf[pos] ^= 1 << int(rng.integers(0, 8))
    elif mode == 1:  # overwrite a random run of bytes
        pos = int(rng.integers(0, len(buf) - 16)); n = int(rng.integers(1, 16))
        buf[pos:pos + n] = bytes(rng.integers(0, 256, n, dtype=np.uint8))
    elif mode == 2:  # truncate
        buf = buf[: int(rng.integers(0, len(buf)))]
    else:  # zero a block
        pos = int(rng.integers(0, len(buf) - 64)); buf[pos:pos + 64] = bytes(64)
    with open(work, "wb") as fh:
        fh.write(buf)
    try:
        got = lp.load(work)
    except lp.LtpdaError:
        out["refused"] += 1
        continue
    except BaseException as exc:
        out["bad"].append(f"{mode}: {type(exc).__name__}: {str(exc)[:200]}")
        continue
    res = [(m.name, {k: a.tobytes() for k, a in m._data_arrays().items()}, str(m.units), m.history.id)
           for m in got]
    if res != ref:
        out["bad"].append(f"{mode}: loaded different content")
    else:
        out["same"] += 1
print(json.dumps(out))
"""


@pytest.fixture(scope="module")
def small_file(tmp_path_factory):
    d = tmp_path_factory.mktemp("corrupt")
    ts = lp.TimeSeries(np.linspace(-1, 1, 40), fs=2.0, t0=1.0, units="m / (Hz(1/2) s2)", name="a")
    z = lp.TimeSeries(np.array([1 + 2j, complex(0, np.inf), np.nan]), fs=1.0, name="z")
    coll = lp.Collection([ts, (ts * 2.0).with_name("b"), z], name="c")
    path = d / "small.nc"
    lp.save(coll, path)
    return path


def test_random_corruptions_in_a_subprocess_batch(small_file, tmp_path, subprocess_env):
    env = {**subprocess_env, "LTPDA_PROBE_TIMEOUT": "5"}
    proc = subprocess.run([sys.executable, "-c", _CORRUPTOR, str(small_file), str(tmp_path / "w.nc"), "7", "24"],
                          capture_output=True, text=True, env=env, timeout=300)
    assert proc.returncode == 0, f"corruption batch crashed ({proc.returncode}): {proc.stderr[-3000:]}"
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["bad"] == [], out["bad"][:10]
    assert out["same"] + out["refused"] == 24
    assert out["refused"] >= 12  # the corruptions do hit: most are refused


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_random_corruption_in_process(small_file, tmp_path, data):
    raw = bytearray(small_file.read_bytes())
    edits = data.draw(st.lists(st.tuples(st.integers(0, len(raw) - 1), st.integers(0, 255)), min_size=1,
                               max_size=8))
    for pos, value in edits:
        raw[pos] = value
    if data.draw(st.booleans()):
        raw = raw[: data.draw(st.integers(0, len(raw)))]
    work = tmp_path / "w.nc"
    work.write_bytes(bytes(raw))
    try:
        got = lp.load(work)
    except lp.LtpdaError:
        return
    orig = lp.load(small_file)
    assert got.names == orig.names
    for key in orig.names:
        _same(orig[key], got[key])


def test_checksum_catches_corruption_before_hdf5(small_file, tmp_path, monkeypatch):
    """A corrupt file never reaches HDF5 in this process: the child probe reads it first."""
    import ltpda_py.io._probe as probe_module

    raw = bytearray(small_file.read_bytes())
    raw[len(raw) // 2] ^= 0x10
    bad = tmp_path / "bad.nc"
    bad.write_bytes(bytes(raw))
    calls = []
    real = probe_module.probe
    monkeypatch.setattr("ltpda_py.io._read.probe", lambda p: (calls.append(p), real(p)))
    try:
        lp.load(bad)
    except lp.LtpdaError:
        pass
    assert calls == [bad]
    calls.clear()
    lp.load(small_file)
    assert calls == []  # an intact file is read directly


@pytest.mark.parametrize("child, message", [("while True: pass", "did not finish"),
                                            ("import os; os.abort()", r"crashed \(signal 6\)"),
                                            ("raise SystemExit('HDF5 says no')", "HDF5 says no")])
def test_hdf5_hang_or_crash_on_a_file_is_a_library_error(small_file, tmp_path, monkeypatch, child, message):
    import ltpda_py.io._probe as probe_module

    raw = bytearray(small_file.read_bytes())
    raw[-1] ^= 1
    bad = tmp_path / "bad.nc"
    bad.write_bytes(bytes(raw))
    monkeypatch.setattr(probe_module, "_CHILD", child)
    monkeypatch.setattr(probe_module, "TIMEOUT", 3.0)
    with pytest.raises(lp.FileFormatError, match=message):
        lp.load(bad)
