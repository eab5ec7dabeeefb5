"""``fxst tune``: tune a controller's gains with an Optuna study, judged on held-out scenarios.

    fxst tune --controller stsmc --out results/tune-stsmc                  # 100 trials
    fxst tune --controller pid --trials 50 --workers 2 --objective cvar --out DIR
    fxst tune --controller ./mine.py:Mine --range k=1:100:log --out DIR    # a plug-in

The same command again resumes the study (``kill -9`` loses no trial); ``--trials`` more extends
it. See ``docs/tune.md``.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path
from typing import Any

from fxst.cli.common import gain_pair, name_list, positive_float, positive_int
from fxst.controllers import gain_ranges, get_controller
from fxst.controllers.params import GainRange, default_params
from fxst.controllers.plugins import canonical_spec
from fxst.errors import ControllerError, UsageError
from fxst.robots.catalog import find_entry

__all__ = ["add_parser", "tune_command", "config_from_args", "describe_objectives",
           "parse_range"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``fxst tune``."""
    from fxst.measures.cost import DEFAULT_EFFORT_WEIGHT

    p = sub.add_parser("tune", help="tune a controller's gains (Optuna), judged on held-out "
                       "scenarios", description="Tune the gains of a controller with an Optuna "
                       "study (TPE) over their declared ranges, resumable in DIR/study.db; "
                       "judge the best on a held-out set. Writes DIR/tuned.json (for fxst run "
                       "--gains-file), report.md, objective.png, summary.json.")
    p.add_argument("--controller", required=True, metavar="NAME|SPEC",
                   help="a controller name, package.module:Class or path/to/file.py:Class")
    p.add_argument("--robot", default="two_link", help="robot name or URDF (default two_link)")
    p.add_argument("--joints", type=name_list, help="joints to drive (the others locked)")
    p.add_argument("--out", required=True, metavar="DIR", help="study folder (new, or the same "
                   "study to resume)")
    p.add_argument("--trials", type=positive_int, default=100,
                   help="completed + pruned trials (default 100)")
    p.add_argument("--workers", type=positive_int, default=1,
                   help="worker processes sharing the study (default 1)")
    objective = p.add_argument("--objective", default="bench", metavar="NAME",
                               help="the objective (default bench)")
    p.defer_help(objective, describe_objectives)
    p.add_argument("--effort-weight", type=float, default=DEFAULT_EFFORT_WEIGHT,
                   help="bench: w on the unit-free effort of the run cost (default "
                   f"{DEFAULT_EFFORT_WEIGHT:g}, as the bench)")
    p.add_argument("--band", type=positive_float, default=0.1, metavar="RAD",
                   help="bench: a run whose final-window accuracy is above this on a joint "
                   "failed (default 0.1 rad, the suite's)")
    p.add_argument("--energy-weight", type=float, default=1e-8,
                   help="iae/cvar/itae: λ on Σ∫u²dt, rad/(N²·m²) (default 1e-8)")
    p.add_argument("--fail-penalty", type=positive_float, default=10.0,
                   help="iae/cvar/itae: a failed run costs this × ‖e0‖ × T (default 10)")
    p.add_argument("--tune", type=name_list, metavar="G1,G2",
                   help="the gains to search (default: every gain with a declared range)")
    p.add_argument("--range", action="append", type=gain_pair, metavar="NAME=LOW:HIGH[:log|lin]",
                   help="search range of a gain (repeatable; overrides the declared one)")
    p.add_argument("--gain", action="append", type=gain_pair, metavar="NAME=VALUE",
                   help="a gain fixed for every trial (repeatable)")
    p.add_argument("--duration", type=positive_float, default=2.0, help="run length, s "
                   "(default 2)")
    p.add_argument("--dt", type=positive_float, default=1e-4, help="plant step, s")
    p.add_argument("--control-period", type=positive_float, help="control period, s "
                   "(default dt)")
    p.add_argument("--train-count", type=positive_int, default=32,
                   help="training initial states per condition (default 32)")
    p.add_argument("--train-band", type=positive_float, default=0.3,
                   help="training initial errors in ±band, rad (default 0.3)")
    p.add_argument("--train-band-rad-s", type=float, default=0.1, metavar="RAD_S",
                   help="initial velocity errors in ±this, rad/s, both sets (default 0.1, as "
                   "the bench)")
    p.add_argument("--train-seed", type=int, default=0)
    p.add_argument("--train-conditions", default="1:1,0:0", metavar="P:D,...",
                   help="factors on the default perturbation:disturbance (default 1:1,0:0)")
    p.add_argument("--heldout-count", type=positive_int, default=64,
                   help="held-out initial states per condition (default 64)")
    p.add_argument("--heldout-band", type=positive_float,
                   help="held-out band, rad (default 2 × the training band; its states lie "
                   "outside the training box)")
    p.add_argument("--heldout-seed", type=int, help="default: training seed + 1000")
    p.add_argument("--heldout-conditions", default="2:2,random:0.2,random:0.2",
                   metavar="P:D|random:F,...", help="plants not trained on (default "
                   "2:2,random:0.2,random:0.2: twice the default perturbation and "
                   "disturbance, two random plants drawn from the held-out seed)")
    p.add_argument("--seed", type=int, default=0, help="the sampler's seed")
    p.add_argument("--sampler", default="tpe", metavar="tpe|cmaes")
    p.add_argument("--storage", metavar="URL", help="an Optuna RDB URL (e.g. "
                   "postgresql+psycopg://user@/db?host=/run/postgresql) shared by workers on "
                   "several machines (default: DIR/study.db, SQLite)")
    p.set_defaults(func=tune_command)


