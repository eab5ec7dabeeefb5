"""The tree is ruff-clean and mypy-clean, and its imports point one way (the settings are in
pyproject.toml)."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CYCLES_TOOL = ROOT.parent / "shared" / "tools" / "import_cycles.py"


@pytest.mark.skipif(importlib.util.find_spec("ruff") is None,
                    reason="ruff is not installed (it is in the test extra)")
def test_ruff_clean():
    proc = subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache", str(ROOT)],
                          capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stdout + proc.stderr


@pytest.mark.slow
@pytest.mark.skipif(importlib.util.find_spec("mypy") is None,
                    reason="mypy is not installed (it is in the test extra)")
def test_mypy_clean():
    proc = subprocess.run([sys.executable, "-m", "mypy", "--no-incremental", "fxst"],
                          capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_package_ships_py_typed():
    assert (ROOT / "fxst" / "py.typed").is_file()


def test_no_private_name_is_imported_from_another_module():
    """``from fxst.x import _y`` is a private name crossing a module boundary."""
    bad = []
    for path in sorted((ROOT / "fxst").rglob("*.py")):
        for n, line in enumerate(path.read_text().splitlines(), 1):
            s = line.strip()
            if s.startswith("from fxst") and " import " in s:
                names = s.split(" import ", 1)[1].strip("() ").split(",")
                for x in names:
                    name = x.strip().split(" as ")[0]
                    if name.startswith("_") and not name.endswith("__"):
                        bad.append(f"{path.relative_to(ROOT)}:{n}: {s}")
    assert not bad, "\n".join(bad)


@pytest.mark.skipif(not CYCLES_TOOL.is_file(), reason="the shared import-cycle tool is absent")
def test_no_import_cycles():
    proc = subprocess.run([sys.executable, str(CYCLES_TOOL), "fxst"], capture_output=True,
                          text=True, cwd=ROOT)
    assert proc.stdout.strip().splitlines()[-1].startswith("0 "), proc.stdout


def test_the_verdict_imports_nothing_of_the_board():
    """The bench's verdict computes and its board draws: imports point from fxst.bench.board to
    fxst.bench.verdict, never back (lazy imports inside functions too)."""
    import ast

    bad = []
    for path in sorted((ROOT / "fxst" / "bench" / "verdict").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
            else:
                continue
            if any(n == "fxst.bench.board" or n.startswith("fxst.bench.board.") for n in names):
                bad.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert not bad, "the verdict imports the board: " + ", ".join(bad)
