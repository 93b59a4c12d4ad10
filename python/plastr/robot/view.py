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
``sweep/executed`` (arrows on the target plane); the arm (below), ``world/arm/trowel``
the blade at the TCP; ``world/camera`` (its pose and pinhole: the frustum);
``metrics/<name>`` (scalars). The timelines: ``action`` (the action count) and ``time``
(the run's clock, as the bag's).

The arm is the UR10's own model, from a URDF's visual meshes, as RViz, Foxglove and Rerun
users know it: Rerun reads the URDF (:class:`rerun.urdf.UrdfTree`) and logs its meshes
once, static, under ``world/arm/<robot>/visual_geometries/<link>`` (``<robot>`` the
URDF's name, ``ur10``), and each pose of the arm is a transform per joint, from the
joint's angle, under ``world/arm/<robot>/joints/<joint>`` (the URDF's frames, named
``ur10/<link>``; the URDF's root hung off ``world`` so that its link ``base``, the
controller's base frame, is ``world``: the mesh arm stands where plastr's own chain,
:meth:`plastr.robot.Robot.ur10`, puts it). The URDF is, in this order:

1. the ``urdf`` argument of :class:`View`, else the environment variable
   ``PLASTR_UR10_URDF`` (:data:`URDF_ENV`), when set: a URDF file of a UR10 with visual
   meshes (``package://`` paths found as ROS finds them, through ``ROS_PACKAGE_PATH``
   and ``AMENT_PREFIX_PATH``), e.g. ROS 2's ``ur_description`` expanded by
   ``xacro ur.urdf.xacro ur_type:=ur10 name:=ur10``; empty: none (the skeleton, without
   a word);
2. example-robot-data's UR10 (``robots/ur_description/urdf/ur10_robot.urdf``, ROS-Industrial's
   ``ur_description``), from its pip wheel (``pip install example-robot-data``, a
   400 MB package of many robots) or the ``share/example-robot-data`` of a conda, ROS or
   robotpkg install (``sys.prefix``, ``AMENT_PREFIX_PATH``, ``ROS_PACKAGE_PATH``).

Only these: example-robot-data ships a UR10 URDF with its meshes that Rerun reads as it
is (and the collision model, :mod:`plastr.robot.safety`, is made from it), while
``ur_description`` itself ships xacro, which needs ROS's xacro to become a URDF. A URDF
is used only if its joints are the UR10's (by name), its meshes are all found, and its
``base`` to ``tool0`` is plastr's UR10 to 1e-6 at a few joint vectors: a mesh arm where
the planned one is not would mislead. Where none is had, the arm is drawn as before:
``world/arm`` the chain's frames as a line through the joints, and the view says so
once (a warning, naming what to install).

The recording carries its layout (a blueprint): the 3-D view of ``world`` (one tab per
prefix: each planner of a wall report) beside a column of the metrics, one plot a
metric with a line per prefix, so a recording opens on the wall and the arm rather
than on Rerun's guess at a grid of views.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import uuid
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any, Dict, Iterator, List, Optional, Sequence, Tuple

import numpy as np

from ..errors import InvalidValueError, MissingExtraError
from .kinematics import Robot

__all__ = ["View", "view_run", "rrd_path", "ur10_urdf", "ENTITIES", "ARM_POSES", "URDF_ENV"]

#: The entities a run's view holds, whichever way the arm is drawn (its meshes under
#: ``world/arm/ur10``, or the skeleton ``world/arm``).
ENTITIES = (
    "world/wall",
    "world/wall/height",
    "world/wall/deviation",
    "world/wall/sweep/planned",
    "world/wall/sweep/executed",
    "world/arm/trowel",
    "world/camera",
)

#: The environment variable naming the UR10 URDF with meshes the arm is drawn from
#: (empty: none, the skeleton).
URDF_ENV = "PLASTR_UR10_URDF"

# example-robot-data's UR10, in its share folder
_ERD = "example-robot-data"
_ERD_UR10 = "robots/ur_description/urdf/ur10_robot.urdf"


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


def _package_dirs(name: str) -> Iterator[Path]:
    """Where the ROS package ``name`` may be installed: example-robot-data's pip wheel
    (cmeel's prefix), then as ROS finds a package (``ROS_PACKAGE_PATH``, the
    ``share/`` of each ``AMENT_PREFIX_PATH``), then this Python's ``share/`` (conda)."""
    if name == _ERD:
        from importlib import metadata

        try:
            yield Path(str(metadata.distribution(_ERD).locate_file(f"cmeel.prefix/share/{_ERD}")))
        except metadata.PackageNotFoundError:
            pass
    for root in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep):
        if root:
            yield Path(root) / name
    for root in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if root:
            yield Path(root) / "share" / name
    yield Path(sys.prefix) / "share" / name


def _package_dir(name: str) -> Optional[Path]:
    return next((d for d in _package_dirs(name) if d.is_dir()), None)


