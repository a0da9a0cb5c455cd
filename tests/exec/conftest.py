from __future__ import annotations

import pytest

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
