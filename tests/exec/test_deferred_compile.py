"""Deferred compilation (ltpda_py.exec.deferred, ``LTPDA_DEFER_COMPILE``).

Oracles: the saved results of the same pipeline run with the compiled kernels (compiled in
the process, or loaded from numba's cache) against the run that took the array-code
fallbacks; numba's own dispatcher state in the child (``signatures``: the kernel was called;
``stats.cache_hits`` / ``cache_misses``: loaded from the disk cache or compiled); numba's
cache files on disk; and the lock / ``.err`` / ``.log`` files beside them.  Every run that
could start a background compilation is a child process with its own empty
``NUMBA_CACHE_DIR`` and waits for that compilation before the test ends.
"""

from __future__ import annotations

import hashlib
import inspect
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ltpda_py.core import kernel_gate
from ltpda_py.exec import deferred as d

REPO = Path(__file__).resolve().parents[2]
SPLIT = "ltpda_py.lpf._split_kernel:_split_shadow"
FOLD = "ltpda_py.lpf.exchange._fold_kernel:_fold"
CLASSIFY = "ltpda_py.lpf._vf_kernel:_classify"
GRID = "ltpda_py.lpf.viewfactors._grid_kernel:_accumulate"
DEFERRED = {SPLIT, FOLD, CLASSIFY, GRID}  # the kernels of the main job (compiled together)
MAIN = ("_split_shadow", "_fold", "_classify", "_accumulate")  # their function names
FUSED = "ltpda_py.core._fuse_kernel:_fused"  # deferrable, compiled only when asked for
# a short, coarse main job (the README pipeline): seconds, not minutes
SMALL = ["--set", "mesh=0.046", "--set", "total=4000.0", "--set", "duration=1000.0", "--set", "period=500.0"]

_RUN = r"""
import json, sys
from ltpda_py.cli import main
rc = main(sys.argv[1:])
from ltpda_py.lpf import _split_kernel, _vf_kernel
from ltpda_py.lpf.exchange import _fold_kernel
from ltpda_py.lpf.viewfactors import _grid_kernel
from ltpda_py.exec import deferred
out = {"rc": rc, "handed": sorted(deferred._handed)}
for disp in (_split_kernel._split_shadow, _fold_kernel._fold, _vf_kernel._classify, _grid_kernel._accumulate):
    out[disp.py_func.__name__] = {"called": len(disp.signatures), "hits": sum(disp.stats.cache_hits.values()),
                                  "misses": sum(disp.stats.cache_misses.values())}
print("RESULT " + json.dumps(out))
"""

_WAIT = r"""
import json
from ltpda_py.exec import deferred
print("RESULT " + json.dumps(deferred.wait_background(timeout=600)))
"""


def _env(cache: Path, mode: str) -> dict[str, str]:
    env = dict(os.environ)
    env.update(PYTHONPATH=os.pathsep.join(p for p in (str(REPO), env.get("PYTHONPATH")) if p),
               NUMBA_CACHE_DIR=str(cache), LTPDA_DEFER_COMPILE=mode, LTPDA_PRECOMPILE="0",
               LTPDA_OPERATOR_CACHE="off", MPLBACKEND="Agg")
    return env


def _child(code: str, env: dict, *argv: str, timeout: float = 900.0) -> tuple[dict, str]:
    p = subprocess.run([sys.executable, "-c", code, *argv], cwd=REPO, env=env, capture_output=True, text=True,
                       timeout=timeout)
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith("RESULT ")]
    assert p.returncode == 0 and lines, f"child failed ({p.returncode}):\n{p.stdout[-3000:]}\n{p.stderr[-3000:]}"
    return json.loads(lines[-1][7:]), p.stderr


def _run(cache: Path, mode: str, out: Path) -> tuple[dict, str]:
    res, err = _child(_RUN, _env(cache, mode), "-v", "run", str(REPO / "pipelines" / "eh1_heater_experiment.py"),
                      "--out", str(out), *SMALL)
    assert res["rc"] == 0
    return res, err


def _fingerprint(out: Path) -> str:
    """SHA-256 over summary.json and every saved object's node id and data bytes."""
    import ltpda_py as lp

    h = hashlib.sha256((out / "summary.json").read_bytes())
    for key, obj in lp.load(out / "results.nc").items():
        h.update(key.encode() + obj.history.node.id.encode())
        for name, arr in sorted(obj._data_arrays().items()):
            h.update(name.encode() + np.ascontiguousarray(arr).tobytes())
    return h.hexdigest()


def _started_background(stderr: str) -> bool:
    return "in a background process" in stderr


def _gone(pid: int, timeout: float = 60.0) -> bool:
    """Whether process ``pid`` has ended (a zombie counts as ended) within ``timeout`` s."""
    import time

    end = time.monotonic() + timeout
    while time.monotonic() < end:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            return True
        if state in ("Z", "X"):
            return True
        time.sleep(0.1)
    return False