def ur10_urdf(urdf: Optional[Any] = None) -> Tuple[Optional[Path], str]:
    """The UR10 URDF with meshes the view draws the arm from (see the module), and where
    it was looked for: ``urdf``, else ``$PLASTR_UR10_URDF``, else example-robot-data's.
    (None, "") where it is told none; (None, what was missing) where none is found."""
    if urdf is None:
        urdf = os.environ.get(URDF_ENV)
    if urdf is not None:
        if str(urdf) == "":
            return None, ""
        path = Path(urdf).expanduser()
        return (path, "") if path.is_file() else (None, f"{path} is no file")
    for d in _package_dirs(_ERD):
        if (d / _ERD_UR10).is_file():
            return d / _ERD_UR10, ""
    return None, "example-robot-data is not installed"


def _mesh_file(name: str, urdf: Path) -> Optional[Path]:
    """A URDF's mesh ``filename`` as a file: ``package://`` found as ROS does, ``file://``
    and plain paths from the URDF's folder; None where it is not there."""
    if name.startswith("package://"):
        package, _, rest = name[len("package://") :].partition("/")
        found = _package_dir(package)
        path = None if found is None else found / rest
    else:
        path = urdf.parent / (name[len("file://") :] if name.startswith("file://") else name)
    return path if path is not None and path.is_file() else None


