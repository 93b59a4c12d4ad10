"""``plastr cell``: set a real arm's cell up by touching the bare wall and its marks
with the arm in freedrive, then scanning it (:func:`plastr.robot.cell.setup`)."""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from ..errors import ExperimentError, PlastrError
from ..robot import cell
from ..robot.arms import StrokeSettings, UrArm, open_robot, robot_host
from ..robot.cameras import open_camera
from ..robot.kinematics import Robot, trowel_tool
from .options import positive

__all__ = ["add_parser", "run"]


def add_parser(sub: Any) -> argparse.ArgumentParser:
    ce: argparse.ArgumentParser = sub.add_parser(
        "cell",
        help="set a cell up: touch the bare wall and its marks with the arm in freedrive, scan it; write the cell JSON",
    )
    ce.add_argument("--robot", required=True, help="ur://HOST")
    ce.add_argument("--camera", required=True, help="realsense, k4a (as plastr trowel)")
    ce.add_argument("--out", required=True, help="the cell JSON to write")
    ce.add_argument("--frames", type=positive, default=None, help="depth frames of the bare-wall scan (default 10)")
    ce.add_argument("--resolution", type=float, default=None, help="the maps' cell size, m (default 0.003)")
    ce.add_argument("--handle", type=float, default=None, help="the trowel's blade from the flange, m (default 0.15)")
    ce.add_argument("--payload", type=float, default=None, help="the trowel's mass with its load, kg (default 1.5)")
    ce.add_argument("--contact-force", type=float, default=None, help="the blade's normal force, N (default 20)")
    return ce


def run(args: argparse.Namespace, parser: Any = None) -> int:
    """Sets a cell up by touching points with the arm in freedrive (plastr.robot.cell.setup);
    ``plastr wall run --robot`` calls it for each station's cell."""
    if robot_host(args.robot) is None:
        raise ExperimentError(
            "plastr cell sets up a real arm's cell (--robot ur://HOST); the simulated robot has its own built in "
            "(plastr trowel --robot sim)"
        )
    # what is not given keeps its one default: the trowel's, the stroke's, the cell's, setup's
    tool = trowel_tool() if args.handle is None else trowel_tool(args.handle)
    stroke = StrokeSettings() if args.contact_force is None else StrokeSettings(contact_force=args.contact_force)
    d = cell.Cell.defaults()
    payload = d["payload_mass"] if args.payload is None else args.payload
    given = {k: v for k, v in (("frames", args.frames), ("resolution", args.resolution)) if v is not None}
    controller, _ = open_robot(args.robot, robot=Robot.ur10(tool=tool))
    arm = UrArm(
        controller,
        np.eye(4),
        stroke,
        tool,
        (payload, d["payload_cog"]),
        d["speed_slider"],
        d["watchdog"],
        (d["approach"], d["approach_speed"]),
    )
    arm.set_tool()  # every pose touched is the trowel's TCP, whatever the pendant's is
    cam = open_camera(args.camera)

    def touch(prompt: str) -> Any:
        answer = input(f"{prompt}: ").strip().lower()
        return None if answer in ("d", "done") else arm.tcp_pose()

    try:
        c = cell.setup(
            arm,
            cam,
            touch,
            tool=tool,
            payload_mass=payload,
            stroke=stroke,
            **given,
        )
    finally:
        try:
            cam.close()
        except (PlastrError, OSError, RuntimeError):
            pass
        arm.close()
    c.save(args.out)
    print(f"wrote {args.out}: work area {tuple(round(v, 3) for v in c.work_area)} m")
    return 0
