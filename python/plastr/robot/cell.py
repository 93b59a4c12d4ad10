"""A robot cell, set up once and saved as one JSON file that everything else reads.

A :class:`Cell` holds where the wall is in the robot's base (``surface``, the 4×4
base-from-surface pose of plastr's map frame: x, y on the wall, z its normal towards
the robot), the work area and the grid its maps are made on, where the camera is
(``camera_pose``, surface_from_camera, OpenCV axes; the camera is fixed beside the arm),
the arm's posture out of the camera's view while it senses (``sense_q``), the trowel's
TCP (``tool``, tool0-from-TCP), payload and blade (:class:`plastr.Trowel`), the stroke
(:class:`plastr.robot.arms.StrokeSettings`: contact force, its band, the deviation limit,
...), the speeds, and the safety limits (``safety``).

Setting one up (``plastr cell``, :func:`setup`):

1. **The wall** (:func:`fit_wall`): the arm in freedrive, the trowel's TCP (the middle
   of the blade's trailing edge) is touched on three or more points of the bare wall,
   the work area's corners among them; the poses are read over RTDE. A least-squares
   plane through them gives the surface's normal; its RMS residual is reported and
   refused past ``max_residual`` (2 mm by default: more is a wall that is not flat, or a
   point touched on plaster). The map's y is the wall's up (the base's z laid on the
   plane; on a table, the direction away from the base), x to the right as seen from
   the arm. The work area is the touched points' bounding box; the grid covers it with
   a bare ``margin`` around.
2. **The camera** (:func:`register_camera`): a scan of the bare wall fixes its plane in
   the camera's frame (:func:`plastr.sensing.fit_surface_pose`), which leaves the
   in-plane offset and rotation open. Those come from marks both the arm and the camera
   locate: small raised marks (a dab of filler, a screw head, 3–15 mm proud) on the bare
   wall, which the camera finds as blobs above the fitted plane (:func:`find_marks`) and
   the arm touches. The rigid in-plane transform between the two sets is fitted by least
   squares over every assignment of the marks (they need no order) and its RMS error is
   reported and refused past ``max_registration_error`` (5 mm by default, under two
   map cells of 3 mm).
3. TCP, payload, contact force, stroke and safety limits come from the command line or
   their defaults and are written with the rest.

:meth:`Cell.simulated` is the default cell of the simulated robot: a UR10 with the
built-in wall placed by :func:`plastr.robot.wall_pose` and the simulated world's
camera, whose envelope refuses no sweep the planners make.
"""

from __future__ import annotations

import itertools
import json
import math
import os
from dataclasses import MISSING, dataclass, field, fields, replace
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Tuple, Union

import numpy as np
import numpy.typing as npt

from .. import _args, _core
from .._core import ElevationMap, Trowel
from .._files import atomic_write
from ..errors import InvalidTypeError, InvalidValueError
from ..scene import Scene
from ..sensing.depth import as_metres, fit_surface_pose, median_depth
from .arms import StrokeSettings
from .kinematics import APPROACH, APPROACH_SPEED, STROKE_SPEED, UR10_HOME, Robot, contact_pose, trowel_tool, wall_pose
from .safety import Envelope

__all__ = [
    "CELL_FORMAT",
    "Cell",
    "CellError",
    "Grid",
    "fit_wall",
    "find_marks",
    "register_camera",
    "setup",
]

PathLike = Union[str, "os.PathLike[str]"]
Array = npt.NDArray[np.float64]

CELL_FORMAT = "plastr-cell"
CELL_VERSION = 1
#: Largest RMS distance (m) of the touched points from their plane the wall fit accepts.
MAX_WALL_RESIDUAL = 0.002
#: The RTDE watchdog's frequencies a cell may ask for, Hz.
WATCHDOG_RANGE = (0.5, 500.0)
#: How far in front of the base the simulated cell's wall stands, m: at wall_pose()'s
#: 0.75 m the elbow folds to within 5 mm of the plaster piled at the work area's top edge
#: (the envelope refuses the sweeps there); at 0.85 m every sweep is accepted and every
#: point of the work area still reached in all 8 stroke directions.
SIMULATED_WALL_DISTANCE = 0.85
#: How far out from the wall the simulated cell's arm holds the blade while it senses, m.
SENSE_STANDOFF = 0.3
#: How far out from the wall each sweep's joint moves begin and end, m (the cell's
#: ``standoff``): from there the blade moves in and out along the normal.
STANDOFF = 0.25
#: Largest RMS error (m) of the camera's in-plane registration accepted.
MAX_REGISTRATION_ERROR = 0.005


