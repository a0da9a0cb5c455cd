"""Version 1 of the spectral estimators: files made by ltpda_py 0.1.0 replay bit-exactly.

The oracle is the old code itself: ``tests/data/v0_1/*.nc`` were written by commit 5ec80dd
(``tests/data/v0_1/make_fixtures.py``, README there), and the hashes below are the
fingerprints that commit recorded in ``tests/data/regression_fingerprints.json`` (f977ff7).
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pytest
from scipy import signal

import ltpda_py as lp
from ltpda_py.cli import main
from ltpda_py.core.replay import compare
from ltpda_py.dsp import spectral, spectral_v1
from ltpda_py.dsp.windows import get_window, recommended_overlap
from tests import numeric_platform

DATA = Path(__file__).resolve().parents[1] / "data" / "v0_1"
SPECTRAL = DATA / "spectral_v1.nc"
EH1 = DATA / "eh1_v1.nc"
OPS = ("psd", "asd", "cpsd", "tfe", "cohere", "mscohere", "lpsd", "lasd", "lcpsd", "ltfe", "lcohere")
CROSS = {"cpsd", "tfe", "cohere", "mscohere", "lcpsd", "ltfe", "lcohere"}


@pytest.fixture(scope="module")
def old_spectra() -> lp.Collection:
    return lp.load(SPECTRAL)


def _ops(obj) -> set[tuple[str, int]]:
    return {(n.op, n.version) for n in obj.history.node.ancestors()}


def _estimator_node(obj):
    node = obj.history.node
    return node.inputs[0][0] if node.op == "core.with_name" else node


def _h(arr) -> str:  # as tests/regression/snapshot.py
    a = np.ascontiguousarray(np.asarray(arr))
    return hashlib.sha256(str(a.dtype).encode() + str(a.shape).encode() + a.tobytes()).hexdigest()


def test_fixtures_hold_every_estimator_at_version_1(old_spectra):
    seen = set().union(*(_ops(old_spectra[k]) for k in old_spectra.names))
    spectral_ops = {(op, v) for op, v in seen if op.removeprefix("dsp.") in OPS}
    assert spectral_ops == {(f"dsp.{op}", 1) for op in OPS}
    eh1_ops = _ops(lp.load(EH1)["asd_a_x"])
    assert ("dsp.asd", 1) in eh1_ops and ("dsp.asd", 2) not in eh1_ops


def _scaled_difference(stored, new) -> float:
    """max |new - stored| / max |stored| over the object's data arrays (0 when equal)."""
    worst = 0.0
    old, now = stored._data_arrays(), new._data_arrays()
    assert sorted(old) == sorted(now)
    for k, a in old.items():
        a, b = np.asarray(a), np.asarray(now[k])
        assert a.shape == b.shape and a.dtype == b.dtype
        scale = np.max(np.abs(a)) if a.size else 0.0
        d = np.max(np.abs(b - a)) if a.size else 0.0
        worst = max(worst, 0.0 if d == 0 else float(d / scale) if scale else np.inf)
    return worst


def test_every_old_object_replays_bit_exactly(old_spectra):
    """Bit for bit on the fixtures' numeric platform; elsewhere (other SIMD paths, see
    tests/numeric_platform.py) to 1e-12 of each array's largest value, the same node ids."""
    objs = [old_spectra[k] for k in old_spectra.names]
    outcomes = lp.replay_many(objs, rerecord=True)  # same node ids through the public wrappers
    if numeric_platform.is_reference():
        assert [(stored.name, diff) for stored, _, diff in outcomes if diff] == []
    else:
        assert {stored.name: _scaled_difference(stored, new) for stored, new, diff in outcomes
                if diff and _scaled_difference(stored, new) > 1e-12} == {}
    for stored, new, _ in outcomes:
        assert new.history.node.id == stored.history.node.id
        if isinstance(stored, lp.FrequencySeries):
            assert new.dy is None and stored.dy is None
            if numeric_platform.is_reference():
                assert np.array_equal(new.f, stored.f)


