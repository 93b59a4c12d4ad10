"""The robot cell: the UR10's kinematics and motions (:mod:`.kinematics`), the arm as
a device (:mod:`.arms`: ur_rtde, the simulated controller, the dry run), the cameras
as devices (:mod:`.cameras`), the cell's set-up and registration (:mod:`.cell`), the
safety envelope (:mod:`.safety`) and the trowelling loop on a robot (:mod:`.trowel`,
``plastr trowel``).

Mirrors the Rust core's ``rust/robot/``. The kinematics' names are here as well, where
0.1.0's ``plastr.robot`` module had them.
"""

from __future__ import annotations

from . import arms, bag, cameras, cell, kinematics, safety, trowel
from .arms import Fault, Recorder, SimController, Stroke, StrokeSettings, UrArm, UrRtde, open_robot
from .cameras import Camera, FolderCamera, K4ACamera, RealSenseCamera, WorldCamera, open_camera, record_frames
from .cell import Cell, CellError, Grid
from .kinematics import (
    UR10_HOME,
    Executable,
    Motion,
    MotionError,
    Reachability,
    Robot,
    contact_pose,
    execute,
    plan_motion,
    reachability,
    table_pose,
    trowel_tool,
    urscript,
    wall_pose,
)
from .safety import CollisionModel, Envelope
from .trowel import Trowelling

__all__ = [
    "arms",
    "bag",
    "cameras",
    "cell",
    "kinematics",
    "safety",
    "trowel",
    "Robot",
    "UR10_HOME",
    "trowel_tool",
    "wall_pose",
    "table_pose",
    "contact_pose",
    "Motion",
    "MotionError",
    "plan_motion",
    "urscript",
    "Reachability",
    "reachability",
    "Executable",
    "execute",
    "StrokeSettings",
    "Stroke",
    "UrArm",
    "UrRtde",
    "SimController",
    "Recorder",
    "Fault",
    "open_robot",
    "Camera",
    "RealSenseCamera",
    "K4ACamera",
    "FolderCamera",
    "WorldCamera",
    "open_camera",
    "record_frames",
    "Cell",
    "CellError",
    "Grid",
    "CollisionModel",
    "Envelope",
    "Trowelling",
]