# ----------------------------------------------------------------------- declarations
def test_fallbacks_name_existing_proofs_and_listed_kernels():
    from ltpda_py.exec.precompile import GROUPS, resolve

    listed = {k.name for k in resolve(GROUPS)}
    for name, fb in d.FALLBACKS.items():
        assert name == fb.kernel and name in listed, name
        path, func = fb.proof.split("::")
        assert re.search(rf"^def {func}\(", (REPO / path).read_text(), re.M), fb.proof


def test_fallback_paths_compile_exactly_their_declared_uses(run_python):
    """With the gate answering False, the operators compile no split, fold, classification or grid kernel, and every
    specialisation the fallbacks declare in ``uses`` is compiled by that path (fresh process)."""
    code = r"""
import json
from ltpda_py.core import kernel_gate
from ltpda_py.lpf import _split_kernel, _vf_kernel, exchange as ex
from ltpda_py.lpf.exchange import _fold_kernel
from ltpda_py.lpf.viewfactors import _grid_kernel
from ltpda_py.lpf.exchange.mesh import build_mesh
from ltpda_py.lpf.geometry import Geometry
from ltpda_py.exec.precompile import format_signature
asked = set()
def no(name):
    asked.add(name)
    return False
with kernel_gate.gated(no):
    ex._symmetric_operators(build_mesh(Geometry(), 24e-3, refine=2), 3, 2, 8)
sigs = {f"{m.__name__}:{n}": [format_signature(s) for s in getattr(m, n).signatures]
        for m, n in ((_split_kernel, "_split_shadow"), (_fold_kernel, "_fold"), (_vf_kernel, "_classify"),
                     (_grid_kernel, "_accumulate"),
                     (_vf_kernel, "_events"),
                     (_vf_kernel, "_shadowed"))}
print(json.dumps({"asked": sorted(asked), "sigs": sigs}))
"""
    out = json.loads(run_python(code, timeout=600).stdout.splitlines()[-1])
    assert set(out["asked"]) == DEFERRED
    assert out["sigs"][SPLIT] == [] and out["sigs"][FOLD] == [] and out["sigs"][CLASSIFY] == []
    assert out["sigs"][GRID] == []
    for fb in d.FALLBACKS.values():
        for mod, fn, sig in fb.uses:
            assert sig in out["sigs"][f"{mod}:{fn}"], (fb.kernel, fn)


_BITS = r"""
import json
from ltpda_py.core import kernel_gate
from ltpda_py.lpf import _vf_kernel, exchange as ex
from ltpda_py.lpf.exchange.mesh import build_mesh
from ltpda_py.lpf.geometry import Geometry
mesh = build_mesh(Geometry(), 24e-3, refine=2)
asked = []
def refuse(name):
    asked.append(name)
    return False
ref = ex._symmetric_operators(mesh, 3, 2, 8)
with kernel_gate.gated(refuse):
    fb = ex._symmetric_operators(mesh, 3, 2, 8)
diff, n = [], 0
for chi, blk in ref.blocks.items():
    if isinstance(blk, dict):
        for name, arr in blk.items():
            n += 1
            if arr.tobytes() != fb.blocks[chi][name].tobytes():
                diff.append(f"{chi} {name}")
g_ref, g_fb = ex.exchange_gains(ref, *ex._rp_params()), ex.exchange_gains(fb, *ex._rp_params())
print(json.dumps({"numba": _vf_kernel.HAVE_NUMBA, "asked": sorted(set(asked)), "arrays": n, "diff": diff,
                  "gains_same": g_ref.tobytes() == g_fb.tobytes()}))
"""


def test_gate_fallback_gives_the_kernel_bits(run_python):
    """The operators and gains through the gate's fallback (all four kernels refused) equal those
    of the kernels bit for bit (a fresh process, so that this test's compilations do not show
    in the dispatchers that test_precompile.py inspects)."""
    out = json.loads(run_python(_BITS, timeout=600).stdout.splitlines()[-1])
    if not out["numba"]:
        pytest.skip("numba not installed")
    assert out["asked"] == sorted(DEFERRED)
    assert out["arrays"] > 0 and out["diff"] == [] and out["gains_same"], out


def test_mode_parsing_and_off_switch(monkeypatch):
    monkeypatch.setenv("LTPDA_DEFER_COMPILE", "sometimes")
    with pytest.raises(ValueError, match="LTPDA_DEFER_COMPILE"):
        with d.deferring():
            pass
    monkeypatch.setenv("LTPDA_DEFER_COMPILE", "0")
    with d.deferring() as on:
        assert on is False
        assert kernel_gate.use_compiled(SPLIT) is True and d.use_compiled(SPLIT) is True
    # outside deferring() the gate calls every kernel, and unknown names are an error inside only
    assert d.use_compiled(SPLIT) is True and kernel_gate.use_compiled("x:y") is True
    assert inspect.signature(d.use_compiled).parameters.keys() == {"name"}