class CellError(InvalidValueError):
    """A cell file or a set-up measurement that cannot be used; the message says why."""


@dataclass(frozen=True)
class Grid:
    """The grid the cell's maps are made on: cell size (m), the corner (x, y, m) and
    (rows, cols), rows along y."""

    resolution: float
    origin: Tuple[float, float]
    shape: Tuple[int, int]

    def __post_init__(self) -> None:
        object.__setattr__(self, "resolution", _args.real(self.resolution, "resolution", positive=True))
        object.__setattr__(self, "origin", _args.reals(self.origin, "origin", 2))
        rows, cols = self.shape
        if not all(isinstance(v, (int, np.integer)) and v > 0 for v in (rows, cols)) or rows * cols > 10**8:
            raise CellError(f"grid shape must be two positive ints (at most 1e8 cells), got {self.shape!r}")
        object.__setattr__(self, "shape", (int(rows), int(cols)))

    @classmethod
    def covering(cls, area: Tuple[float, float, float, float], resolution: float, margin: float) -> "Grid":
        """A grid over ``area`` (x0, y0, x1, y1) with ``margin`` m around it."""
        x0, y0, x1, y1 = area
        cols = max(1, math.ceil((x1 - x0 + 2 * margin) / resolution))
        rows = max(1, math.ceil((y1 - y0 + 2 * margin) / resolution))
        return cls(resolution, (x0 - margin, y0 - margin), (rows, cols))


def _matrix(v: Any, name: str) -> Array:
    return _args.pose(v, name)


