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

The recording carries its layout (a blueprint): the 3-D view of ``world`` (one tab per
prefix: each planner of a wall report) beside a column of the metrics, one plot a
metric with a line per prefix, so a recording opens on the wall and the arm rather
than on Rerun's guess at a grid of views.
"""

from __future__ import annotations

import json
import uuid
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from ..errors import InvalidValueError, MissingExtraError
from .kinematics import Robot

__all__ = ["View", "view_run", "rrd_path", "ENTITIES", "ARM_POSES"]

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


def rrd_path(target: Any) -> str:
    """``target`` as a recording's file name; raises InvalidValueError unless it ends in ``.rrd``."""
    if not str(target).endswith(".rrd"):
        raise InvalidValueError(f"a view is saved as FILE.rrd, got {str(target)!r}")
    return str(target)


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
        if target is not None:
            rrd_path(target)
        rr = _rerun()
        self.rr = rr
        self.rec = rr.RecordingStream("plastr", recording_id=str(uuid.uuid4()))
        if target is None:
            self.rec.spawn()
        else:
            Path(target).parent.mkdir(parents=True, exist_ok=True)
            self.rec.save(str(target))
        self.prefix = ""
        # what the layout shows so far: the prefixes with a wall, the metrics' names
        self._walls: List[str] = []
        self._metrics: List[str] = []
        # the cell's view point (None: Rerun's own, as for a wall in simulation)
        self._eye: Optional[Any] = None
        self._surface: Optional[np.ndarray] = None
        if cell is None:
            return
        self.robot = Robot.ur10(tool=np.asarray(cell.tool, dtype=float))
        self.trowel = cell.trowel
        surface = np.asarray(cell.surface, dtype=float)
        self._surface = surface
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

    def _layout(self, prefix: Optional[str] = None, metric: Optional[str] = None) -> None:
        """Sends the layout again when a prefix's wall or a metric is new (the last
        blueprint sent is the one a viewer opens with)."""
        if (prefix is None or prefix in self._walls) and (metric is None or metric in self._metrics):
            return
        if prefix is not None and prefix not in self._walls:
            self._walls.append(prefix)
        if metric is not None and metric not in self._metrics:
            self._metrics.append(metric)
        self.rec.send_blueprint(self.blueprint(), make_active=True)

    def blueprint(self, time_panel: Optional[Any] = None, tooltips: bool = True) -> Any:
        """The layout of what was logged so far: the 3-D view of each prefix's ``world``
        (tabs), a column of plots, one a metric (``measured_`` and ``true_`` of a name in
        one). ``time_panel`` (a ``rerun.blueprint.TimePanel``) replaces the default one
        (the run's clock, played at its own speed); ``tooltips`` off: none drawn where
        the pointer rests (for a picture)."""
        rrb = self.rr.blueprint
        walls = [
            rrb.Spatial3DView(
                origin=f"/{p}/world" if p else "/world", name=p or "wall", eye_controls=self._eye, tooltips=tooltips
            )
            for p in self._walls
        ]
        from ..experiments.records import metric_of

        # one plot a metric: each source's series (measured_, true_) and every prefix's together
        groups: Dict[str, List[str]] = {}
        for m in self._metrics:
            groups.setdefault(metric_of(m), []).append(m)
        plots = [
            rrb.TimeSeriesView(
                name=name,
                origin="/",
                contents=[f"/{p}/metrics/{m}" if p else f"/metrics/{m}" for p in self._walls for m in series],
            )
            for name, series in groups.items()
        ]
        main = walls[0] if len(walls) == 1 else rrb.Tabs(*walls)
        layout = rrb.Horizontal(main, rrb.Vertical(*plots), column_shares=[3, 1]) if plots else main
        return rrb.Blueprint(
            layout,
            rrb.BlueprintPanel(state="collapsed"),
            rrb.SelectionPanel(state="collapsed"),
            time_panel or rrb.TimePanel(timeline="time"),
        )

    def _eye_on(self, em: Any, shape: Tuple[int, int]) -> Any:
        """A view point on the cell: behind the arm's shoulder and above it, looking at
        the middle between the robot's base and the wall's centre, so both are in view."""
        assert self._surface is not None
        rows, cols = shape
        centre = self._surface @ [
            em.origin[0] + cols * em.resolution / 2,
            em.origin[1] + rows * em.resolution / 2,
            0,
            1,
        ]
        c = centre[:3]
        d = float(np.linalg.norm(c))
        normal = self._surface[:3, 2] if self._surface[:3, 2] @ c < 0 else -self._surface[:3, 2]
        look = c / 2
        position = look + d * (1.3 * normal + 0.8 * self._surface[:3, 0] + 0.6 * np.array([0.0, 0.0, 1.0]))
        return self.rr.blueprint.EyeControls3D(position=position, look_target=look, eye_up=[0.0, 0.0, 1.0])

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

        data = np.asarray(em.data, dtype=float)
        if self._eye is None and self._surface is not None:
            self._eye = self._eye_on(em, data.shape)
        self._layout(prefix=self.prefix)
        self._at(action, seconds)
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
            self._layout(prefix=self.prefix, metric=k)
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

    @classmethod
    def of_run(cls, out: Any, target: Optional[Any] = None) -> "View":
        """A recording of the ``plastr trowel`` run folder ``out``, replayed from its files
        (the events of its bag, :mod:`plastr.robot.bag`) with its cell's arm and camera;
        still open (:meth:`close` it)."""
        from .._core import CameraModel
        from .bag import _events
        from .cell import Cell

        out = Path(out)
        run = json.loads((out / "run.json").read_text())
        cell = Cell.from_json(run["cell"], str(out / "run.json"))
        cam_file = out / "frames" / "camera.json"
        camera = None
        if cam_file.exists():
            c = json.loads(cam_file.read_text())
            camera = CameraModel(c["fx"], c["fy"], c["cx"], c["cy"], c["width"], c["height"], c["distortion"][:5])
        view = cls(target, cell, camera)
        view.replay(_events(out))
        return view

    def close(self) -> None:
        """Ends the recording: a saved one gets its footer, a viewer what was logged."""
        self.rec.flush()
        self.rec.disconnect()


