"""The errors of bad input: one family, a leaf module (it imports nothing of fxst).

Every value a user can get wrong — a scenario field, a robot, a gain, a sweep spec, an output
folder, a file to view — raises a subclass of :class:`FxstError` with a message that names the
bad value and what is accepted. The command line turns exactly these (and ``OSError`` from the
files it was asked to read or write) into one line on stderr and exit status 2; any other
exception is a bug in fxst and keeps its traceback.
"""

from __future__ import annotations

__all__ = ["FxstError", "ScenarioError", "RobotError", "ControllerError", "SweepError",
           "SamplingError", "OutDirError", "MotionError", "PortInUseError", "UsageError",
           "MissingExtraError", "TuneError"]


class FxstError(ValueError):
    """Bad input: the message names the value and what is accepted (CLI: exit status 2)."""


class ScenarioError(FxstError):
    """A scenario value that is not accepted."""


class RobotError(FxstError):
    """A URDF or robot name that cannot be used (the message says why)."""


class ControllerError(FxstError):
    """Unknown controller or gain, or a gain value that is not accepted."""


class SweepError(FxstError):
    """A sweep specification that is not accepted (the message names the value)."""


class SamplingError(FxstError):
    """An initial-state set that cannot be drawn as specified."""


class OutDirError(FxstError):
    """An output folder that cannot be used (it holds a run, or is not a folder)."""


class MotionError(FxstError):
    """A run folder or trajectory file that cannot be shown."""


class PortInUseError(FxstError):
    """The viewer's port is taken by another process."""


class UsageError(FxstError):
    """Bad command-line input found after parsing."""


class MissingExtraError(FxstError):
    """An optional feature whose extra is not installed (the message names the extra)."""


class TuneError(FxstError):
    """A tuning study that cannot give gains (e.g. every trial failed on the training set)."""
