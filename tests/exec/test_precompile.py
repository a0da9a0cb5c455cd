"""Ahead-of-time compilation of the numba kernels (ltpda_py.exec.precompile, ``ltpda compile``).

Oracles: the specialisations the library's real callers compile (each dispatcher's
``signatures`` after a real call), numba's own compile events and cache-hit counters in a
fresh process, and the result of the same computation compiled lazily in another process.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numba
import numpy as np
import pytest
from numba.core import types

from ltpda_py.core.errors import PipelineError
from ltpda_py.exec import precompile as pc
from ltpda_py.pipeline import declared_kernels

REPO = Path(__file__).resolve().parents[2]


def _callees(group: str) -> set[tuple[str, str]]:
    """(module, name) of the dispatchers that the group's listed kernels call, transitively,
    across modules (names resolved in each kernel's own globals: a helper of
    ``_vf_kernel`` called by ``_split_kernel`` counts)."""
    import importlib

    todo = [getattr(importlib.import_module(k.module), k.function) for k in pc.resolve([group])]
    out: set[tuple[str, str]] = set()
    while todo:
        func = todo.pop().py_func
        for n in func.__code__.co_names:
            obj = func.__globals__.get(n)
            if isinstance(obj, numba.core.registry.CPUDispatcher):
                key = (obj.py_func.__module__, n)
                if key not in out:
                    out.add(key)
                    todo.append(obj)
    return out


_SPECIALISATIONS = """
import json, numba
from ltpda_py.exec import precompile as pc
{call}
out = {{}}
for module in ({modules},):
    out[module.__name__] = sorted(
        [name, pc.format_signature(s)] for name, obj in vars(module).items()
        if isinstance(obj, numba.core.registry.CPUDispatcher) and obj.py_func.__module__ == module.__name__
        for s in obj.signatures)
