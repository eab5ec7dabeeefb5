"""``fxst run``: simulate one scenario, print its metrics, optionally write a run directory."""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np

from fxst.cli.common import (
    RUN_TIMEOUT_HELP,
    float_list,
    gain_pair,
    name_list,
    positive_float,
    positive_int,
    run_timeout,
)
from fxst.cli.view import add_view_arguments
from fxst.errors import ScenarioError, UsageError
from fxst.loop.timeout import RunTimeout, time_limit
from fxst.plants.disturbance import zero as zero_disturbance
from fxst.plants.payload import payload_from_spec
from fxst.plants.perturbation import NO_PERTURBATION
from fxst.plants.perturbation import from_spec as perturbation_from_spec
from fxst.plants.sensors import SensorModel
from fxst.reference import Reference
from fxst.robots.catalog import find_entry, load_robot
from fxst.robots.joint_limits import reference_violations, with_sinusoids
from fxst.robots.robot import Robot, effort_limits
from fxst.rundir import metrics_json, prepare_out_dir, read_config, write_run
from fxst.scenario import PLANTS, ResolvedRun, Scenario, resolve, robot_defaults
from fxst.simulation import RunResult, simulate

__all__ = ["add_parser", "scenario_from_args", "print_metrics", "print_figures", "plant_lines",
           "saturates_by_default", "effort_limits_Nm", "PAPER_ARM"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``fxst run``."""
    p = sub.add_parser("run", help="simulate one scenario (default: the paper's section 5.1)",
                       description="Simulate one closed-loop run. With no options: the paper's "
                       "section 5.1 (Table 1 arm, perturbation and disturbance, xd = [sin 3t, "
                       "cos 3t], x0 = [1.5, 0.2], v0 = [0.1, 0.1], 5 s) with FixTC.")
    add_scenario_arguments(p)
    p.add_argument("--out", metavar="DIR", help="write trajectory.npz, metrics.json and "
                   "config.json to DIR")
    p.add_argument("--force", action="store_true", help="overwrite a run already in --out")
    p.add_argument("--json", action="store_true", help="print the metrics as JSON (as "
                   "metrics.json: status, failure, metrics, definitions)")
    p.add_argument("--view", action="store_true", help="then play the run in the browser "
                   "(meshcat on 127.0.0.1, as `fxst view`; Ctrl-C to stop); with --port, "
                   "--speed, --open")
    p.add_argument("--run-timeout", type=run_timeout, metavar="S",
                   help=RUN_TIMEOUT_HELP.format(default="none"))
    add_view_arguments(p, speed_default=None)
    p.set_defaults(func=run_command)


def add_scenario_arguments(p: argparse.ArgumentParser) -> None:
    """The options that define a scenario (shared with commands that simulate)."""
    _add_robot_arguments(p)
    _add_controller_arguments(p)
    _add_task_arguments(p)
    _add_plant_model_arguments(p)
    _add_sensor_arguments(p)
    _add_metric_arguments(p)
    _add_plant_part_arguments(p)


def _add_robot_arguments(p: argparse.ArgumentParser) -> None:
    """--config, --robot, --package-dir, --joints."""
    p.add_argument("--config", metavar="FILE", help="start from a run's config.json (or its "
                   "folder); the options below override it")
    p.add_argument("--robot", help="robot name or URDF path (default two_link)")
    p.add_argument("--package-dir", action="append", default=None, metavar="DIR",
                   help="folder for package:// meshes (repeatable)")
    p.add_argument("--joints", type=name_list, metavar="J1,J2,...",
                   help="the joints to drive, comma-separated; the others are locked at the "
                   "home configuration (default: all but gripper, finger and mimic joints)")


def _add_controller_arguments(p: argparse.ArgumentParser) -> None:
    """--controller, --gain, --gains-file."""
    p.add_argument("--controller", help="controller name (see `fxst controllers`; default "
                   "fixtc), or your own: package.module:Class or path/to/file.py:Class")
    p.add_argument("--gain", action="append", type=gain_pair, default=None, metavar="NAME=VALUE",
                   help="override a gain or option, e.g. ks1=300 or ks1=300,400 (repeatable)")
    p.add_argument("--gains-file", metavar="FILE", help="JSON object of gains")


def _add_task_arguments(p: argparse.ArgumentParser) -> None:
    """--family, the initial state, the horizon, the plant step and the control period."""
    p.add_argument("--family", metavar="NAME", help="a task family's reference, duration, "
                   "payload or push on this robot (docs/families.md): tracking, point_to_point, "
                   "cartesian_path (= line), circle, pick, push, speed (= speed2x), speed0.5x; "
                   "x0, v0 default to its start, at rest on the reference")
    p.add_argument("--x0", type=float_list, help="initial joint positions, rad, comma-separated")
    p.add_argument("--v0", type=float_list, help="initial joint velocities, rad/s")
    p.add_argument("--duration", type=positive_float, help="simulated time, s (default 5)")
    p.add_argument("--dt", type=positive_float, help="plant (RK4) step, s (default 1e-4)")
    p.add_argument("--control-period", type=positive_float,
                   help="control period, s, a whole multiple of --dt (default: equal to --dt, "
                   "as in fxst sweep; with --config, the file's unless it equals the file's "
                   "step and --dt changes that)")


def _add_plant_model_arguments(p: argparse.ArgumentParser) -> None:
    """The perturbation, the reference's sinusoids, the disturbance and the torque limit."""
    p.add_argument("--no-perturbation", action="store_true", help="true plant = nominal model")
    p.add_argument("--perturbation", metavar="SPEC",
                   help="link mass/inertia schedule of the true plant: none, table1, "
                   "sinusoidal[:P[:W]], constant:P, random:P[:SEED] (P a fraction or a "
                   "percentage: 0.05 or 5%%; default sinusoidal:0.05 for the n-DOF arms)")
    p.add_argument("--ref-amplitude", type=float_list, metavar="A",
                   help="reference sinusoid amplitude(s), rad (m for prismatic joints): one "
                   "value or one per joint")
    p.add_argument("--ref-frequency", type=float_list, metavar="W",
                   help="reference sinusoid frequency(ies), rad/s: one value or one per joint")
    p.add_argument("--no-disturbance", action="store_true", help="d(t) = 0")
    sat = p.add_mutually_exclusive_group()
    sat.add_argument("--saturate", action="store_true", default=None,
                     help="clip the torque at the URDF effort limits (time saturated is "
                     "reported); the default for an arm whose URDF has them, except the "
                     "paper's two_link (the paper's unlimited regime)")
    sat.add_argument("--no-saturate", dest="saturate", action="store_false", default=None,
                     help="no torque limit, whatever the URDF says")


def _add_sensor_arguments(p: argparse.ArgumentParser) -> None:
    """What the controller measures: encoder counts, noise on q and v, the noise's seed."""
    p.add_argument("--encoder-counts", type=int, metavar="COUNTS",
                   help="the controller sees q quantised to 2π/COUNTS rad (e.g. 65536)")
    p.add_argument("--q-noise", type=positive_float, metavar="RAD",
                   help="white noise on the measured q, standard deviation in rad")
    p.add_argument("--v-noise", type=positive_float, metavar="RAD_S",
                   help="white noise on the measured v, standard deviation in rad/s")
    p.add_argument("--sensor-seed", type=int, default=0, help="seed of the noise (default 0)")


def _add_metric_arguments(p: argparse.ArgumentParser) -> None:
    """--convergence-tol, --record-every."""
    p.add_argument("--convergence-tol", type=positive_float,
                   help="tolerance of the convergence time, rad (default 1e-3)")
    p.add_argument("--record-every", type=positive_int, metavar="K",
                   help="keep every K-th control tick of the trajectory (default 1); the "
                   "metrics are taken at every tick whatever K is")


def _add_plant_part_arguments(p: argparse.ArgumentParser) -> None:
    """The plant's own parts, in their own group of the help: friction, armature, payload,
    the actuator's delay and lag, the plant's dynamics and its URDF."""
    g = p.add_argument_group("the plant's own parts (the controller's model knows none of them; "
                             "docs/plants.md)")
    g.add_argument("--friction", metavar="SPEC",
                   help="joint friction -b v - F tanh(v/vs): none (default), urdf (the URDF's "
                        "<dynamics>), urdf*K, B,F (N·m·s/rad, N·m; one value or one per "
                        "joint joined by /), or gaz2019 (the Panda's friction identified by "
                        "Gaz et al. 2019)")
    g.add_argument("--friction-smoothing", type=positive_float, metavar="RAD_S",
                   help="velocity vs of the Coulomb term's tanh, rad/s (default 0.05)")
    g.add_argument("--nominal-friction", action="store_true", default=None,
                   help="the controller's nominal model knows the friction")
    g.add_argument("--armature", metavar="KGM2",
                   help="rotor inertia of every joint, kg·m² (one value or one per joint "
                        "joined by /; default none)")
    g.add_argument("--payload", metavar="MASS[@FRAME]",
                   help="a point mass (kg) fixed to FRAME (default: the end-effector)")
    g.add_argument("--delay", type=int, metavar="K",
                   help="actuator transport delay, whole control ticks (default 0)")
    g.add_argument("--actuator-bandwidth", type=float, metavar="HZ",
                   help="actuator first-order lag of this bandwidth, Hz (default none)")
    g.add_argument("--plant", choices=PLANTS,
                   help="pinocchio (default), mujoco (MuJoCo's forward dynamics, the loop's "
                        "RK4) or mujoco-native (MuJoCo's integrator, exact Coulomb friction); "
                        "MuJoCo needs the extra fxst[mujoco]")
    g.add_argument("--plant-urdf", metavar="PATH",
                   help="the plant's inertials from this URDF of the same kinematic tree (a "
                        ".urdf path, or panda_identified: the Panda identified by Gaz et al. "
                        "2019); the controller keeps --robot's; default: --robot's")


#: The initial state, timing, tolerance and recording options copied to a Scenario field as
#: given: (argparse destination, Scenario field).
SCENARIO_OPTION_FIELDS = (("x0", "x0"), ("v0", "v0"), ("duration", "duration_s"),
                          ("dt", "dt_s"), ("control_period", "control_period_s"),
                          ("convergence_tol", "convergence_tol_rad"),
                          ("record_every", "record_every"))
#: The plant's own parts copied as given: (argparse destination, Scenario field).
PLANT_PART_FIELDS = (("friction", "friction"), ("friction_smoothing", "friction_v_smooth_rad_s"),
                     ("armature", "armature"), ("delay", "actuator_delay_ticks"),
                     ("actuator_bandwidth", "actuator_bandwidth_hz"), ("plant", "plant"),
                     ("nominal_friction", "nominal_friction"), ("plant_urdf", "plant_urdf"))
#: The Scenario fields that belong to one robot: reset when the robot (or its joints) changes.
ROBOT_FIELDS = ("x0", "v0", "reference", "perturbation", "disturbance")


def scenario_from_args(args: argparse.Namespace) -> tuple[Scenario, Robot | None]:
    """The scenario the options describe (not yet resolved), and the robot when an option
    needed it loaded (else ``None``: :func:`fxst.scenario.resolve` loads it)."""
    s = read_config(args.config) if args.config is not None else Scenario()
    changes, new_robot = _robot_changes(args, s)
    changes.update(_controller_changes(args, s))
    changes.update(_option_changes(args, s))
    changes.update(_plant_changes(args))
    s = s.replace(**changes)
    robot: Robot | None = None  # loaded once, only when an option needs it before resolve
    if args.perturbation is not None or args.ref_amplitude or args.ref_frequency \
            or args.no_disturbance or args.family is not None:
        robot = load_robot(s.robot, s.package_dirs, s.joints)
        s = _with_robot_options(s, robot, args)
    if args.saturate is None and new_robot and not _paper_arm_name(s.robot):
        robot = robot or load_robot(s.robot, s.package_dirs, s.joints)
        s = s.replace(saturate=saturates_by_default(robot))
    return s, robot


def _robot_changes(args: argparse.Namespace, s: Scenario) -> tuple[dict, bool]:
    """The changes of --robot, --joints, --package-dir to ``s`` (the robot's own fields reset
    when the robot or its joints change), and whether the robot is new (not ``s``'s, so the
    saturation default applies to it)."""
    changes: dict = {}
    new_robot = args.config is None  # the saturation default applies to a robot not from --config
    if args.robot is not None:
        robot_arg = args.robot
        if find_entry(robot_arg) is None and Path(robot_arg).is_file():
            robot_arg = str(Path(robot_arg).resolve())  # config.json reruns from anywhere
        changes["robot"] = robot_arg
        new_robot = new_robot or robot_arg != s.robot
        if args.config is None or robot_arg != s.robot:
            changes.update(dict.fromkeys(ROBOT_FIELDS + ("joints",)))
    if args.joints is not None:
        changes["joints"] = args.joints
        new_robot = new_robot or args.joints != s.joints
        if args.config is not None and args.joints != s.joints:
            changes.update(dict.fromkeys(ROBOT_FIELDS))
    if args.package_dir:
        changes["package_dirs"] = tuple(str(Path(d).resolve()) for d in args.package_dir)
    return changes, new_robot


def _controller_changes(args: argparse.Namespace, s: Scenario) -> dict:
    """The changes of --controller, --gains-file, --gain to ``s`` (a new controller starts from
    no gains): the gains file's, then each --gain, over ``s``'s."""
    changes: dict = {}
    if args.controller is not None:
        changes["controller"] = args.controller
        if args.config is not None and args.controller != s.controller:
            changes["gains"] = {}
    gains = dict(changes.get("gains", s.gains))
    if args.gains_file:
        gains.update(_read_gains_file(args.gains_file))
    for name, value in args.gain or ():
        gains[name] = value
    changes["gains"] = gains
    return changes


def _read_gains_file(path: str) -> dict:
    """The JSON object of gains in ``path`` (UsageError, one line, for anything else)."""
    try:
        data = json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise UsageError(f"--gains-file {path!r} not found") from None
    except IsADirectoryError:
        raise UsageError(f"--gains-file {path!r} is a folder, not a JSON file") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise UsageError(f"--gains-file {path!r} is not JSON: {exc}") from None
    if not isinstance(data, dict):
        raise UsageError(f"--gains-file {path!r} must hold a JSON object of "
                         'gains, e.g. {"ks1": 300}')
    return data


def _option_changes(args: argparse.Namespace, s: Scenario) -> dict:
    """The changes of the initial state, horizon (s), step (s), control period (s), convergence
    tolerance (rad) and recording; a --config file's period that was its step follows --dt."""
    changes = {field: getattr(args, opt) for opt, field in SCENARIO_OPTION_FIELDS
               if getattr(args, opt) is not None}
    if args.dt is not None and args.control_period is None and args.config is not None \
            and s.control_period_s in (None, s.dt_s):
        changes["control_period_s"] = None  # the file's period was its step: follow --dt
    return changes


def _plant_changes(args: argparse.Namespace) -> dict:
    """The changes of the torque limit, the plant's own parts, the payload, the sensors and
    --no-perturbation (UsageError for a bad encoder count or a contradiction)."""
    changes: dict = {}
    if args.saturate is not None:
        changes["saturate"] = args.saturate
    changes.update({field: getattr(args, opt) for opt, field in PLANT_PART_FIELDS
                    if getattr(args, opt) is not None})
    if args.payload is not None:
        changes["payload"] = payload_from_spec(args.payload)
    if args.encoder_counts is not None or args.q_noise or args.v_noise:
        if args.encoder_counts is not None and args.encoder_counts < 1:
            raise UsageError(f"--encoder-counts {args.encoder_counts} must be a positive "
                             "number of counts per revolution")
        changes["sensors"] = SensorModel(args.encoder_counts or 0, args.q_noise or 0.0,
                                         args.v_noise or 0.0, args.sensor_seed)
    if args.no_perturbation:
        if args.perturbation is not None:
            raise UsageError("give --no-perturbation or --perturbation, not both")
        changes["perturbation"] = NO_PERTURBATION
    return changes


def _with_robot_options(s: Scenario, robot: Robot, args: argparse.Namespace) -> Scenario:
    """``s`` with the options that need the robot loaded: --family, --perturbation, the
    reference's sinusoids, --no-disturbance."""
    if args.family is not None:
        s = _with_family(s, robot, args)
    if args.perturbation is not None:
        s = s.replace(perturbation=perturbation_from_spec(args.perturbation, robot.joint_names))
    if args.ref_amplitude or args.ref_frequency:
        s = _with_sinusoids(s, robot, args)
    if args.no_disturbance:
        s = s.replace(disturbance=zero_disturbance(robot.nv))
    return s


def _with_sinusoids(s: Scenario, robot: Robot, args: argparse.Namespace) -> Scenario:
    """``s`` with its sinusoid reference's amplitudes (rad) and frequencies (rad/s) changed
    (UsageError for a reference of another kind); a warning for each joint limit it passes."""
    base = s.reference or robot_defaults(robot)["reference"]
    if not isinstance(base, Reference):
        raise UsageError("--ref-amplitude and --ref-frequency change the sinusoid "
                         "reference; this scenario's is of another kind (--family or "
                         "--config): drop them")
    reference = with_sinusoids(base, args.ref_amplitude, args.ref_frequency)
    s = s.replace(reference=reference)
    for msg in reference_violations(reference, robot.model, s.duration_s):
        sys.stderr.write(f"fxst run: warning: {msg}\n")
    return s


#: the paper's arm: no torque limit unless asked (its URDF's limits are fxst's, not the paper's)
PAPER_ARM = "two_link"


def _paper_arm_name(robot: str) -> bool:
    """``robot`` (a Scenario's) names the paper's arm, by name or by its URDF's path."""
    if robot == PAPER_ARM:
        return True
    from fxst.robots.robot import robots_dir

    paper = robots_dir() / PAPER_ARM / f"{PAPER_ARM}.urdf"
    return Path(robot).suffix == ".urdf" and Path(robot).resolve() == paper.resolve()


def effort_limits_Nm(robot: Robot) -> np.ndarray:
    """The URDF effort limits of ``robot``'s driven joints, N·m, ``(nv,)``: inf where the URDF
    sets none (a limit ≤ 0 or not finite, as :class:`fxst.plants.actuator.Saturation` reads it)."""
    lim = effort_limits(robot)
    return np.where(np.isfinite(lim) & (lim > 0), lim, np.inf)


def saturates_by_default(robot: Robot) -> bool:
    """``fxst run``'s default for ``--saturate``: clip where the URDF has effort limits (on any
    driven joint), as ``fxst bench`` does; never for the paper's arm (its unlimited regime)."""
    if robot.name == PAPER_ARM or _paper_arm_name(str(robot.urdf_path)):
        return False
    return bool(np.isfinite(effort_limits_Nm(robot)).any())


def plant_lines(run: ResolvedRun, *, saturate_given: bool | None) -> list[str]:
    """What the run's plant and actuator are, for the header of ``fxst run``: the dynamics, the
    perturbation and disturbance, the plant's own parts (friction, armature, payload, actuator
    delay and lag, torque noise), the sensors, and the torque limit (with where it came from:
    ``saturate_given`` the flag, None the default)."""
    s, robot = run.scenario, run.robot
    dyn = {"pinocchio": "Pinocchio ABA, RK4", "mujoco": "MuJoCo forward dynamics, RK4",
           "mujoco-native": "MuJoCo's own integrator"}.get(s.plant, s.plant)
    parts = [f"plant: {dyn}",
             "no perturbation (the nominal model)" if run.perturbation.is_zero else
             f"perturbation {run.perturbation.name}",
             "no disturbance" if run.disturbance.is_zero else
             f"disturbance {run.disturbance.name}"]
    extra = []
    if s.friction != "none":
        extra.append(f"friction {s.friction}" + (" (known to the controller)"
                                                 if s.nominal_friction else ""))
    if s.armature != "none":
        extra.append(f"armature {s.armature} kg·m²")
    if s.payload is not None:
        where = s.payload.frame or "the end-effector"
        extra.append(f"payload {s.payload.mass_kg:g} kg at {where}")
    if s.actuator_delay_ticks:
        extra.append(f"actuator delay {s.actuator_delay_ticks} tick(s)")
    if s.actuator_bandwidth_hz is not None and np.isfinite(s.actuator_bandwidth_hz):
        extra.append(f"actuator lag {s.actuator_bandwidth_hz:g} Hz")
    if s.torque_noise is not None:
        extra.append(f"torque noise σ_m {s.torque_noise.multiplicative:g}, "
                     f"{s.torque_noise.additive_Nm:g} N·m")
    parts += extra or ["no friction, armature, payload, actuator delay or lag"]
    sen = s.sensors
    if sen is None or (not sen.encoder_counts_per_rev and not sen.q_noise_rad
                       and not sen.v_noise_rad_s):
        parts.append("sensors: the true state")
    else:
        bits = [f"{sen.encoder_counts_per_rev} counts/rev"] if sen.encoder_counts_per_rev else []
        bits += [f"q noise {sen.q_noise_rad:g} rad"] if sen.q_noise_rad else []
        bits += [f"v noise {sen.v_noise_rad_s:g} rad/s"] if sen.v_noise_rad_s else []
        parts.append(f"sensors: {', '.join(bits)} (seed {sen.seed})")
    lim = effort_limits_Nm(robot)
    text = ", ".join(f"{x:g}" for x in lim)
    why = "--saturate" if saturate_given else "the default where the URDF has them; " \
        "--no-saturate for none"
    if s.saturate:
        torque = f"torque: clipped at the URDF effort limits ({text} N·m; {why})"
    elif not np.isfinite(lim).any():
        torque = "torque: not limited (the URDF sets no effort limit)"
    elif saturate_given is False:
        torque = f"torque: not limited (--no-saturate; the URDF's limits: {text} N·m)"
    else:
        paper = robot.name == PAPER_ARM or _paper_arm_name(str(robot.urdf_path))
        why = "the paper's unlimited regime" if paper else "as the --config file says"
        torque = f"torque: not limited ({why}; --saturate clips at the URDF's {text} N·m)"
    return [" · ".join(parts), torque]


def _with_family(s: Scenario, robot: Robot, args: argparse.Namespace) -> Scenario:
    """``s`` with the fields of the task family ``--family`` (ScenarioError, one line, for an
    unknown name): its reference built on the robot's sinusoids, its duration unless
    ``--duration``, and ``x0``, ``v0`` at its start unless given."""
    from fxst.families.registry import family_changes, family_task

    task = family_task(args.family)
    base = s.reference if isinstance(s.reference, Reference) else \
        robot_defaults(robot)["reference"]
    changes = family_changes(task, robot, base, s.duration_s)
    if args.duration is not None:
        changes.pop("duration_s", None)
    ref = changes.get("reference", base)
    th0, dth0, _ = ref(0.0)
    if args.x0 is None:
        changes["x0"] = tuple(float(x) for x in th0)
    if args.v0 is None:
        changes["v0"] = tuple(float(x) for x in dth0)
    return s.replace(reference=ref, **{k: v for k, v in changes.items() if k != "reference"})


def print_figures(result: RunResult, robot: Robot, family: str, file=None) -> None:
    """The end-effector figures of a family's run (``docs/families.md``), one line (to
    ``file``, default stdout); nothing for a family without figures."""
    import math

    from fxst.families.figures import run_figures
    from fxst.families.registry import family_task

    tr = result.trajectory
    figs = run_figures(family_task(family).family, result.scenario, robot.model, tr.t, tr.q,
                       tr.q_ref)
    shown = [f"{k} {v:.4g}" for k, v in figs.items() if not math.isnan(v)]
    if shown:
        print("end-effector: " + ", ".join(shown), file=file if file is not None else sys.stdout)


def print_metrics(result: RunResult, file=None, plant: list[str] | None = None) -> None:
    """A short table of the metrics, one row per joint (to ``file``, default stdout), after a
    header: the run, then the ``plant`` lines (:func:`plant_lines`) when given."""
    from tabulate import tabulate  # only when printing a table (~20 ms)

    file = file if file is not None else sys.stdout  # looked up now: stdout may be replaced
    m, s = result.metrics, result.scenario
    rows = []
    for i, joint in enumerate(result.trajectory.joint_names):
        rows.append([joint, m.convergence_time_s[i], m.accuracy_rad[i], m.iae_rad_s[i],
                     m.rmse_rad[i], m.max_abs_error_rad[i], m.energy_N2m2s[i],
                     m.peak_torque_Nm[i], m.total_variation_Nm[i], m.chattering_index_Nm[i]])
    rows.append(["‖e‖₂", "", "", m.iae_norm_rad_s, m.rmse_norm_rad, m.max_error_norm_rad,
                 "", "", "", ""])
    print(f"{s.robot} · {s.controller} · {s.duration_s:g} s · dt {s.dt_s:g} s · control "
          f"period {s.control_period_s:g} s · wall {result.wall_time_s:.2f} s", file=file)
    for line in plant or ():
        print(line, file=file)
    print(tabulate(rows, headers=["joint", f"conv. time (s, tol {m.convergence_tol_rad:g} rad)",
                                  f"accuracy (rad, last {m.accuracy_window_fraction:.0%})",
                                  "IAE ∫|e|dt (rad·s)", "RMSE (rad)", "max |e| (rad)",
                                  "energy ∫u²dt (N²m²s)", "peak |u| (N·m)", "TV Σ|Δu| (N·m)",
                                  "chattering (N·m)"], floatfmt=".4g"), file=file)
    print("ISE, ITAE and every definition: --json or metrics.json (docs/metrics.md)", file=file)
    if not result.ok:
        print(f"FAILED: {result.trajectory.failure}", file=file)


def check_view_options(args: argparse.Namespace) -> None:
    """``--port``, ``--speed``, ``--open`` only with ``--view``."""
    if args.view:
        return
    for opt, given in (("--port", args.port is not None), ("--speed", args.speed is not None),
                       ("--open", args.open)):
        if given:
            raise UsageError(f"{opt} is for the viewer; add --view (or use fxst view RUN_DIR)")


def check_sizes(scenario: Scenario, joint_names: tuple[str, ...], params: object = None) -> None:
    """Per-joint values fit the robot: the reference and disturbance (from --config) have one
    entry per joint, the perturbation names its joints, a per-joint gain has 1 or n values."""
    nv = len(joint_names)
    if scenario.reference is not None and scenario.reference.nv != nv:
        raise ScenarioError(f"the reference has {scenario.reference.nv} joints; the robot has "
                            f"{nv}, so give {nv} (or leave reference null for the default)")
    if scenario.disturbance is not None and len(scenario.disturbance.terms) != nv:
        raise ScenarioError(f"the disturbance has {len(scenario.disturbance.terms)} terms; the "
                            f"robot has {nv} joints, so give {nv} (or leave disturbance null)")
    if scenario.perturbation is not None:
        for lp in scenario.perturbation.links:
            if lp.joint not in joint_names:
                raise ScenarioError(f"the perturbation names joint {lp.joint!r}, which the robot "
                                    f"does not drive; its joints: {', '.join(joint_names)}")
    parsed = ({f.name: getattr(params, f.name) for f in dataclasses.fields(params)}
              if dataclasses.is_dataclass(params) else {})
    for name, value in parsed.items():
        if isinstance(value, tuple | list) and len(value) not in (1, nv):
            raise ScenarioError(f"gain {name}={list(value)} has {len(value)} values; the robot "
                                f"has {nv} joints, so give 1 or {nv}")


def run_command(args: argparse.Namespace) -> int:
    """``fxst run``."""
    check_view_options(args)
    scenario, loaded = scenario_from_args(args)
    run = resolve(scenario, loaded, check_record=True)  # loaded once, checked once
    scenario, robot = run.scenario, run.robot
    check_sizes(scenario, robot.joint_names, run.params)
    out_existed = args.out is not None and Path(args.out).exists()
    out = prepare_out_dir(args.out, args.force) if args.out is not None else None
    try:
        # a diverging run is reported as FAILED, not warned; a controller that does not return
        # within --run-timeout as FAILED (timed_out) too
        with np.errstate(all="ignore"), time_limit(args.run_timeout):
            result = simulate(run)
        if out is not None:
            write_run(result, out)
    except RunTimeout as exc:  # the limit passed in fxst's code: no result to show
        if out is not None and not out_existed:
            _remove_if_empty(out)
        sys.stderr.write(f"fxst run: FAILED (timed_out): the run did not finish: {exc} "
                         "(--run-timeout)\n")
        return 1
    except BaseException:
        if out is not None and not out_existed:
            _remove_if_empty(out)  # leave no empty run folder behind
        raise
    if args.json:
        print(metrics_json(result), end="")
    else:
        if robot.locked_joints:
            print(f"{robot.name}: {robot.nv} driven joints; locked at home: "
                  f"{', '.join(robot.locked_joints)}")
        print_metrics(result, plant=plant_lines(run, saturate_given=args.saturate))
        if args.family is not None:
            print_figures(result, robot, args.family)
    if out is not None:
        print(f"wrote {out}/trajectory.npz, metrics.json, config.json")
    if args.view:
        play_live(result, robot, port=args.port, speed=args.speed or 1.0, open_browser=args.open)
    return 0 if result.ok else 1


def play_live(result: RunResult, robot, *, port: int | None, speed: float,
              open_browser: bool) -> int:
    """Play a finished run in the live viewer (``fxst run --view``)."""
    from fxst.cli import view
    from fxst.viewer import motion_from_result

    return view.play_live(motion_from_result(result, robot), port, speed, open_browser,
                          prog="fxst run")


def _remove_if_empty(folder: Path) -> None:
    try:
        folder.rmdir()  # only an empty folder: a file in it keeps it
    except OSError:
        pass
