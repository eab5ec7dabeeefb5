"""The verdict's statistics, pure functions of the rows: run and task scores
(:mod:`~fxst.bench.verdict.scores`), the suite score and its bootstrap
(:mod:`~fxst.bench.verdict.aggregate`), pairwise verdicts and ranks
(:mod:`~fxst.bench.verdict.pairwise`); the rows read (:mod:`~fxst.bench.verdict.rows`), the
board's numbers built from them (:mod:`~fxst.bench.verdict.board`, into the dataclasses of
:mod:`~fxst.bench.verdict.data`), per task family (:mod:`~fxst.bench.verdict.families`) and
the robustness ladders' (:mod:`~fxst.bench.verdict.ladders`)."""
