"""Robot models: a URDF loaded into a Pinocchio ``Model`` (and geometry models when asked).

The dynamics always come from Pinocchio; this module only finds files and builds models.
A robot is named either by a short name known to the catalogue (``two_link`` is ours, in
``robots/``) or by a path to a URDF file.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import pinocchio as pin

__all__ = ["Robot", "RobotError", "robots_dir", "load_urdf", "load_robot"]


class RobotError(ValueError):
    """A robot name or URDF file that cannot be used (the message says why)."""


def robots_dir() -> Path:
    """Folder holding the project's own URDFs (``robots/``).

    In an installed wheel it is shipped as ``fxst/_robots``; in a source checkout or an
    editable install it is the repository's ``robots/`` folder.
    """
    shipped = Path(str(resources.files("fxst"))) / "_robots"
    if shipped.is_dir():
        return shipped
    source = Path(__file__).resolve().parents[1] / "robots"
    if source.is_dir():
        return source
    raise RobotError(f"cannot find the robots folder (looked in {shipped} and {source})")


@dataclass(frozen=True)
class Robot:
    """A fixed-base arm as Pinocchio sees it.

    Attributes:
        name: short name, or the URDF path when loaded from a file.
        urdf_path: the URDF file the model was built from.
        model: the nominal Pinocchio model (the controllers' model), ``nq`` / ``nv`` coordinates.
        package_dirs: folders searched for ``package://`` mesh URIs.
        locked_joints: names of joints removed by ``pin.buildReducedModel`` (if any).
        q_locked: configuration (rad / m) at which ``locked_joints`` were locked, full model size.
    """

    name: str
    urdf_path: Path
    model: pin.Model
    package_dirs: tuple[str, ...] = ()
    locked_joints: tuple[str, ...] = ()
    q_locked: tuple[float, ...] = field(default=(), repr=False)

    @property
    def nq(self) -> int:
        """Size of the configuration vector."""
        return self.model.nq

    @property
    def nv(self) -> int:
        """Number of degrees of freedom (size of velocity, torque and error vectors)."""
        return self.model.nv

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Names of the actuated joints, in velocity order (``universe`` excluded)."""
        return tuple(self.model.names[1:])

    def geometry_models(self) -> tuple[pin.GeometryModel, pin.GeometryModel]:
        """Collision and visual geometry models of the (reduced) model, for viewing."""
        full = pin.buildModelFromUrdf(str(self.urdf_path))
        coll = pin.buildGeomFromUrdf(
            full, str(self.urdf_path), pin.GeometryType.COLLISION, None, list(self.package_dirs)
        )
        vis = pin.buildGeomFromUrdf(
            full, str(self.urdf_path), pin.GeometryType.VISUAL, None, list(self.package_dirs)
        )
        if self.locked_joints:
            import numpy as np

            ids = [full.getJointId(j) for j in self.locked_joints]
            _, (coll, vis) = pin.buildReducedModel(
                full, [coll, vis], ids, np.asarray(self.q_locked)
            )
        return coll, vis


def load_urdf(path: str | Path, name: str | None = None,
              package_dirs: tuple[str, ...] | list[str] = ()) -> Robot:
    """Build a :class:`Robot` from a URDF file (fixed base: the URDF's root is welded to the world).

    Raises:
        RobotError: the file is missing or Pinocchio cannot parse it.
    """
    p = Path(path)
    if not p.is_file():
        raise RobotError(f"URDF file not found: {str(path)!r}")
    try:
        model = pin.buildModelFromUrdf(str(p))
    except (RuntimeError, ValueError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise RobotError(f"cannot parse URDF {str(path)!r}: {first}") from None
    return Robot(name=name or str(p), urdf_path=p.resolve(), model=model,
                 package_dirs=tuple(str(d) for d in package_dirs))


def load_robot(name_or_path: str | Path, package_dirs: tuple[str, ...] | list[str] = ()) -> Robot:
    """Load a robot by catalogue name (``"two_link"``) or by URDF path.

    Args:
        name_or_path: a name from :func:`fxst.catalog.available_robots` or a ``.urdf`` path.
        package_dirs: extra folders for ``package://`` mesh URIs (paths only).
    """
    from fxst import catalog  # local import: the catalogue builds on this module

    return catalog.load(str(name_or_path), package_dirs=tuple(package_dirs))