print(json.dumps(out))
"""


def _compiled_by(run_python, call: str, modules: str) -> dict[str, set[tuple[str, str]]]:
    """The specialisations a fresh process compiles for ``call``, per kernel module.

    A fresh process: in the test process, other tests may have compiled more (for instance the
    array code of the split kernel, which calls ``_events`` and ``_shadowed`` from Python).
    """
    proc = run_python(_SPECIALISATIONS.format(call=call, modules=modules), timeout=600)
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    return {m: {tuple(x) for x in v} for m, v in out.items()}


def _check_group(group: str, module, compiled: set[tuple[str, str]]) -> None:
    """Every listed specialisation was compiled by the real call; every other compiled one is
    a helper that a listed kernel calls (compiled with it, not called from Python)."""
    listed = {(k.function, k.signature) for k in pc.resolve([group]) if k.module == module.__name__}
    assert listed <= compiled, (
        f"GROUPS[{group!r}] in ltpda_py/exec/precompile.py lists {sorted(listed - compiled)}, but the library "
        f"compiled {sorted(compiled)} (pc.format_signature(dispatcher.signatures[0]) writes a signature)")
    helpers = {n for m, n in _callees(group) if m == module.__name__}
    stray = {(f, s) for f, s in compiled - listed if f not in helpers}
    assert not stray, f"kernels called from Python but missing in GROUPS[{group!r}]: {sorted(stray)}"


def test_gains_group_is_what_the_gains_compile(run_python):
    from ltpda_py.lpf import _split_kernel, _vf_kernel
    from ltpda_py.lpf.exchange import _fold_kernel
    from ltpda_py.lpf.viewfactors import _grid_kernel

    compiled = _compiled_by(run_python, (
        "from ltpda_py.lpf import _split_kernel, _vf_kernel\n"
        "from ltpda_py.lpf.exchange import _fold_kernel, radiation_pressure_gains\n"
        "from ltpda_py.lpf.viewfactors import _grid_kernel\n"
        "from ltpda_py.lpf.geometry import Geometry\n"
        "radiation_pressure_gains(Geometry(), extrapolate=False)"),
        "_vf_kernel, _split_kernel, _fold_kernel, _grid_kernel")
    for module in (_vf_kernel, _split_kernel, _fold_kernel, _grid_kernel):
        _check_group("lpf.gains", module, compiled[module.__name__])


def test_lpsd_group_is_what_lpsd_compiles(run_python):
    from ltpda_py.dsp import _lpsd_numba

    compiled = _compiled_by(run_python, (
        "import ltpda_py as lp\n"
        "from ltpda_py.dsp import _lpsd_numba\n"
        "lp.noise.white(fs=10.0, nsecs=500.0, sigma=1.0, units='m', seed=7, name='wn').lpsd()"), "_lpsd_numba")
    _check_group("dsp.lpsd", _lpsd_numba, compiled[_lpsd_numba.__name__])


def test_fusion_group_is_what_a_fused_chain_compiles(run_python):
    from ltpda_py.core import _fuse_kernel

    compiled = _compiled_by(run_python, (
        "import numpy as np, ltpda_py as lp\n"
        "from ltpda_py.core import _fuse_kernel\n"
        "from ltpda_py.core import fusion\n"
        "fusion.MIN_BYTES = 1 << 18\n"
        "ts = lp.TimeSeries(np.linspace(0.0, 1.0, 40000), fs=1.0, name='ts')\n"
        "out = ((ts * 2.0 + 1.0) * ts) - 3.0"), "_fuse_kernel")
    _check_group("core.fusion", _fuse_kernel, compiled[_fuse_kernel.__name__])


@pytest.mark.slow
def test_montecarlo_group_is_what_the_ray_tracer_compiles(run_python):
    from ltpda_py.lpf import _mc_kernel

    compiled = _compiled_by(run_python, (
        "from ltpda_py.lpf import _mc_kernel, montecarlo\n"
        "from ltpda_py.lpf.geometry import Geometry\n"
        "montecarlo.trace_gains(Geometry(), (1.0, 1.0), (0.5, 0.5), 1.0, n_rays=100, facets=[0], engine='numba')"),
        "_mc_kernel")
    _check_group("lpf.montecarlo", _mc_kernel, compiled[_mc_kernel.__name__])


@pytest.mark.parametrize("sig", [
    (types.int64, types.float64, types.boolean),
    (types.float64[:, ::1], types.int8[::1], types.uint64[:, ::1]),
    (types.float64[::1].copy(readonly=True), types.float64[:, :]),
    (types.bool_[::1],),
    (types.UniTuple(types.float64[:, ::1], 7), types.int64[::1]),
    (types.UniTuple(types.int64, 2),),
])
def test_signature_strings_round_trip(sig):
    assert pc.parse_signature(pc.format_signature(sig)) == sig


def test_signature_string_refuses_what_it_cannot_write():
    with pytest.raises(TypeError, match="cannot write"):
        pc.format_signature((types.Tuple((types.int64, types.float64)),))  # not uniform
    with pytest.raises(TypeError, match="cannot write"):
        pc.format_signature((types.UniTuple(types.float64[::1, :], 2),))
    with pytest.raises(TypeError, match="cannot write"):
        pc.format_signature((types.float64[::1, :],))  # Fortran order


def test_unknown_group_is_refused_with_the_known_ones():
    with pytest.raises(ValueError, match="unknown kernel group 'nope'.*lpf.gains"):
        pc.resolve(["nope"])


def test_buckets_balance_and_keep_every_kernel():
    ks = [pc.Kernel("m", f"f{i}", "(int64,)", c) for i, c in enumerate((4.0, 1.0, 1.0, 1.0, 1.0))]
    b = pc._buckets(ks, 2)
    assert sorted(k.function for bucket in b for k in bucket) == sorted(k.function for k in ks)
    assert sorted(sum(k.cost for k in bucket) for bucket in b) == [4.0, 4.0]
    assert len(pc._buckets(ks[:1], 8)) == 1


def test_switched_off_starts_nothing(monkeypatch):
    monkeypatch.setenv("LTPDA_PRECOMPILE", "0")
    job = pc.start(["lpf.gains"])
    assert job.procs == [] and job.kernels == []


@pytest.mark.parametrize(("load", "cpus", "expected"), [(0.3, 2, True), (1.0, 2, True), (1.5, 2, False),
                                                        (17.0, 2, False), (2.5, 4, True), (0.0, 1, False)])
def test_auto_starts_workers_only_with_an_idle_cpu(monkeypatch, load, cpus, expected):
    monkeypatch.delenv("LTPDA_PRECOMPILE", raising=False)
    monkeypatch.setattr(pc.os, "getloadavg", lambda: (load, load, load))
    monkeypatch.setattr(pc, "default_workers", lambda: cpus)
    assert pc.parallel_pays_off() is expected
    monkeypatch.setenv("LTPDA_PRECOMPILE", "1")
    assert pc.parallel_pays_off() is True


def test_bad_switch_is_refused(monkeypatch):
    monkeypatch.setenv("LTPDA_PRECOMPILE", "yes")
    with pytest.raises(ValueError, match="LTPDA_PRECOMPILE must be 0, 1 or auto, got 'yes'"):
        pc.start(["lpf.gains"])


def test_failing_worker_is_reported(monkeypatch, tmp_path):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    job = pc.Precompile([pc.Kernel("ltpda_py.lpf._vf_kernel", "_npmin", "(int64, nosuchtype)")])
    job.procs.append((job.kernels, subprocess.Popen(
        [sys.executable, str(pc._WORKER), json.dumps([["ltpda_py.lpf._vf_kernel", "_npmin", "(int64, nosuchtype)"]])],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)))
    job.wait()
    assert len(job.results) == 1 and "error" in job.results[0] and "nosuchtype" in job.results[0]["error"]
    assert "1 failed" in job.summary()


_PIPELINE = """
import numpy as np
import ltpda_py as lp
from ltpda_py.lpf.exchange import radiation_pressure_gains
from ltpda_py.lpf.geometry import Geometry

KERNELS = ("lpf.gains",)


