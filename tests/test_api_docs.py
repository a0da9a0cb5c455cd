"""The API reference builds from the docstrings (the documented command), with no import failure."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("sphinx", reason="sphinx is in the test extra")
REPO = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_api_reference_builds(tmp_path):
    # the command documented in docs/api/conf.py and docs/README
    proc = subprocess.run([sys.executable, "-m", "sphinx", "-b", "html", "-q", "docs/api", str(tmp_path)],
                          cwd=REPO, capture_output=True, text=True, timeout=600)
    log = proc.stdout + proc.stderr
    assert proc.returncode == 0, log[-3000:]
    assert "failed to import" not in log and "ERROR" not in log, log[-3000:]
    html = (tmp_path / "signal.html").read_text()
    assert 'id="ltpda_py.dsp.spectral.psd"' in html
    assert 'id="ltpda_py.core.histdiff.diff"' in (tmp_path / "core.html").read_text()
