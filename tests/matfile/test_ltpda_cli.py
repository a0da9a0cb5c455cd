"""``ltpda convert`` and ``ltpda info`` on LTPDA MAT-files."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("matio")

import ltpda_py as lp
from ltpda_py.cli import main

DATA = Path(__file__).resolve().parents[1] / "data" / "ltpda"


def test_convert_then_replay(tmp_path, capsys):
    out = tmp_path / "out.nc"
    assert main(["convert", str(DATA / "out.mat"), str(out)]) == 0
    back = lp.load(out)
    assert back.y.tobytes() == lp.read_ltpda(DATA / "out.mat").y.tobytes()
    assert main(["replay", str(out)]) == 0
    assert "1 of 1 objects replayed" in capsys.readouterr().out


def test_convert_symbolic_model(tmp_path, capsys):
    osc = str(DATA / "harmonic_osc.mat")
    assert main(["convert", osc, str(tmp_path / "h.nc")]) == 2
    assert "symbolic" in capsys.readouterr().err
    expr = json.dumps({"A": [["0", "1"], ["-K/M", "-DAMP/M"]]})
    assert main(["convert", osc, str(tmp_path / "h.nc"), "--symbolic", expr]) == 0
    m = lp.load(tmp_path / "h.nc")
    assert np.array_equal(m.A, [[0.0, 1.0], [-0.1, -0.1]]) and m.inputs == ("COMMAND.force", "NOISE.readout")


def test_info_on_a_mat_file(capsys):
    assert main(["info", str(DATA / "in.mat")]) == 0
    text = capsys.readouterr().out
    assert "ao 'zeropad(zeropad(sine wave))'" in text and "tsdata n=16000" in text
    assert "LTPDA history: setT0 <- zeropad <- zeropad <- ao" in text and "sha256 4e064d36" in text
    assert main(["info", str(DATA / "harmonic_osc.mat")]) == 0
    assert "inputs=['COMMAND.force', 'NOISE.readout']" in capsys.readouterr().out
