"""``fxst tune``: the same tuning effort for every controller — an Optuna study over the gains'
declared ranges (:func:`fxst.controllers.gain_ranges`), judged on held-out scenarios.

:func:`tune` runs (or resumes) the study of ``DIR`` with ``workers`` processes, then evaluates the
best gains and the defaults on the training and the held-out set and writes ``DIR/tuned.json``,
``report.md``, ``objective.png``, ``summary.json``. See :mod:`fxst.tune.study` (trials, pruning,
resume), :mod:`fxst.tune.objective`, :mod:`fxst.tune.sets`, and ``docs/tune.md``.
"""

from __future__ import annotations

import json
import math
import multiprocessing
from collections.abc import Callable
from pathlib import Path
from typing import Any

from fxst.errors import OutDirError, TuneError
from fxst.rundir import atomic_write_text
from fxst.tune.objective import OBJECTIVES, Objective
from fxst.tune.report import TUNE_FILES, Judgement, TuneResult, set_row, write_outputs
from fxst.tune.sets import Condition, EvalSet, parse_conditions
from fxst.tune.study import (
    TuneConfig,
    base_run,
    completed_trials,
    config_path,
    evaluate,
    open_storage,
    open_study,
    run_worker,
)

__all__ = ["tune", "TuneConfig", "TuneResult", "Judgement", "EvalSet", "Condition", "Objective",
           "OBJECTIVES", "parse_conditions", "prepare_study_dir", "judge", "TUNE_FILES"]


def prepare_study_dir(out_dir: Path, config: TuneConfig) -> Path:
    """Create ``DIR`` with ``tune.json``, or check that an existing study is this one.

    A rerun may change ``trials`` (to extend a study); anything else is refused.

    Raises:
        OutDirError: ``DIR`` is a file, holds other files but no study, or holds another study.
    """
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise OutDirError(f"--out {str(out_dir)!r} is a file, not a folder")
    path = config_path(out)
    new = config.to_dict()
    if path.exists():
        old = json.loads(path.read_text())
        a = {k: v for k, v in old.items() if k != "trials"}
        b = {k: v for k, v in json.loads(json.dumps(new)).items() if k != "trials"}
        if a != b:
            diff = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
            raise OutDirError(f"--out {str(out_dir)!r} holds another study (it differs in "
                              f"{', '.join(diff)}); rerun it with the same options, or choose "
                              "another folder")
    elif out.is_dir() and any(p for p in out.iterdir() if not p.name.startswith(".")):
        raise OutDirError(f"--out {str(out_dir)!r} is not empty and holds no study; choose an "
                          "empty or new folder")
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, json.dumps(new, indent=2) + "\n")
    return out


def judge(config: TuneConfig, gains: dict[str, Any], label: str, *, base: Any = None,
          sets: tuple[str, ...] = ("train", "held-out")) -> list[Judgement]:
    """``gains`` evaluated on the training and/or the held-out set."""
    base = base or base_run(config)
    out = []
    for name in sets:
        evalset = config.train if name == "train" else config.heldout
        out.append(set_row(label, name, evaluate(config, base, gains, evalset)))
    return out


def _checkpoints(history: list[tuple[int, str, float]], best: int, k: int = 3) -> list[int]:
    """Up to ``k`` best-so-far trial numbers, spread over the study, ending at ``best``."""
    improving, cur = [], math.inf
    for n, state, v in history:
        if state == "COMPLETE" and v < cur:
            cur = v
            improving.append(n)
    if not improving:
        return []
    if len(improving) <= k:
        return improving
    idx = sorted({round(i * (len(improving) - 1) / (k - 1)) for i in range(k)})
    return [improving[i] for i in idx]


def tune(config: TuneConfig, out_dir: str | Path, *, workers: int = 1, threads: int | None = 1,
         on_trial: Callable[[Any], None] | None = None) -> TuneResult:
    """Run (or resume) the study of ``out_dir`` and write its outputs.

    Args:
        workers: worker processes sharing the study (1: in this process).
        threads: OpenMP threads per batch in each worker.
        on_trial: called with each trial this process finishes.
    Raises:
        OutDirError: ``out_dir`` holds another study (nothing is written).
        TuneError: every trial failed on the training set (no gains; nothing but the study
            itself is written).
    """
    base = base_run(config)  # checks the scenario and the controller before anything is written
    if config.storage is not None:
        open_storage(Path(out_dir), config.storage)  # a database that cannot be opened, too
    out = prepare_study_dir(Path(out_dir), config)
    if workers > 1:
        ctx = multiprocessing.get_context("spawn")
        events = [ctx.Event() for _ in range(1, workers)]
        procs = [ctx.Process(target=run_worker, args=(out, i),
                             kwargs={"threads": threads, "ready": ev})
                 for i, ev in zip(range(1, workers), events, strict=True)]
        for p in procs:
            p.start()
        try:
            for p, ev in zip(procs, events, strict=True):  # start together (spawn takes ~s)
                while not ev.wait(0.5) and p.is_alive():
                    pass
            run_worker(out, 0, threads=threads, on_trial=on_trial)
        finally:
            for p in procs:
                p.join()
        bad = [p.exitcode for p in procs if p.exitcode != 0]
        if bad:
            raise RuntimeError(f"tuning worker processes exited with status {bad}")
    else:
        run_worker(out, 0, threads=threads, on_trial=on_trial)
    study = open_study(out, config)
    done = completed_trials(study)
    history = [(t.number, t.state.name, float(t.value) if t.value is not None else
                (float(t.intermediate_values[max(t.intermediate_values)])
                 if t.intermediate_values else float("nan"))) for t in done]
    complete = [t for t in done if t.state.name == "COMPLETE"
                and t.user_attrs.get("failed_runs", 0) < t.user_attrs.get("runs", 1)]
    if not complete:
        raise TuneError(f"every one of the {len(done)} trials failed on the training set "
                        f"({config.train.runs} runs: every run diverged or was pruned); no gains "
                        "to write. Narrow the ranges (--range), shorten dt, or check the "
                        "controller")
    best = min(complete, key=lambda t: (t.value, t.number))
    gains = dict(config.fixed_gains)
    gains.update(best.params)
    defaults = config.default_gains(base)
    judgements = judge(config, defaults, "default", base=base)
    judgements += judge(config, gains, "tuned", base=base)
    checkpoints = []
    by_number = {t.number: t for t in done}
    for n in _checkpoints(history, best.number):
        if n == best.number:
            ho = judgements[-1].value
        else:
            g = dict(config.fixed_gains)
            g.update(by_number[n].params)
            ho = judge(config, g, f"trial {n}", base=base, sets=("held-out",))[0].value
        checkpoints.append((n, float(by_number[n].value), float(ho)))
    result = TuneResult(gains, defaults, best.number, len(done), tuple(judgements),
                        tuple(history), tuple(checkpoints))
    write_outputs(out, config, result)
    return result
