"""Sweeps at scale: many runs of the batched engine, from a spec, into resumable Parquet.

>>> from fxst.sweep import SweepOptions, SweepSpec, run_sweep, read_runs  # doctest: +SKIP
>>> spec = SweepSpec.from_dict({"duration": 1.0, "x0": {"sample": "uniform", "count": 64,
...                             "low": [-2, -2.5], "high": [2, 2.5], "seed": 0}})
>>> run_sweep(spec, "results/ic-sweep", SweepOptions(workers=2))      # doctest: +SKIP
>>> read_runs("results/ic-sweep")                                     # doctest: +SKIP

Modules: :mod:`~fxst.sweep.spec` (axes, size cap, expansion, chunks),
:mod:`~fxst.sweep.sampling` (grid / uniform / Latin hypercube), :mod:`~fxst.sweep.batch` (the
batched engine on scenarios), :mod:`~fxst.sweep.store` (the output folder, its lock),
:mod:`~fxst.sweep.execute` (supervised local processes, Dask), :mod:`~fxst.sweep.options`
(how a sweep is run), :mod:`~fxst.sweep.runner` (end to end), :mod:`~fxst.sweep.report`
(summary and plot).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from fxst.sweep.batch import BatchResult, simulate_batch
    from fxst.sweep.options import SweepOptions
    from fxst.sweep.runner import SweepOutcome, run_sweep
    from fxst.sweep.spec import MAX_RUNS, SweepError, SweepSpec, count_runs, load_spec, plan
    from fxst.sweep.store import read_runs

__all__ = ["SweepSpec", "SweepError", "load_spec", "plan", "count_runs", "MAX_RUNS",
           "run_sweep", "SweepOptions", "SweepOutcome", "simulate_batch", "BatchResult",
           "read_runs"]

#: where each name of :data:`__all__` lives: imported on first use, so that importing one
#: module of the package (``fxst.sweep.batch``) does not import the others' pyarrow and tqdm
_HOMES = {"BatchResult": "batch", "simulate_batch": "batch", "SweepOutcome": "runner",
          "run_sweep": "runner", "SweepOptions": "options", "MAX_RUNS": "spec",
          "SweepError": "spec", "SweepSpec": "spec", "count_runs": "spec", "load_spec": "spec",
          "plan": "spec", "read_runs": "store"}


def __getattr__(name: str) -> Any:
    """The names of :data:`__all__`, from their modules (PEP 562)."""
    if name in _HOMES:
        return getattr(importlib.import_module(f"fxst.sweep.{_HOMES[name]}"), name)
    raise AttributeError(f"module 'fxst.sweep' has no attribute {name!r}")
