"""Whole pipeline runs in the result cache (issue 14): a second identical run reads the verified
results file of the first; any change of code or settings, and any damage, means a recompute."""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import ltpda_py as lp
from ltpda_py.exec import ResultCache, sweep
from ltpda_py.exec.runkey import canonical_settings, run_key, run_spec
from ltpda_py.pipeline import run_pipeline

REPO = Path(__file__).resolve().parents[2]

# a pipeline that counts its runs in a side file (the oracle for "the pipeline did not run"),
# uses a local helper module, and can draw its seed from OS entropy
COUNTED = """
from pathlib import Path
import ltpda_py as lp
import helper_mod

def run(sigma=1.0, seed=1, nsecs=200.0):
    with open(Path(__file__).with_suffix(".count"), "a") as counter:  # one line per run (appends of
        counter.write("run\\n")                                       # concurrent runs do not mix)
    n = lp.noise.white(fs=10.0, nsecs=nsecs, sigma=sigma * helper_mod.SCALE, seed=seed, units='m', name='n')
    return {'n': n, 'p': n.psd(nfft=100), 'rms': n.rms()}
"""


@pytest.fixture
def counted(tmp_path, monkeypatch):
    d = tmp_path / "pipe"
    d.mkdir()
    (d / "helper_mod.py").write_text("SCALE = 1.0\n")
    (d / "counted.py").write_text(COUNTED)
    monkeypatch.syspath_prepend(str(d))
    sys.modules.pop("helper_mod", None)
    yield d / "counted.py"
    sys.modules.pop("helper_mod", None)


def runs(path: Path) -> int:
    c = path.with_suffix(".count")
    return len(c.read_text().splitlines()) if c.exists() else 0


def same(a, b) -> bool:
    """Names, node ids and every data array byte for byte."""
    if a.names != b.names:
        return False
    for k in a.names:
        x, y = a[k], b[k]
        if x.history.node.id != y.history.node.id or x.history.selector != y.history.selector:
            return False
        ax, ay = x._data_arrays(), y._data_arrays()
        if ax.keys() != ay.keys() or any(ax[n].tobytes() != ay[n].tobytes() for n in ax):
            return False
    return True


def test_second_run_is_read_whole_and_bit_identical_to_an_uncached_run(tmp_path, counted):
    ref = run_pipeline(counted, {"sigma": 2.0}, tmp_path / "ref")["results"]  # no cache at all
    c = ResultCache(tmp_path / "c")
    first = run_pipeline(counted, {"sigma": 2.0}, tmp_path / "a", store=c)
    assert runs(counted) == 2 and c.run_misses == 1 and c.run_hits == 0
    second = run_pipeline(counted, {"sigma": 2.0}, tmp_path / "b", store=c)
    assert runs(counted) == 2  # the pipeline did not run
    assert c.run_hits == 1 and c.hits == 0  # no node was even looked up
    assert same(second["results"], ref) and same(first["results"], ref)
    # the member's saved file is the first run's file, byte for byte, and replays
    assert (tmp_path / "b" / "results.nc").read_bytes() == (tmp_path / "a" / "results.nc").read_bytes()
    from ltpda_py.cli import main

    assert main(["replay", str(tmp_path / "b" / "results.nc")]) == 0


def test_any_change_of_code_or_settings_is_another_run(tmp_path, counted):
    c = ResultCache(tmp_path / "c")
    run_pipeline(counted, {"sigma": 2.0}, tmp_path / "a", store=c)
    for settings in ({"sigma": 3.0}, {"sigma": 2}, {"sigma": 2.0, "seed": 1}, {}):  # 2 and 2.0 differ as keys
        before = runs(counted)
        out = run_pipeline(counted, settings, tmp_path / "x", store=c)
        assert runs(counted) == before + 1, settings
        assert same(out["results"], run_pipeline(counted, settings, tmp_path / "y")["results"])
    # the local module the pipeline imports changes: a new run, with the new result
    before = runs(counted)
    (counted.parent / "helper_mod.py").write_text("SCALE = 1.0  # same value, other code\n")
    run_pipeline(counted, {"sigma": 2.0}, tmp_path / "m", store=c)
    assert runs(counted) == before + 1
    # the pipeline file changes (a comment): a new run
    counted.write_text(COUNTED + "# edited\n")
    run_pipeline(counted, {"sigma": 2.0}, tmp_path / "e", store=c)
    assert runs(counted) == before + 2
    # the same bytes at another path are the same run
    twin = counted.parent / "twin.py"
    twin.write_text(counted.read_text())
    assert run_key(run_spec(twin, {"sigma": 2.0})) == run_key(run_spec(counted, {"sigma": 2.0}))


