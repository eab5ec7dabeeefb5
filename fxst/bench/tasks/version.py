"""The version of the bench's scoring (the definitions of :mod:`fxst.bench.verdict.scores`,
:mod:`fxst.bench.verdict.aggregate` and :mod:`fxst.bench.verdict.pairwise`): part of every suite
hash (:func:`fxst.bench.tasks.suite.suite_hash`), written into leaderboard.json.

A change to how rows become scores (the run cost, the failure kinds, the task score, the
aggregate) bumps it, so that folders scored differently are never ranked together.
"""

from __future__ import annotations

__all__ = ["SCORING_VERSION"]

#: the scoring version (a string: compared, never ordered)
SCORING_VERSION = "3"
