"""Shared fixtures of the ltpda_py test suite.

Every test that writes a file uses ``tmp_path``; subprocesses run with the repository on
``PYTHONPATH`` so that they import the same ``ltpda_py`` as the test process, but nothing
else of its state (fresh interpreter: this is how cross-process id stability is checked).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]

# the exchange-operator store (lpf/exchange/operator_cache.py) is off unless a test switches it
# on: runs stay hermetic and write nothing to ~/.cache (subprocesses inherit this)
os.environ.setdefault("LTPDA_OPERATOR_CACHE", "off")
# deferred compilation (exec/deferred.py) is off too: an `ltpda run` in a test starts no
# background compilation that would outlive it (tests/exec/test_deferred_compile.py switches it on)
os.environ.setdefault("LTPDA_DEFER_COMPILE", "0")
# fused-chain kernels compiled in the thread that runs the chain, not in a child process
os.environ.setdefault("LTPDA_FUSION_BUILD", "here")


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO) + (
        os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else ""
    )
    env.setdefault("MPLBACKEND", "Agg")
    return env


@pytest.fixture(scope="session")
def repo_root() -> Path:
    return REPO


@pytest.fixture(scope="session")
def run_python():
    """Run Python source in a fresh interpreter; returns stdout (fails the test on error)."""

    def run(
        code: str,
        *,
        cwd: str | os.PathLike[str] | None = None,
        timeout: float = 60.0,
        check: bool = True,
    ) -> subprocess.CompletedProcess:
        proc = subprocess.run(
            [sys.executable, "-c", code],
            capture_output=True,
            text=True,
            env=_env(),
            cwd=str(cwd or REPO),
            timeout=timeout,
        )
        if check and proc.returncode != 0:
            raise AssertionError(
                f"subprocess failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
            )
        return proc

    return run


@pytest.fixture(scope="session")
def subprocess_env() -> dict[str, str]:
    return _env()


# A small analysis used by many tests; the source text is shared with subprocess tests so
# that both processes build *exactly* the same computation.
CHAIN_SOURCE = """
import numpy as np
import ltpda_py as lp
y = np.linspace(0.0, 1.0, 64) ** 2
T = lp.TimeSeries(y, fs=2.0, t0=10.0, units="K", dy=0.01, name="T")
sq = lp.waveform.square(fs=2.0, nsecs=32.0, period=8.0, duty=0.25, amplitude=0.01, units="W",
                        t0=10.0, name="H")
n = lp.noise.white(fs=2.0, nsecs=32.0, sigma=1e-3, units="K", seed=7, t0=10.0, name="n")
k = lp.Constant(3.0, units="W/K", name="k")
P = ((T + n) * k - sq).with_name("P")
Q = np.sqrt((abs(P) / k).to("mK")).with_name("Q")
result = Q
"""


def build_chain() -> dict:
    ns: dict = {}
    exec(CHAIN_SOURCE, ns)
    return ns


@pytest.fixture
def chain() -> dict:
    """Namespace of CHAIN_SOURCE: T, sq, n, k, P, Q (= result)."""
    return build_chain()


@pytest.fixture(scope="session")
def chain_source() -> str:
    return CHAIN_SOURCE


@pytest.fixture
def saved_chain(tmp_path):
    """(path, in-memory result) of the chain saved to a netCDF file."""
    import ltpda_py as lp

    ns = build_chain()
    path = tmp_path / "chain.nc"
    lp.save(ns["result"], path)
    return path, ns["result"]


def assert_same_object(a, b) -> None:
    """Bit-identical data, same metadata, same history id (independent of replay.compare)."""
    assert type(a) is type(b)
    assert a.name == b.name
    assert a.history.id == b.history.id
    assert a.history.selector == b.history.selector
    if hasattr(a, "units"):
        assert a.units == b.units
    for attr in ("fs", "t0", "epoch", "f", "x", "xunits", "enbw", "navs"):
        if hasattr(a, attr):
            va, vb = getattr(a, attr), getattr(b, attr)
            if isinstance(va, np.ndarray):
                assert va.dtype == vb.dtype and np.array_equal(va, vb)
            else:
                assert va == vb, attr
    for attr in ("y", "value", "dy"):
        if hasattr(a, attr):
            va, vb = getattr(a, attr), getattr(b, attr)
            if va is None:
                assert vb is None, attr
            else:
                assert va.dtype == vb.dtype, attr
                assert va.shape == vb.shape, attr
                # bit-identical, NaN-safe: compare raw bytes
                assert va.tobytes() == np.ascontiguousarray(vb).tobytes(), attr


@pytest.fixture(scope="session")
def same_object():
    return assert_same_object


# --- exec (sweeps, executors) ------------------------------------------------------------
TINY = '''
import ltpda_py as lp


def run(sigma=1.0, seed=1, scale=2.0, opts=None):
    opts = opts or {}
    n = lp.noise.white(fs=10.0, nsecs=200.0, sigma=sigma, seed=seed, units="m", name="n")
    s = (n * scale + lp.Constant(opts.get("offset", 0.0), units="m")).with_name("s")
    return {"n": n, "s": s, "rms": s.rms().with_name("rms"), "m": n.mean().with_name("m"),
            "p": s.psd(nfft=400).with_name("p")}


def summary(results):
    return {"rms": float(results["rms"].value)}
'''


@pytest.fixture
def tiny_pipeline(tmp_path):
    path = tmp_path / "tiny.py"
    path.write_text(TINY)
    return path


@pytest.fixture(scope="module")
def dask_executor():
    pytest.importorskip("distributed", reason="dask.distributed is in the test extra")
    from ltpda_py.exec import DaskExecutor

    ex = DaskExecutor(n_workers=2)
    yield ex
    ex.close()


# --- repo (SQLite always; PostgreSQL when .ci/run started one: LTPDA_TEST_PG_URL) ----------
@pytest.fixture(params=["sqlite", "postgresql"])
def db_url(request, tmp_path):
    pytest.importorskip("sqlalchemy", reason="the repository needs the 'repo' extra")
    if request.param == "sqlite":
        return None  # the default: SQLite inside the repository folder
    url = os.environ.get("LTPDA_TEST_PG_URL")
    if not url:
        if os.environ.get("CI"):
            pytest.fail("CI must run the PostgreSQL tests: .ci/run sets LTPDA_TEST_PG_URL")
        pytest.skip("no PostgreSQL server (bash .ci/postgres.sh start DIR, then set LTPDA_TEST_PG_URL)")
    import sqlalchemy as sa

    from ltpda_py.repo import schema

    engine = sa.create_engine(url)
    schema.metadata.drop_all(engine)
    engine.dispose()
    return url