@pytest.mark.parametrize("path", [SPECTRAL, EH1], ids=["spectral", "eh1"])
def test_ltpda_replay_exits_0(path, capsys):
    # bit for bit on the fixtures' platform; elsewhere within a tolerance: 1e-9 relative (the
    # ASD's smallest bins), and 1e-29 N m absolute for tau_z, which is zero by symmetry
    # (|tau_z| <= 3e-30 N m: rounding noise, whose relative difference means nothing)
    tol = [] if numeric_platform.is_reference() else ["--rtol", "1e-9", "--atol", "1e-29"]
    assert main(["replay", str(path), *tol]) == 0
    out = capsys.readouterr().out
    assert "DIFFERS" not in out and "objects replayed" in out


def test_the_fixtures_tell_version_1_from_version_2(old_spectra):
    """Each legacy switch matters for some stored object: v2 on the same inputs differs there."""
    inputs = {old_spectra[k].history.node.id: old_spectra[k] for k in ("x", "y", "xo", "yo")}
    kinds: dict[str, set[str]] = {}
    for key in old_spectra.names:
        node = _estimator_node(old_spectra[key])
        if not node.op.startswith("dsp."):
            continue
        stored = old_spectra[key]
        args = node.call_arguments([inputs[p.id] for p, _ in node.inputs])
        op = node.op.removeprefix("dsp.")
        fn = getattr(spectral, op)
        if "drop_window_samples" in fn.__ltpda_op__.signature.parameters:
            args["drop_window_samples"] = False
        new = fn(**args)
        close = {"rtol": 1e-12, "atol": 0}  # v2's compiled LPSD kernels sum in another order
        if new.y.shape == stored.y.shape and np.allclose(new.y, stored.y, **close):
            continue
        if new.y.shape == stored.y.shape and np.allclose(np.conjugate(new.y), stored.y, **close):
            kinds.setdefault("conjugate", set()).add(op)
        elif op.startswith("l"):
            kinds.setdefault("lpsd starts", set()).add(op)
        else:
            kinds.setdefault("nfft rule", set()).add(op)
    assert kinds["conjugate"] == {"cpsd", "lcpsd"}
    assert {"psd", "asd", "tfe"} <= kinds["nfft rule"]
    assert {"lpsd", "lasd", "ltfe", "lcohere"} <= kinds["lpsd starts"]


def test_version_1_matches_the_fingerprints_of_the_old_code():
    # tests/data/regression_fingerprints.json at f977ff7, written by commit 5ec80dd
    wn = lp.noise.white(fs=10.0, nsecs=2000.0, sigma=1.0, units="m", seed=7, name="wn")
    p = spectral_v1.psd_v1(wn, window="hanning", nfft=2000)
    assert p.history.node.id == "1956e3861188b4d1cfb36f2fe2f587b35ac65da4"
    assert _h(p.y) == "8d05c251ec2e162457f5b511e79fe6e346bd572e146b9cce773b35ab33593e77"
    assert _h(p.f) == "53fd39432b8ed8c8055493cbaae18176de0896e5d490be1fb3b888851ecc7bd1"
    q = spectral_v1.lpsd_v1(wn)
    assert q.history.node.id == "59aece2759386d9784974240e26d665fdc336c18"
    assert _h(q.y) == "fe9af45fc482238b898545fd5d3c7c86e0f1414392ee9b56ecb6a9a4d77e21c7"
    assert _h(q.f) == "b7b47303ec30329e10287da561b1fbdb78484813d16d1f49c6f6862c2c138303"


def _call(op: str, module, suffix: str = ""):
    x = lp.noise.white(fs=10.0, nsecs=200.0, sigma=1.0, units="m", seed=3, name="x")
    y = lp.noise.white(fs=10.0, nsecs=200.0, sigma=1.0, units="V", seed=4, name="y")
    fn = getattr(module, op + suffix)
    kw = {"navs": 4} if op in ("psd", "asd", "cpsd", "tfe", "cohere", "mscohere") else {"Kdes": 10, "Jdes": 30}
    return fn(x, y, **kw) if op in CROSS else fn(x, **kw)


