"""The four real LTPDA 2.5.6 files: values, units, names, time axes and history, checked against
the raw arrays read with mat-io directly (independently of the mapping code)."""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import astropy.units as u
import numpy as np
import pytest

matio = pytest.importorskip("matio")

import ltpda_py as lp  # noqa: E402
from ltpda_py.core.errors import FileFormatError, ReplayError  # noqa: E402

DATA = Path(__file__).resolve().parents[1] / "data" / "ltpda"


def raw(name: str):
    """Raw properties of the object in the file (mat-io only)."""
    return matio.load_from_mat(str(DATA / f"{name}.mat"))["objs"].properties


def raw_y(name: str) -> np.ndarray:
    return np.asarray(raw(name)["data"].properties["y"], dtype=np.float64).ravel()


@pytest.mark.parametrize("name, units, obj_name", [
    ("in", u.dimensionless_unscaled, "zeropad(zeropad(sine wave))"),
    ("noise", u.dimensionless_unscaled, "noise"),
    ("out", u.m, "HARMONIC_OSC_1D.position"),
])
def test_series_values_units_names_time(name, units, obj_name):
    ts = lp.read_ltpda(DATA / f"{name}.mat")
    r = raw(name)
    d = r["data"].properties
    assert isinstance(ts, lp.TimeSeries)
    assert len(ts) == 16000 and ts.fs == 10.0
    assert ts.y.tobytes() == raw_y(name).tobytes()  # bit-identical
    assert ts.units == units
    assert ts.name == obj_name == str(r["name"][0])
    # t0 as stored: epoch = LTPDA t0 (ms), first sample at toffset (ms) from it
    ms = d["t0"].properties["utc_epoch_milli"][0, 0]
    assert ts.epoch == str(np.datetime64(int(ms), "ms")) + "Z"
    assert ts.t0 == d["toffset"][0, 0] / 1000.0
    assert ts.dy is None


def test_in_history_is_ltpdas_chain_with_plists_and_creator():
    ts = lp.read_ltpda(DATA / "in.mat")
    node = ts.history.node
    assert node.op == "ltpda.read_mat"
    assert node.params["sha256"] == hashlib.sha256((DATA / "in.mat").read_bytes()).hexdigest()
    assert node.params["path"] == str((DATA / "in.mat").resolve())
    (info,) = node.provenance["ltpda_objects"]
    assert info["class"] == "ao" and info["uuid"] == str(raw("in")["UUID"][0])
    steps = info["history"]["steps"]
    assert [s["method"] for s in steps] == ["ao", "zeropad", "zeropad", "setT0"]
    # independent walk of the raw tree: UUIDs from the root down
    h, uuids = raw("in")["hist"], []
    while not isinstance(h, np.ndarray):
        uuids.append(str(h.properties["UUID"][0]))
        h = h.properties["inhists"]
    assert [s["uuid"] for s in reversed(steps)] == uuids
    assert steps[1]["plist"] == {"FACTOR": 2.0, "N": 10000.0, "POSITION": "pre"}
    assert steps[2]["plist"]["N"] == 3000.0 and steps[2]["invars"] == ["zeropad(sine wave)"]
    assert steps[3]["plist"]["T0"]["$time"]["utc_epoch_milli"] == 1326819851529.0
    assert steps[0]["plist"]["WAVEFORM"] == "sine wave" and steps[0]["plist"]["F"] == 0.2
    assert steps[3]["inputs"] == [steps[2]["uuid"]]
    cr = steps[0]["creator"]
    assert cr["creator"] == "karnesis" and cr["ltpda_version"] == "2.5.6.dev (R2012a)"
    assert cr["matlab_version"] == "7.14 (R2012a)" and cr["hostname"] == "Nikos-Karnesiss-MacBook-Pro.local"
    assert steps[0]["version"] == "547690995e9441329e46adb9e0f18c968398732f"
    assert steps[0]["proctime_utc"].startswith("2013-04-02")
    assert info["procinfo"] == {"START TIMES": {"$time": {"utc_epoch_milli": 0.0, "utc": "1970-01-01T00:00:00.000Z"}}}


def test_replay_after_import_and_after_operations(tmp_path):
    ts = lp.read_ltpda(DATA / "noise.mat")
    p = (ts * 2.0).psd()
    again = lp.replay(p)
    assert again.y.tobytes() == p.y.tobytes()
    lp.save(p, tmp_path / "p.nc")
    back = lp.load(tmp_path / "p.nc")
    lp.replay(back)
    # the LTPDA history survives the netCDF round trip as provenance
    imports = [n for n in back.history.nodes() if n.op == "ltpda.read_mat"]
    assert imports[0].provenance["ltpda_objects"][0]["history"]["steps"][-1]["method"] == "setT0"
    code = back.history.to_script()
    ns: dict = {}
    exec(compile(code, "rebuild.py", "exec"), ns)
    assert ns["result"].y.tobytes() == p.y.tobytes()


def test_replay_refuses_a_changed_file(tmp_path):
    copy = tmp_path / "noise.mat"
    shutil.copy(DATA / "noise.mat", copy)
    ts = lp.read_ltpda(copy)
    shutil.copy(DATA / "in.mat", copy)  # another (valid) LTPDA file in its place
    with pytest.raises(ReplayError, match="changed since it was imported"):
        lp.replay(ts)
    copy.unlink()
    with pytest.raises(ReplayError, match="no such file"):
        lp.replay(ts)
    with pytest.raises(FileFormatError, match="changed since it was imported"):
        lp.read_ltpda(DATA / "in.mat", sha256=ts.history.node.params["sha256"])


def test_graph_and_prov_show_ltpda_steps_beside_ours():
    ts = lp.read_ltpda(DATA / "in.mat")
    d = ts.detrend(0)
    g = lp.matfile.ltpda_graph(d.history)
    ltpda_nodes = [n for n, a in g.nodes(data=True) if a.get("ltpda")]
    assert len(ltpda_nodes) == 4
    imp = ts.history.node.id
    root = ts.history.node.provenance["ltpda_objects"][0]["history"]["root"]
    assert g.has_edge(f"ltpda:{root}", imp) and g.has_edge(imp, d.history.node.id)
    import networkx as nx

    assert nx.is_directed_acyclic_graph(g)
    assert [g.nodes[n]["op"] for n in nx.topological_sort(g)][:4] == ["ao/ao", "ao/zeropad", "ao/zeropad", "ao/setT0"]
    prov = lp.matfile.ltpda_prov(d.history)
    acts = [a for a in prov["activity"] if a.startswith("ltpda:ltpda-step-")]
    assert len(acts) == 4
    assert any(v["prov:informed"] == f"ltpda:node-{imp}" for v in prov["wasInformedBy"].values())
    assert "ltpda:agent-karnesis@Nikos-Karnesiss-MacBook-Pro.local" in prov["agent"]
    json.dumps(prov)
    dot = lp.matfile.ltpda_dot(d.history)
    assert dot.count("style=dashed") == 4
