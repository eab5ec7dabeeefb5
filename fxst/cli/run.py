"""``fxst run``: simulate one scenario, print its metrics, optionally write a run directory."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from tabulate import tabulate

from fxst.catalog import find_entry
from fxst.cli import UsageError
from fxst.cli.common import float_list, gain_pair, name_list, positive_float
from fxst.disturbance import zero as zero_disturbance
from fxst.joint_limits import reference_violations, with_sinusoids
from fxst.payload import payload_from_spec
from fxst.perturbation import NO_PERTURBATION
from fxst.perturbation import from_spec as perturbation_from_spec
from fxst.robot import load_robot
from fxst.rundir import prepare_out_dir, read_config, write_run
from fxst.scenario import PLANTS, Scenario, resolve, robot_defaults
from fxst.sensors import SensorModel
from fxst.simulation import RunResult, simulate

__all__ = ["add_parser", "scenario_from_args", "print_metrics"]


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
    p.add_argument("--json", action="store_true", help="print the metrics as JSON")
    p.add_argument("--view", action="store_true", help="then play the run in the browser "
                   "(meshcat on 127.0.0.1, as `fxst view`; Ctrl-C to stop)")
    p.set_defaults(func=run_command)


def add_scenario_arguments(p: argparse.ArgumentParser) -> None:
    """The options that define a scenario (shared with commands that simulate)."""
    p.add_argument("--config", metavar="FILE", help="start from a run's config.json (or its "
                   "folder); the options below override it")
    p.add_argument("--robot", help="robot name or URDF path (default two_link)")
    p.add_argument("--package-dir", action="append", default=None, metavar="DIR",
                   help="folder for package:// meshes (repeatable)")
    p.add_argument("--joints", type=name_list, metavar="J1,J2,...",
                   help="the joints to drive, comma-separated; the others are locked at the "
                   "home configuration (default: all but gripper, finger and mimic joints)")
    p.add_argument("--controller", help="controller name (see `fxst controllers`; default "
                   "fixtc), or your own: package.module:Class or path/to/file.py:Class")
    p.add_argument("--gain", action="append", type=gain_pair, default=None, metavar="NAME=VALUE",
                   help="override a gain or option, e.g. ks1=300 or ks1=300,400 (repeatable)")
    p.add_argument("--gains-file", metavar="FILE", help="JSON object of gains")
    p.add_argument("--x0", type=float_list, help="initial joint positions, rad, comma-separated")
    p.add_argument("--v0", type=float_list, help="initial joint velocities, rad/s")
    p.add_argument("--duration", type=positive_float, help="simulated time, s (default 5)")
    p.add_argument("--dt", type=positive_float, help="plant (RK4) step, s (default 1e-4)")
    p.add_argument("--control-period", type=positive_float,
                   help="control period, s, a whole multiple of --dt (default 1e-4)")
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
    p.add_argument("--saturate", action="store_true", default=None,
                   help="clip the torque at the URDF effort limits (time saturated is reported)")
    p.add_argument("--encoder-counts", type=int, metavar="COUNTS",
                   help="the controller sees q quantised to 2π/COUNTS rad (e.g. 65536)")
    p.add_argument("--q-noise", type=positive_float, metavar="RAD",
                   help="white noise on the measured q, standard deviation in rad")
    p.add_argument("--v-noise", type=positive_float, metavar="RAD_S",
                   help="white noise on the measured v, standard deviation in rad/s")
    p.add_argument("--sensor-seed", type=int, default=0, help="seed of the noise (default 0)")
    p.add_argument("--convergence-tol", type=positive_float,
                   help="tolerance of the convergence time, rad (default 1e-3)")
    g = p.add_argument_group("the plant's own parts (the controller's model knows none of them; "
                             "docs/plants.md)")
    g.add_argument("--friction", metavar="SPEC",
                   help="joint friction -b v - F tanh(v/vs): none (default), urdf (the URDF's "
                        "<dynamics>), urdf*K, or B,F (N·m·s/rad, N·m; one value or one per "
                        "joint joined by /)")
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


def scenario_from_args(args: argparse.Namespace) -> Scenario:
    """The scenario the options describe (not yet resolved against the robot)."""
    s = read_config(args.config) if args.config else Scenario()
    changes: dict = {}
    if args.robot is not None:
        robot_arg = args.robot
        if find_entry(robot_arg) is None and Path(robot_arg).is_file():
            robot_arg = str(Path(robot_arg).resolve())  # config.json reruns from anywhere
        changes["robot"] = robot_arg
        if args.config is None or robot_arg != s.robot:
            changes.update(x0=None, v0=None, reference=None, perturbation=None,
                           disturbance=None, joints=None)
    if args.joints is not None:
        changes["joints"] = args.joints
        if args.config is not None and args.joints != s.joints:
            changes.update(x0=None, v0=None, reference=None, perturbation=None,
                           disturbance=None)
    if args.package_dir:
        changes["package_dirs"] = tuple(str(Path(d).resolve()) for d in args.package_dir)
    if args.controller is not None:
        changes["controller"] = args.controller
        if args.config is not None and args.controller != s.controller:
            changes["gains"] = {}
    gains = dict(changes.get("gains", s.gains))
    if args.gains_file:
        try:
            data = json.loads(Path(args.gains_file).read_text())
        except FileNotFoundError:
            raise ValueError(f"gains file not found: {args.gains_file!r}") from None
        except json.JSONDecodeError as exc:
            raise ValueError(f"gains file {args.gains_file!r} is not JSON: {exc}") from None
        if not isinstance(data, dict):
            raise ValueError(f"gains file {args.gains_file!r} must hold a JSON object")
        gains.update(data)
    for name, value in args.gain or ():
        gains[name] = value
    changes["gains"] = gains
    for opt, field in (("x0", "x0"), ("v0", "v0"), ("duration", "duration_s"), ("dt", "dt_s"),
                       ("control_period", "control_period_s"),
                       ("convergence_tol", "convergence_tol_rad")):
        if getattr(args, opt) is not None:
            changes[field] = getattr(args, opt)
    if args.saturate:
        changes["saturate"] = True
    for opt, field in (("friction", "friction"), ("friction_smoothing", "friction_v_smooth_rad_s"),
                       ("armature", "armature"), ("delay", "actuator_delay_ticks"),
                       ("actuator_bandwidth", "actuator_bandwidth_hz"), ("plant", "plant"),
                       ("nominal_friction", "nominal_friction")):
        if getattr(args, opt) is not None:
            changes[field] = getattr(args, opt)
    if args.payload is not None:
        changes["payload"] = payload_from_spec(args.payload)
    if args.encoder_counts is not None or args.q_noise or args.v_noise:
        if args.encoder_counts is not None and args.encoder_counts < 1:
            raise ValueError(f"--encoder-counts {args.encoder_counts} must be a positive "
                             "number of counts per revolution")
        changes["sensors"] = SensorModel(args.encoder_counts or 0, args.q_noise or 0.0,
                                         args.v_noise or 0.0, args.sensor_seed)
    if args.no_perturbation:
        if args.perturbation is not None:
            raise UsageError("give --no-perturbation or --perturbation, not both")
        changes["perturbation"] = NO_PERTURBATION
    s = s.replace(**changes)
    if args.perturbation is not None or args.ref_amplitude or args.ref_frequency:
        robot = load_robot(s.robot, s.package_dirs, s.joints)
        if args.perturbation is not None:
            s = s.replace(perturbation=perturbation_from_spec(args.perturbation,
                                                              robot.joint_names))
        if args.ref_amplitude or args.ref_frequency:
            base = s.reference or robot_defaults(robot)["reference"]
            s = s.replace(reference=with_sinusoids(base, args.ref_amplitude,
                                                   args.ref_frequency))
            for msg in reference_violations(s.reference, robot.model, s.duration_s):
                sys.stderr.write(f"fxst run: warning: {msg}\n")
    if args.no_disturbance:
        s = s.replace(disturbance=None)
        robot = resolve(s).robot
        s = s.replace(disturbance=zero_disturbance(robot.nv))
    return s


def print_metrics(result: RunResult, file=None) -> None:
    """A short table of the metrics, one row per joint (to ``file``, default stdout)."""
    file = file if file is not None else sys.stdout  # looked up now: stdout may be replaced
    m, s = result.metrics, result.scenario
    rows = []
    for i, joint in enumerate(result.trajectory.joint_names):
        rows.append([joint, m.convergence_time_s[i], m.accuracy_rad[i], m.energy_N2m2s[i],
                     m.peak_torque_Nm[i], m.chattering_index_Nm[i]])
    print(f"{s.robot} · {s.controller} · {s.duration_s:g} s · dt {s.dt_s:g} s · control "
          f"period {s.control_period_s:g} s · wall {result.wall_time_s:.2f} s", file=file)
    print(tabulate(rows, headers=["joint", f"conv. time (s, tol {m.convergence_tol_rad:g} rad)",
                                  f"accuracy (rad, last {m.accuracy_window_fraction:.0%})",
                                  "energy ∫u²dt (N²m²s)", "peak |u| (N·m)",
                                  "chattering (N·m)"], floatfmt=".4g"), file=file)
    if not result.ok:
        print(f"FAILED: {result.trajectory.failure}", file=file)


def run_command(args: argparse.Namespace) -> int:
    """``fxst run``."""
    scenario = scenario_from_args(args)
    run = resolve(scenario)
    scenario, robot = run.scenario, run.robot
    out = prepare_out_dir(args.out, args.force) if args.out else None
    result = simulate(scenario, robot)
    if args.json:
        print(json.dumps(result.metrics.to_dict(), indent=2))
    else:
        if robot.locked_joints:
            print(f"{robot.name}: {robot.nv} driven joints; locked at home: "
                  f"{', '.join(robot.locked_joints)}")
        print_metrics(result)
    if out is not None:
        write_run(result, out)
        print(f"wrote {out}/trajectory.npz, metrics.json, config.json")
    if args.view:
        from fxst.cli.view import play_live
        from fxst.viewer import motion_from_result

        play_live(motion_from_result(result, robot), port=None, speed=1.0)
    return 0 if result.ok else 1
