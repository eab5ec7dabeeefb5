"""The documentation is true where a machine can tell.

- Code blocks marked ``<!-- example -->`` (Python), ``<!-- example: NAME.py -->`` (a file the
  following examples use; it is executed too) and ``<!-- example: shell -->`` (``fxst ...``
  lines; ``<!-- example: shell exit=1 -->`` for an expected failure) are executed, page by
  page, in a temporary folder, in subprocesses with a timeout.
- Every ``fxst COMMAND ...`` line in README.md and docs/*.md parses with the real parser (no
  simulation), and every flag of every command is in docs/cli.md.
- Every relative link resolves to a file, and its ``#anchor`` to a heading there.
"""

from __future__ import annotations

import argparse
import os
import re
import shlex
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

from fxst.cli import COMMANDS, build_parser

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
MARKER = re.compile(r"<!--\s*example(?::\s*(?P<arg>[^>]*?))?\s*-->")
FENCE = re.compile(r"^```(?P<lang>\w*)\s*$")
PY_TIMEOUT_S = 60
SHELL_TIMEOUT_S = 30


@dataclass(frozen=True)
class Block:
    """One code block of a page: its language, text, first line number and example marker."""

    page: Path
    lang: str          # "python", "sh", ... ("" for an indented block)
    text: str
    line: int          # 1-based line of the first code line
    marker: str | None  # None: not an example; "": python; "shell", "shell exit=1", "NAME.py"


def blocks(page: Path) -> list[Block]:
    """Fenced and indented code blocks of a Markdown page, in order."""
    lines = page.read_text(encoding="utf-8").splitlines()
    out: list[Block] = []
    i = 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        prev = next((ln for ln in reversed(lines[:i]) if ln.strip()), "")
        if m:
            j = i + 1
            while j < len(lines) and not lines[j].startswith("```"):
                j += 1
            mk = MARKER.fullmatch(prev.strip())
            out.append(Block(page, m.group("lang"), "\n".join(lines[i + 1:j]), i + 2,
                             (mk.group("arg") or "").strip() if mk else None))
            i = j + 1
            continue
        if lines[i].startswith("    ") and (i == 0 or not lines[i - 1].strip()) \
                and not prev.lstrip().startswith(("-", "|", "*")):
            j = i
            while j < len(lines) and (lines[j].startswith("    ") or not lines[j].strip()):
                j += 1
            text = "\n".join(ln[4:] for ln in lines[i:j]).strip("\n")
            out.append(Block(page, "", text, i + 1, None))
            i = j
            continue
        i += 1
    return out


def command_lines(text: str) -> list[str]:
    """The ``fxst ...`` command lines of a block (``\\`` continuations joined)."""
    joined = re.sub(r"\\\n\s*", " ", text)
    return [ln.strip() for ln in joined.splitlines() if ln.strip().startswith("fxst ")]


def inline_commands(page: Path) -> list[str]:
    """Inline code spans ``fxst COMMAND ...`` whose COMMAND is a real command."""
    spans = re.findall(r"`(fxst [^`\n]+)`", page.read_text(encoding="utf-8"))
    return [s for s in spans if s.split()[1] in COMMANDS]


def _argv(line: str) -> list[str]:
    return shlex.split(line, comments=True)[1:]


# -- every command line parses, every flag is documented ----------------------------------------

def _all_command_lines() -> list[tuple[str, str]]:
    found = []
    for page in PAGES:
        name = page.relative_to(ROOT).as_posix()
        for b in blocks(page):
            found += [(name, ln) for ln in command_lines(b.text)]
    return found


def _options(parser: argparse.ArgumentParser) -> dict[str, set[str]]:
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return {name: {f for a in cmd._actions for f in a.option_strings}
            for name, cmd in sub.choices.items()}


def test_every_fxst_line_parses(capsys):
    """Each command line of a code block parses as a whole (no simulation is run)."""
    lines = _all_command_lines()
    pages = {name for name, _ in lines}
    assert {"README.md", "docs/cli.md"} <= pages
    assert len(lines) >= 40, f"only {len(lines)} fxst lines found: is the block parser broken?"
    parser = build_parser()
    bad = []
    for name, line in lines:
        try:
            args = parser.parse_args(_argv(line))
        except SystemExit as exc:
            if exc.code:  # 0: --help / --version
                bad.append(f"{name}: {line!r}: {capsys.readouterr().err.strip()}")
            continue
        if getattr(args, "func", None) is None:
            bad.append(f"{name}: {line!r}: no command")
    assert not bad, "\n".join(bad)


def test_every_inline_fxst_flag_exists():
    """An inline `fxst CMD --flag ...` names only flags CMD has (it may leave values out)."""
    options = _options(build_parser())
    spans = [(page.name, s) for page in PAGES for s in inline_commands(page)]
    assert len(spans) >= 20
    bad = [f"{name}: `{span}`" for name, span in spans
           for tok in span.split()[2:] if tok.startswith("--")
           and tok.split("=")[0] not in options[span.split()[1]]]
    assert not bad, "flags that do not exist: " + ", ".join(bad)