@dataclass(frozen=True)
class Cell:
    """A robot cell (see the module): every field SI. Each sweep's joint move comes to
    ``standoff`` m out from the plane, the blade goes in along the normal to ``approach``
    m, searches for contact, strokes at ``stroke_speed``, and backs out the same way
    (``approach_speed`` near the wall). ``safety`` is the safety
    envelope every motion is checked against (:class:`plastr.robot.safety.Envelope`);
    ``fit`` what the set-up measured (residuals, points), for people."""

    surface: Array
    work_area: Tuple[float, float, float, float]
    grid: Grid
    camera_pose: Array
    sense_q: Tuple[float, ...] = UR10_HOME
    tool: Array = field(default_factory=trowel_tool)
    payload_mass: float = 1.5
    payload_cog: Tuple[float, float, float] = (0.0, 0.0, 0.1)
    trowel: Trowel = field(default_factory=Trowel)
    nu: float = _core.DEFAULT_NU
    stroke: StrokeSettings = field(default_factory=StrokeSettings)
    stroke_speed: float = STROKE_SPEED
    approach: float = APPROACH
    approach_speed: float = APPROACH_SPEED
    standoff: float = STANDOFF
    speed_slider: float = 1.0
    watchdog: float = 1.0
    safety: Envelope = field(default_factory=Envelope)
    fit: Dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "surface", _matrix(self.surface, "surface"))
        object.__setattr__(self, "camera_pose", _matrix(self.camera_pose, "camera_pose"))
        object.__setattr__(self, "tool", _matrix(self.tool, "tool"))
        x0, y0, x1, y1 = _args.reals(self.work_area, "work_area", 4)
        if not (x1 > x0 and y1 > y0):
            raise CellError(f"work_area must be (x0, y0, x1, y1) with x1 > x0 and y1 > y0, got {self.work_area}")
        object.__setattr__(self, "work_area", (x0, y0, x1, y1))
        if not isinstance(self.grid, Grid):
            raise InvalidTypeError(f"grid must be a plastr.robot.cell.Grid, got {type(self.grid).__name__}")
        object.__setattr__(self, "sense_q", _args.reals(self.sense_q, "sense_q", len(UR10_HOME)))
        object.__setattr__(self, "payload_mass", _args.real(self.payload_mass, "payload_mass", minimum=0.0))
        object.__setattr__(self, "payload_cog", _args.reals(self.payload_cog, "payload_cog", 3))
        if not isinstance(self.trowel, _core.Trowel):
            raise InvalidTypeError(f"trowel must be a plastr.Trowel, got {type(self.trowel).__name__}")
        if not isinstance(self.stroke, StrokeSettings):
            raise InvalidTypeError(f"stroke must be plastr.robot.arms.StrokeSettings, got {type(self.stroke).__name__}")
        for k in ("stroke_speed", "approach_speed", "standoff"):
            object.__setattr__(self, k, _args.real(getattr(self, k), k, positive=True))
        # any sign: a station of a whole wall may hold less than the wall's target asks
        object.__setattr__(self, "nu", _args.real(self.nu, "nu"))
        lo, hi = WATCHDOG_RANGE  # below it the watchdog no longer bounds the search for contact
        object.__setattr__(self, "watchdog", _args.real(self.watchdog, "watchdog", minimum=lo, maximum=hi))
        if not isinstance(self.fit, dict):
            raise InvalidTypeError(f"fit must be a dict, got {type(self.fit).__name__}")
        object.__setattr__(self, "approach", _args.real(self.approach, "approach", positive=True))
        object.__setattr__(
            self, "speed_slider", _args.real(self.speed_slider, "speed_slider", positive=True, maximum=1)
        )
        if not isinstance(self.safety, Envelope):
            raise InvalidTypeError(f"safety must be a plastr.robot.safety.Envelope, got {type(self.safety).__name__}")
        env = self.safety
        if self.stroke.contact_force > env.max_force:
            raise CellError(
                f"the contact force {self.stroke.contact_force:g} N exceeds the envelope's {env.max_force:g} N"
            )
        if self.stroke_speed > env.max_stroke_speed:
            raise CellError(
                f"the stroke speed {self.stroke_speed:g} m/s exceeds the envelope's {env.max_stroke_speed:g} m/s"
            )

    @classmethod
    def defaults(cls) -> Dict[str, Any]:
        """The fields' defaults, by name (those that have one)."""
        out: Dict[str, Any] = {}
        for f in fields(cls):
            if f.default is not MISSING:
                out[f.name] = f.default
            elif f.default_factory is not MISSING:
                out[f.name] = f.default_factory()
        return out

    # -- what the rest reads -----------------------------------------------------------
    def scene(self, first: ElevationMap) -> Scene:
        """The scene of the wall as first measured: the map with the cell's work area,
        trowel and ν (its target height is fixed by this first measurement)."""
        return Scene(first, self.work_area, self.trowel, self.nu)

    @property
    def base_from_camera(self) -> Array:
        out: Array = self.surface @ self.camera_pose
        return out

    def replace(self, **changes: Any) -> "Cell":
        return replace(self, **changes)

    # -- the simulated robot's cell ----------------------------------------------------
    @classmethod
    def simulated(cls, scene: Scene, camera_pose: npt.ArrayLike, **changes: Any) -> "Cell":
        """The default cell of the simulated robot on ``scene``: the wall placed by
        :func:`plastr.robot.wall_pose` :data:`SIMULATED_WALL_DISTANCE` in front of a UR10
        (the work area's centre straight ahead), the map's grid, ``camera_pose`` (the simulated world's), and the
        arm sensing with the blade :data:`SENSE_STANDOFF` out from the work area's centre."""
        em = scene.elevation_map
        x0, y0, x1, y1 = scene.work_area
        centre = ((x0 + x1) / 2, (y0 + y1) / 2)
        surface = wall_pose(distance=SIMULATED_WALL_DISTANCE, centre=centre)
        # senses with the blade SENSE_STANDOFF out from the work area's centre, facing the
        # wall: the joint moves to and from every sweep stay clear of it (from the
        # UR10's home they swing the wrist through the wall)
        robot = Robot.ur10()
        ready = robot.ik(contact_pose(surface, (*centre, 0.0), (0.0, 1.0), 0.0, lift=SENSE_STANDOFF), robot.start())
        cell = cls(
            surface=surface,
            work_area=scene.work_area,
            grid=Grid(em.resolution, em.origin, em.shape),
            camera_pose=np.asarray(camera_pose, dtype=float),
            sense_q=tuple(float(v) for v in ready[0]),
            trowel=scene.trowel,
            nu=scene.nu,
        )
        return cell.replace(**changes) if changes else cell

    # -- the file ----------------------------------------------------------------------
    def to_json(self) -> Dict[str, Any]:
        return {
            "format": CELL_FORMAT,
            "version": CELL_VERSION,
            "surface": self.surface.tolist(),
            "work_area": list(self.work_area),
            "grid": {
                "resolution": self.grid.resolution,
                "origin": list(self.grid.origin),
                "shape": list(self.grid.shape),
            },
            "camera_pose": self.camera_pose.tolist(),
            "sense_q": list(self.sense_q),
            "tool": self.tool.tolist(),
            "payload": {"mass": self.payload_mass, "cog": list(self.payload_cog)},
            "trowel": self.trowel.as_dict(),
            "nu": self.nu,
            "stroke": self.stroke.to_json(),
            "stroke_speed": self.stroke_speed,
            "approach": self.approach,
            "approach_speed": self.approach_speed,
            "standoff": self.standoff,
            "speed_slider": self.speed_slider,
            "watchdog": self.watchdog,
            "safety": self.safety.to_json(),
            "fit": dict(self.fit),
        }

    @classmethod
    def from_json(cls, doc: Any, where: str = "cell") -> "Cell":
        if not isinstance(doc, dict) or doc.get("format") != CELL_FORMAT:
            raise CellError(f'{where}: not a plastr cell (no "format": "{CELL_FORMAT}")')
        if doc.get("version") != CELL_VERSION:
            raise CellError(f"{where}: cell version {doc.get('version')!r}; this plastr reads {CELL_VERSION}")
        known = {"format", "version", "payload", *cls.__dataclass_fields__} - {"payload_mass", "payload_cog"}
        unknown = sorted(set(doc) - known)
        if unknown:
            raise CellError(f"{where}: unknown cell setting {unknown[0]!r}")
        try:
            g = doc["grid"]
            args: Dict[str, Any] = {
                "surface": doc["surface"],
                "work_area": doc["work_area"],
                "grid": Grid(g["resolution"], tuple(g["origin"]), tuple(g["shape"])),
                "camera_pose": doc["camera_pose"],
            }
        except (KeyError, TypeError) as e:
            raise CellError(f"{where}: the cell lacks {e}") from None
        for k in (
            "sense_q",
            "tool",
            "nu",
            "stroke_speed",
            "approach",
            "approach_speed",
            "standoff",
            "speed_slider",
            "watchdog",
        ):
            if k in doc:
                args[k] = doc[k]
        try:
            if "payload" in doc:
                args["payload_mass"] = doc["payload"]["mass"]
                args["payload_cog"] = tuple(doc["payload"]["cog"])
            args["fit"] = doc.get("fit", {})
            args["safety"] = Envelope.from_json(doc.get("safety", {}))
            if "trowel" in doc:
                args["trowel"] = Trowel(**doc["trowel"])
            if "stroke" in doc:
                args["stroke"] = StrokeSettings.from_json(doc["stroke"])
            return cls(**args)
        except (InvalidValueError, InvalidTypeError, TypeError, KeyError) as e:
            raise CellError(f"{where}: {e}") from None

    def save(self, path: PathLike) -> Path:
        p = Path(path)
        atomic_write(p, (json.dumps(self.to_json(), indent=1) + "\n").encode())
        return p

    @classmethod
    def load(cls, path: PathLike) -> "Cell":
        """The cell of a file :meth:`save` wrote; a file that is no cell raises
        :class:`CellError` saying why."""
        with open(path, encoding="utf-8") as f:
            try:
                doc = json.load(f)
            except json.JSONDecodeError as e:
                raise CellError(f"{path}: not JSON ({e})") from None
        return cls.from_json(doc, str(path))


