"""``fxst bench``: a versioned suite of tasks (robot × condition over seeded initial states),
scores against a reference controller with paired bootstrap CIs, a leaderboard (Markdown, one
offline HTML page, JSON), and comparison of bench folders of the same suite.

Modules: :mod:`~fxst.bench.tasks.suite` (the suite file, tasks, scenarios),
:mod:`~fxst.bench.verdict.scores` (per run, per task), :mod:`~fxst.bench.verdict.aggregate` (suite,
bootstrap),
:mod:`~fxst.bench.verdict.pairwise` (verdicts, ranks), :mod:`~fxst.bench.runs.store` (the resumable
output folder),
:mod:`~fxst.bench.runs.runner` (end to end; its options
:mod:`~fxst.bench.runs.options`), :mod:`~fxst.bench.board.leaderboard` (tables and
charts),
:mod:`~fxst.bench.pd_gravity` (the suites' name of the baseline regulator, the built-in
:mod:`fxst.controllers.pd_gravity`), :mod:`~fxst.bench.runs.tuned` (the tuned track),
:mod:`~fxst.bench.runs.replay`
(rerun any row of a sweep or bench exactly).
"""

from fxst.bench.runs.options import BenchOptions
from fxst.bench.runs.runner import BenchOutcome, run_bench
from fxst.bench.tasks.suite import BenchError, Suite, load_suite

__all__ = ["run_bench", "BenchOptions", "BenchOutcome", "load_suite", "Suite", "BenchError"]
