"""Wall time of each notebook in ``notebooks/``, executed top to bottom (nbclient), against the
budget of 3 minutes a notebook.

    python benchmarks/bench_notebooks.py [notebooks/quickstart.ipynb ...]

Each runs in an empty temporary folder, as ``tests/test_notebooks.py`` runs them. Prints one
line per notebook and the machine's load (timings are noisy on a busy machine).
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

import nbformat
from nbclient import NotebookClient

BUDGET_S = 180.0


def main(argv: list[str]) -> int:
    root = Path(__file__).resolve().parents[1]
    paths = [Path(a) for a in argv] or sorted((root / "notebooks").glob("*.ipynb"))
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    over = 0
    for path in paths:
        nb = nbformat.read(path, as_version=4)
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            NotebookClient(nb, timeout=600, kernel_name="python3",
                           resources={"metadata": {"path": tmp}}).execute()
            wall = time.perf_counter() - t0
        over += wall > BUDGET_S
        print(f"{path.name:32s} {wall:7.1f} s   (budget {BUDGET_S:.0f} s"
              f"{', OVER' if wall > BUDGET_S else ''})")
    return 1 if over else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
