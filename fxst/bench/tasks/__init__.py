"""What the bench runs: the suite file and its tasks (:mod:`~fxst.bench.tasks.suite`,
``suite.toml``), the robustness ladders (:mod:`~fxst.bench.tasks.ladders`) and the suite
file's key reader (:mod:`~fxst.bench.tasks.tables`) and the scoring version
(:mod:`~fxst.bench.tasks.version`, part of every suite hash)."""
