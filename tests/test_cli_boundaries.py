"""The ``ltpda`` command at the boundary (probe of session 12): usage errors are the documented
``ltpda <command>: error: ...`` with exit status 2 (they were exit 1, the status that means "replay
or diff differs"); ``--param`` values keep their type; ``--object`` refuses a name that selects
two objects instead of picking one; ``history --format png/svg`` writes the file it reports.
Oracles: the objects written, read back with the library."""

from __future__ import annotations

import numpy as np
import pytest

import ltpda_py as lp
from ltpda_py.cli import _param_value, main


def _file(tmp_path):
    inner = lp.Collection([lp.TimeSeries(np.arange(5.0), fs=1.0, name="b")], name="a")
    top = lp.Collection([lp.TimeSeries(np.arange(3.0), fs=1.0, name="a/b"), inner,
                         lp.TimeSeries(np.arange(2.0), fs=1.0, name="c")], name="top")
    path = tmp_path / "w.nc"
    lp.save(top, path)
    return path


@pytest.mark.parametrize("argv", [["script", "{f}", "--object", "nope"], ["repo", "ls"],
                                  ["history", "{f}", "--format", "png"]])
def test_usage_errors_exit_2_with_the_documented_message(tmp_path, capsys, monkeypatch, argv):
    monkeypatch.delenv("LTPDA_REPO", raising=False)
    f = _file(tmp_path)
    assert main([a.format(f=f) for a in argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"ltpda {argv[0]}: error: ") and err.count("\n") == 1


def test_an_object_name_that_selects_two_objects_is_refused(tmp_path, capsys):
    """A top-level member 'a/b' and member 'b' of collection 'a': the nested one was exported."""
    f = _file(tmp_path)
    assert main(["script", str(f), "--object", "a/b"]) == 2
    assert "names 2 different objects" in capsys.readouterr().err
    assert main(["script", str(f), "--object", "c"]) == 0  # unambiguous names still work
    assert "lp." in capsys.readouterr().out


@pytest.mark.parametrize("text, value", [("3", 3), ("2**3", "2**3"), ("0.5", 0.5), ("1e-3", 1e-3), ("True", True),
                                         ("'2024'", "2024"), ("abc", "abc"), ("nan", "nan"),
                                         (str(2**70), 2**70), ("[1, 2]", "[1, 2]")])
def test_param_values_keep_their_type(text, value):
    """Every number used to become a float (2**70 lost its last digits, '2024' could not be
    searched for as text)."""
    got = _param_value(text)
    assert got == value and type(got) is type(value)


def test_history_figure_is_written_where_reported(tmp_path, capsys):
    f = _file(tmp_path)
    assert main(["history", str(f), "--object", "c", "--format", "svg", "-o", str(tmp_path / "fig.png")]) == 2
    assert "does not end in .svg" in capsys.readouterr().err and not list(tmp_path.glob("fig.*"))
    (tmp_path / "d.svg").mkdir()
    assert main(["history", str(f), "--object", "c", "--format", "svg", "-o", str(tmp_path / "d.svg")]) == 2
    assert "is a folder" in capsys.readouterr().err
    assert main(["history", str(f), "--object", "c", "--format", "svg", "-o", str(tmp_path / "fig.svg")]) == 0
    assert capsys.readouterr().out.strip() == f"wrote {tmp_path / 'fig.svg'}"
    assert (tmp_path / "fig.svg").read_text().lstrip().startswith(("<?xml", "<svg"))
