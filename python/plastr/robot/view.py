"""A 3-D view of a trowelling run with Rerun: the wall, the next sweep before the arm
moves, the UR10 along each stroke, the camera, the metrics (the ``view`` extra:
``rerun-sdk``, which needs CPython >= 3.10).

:class:`View` logs to a live viewer (``rerun`` spawned) or into a ``.rrd`` file
(``rerun FILE.rrd`` opens it). ``plastr trowel --view [FILE.rrd]`` logs as the run goes
(:class:`plastr.robot.trowel.Trowelling`: each measurement, each planned sweep and its
joint path before it is executed, each action's metrics); ``plastr view RUN`` replays a
run folder from its files (the events the bag is made of, :mod:`plastr.robot.bag`).

Entities, in the robot's base frame (``world``): ``world/wall`` (the cell's surface
pose) with ``height`` and ``deviation`` (grid maps of the wall, coloured by height and by
the deviation from the target, ±``ERROR_RANGE_MM``), ``sweep/planned`` and
``sweep/executed`` (arrows on the target plane); ``world/arm`` (the chain's frames from
the URDF as a line through the joints, ``world/arm/trowel`` the blade at the TCP);
``world/camera`` (its pose and pinhole: the frustum); ``metrics/<name>`` (scalars). The
timelines: ``action`` (the action count) and ``time`` (the run's clock, as the bag's).
"""

from __future__ import annotations

import json
import uuid
from pathlib import Path
from typing import Any, Dict, Optional, Sequence

import numpy as np

from ..errors import InvalidValueError, MissingExtraError
from .kinematics import Robot

__all__ = ["View", "view_run", "ENTITIES", "ARM_POSES"]

#: The entities a run's view holds.
ENTITIES = (
    "world/wall",
    "world/wall/height",
    "world/wall/deviation",
    "world/wall/sweep/planned",
    "world/wall/sweep/executed",
    "world/arm",
    "world/arm/trowel",
    "world/camera",
)


#: The most poses of the arm logged along one stroke.
ARM_POSES = 50


def _rerun() -> Any:
    try:
        import rerun as rr
    except ImportError:
        raise MissingExtraError(
            "the 3-D view needs Rerun: pip install 'plastr[view]' (rerun-sdk, CPython >= 3.10)"
        ) from None
    return rr


