"""The object repository on SQLite and PostgreSQL (issue 14)."""

from __future__ import annotations

import datetime as dt
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import ltpda_py as lp
from ltpda_py.cli import main
from ltpda_py.repo import Repository, RepositoryError

REPO_ROOT = Path(__file__).resolve().parents[2]


def _objs():
    n1 = lp.noise.white(fs=1.0, nsecs=64, sigma=1.0, seed=1, units="m", name="n1")
    n2 = lp.noise.white(fs=1.0, nsecs=64, sigma=2.0, seed=2, units="m", name="n2")
    p1 = n1.psd(nfft=32).with_name("p1")
    c = lp.Constant(3.0, units="K", name="c")
    return n1, n2, p1, c


def test_submit_get_round_trip_and_idempotence(tmp_path, db_url):
    repo = Repository(tmp_path / "r", url=db_url)
    p1 = _objs()[2]
    e = repo.submit(p1, experiment="EH1", keywords=["psd", "test"], author="me", description="d")
    assert (e.name, e.type, e.units, e.experiment, e.keywords) == ("p1", "FrequencySeries", "m2 / Hz", "EH1",
                                                                 ("psd", "test"))
    assert repo.submit(p1).id == e.id and len(repo) == 1
    back = repo.get(e.id)
    np.testing.assert_array_equal(back.y, p1.y)
    assert back.history.node.id == p1.history.node.id
    assert lp.replay(back).history.node.id == p1.history.node.id
    for key in (e.id, str(e.id), e.content_hash, "p1", p1.history.node.id, p1.history.node.id[:12]):
        assert repo.entry(key).id == e.id


def test_missing_and_ambiguous_keys(tmp_path, db_url):
    repo = Repository(tmp_path / "r", url=db_url)
    with pytest.raises(RepositoryError, match="no stored object"):
        repo.get(99)
    a = lp.Constant(1.0, name="same")
    b = lp.Constant(2.0, name="same")
    repo.submit(a)
    repo.submit(b)
    with pytest.raises(RepositoryError, match="matches 2 entries"):
        repo.get("same")
    with pytest.raises(RepositoryError, match="expected an analysis object"):
        repo.submit(np.ones(3))
    with pytest.raises(RepositoryError, match="keywords"):
        repo.submit(a, keywords=["a,b"])


def test_search_by_type_op_params_metadata_time_and_derivation(tmp_path, db_url):
    repo = Repository(tmp_path / "r", url=db_url)
    n1, n2, p1, c = _objs()
    t_before = dt.datetime.now(dt.UTC) - dt.timedelta(seconds=1)
    for obj, exp in ((n1, "A"), (n2, "B"), (p1, "A"), (c, "B")):
        repo.submit(obj, experiment=exp, keywords=["k" + exp])
    names = lambda es: sorted(e.name for e in es)  # noqa: E731
    assert names(repo.search(type="TimeSeries")) == ["n1", "n2"]
    assert names(repo.search(op="noise.white")) == ["n1", "n2", "p1"]
    assert names(repo.search(op="noise.white", params={"sigma": 2.0})) == ["n2"]
    assert names(repo.search(op="dsp.psd", params={"nfft": 32})) == ["p1"]
    assert names(repo.search(params={"units": "m"})) == ["n1", "n2", "p1"]
    assert names(repo.search(op="noise.white", params={"sigma": 3.0})) == []
    assert names(repo.search(experiment="A")) == ["n1", "p1"]
    assert names(repo.search(keyword="kB")) == ["c", "n2"]
    assert names(repo.search(name="n*")) == ["n1", "n2"]
    assert names(repo.search(since=t_before)) == ["c", "n1", "n2", "p1"]
    assert names(repo.search(until=t_before)) == []
    assert names(repo.search(derived_from=n1)) == ["n1", "p1"]
    assert names(repo.search(derived_from=n1.history.node.id, type="FrequencySeries")) == ["p1"]
    assert [e.name for e in repo.ls(limit=1)] == ["c"]


def test_batched_submit_is_the_same_as_single_submits(tmp_path, db_url):
    repo = Repository(tmp_path / "r", url=db_url)
    n1, n2, p1, c = _objs()
    first = repo.submit(n1, experiment="B")
    entries = repo.submit_many([p1, n1, c, p1, n2], experiment="B", keywords=["batch"], author="me")
    assert entries[1].id == first.id and entries[0].id == entries[3].id  # stored and repeated objects
    assert len(repo) == 4 and len({e.id for e in entries}) == 4
    assert [e.name for e in entries] == ["p1", "n1", "c", "p1", "n2"]
    assert entries[2].keywords == ("batch",) and entries[4].author == "me"
    for obj, e in zip((p1, n1, c, p1, n2), entries):
        assert repo.get(e.id).history.node.id == obj.history.node.id
    # the history index of a batch equals that of single submits (into a SQLite repository)
    single = Repository(tmp_path / "s")
    for obj in (n1, p1, c, n2):
        single.submit(obj)
    for kw in ({"op": "noise.white", "params": {"sigma": 2.0}}, {"op": "dsp.psd"}, {"derived_from": n1},
               {"params": {"units": "m"}}):
        assert sorted(e.name for e in repo.search(**kw)) == sorted(e.name for e in single.search(**kw))
    assert repo.submit_many([]) == []
    with pytest.raises(RepositoryError, match="expected an analysis object"):
        repo.submit_many([c, np.ones(2)])
    assert len(repo) == 4  # a refused batch stores nothing
    repo.close()
    with Repository(tmp_path / "r", url=db_url) as again:
        assert len(again) == 4 and again.get(entries[4].id).name == "n2"