def describe_objectives() -> tuple[str, str]:
    """The ``--objective`` metavar and help: :data:`fxst.tune.OBJECTIVES` (imported only when
    ``fxst tune --help`` prints them)."""
    from fxst.tune import OBJECTIVES

    return ("|".join(OBJECTIVES),
            "; ".join(f"{k}: {v}" for k, v in OBJECTIVES.items()).replace("%", "%%")
            + " (default bench)")


def parse_range(name: str, text: str, default: Any, *, option: str = "--range"
                ) -> GainRange:
    """``"10:5000:log"`` → the :class:`GainRange` of gain ``name`` (scale ``log`` unless
    ``:lin``); UsageError naming ``option`` for anything else."""
    bits = text.split(":")
    scale = bits.pop() if len(bits) == 3 else "log"
    if len(bits) != 2 or scale not in ("log", "lin"):
        raise UsageError(f"{option} {name}={text!r} is not LOW:HIGH[:log|lin] (e.g. "
                         "10:5000:log)")
    try:
        low, high = float(bits[0]), float(bits[1])
    except ValueError:
        raise UsageError(f"{option} {name}={text!r}: LOW and HIGH must be numbers") from None
    return GainRange(name, low, high, scale == "log", default)


def _search(cls: type, tune: tuple[str, ...] | None, ranges: list[tuple[str, str]],
            fixed: dict[str, str]) -> tuple[GainRange, ...]:
    declared = gain_ranges(cls)
    params = default_params(cls)
    fields = {f.name for f in dataclasses.fields(params)}
    given: dict[str, GainRange] = {}
    for name, text in ranges:
        if name not in fields:
            raise ControllerError(f"--range: unknown gain {name!r}; accepted: "
                                  f"{', '.join(sorted(fields)) or '(none)'}")
        default = getattr(params, name)
        if isinstance(default, (bool, str)):
            raise ControllerError(f"--range {name}: {name}={default!r} is an option, not a "
                                  "numeric gain")
        given[name] = parse_range(name, text, default)
    names = list(tune) if tune else list(dict.fromkeys([*declared, *given]))
    out = []
    for name in names:
        if name in given:
            out.append(given[name])
        elif name in declared:
            out.append(declared[name])
        elif name in fields:
            raise ControllerError(f"gain {name!r} declares no search range; give one with "
                                  f"--range {name}=LOW:HIGH[:log|lin] (gains with a range: "
                                  f"{', '.join(declared) or '(none)'})")
        else:
            raise ControllerError(f"--tune: unknown gain {name!r}; accepted: "
                                  f"{', '.join(sorted(fields)) or '(none)'}")
        if name in fixed:
            raise UsageError(f"gain {name!r} is both fixed (--gain) and searched; drop one")
    return tuple(out)


def config_from_args(args: argparse.Namespace) -> Any:
    """The :class:`fxst.tune.TuneConfig` of the options (checked, nothing written)."""
    from fxst.tune import EvalSet, Objective, TuneConfig, parse_conditions

    objective = Objective(args.objective, args.energy_weight, args.fail_penalty,
                          effort_weight=args.effort_weight, band_rad=args.band)
    cls = get_controller(args.controller)
    fixed = dict(args.gain or ())
    search = _search(cls, args.tune, list(args.range or ()), fixed)
    robot = args.robot
    if find_entry(robot) is None and Path(robot).is_file():
        robot = str(Path(robot).resolve())
    train = EvalSet("train", args.train_band, args.train_count, args.train_seed,
                    parse_conditions(args.train_conditions, option="--train-conditions"),
                    args.train_band_rad_s)
    heldout = EvalSet("held-out", args.heldout_band or 2 * args.train_band,
                      args.heldout_count,
                      args.heldout_seed if args.heldout_seed is not None
                      else args.train_seed + 1000,
                      parse_conditions(args.heldout_conditions, option="--heldout-conditions"),
                      args.train_band_rad_s, args.train_band)
    return TuneConfig(controller=canonical_spec(args.controller), robot=robot, search=search,
                      train=train, heldout=heldout, objective=objective, joints=args.joints,
                      duration_s=args.duration, dt_s=args.dt,
                      control_period_s=args.control_period, fixed_gains=fixed,
                      trials=args.trials, seed=args.seed, sampler=args.sampler,
                      storage=args.storage)


def tune_command(args: argparse.Namespace) -> int:
    """Run or resume the study, print the judgement of the best gains beside the defaults."""
    from fxst.tune import tune

    config = config_from_args(args)

    def progress(trial: Any) -> None:
        value = f"{trial.value:.4g}" if trial.value is not None else "-"
        note = trial.user_attrs.get("pruned", "")
        sys.stderr.write(f"trial {trial.number}: {trial.state.name.lower()} {value}"
                         f"{' (' + note + ')' if note else ''}\n")

    result = tune(config, args.out, workers=args.workers, on_trial=progress)
    print(f"best: trial {result.best_trial} of {result.trials}; gains "
          + ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}"
                      for k, v in result.best_gains.items()))
    print(f"{'gains':8} {'set':9} {'objective':>10} {'failed':>7} {'converged':>9}")
    for j in result.judgements:
        print(f"{j.gains:8} {j.set_name:9} {j.value:10.4g} {j.fail_rate:7.1%} "
              f"{j.converged_rate:9.1%}")
    print(f"wrote {Path(args.out) / 'tuned.json'}, report.md, objective.png, summary.json")
    return 0
