"""plastr's exceptions.

Every error plastr raises on purpose is a :class:`PlastrError`. Errors caused by what
the caller passed in also derive from the matching builtin, so ``except ValueError``
keeps working:

- :class:`InvalidValueError` (``PlastrError``, ``ValueError``): a value of the right
  type that is not allowed (NaN elevation, negative resolution, work area off the map,
  a sweep end point that is not finite, ...). The message names the value.
- :class:`InvalidTypeError` (``PlastrError``, ``TypeError``): an argument of a type
  plastr cannot use (text where numbers are needed, ...).
- :class:`ScenarioFileError` (``PlastrError``, ``ValueError``): a scenario file that
  exists but is not a valid scenario (missing keys, wrong shapes, not an ``.npz``).
  A file that cannot be opened at all raises the usual ``OSError``.
- :class:`SensingError` (``PlastrError``, ``ValueError``): a depth image,
  calibration, point cloud or bag that cannot be used.
- :class:`MotionError` (``PlastrError``, ``ValueError``): a sweep the arm
  cannot execute (unreachable, limits, speeds).
- :class:`MissingExtraError` (``PlastrError``, ``ImportError``): an optional device
  library (ur_rtde, pyrealsense2, pyk4a, pinocchio) that is not installed; the message
  names what to install. Raised when the device is opened, never at import.
- :class:`DeviceError` (``PlastrError``, ``RuntimeError``): a robot or camera that
  failed while plastr used it (a protective stop, a lost connection, no frame, a
  stroke whose force or deviation left its band). The message says what happened and
  how to go on.
- :class:`ExperimentError` (``PlastrError``, ``ValueError``): an experiment that
  cannot run as asked (unknown planner, no scenario files, an unreadable scenario, an
  output folder that holds a different experiment). Raised before anything is written.

Files that cannot be opened raise the builtin ``OSError`` (``FileNotFoundError``, ...).
A plastr object used by two threads at once (one is inside a call that released the
GIL) refuses the second caller with ``RuntimeError`` ("already borrowed"); give each
thread its own simulator and planner.
"""

from __future__ import annotations

__all__ = [
    "PlastrError",
    "InvalidValueError",
    "InvalidTypeError",
    "ScenarioFileError",
    "ExperimentError",
    "SensingError",
    "MotionError",
    "MissingExtraError",
    "DeviceError",
]


class PlastrError(Exception):
    """Base class of plastr's exceptions."""


class InvalidValueError(PlastrError, ValueError):
    """A value the caller passed is not allowed; the message names it."""


class InvalidTypeError(PlastrError, TypeError):
    """An argument has a type plastr cannot use; the message names it."""


class ScenarioFileError(PlastrError, ValueError):
    """A scenario file is readable but not a valid scenario."""


class ExperimentError(PlastrError, ValueError):
    """An experiment cannot run as asked; nothing was written."""


class SensingError(PlastrError, ValueError):
    """A depth image, calibration, point cloud or bag that cannot be used (also
    ``plastr.sensing.SensingError``)."""


class MotionError(PlastrError, ValueError):
    """A sweep the arm cannot execute, or no part of it can (also
    ``plastr.robot.MotionError``)."""


class MissingExtraError(PlastrError, ImportError):
    """An optional device library is not installed; the message names what to install."""


class DeviceError(PlastrError, RuntimeError):
    """A robot or camera failed while plastr used it; the message says what happened
    and how to go on."""
