"""The layer rule (docs/architecture.md) as checks that fail when an import crosses it."""

from __future__ import annotations

import ast
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from ltpda_py.core.methods import attached

REPO = Path(__file__).resolve().parents[1]
PKG = REPO / "ltpda_py"


def _imports(path: Path) -> list[str]:
    """Absolute dotted names of every import in ``path``, including lazy ones inside functions."""
    tree = ast.parse(path.read_text(), filename=str(path))
    rel = path.relative_to(REPO).with_suffix("").parts
    package = rel[:-1]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                out.append(".".join((*base, node.module)) if node.module else ".".join(base))
            else:
                out.append(node.module or "")
    return out


def test_import_contract_holds():
    """`lint-imports` (import-linter) checks the layers contract in pyproject.toml."""
    exe = shutil.which("lint-imports", path=str(Path(sys.executable).parent)) or shutil.which("lint-imports")
    if exe is None:
        pytest.fail("import-linter is not installed (it is in the test extra)")
    proc = subprocess.run([exe, "--config", str(REPO / "pyproject.toml")], cwd=REPO, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-2000:]


def test_core_imports_nothing_above_it():
    """Not even lazily inside a function (import-linter sees those too; this names the line)."""
    bad = []
    for path in (PKG / "core").rglob("*.py"):
        for name in _imports(path):
            if name.startswith("ltpda_py.") and not name.startswith("ltpda_py.core"):
                bad.append(f"{path.relative_to(REPO)}: {name}")
    assert not bad, bad


def test_library_never_imports_pipelines():
    bad = [f"{p.relative_to(REPO)}: {n}" for p in PKG.rglob("*.py") for n in _imports(p)
           if n.split(".")[0] == "pipelines" or n.startswith("eh1_")]
    assert not bad, bad


def test_methods_are_attached_by_their_owning_layer():
    table = attached()
    assert table["TimeSeries"]["psd"] == "ltpda_py.dsp.spectral.psd"
    assert table["History"]["to_script"] == "ltpda_py.io.script.history_script"
    for cls, methods in table.items():
        for meth, path in methods.items():
            assert not path.startswith("ltpda_py.core"), (cls, meth, path)