def test_settings_keys_are_typed_and_a_setting_without_canonical_form_is_not_cached(tmp_path, counted):
    forms = [canonical_settings(v) for v in (1, 1.0, True, (1,), [1], {"a": 1}, None, "1", -0.0, 0.0)]
    assert len({json.dumps(f, sort_keys=True) for f in forms}) == len(forms)
    assert canonical_settings(0.1) != canonical_settings(float(np.nextafter(0.1, 1.0)))  # the last bit counts
    for bad in (np.zeros(3), np.float64(1.0), {1: 2.0}, object()):
        with pytest.raises(TypeError):
            canonical_settings(bad)
    assert run_spec(counted, {"sigma": object()}) is None
    c = ResultCache(tmp_path / "c")
    spec_less = {"sigma": np.float32(2.0)}  # no canonical form: computed every time, never kept
    run_pipeline(counted, spec_less, tmp_path / "a", store=c)
    run_pipeline(counted, spec_less, tmp_path / "b", store=c)
    assert runs(counted) == 2 and not list((tmp_path / "c").glob("index/*/*.json"))


def _entry(c: ResultCache) -> tuple[Path, dict, Path]:
    [ipath] = list(c.root.glob("index/*/*.json"))
    entry = json.loads(ipath.read_text())
    return ipath, entry, c.root / "runs" / entry["sha256"][:2] / f"{entry['sha256']}.nc"


