"""The verdict's statistics, pure functions of the rows: run and task scores
(:mod:`~fxst.bench.verdict.scores`), the suite score and its bootstrap
(:mod:`~fxst.bench.verdict.aggregate`), pairwise verdicts and ranks
(:mod:`~fxst.bench.verdict.pairwise`)."""