class View:
    """A run's Rerun recording: into ``target`` (a ``.rrd`` path), or a viewer spawned
    where ``target`` is None. ``cell``: the run's cell (its surface, camera and tool);
    None for a wall in simulation, which has no arm (the wall's frame is then the
    world's). ``prefix`` (settable) goes before every entity's path: one recording of
    several planners' runs."""

    def __init__(self, target: Optional[Any], cell: Any = None, camera: Optional[Any] = None) -> None:
        rr = _rerun()
        if target is not None and not str(target).endswith(".rrd"):
            raise InvalidValueError(f"a view is saved as FILE.rrd, got {str(target)!r}")
        self.rr = rr
        self.rec = rr.RecordingStream("plastr", recording_id=str(uuid.uuid4()))
        if target is None:
            self.rec.spawn()
        else:
            Path(target).parent.mkdir(parents=True, exist_ok=True)
            self.rec.save(str(target))
        self.prefix = ""
        if cell is None:
            return
        self.robot = Robot.ur10(tool=np.asarray(cell.tool, dtype=float))
        self.trowel = cell.trowel
        surface = np.asarray(cell.surface, dtype=float)
        self.rec.log("world/wall", self._transform(surface), static=True)
        pose = surface @ np.asarray(cell.camera_pose, dtype=float)
        self.rec.log("world/camera", self._transform(pose), static=True)
        if camera is not None:
            self.rec.log(
                "world/camera",
                rr.Pinhole(
                    focal_length=[camera.fx, camera.fy],
                    principal_point=[camera.cx, camera.cy],
                    resolution=[camera.width, camera.height],
                ),
                static=True,
            )

    def _log(self, path: str, what: Any, static: bool = False) -> None:
        self.rec.log(f"{self.prefix}/{path}" if self.prefix else path, what, static=static)

    def _transform(self, m: np.ndarray) -> Any:
        return self.rr.Transform3D(translation=m[:3, 3], mat3x3=m[:3, :3])

    def _at(self, action: int, seconds: Optional[float] = None) -> None:
        self.rec.set_time("action", sequence=int(action))
        if seconds is not None:
            self.rec.set_time("time", duration=float(seconds))

    def wall(self, action: int, em: Any, target: float, seconds: Optional[float] = None) -> None:
        """The wall as measured after ``action`` actions: its height and its deviation
        from ``target`` as grid maps on the wall's plane."""
        from matplotlib import colormaps

        from ..experiments.report import ERROR_RANGE_MM

        self._at(action, seconds)
        data = np.asarray(em.data, dtype=float)
        dev = (data - target) * 1e3
        lo, hi = float(np.nanmin(data)), float(np.nanmax(data))
        height = colormaps["viridis"]((data - lo) / max(hi - lo, 1e-9), bytes=True)[:, :, :3]
        deviation = colormaps["RdBu_r"]((dev + ERROR_RANGE_MM) / (2 * ERROR_RANGE_MM), bytes=True)[:, :, :3]
        rows, cols = data.shape
        fmt = self.rr.components.ImageFormat(width=cols, height=rows, color_model="RGB", channel_datatype="U8")
        for name, rgb, z in (("height", height, -0.001), ("deviation", deviation, 0.0)):
            self._log(
                f"world/wall/{name}",
                self.rr.GridMap(
                    data=np.ascontiguousarray(rgb).tobytes(),
                    format=fmt,
                    cell_size=float(em.resolution),
                    translation=[float(em.origin[0]), float(em.origin[1]), z],
                ),
            )

    def sweep(self, action: int, start: Sequence[float], goal: Sequence[float], target: float, kind: str) -> None:
        """A sweep (``kind``: ``planned`` or ``executed``) as an arrow on the target plane."""
        colour = [230, 30, 230] if kind == "planned" else [30, 150, 30]
        self._log(
            f"world/wall/sweep/{kind}",
            self.rr.Arrows3D(
                origins=[[start[0], start[1], target]],
                vectors=[[goal[0] - start[0], goal[1] - start[1], 0.0]],
                colors=[colour],
                labels=[f"{kind} {action + 1}"],
            ),
        )

    def arm(self, q: Sequence[float], seconds: float) -> None:
        """The UR10 at joint values ``q``: its chain through the joints, the blade at the TCP."""
        self.rec.set_time("time", duration=float(seconds))
        frames = self.robot.frames(np.asarray(q, dtype=float))
        self._log("world/arm", self.rr.LineStrips3D([frames[:, :3, 3]], colors=[[120, 120, 120]]))
        tcp = frames[-1]
        half = [self.trowel.length / 2, self.trowel.width / 2, 0.002]
        self._log(
            "world/arm/trowel",
            self.rr.Boxes3D(centers=[tcp[:3, 3]], half_sizes=[half], quaternions=[_xyzw(tcp[:3, :3])]),
        )

    def motion(self, trajectory: Sequence[Dict[str, Any]], start: float) -> None:
        """A stroke's joint path (a motion's ``trajectory``: t, q) from ``start`` s on, at
        most :data:`ARM_POSES` poses of it (its ends kept): the view shows the arm's path,
        the bag holds every joint state."""
        step = max(1, -(-len(trajectory) // ARM_POSES))
        for p in [*trajectory[:-1:step], trajectory[-1]] if trajectory else []:
            self.arm(p["q"], start + float(p["t"]))

    def metrics(self, action: int, values: Dict[str, float], seconds: Optional[float] = None) -> None:
        self._at(action, seconds)
        for k, v in values.items():
            self._log(f"metrics/{k}", self.rr.Scalars([float(v)]))

    def replay(self, events: Any, prefix: str = "") -> None:
        """Logs a bag's events ((kind, time ns, payload): :func:`plastr.robot.bag.write_events`'s),
        under ``prefix``: a run folder's, or a wall run's."""
        from .._core import ElevationMap

        self.prefix = prefix
        action = 0
        for kind, ns, p in sorted(events, key=lambda e: e[1]):
            t = ns / 1e9
            if kind == "map":
                em = ElevationMap(p["layers"]["elevation"], p["resolution"], p["origin"])
                target = float(np.nanmean(p["layers"]["elevation"] - p["layers"]["deviation"]))
                self.wall(action, em, target, t)
            elif kind == "metrics":
                self.metrics(action, p, t)
            elif kind in ("planned", "executed"):
                i, a, b, z = p
                action = i + 1 if kind == "executed" else i
                self._at(i, t)
                self.sweep(i, a, b, z, kind)
            elif kind == "joints" and hasattr(self, "robot"):
                self.arm(p[1], t)
        self.prefix = ""

    def close(self) -> None:
        """Ends the recording: a saved one gets its footer, a viewer what was logged."""
        self.rec.flush()
        self.rec.disconnect()


def _xyzw(r: np.ndarray) -> Any:
    from .bag import _quaternion

    w, x, y, z = _quaternion(r)
    return [x, y, z, w]


def view_run(out: Any, target: Optional[Any] = None) -> Optional[Path]:
    """Replays the run folder ``out`` (a ``plastr trowel`` run) from its files into
    ``target`` (FILE.rrd) or a spawned viewer: the events of its bag
    (:mod:`plastr.robot.bag`). Returns the file written, if any."""
    from .._core import CameraModel
    from .bag import _events
    from .cell import Cell

    out = Path(out)
    if not (out / "run.json").exists():
        raise InvalidValueError(f"{out} holds no trowelling run (run.json)")
    run = json.loads((out / "run.json").read_text())
    cell = Cell.from_json(run["cell"], str(out / "run.json"))
    cam_file = out / "frames" / "camera.json"
    camera = None
    if cam_file.exists():
        c = json.loads(cam_file.read_text())
        camera = CameraModel(c["fx"], c["fy"], c["cx"], c["cy"], c["width"], c["height"], c["distortion"][:5])
    view = View(target, cell, camera)
    view.replay(_events(out))
    view.close()
    return None if target is None else Path(target)
