"""Sweeps of pipelines (issue 14): members saved with history, the table an object that replays."""

from __future__ import annotations

import json

import numpy as np
import pytest

import ltpda_py as lp
from ltpda_py.cli import main
from ltpda_py.exec import Distribution, member_settings, sweep


def test_member_settings_grid_and_seeded_samples():
    assert member_settings(grid={"a": [1, 2], "b": ["x", "y"]}) == [
        {"a": 1, "b": "x"}, {"a": 1, "b": "y"}, {"a": 2, "b": "x"}, {"a": 2, "b": "y"}]
    s1 = member_settings(samples=500, seed=3, vary={"p": "normal:1e-5:2e-6", "e": "uniform:0.03:0.07"})
    assert s1 == member_settings(samples=500, seed=3, vary={"p": "normal:1e-5:2e-6", "e": "uniform:0.03:0.07"})
    p = np.array([m["p"] for m in s1])
    e = np.array([m["e"] for m in s1])
    assert abs(p.mean() - 1e-5) < 4 * 2e-6 / np.sqrt(500) and abs(p.std() / 2e-6 - 1) < 0.15
    assert e.min() >= 0.03 and e.max() < 0.07
    with pytest.raises(ValueError, match="either grid= or samples="):
        member_settings()
    with pytest.raises(ValueError, match="KIND:A:B"):
        Distribution.parse("normal:1")
    with pytest.raises(ValueError, match="width must be > 0"):
        Distribution.parse("normal:1:0")


def test_grid_sweep_saves_members_and_a_replayable_table(tmp_path, tiny_pipeline):
    table = sweep(tiny_pipeline, grid={"sigma": [1.0, 3.0], "opts.offset": [0.0, 0.5]}, base={"scale": 1.0},
                  keys=["rms", "m"], out=tmp_path / "sw")
    assert table.names == ("member", "opts.offset", "sigma", "rms", "m")
    np.testing.assert_array_equal(table["sigma"].value, [1.0, 1.0, 3.0, 3.0])
    # each member's result equals a direct run of the pipeline with the same settings
    for i, (sigma, off) in enumerate([(1.0, 0.0), (1.0, 0.5), (3.0, 0.0), (3.0, 0.5)]):
        member = lp.load(tmp_path / "sw" / f"member_{i:04d}" / "results.nc")
        n = lp.noise.white(fs=10.0, nsecs=200.0, sigma=sigma, seed=1, units="m", name="n")
        expect = float((n * 1.0 + lp.Constant(off, units="m")).rms().value)
        assert float(member["rms"].value) == expect == table["rms"].value[i]
    assert str(table["rms"].units) == "m"
    back = lp.load(tmp_path / "sw" / "sweep.nc")
    again = lp.replay(back)            # re-creates every member from the table's history
    np.testing.assert_array_equal(again["rms"].value, table["rms"].value)
    info = json.loads((tmp_path / "sw" / "sweep.json").read_text())
    assert len(info["members"]) == 4 and info["members"][1]["settings"] == {"sigma": 1.0, "opts.offset": 0.5}


def test_missing_key_is_a_clear_error(tmp_path, tiny_pipeline):
    with pytest.raises(lp.ShapeError, match="no result 'nope'"):
        sweep(tiny_pipeline, grid={"sigma": [1.0]}, keys=["nope"], out=tmp_path / "sw")


@pytest.mark.slow
def test_dask_sweep_is_bit_identical_to_serial(tmp_path, tiny_pipeline, dask_executor):
    kw = {"samples": 4, "seed": 11, "vary": {"sigma": "lognormal:1.0:0.3"}, "keys": ["rms"]}
    serial = sweep(tiny_pipeline, out=tmp_path / "s", **kw)
    parallel = sweep(tiny_pipeline, out=tmp_path / "p", executor=dask_executor, **kw)
    assert serial["rms"].value.tobytes() == parallel["rms"].value.tobytes()
    assert serial.history.node.id == parallel.history.node.id


def test_cli_sweep(tmp_path, tiny_pipeline, capsys):
    rc = main(["sweep", str(tiny_pipeline), "--samples", "3", "--seed", "2", "--vary", "sigma=uniform:1:2",
               "--set", "scale=3.0", "--keys", "rms", "--out", str(tmp_path / "cli")])
    assert rc == 0
    out = capsys.readouterr().out
    assert "3 members" in out and "rms" in out
    assert main(["replay", str(tmp_path / "cli" / "sweep.nc")]) == 0
    assert main(["sweep", str(tiny_pipeline), "--vary", "sigma=bad", "--samples", "2", "--seed", "1",
                 "--out", str(tmp_path / "x")]) == 2


def test_members_go_to_the_repository_and_the_spread_is_plotted(tmp_path, tiny_pipeline):
    pytest.importorskip("sqlalchemy")
    from ltpda_py.repo import Repository

    repo = Repository(tmp_path / "repo")
    sweep(tiny_pipeline, grid={"sigma": [1.0, 2.0, 3.0]}, keys=["rms"], out=tmp_path / "sw", repository=repo,
          name="sig")
    assert (tmp_path / "sw" / "sweep_spread.png").read_bytes()[:4] == b"\x89PNG"
    found = repo.search(experiment="sig", op="noise.white", params={"sigma": 2.0}, name="rms")
    assert len(found) == 1 and json.loads(found[0].description) == {"sigma": 2.0}
    member = lp.load(tmp_path / "sw" / "member_0001" / "results.nc")
    assert repo.get(found[0].id).history.node.id == member["rms"].history.node.id
    assert len(repo.search(experiment="sig", keyword="member_0002")) == len(member.names)