def test_keyword_index_and_repositories_made_before_it(tmp_path, db_url):
    import sqlalchemy as sa

    from ltpda_py.repo import schema

    repo = Repository(tmp_path / "r", url=db_url)
    n1, n2, p1, c = _objs()
    repo.submit(n1, keywords=["a", "b", "a"])
    repo.submit_many([n2, p1], keywords=["b"])
    repo.submit(c)
    names = lambda es: sorted(e.name for e in es)  # noqa: E731
    assert names(repo.search(keyword="a")) == ["n1"] and names(repo.search(keyword="b")) == ["n1", "n2", "p1"]
    assert repo.search(keyword="a,b") == [] and repo.entry("n1").keywords == ("a", "b", "a")
    with repo.engine.begin() as conn:  # a repository written before the keyword index existed
        conn.execute(sa.delete(schema.object_keywords))
    repo.close()
    with Repository(tmp_path / "r", url=db_url) as again:
        assert names(again.search(keyword="b")) == ["n1", "n2", "p1"] and names(again.search(keyword="a")) == ["n1"]


def test_search_by_several_nodes(tmp_path, db_url):
    repo = Repository(tmp_path / "r", url=db_url)
    a = lp.noise.white(fs=1.0, nsecs=64, sigma=1.0, seed=1, units="m", name="a")
    b = lp.noise.white(fs=1.0, nsecs=64, sigma=2.0, seed=2, units="m", name="b")
    objs = {"a16": a.psd(nfft=16), "a32": a.psd(nfft=32), "b16": b.psd(nfft=16)}
    repo.submit_many([o.with_name(k) for k, o in objs.items()])
    found = lambda **kw: sorted(e.name for e in repo.search(**kw))  # noqa: E731
    white, psd = {"op": "noise.white", "params": {"seed": 1}}, {"op": "dsp.psd", "params": {"nfft": 16}}
    assert found(nodes=[white, psd]) == ["a16"]
    assert found(nodes=[white]) == ["a16", "a32"] and found(nodes=[psd]) == ["a16", "b16"]
    assert found(op="dsp.psd", params={"nfft": 16}, nodes=[white]) == ["a16"]
    # params of one criterion must hold on one node: seed and nfft are on different nodes
    assert found(params={"seed": 1, "nfft": 16}) == []
    with pytest.raises(RepositoryError, match="nodes"):
        repo.search(nodes=[{"operation": "dsp.psd"}])


def test_damaged_file_is_detected_on_retrieve(tmp_path, db_url):
    repo = Repository(tmp_path / "r", url=db_url)
    e = repo.submit(_objs()[0])
    path = repo.root / e.path
    raw = bytearray(path.read_bytes())
    raw[len(raw) // 2] ^= 0xFF
    path.write_bytes(bytes(raw))
    with pytest.raises(lp.TamperError, match="damaged"):
        repo.get(e.id)
    path.unlink()
    with pytest.raises(RepositoryError, match="missing"):
        repo.get(e.id)


SUBMITTER = """
import sys, ltpda_py as lp
from ltpda_py.repo import Repository
root, url, worker = sys.argv[1], (sys.argv[2] or None), int(sys.argv[3])
repo = Repository(root, url=url)
objs = []
for i in range(8):  # 4 objects every worker submits, 4 of its own
    seed = i if i < 4 else 1000 * (worker + 1) + i
    objs.append(lp.noise.white(fs=1.0, nsecs=32, sigma=1.0, seed=seed, name=f"s{seed}"))
if worker % 2:  # odd workers in one batch, even ones one by one
    repo.submit_many(objs, experiment="conc")
else:
    for obj in objs:
        repo.submit(obj, experiment="conc")
"""


def test_concurrent_submitters_lose_nothing(tmp_path, db_url, run_python):
    root = tmp_path / "r"
    Repository(root, url=db_url)  # create the schema once
    procs = [subprocess.Popen([sys.executable, "-c", SUBMITTER, str(root), db_url or "", str(w)],
                              cwd=REPO_ROOT, stderr=subprocess.PIPE, text=True) for w in range(4)]
    errs = [p.communicate(timeout=300)[1] for p in procs]
    assert all(p.returncode == 0 for p in procs), errs
    repo = Repository(root, url=db_url)
    entries = repo.search(experiment="conc")
    assert len(entries) == 4 + 4 * 4
    assert len({e.content_hash for e in entries}) == len(entries)
    for e in entries:
        repo.get(e.id)  # every file present and intact
    leftovers = [p for p in (root / "objects").rglob("*.nc") if p.name.startswith(".")]
    assert not leftovers
    assert len(list((root / "objects").rglob("*.nc"))) == len(entries)


def test_cli_submit_get_search_ls(tmp_path, db_url, capsys):
    n1, _, p1, _ = _objs()
    lp.save(lp.Collection([n1, p1]), tmp_path / "res.nc")
    base = ["repo", "--repo", str(tmp_path / "r")] + (["--db", db_url] if db_url else [])
    assert main([*base, "submit", str(tmp_path / "res.nc"), "--experiment", "EH1", "--keywords", "a,b"]) == 0
    capsys.readouterr()
    assert main([*base, "search", "--op", "dsp.psd", "--param", "nfft=32", "--json"]) == 0
    found = json.loads(capsys.readouterr().out)
    assert [f["name"] for f in found] == ["p1"] and found[0]["keywords"] == ["a", "b"]
    assert main([*base, "get", "p1", "-o", str(tmp_path / "p1.nc")]) == 0
    np.testing.assert_array_equal(lp.load(tmp_path / "p1.nc").y, p1.y)
    assert main([*base, "ls"]) == 0
    assert "n1" in capsys.readouterr().out
    assert main([*base, "get", "nothing"]) == 2
