"""Write ``tests/golden/bench_tiny.json``: the rows of a small bench (the tiny test suite, three
controllers and the two references), frozen before fxst's modules became packages.

``python tests/golden/make_bench_golden.py`` rewrites it (only when a change is meant to move
the numbers: say which and why in the commit). ``tests/test_golden_bench.py`` reruns the bench
and compares each frozen number by the rule of its kind (:mod:`fxst.measures.tolerance`).
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import pandas as pd

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
SUITE = ROOT / "tests" / "data" / "bench_tiny_suite.toml"
CONTROLLERS = "fixtc,stsmc,pid"
#: the columns that say which run a row is
KEYS = ("run_id", "task", "controller", "state", "plant_draw")
#: the columns compared as they are (strings, flags)
EXACT = ("status", "failure_kind", "converged", "saturated", "family")


def compared(column: str) -> bool:
    """Whether a numeric column is frozen: those :mod:`fxst.measures.tolerance` has a rule for
    by name (not its ``relative`` fallback), the run's cost and its parts among them."""
    from fxst.measures.tolerance import rule
    return rule(column) != "relative"


def bench_rows(out: Path) -> pd.DataFrame:
    """Run the bench into ``out`` and return its rows, ordered by ``run_id``."""
    subprocess.run([sys.executable, "-m", "fxst", "bench", "--suite", str(SUITE), "--controller",
                    CONTROLLERS, "--workers", "1", "--no-progress", "--out", str(out)],
                   check=True, capture_output=True, cwd=ROOT)
    frames = [pd.read_parquet(p) for p in sorted(out.rglob("*.parquet"))]
    return pd.concat(frames).sort_values("run_id").reset_index(drop=True)


def frozen(rows: pd.DataFrame) -> list[dict[str, Any]]:
    """The frozen part of each row (NaN as None)."""
    numeric = [c for c in rows.columns if c not in KEYS + EXACT
               and pd.api.types.is_float_dtype(rows[c]) and compared(c)]
    out = []
    for _, r in rows.iterrows():
        d: dict[str, Any] = {k: (r[k].item() if hasattr(r[k], "item") else r[k]) for k in KEYS}
        d.update({k: (None if pd.isna(r[k]) else r[k]) for k in EXACT})
        d.update({c: (None if pd.isna(r[c]) else float(r[c])) for c in numeric})
        out.append({k: (v.item() if hasattr(v, "item") else v) for k, v in d.items()})
    return out


def main() -> int:
    with tempfile.TemporaryDirectory() as tmp:
        rows = frozen(bench_rows(Path(tmp) / "bench"))
    (HERE / "bench_tiny.json").write_text(json.dumps(rows, indent=0) + "\n")
    print(f"{len(rows)} rows, {len(rows[0])} fields each")
    return 0


if __name__ == "__main__":
    sys.exit(main())