def _origin(xyz: Sequence[float], rpy: Sequence[float]) -> np.ndarray:
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    t = np.eye(4)
    t[:3, :3] = [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
    t[:3, 3] = xyz
    return t


def _about(axis: Sequence[float], angle: float) -> np.ndarray:
    k = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    t = np.eye(4)
    t[:3, :3] = np.eye(3) + np.sin(angle) * kx + (1 - np.cos(angle)) * kx @ kx
    return t


class _Meshes:
    """A UR10 URDF with meshes read by Rerun for one prefix of a recording: its meshes
    (static chunks, the collision geometry left out), its fixed joints, its moving ones
    in :class:`plastr.robot.Robot`'s order and its root's pose in ``world`` (its link
    ``base`` at ``world``). Raises ValueError, saying why, for a URDF that is not the
    UR10 plastr plans for or whose meshes are not all there."""

    def __init__(self, urdf: Path, robot: Robot, prefix: str) -> None:
        from rerun.urdf import UrdfTree

        try:
            doc = ET.parse(urdf).getroot()
        except (OSError, ET.ParseError) as e:
            raise ValueError(f"{urdf} is no URDF ({e})") from None
        meshes = 0
        for link in doc.iter("link"):
            for collision in link.findall("collision"):
                link.remove(collision)
            for mesh in link.iter("mesh"):
                name = mesh.get("filename", "")
                found = _mesh_file(name, urdf)
                if found is None:
                    raise ValueError(f"{urdf}'s mesh {name} is not there")
                mesh.set("filename", str(found.resolve()))
                meshes += 1
        if not meshes:
            raise ValueError(f"{urdf} has no meshes")
        base = f"{prefix}/world/arm" if prefix else "world/arm"
        # the frame of this prefix's world: the implicit one of its entity
        self.world = f"tf#/{prefix}/world" if prefix else "tf#/world"
        with tempfile.TemporaryDirectory() as tmp:
            resolved = Path(tmp) / urdf.name
            ET.ElementTree(doc).write(resolved, encoding="unicode")
            self.tree = UrdfTree.from_file_path(
                resolved,
                base,
                frame_prefix=f"{prefix}/{doc.get('name', 'ur10')}/" if prefix else f"{doc.get('name', 'ur10')}/",
            )
            self.chunks = self.tree.stream(include_joint_transforms=False).to_chunks()
        self.path = f"world/arm/{self.tree.name}"
        joints = {j.name: j for j in self.tree.joints()}
        missing = [n for n in robot.joint_names if n not in joints or joints[n].num_values != 1]
        if missing or self.tree.get_link_by_name("base") is None or self.tree.get_link_by_name("tool0") is None:
            raise ValueError(f"{urdf} is no UR10 (joints {', '.join(missing) or 'there'}; links base and tool0)")
        self.moving = [joints[n] for n in robot.joint_names]
        self.fixed = [j for j in joints.values() if j.joint_type == "fixed"]
        self._parent = {j.child_link: j for j in joints.values()}
        self.root = self.tree.root_link().name
        self.frame_prefix = self.tree.frame_prefix or ""
        # its base, the controller's base frame, is plastr's robot base: world
        self.world_from_root = np.linalg.inv(self.pose("base", [0.0] * len(self.moving)))
        flange = Robot.ur10(tool=np.eye(4))
        for q in ([0.0] * 6, [0.3, -1.2, 1.9, -2.2, -1.57, 0.4], [-2.1, -0.4, -1.0, 0.7, 2.5, -3.0]):
            tool0 = np.linalg.inv(self.pose("base", q)) @ self.pose("tool0", q)
            off = float(np.abs(tool0 - flange.fk(q)).max())
            if off > 1e-6:
                raise ValueError(f"{urdf}'s tool0 is not plastr's UR10's (off by {off:.3g} at q = {q})")

    def pose(self, link: str, q: Sequence[float]) -> np.ndarray:
        """``link``'s pose in the URDF's root at joint values ``q`` (float64, from the
        URDF's joints as Rerun read them)."""
        values = {j.name: v for j, v in zip(self.moving, q)}
        t = np.eye(4)
        while link in self._parent:
            j = self._parent[link]
            m = _origin(j.origin_xyz, j.origin_rpy)
            if j.name in values:
                m = m @ _about(j.axis, values[j.name])
            t = m @ t
            link = j.parent_link
        return t


class View:
    """A run's Rerun recording: into ``target`` (a ``.rrd`` path), or a viewer spawned
    where ``target`` is None. ``cell``: the run's cell (its surface, camera and tool);
    None for a wall in simulation, which has no arm (the wall's frame is then the
    world's). ``prefix`` (settable) goes before every entity's path: one recording of
    several planners' runs. ``urdf``: the UR10 URDF with meshes to draw the arm from
    (None: ``$PLASTR_UR10_URDF``, else example-robot-data's; "": none, the skeleton;
    see the module)."""

    def __init__(
        self, target: Optional[Any], cell: Any = None, camera: Optional[Any] = None, urdf: Optional[Any] = None
    ) -> None:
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
        # the arm's meshes, read at its first pose under each prefix (None: the skeleton)
        self._urdf = urdf
        self._meshes: Dict[str, Optional[_Meshes]] = {}
        self._told = False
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
        """A view point on the cell: behind the arm's shoulder and well above it, looking
        at the middle between the robot's base and the wall's centre, so both are in view
        and the arm's meshes, below the eye, hide neither the wall nor the blade."""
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
        position = look + d * (1.3 * normal + 0.8 * self._surface[:3, 0] + 1.2 * np.array([0.0, 0.0, 1.0]))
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
        """The UR10 at joint values ``q``: its meshes moved by a transform a joint (or its
        chain as a line through the joints where it has no meshes), the blade at the TCP."""
        self.rec.set_time("time", duration=float(seconds))
        angles = np.asarray(q, dtype=float)
        frames = self.robot.frames(angles)
        meshes = self._arm_meshes()
        if meshes is None:
            self._log("world/arm", self.rr.LineStrips3D([frames[:, :3, 3]], colors=[[120, 120, 120]]))
        else:
            for joint, value in zip(meshes.moving, angles):
                self._log(f"{meshes.path}/joints/{joint.name}", joint.compute_transform(value, clamp=False))
        tcp = frames[-1]
        half = [self.trowel.length / 2, self.trowel.width / 2, 0.002]
        self._log(
            "world/arm/trowel",
            self.rr.Boxes3D(centers=[tcp[:3, 3]], half_sizes=[half], quaternions=[_xyzw(tcp[:3, :3])]),
        )
        if meshes is not None:
            # the blade in world's frame by name, at each pose: beside the URDF's named
            # frames Rerun 0.47's viewer would at times find no path from its implicit frame
            # (through world/arm, which holds nothing then) and draw no blade; a static
            # CoordinateFrame did not keep it from that
            self._log("world/arm/trowel", self.rr.CoordinateFrame(meshes.world))

    def _arm_meshes(self) -> Optional[_Meshes]:
        """The arm's meshes under this prefix, logged (static) the first time: the meshes,
        the URDF's root hung off ``world`` and its fixed joints; None where there are
        none, said once a view."""
        if self.prefix in self._meshes:
            return self._meshes[self.prefix]
        meshes = None
        urdf, why = ur10_urdf(self._urdf)
        if urdf is not None:
            try:
                meshes = _Meshes(urdf, self.robot, self.prefix)
            except Exception as e:  # noqa: BLE001 - a model it cannot draw must not fail the run: the skeleton
                why = str(e)
        self._meshes[self.prefix] = meshes
        if meshes is None:
            if why and not self._told:
                self._told = True
                warnings.warn(
                    f"the 3-D view draws the UR10 as a line through its joints: {why}; for its meshes, "
                    f"pip install example-robot-data, or set {URDF_ENV} to a UR10 URDF with meshes",
                    stacklevel=3,
                )
            return None
        self.rec.send_chunks(meshes.chunks)
        m = meshes.world_from_root
        self._log(
            f"{meshes.path}/mount",
            self.rr.Transform3D(
                translation=m[:3, 3],
                mat3x3=m[:3, :3],
                parent_frame=meshes.world,
                child_frame=meshes.frame_prefix + meshes.root,
            ),
            static=True,
        )
        for joint in meshes.fixed:
            self._log(f"{meshes.path}/joints/{joint.name}", joint.compute_transform([], clamp=False), static=True)
        return meshes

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
