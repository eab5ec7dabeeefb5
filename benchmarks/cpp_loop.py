"""The C++ loop of ``benchmarks/cpp/fixtc_loop.cpp``: found, built once, fed and run.

``python benchmarks/bench_loop.py --cpp`` uses it: the paper's section 5.1 run (two_link, FixTC,
plant step 1e-4 s) computed on Pinocchio's C++ API, operation for operation as fxst's loop does,
as the baseline of fxst's single-run µs per plant step.

- :func:`find_toolchain`: a C++ compiler (``$CXX``, ``g++``, ``c++``, ``clang++``), Pinocchio's
  headers and libraries (the ``cmeel.prefix`` of the ``pin`` wheel, found from the ``pinocchio``
  package, or ``$PINOCCHIO_PREFIX``), Eigen's headers (``$EIGEN3_INCLUDE_DIR``, the prefix's
  ``include/eigen3``, ``/usr/include/eigen3``, ``/usr/local/include/eigen3``) and urdfdom's
  (``urdf_model/model.h``: ``$URDFDOM_HEADERS_INCLUDE_DIR``, the prefix's ``include``,
  ``/usr/include``, ``/usr/local/include``); :class:`CppLoopUnavailable`, one line, naming what
  is missing and how to get it.
- :func:`build`: ``g++ -O2`` once into ``<temp dir>/fxst-cpp-loop/<key>/`` (the key hashes the
  source, the flags and the toolchain's paths: a changed source is rebuilt, an unchanged one
  never). ``-O2`` without ``-march=native``: baseline x86-64 has no fused multiply-add, so the
  compiler fuses none and every operation rounds as numpy's elementwise one does (the two
  loops give the same bits); ``-march=native`` would fuse and vectorise for this CPU only, and
  the ratio would compare instruction sets, not loops.
- :func:`write_scenario`: the scenario file the C++ loop reads, from fxst's own resolved run
  (reference, ``d(t)``, perturbation, FixTC's gains, ``x0``, ``v0``, clock).
- :func:`run_cpp`: runs it, best of ``repeats`` runs in its process, → :class:`CppRun`.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fxst.controllers.fixtc import FixTCParams
from fxst.reference import Reference
from fxst.scenario import ResolvedRun

__all__ = ["CppLoopUnavailable", "Toolchain", "CppRun", "SOURCE", "CXXFLAGS", "find_toolchain",
           "build", "write_scenario", "run_cpp"]

#: the C++ loop's source
SOURCE = Path(__file__).resolve().parent / "cpp" / "fixtc_loop.cpp"
#: optimisation flags (see the module docstring for why not ``-O3 -march=native``)
CXXFLAGS = ("-O2", "-std=c++17", "-DNDEBUG")
#: the definitions Pinocchio's CMake targets give their users (pinocchio_headers,
#: pinocchio_default): the library's explicit instantiations of aba and rnea are then used
PINOCCHIO_DEFINES = ("-DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION",
                     "-DBOOST_MPL_LIMIT_LIST_SIZE=30", "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
                     "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS",
                     "-DBOOST_FUSION_INVOKE_MAX_ARITY=12")


class CppLoopUnavailable(Exception):
    """The C++ loop cannot be built here: no compiler, or no Pinocchio, Eigen or urdfdom
    headers (the message, one line, says which and how to get it)."""


@dataclass(frozen=True)
class Toolchain:
    """What :func:`build` compiles with: the compiler and the include / library folders."""

    cxx: str
    pinocchio_prefix: Path
    eigen_include: Path
    urdfdom_include: Path


@dataclass(frozen=True)
class CppRun:
    """One call of the C++ loop.

    Attributes:
        us_per_step: best wall time of its ``repeats`` runs per plant step (µs).
        wall_s: that best run's wall time (s).
        cpu_s: the best run's process CPU time (s; less sensitive to a loaded machine).
        repeats: runs timed.
        q, v: final state (rad, rad/s), ``(nv,)``.
        trajectory: ``(ticks + 1, 3, nv)``: q (rad), v (rad/s), u (N·m) at every control tick
            of its last run (None when not asked for).
        repeats_identical: every run ended in the same state, bit for bit.
        diverged: the run stopped on ``|v| > v_max``.
    """

    us_per_step: float
    wall_s: float
    cpu_s: float
    repeats: int
    q: np.ndarray
    v: np.ndarray
    trajectory: np.ndarray | None
    repeats_identical: bool
    diverged: bool


def _first_dir(candidates: list[Path | None], marker: str) -> Path | None:
    """The first folder of ``candidates`` that holds ``marker`` (a relative path)."""
    for c in candidates:
        if c is not None and (c / marker).is_file():
            return c
    return None


def _env_path(name: str) -> Path | None:
    """The folder an environment variable names (None: unset or empty)."""
    value = os.environ.get(name)
    return Path(value) if value else None


def find_toolchain() -> Toolchain:
    """The compiler and headers of the C++ loop; :class:`CppLoopUnavailable` names what is
    missing."""
    cxx = next((shutil.which(c) for c in (os.environ.get("CXX"), "g++", "c++", "clang++")
                if c and shutil.which(c)), None)
    if cxx is None:
        raise CppLoopUnavailable("no C++ compiler found ($CXX, g++, c++, clang++): install one "
                                 "(apt-get install g++)")
    prefix = _env_path("PINOCCHIO_PREFIX")
    if prefix is None:
        import pinocchio  # the pin wheel: <prefix>/lib/python3.X/site-packages/pinocchio

        prefix = Path(pinocchio.__file__).resolve().parents[4]
    if not (prefix / "include/pinocchio/algorithm/aba.hpp").is_file() or not (
            prefix / "lib/libpinocchio_default.so").is_file():
        raise CppLoopUnavailable(f"no Pinocchio C++ headers and libraries under {prefix} "
                                 "(include/pinocchio, lib/libpinocchio_default.so): set "
                                 "PINOCCHIO_PREFIX to a Pinocchio install")
    eigen = _first_dir([_env_path("EIGEN3_INCLUDE_DIR"), prefix / "include/eigen3",
                        Path("/usr/include/eigen3"), Path("/usr/local/include/eigen3")],
                       "Eigen/Core")
    if eigen is None:
        raise CppLoopUnavailable("no Eigen headers found (EIGEN3_INCLUDE_DIR, "
                                 f"{prefix}/include/eigen3, /usr/include/eigen3): apt-get "
                                 "install libeigen3-dev, or pip install cmeel-eigen")
    urdfdom = _first_dir([_env_path("URDFDOM_HEADERS_INCLUDE_DIR"), prefix / "include",
                          Path("/usr/include"), Path("/usr/local/include")],
                         "urdf_model/model.h")
    if urdfdom is None:
        raise CppLoopUnavailable("no urdfdom headers found (urdf_model/model.h, which "
                                 "pinocchio/parsers/urdf.hpp includes): apt-get install "
                                 "liburdfdom-headers-dev, or pip install cmeel-urdfdom-headers")
    return Toolchain(cxx, prefix, eigen, urdfdom)


#: the compiler's own include folders (naming one with -isystem breaks its #include_next)
SYSTEM_INCLUDES = (Path("/usr/include"), Path("/usr/local/include"))


def _command(tc: Toolchain, out: Path) -> list[str]:
    """The compile-and-link command of the C++ loop into ``out``."""
    lib = tc.pinocchio_prefix / "lib"
    includes = [f"-I{tc.pinocchio_prefix / 'include'}"]
    for extra in dict.fromkeys((tc.eigen_include, tc.urdfdom_include)):
        if extra not in SYSTEM_INCLUDES:
            includes += ["-isystem", str(extra)]
    return [tc.cxx, *CXXFLAGS, *PINOCCHIO_DEFINES, *includes, str(SOURCE), "-o", str(out),
            f"-L{lib}", "-lpinocchio_parsers", "-lpinocchio_default", f"-Wl,-rpath,{lib}"]


def build(tc: Toolchain, cache: Path | None = None,
          log: Callable[[str], object] = print) -> Path:
    """The C++ loop's executable, compiled once into ``cache`` (default
    ``<temp dir>/fxst-cpp-loop``) under a key of its source and command; ``log`` is told when
    it compiles (a minute or more: Pinocchio's headers are heavy)."""
    root = cache if cache is not None else Path(tempfile.gettempdir()) / "fxst-cpp-loop"
    probe = _command(tc, Path("OUT"))
    key = hashlib.sha256(SOURCE.read_bytes() + "\0".join(probe).encode()).hexdigest()[:16]
    exe = root / key / "fixtc_loop"
    if exe.is_file():
        return exe
    exe.parent.mkdir(parents=True, exist_ok=True)
    tmp = exe.with_name(f"fixtc_loop.{os.getpid()}.tmp")
    log(f"building {SOURCE.name} into {exe.parent} ({' '.join(CXXFLAGS)}; once, a minute or "
        "more)")
    done = subprocess.run(_command(tc, tmp), capture_output=True, text=True)
    if done.returncode != 0:
        err = next((ln for ln in done.stderr.splitlines() if "error" in ln), done.stderr.strip())
        raise CppLoopUnavailable(f"compiling {SOURCE.name} failed: {err[:300]}")
    tmp.replace(exe)  # atomic: a concurrent build finds a whole executable or none
    return exe


def _words(*values: object) -> str:
    """One line of the scenario file: floats as ``repr`` (the shortest text that reads back
    bit for bit), whole numbers and names as they are."""
    return " ".join(repr(float(x)) if isinstance(x, float | np.floating) else str(x)
                    for x in values)


def write_scenario(run: ResolvedRun, path: Path) -> None:
    """The scenario file of the C++ loop for ``run``: two_link's paper scenario or any run of
    the same kind (FixTC with its default options, a sinusoidal reference, an ideal actuator,
    no sensor, the Pinocchio plant without friction, armature, payload or push). ValueError
    for a run the C++ loop does not compute."""
    s, robot = run.scenario, run.robot
    params = run.params
    if not isinstance(params, FixTCParams):
        raise ValueError(f"the C++ loop runs FixTC, not {s.controller!r}")
    defaults = FixTCParams()
    for opt in ("psi_switch", "observer", "surface", "reaching"):
        if getattr(params, opt) != getattr(defaults, opt):
            raise ValueError(f"the C++ loop runs FixTC's default {opt}, not "
                             f"{getattr(params, opt)!r}")
    if not isinstance(run.reference, Reference):
        raise ValueError("the C++ loop needs a sinusoidal joint reference")
    plain = (s.plant == "pinocchio" and s.friction == "none" and s.armature == "none"
             and s.payload is None and s.push is None and s.plant_urdf is None
             and not s.saturate and s.sensors is None and not s.actuator_delay_ticks
             and s.actuator_bandwidth_hz is None and s.torque_noise is None)
    if not plain or robot.model.nq != robot.model.nv:
        raise ValueError("the C++ loop computes the plain Pinocchio plant of a vector-space "
                         "arm with an ideal actuator and no sensor model")
    assert s.perturbation is not None and s.disturbance is not None
    nv = robot.nv
    lines = [f"urdf {robot.urdf_path}", _words("dt_s", s.dt_s),
             _words("steps_per_period", run.steps_per_period), _words("n_ticks", run.n_ticks),
             _words("v_max_rad_s", s.v_max_rad_s), _words("x0", *run.x0),
             _words("v0", *run.v0)]
    lines += [_words("reference", j.offset, j.amplitude, j.frequency_rad_s, j.phase_rad)
              for j in run.reference.joints]
    lines += [_words("disturbance", d.offset, d.amplitude, d.frequency_rad_s, d.phase_rad,
                     d.rise, d.rate_per_s) for d in s.disturbance.terms]
    lines += [_words("perturbation", lp.joint, *(getattr(sch, f) for sch in (lp.mass, lp.inertia)
                                                 for f in ("amplitude", "frequency_rad_s",
                                                           "phase_rad", "offset")))
              for lp in s.perturbation.links]
    for name in ("kII", "ke1", "ke2", "ks1", "ks2"):
        gain = np.broadcast_to(np.asarray(getattr(params, name), dtype=float), (nv,))
        lines.append(_words(name, *gain))
    lines += [_words(name, getattr(params, name)) for name in
              ("p1", "q1", "p2", "q2", "gamma1", "gamma2", "gamma3", "alpha1", "alpha2",
               "epsilon")]
    path.write_text("\n".join(lines) + "\n")


def run_cpp(exe: Path, scenario_file: Path, repeats: int, nv: int,
            trajectory: bool = False) -> CppRun:
    """Run the C++ loop: the best of ``repeats`` runs in its own process; with ``trajectory``
    the ``(q, v, u)`` of every tick of the last run too."""
    with tempfile.TemporaryDirectory(prefix="fxst-cpp-") as tmp:
        traj_path = Path(tmp) / "trajectory.f64"
        cmd = [str(exe), str(scenario_file), str(int(repeats))]
        if trajectory:
            cmd.append(str(traj_path))
        done = subprocess.run(cmd, capture_output=True, text=True)
        if done.returncode != 0:
            raise RuntimeError(f"{exe.name} failed ({done.returncode}): {done.stderr.strip()}")
        out = {w[0]: w[1:] for w in (ln.split() for ln in done.stdout.splitlines()) if w}
        traj = (np.fromfile(traj_path, dtype=np.float64).reshape(-1, 3, nv)
                if trajectory else None)
    return CppRun(float(out["us_per_step"][0]), float(out["wall_s"][0]),
                  float(out["cpu_s"][0]), int(out["repeats"][0]), np.array(out["q"], dtype=float),
                  np.array(out["v"], dtype=float), traj, out["repeats_identical"] == ["1"],
                  out["diverged"] == ["1"])
