"""fxst's layout as docs/modules.md states it: every module sits in a floor of the page's table,
imports point down (a module imports only modules of its own floor or below; import cycles:
``tests/test_lint.py``), and the flat layout's old paths still import (``fxst.moved``)."""

from __future__ import annotations

import ast
import importlib
import re
import sys
import warnings
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "fxst"
DOC = ROOT / "docs" / "modules.md"


def floors() -> dict[str, int]:
    """``folder or module path → floor`` from the page's table (``fxst/robots/`` or
    ``fxst/errors.py``)."""
    out: dict[str, int] = {}
    for line in DOC.read_text().splitlines():
        m = re.match(r"\| (\d+) \| ([^|]+) \|", line)
        if m:
            for path in re.findall(r"`(fxst/[\w/]+(?:\.py|/))`", m.group(2)):
                out[path] = int(m.group(1))
    return out


def module_paths() -> list[str]:
    """Every module of the package, as a path relative to the repository (``fxst/x/y.py``)."""
    return sorted(str(p.relative_to(ROOT)) for p in PKG.rglob("*.py"))


def floor_of(path: str, table: dict[str, int]) -> int | None:
    """The floor of a module path: its own row, else its nearest folder's (None: in no row)."""
    if path in table:
        return table[path]
    parts = path.split("/")[:-1]
    while len(parts) > 1:
        folder = "/".join(parts) + "/"
        if folder in table:
            return table[folder]
        parts = parts[:-1]
    return None


UNLISTED = {"fxst/__init__.py", "fxst/__main__.py", "fxst/moved.py"}


def runtime_imports(path: Path) -> list[tuple[int, str]]:
    """``(line, module)`` of each ``fxst`` import of a file, those under ``if TYPE_CHECKING:``
    left out (a type-only name is no arrow at run time)."""
    tree = ast.parse(path.read_text())
    skip: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            skip |= {id(n) for n in ast.walk(node)}
    found = []
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("fxst"):
            base = node.module
            found += [(node.lineno, f"{base}.{a.name}") for a in node.names]
        elif isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names if a.name.startswith("fxst")]
    return found


def resolve(name: str) -> str | None:
    """The module path an imported dotted name lands in (``fxst.plants.plant.Plant`` →
    ``fxst/plants/plant.py``), None for the package root."""
    parts = name.split(".")
    while parts:
        p = ROOT.joinpath(*parts)
        if p.with_suffix(".py").is_file():
            return str(p.with_suffix(".py").relative_to(ROOT))
        if (p / "__init__.py").is_file() and len(parts) > 1:
            return str((p / "__init__.py").relative_to(ROOT))
        parts = parts[:-1]
    return None


def test_every_module_is_on_a_floor_of_the_page() -> None:
    table = floors()
    assert len(table) >= 20, "the floors table of docs/modules.md was not read"
    missing = [p for p in module_paths() if p not in UNLISTED and floor_of(p, table) is None]
    assert not missing, f"modules in no row of docs/modules.md: {missing}"
    stale = [p for p in table if not (ROOT / p).exists()]
    assert not stale, f"docs/modules.md names paths that do not exist: {stale}"


def test_imports_point_down_the_floors() -> None:
    table = floors()
    upward = []
    for path in module_paths():
        if path in UNLISTED:
            continue
        mine = floor_of(path, table)
        for line, name in runtime_imports(ROOT / path):
            target = resolve(name)
            if target is None or target in UNLISTED or target.endswith("__init__.py") \
                    and target.count("/") == 1:
                continue
            theirs = floor_of(target, table)
            if theirs is not None and mine is not None and theirs > mine:
                upward.append(f"{path}:{line} (floor {mine}) imports {name} (floor {theirs})")
    assert not upward, "\n".join(upward)


def test_the_floor_check_sees_an_upward_import(tmp_path: Path) -> None:
    """The rule above flags a module of floor 1 importing one of floor 6."""
    table = floors()
    assert floor_of("fxst/robots/robot.py", table) < floor_of("fxst/loop/driver.py", table)
    f = tmp_path / "x.py"
    f.write_text("from fxst.loop.driver import run_loop\nif TYPE_CHECKING:\n"
                 "    from fxst.scenario import Scenario\n")
    assert [n for _, n in runtime_imports(f)] == ["fxst.loop.driver.run_loop"]
    assert resolve("fxst.loop.driver.run_loop") == "fxst/loop/driver.py"


def test_old_paths_give_the_module_at_its_new_path() -> None:
    from fxst.moved import MOVED
    for old, new in MOVED.items():
        assert not (ROOT / (old.replace(".", "/") + ".py")).exists(), old
        sys.modules.pop(old, None)
        with warnings.catch_warnings(record=True) as seen:
            warnings.simplefilter("always")
            module = importlib.import_module(old)
        assert module is importlib.import_module(new), old
        assert any(new in str(w.message) and w.category is DeprecationWarning
                   for w in seen), old


def test_an_old_name_asked_of_a_new_package_names_its_module() -> None:
    import fxst.bench.board
    import fxst.loop
    with pytest.raises(AttributeError, match=r"fxst\.loop\.run_loop is now "
                       r"fxst\.loop\.driver\.run_loop"):
        _ = fxst.loop.run_loop  # type: ignore[attr-defined]
    with pytest.raises(AttributeError, match=r"fxst\.bench\.verdict\.data\.Board"):
        _ = fxst.bench.board.Board  # type: ignore[attr-defined]
    with pytest.raises(AttributeError, match="has no attribute 'nothing_here'"):
        _ = fxst.loop.nothing_here  # type: ignore[attr-defined]