def run():
    np.save(OUT, radiation_pressure_gains(Geometry(), extrapolate=False))
    return {"c": lp.Constant(1.0, name="c")}
"""

_FRESH = r"""
import json, sys
from numba.core import event
compiled = []
class R(event.Listener):
    def on_start(self, ev): compiled.append(ev.data["dispatcher"].py_func.__name__)
    def on_end(self, ev): pass
event.register("numba:compile", R())
from ltpda_py.cli import main
from ltpda_py.exec.precompile import pending, resolve
from ltpda_py.lpf import _split_kernel, _vf_kernel
from ltpda_py.lpf.exchange import _fold_kernel
from ltpda_py.lpf.viewfactors import _grid_kernel
before = [k.function for k in pending(resolve(["lpf.gains"]))]
rc = main(["-v", "run", sys.argv[1], "--out", sys.argv[2]])
hits = {k: sum(getattr(m, k).stats.cache_hits.values())
        for m, k in ((_vf_kernel, "_classify"), (_split_kernel, "_split_shadow"), (_fold_kernel, "_fold"),
                     (_grid_kernel, "_accumulate"))}
print(json.dumps({"rc": rc, "before": before, "after": [k.function for k in pending(resolve(["lpf.gains"]))],
                  "compiled": compiled, "hits": hits}))
"""


@pytest.mark.slow
def test_ltpda_run_compiles_declared_kernels_in_workers(tmp_path, subprocess_env):
    """Empty cache, ``ltpda run`` of a pipeline declaring ``lpf.gains``: the workers compile,
    the run compiles nothing and loads the four kernels from the cache; the gains are bit
    for bit those of this process (compiled lazily)."""
    from ltpda_py.lpf.exchange import radiation_pressure_gains
    from ltpda_py.lpf.geometry import Geometry

    pipe = tmp_path / "gains_pipeline.py"
    pipe.write_text(f"OUT = {str(tmp_path / 'G.npy')!r}\n" + _PIPELINE)
    env = dict(subprocess_env, NUMBA_CACHE_DIR=str(tmp_path / "numba"), LTPDA_PRECOMPILE="1")
    p = subprocess.run([sys.executable, "-c", _FRESH, str(pipe), str(tmp_path / "out")], env=env,
                       capture_output=True, text=True, cwd=REPO)
    assert p.returncode == 0, p.stderr[-3000:]
    out = json.loads(p.stdout.strip().splitlines()[-1])
    assert out["rc"] == 0
    assert out["before"] == ["_classify", "_split_shadow", "_fold", "_accumulate"] and out["after"] == []
    assert re.search(r"compiled kernels: 4 kernels ready in [1234] worker processes", p.stderr), p.stderr[-2000:]
    assert out["compiled"] == [], "the run compiled a kernel itself"
    assert out["hits"] == {"_classify": 1, "_split_shadow": 1, "_fold": 1, "_accumulate": 1}
    G = radiation_pressure_gains(Geometry(), extrapolate=False)
    assert np.load(tmp_path / "G.npy").tobytes() == np.ascontiguousarray(G).tobytes()


def test_pipeline_declares_its_kernels_statically(tmp_path):
    assert declared_kernels(REPO / "pipelines" / "eh1_heater_experiment.py") == ("lpf.gains",)
    pc.resolve(declared_kernels(REPO / "pipelines" / "eh1_heater_experiment.py"))
    plain = tmp_path / "p.py"
    plain.write_text("def run():\n    return {}\n")
    assert declared_kernels(plain) == ()
    bad = tmp_path / "bad.py"
    bad.write_text("KERNELS = make()\ndef run():\n    return {}\n")
    with pytest.raises(PipelineError, match="KERNELS must be a literal tuple"):
        declared_kernels(bad)
    broken = tmp_path / "broken.py"
    broken.write_text("def run(:\n")
    assert declared_kernels(broken) == ()  # load_pipeline reports the syntax error


def test_cli_compile_lists_and_reports(capsys):
    from ltpda_py.cli import main
    from ltpda_py.lpf.exchange import radiation_pressure_gains
    from ltpda_py.lpf.geometry import Geometry

    assert main(["compile", "--list"]) == 0
    listed = capsys.readouterr().out
    assert "lpf.gains: ltpda_py.lpf._vf_kernel:_classify" in listed and "dsp.lpsd:" in listed
    radiation_pressure_gains(Geometry(), extrapolate=False)  # compiled (or loaded) in this process
    assert main(["compile", "lpf.gains"]) == 0
    assert "already compiled" in capsys.readouterr().out
    assert main(["compile", "nope"]) == 2
    assert "unknown kernel group" in capsys.readouterr().err


def test_stuck_worker_is_killed_and_reported(monkeypatch, tmp_path):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(pc, "_TIMEOUT", 0.01)
    k = pc.resolve(["lpf.gains"])[0]
    job = pc._launch([k], 1)
    job.wait()
    assert job.procs[0][1].returncode != 0
    assert job.results == [{"kernel": k.name, "error": "worker timed out after 0 s"}]
