"""Every notebook in ``notebooks/`` runs top to bottom without an error (nbclient).

Each notebook runs in an empty temporary folder (whatever it writes stays out of the checkout),
with the installed ``fxst``. The cell timeout (600 s) only guards against a hung kernel; the
issue's budget of 3 minutes a notebook is measured by ``benchmarks/bench_notebooks.py``.
"""

from __future__ import annotations

import time
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

#: notebooks that must draw at least one figure
FIGURES = ("quickstart.ipynb", "your_controller.ipynb")
NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("*.ipynb"))


def test_the_notebooks_of_the_issue_are_there():
    names = {p.name for p in NOTEBOOKS}
    assert {"quickstart.ipynb", "your_controller.ipynb"} <= names, names


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs(path, tmp_path):
    nb = nbformat.read(path, as_version=4)
    client = NotebookClient(nb, timeout=600, kernel_name="python3",
                            resources={"metadata": {"path": str(tmp_path)}})
    t0 = time.perf_counter()
    client.execute()  # raises CellExecutionError, naming the cell, on the first error
    print(f"{path.name}: {time.perf_counter() - t0:.1f} s")
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
              if o.get("output_type") == "error"]
    assert not errors
    if path.name not in FIGURES:
        return
    assert any(o.get("output_type") == "display_data" and "image/png" in o.get("data", {})
               for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])), \
        f"{path.name} draws no figure"