def _xyzw(r: np.ndarray) -> Any:
    from .bag import _quaternion

    w, x, y, z = _quaternion(r)
    return [x, y, z, w]


def view_run(out: Any, target: Optional[Any] = None) -> Optional[Path]:
    """Replays ``out`` from its files into ``target`` (FILE.rrd) or a spawned viewer:
    a ``plastr trowel`` run folder (the events of its bag, :mod:`plastr.robot.bag`, the
    arm included); an experiment folder (each episode replayed from its sweeps,
    :func:`plastr.robot.bag.record_events`, under its planner's name, or its key where
    a planner ran several episodes); a bag plastr wrote; or a folder of such bags (a wall
    report's ``bag-<planner>/``, an experiment's ``bags/``), each under its name (the
    last two need the ``ros`` extra). Returns the file written, if any."""
    from .bag import bag_events, is_bag, record_events

    out = Path(out)
    bags = sorted(p for p in out.iterdir() if is_bag(p)) if out.is_dir() else []
    if (out / "run.json").exists():
        view = View.of_run(out, target)
    elif (out / "episodes.jsonl").exists():
        from ..experiments.records import load_records

        records = load_records(out)
        if not records:
            raise InvalidValueError(f"{out} holds no experiment episodes (episodes.jsonl is empty)")
        planners = [r.planner for r in records]
        view = View(target)
        for r in records:
            key = r.planner if planners.count(r.planner) == 1 else "-".join(str(p) for p in r.key)
            view.replay(record_events(r), prefix=key.replace("/", "_"))
    elif is_bag(out):
        view = View(target)
        view.replay(bag_events(out))
    elif bags:
        view = View(target)
        for b in bags:
            view.replay(bag_events(b), prefix=b.name.removeprefix("bag-"))
    else:
        raise InvalidValueError(
            f"{out} holds no trowelling run (run.json), experiment (episodes.jsonl) or bag (metadata.yaml)"
        )
    view.close()
    return None if target is None else Path(target)