def test_damaged_run_entries_are_dropped_and_recomputed(tmp_path, counted):
    import h5py

    ref = run_pipeline(counted, {"sigma": 2.0}, tmp_path / "ref")["results"]
    c = ResultCache(tmp_path / "c")
    run_pipeline(counted, {"sigma": 2.0}, tmp_path / "a", store=c)

    def again(tag: str) -> dict:
        before = runs(counted)
        out = run_pipeline(counted, {"sigma": 2.0}, tmp_path / tag, store=c)
        assert runs(counted) == before + 1, tag  # recomputed, not read
        assert same(out["results"], ref), tag
        assert ResultCache(c.root).lookup_run(c.run_token(counted, {"sigma": 2.0}), tmp_path / "probe.nc") \
            is not None, tag  # and kept again, valid
        return out

    # 1. one flipped byte in the results file: its SHA-256 no longer matches
    ipath, entry, rpath = _entry(c)
    data = bytearray(rpath.read_bytes())
    data[len(data) // 2] ^= 0x01
    rpath.write_bytes(bytes(data))
    again("flip")
    assert not rpath.exists()
    # 2. a value changed inside the file *and* the index updated to the new SHA-256: the hashes
    #    inside the file catch it
    ipath, entry, rpath = _entry(c)
    with h5py.File(rpath, "r+") as f:
        ys = []
        f.visit(lambda name: ys.append(name) if name.split("/")[-1] == "y" else None)
        f[ys[0]][3] += 1.0
    sha = hashlib.sha256(rpath.read_bytes()).hexdigest()
    moved = c.root / "runs" / sha[:2] / f"{sha}.nc"
    moved.parent.mkdir(exist_ok=True)
    rpath.rename(moved)
    ipath.write_text(json.dumps({**entry, "sha256": sha}))
    again("inside")
    # 3. the index points at a valid results file of another run
    other = ResultCache(tmp_path / "other")
    run_pipeline(counted, {"sigma": 5.0}, tmp_path / "o", store=other)
    _, oentry, opath = _entry(other)
    ipath, entry, rpath = _entry(c)
    target = c.root / "runs" / oentry["sha256"][:2] / opath.name
    target.parent.mkdir(exist_ok=True)
    target.write_bytes(opath.read_bytes())
    ipath.write_text(json.dumps({**entry, "sha256": oentry["sha256"]}))
    again("foreign")
    # 4. an index entry of another specification under this key, and an unreadable one
    ipath, entry, rpath = _entry(c)
    ipath.write_text(json.dumps({**entry, "spec": {**entry["spec"], "library": "0" * 64}}))
    again("spec")
    ipath, entry, rpath = _entry(c)
    ipath.write_text("{not json")
    again("garbage")
    # 5. the results file is gone (evicted): a miss
    ipath, entry, rpath = _entry(c)
    rpath.unlink()
    again("evicted")
    assert not list((tmp_path / "c").rglob(".put.*"))


def test_a_run_that_draws_its_seed_is_not_kept(tmp_path, counted):
    c = ResultCache(tmp_path / "c")
    a = run_pipeline(counted, {"seed": None}, tmp_path / "a", store=c)["results"]
    b = run_pipeline(counted, {"seed": None}, tmp_path / "b", store=c)["results"]
    assert runs(counted) == 2 and not list(c.root.glob("index/*/*.json"))
    assert a["n"].history.node.id != b["n"].history.node.id


def test_runs_are_size_bounded_with_the_node_results(tmp_path, counted):
    c = ResultCache(tmp_path / "c")
    run_pipeline(counted, {"sigma": 2.0}, tmp_path / "a", store=c)
    _, entry, rpath = _entry(c)
    assert c.size() >= entry["bytes"]
    small = ResultCache(tmp_path / "c", max_bytes=entry["bytes"] + 10)
    run_pipeline(counted, {"sigma": 3.0}, tmp_path / "b", store=small)  # evicts the older run
    assert not rpath.exists() and small.size() <= small.max_bytes
    before = runs(counted)
    run_pipeline(counted, {"sigma": 2.0}, tmp_path / "d", store=small)
    assert runs(counted) == before + 1


WRITER = """
import sys
sys.path.insert(0, sys.argv[2])
from ltpda_py.exec import ResultCache
from ltpda_py.pipeline import run_pipeline
c = ResultCache(sys.argv[1])
for rep in range(3):
    for sigma in (1.0, 2.0):
        run_pipeline(sys.argv[2] + '/counted.py', {'sigma': sigma, 'nsecs': 2000.0},
                     sys.argv[3] + f'/{rep}_{sigma}', store=c)
"""


READER = """
import json, sys
sys.path.insert(0, sys.argv[2])
from ltpda_py.exec import ResultCache
c = ResultCache(sys.argv[1])
token = c.run_token(sys.argv[2] + '/counted.py', {'sigma': float(sys.argv[3]), 'nsecs': 2000.0})
if c.lookup_run(token, sys.argv[4]) is None:
    kept = [json.loads(p.read_text())['spec'] for p in c.root.glob('index/*/*.json')]
    ours = json.loads(json.dumps(token[1]))
    sys.exit(f"not found; parts differing from the {len(kept)} kept entries: "
             f"{[sorted(k for k in ours if ours[k] != e.get(k)) for e in kept]}; ours: "
             f"{ {k: ours[k] for k in ('blas', 'library', 'settings')} }; kept: "
             f"{[{k: e.get(k) for k in ('blas', 'library', 'settings')} for e in kept]}")
"""


def _writers(tmp_path: Path, counted: Path, tag: str) -> None:
    procs = [subprocess.Popen([sys.executable, "-c", WRITER, str(tmp_path / "c"), str(counted.parent),
                               str(tmp_path / f"{tag}{i}")], cwd=REPO, stderr=subprocess.PIPE, text=True)
             for i in range(3)]
    errs = [p.communicate(timeout=600)[1] for p in procs]
    assert all(p.returncode == 0 for p in procs), errs


def test_concurrent_runs_share_the_cache_safely_also_over_damaged_entries(tmp_path, counted):
    refs = {sigma: run_pipeline(counted, {"sigma": sigma, "nsecs": 2000.0}, tmp_path / f"ref{sigma}")["results"]
            for sigma in (1.0, 2.0)}

    def all_valid(tag: str) -> None:
        for sigma, ref in refs.items():
            # looked up by a fresh process, as a later run would (not by this test process, whose
            # BLAS and module state earlier tests may have touched); on a miss it says which part
            # of the run's specification differs from the kept entries
            dest = tmp_path / f"got_{tag}_{sigma}.nc"
            p = subprocess.run([sys.executable, "-c", READER, str(tmp_path / "c"), str(counted.parent), str(sigma),
                                str(dest)], cwd=REPO, capture_output=True, text=True, timeout=600)
            assert p.returncode == 0, p.stdout + p.stderr
            assert same(lp.load(dest), ref)
            for i in range(3):
                for rep in range(3):
                    assert same(lp.load(tmp_path / f"{tag}{i}" / f"{rep}_{sigma}" / "results.nc"), ref)
        assert not [p for p in (tmp_path / "c").rglob("*") if p.is_file() and p.name.startswith(".")]

    _writers(tmp_path, counted, "w")  # three processes fill the same entries at once
    all_valid("w")
    for rpath in (tmp_path / "c").glob("runs/*/*.nc"):  # damage every results file, then run again at once
        data = bytearray(rpath.read_bytes())
        data[-100] ^= 0xFF
        rpath.write_bytes(bytes(data))
    _writers(tmp_path, counted, "d")
    all_valid("d")


def test_second_sweep_is_served_whole_from_the_cache(tmp_path, counted):
    kw = {"grid": {"sigma": [1.0, 2.0, 3.0]}, "keys": ["rms"], "plot": False}
    ref = sweep(counted, out=tmp_path / "ref", **kw)  # uncached
    c = ResultCache(tmp_path / "c")
    first = sweep(counted, out=tmp_path / "s1", cache=c, **kw)
    entries = sorted(p.name for p in (tmp_path / "c").rglob("*") if p.is_file())
    assert len(list((tmp_path / "c").glob("runs/*/*.nc"))) == 3  # one results file per member
    n = runs(counted)
    again = sweep(counted, out=tmp_path / "s2", cache=c, **kw)
    assert runs(counted) == n
    stats = [m["cache"] for m in json.loads((tmp_path / "s2" / "sweep.json").read_text())["members"]]
    assert [s["run"] for s in stats] == ["hit"] * 3
    assert sorted(p.name for p in (tmp_path / "c").rglob("*") if p.is_file()) == entries
    for t in (first, again):
        assert t.history.node.id == ref.history.node.id
        assert all(t[k].value.tobytes() == ref[k].value.tobytes() for k in ref.names)