@pytest.mark.parametrize("op", OPS)
def test_new_calls_record_version_2_and_v1_calls_version_1(op):
    new = _call(op, spectral)
    assert (new.history.node.op, new.history.node.version) == (f"dsp.{op}", 2)
    old = _call(op, spectral_v1, "_v1")
    assert (old.history.node.op, old.history.node.version) == (f"dsp.{op}", 1)
    assert old.dy is None
    assert lp.registered()[f"dsp.{op}"] == [1, 2]


def test_methods_record_version_2():
    x = lp.noise.white(fs=10.0, nsecs=100.0, sigma=1.0, units="m", seed=5, name="x")
    assert x.psd(nfft=100).history.node.version == 2
    assert x.lpsd(Kdes=10, Jdes=30).history.node.version == 2


def test_v1_round_trip_made_now(tmp_path):
    x = lp.noise.white(fs=10.0, nsecs=123.4, sigma=1.0, units="m", seed=8, name="x")
    y = lp.noise.white(fs=10.0, nsecs=123.4, sigma=1.0, units="m", seed=9, name="y")
    objs = [spectral_v1.cpsd_v1(x, y, navs=10), spectral_v1.lcpsd_v1(x, y, Kdes=10, Jdes=40)]
    path = lp.save(lp.Collection([o.with_name(f"o{i}") for i, o in enumerate(objs)]), tmp_path / "v1.nc")
    back = lp.load(path)
    for key in back.names:
        lp.replay(back[key])
    # version 1's cross spectrum is scipy's <conj(X) Y>, the conjugate of version 2
    nfft = round(x.fs / objs[0].f[1])
    ref = signal.csd(x.y, y.y, fs=x.fs, window=get_window("bh92", nfft), nperseg=nfft,
                     noverlap=round(recommended_overlap("bh92") * nfft), detrend="constant")[1]
    np.testing.assert_allclose(objs[0].y, ref, rtol=1e-10, atol=1e-12 * np.abs(ref).max())
    v2 = spectral.cpsd(x, y, nfft=nfft, drop_window_samples=False)
    assert np.array_equal(np.conjugate(v2.y), objs[0].y)


@pytest.mark.parametrize("op", ["psd", "lpsd"])
def test_v1_keeps_its_detrend_range(op):
    x = lp.noise.white(fs=10.0, nsecs=100.0, sigma=1.0, units="m", seed=6, name="x")
    v1 = getattr(spectral_v1, op + "_v1")
    with pytest.raises(lp.ShapeError, match=r"detrend_order: expected an int in -1\.\.3, got 4"):
        v1(x, detrend_order=4)
    assert getattr(spectral, op)(x, detrend_order=4).history.node.version == 2  # v2 takes 0..9
    assert v1(x, detrend_order=-1).dy is None


def test_exported_script_of_an_old_object_calls_v1_and_rebuilds_it(old_spectra):
    stored = old_spectra["lcpsd_small"]
    code = stored.history.to_script(name="result", blob_file=str(SPECTRAL))
    assert "lp.dsp.spectral_v1.lcpsd_v1(" in code
    scope: dict = {}
    exec(compile(code, "<script>", "exec"), scope)
    rebuilt = scope["result"]
    assert rebuilt.history.node.id == stored.history.node.id
    assert compare(stored, rebuilt) is None


def test_v1_nfft_rule_is_the_reported_old_one():
    # issue 12's reported case: N = 1234, navs = 5 at 76.6 % overlap gave 638 with the old rule
    assert spectral.welch_nfft(1234, 5, "hanning", overlap=0.766, v1=True) == 638
    assert spectral.welch_nfft(1234, 5, "hanning", overlap=0.766) == 637
