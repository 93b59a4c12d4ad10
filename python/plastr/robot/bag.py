"""A trowelling run as a ROS 2 bag: what ``plastr trowel`` did, in the tools robotics
people use to look at a run (``ros2 bag play``, Foxglove, RViz with the grid_map plugin).

:func:`write_bag` reads a run folder (:mod:`plastr.robot.trowel`) and writes a rosbag2
in MCAP storage with ``rosbags`` (the ``ros`` extra) into its ``bag/`` folder
(``metadata.yaml`` and ``bag.mcap``): ``ros2 bag play OUT/bag``. The topics
(:data:`TOPICS`):

- ``/plastr/map`` (``grid_map_msgs/msg/GridMap``, frame ``wall``): after each action
  (and the first measurement), layers ``elevation`` (the camera's map), ``belief``
  (the fused map the next sweep was planned on, where the run kept one; else the
  measured), ``deviation`` (elevation − target) and ``completed`` (1 within the completed
  tolerance, 0 outside it, NaN off the work area). grid_map's own layout: index (0, 0)
  at the map's (+x, +y) corner, column-major.
- ``/plastr/sweep/planned`` and ``/plastr/sweep/executed``
  (``visualization_msgs/msg/MarkerArray``, frame ``wall``): each action's sweep as an
  arrow from its start to its goal on the target plane; the executed one ends where the
  blade got (an interrupted stroke's fraction).
- ``/joint_states`` (``sensor_msgs/msg/JointState``): the arm's planned joint path of
  each stroke (the motion's trajectory), and ``/tf`` (``tf2_msgs/msg/TFMessage``) the
  flange (``tool0``) and the blade (``tcp``) in ``base_link`` at each; ``/tf_static``:
  ``base_link`` → ``wall`` (the cell's surface) → ``camera``.
- ``/camera/depth/image_raw`` (``sensor_msgs/msg/Image``, 16UC1 millimetres) and
  ``/camera/depth/camera_info`` (``sensor_msgs/msg/CameraInfo``, OpenCV's model as
  ``rational_polynomial``): every capture.
- ``/plastr/wrench`` (``geometry_msgs/msg/WrenchStamped``, frame ``tcp``): the contact
  force read back during each stroke, along the blade's normal (``force.z``).
- ``/plastr/metrics`` (``diagnostic_msgs/msg/DiagnosticArray``): after each action the
  measured metrics (and, in the simulated world, the true ones) as key–value pairs,
  named as everywhere (:func:`plastr.experiments.records.named`: ``measured_rmse``,
  ``true_rmse``).

Time: a run records how long each step took, not when: the bag's clock starts at 0 (the
first measurement) and runs on by each action's planning and execution times, each
stroke's joint path and force readback at their own times within it.

The message definitions are ROS 2 Jazzy's (``rosbags``' typestore) and, for the grid
map, grid_map_msgs 2.0.0's (ANYbotics/grid_map, ROS 2), kept as .msg text in
``plastr/data/msg/`` and registered from it.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Dict, Iterable, Iterator, List, Optional, Sequence, Tuple

import numpy as np

from .._core import COMPLETED_TOLERANCE
from ..errors import InvalidValueError, MissingExtraError
from ..scene import Scene
from .kinematics import Robot

__all__ = [
    "BAG",
    "TOPICS",
    "FRAMES",
    "MSG_DIR",
    "GRID_MAP_TYPES",
    "typestore",
    "write_bag",
    "write_events",
    "record_events",
    "write_experiment_bags",
    "bag_events",
    "is_bag",
    "map_event",
    "grid_map_data",
    "layer_of",
    "run_metrics",
]

#: The bag's folder in a run folder.
BAG = "bag"
#: Each topic's message type.
TOPICS: Dict[str, str] = {
    "/plastr/map": "grid_map_msgs/msg/GridMap",
    "/plastr/sweep/planned": "visualization_msgs/msg/MarkerArray",
    "/plastr/sweep/executed": "visualization_msgs/msg/MarkerArray",
    "/joint_states": "sensor_msgs/msg/JointState",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/tf_static": "tf2_msgs/msg/TFMessage",
    "/camera/depth/image_raw": "sensor_msgs/msg/Image",
    "/camera/depth/camera_info": "sensor_msgs/msg/CameraInfo",
    "/plastr/wrench": "geometry_msgs/msg/WrenchStamped",
    "/plastr/metrics": "diagnostic_msgs/msg/DiagnosticArray",
}
#: The frames: the robot's base, the wall (the map's frame: x along it, y up, z out of
#: it), the flange, the blade's centre and the camera.
FRAMES = ("base_link", "wall", "tool0", "tcp", "camera")
#: The .msg texts of the types ROS 2's typestore lacks.
MSG_DIR = Path(__file__).resolve().parent.parent / "data" / "msg"
GRID_MAP_TYPES = ("grid_map_msgs/msg/GridMapInfo", "grid_map_msgs/msg/GridMap")
_NS = 1_000_000_000


def _rosbags() -> Any:
    try:
        import rosbags  # noqa: F401
    except ImportError:
        raise MissingExtraError("writing ROS 2 bags needs rosbags: pip install 'plastr[ros]'") from None
    return rosbags


def typestore() -> Any:
    """ROS 2 Jazzy's message types with grid_map_msgs registered from :data:`MSG_DIR`: a
    new store of the caller's own (plastr's writers and readers share one, built once)."""
    _rosbags()
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    types: Dict[str, Any] = {}
    for name in GRID_MAP_TYPES:
        types.update(get_types_from_msg(_msg_text(name), name))
    store.register(types)
    return store


_STORE: List[Any] = []


def _store() -> Any:
    """The typestore plastr's bags are written and read with, built once a process: a
    store compiles each type's (de)serializer on its first use, which cost every bag
    0.3 s of its 1 s (building the store, then compiling its ten types) where each had
    one of its own."""
    _rosbags()
    if not _STORE:
        _STORE.append(typestore())
    return _STORE[0]


def _msg_text(name: str) -> str:
    pkg, _, msg = name.split("/")
    return (MSG_DIR / pkg / "msg" / f"{msg}.msg").read_text()


class _Messages:
    """Builds the messages of one typestore."""

    def __init__(self, store: Any) -> None:
        self.t = store.types

    def time(self, ns: int) -> Any:
        return self.t["builtin_interfaces/msg/Time"](sec=ns // _NS, nanosec=ns % _NS)

    def header(self, ns: int, frame: str) -> Any:
        return self.t["std_msgs/msg/Header"](stamp=self.time(ns), frame_id=frame)

    def vector(self, v: Any) -> Any:
        return self.t["geometry_msgs/msg/Vector3"](x=float(v[0]), y=float(v[1]), z=float(v[2]))

    def point(self, v: Any) -> Any:
        return self.t["geometry_msgs/msg/Point"](x=float(v[0]), y=float(v[1]), z=float(v[2]))

    def quaternion(self, m: np.ndarray) -> Any:
        w, x, y, z = _quaternion(m[:3, :3])
        return self.t["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w)

    def pose(self, m: np.ndarray) -> Any:
        return self.t["geometry_msgs/msg/Pose"](position=self.point(m[:3, 3]), orientation=self.quaternion(m))

    def transform(self, ns: int, parent: str, child: str, m: np.ndarray) -> Any:
        tf = self.t["geometry_msgs/msg/Transform"](translation=self.vector(m[:3, 3]), rotation=self.quaternion(m))
        return self.t["geometry_msgs/msg/TransformStamped"](
            header=self.header(ns, parent), child_frame_id=child, transform=tf
        )

    def tf(self, transforms: List[Any]) -> Any:
        return self.t["tf2_msgs/msg/TFMessage"](transforms=transforms)

    def grid_map(self, ns: int, layers: Dict[str, np.ndarray], resolution: float, origin: Sequence[float]) -> Any:
        rows, cols = next(iter(layers.values())).shape
        centre = np.eye(4)
        centre[:2, 3] = (origin[0] + cols * resolution / 2, origin[1] + rows * resolution / 2)
        info = self.t["grid_map_msgs/msg/GridMapInfo"](
            resolution=float(resolution),
            length_x=float(cols * resolution),
            length_y=float(rows * resolution),
            pose=self.pose(centre),
        )
        dim = self.t["std_msgs/msg/MultiArrayDimension"]
        layout = self.t["std_msgs/msg/MultiArrayLayout"](
            dim=[
                dim(label="column_index", size=rows, stride=rows * cols),
                dim(label="row_index", size=cols, stride=cols),
            ],
            data_offset=0,
        )
        data = [self.t["std_msgs/msg/Float32MultiArray"](layout=layout, data=grid_map_data(v)) for v in layers.values()]
        return self.t["grid_map_msgs/msg/GridMap"](
            header=self.header(ns, "wall"),
            info=info,
            layers=list(layers),
            basic_layers=["elevation"],
            data=data,
            outer_start_index=0,
            inner_start_index=0,
        )

    def arrows(self, ns: int, name: str, sweeps: Sequence[Tuple[Sequence[float], Sequence[float]]], z: float) -> Any:
        m = self.t["visualization_msgs/msg/Marker"]
        colour = (0.9, 0.1, 0.9) if name == "planned" else (0.1, 0.6, 0.1)
        markers = [
            m(
                header=self.header(ns, "wall"),
                ns=name,
                id=i,
                type=m.ARROW,
                action=m.ADD,
                pose=self.pose(np.eye(4)),
                scale=self.vector((0.01, 0.02, 0.03)),
                color=self.t["std_msgs/msg/ColorRGBA"](r=colour[0], g=colour[1], b=colour[2], a=1.0),
                lifetime=self.t["builtin_interfaces/msg/Duration"](sec=0, nanosec=0),
                frame_locked=False,
                points=[self.point((*a, z)), self.point((*b, z))],
                colors=[],
                texture_resource="",
                texture=self.t["sensor_msgs/msg/CompressedImage"](
                    header=self.header(ns, "wall"), format="", data=np.zeros(0, dtype=np.uint8)
                ),
                uv_coordinates=[],
                text="",
                mesh_resource="",
                mesh_file=self.t["visualization_msgs/msg/MeshFile"](filename="", data=np.zeros(0, dtype=np.uint8)),
                mesh_use_embedded_materials=False,
            )
            for i, (a, b) in enumerate(sweeps)
        ]
        return self.t["visualization_msgs/msg/MarkerArray"](markers=markers)

    def joint_state(self, ns: int, names: Sequence[str], q: Sequence[float]) -> Any:
        return self.t["sensor_msgs/msg/JointState"](
            header=self.header(ns, "base_link"),
            name=list(names),
            position=np.asarray(q, dtype=np.float64),
            velocity=np.zeros(0),
            effort=np.zeros(0),
        )

    def image(self, ns: int, depth: np.ndarray) -> Any:
        h, w = depth.shape
        data = np.ascontiguousarray(depth.astype("<u2")).view(np.uint8).ravel()
        return self.t["sensor_msgs/msg/Image"](
            header=self.header(ns, "camera"), height=h, width=w, encoding="16UC1", is_bigendian=0, step=2 * w, data=data
        )

    def camera_info(self, ns: int, cam: Dict[str, Any]) -> Any:
        fx, fy, cx, cy = (float(cam[k]) for k in ("fx", "fy", "cx", "cy"))
        d = np.zeros(8)
        d[: len(cam["distortion"])] = cam["distortion"]
        roi = self.t["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
        return self.t["sensor_msgs/msg/CameraInfo"](
            header=self.header(ns, "camera"),
            height=int(cam["height"]),
            width=int(cam["width"]),
            distortion_model="rational_polynomial",
            d=d,
            k=np.array([fx, 0, cx, 0, fy, cy, 0, 0, 1], dtype=np.float64),
            r=np.eye(3).ravel(),
            p=np.array([fx, 0, cx, 0, 0, fy, cy, 0, 0, 0, 1, 0], dtype=np.float64),
            binning_x=0,
            binning_y=0,
            roi=roi,
        )

    def wrench(self, ns: int, force: float) -> Any:
        w = self.t["geometry_msgs/msg/Wrench"](force=self.vector((0.0, 0.0, force)), torque=self.vector((0, 0, 0)))
        return self.t["geometry_msgs/msg/WrenchStamped"](header=self.header(ns, "tcp"), wrench=w)

    def metrics(self, ns: int, values: Dict[str, float]) -> Any:
        kv = self.t["diagnostic_msgs/msg/KeyValue"]
        status = self.t["diagnostic_msgs/msg/DiagnosticStatus"](
            level=0,
            name="plastr/metrics",
            message="",
            hardware_id="plastr",
            values=[kv(key=k, value=repr(float(v))) for k, v in values.items()],
        )
        return self.t["diagnostic_msgs/msg/DiagnosticArray"](header=self.header(ns, "wall"), status=[status])


def grid_map_data(layer: np.ndarray) -> np.ndarray:
    """A map layer (rows up the wall, columns along it) as grid_map holds it: index
    (0, 0) at the (+x, +y) corner, column-major, float32."""
    return np.ascontiguousarray(np.asarray(layer, dtype=np.float32)[::-1, ::-1]).ravel()


def layer_of(data: Sequence[float], rows: int, cols: int) -> np.ndarray:
    """:func:`grid_map_data`'s inverse: the layer as the run's map holds it."""
    return np.asarray(data, dtype=np.float32).reshape(rows, cols)[::-1, ::-1]


def _quaternion(r: np.ndarray) -> Tuple[float, float, float, float]:
    """(w, x, y, z) of a rotation matrix (Shepperd's method), in Python's floats: a bag
    holds two for each joint state (its TF), and numpy's per-element indexing cost 20
    times as much for the same float64 arithmetic."""
    m = np.asarray(r, dtype=float)[:3, :3].tolist()
    t = m[0][0] + m[1][1] + m[2][2]
    if t > 0:
        s = math.sqrt(t + 1.0) * 2
        return 0.25 * s, (m[2][1] - m[1][2]) / s, (m[0][2] - m[2][0]) / s, (m[1][0] - m[0][1]) / s
    d = [m[0][0], m[1][1], m[2][2]]
    i = d.index(max(d))  # the first of equal ones, as numpy's argmax
    j, k = (i + 1) % 3, (i + 2) % 3
    s = math.sqrt(1.0 + m[i][i] - m[j][j] - m[k][k]) * 2
    q = [0.0, 0.0, 0.0]
    q[i] = 0.25 * s
    q[j] = (m[j][i] + m[i][j]) / s
    q[k] = (m[k][i] + m[i][k]) / s
    return (m[k][j] - m[j][k]) / s, q[0], q[1], q[2]


def _ns(seconds: float) -> int:
    return int(round(seconds * _NS))


def _events(out: Path) -> Iterator[Tuple[str, int, Any]]:
    """The run folder's records as (kind, time ns, payload), in time order."""
    run = json.loads((out / "run.json").read_text())
    state = json.loads((out / "state.json").read_text())
    cell = run["cell"]
    first = Scene.load(out / "maps" / "map-00000.npz")
    target = first.target_height
    yield "static", 0, {"surface": np.asarray(cell["surface"]), "camera": np.asarray(cell["camera_pose"])}
    camera = (
        json.loads((out / "frames" / "camera.json").read_text()) if (out / "frames" / "camera.json").exists() else None
    )
    t = 0.0
    yield from _capture(out, 0, t, camera)
    yield "map", _ns(t), _map(out, 0, target)
    yield "metrics", _ns(t), _metrics(state, 0)
    for i, a in enumerate(state["actions"]):
        t += a.get("plan", 0.0)
        start, goal = a["sweep"][:2], a["sweep"][2:]
        f = a.get("fraction", 1.0)
        got = (start[0] + f * (goal[0] - start[0]), start[1] + f * (goal[1] - start[1]))
        yield "planned", _ns(t), (i, start, goal, target)
        motion = out / "motions" / f"motion-{i:05d}.json"
        if motion.exists():
            m = json.loads(motion.read_text())
            for p in m["trajectory"]:
                yield "joints", _ns(t + p["t"]), (m["joint_names"], p["q"], m["tool"])
        stroke = out / "strokes" / f"stroke-{i:05d}.json"
        if stroke.exists():
            s = json.loads(stroke.read_text())["stroke"]
            for ts, force in zip(s["times"], s["force"]):
                yield "wrench", _ns(t + ts), force
        t += a.get("seconds", 0.0)
        yield "executed", _ns(t), (i, start, got, target)
        if a["status"] == "done":
            yield from _capture(out, i + 1, t, camera)
            yield "map", _ns(t), _map(out, i + 1, target)
            yield "metrics", _ns(t), _metrics(state, i + 1)


def _capture(out: Path, k: int, t: float, camera: Optional[Dict[str, Any]]) -> Iterator[Tuple[str, int, Any]]:
    path = out / "frames" / f"frames-{k:05d}.npz"
    if camera is None or not path.exists():
        return
    with np.load(path) as f:
        depth = f["depth"]
    for j, d in enumerate(depth):
        yield "image", _ns(t) + j, (d, camera)


def _map(out: Path, k: int, target: float) -> Dict[str, Any]:
    measured = Scene.load(out / "maps" / f"map-{k:05d}.npz")
    belief = None
    window = out / "window" / f"pair-{k + 1:05d}.npz"
    if window.exists():
        with np.load(window) as w:
            belief = np.asarray(w["before"], dtype=float)
    from .._core import Simulator

    return map_event(measured.elevation_map, target, Simulator(measured).work_cells, belief)


def map_event(em: Any, target: float, work: np.ndarray, belief: Optional[np.ndarray] = None) -> Dict[str, Any]:
    """A ``map`` event's payload: the layers of ``em`` (an ElevationMap) against
    ``target``, ``completed`` NaN off ``work`` (a bool mask), ``belief`` the map planned
    on (default: ``em`` itself)."""
    dev = em.data - target
    completed = np.where(work, (np.abs(dev) <= COMPLETED_TOLERANCE).astype(float), np.nan)
    return {
        "layers": {
            "elevation": em.data,
            "belief": em.data if belief is None else belief,
            "deviation": dev,
            "completed": completed,
        },
        "resolution": em.resolution,
        "origin": em.origin,
    }


def _metrics(state: Dict[str, Any], k: int) -> Dict[str, float]:
    from ..experiments.records import named_all

    return named_all({s: ms[k] for s, ms in run_metrics(state).items()})


def run_metrics(state: Dict[str, Any]) -> Dict[str, List[Dict[str, float]]]:
    """A run's metrics by source (``{"true": [...], "measured": [...], "raw": [...]}``) as
    its ``state.json`` holds them (:func:`plastr.experiments.records.series_key`): the
    measured (corrected by the loop's estimate of the camera's error), the raw where the
    run corrected it, and the true where the run had a simulated world. A state written
    before the names said which held the truth as ``metrics``, the world's only where it
    kept the world's log (else the measured, repeated)."""
    from ..experiments import records

    out = {"measured": state.get(records.series_key("measured"), [])}
    raw = state.get(records.series_key("raw"))
    if raw is not None:
        out["raw"] = raw
    true = state.get(records.series_key("true"))
    if true is None and "world_log" in state:
        true = state.get("metrics")
    return {"true": true, **out} if true is not None else out


def record_events(record: Any) -> List[Tuple[str, int, Any]]:
    """An experiment's episode (:class:`plastr.experiments.records.Record`) as a bag's
    events, its states replayed from its sweeps (:func:`plastr.experiments.records.replay`:
    the simulator, or the world it ran in with its seed, which reproduces the recorded
    true states): the wall before and after each sweep, each sweep, the recorded metrics
    (and the measured ones, where the episode has them), on a clock of each sweep's
    length at the robot's stroke speed."""
    from .._core import Simulator
    from ..experiments.records import named_all, replay
    from .kinematics import STROKE_SPEED

    state = replay(record)
    target = state.target_height
    work = Simulator(state.scene).work_cells

    def values(k: int) -> Dict[str, float]:
        measured, raw = record.measured_metrics, record.raw_metrics
        return named_all(
            {
                "true": record.metrics[k],
                "measured": None if measured is None else measured[k],
                "raw": None if raw is None else raw[k],
            }
        )

    events: List[Tuple[str, int, Any]] = [
        ("map", 0, map_event(state.elevation_map(), target, work)),
        ("metrics", 0, values(0)),
    ]
    t = 0.0
    for k, s in enumerate(record.sweeps[: record.actions_used if record.actions_used >= 0 else None]):
        a, b = tuple(s.start), tuple(s.goal)
        events.append(("planned", _ns(t), (k, a, b, target)))
        state.sweep(a, b)
        t += math.hypot(b[0] - a[0], b[1] - a[1]) / STROKE_SPEED
        events.append(("executed", _ns(t), (k, a, b, target)))
        events.append(("map", _ns(t), map_event(state.elevation_map(), target, work)))
        events.append(("metrics", _ns(t), values(k + 1)))
    return events


def write_experiment_bags(out: Any, overwrite: bool = False) -> List[Path]:
    """Each episode of the experiment folder ``out`` as a bag in ``out/bags/<scenario>-<planner>-<seed>/``
    (:func:`record_events`); returns their folders."""
    from ..experiments.records import load_records

    _rosbags()
    out = Path(out)
    records = load_records(out)
    if not records:
        raise InvalidValueError(f"{out} holds no experiment episodes (episodes.jsonl)")
    written = []
    for r in records:
        name = "-".join(str(p) for p in r.key).replace("/", "_")
        bag = out / "bags" / name
        _fresh(bag, overwrite)
        bag.parent.mkdir(parents=True, exist_ok=True)
        written.append(write_events(bag, record_events(r)))
    return written


def _fresh(bag: Path, overwrite: bool) -> None:
    if bag.exists():
        if not overwrite:
            raise InvalidValueError(f"{bag} exists: pass overwrite=True (--overwrite) to write it again")
        import shutil

        shutil.rmtree(bag)


def write_bag(out: Any, overwrite: bool = False) -> Path:
    """Writes the run folder ``out``'s bag into ``out/bag`` (see the module) and returns
    its folder; ``overwrite`` replaces one written before."""
    _rosbags()
    out = Path(out)
    if not (out / "run.json").exists() or not (out / "state.json").exists():
        raise InvalidValueError(f"{out} holds no trowelling run (run.json and state.json)")
    bag = out / BAG
    _fresh(bag, overwrite)
    cell = json.loads((out / "run.json").read_text())["cell"]
    robot = Robot.ur10(tool=np.asarray(cell["tool"], dtype=float))
    return write_events(bag, _events(out), robot)


def is_bag(folder: Any) -> bool:
    """Whether ``folder`` holds a rosbag2 (its ``metadata.yaml``)."""
    return (Path(folder) / "metadata.yaml").is_file()


def bag_events(bag: Any) -> List[Tuple[str, int, Any]]:
    """:func:`write_events`' inverse: the events of a bag plastr wrote (a run's, an
    experiment episode's, a wall run's), read back with ``rosbags``, for
    :meth:`plastr.robot.view.View.replay`: the maps (their layers), the sweeps, the joint
    states and the metrics; the camera's images, the force and the TF are left out (the
    view draws the arm from the joints)."""
    _rosbags()
    from rosbags.highlevel import AnyReader

    bag = Path(bag)
    if not is_bag(bag):
        raise InvalidValueError(f"{bag} holds no bag (metadata.yaml)")
    events: List[Tuple[str, int, Any]] = []
    count = {"planned": 0, "executed": 0}
    read = ("/plastr/map", "/plastr/sweep/planned", "/plastr/sweep/executed", "/joint_states", "/plastr/metrics")
    with AnyReader([bag], default_typestore=_store()) as r:
        # only the topics read back are decoded: a run's TF, forces and images were half the time
        for c, ns, raw in r.messages(connections=[c for c in r.connections if c.topic in read]):
            msg: Any = r.deserialize(raw, c.msgtype)  # a message class rosbags builds from its definition
            if c.topic == "/plastr/map":
                info = msg.info
                rows, cols = round(info.length_y / info.resolution), round(info.length_x / info.resolution)
                centre = info.pose.position
                layers = {k: layer_of(d.data, rows, cols).astype(float) for k, d in zip(msg.layers, msg.data)}
                origin = (centre.x - info.length_x / 2, centre.y - info.length_y / 2)
                events.append(("map", ns, {"layers": layers, "resolution": info.resolution, "origin": origin}))
            elif c.topic in ("/plastr/sweep/planned", "/plastr/sweep/executed"):
                kind = c.topic.rsplit("/", 1)[1]
                for m in msg.markers:
                    a, b = m.points[0], m.points[1]
                    events.append((kind, ns, (count[kind], (a.x, a.y), (b.x, b.y), a.z)))
                    count[kind] += 1
            elif c.topic == "/joint_states":
                events.append(("joints", ns, (list(msg.name), np.asarray(msg.position, dtype=float), None)))
            elif c.topic == "/plastr/metrics":
                events.append(("metrics", ns, {kv.key: float(kv.value) for kv in msg.status[0].values}))
    return events


def write_events(bag: Path, events: Iterable[Tuple[str, int, Any]], robot: Optional[Robot] = None) -> Path:
    """Writes ``events`` ((kind, time ns, payload) as :func:`_events` yields them: a run
    folder's, or a wall run's) as a bag at ``bag`` (which must not exist); a topic is in
    the bag where some event fills it. ``robot`` gives the TF of joint states."""
    _rosbags()
    from rosbags.rosbag2 import StoragePlugin, Writer

    store = _store()
    msgs = _Messages(store)
    ordered = sorted(events, key=lambda e: e[1])
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns: Dict[str, Any] = {}

        def put(topic: str, ns: int, msg: Any) -> None:
            if topic not in conns:
                conns[topic] = w.add_connection(topic, TOPICS[topic], typestore=store)
            w.write(conns[topic], ns, store.serialize_cdr(msg, TOPICS[topic]))

        for kind, ns, p in ordered:
            if kind == "static":
                put(
                    "/tf_static",
                    ns,
                    msgs.tf(
                        [
                            msgs.transform(ns, "base_link", "wall", p["surface"]),
                            msgs.transform(ns, "wall", "camera", p["camera"]),
                        ]
                    ),
                )
            elif kind == "map":
                put("/plastr/map", ns, msgs.grid_map(ns, p["layers"], p["resolution"], p["origin"]))
            elif kind == "metrics":
                put("/plastr/metrics", ns, msgs.metrics(ns, p))
            elif kind in ("planned", "executed"):
                i, a, b, z = p
                put(f"/plastr/sweep/{kind}", ns, msgs.arrows(ns, kind, [(a, b)], z))
            elif kind == "joints":
                names, q, _ = p
                put("/joint_states", ns, msgs.joint_state(ns, names, q))
                if robot is not None:
                    frames = robot.frames(q)
                    put(
                        "/tf",
                        ns,
                        msgs.tf(
                            [
                                msgs.transform(ns, "base_link", "tool0", frames[-2]),
                                msgs.transform(ns, "base_link", "tcp", frames[-1]),
                            ]
                        ),
                    )
            elif kind == "wrench":
                put("/plastr/wrench", ns, msgs.wrench(ns, float(p)))
            elif kind == "image":
                depth, cam = p
                put("/camera/depth/image_raw", ns, msgs.image(ns, depth))
                put("/camera/depth/camera_info", ns, msgs.camera_info(ns, cam))
    return bag
