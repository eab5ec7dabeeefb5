"""Run a benchmark script as it was at another git revision, beside today's, in the same run.

``python benchmarks/against.py REV benchmarks/bench_loop.py [args...]`` extracts the tree of
``REV`` (``git archive``) into a temporary folder and runs that revision's copy of the script
with that tree first on ``PYTHONPATH``, then today's script, alternating ``--rounds`` times so
that a change in the machine's load falls on both; it prints both outputs with their load
averages. The baseline of the ratios that a benchmark prints is thus measured minutes, not
sessions, apart.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def extract(rev: str, dest: Path) -> None:
    """The tree of ``rev`` into ``dest``."""
    data = subprocess.run(["git", "-C", str(ROOT), "archive", "--format=tar", rev],
                          capture_output=True, check=True).stdout
    tar_path = dest / "tree.tar"
    tar_path.write_bytes(data)
    with tarfile.open(tar_path) as tar:
        tar.extractall(dest / "tree", filter="data")


def run(root: Path, script: str, args: list[str]) -> str:
    """The output of ``root/script args`` with ``root`` first on PYTHONPATH."""
    env = {**os.environ, "PYTHONPATH": str(root)}
    out = subprocess.run([sys.executable, str(root / script), *args], env=env,
                         capture_output=True, text=True, check=False)
    return (out.stdout + out.stderr).strip()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rev", help="the baseline revision (a commit, tag or branch)")
    ap.add_argument("script", help="the benchmark, relative to the repository root")
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("args", nargs=argparse.REMAINDER)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        extract(a.rev, Path(tmp))
        old_root = Path(tmp) / "tree"
        for i in range(a.rounds):
            for label, root in ((f"{a.rev} (before)", old_root), ("working tree (after)", ROOT)):
                load = os.getloadavg()[0]
                print(f"=== round {i + 1}: {label}, load average {load:.2f}")
                print(run(root, a.script, a.args))


if __name__ == "__main__":
    main()
