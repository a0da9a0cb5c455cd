"""The ``ltpda`` command: run / replay / script / history / info on the demo pipeline.

Oracles: the heater energies worked out by hand from the pipeline's documented settings,
numpy sums of the loaded series, files edited with h5py, and a subprocess for exit codes.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import h5py
import networkx as nx
import numpy as np
import pytest

import ltpda_py as lp
from ltpda_py.cli import main

DEMO = "pipelines/demo_heater_signals.py"
sys.path.insert(0, str(Path(__file__).parent / "io"))
from forge import reseal  # noqa: E402  (tests/io/forge.py: re-seals the hashes of an edited file)


@pytest.fixture(scope="module")
def demo_run(tmp_path_factory, repo_root):
    out = tmp_path_factory.mktemp("demo")
    code = main(["run", str(repo_root / DEMO), "--out", str(out)])
    assert code == 0
    return out


def test_run_writes_results_figures_summary(demo_run):
    assert (demo_run / "results.nc").is_file()
    assert (demo_run / "heater_signals.png").read_bytes()[:4] == b"\x89PNG"
    summary = json.loads((demo_run / "summary.json").read_text())
    # 0.01 W, square of period 2000 s, duty 0.5, for 4000 s: two 1000-s on-phases = 20 J each
    assert summary["H1"] == pytest.approx(20.0, rel=1e-12)
    assert summary["H2"] == pytest.approx(20.0, rel=1e-12)


def test_run_results_content(demo_run):
    res = lp.load(demo_run / "results.nc")
    assert isinstance(res, lp.Collection)
    assert set(res.names) == {"H1", "H2", "noise", "P_total"}
    h1, h2, n, p = (res[k] for k in ("H1", "H2", "noise", "P_total"))
    np.testing.assert_array_equal(p.y, h1.y + h2.y + n.y)
    assert str(p.units) == "W" and p.fs == 1.0 and len(p) == 20000
    t = np.arange(20000.0)
    np.testing.assert_array_equal(h1.y, np.where((t < 4000) & ((t % 2000) < 1000), 0.01, 0.0))
    np.testing.assert_array_equal(
        h2.y, np.where((t >= 1000) & (t < 4000) & (((t - 1000) % 2000) < 1000), 0.01, 0.0)
    )
    assert n.history.node.params["seed"] == 1


def test_replay_ok(demo_run, capsys):
    assert main(["replay", str(demo_run / "results.nc")]) == 0
    out = capsys.readouterr().out
    assert "4 of 4 objects replayed" in out
    assert out.count("bit-identical") == 4
    assert main(["replay", str(demo_run / "results.nc"), "--rtol", "1e-12"]) == 0


def test_replay_tampered_file_fails(demo_run, tmp_path, capsys):
    bad = tmp_path / "bad.nc"
    shutil.copy(demo_run / "results.nc", bad)
    with h5py.File(bad, "r+") as f:
        f["data/H1/y"][100] = 0.5
    assert main(["replay", str(bad)]) != 0
    err = capsys.readouterr().err
    assert "H1" in err


def test_replay_detects_consistent_data_edit(demo_run, tmp_path, capsys):
    """Data and hash edited together on a derived object: only replay can see it."""
    from ltpda_py.core.canonical import blob_id

    bad = tmp_path / "bad2.nc"
    shutil.copy(demo_run / "results.nc", bad)
    with h5py.File(bad, "r+") as f:
        y = f["data/P_total/y"][()]
        y[7] += 1e-9
        f["data/P_total/y"][...] = y
    reseal(bad)  # data hash, object hash and the collection's member hash made consistent
    with h5py.File(bad, "r") as f:
        assert json.loads(f["data/P_total"].attrs["data_hashes"]) == {"y": blob_id(y)}
    code = main(["replay", str(bad)])
    out = capsys.readouterr().out
    assert code == 1
    assert "P_total" in out and "DIFFERS" in out and "3 of 4" in out


def test_replay_exit_code_in_subprocess(demo_run, tmp_path, subprocess_env):
    """The process exit status (what CI sees) is non-zero for a broken file."""
    bad = tmp_path / "bad.nc"
    bad.write_bytes((demo_run / "results.nc").read_bytes()[:5000])
    fail = subprocess.run(
        [sys.executable, "-m", "ltpda_py.cli", "replay", str(bad)],
        capture_output=True,
        text=True,
        env=subprocess_env,
        timeout=120,
    )
    assert fail.returncode != 0 and "error" in fail.stderr.lower()


def test_script_command(demo_run, tmp_path, capsys):
    target = tmp_path / "p.py"
    assert (
        main(
            ["script", str(demo_run / "results.nc"), "--object", "P_total", "--output", str(target)]
        )
        == 0
    )
    ns: dict = {}
    exec(compile(target.read_text(), str(target), "exec"), ns)
    stored = lp.load(demo_run / "results.nc")["P_total"]
    assert ns["P_total"].history.id == stored.history.id
    assert ns["P_total"].y.tobytes() == stored.y.tobytes()
    assert main(["script", str(demo_run / "results.nc"), "--object", "H2"]) == 0
    assert "waveform.square(" in capsys.readouterr().out
    assert main(["script", str(demo_run / "results.nc"), "--object", "nope"]) == 2  # a usage error


@pytest.mark.parametrize("fmt", ["dot", "graphml", "prov"])
def test_history_command_stdout(demo_run, fmt, capfd):
    assert (
        main(["history", str(demo_run / "results.nc"), "--object", "P_total", "--format", fmt]) == 0
    )
    out = capfd.readouterr().out
    stored = lp.load(demo_run / "results.nc")["P_total"]
    n_nodes = len(stored.history)
    if fmt == "dot":
        assert out.startswith("digraph") and out.count(" -> ") == 5
    elif fmt == "graphml":
        import io

        g = nx.read_graphml(io.BytesIO(out.encode()))
        assert g.number_of_nodes() == n_nodes
    else:
        doc = json.loads(out)
        assert len(doc["activity"]) == n_nodes


def test_history_command_files(demo_run, tmp_path):
    for fmt, name in (
        ("png", "h.png"),
        ("graphml", "h.graphml"),
        ("dot", "h.dot"),
        ("prov", "h.json"),
    ):
        target = tmp_path / name
        assert (
            main(
                [
                    "history",
                    str(demo_run / "results.nc"),
                    "--object",
                    "P_total",
                    "--format",
                    fmt,
                    "--output",
                    str(target),
                ]
            )
            == 0
        )
        assert target.stat().st_size > 0
    assert (tmp_path / "h.png").read_bytes()[:4] == b"\x89PNG"
    assert main(["history", str(demo_run / "results.nc"), "--format", "png"]) == 2  # no --output


def test_info_command(demo_run, capsys):
    assert main(["info", str(demo_run / "results.nc")]) == 0
    out = capsys.readouterr().out
    res = lp.load(demo_run / "results.nc")
    n_nodes = len({n.id for m in res for n in m.history.nodes()})
    assert f"4 objects, {n_nodes} history nodes" in out
    for key in ("H1", "H2", "noise", "P_total"):
        assert key in out


def test_set_changes_the_result(demo_run, tmp_path, repo_root, capsys):
    out = tmp_path / "amp"
    assert (
        main(
            [
                "run",
                str(repo_root / DEMO),
                "--set",
                "amplitude=0.02",
                "--set",
                "seed=5",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    summary = json.loads((out / "summary.json").read_text())
    assert summary["H1"] == pytest.approx(40.0, rel=1e-12)
    a, b = lp.load(demo_run / "results.nc"), lp.load(out / "results.nc")
    assert b["H1"].y.max() == 0.02 and a["H1"].y.max() == 0.01
    assert b["H1"].history.node.params["amplitude"] == 0.02
    assert b["noise"].history.node.params["seed"] == 5
    assert a["P_total"].history.id != b["P_total"].history.id
    assert main(["replay", str(out / "results.nc")]) == 0


def test_bad_set_and_missing_file(repo_root, tmp_path, capsys):
    assert (
        main(["run", str(repo_root / DEMO), "--set", "amplitud=0.02", "--out", str(tmp_path)]) == 2
    )
    assert "amplitud" in capsys.readouterr().err
    assert main(["replay", str(tmp_path / "missing.nc")]) != 0
    assert main(["info", str(tmp_path / "missing.nc")]) != 0


# ------------------------------------------------------------------ failures are one line (issue 9)

_BROKEN = {
    "raises": "def run(x=1):\n    raise RuntimeError('sensor 3 missing\\nsecond line')\n",
    "syntax": "def run(:\n    pass\n",
    "no_run": "VALUE = 1\n",
    "non_objects": "def run():\n    return {'a': 1.0}\n",
    "not_mapping": "def run():\n    return [1, 2]\n",
    "import_error": "import no_such_module_io9\ndef run():\n    return {}\n",
    "library_error": ("import ltpda_py as lp\ndef run():\n"
                      "    return {'a': lp.TimeSeries([1.0], units='K') + lp.TimeSeries([1.0], units='s')}\n"),
}
_EXPECT = {"raises": "sensor 3 missing second line", "syntax": "syntax error at line 1", "no_run": "no run(",
           "non_objects": "returned float for 'a'", "not_mapping": "got list", "import_error": "no_such_module_io9",
           "library_error": "UnitError"}


@pytest.mark.parametrize("kind", sorted(_BROKEN))
def test_run_on_a_broken_pipeline_is_one_line_and_nonzero(kind, tmp_path, capsys):
    pipe = tmp_path / f"broken_{kind}.py"
    pipe.write_text(_BROKEN[kind])
    code = main(["run", str(pipe), "--out", str(tmp_path / "out")])
    captured = capsys.readouterr()
    assert code == 2
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("ltpda run: error:") and _EXPECT[kind] in lines[0]
    assert "Traceback" not in captured.err


def test_debug_shows_the_traceback(tmp_path, capsys):
    pipe = tmp_path / "broken.py"
    pipe.write_text(_BROKEN["raises"])
    assert main(["run", str(pipe), "--out", str(tmp_path / "o"), "--debug"]) == 2
    err = capsys.readouterr().err
    assert "Traceback" in err and "RuntimeError: sensor 3 missing" in err
    assert err.strip().splitlines()[-1].startswith("ltpda run: error:")


def test_broken_pipeline_in_subprocess_exit_status(tmp_path, subprocess_env):
    pipe = tmp_path / "broken.py"
    pipe.write_text(_BROKEN["syntax"])
    proc = subprocess.run([sys.executable, "-m", "ltpda_py.cli", "run", str(pipe), "--out", str(tmp_path)],
                          capture_output=True, text=True, env=subprocess_env, timeout=120)
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("value", ["[1,2", "(1,", "{'a': 1", "1 2", "'unterminated", "1e", "a b"])
def test_malformed_set_values_are_errors_not_strings(value, repo_root, tmp_path, capsys):
    from ltpda_py.pipeline import parse_settings

    with pytest.raises(ValueError, match="not a Python literal"):
        parse_settings([f"amp={value}"])
    code = main(["run", str(repo_root / DEMO), "--set", f"amplitude={value}", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and "amplitude" in err


def test_set_values_that_parse(tmp_path):
    from ltpda_py.pipeline import parse_settings

    assert parse_settings(["a=[1, 2]", "b=0.02", "c=EH1", "d='x y'", "e=out/run-1", "f=True", "g=None"]) == {
        "a": [1, 2], "b": 0.02, "c": "EH1", "d": "x y", "e": "out/run-1", "f": True, "g": None}


def test_info_on_corrupt_file_is_one_line(demo_run, tmp_path, capsys):
    bad = tmp_path / "trunc.nc"
    data = (demo_run / "results.nc").read_bytes()
    bad.write_bytes(data[: len(data) // 3])
    assert main(["info", str(bad)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "ltpda info: error:" in err


def test_prov_from_cli_is_readable_by_prov(demo_run, tmp_path):
    prov_model = pytest.importorskip("prov.model")
    out = tmp_path / "p.json"
    assert main(["history", str(demo_run / "results.nc"), "--object", "P_total", "--format", "prov",
                 "-o", str(out)]) == 0
    doc = prov_model.ProvDocument.deserialize(content=out.read_text(), format="json")
    names = {str(v) for r in doc.get_records() for k, v in r.attributes if str(k) == "ltpda:name"}
    assert "P_total" in names
