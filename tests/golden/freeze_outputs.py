"""Freeze what fxst's commands write, to check a moves-only change bit for bit on one machine.

``python tests/golden/freeze_outputs.py write DIR`` runs a small bench (the tiny test suite and
the two-link quick tasks of every family), a sweep, a tune study, a replay, a run and the
paper's reproduction without studies, and writes each command's numbers to ``DIR/numbers.json``
(every Parquet row and every JSON number, wall times and provenance dropped).
``python tests/golden/freeze_outputs.py compare DIR_BEFORE DIR_AFTER`` lists every number that
differs, bit for bit, and exits 1 if any does.

Bit for bit holds on the machine and library builds that wrote ``DIR_BEFORE`` only, so this is a
developer's check, not a test (the tests compare across machines by ``fxst.measures.tolerance``).
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pandas as pd

ROOT = Path(__file__).resolve().parents[2]
TINY = ROOT / "tests" / "data" / "bench_tiny_suite.toml"

#: the keys and columns that differ between two runs of the same command: the machine, the
#: commit, process ids, output paths; and every wall time (a name with ``wall`` in it)
VOLATILE = frozenset({"commit", "cpu", "cpu_count", "manifest", "manifest_last_session", "pid",
                      "platform", "python", "provenance", "host", "timestamp", "created",
                      "source", "sources", "suite_source"})


def volatile(key: str) -> bool:
    """Whether a column / key is one that changes between two runs of one command."""
    return key in VOLATILE or "wall" in key.lower()


def commands(out: Path) -> list[tuple[str, list[str]]]:
    """The commands whose outputs are frozen: ``(name, argv)``."""
    fx = [sys.executable, "-m", "fxst"]
    return [
        ("bench_tiny", fx + ["bench", "--suite", str(TINY), "--controller", "fixtc,stsmc,pid",
                             "--workers", "1", "--no-progress", "--out", str(out / "bench_tiny")]),
        ("bench_families", fx + ["bench", "--quick", "--task", "two_link/*", "--controller",
                                 "fixtc_st", "--workers", "2", "--no-progress",
                                 "--out", str(out / "bench_families")]),
        ("sweep", fx + ["sweep", "--controller", "fixtc,finitetc", "--x0-uniform",
                        "-1:1,-1:1", "--count", "16", "--duration", "0.5",
                        "--out", str(out / "sweep")]),
        ("tune", fx + ["tune", "--controller", "stsmc", "--trials", "4", "--duration", "0.3",
                       "--train-count", "4", "--heldout-count", "4",
                       "--out", str(out / "tune")]),
        ("replay", fx + ["replay", str(out / "bench_tiny"), "--run", "3",
                         "--out", str(out / "replay")]),
        ("run", fx + ["run", "--robot", "ur5", "--duration", "0.2", "--friction", "1,1",
                      "--payload", "2", "--delay", "2", "--out", str(out / "run")]),
        ("reproduce", fx + ["reproduce", "--no-studies", "--out", str(out / "reproduce")]),
    ]


def numbers_of(folder: Path) -> dict[str, Any]:
    """Every Parquet row and JSON number under ``folder``, by relative path."""
    found: dict[str, Any] = {}
    for p in sorted(folder.rglob("*")):
        rel = str(p.relative_to(folder))
        if p.suffix == ".parquet":
            df = pd.read_parquet(p)
            df = df[[c for c in df.columns if not volatile(c)]]
            rows = [[strip(cell(v)) for v in row] for row in df.itertuples(index=False)]
            found[rel] = {"columns": list(df.columns), "rows": rows}
        elif p.suffix == ".json":
            found[rel] = strip(json.loads(p.read_text()))
        elif p.suffix in (".csv", ".md") and "leaderboard" not in p.name and "REPORT" not in p.name:
            found[rel] = p.read_text()
        elif p.suffix == ".npz":
            import numpy as np
            with np.load(p) as z:
                found[rel] = {k: z[k].tobytes().hex() for k in sorted(z.files)}
    return found


def cell(value: Any) -> Any:
    """A Parquet cell as plain Python (arrays as lists, numpy scalars as Python ones)."""
    if hasattr(value, "tolist"):
        return value.tolist()
    return value


def strip(obj: Any) -> Any:
    """``obj`` without its volatile keys, floats kept exactly (``float.hex``)."""
    if isinstance(obj, dict):
        return {k: strip(v) for k, v in obj.items() if not volatile(k)}
    if isinstance(obj, (list, tuple)):
        return [strip(v) for v in obj]
    if isinstance(obj, float):
        return obj.hex() if math.isfinite(obj) else repr(obj)
    return obj


def write(out: Path) -> int:
    """Run every command into ``out`` and write ``out/numbers.json``."""
    out.mkdir(parents=True, exist_ok=False)
    frozen: dict[str, Any] = {}
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    for name, argv in commands(out):
        res = subprocess.run(argv, cwd=ROOT, env=env, capture_output=True, text=True)
        if res.returncode != 0:
            print(f"{name}: exit {res.returncode}\n{res.stderr[-3000:]}", file=sys.stderr)
            return 1
        target = out / name
        frozen[name] = numbers_of(target) if target.exists() else {}
        frozen[name]["stdout"] = res.stdout.replace(str(out), "OUT") if name == "replay" else ""
        print(f"{name}: {len(frozen[name])} files")
    (out / "numbers.json").write_text(json.dumps(frozen, indent=1, sort_keys=True))
    return 0


def diff(a: Any, b: Any, where: str, found: list[str]) -> None:
    """Append to ``found`` every place where ``a`` and ``b`` differ."""
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if k not in a or k not in b:
                found.append(f"{where}/{k}: only in {'after' if k in b else 'before'}")
            else:
                diff(a[k], b[k], f"{where}/{k}", found)
    elif isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            diff(x, y, f"{where}[{i}]", found)
    elif a != b and not (isinstance(a, float) and isinstance(b, float) and a != a and b != b):
        found.append(f"{where}: {str(a)[:80]} != {str(b)[:80]}")


def compare(before: Path, after: Path) -> int:
    """Print every difference between two frozen folders; 1 if any."""
    a = json.loads((before / "numbers.json").read_text())
    b = json.loads((after / "numbers.json").read_text())
    found: list[str] = []
    diff(a, b, "", found)
    for line in found[:200]:
        print(line)
    n = sum(len(v) for v in a.values())
    print(f"{len(found)} differences over {n} files of {len(a)} commands")
    return 1 if found else 0


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "write":
        sys.exit(write(Path(sys.argv[2])))
    if len(sys.argv) == 4 and sys.argv[1] == "compare":
        sys.exit(compare(Path(sys.argv[2]), Path(sys.argv[3])))
    print(__doc__, file=sys.stderr)
    sys.exit(2)
