"""``fxst bench``: a versioned suite of tasks (robot × condition over seeded initial states),
scores with bootstrap CIs normalised between two reference controllers, a leaderboard (Markdown
and one offline HTML page), and comparison of bench folders of the same suite.

Modules: :mod:`~fxst.bench.suite` (the suite file, tasks, scenarios), :mod:`~fxst.bench.scores`
(per run, per task, suite, margins), :mod:`~fxst.bench.store` (the resumable output folder),
:mod:`~fxst.bench.runner` (end to end), :mod:`~fxst.bench.leaderboard` (tables and charts),
:mod:`~fxst.bench.pd_gravity` (the 0-point reference controller), :mod:`~fxst.bench.replay`
(rerun any row of a sweep or bench exactly).
"""

from fxst.bench.runner import BenchOutcome, run_bench
from fxst.bench.suite import BenchError, Suite, load_suite

__all__ = ["run_bench", "BenchOutcome", "load_suite", "Suite", "BenchError"]
