"""Crafted histories whose hashes are all valid (issue 9, item 7 and replay safety).

A file can be edited and its hashes recomputed (tests/io/forge.py does it), so load accepts
it. What must hold then: an exported script never runs text taken from the file, and replay
refuses to run an operation whose recorded parameters ask for a huge output or do not match
the operation.

Oracles: a marker file that injected code would create, checked after the exported script
ran in a fresh interpreter; the registry's signatures; sizes computed by hand (fs * nsecs).
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

import h5py
import numpy as np
import pytest
from forge import reseal

import ltpda_py as lp
from ltpda_py.io.script import history_script


def _row(f, op):
    ops = [v.decode() if isinstance(v, bytes) else v for v in f["history/op"][()]]
    return ops.index(op)


def _edit_params(path, op, edit):
    with h5py.File(path, "r+") as f:
        i = _row(f, op)
        raw = f["history/params"][i]
        params = json.loads(raw.decode() if isinstance(raw, bytes) else raw)
        edit(params)
        f["history/params"][i] = json.dumps(params, sort_keys=True, separators=(",", ":"))
    reseal(path)


@pytest.fixture
def saved(tmp_path):
    ts = lp.TimeSeries(np.arange(4.0), fs=2.0, t0=0.5, units="K", name="T")
    path = tmp_path / "t.nc"
    lp.save((ts * 3.0).with_name("T3"), path)
    return path


def _payload(marker):
    return f"__import__('pathlib').Path({str(marker)!r}).write_text('pwned')"


@pytest.mark.parametrize("where", ["float", "fraction", "fraction_den", "plain_string", "unit", "dict_key",
                                   "input_index", "blob"])
def test_exported_script_never_runs_code_from_the_file(saved, tmp_path, where, subprocess_env):
    marker = tmp_path / "PWNED"
    code = _payload(marker)
    crafted = tmp_path / f"crafted_{where}.nc"
    shutil.copy(saved, crafted)
    edits = {
        "float": lambda p: p.__setitem__("t0", {"$float": f"nan') or {code} or float('nan"}),
        "fraction": lambda p: p.__setitem__("t0", {"$fraction": [code, 1]}),
        "fraction_den": lambda p: p.__setitem__("t0", {"$fraction": [1, code]}),
        "plain_string": lambda p: p.__setitem__("units", f"K'); {code}; ('"),
        "unit": lambda p: p.__setitem__("units", {"$unit": f"K'); {code}; ('"}),
        "dict_key": lambda p: p.__setitem__("description", {f"'): {code}, ('": 1}),
        "input_index": lambda p: None,
        "blob": lambda p: p.__setitem__("y", {"$blob": f"x'); {code}; ('"}),
    }
    _edit_params(crafted, "TimeSeries", edits[where])
    if where == "input_index":
        _edit_params(crafted, "core.with_name", lambda p: p.__setitem__("obj", {"$in": code}))
    try:
        obj = lp.load(crafted)
    except (lp.TamperError, lp.FileFormatError):
        assert not marker.exists()
        return  # refused at load (e.g. a blob reference that does not exist)
    try:
        script = history_script(obj.history, blob_file=str(crafted))
    except lp.LtpdaError:
        assert not marker.exists()
        return  # refused: an invalid value cannot be written as code
    assert where in ("plain_string", "unit", "dict_key")  # only strings get this far: written as repr
    subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=subprocess_env,
                   timeout=60, cwd=tmp_path)
    assert not marker.exists(), "the exported script ran code taken from the file"


def test_cli_script_on_crafted_file_is_one_line_error(saved, tmp_path, capsys):
    from ltpda_py.cli import main

    marker = tmp_path / "PWNED"
    crafted = tmp_path / "c.nc"
    shutil.copy(saved, crafted)
    _edit_params(crafted, "TimeSeries", lambda p: p.__setitem__("t0", {"$fraction": [_payload(marker), 1]}))
    assert main(["script", str(crafted), "-o", str(tmp_path / "s.py")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "$fraction" in err
    assert not (tmp_path / "s.py").exists() and not marker.exists()


def test_valid_tagged_values_still_export_exactly(tmp_path, run_python):
    from fractions import Fraction

    ts = lp.TimeSeries([1.0, np.nan], fs=1.0, name="x")
    c = lp.Constant(Fraction(1, 3) * 0 + 2.0, units="m", name="c")
    out = (ts * c).with_name("out")
    back = lp.load(lp.save(out, tmp_path / "o.nc"))
    script = history_script(back.history, blob_file=str(tmp_path / "o.nc"))
    code = script + "\nprint(result.y.tobytes().hex(), result.history.id)\n"
    hexes, hid = run_python(code, cwd=tmp_path).stdout.split()
    assert hexes == out.y.tobytes().hex() and hid == out.history.id


# ------------------------------------------------------------------ replay size limit


def _white(tmp_path, nsecs=10.0):
    wn = lp.noise.white(fs=10.0, nsecs=nsecs, sigma=1.0, units="m", seed=3, name="wn")
    path = tmp_path / "wn.nc"
    lp.save(wn, path)
    return wn, path


def test_replay_refuses_a_crafted_huge_generator(tmp_path):
    _, path = _white(tmp_path)
    _edit_params(path, "noise.white", lambda p: p.__setitem__("nsecs", 1e13))
    obj = lp.load(path)  # all hashes valid
    assert obj.history.node.params["nsecs"] == 1e13
    with pytest.raises(lp.ReplayError, match=r"1e\+14 elements, above the replay limit"):
        lp.replay(obj)


def test_replay_limit_is_configurable(tmp_path, monkeypatch):
    wn, path = _white(tmp_path)
    obj = lp.load(path)
    assert lp.replay(obj).y.tobytes() == wn.y.tobytes()  # 100 samples: fine by default
    with pytest.raises(lp.ReplayError, match="limit of 50"):
        lp.replay(obj, max_elements=50)
    assert lp.replay(obj, max_elements=100).y.tobytes() == wn.y.tobytes()
    rp = sys.modules["ltpda_py.core.replay"]
    monkeypatch.setattr(rp, "MAX_ELEMENTS", 99)
    with pytest.raises(lp.ReplayError, match="limit"):
        lp.replay(obj)


def test_replay_limit_from_environment(tmp_path, run_python):
    _, path = _white(tmp_path)
    code = (f"import ltpda_py as lp\nobj = lp.load({str(path)!r})\n"
            "try:\n    lp.replay(obj)\nexcept lp.ReplayError as e:\n    print('REFUSED', 'limit' in str(e))\n")
    import os

    env_code = "import os; os.environ['LTPDA_REPLAY_MAX_ELEMENTS'] = '10'\n" + code
    assert "REFUSED True" in run_python(env_code).stdout
    assert "REFUSED" not in run_python(code).stdout
    assert "LTPDA_REPLAY_MAX_ELEMENTS" not in os.environ


def test_cli_replay_of_crafted_huge_file_fails_cleanly(tmp_path, capsys):
    from ltpda_py.cli import main

    _, path = _white(tmp_path)
    _edit_params(path, "noise.white", lambda p: p.__setitem__("nsecs", 1e13))
    assert main(["replay", str(path)]) == 1
    assert "replay limit" in capsys.readouterr().out


def test_registered_size_estimator_is_used():
    from ltpda_py.core.registry import lookup, operation
    from ltpda_py.core.replay import estimate_elements

    @operation("test.io9_sized", 1, size=lambda a: a["n"] * 3)
    def sized(n: int = 2, name: str = "sz") -> lp.Constant:
        return lp.core.constant.Constant._make(value=np.zeros(int(n) * 3), dy=None, units=lp.core.units.DIMENSIONLESS,
                                               name=name, description="")

    spec = lookup("test.io9_sized", 1)
    assert estimate_elements(spec, {"n": 5, "name": "x"}) == 15
    obj = sized(n=4)
    with pytest.raises(lp.ReplayError, match="about 12 elements"):
        lp.replay(obj, max_elements=11)
    assert lp.replay(obj, max_elements=12).value.shape == (12,)


def test_generic_rule_covers_generators():
    from ltpda_py.core.registry import lookup
    from ltpda_py.core.replay import estimate_elements

    args = {"fs": 10.0, "nsecs": 20.0}
    for op in ("noise.white", "noise.colored", "waveform.sine", "waveform.zeros"):
        assert estimate_elements(lookup(op, 1), args) == 200.0
    assert estimate_elements(lookup("lpf.heater_inputs", 1), {"fs": 2.0, "total": 500.0}) == 1000.0
    assert estimate_elements(lookup("TimeSeries", 1), {"fs": 2.0}) is None


def test_replay_refuses_parameters_the_operation_does_not_take(tmp_path):
    _, path = _white(tmp_path)
    _edit_params(path, "noise.white", lambda p: p.__setitem__("evil", 1))
    obj = lp.load(path)
    with pytest.raises(lp.ReplayError, match="not those of the operation"):
        lp.replay(obj)
    with pytest.raises(lp.TamperError, match="not those of the operation"):
        history_script(obj.history)