# --------------------------------------------------------------- cache state, failures
_PROBE = r"""
import json, subprocess, sys, time
from ltpda_py.exec import deferred as d, precompile as pc
out = {}
fold = d._kernels_of("ltpda_py.lpf.exchange._fold_kernel:_fold")[0]
with d.deferring():
    out["before"] = d.use_compiled(fold.name)
    # compile it in ANOTHER process (the ordinary worker): this one sees it only on disk
    spec = json.dumps([[fold.module, fold.function, fold.signature]])
    subprocess.run([sys.executable, str(pc._WORKER), spec], check=True, capture_output=True)
    out["on_disk"] = pc.is_cached(fold)
    time.sleep(d._RECHECK + 0.1)
    out["after"] = d.use_compiled(fold.name)
    out["handed"] = sorted(d._handed)
print("RESULT " + json.dumps(out))
"""


def test_use_compiled_is_true_once_the_kernel_is_in_the_disk_cache(tmp_path):
    """Uncached: False (fallback mode, so no background); cached by another process: True
    after the next look into the disk cache."""
    res, _ = _child(_PROBE, _env(tmp_path / "numba", "fallback"), timeout=300)
    assert res == {"before": False, "on_disk": True, "after": True, "handed": []}
    assert not list((tmp_path / "numba").rglob("*.ltpda-compile.lock"))  # no background was started


_FAIL = r"""
import json, logging
logging.basicConfig(level=logging.WARNING)
from ltpda_py.exec import deferred as d, precompile as pc
fold = d._kernels_of("ltpda_py.lpf.exchange._fold_kernel:_fold")[0]
# a signature numba cannot type: the background compilation fails
d._start_background([pc.Kernel(fold.module, fold.function, "(" + ", ".join(["int64"] * 8) + ")")])
proc = d._handed[fold.name]
waited = d.wait_background(timeout=300)
proc.wait(timeout=60)
with d.deferring():
    used = d.use_compiled(fold.name)
    handed_after = sorted(d._handed)
print("RESULT " + json.dumps({"rc": proc.returncode, "waited": waited, "used": used, "handed": handed_after,
                              "cached": pc.is_cached(fold), "err": str(d.lock_path(fold).with_suffix(".err"))}))
"""


def test_failed_background_compilation_is_recorded_and_not_deferred_again(tmp_path):
    res, err = _child(_FAIL, _env(tmp_path / "numba", "auto"), timeout=300)
    assert res["rc"] == 0  # the process ended (the error is recorded, not raised)
    (rec,) = [w for w in res["waited"] if w["kernel"] == FOLD]
    assert "TypingError" in rec["error"] and not rec["cached"]
    assert "TypingError" in Path(res["err"]).read_text()
    # not deferred again: the kernel is compiled by the caller, no new background process
    assert res["used"] is True and res["handed"] == [FOLD] and not res["cached"]
    assert "failed before" in err


# ------------------------------------------------------------------------ whole runs
@pytest.mark.slow
def test_deferred_first_run_same_bits_and_fills_the_cache(tmp_path):
    """The README main job (coarse) on an empty numba cache, four ways, one saved result:

    1. deferred (``auto``): starts the background compilation; then waited for, it leaves
       the four kernels in the cache with no error;
    2. the same cache again: nothing deferred, all four loaded from the disk cache;
    3. another empty cache, ``fallback``: no kernel called, no background started;
    4. that cache, deferral off (``0``): the four compiled in the process.
    """
    a, b = tmp_path / "numba_a", tmp_path / "numba_b"
    r1, e1 = _run(a, "auto", tmp_path / "o1")
    assert _started_background(e1) and set(r1["handed"]) == DEFERRED
    waited, _ = _child(_WAIT, _env(a, "auto"), timeout=900)
    # the fusion kernel (together=False) is listed but was not compiled: the run did not ask for it
    assert {w["kernel"] for w in waited} == DEFERRED | {FUSED}
    assert [w["cached"] for w in waited if w["kernel"] == FUSED] == [False]
    waited = [w for w in waited if w["kernel"] != FUSED]
    assert all(w["cached"] and not w["error"] for w in waited), waited
    assert {w["kernel"] for w in waited if "seconds" in w} == DEFERRED  # the background compiled them
    if Path("/proc").is_dir():  # and it has ended: nothing is left running after the test
        assert all(_gone(w["pid"]) for w in waited), waited

    r2, e2 = _run(a, "auto", tmp_path / "o2")
    assert not _started_background(e2) and r2["handed"] == []
    for fn in MAIN:
        assert r2[fn]["called"] == 1 and r2[fn]["hits"] >= 1 and r2[fn]["misses"] == 0, r2

    r3, e3 = _run(b, "fallback", tmp_path / "o3")
    assert not _started_background(e3) and r3["handed"] == []
    assert all(r3[fn]["called"] == 0 for fn in MAIN), r3
    assert not list(b.rglob("*.ltpda-compile.lock"))

    r4, e4 = _run(b, "0", tmp_path / "o4")
    assert not _started_background(e4)
    for fn in MAIN:
        assert r4[fn]["called"] == 1 and r4[fn]["misses"] >= 1 and r4[fn]["hits"] == 0, r4

    prints = {i: _fingerprint(tmp_path / f"o{i}") for i in (1, 2, 3, 4)}
    assert len(set(prints.values())) == 1, prints
