"""The bench's runs: chunks simulated into rows (:mod:`~fxst.bench.runs.runner`), the resumable
output folder (:mod:`~fxst.bench.runs.store`), the tuned track (:mod:`~fxst.bench.runs.tuned`)
and the replay of any row (:mod:`~fxst.bench.runs.replay`)."""
