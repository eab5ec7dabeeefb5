"""What is measured of a run: the metrics of a recorded trajectory (:mod:`~fxst.measures.metrics`),
the same accumulated tick by tick over a batch (:mod:`~fxst.measures.running_metrics`), the
unit-free run cost (:mod:`~fxst.measures.cost`) and the rule comparing numbers from another
machine (:mod:`~fxst.measures.tolerance`)."""
