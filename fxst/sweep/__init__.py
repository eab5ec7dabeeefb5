"""Sweeps at scale: many runs of the batched engine, from a spec, into resumable Parquet.

>>> from fxst.sweep import SweepSpec, run_sweep, read_runs        # doctest: +SKIP
>>> spec = SweepSpec.from_dict({"duration": 1.0, "x0": {"sample": "uniform", "count": 64,
...                             "low": [-2, -2.5], "high": [2, 2.5], "seed": 0}})
>>> run_sweep(spec, "results/ic-sweep")                               # doctest: +SKIP
>>> read_runs("results/ic-sweep")                                     # doctest: +SKIP

Modules: :mod:`~fxst.sweep.spec` (axes, size cap, expansion, chunks),
:mod:`~fxst.sweep.sampling` (grid / uniform / Latin hypercube), :mod:`~fxst.sweep.batch` (the
batched engine on scenarios), :mod:`~fxst.sweep.store` (the output folder, its lock),
:mod:`~fxst.sweep.execute` (supervised local processes, Dask), :mod:`~fxst.sweep.runner` (end
to end), :mod:`~fxst.sweep.report` (summary and plot).
"""

from fxst.sweep.batch import BatchResult, simulate_batch
from fxst.sweep.runner import SweepOutcome, run_sweep
from fxst.sweep.spec import MAX_RUNS, SweepError, SweepSpec, count_runs, load_spec, plan
from fxst.sweep.store import read_runs

__all__ = ["SweepSpec", "SweepError", "load_spec", "plan", "count_runs", "MAX_RUNS",
           "run_sweep", "SweepOutcome", "simulate_batch", "BatchResult", "read_runs"]