# -- set-up ----------------------------------------------------------------------------
def fit_wall(points: npt.ArrayLike, max_residual: float = MAX_WALL_RESIDUAL) -> Tuple[Array, float]:
    """The surface pose (base-from-surface, 4×4) of the plane through ``points`` (N × 3,
    the TCP touched on the bare wall, robot base frame, N ≥ 3) and the RMS distance of
    the points from it. The normal points towards the base; y is the base's z laid on
    the plane (on a near-horizontal surface: the direction from the base to the points),
    x = y × normal; the origin is the points' centroid on the plane. Raises
    :class:`CellError` when the points do not span a plane or the residual exceeds
    ``max_residual``."""
    p = _args.array(points, "points")
    if p.ndim != 2 or p.shape[1] != 3 or len(p) < 3:
        raise CellError(f"the wall needs at least 3 touched points (N x 3), got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise CellError("the touched points must be finite")
    max_residual = _args.real(max_residual, "max_residual", positive=True)
    c = p.mean(axis=0)
    _, sv, vt = np.linalg.svd(p - c, full_matrices=False)
    if sv[1] <= 1e-3 * max(sv[0], 1e-12) or sv[0] < 1e-3:
        raise CellError("the touched points lie on a line: touch at least 3 points that are not in a row")
    n = vt[2] if vt[2] @ -c > 0 else -vt[2]  # towards the base (at the origin)
    residual = float(np.sqrt(np.mean(((p - c) @ n) ** 2)))
    if residual > max_residual:
        raise CellError(
            f"the touched points are {residual * 1e3:.2f} mm RMS off their plane (at most {max_residual * 1e3:g} mm): "
            "touch the bare wall, not plaster, and check the TCP"
        )
    up = np.array([0.0, 0.0, 1.0]) - n * n[2]
    if np.linalg.norm(up) < 0.3:  # a table: y away from the base
        up = c - n * (n @ c)
        up[2] = 0.0
        up -= n * (n @ up)
    y = up / np.linalg.norm(up)
    x = np.cross(y, n)
    t = np.eye(4)
    t[:3, 0], t[:3, 1], t[:3, 2], t[:3, 3] = x, y, n, c - n * (n @ (c - c))
    return t, residual


def work_area_of(surface: npt.ArrayLike, points: npt.ArrayLike) -> Tuple[float, float, float, float]:
    """The bounding box (x0, y0, x1, y1) of ``points`` (N × 3, base frame) in the surface
    frame."""
    s = _args.pose(surface, "surface")
    p = _args.array(points, "points")
    local = (np.linalg.inv(s) @ np.c_[p, np.ones(len(p))].T).T[:, :2]
    return (float(local[:, 0].min()), float(local[:, 1].min()), float(local[:, 0].max()), float(local[:, 1].max()))


def find_marks(
    depth: npt.ArrayLike,
    camera: _core.CameraModel,
    surface_from_camera: npt.ArrayLike,
    height: Tuple[float, float] = (0.003, 0.015),
    min_points: int = 5,
) -> Array:
    """The marks on a bare wall the camera sees: connected blobs of pixels whose points
    stand ``height`` (m, low–high) proud of the surface, each as its centroid (x, y) in
    the surface frame (K × 2, largest blob first; blobs under ``min_points`` pixels are
    noise)."""
    d = as_metres(depth)
    pose = _args.pose(surface_from_camera, "surface_from_camera")
    pts = _core.depth_to_points(d, camera, pose)  # valid pixels, row-major
    valid = np.isfinite(d).ravel()
    z = np.full(d.size, np.nan)
    z[valid] = pts[:, 2]
    lo, hi = height
    raised = ((z >= lo) & (z <= hi)).reshape(d.shape)
    labels = _components(raised)
    xy = np.full((d.size, 2), np.nan)
    xy[valid] = pts[:, :2]
    marks = []
    for k in range(1, int(labels.max()) + 1):
        sel = (labels == k).ravel()
        if sel.sum() >= min_points:
            # its top face: a camera off the mark's axis also sees the side towards it,
            # which would pull the centroid that way
            top = sel & (z >= lo + 0.7 * (np.nanmax(np.where(sel, z, np.nan)) - lo))
            marks.append((int(sel.sum()), xy[top].mean(axis=0)))
    marks.sort(key=lambda m: -m[0])
    return np.array([m[1] for m in marks]).reshape(-1, 2)


def _components(mask: npt.NDArray[np.bool_]) -> npt.NDArray[np.int64]:
    """4-connected components of ``mask`` (0 background, 1.. blobs)."""
    labels = np.zeros(mask.shape, dtype=np.int64)
    rows, cols = mask.shape
    k = 0
    for r0, c0 in zip(*np.nonzero(mask)):
        if labels[r0, c0]:
            continue
        k += 1
        stack = [(r0, c0)]
        labels[r0, c0] = k
        while stack:
            r, c = stack.pop()
            for rr, cc in ((r + 1, c), (r - 1, c), (r, c + 1), (r, c - 1)):
                if 0 <= rr < rows and 0 <= cc < cols and mask[rr, cc] and not labels[rr, cc]:
                    labels[rr, cc] = k
                    stack.append((rr, cc))
    return labels


def register_camera(
    bare: npt.ArrayLike,
    camera: _core.CameraModel,
    surface: npt.ArrayLike,
    touched: npt.ArrayLike,
    max_error: float = MAX_REGISTRATION_ERROR,
) -> Tuple[Array, float]:
    """surface_from_camera and its RMS registration error (m): the plane from the bare
    wall's depth image ``bare`` (:func:`plastr.sensing.fit_surface_pose`), the in-plane
    offset and rotation from the marks the camera finds on it (:func:`find_marks`)
    matched to the marks the arm ``touched`` (N × 3, base frame; N ≥ 2, the same marks
    in any order) by the least-squares rigid fit of the best assignment. Raises
    :class:`CellError` when the camera sees fewer marks than were touched or the error
    exceeds ``max_error``."""
    fitted = fit_surface_pose(bare, camera)  # surface'_from_camera: the plane, in-plane pose open
    t = _args.array(touched, "touched")
    if t.ndim != 2 or t.shape[1] != 3 or len(t) < 2:
        raise CellError(f"the registration needs at least 2 touched marks (N x 3), got shape {t.shape}")
    max_error = _args.real(max_error, "max_error", positive=True)
    s = _args.pose(surface, "surface")
    arm = (np.linalg.inv(s) @ np.c_[t, np.ones(len(t))].T).T[:, :2]
    seen = find_marks(bare, camera, fitted)
    if len(seen) < len(arm):
        raise CellError(
            f"the camera finds {len(seen)} marks on the bare wall, {len(arm)} were touched: check that the marks "
            "stand 3-15 mm proud and are in view"
        )
    best = _match(seen, arm)
    err, r, off = best
    if err > max_error:
        raise CellError(
            f"the camera's registration error is {err * 1e3:.1f} mm RMS (at most {max_error * 1e3:g} mm): "
            "touch the marks' centres and check that nothing else stands proud of the wall"
        )
    inplane = np.eye(4)
    inplane[:2, :2], inplane[:2, 3] = r, off
    out: Array = inplane @ fitted
    return out, err


def _match(seen: Array, arm: Array) -> Tuple[float, Array, Array]:
    """The in-plane rigid transform taking the camera's marks ``seen`` (K × 2, K ≥ N) onto
    the arm's ``arm`` (N × 2), the marks in no order: every pair of arm marks against
    every ordered pair of seen ones as far apart (within 1 cm) fixes a transform; each
    arm mark then takes the nearest seen one, and the best assignment is refitted by
    least squares. (RMS error, R, t). O(N² K²), not every permutation."""
    best: Optional[Tuple[float, Array, Array, float]] = None
    d_arm = np.linalg.norm(arm[:, None] - arm[None], axis=2)
    d_seen = np.linalg.norm(seen[:, None] - seen[None], axis=2)
    for i, j in itertools.combinations(range(len(arm)), 2):
        for a, b in itertools.permutations(range(len(seen)), 2):
            if abs(d_arm[i, j] - d_seen[a, b]) > 0.01:
                continue
            r, off = _rigid2(seen[[a, b]], arm[[i, j]])
            moved = seen @ r.T + off
            pick = np.argmin(np.linalg.norm(moved[None, :] - arm[:, None], axis=2), axis=1)
            if len(set(pick.tolist())) < len(arm):
                continue  # two arm marks on one seen mark
            r, off = _rigid2(seen[pick], arm)
            err = float(np.sqrt(np.mean(np.sum((seen[pick] @ r.T + off - arm) ** 2, axis=1))))
            # marks in a symmetric pattern fit two ways as well: the one with the camera's
            # x nearest the map's (as a camera set up facing the wall has it) wins
            turn = abs(float(np.arctan2(r[1, 0], r[0, 0])))
            if best is None or err < best[0] - 1e-4 or (err < best[0] + 1e-4 and turn < best[3]):
                best = (err, r, off, turn)
    if best is None:
        raise CellError(
            "no two marks the camera sees lie as far apart as two marks the arm touched: check that the touched "
            "marks are the ones in view"
        )
    return best[:3]


def _rigid2(a: Array, b: Array) -> Tuple[Array, Array]:
    """The rotation R (2×2, det 1) and offset t minimising Σ |R a_i + t − b_i|²."""
    ca, cb = a.mean(axis=0), b.mean(axis=0)
    u, _, vt = np.linalg.svd((a - ca).T @ (b - cb))
    d = np.sign(np.linalg.det(vt.T @ u.T)) or 1.0
    r = vt.T @ np.diag([1.0, d]) @ u.T
    return r, cb - r @ ca


def setup(
    arm: Any,
    camera: Any,
    touch: Callable[[str], Optional[Array]],
    frames: int = 10,
    resolution: float = 0.003,
    margin: float = 0.1,
    max_residual: float = MAX_WALL_RESIDUAL,
    max_registration_error: float = MAX_REGISTRATION_ERROR,
    say: Callable[[str], None] = print,
    **settings: Any,
) -> Cell:
    """Sets a cell up with ``arm`` (:class:`plastr.robot.arms.UrArm`) and ``camera``
    (:mod:`plastr.robot.cameras`): ``touch(prompt)`` is asked for each touched point in
    turn and returns the TCP's pose then (the arm in freedrive; how a person answers:
    the command line reads the pose when they press Enter), or None when there are no
    more. First the wall's points (the work area's corners among them, at least 3),
    then the marks for the camera (at least 2), then the posture out of the camera's
    view. ``settings``: any other :class:`Cell` field (contact force through
    ``stroke``, payload, safety, ...)."""
    arm.teach(True)
    try:
        wall = _points(touch, "wall point", 3, say)
        surface, residual = fit_wall(wall, max_residual)
        say(f"wall: {len(wall)} points, {residual * 1e3:.2f} mm RMS off their plane")
        area = work_area_of(surface, wall)
        marks = _points(touch, "mark", 2, say)
        q = touch("move the arm out of the camera's view and press Enter")
        sense_q = tuple(float(v) for v in arm.c.getActualQ()) if q is not None else UR10_HOME
    finally:
        arm.teach(False)
    bare = median_depth(camera.capture(frames))
    camera_pose, error = register_camera(bare, camera.model, surface, marks, max_registration_error)
    say(f"camera: {len(marks)} marks, registration error {error * 1e3:.2f} mm RMS")
    fit = {
        "wall_points": np.asarray(wall).tolist(),
        "wall_residual": residual,
        "marks": np.asarray(marks).tolist(),
        "registration_error": error,
        "camera": {"fx": camera.model.fx, "fy": camera.model.fy, "cx": camera.model.cx, "cy": camera.model.cy},
    }
    return Cell(
        surface=surface,
        work_area=area,
        grid=Grid.covering(area, resolution, margin),
        camera_pose=camera_pose,
        sense_q=sense_q,
        fit=fit,
        **settings,
    )


def _points(touch: Callable[[str], Optional[Array]], what: str, least: int, say: Callable[[str], None]) -> Array:
    out: List[Array] = []
    while True:
        pose = touch(
            f"touch {what} {len(out) + 1} and press Enter" + (" (or 'd' when done)" if len(out) >= least else "")
        )
        if pose is None:
            if len(out) >= least:
                return np.array(out)
            say(f"at least {least} {what}s are needed, {len(out)} touched")
            continue
        out.append(np.asarray(pose, dtype=float)[:3, 3])
