"""Every ``python`` code block of README.md and docs/*.md runs, in order, per file (issue 13).

Blocks of one file share a namespace (as a reader types them one after the other) and run in
a fresh temporary folder (where ``tests/`` and ``pipelines/`` of the repository are linked, so
examples can name the test data and pipelines by relative path). A block fenced as
```` ```python no-run ```` is shown, not run: use that only for fragments that cannot run on
their own (a signature, a placeholder).
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")

REPO = Path(__file__).resolve().parents[1]
FILES = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
FENCE = re.compile(r"^```python[ \t]*(?P<flags>[^\n]*)\n(?P<code>.*?)^```[ \t]*$", re.S | re.M)


def blocks(path: Path) -> list[tuple[int, str]]:
    """(line number, code) of every runnable python block of ``path``."""
    text = path.read_text()
    return [(text[: m.start()].count("\n") + 1, m.group("code")) for m in FENCE.finditer(text)
            if "no-run" not in m.group("flags")]


@pytest.mark.parametrize("path", [p for p in FILES if blocks(p)], ids=lambda p: p.name)
def test_code_blocks_run_in_order(path, tmp_path, monkeypatch):
    for shared in ("tests", "pipelines"):  # examples read the test data and pipelines by relative path
        (tmp_path / shared).symlink_to(REPO / shared)
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(REPO / "pipelines"))
    namespace: dict = {"__name__": "__docs__"}
    for line, code in blocks(path):
        try:
            exec(compile(code, f"{path.name}:{line}", "exec"), namespace)
        except Exception as exc:  # report the file and line of the block
            raise AssertionError(f"{path.relative_to(REPO)} block at line {line} failed: "
                                 f"{type(exc).__name__}: {exc}") from exc
    import matplotlib.pyplot as plt

    plt.close("all")
    assert os.getcwd() == str(tmp_path)


def test_the_harness_sees_blocks():
    assert blocks(REPO / "README.md"), "README.md should have at least one python example"
