"""Logging, progress bars and the CLI's --version/-v/-q (issue 13)."""

from __future__ import annotations

import io
import logging
import sys

import pytest

import ltpda_py as lp
from ltpda_py.cli import main
from ltpda_py.core import progress as pg


@pytest.fixture(autouse=True)
def _restore():
    yield
    pg.set_progress(None)
    logging.getLogger("ltpda_py").setLevel(logging.NOTSET)


def test_no_bar_when_not_a_terminal(monkeypatch):
    err = io.StringIO()
    monkeypatch.setattr(sys, "stderr", err)
    assert not pg.progress_enabled()
    assert list(pg.progress(range(5), desc="work")) == [0, 1, 2, 3, 4]
    assert err.getvalue() == ""


def test_bar_when_forced_and_env_switch(monkeypatch):
    err = io.StringIO()
    monkeypatch.setattr(sys, "stderr", err)
    pg.set_progress(True)
    assert list(pg.progress(range(5), desc="work")) == [0, 1, 2, 3, 4]
    assert "work" in err.getvalue()
    pg.set_progress(None)

    class Tty(io.StringIO):
        def isatty(self):
            return True

    monkeypatch.setattr(sys, "stderr", Tty())
    assert pg.progress_enabled()
    monkeypatch.setenv("LTPDA_PROGRESS", "0")
    assert not pg.progress_enabled()


def test_version(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"ltpda_py {lp.__version__}"


def test_verbose_and_quiet_set_the_library_logger(tmp_path):
    lp.save(lp.TimeSeries([1.0, 2.0], fs=1.0, name="a"), tmp_path / "a.nc")
    assert main(["-vv", "info", str(tmp_path / "a.nc")]) == 0
    assert logging.getLogger("ltpda_py").level == logging.DEBUG
    assert main(["-q", "info", str(tmp_path / "a.nc")]) == 0
    assert logging.getLogger("ltpda_py").level == logging.ERROR
    assert not pg.progress_enabled()