def test_a_flag_that_does_not_exist_fails(tmp_path, capsys):
    page = tmp_path / "page.md"
    page.write_text("Try:\n\n    fxst run --no-such-flag 3\n\n`fxst sweep --no-such-axis`\n")
    (line,) = command_lines(blocks(page)[0].text)
    assert line == "fxst run --no-such-flag 3"
    with pytest.raises(SystemExit) as exc:
        build_parser().parse_args(_argv(line))
    assert exc.value.code == 2
    assert "unrecognized arguments: --no-such-flag" in capsys.readouterr().err
    assert inline_commands(page) == ["fxst sweep --no-such-axis"]
    assert "--no-such-axis" not in _options(build_parser())["sweep"]


def test_every_flag_of_every_command_is_in_cli_md():
    text = (ROOT / "docs" / "cli.md").read_text(encoding="utf-8")
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    assert set(sub.choices) == set(COMMANDS) == set(_options(parser))
    missing = []
    for name, cmd in sub.choices.items():
        if f"## `fxst {name}`" not in text:
            missing.append(f"section for fxst {name}")
        for action in cmd._actions:
            for flag in action.option_strings:
                if flag not in ("-h", "--help") and f"`{flag}" not in text:
                    missing.append(f"fxst {name} {flag}")
    assert not missing, "docs/cli.md lacks: " + ", ".join(missing)


# -- links ----------------------------------------------------------------------------------------

def _slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"[`*_]", "", heading.strip().lower())
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def _anchors(page: Path) -> set[str]:
    return {_slug(m) for m in re.findall(r"^#{1,6} (.+)$", page.read_text(encoding="utf-8"),
                                         re.M)}


def test_relative_links_resolve():
    checked, bad = 0, []
    for page in PAGES:
        text = page.read_text(encoding="utf-8")
        for target in re.findall(r"\]\(([^)\s]+)\)", text):
            if re.match(r"[a-z]+:", target):  # https:, mailto:
                continue
            path, _, anchor = target.partition("#")
            dest = (page.parent / path).resolve() if path else page
            checked += 1
            if not dest.exists():
                bad.append(f"{page.name}: {target} (no file {dest})")
            elif anchor and dest.suffix == ".md" and anchor not in _anchors(dest):
                bad.append(f"{page.name}: {target} (no heading #{anchor} in {dest.name})")
    assert checked >= 20 and not bad, "\n".join(bad)


def test_readme_keeps_the_two_commands():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert "python3 -m venv .venv && . .venv/bin/activate && pip install . && fxst run" in text
    assert ('python3 -m venv .venv && . .venv/bin/activate && pip install ".[test]" && pytest'
            in text)  # CI runs this one verbatim
    assert len(text.splitlines()) <= 200


def test_the_example_controller_is_the_same_everywhere():
    copies = {b.text for page in PAGES for b in blocks(page) if b.marker == "my_controller.py"}
    assert len(copies) == 1, "README.md and docs/controllers.md disagree on my_controller.py"


# -- executed examples ----------------------------------------------------------------------------

def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT), env.get("PYTHONPATH")) if p)
    env["MPLBACKEND"] = "Agg"
    return env


def _run(argv: list[str], cwd: Path, timeout: float) -> subprocess.CompletedProcess:
    return subprocess.run(argv, cwd=cwd, env=_env(), capture_output=True, text=True,
                          timeout=timeout, stdin=subprocess.DEVNULL)


PAGES_WITH_EXAMPLES = [p for p in PAGES if any(b.marker is not None for b in blocks(p))]


@pytest.mark.parametrize("page", PAGES_WITH_EXAMPLES, ids=lambda p: p.name)
def test_examples_run(page, tmp_path):
    for folder in ("robots", "benchmarks"):  # paths the examples name, as in a checkout
        (tmp_path / folder).symlink_to(ROOT / folder)
    examples = [b for b in blocks(page) if b.marker is not None]
    for n, b in enumerate(examples):
        where = f"{page.name}:{b.line}"
        if b.marker.startswith("shell"):
            m = re.fullmatch(r"shell(?:\s+exit=(\d+))?", b.marker)
            assert m, f"{where}: bad marker {b.marker!r}"
            expected = int(m.group(1) or 0)
            lines = command_lines(b.text)
            assert lines, f"{where}: a shell example with no fxst line"
            for line in lines:
                t0 = time.perf_counter()
                proc = _run([sys.executable, "-m", "fxst.cli", *_argv(line)], tmp_path,
                            SHELL_TIMEOUT_S)
                wall = time.perf_counter() - t0
                print(f"{where}: {line}  ({wall:.2f} s, exit {proc.returncode})")
                assert proc.returncode == expected, \
                    f"{where}: {line!r} exited {proc.returncode}:\n{proc.stdout}\n{proc.stderr}"
                assert "Traceback" not in proc.stderr, proc.stderr
        else:
            assert b.lang == "python", f"{where}: example marker on a {b.lang!r} block"
            name = b.marker if b.marker.endswith(".py") else f"example_{n}.py"
            assert b.marker in ("", name), f"{where}: bad marker {b.marker!r}"
            (tmp_path / name).write_text(b.text + "\n", encoding="utf-8")
            proc = _run([sys.executable, name], tmp_path, PY_TIMEOUT_S)
            assert proc.returncode == 0, f"{where}: {proc.stdout}\n{proc.stderr}"
