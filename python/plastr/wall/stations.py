"""A wall wider and taller than one reach: the arm's base moved from station to station.

Coordinates: the whole wall is one map (x along the wall, to the robot's right; y up;
metres), as :func:`plastr.robot.wall_pose` places a map in front of the arm. A base
*position* (px, py) is the map point straight ahead of the base (wall_pose's
``centre``, ``height`` m above the base); moving the base along the wall changes px,
its lift changes py, and the wall stays ``Base.distance`` m in front of it.

- :class:`Base`: how the base moves (bounds along the wall and of the lift, speeds,
  settling and re-registration times, how far off a placed base may land).
- :func:`reach`: the station's work area relative to its position: a rectangle of
  points the arm reaches in every stroke direction and at every blade pitch, from any
  base placed within the placement error. The arm's reach is the same at every
  position on a flat wall (the base and the wall move together), so one computation,
  cached per process, serves every station and plan.
- :func:`plan_stations`: the positions whose work areas cover the wall with overlap
  bands between neighbours in the fewest stations it finds (rows or columns, each of
  its own rectangle of the reach), in serpentine order, with the base path and its
  time, the wall's cells no base position reaches, and lower bounds on the count.
- Bases (:class:`BaseDriver`): :class:`SimulatedBase` lands a few centimetres and a
  degree off, as drawn; :class:`ManualBase` tells a person where to move it.
- :func:`register_station`: the wall registered again at a station with the cell
  set-up's own fits (touched wall points: :func:`plastr.robot.cell.fit_wall`; touched marks;
  the camera: :func:`plastr.robot.cell.register_camera`), so that a sweep planned in map
  coordinates lands where it was planned (:meth:`Registration.executed`).
"""

from __future__ import annotations

import heapq
import io
import math
import os
import time
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Callable, Dict, List, Mapping, Optional, Protocol, Sequence, Tuple, Union, runtime_checkable

import numpy as np
import numpy.typing as npt

from .. import _args, _core
from .._core import ElevationMap, Trowel
from .._files import atomic_write
from ..errors import InvalidTypeError, InvalidValueError
from ..real.world import KINECT_NFOV, WorldSpec
from ..robot.cell import SIMULATED_WALL_DISTANCE, _rigid2, fit_wall, register_camera
from ..robot.kinematics import Robot, reachability, wall_pose
from ..robot.safety import Envelope
from ..sensing.depth import looking_at

__all__ = [
    "Base",
    "Reach",
    "reach",
    "Station",
    "StationPlan",
    "plan_stations",
    "STATIONS_FORMAT",
    "OVERLAP",
    "REACH_FORMAT",
    "Placement",
    "BaseDriver",
    "SimulatedBase",
    "ManualBase",
    "Registration",
    "register_station",
    "TOUCH_NOISE",
    "MARKS",
    "WALL_POINTS",
]

PathLike = Union[str, "os.PathLike[str]"]
Array = npt.NDArray[np.float64]
Rect = Tuple[float, float, float, float]

#: The seam band between neighbouring stations' work areas by default, m: a blade's
#: half width less a little, so the blade of a sweep along one area's border reaches
#: over its neighbour's and both stations work the seam.
OVERLAP = 0.10
STATIONS_FORMAT = "plastr-stations"
STATIONS_VERSION = 1
REACH_FORMAT = "plastr-reach"
REACH_VERSION = 1
#: Rounding allowance (m) in the counts: a wall exactly k areas wide needs k, not k + 1.
_EPS = 1e-9


def _xy(value: Any, name: str) -> Tuple[float, float]:
    x, y = _args.reals(value, name, 2)
    return x, y


def _pair(value: Any, name: str, minimum: float = -math.inf) -> Tuple[float, float]:
    lo, hi = _xy(value, name)
    if lo < minimum or hi < minimum:
        raise InvalidValueError(f"{name} must be >= {minimum}, got {(lo, hi)}")
    return lo, hi


def _bounds(value: Any, name: str) -> Tuple[float, float]:
    lo, hi = _pair(value, name)
    if lo > hi:
        raise InvalidValueError(f"{name} must be (lo, hi) with lo <= hi, got {(lo, hi)}")
    return lo, hi


def _rect(value: Any, name: str) -> Rect:
    x0, y0, x1, y1 = _args.reals(value, name, 4)
    if not (x1 > x0 and y1 > y0):
        raise InvalidValueError(f"{name} must be (x0, y0, x1, y1) with x1 > x0 and y1 > y0, got {value!r}")
    return x0, y0, x1, y1


# -- the base --------------------------------------------------------------------------
@dataclass(frozen=True)
class Base:
    """How the arm's base moves in front of the wall (SI units; see the module for the
    coordinates). The defaults and why:

    - ``distance`` (m, base to the wall's plane): the simulated cell's
      :data:`plastr.robot.cell.SIMULATED_WALL_DISTANCE` (0.85 m: the elbow clears plaster
      piled at a work area's top edge, every stroke direction still reached).
    - ``along`` (lo, hi): the base positions' map x bounds; None (the default) lets it
      stand anywhere along the wall (a mobile base on a clear floor; bound it for a
      corner, a door or a scaffold's end).
    - ``lift`` (lo, hi): the map y bounds of the point straight ahead of the base, the
      wall's y = 0 being the floor: 0.45 m (the base on a 0.25 m deck, the point
      straight ahead 0.2 m above it, as :func:`plastr.robot.wall_pose` puts it, so that
      the default envelope's TCP box, down to 0.3 m below the base, reaches the floor)
      to 2.5 m (a 2 m scissor lift): a 3 m wall is reached from floor to ceiling.
    - ``speed`` (m/s along the wall): 0.2, a mobile base driving slowly beside a wall
      and people, to stop within a few centimetres of its goal.
    - ``lift_speed`` (m/s): 0.05, half a site scissor lift's ~0.1 m/s, loaded and
      stopping at a height.
    - ``settle`` (s after a move before work): 10, for the lift's sway to die out and
      the brakes or outriggers to set.
    - ``register`` (s to re-register at a station): 60, the touches of
      :func:`register_station` (5 wall points and 4 marks, ~5 s each) and a scan.
    - ``placement_error`` (m, rad): (0.03, 1°), the largest in-plane offset and
      rotation of a placed base from where it was asked to go: a base driven by
      odometry or pushed by hand to floor marks (the issue's "a few centimetres and a
      degree")."""

    distance: float = SIMULATED_WALL_DISTANCE
    along: Optional[Tuple[float, float]] = None
    lift: Tuple[float, float] = (0.45, 2.5)
    speed: float = 0.2
    lift_speed: float = 0.05
    settle: float = 10.0
    register: float = 60.0
    placement_error: Tuple[float, float] = (0.03, math.radians(1.0))

    def __post_init__(self) -> None:
        set_ = object.__setattr__  # frozen: normalised once, here
        set_(self, "distance", _args.real(self.distance, "distance", positive=True))
        if self.along is not None:
            set_(self, "along", _bounds(self.along, "along"))
        set_(self, "lift", _bounds(self.lift, "lift"))
        for k in ("speed", "lift_speed"):
            set_(self, k, _args.real(getattr(self, k), k, positive=True))
        for k in ("settle", "register"):
            set_(self, k, _args.real(getattr(self, k), k, minimum=0.0))
        e, a = _pair(self.placement_error, "placement_error", minimum=0.0)
        if a >= math.pi / 4:  # beyond it "a base placed a little off" no longer describes it
            raise InvalidValueError(f"placement_error's angle must be below pi/4 rad, got {a}")
        set_(self, "placement_error", (e, a))

    def travel_seconds(self, frm: Sequence[float], to: Sequence[float]) -> float:
        """The base's move between two positions: along the wall at ``speed``, then up or
        down at ``lift_speed`` (one after the other, never both at once)."""
        return abs(to[0] - frm[0]) / self.speed + abs(to[1] - frm[1]) / self.lift_speed

    @property
    def along_bounds(self) -> Tuple[float, float]:
        """``along``, unbounded (±inf) where it is None."""
        return self.along if self.along is not None else (-math.inf, math.inf)

    def to_json(self) -> Dict[str, Any]:
        return {f.name: list(v) if isinstance(v := getattr(self, f.name), tuple) else v for f in fields(self)}

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> "Base":
        """The base of a :meth:`to_json` dict; fields left out keep their defaults,
        unknown ones are refused."""
        args: Dict[str, Any] = {
            k: tuple(v) if isinstance(v, list) else v for k, v in _args.fields_of(cls, d, "base").items()
        }
        return cls(**args)


# -- the station's reach ---------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Reach:
    """Where, relative to the point straight ahead of the base, a station's sweeps may
    start and end (the trailing edge's middle, the TCP): ``rect`` (dx0, dy0, dx1, dy1),
    the largest axis-aligned rectangle of grid points reached in every stroke direction
    at the trowel's least and greatest pitch (and inside the envelope's TCP limits
    where one was given), shrunk by ``shrink`` m on every side so that every point of
    it is still reached from a base ``placement_error`` off (an offset e and a rotation
    a about the point straight ahead move a point at r from it by at most e + a·r; r
    the farthest corner's). ``candidates``: the other such rectangles worth a plan, the
    widest of each height (shrunk the same way), ``rect`` among them.

    The blade is not shrunk for: inverse kinematics already places the blade (the tool
    is in the arm's chain), a sweep whose ends lie in the rectangle trowels every cell
    of it, and the blade reaches ``overhang`` (m: half its width beside the line,
    its length ahead of the goal) beyond it, into the neighbouring station's area.

    ``xs``, ``ys``, ``reachable``: the grid (rows along y) and which of its points are
    reached; ``distance``, ``ahead_height``: the wall's placement (:func:`plastr.robot.wall_pose`:
    the point straight ahead that high above the base);
    ``spacing``, ``directions``, ``pitches``: the grid's settings; ``seconds``: how long
    the grid took to compute (once per process for each robot and setting)."""

    rect: Rect
    candidates: Tuple[Rect, ...]
    xs: Array
    ys: Array
    reachable: npt.NDArray[np.bool_]
    distance: float
    ahead_height: float
    spacing: float
    directions: int
    pitches: Tuple[float, ...]
    placement_error: Tuple[float, float]
    shrink: float
    overhang: Tuple[float, float]
    enveloped: bool
    seconds: float = 0.0

    @property
    def width(self) -> float:
        return self.rect[2] - self.rect[0]

    @property
    def height(self) -> float:
        return self.rect[3] - self.rect[1]

    def to_json(self) -> Dict[str, Any]:
        return {
            "format": REACH_FORMAT,
            "version": REACH_VERSION,
            "rect": list(self.rect),
            "candidates": [list(c) for c in self.candidates],
            "xs": self.xs.tolist(),
            "ys": self.ys.tolist(),
            "reachable": ["".join("1" if v else "0" for v in row) for row in self.reachable],
            "distance": self.distance,
            "ahead_height": self.ahead_height,
            "spacing": self.spacing,
            "directions": self.directions,
            "pitches": list(self.pitches),
            "placement_error": list(self.placement_error),
            "shrink": self.shrink,
            "overhang": list(self.overhang),
            "enveloped": self.enveloped,
            "seconds": self.seconds,
        }

    @classmethod
    def from_json(cls, doc: Any) -> "Reach":
        _check_format(doc, REACH_FORMAT, REACH_VERSION, "reach")
        try:
            xs = np.asarray(_args.array(doc["xs"], "xs"), dtype=float)
            ys = np.asarray(_args.array(doc["ys"], "ys"), dtype=float)
            rows = doc["reachable"]
            if (
                not isinstance(rows, list)
                or len(rows) != len(ys)
                or any(not isinstance(r, str) or len(r) != len(xs) or set(r) - {"0", "1"} for r in rows)
            ):
                raise InvalidValueError(f"reach: 'reachable' must be {len(ys)} strings of {len(xs)} 0s and 1s")
            mask = np.array([[c == "1" for c in r] for r in rows], dtype=bool).reshape(len(ys), len(xs))
            return cls(
                rect=_rect(doc["rect"], "rect"),
                candidates=tuple(_rect(c, "candidates") for c in doc["candidates"]),
                xs=xs,
                ys=ys,
                reachable=mask,
                distance=_args.real(doc["distance"], "distance", positive=True),
                ahead_height=_args.real(doc["ahead_height"], "ahead_height"),
                spacing=_args.real(doc["spacing"], "spacing", positive=True),
                directions=int(doc["directions"]),
                pitches=tuple(_args.real(p, "pitches") for p in doc["pitches"]),
                placement_error=_pair(doc["placement_error"], "placement_error", 0.0),
                shrink=_args.real(doc["shrink"], "shrink", minimum=0.0),
                overhang=_pair(doc["overhang"], "overhang", 0.0),
                enveloped=bool(doc["enveloped"]),
                seconds=_args.real(doc.get("seconds", 0.0), "seconds", minimum=0.0),
            )
        except (KeyError, TypeError) as e:
            raise InvalidValueError(f"reach: lacks or mistypes {e}") from None


def _check_format(doc: Any, fmt: str, version: int, what: str) -> None:
    if not isinstance(doc, Mapping) or doc.get("format") != fmt:
        raise InvalidValueError(f'not a plastr {what} (no "format": "{fmt}")')
    if doc.get("version") != version:
        raise InvalidValueError(f"{what} version {doc.get('version')!r}; this plastr reads {version}")


#: Reach grids computed in this process, by robot and setting: the UR10's default takes
#: seconds, a plan needs it at once.
_GRIDS: Dict[Tuple[Any, ...], Tuple[Array, Array, npt.NDArray[np.bool_], float]] = {}
#: The grid's half-width to start from, m (the UR10 reaches about 1 m of the wall at
#: 0.85 m), grown by half a metre while reached points lie on its border, up to the most.
_START_EXTENT, _MAX_EXTENT = 1.2, 6.0
#: The point straight ahead of the base stands this high above it, m (wall_pose's default).
_HEIGHT = 0.2


def _robot_key(robot: Robot) -> Tuple[Any, ...]:
    q = robot.start()
    frames = np.concatenate([np.asarray(robot.frames(q)).ravel(), np.asarray(robot.frames(q + 0.3)).ravel()])
    return (robot.dof, np.asarray(robot.tool).tobytes(), np.asarray(robot.limits).tobytes(), frames.tobytes())


def _grid(
    robot: Robot,
    distance: float,
    spacing: float,
    directions: int,
    pitches: Tuple[float, ...],
    envelope: Optional[Envelope],
) -> Tuple[Array, Array, npt.NDArray[np.bool_], float]:
    key = (_robot_key(robot), distance, spacing, directions, pitches, None if envelope is None else repr(envelope))
    if key in _GRIDS:
        return _GRIDS[key]
    t0 = time.perf_counter()
    surface = wall_pose(distance=distance, height=_HEIGHT, centre=(0.0, 0.0))
    half = _START_EXTENT
    while True:
        m = reachability(
            robot, surface, (-half, -half, half, half), spacing=spacing, directions=directions, pitch=pitches
        )
        ok = m.reachable
        if envelope is not None:
            gx, gy = np.meshgrid(m.xs, m.ys)
            p = surface @ np.stack([gx.ravel(), gy.ravel(), np.zeros(gx.size), np.ones(gx.size)])
            tcp = p[:3].T  # the TCP (the edge's middle) at each grid point, robot base
            inside = np.all((tcp >= envelope.box_min) & (tcp <= envelope.box_max), axis=1)
            for h in envelope.halfspaces:
                inside &= tcp @ np.asarray(h[:3]) - h[3] >= envelope.margin
            ok = ok & inside.reshape(ok.shape)
        border = ok[0].any() or ok[-1].any() or ok[:, 0].any() or ok[:, -1].any()
        if not border or half >= _MAX_EXTENT:
            break
        half += 0.5
    for v in (m.xs, m.ys, ok):
        v.setflags(write=False)  # shared by every Reach made from the cache
    out = (m.xs, m.ys, ok, time.perf_counter() - t0)
    _GRIDS[key] = out
    return out


def _rectangles(xs: Array, ys: Array, ok: npt.NDArray[np.bool_]) -> List[Rect]:
    """The widest rectangle of ``ok`` grid points of every height (rows), those no
    taller one is as wide as, as (x0, y0, x1, y1) through grid points; of equal ones,
    the most centred."""
    rows, cols = ok.shape
    best: Dict[int, Tuple[int, float, Rect]] = {}
    for r0 in range(rows):
        run = np.ones(cols, dtype=bool)
        for r1 in range(r0, rows):
            run &= ok[r1]
            if not run.any():
                break
            # the runs of True in this band of rows
            padded = np.r_[False, run, False].astype(np.int8)
            edges = np.flatnonzero(np.diff(padded))
            for c0, c1 in zip(edges[::2], edges[1::2] - 1):
                rect = (float(xs[c0]), float(ys[r0]), float(xs[c1]), float(ys[r1]))
                width = int(c1 - c0)
                off = abs(rect[0] + rect[2]) + abs(rect[1] + rect[3])
                h = r1 - r0
                if h not in best or (width, -off) > (best[h][0], -best[h][1]):
                    best[h] = (width, off, rect)
    out: List[Rect] = []
    widest = -1
    for h in sorted(best, reverse=True):  # tallest first: keep one only if wider than all taller
        if best[h][0] > widest:
            widest = best[h][0]
            out.append(best[h][2])
    return out


def reach(
    robot: Robot,
    base: Base,
    trowel: Optional[Trowel] = None,
    envelope: Optional[Envelope] = None,
    spacing: float = 0.05,
    directions: int = 8,
) -> Reach:
    """The :class:`Reach` of ``robot`` (a :class:`plastr.Robot`, its tool the trowel's
    TCP) on a wall ``base.distance`` m in front of its base, for ``trowel`` (default
    ``plastr.Trowel()``: its pitch range and blade), within ``envelope``'s TCP box and
    half-spaces if given, on a grid of ``spacing`` m for ``directions`` stroke
    directions (:func:`plastr.robot.reachability`). Between grid points reachability is
    taken as the points' (5 cm: the reached region's border is known to a grid step)."""
    if not isinstance(robot, _core.Robot):
        raise InvalidTypeError(f"robot must be a plastr.Robot, got {type(robot).__name__}")
    if not isinstance(base, Base):
        raise InvalidTypeError(f"base must be a plastr.wall.stations.Base, got {type(base).__name__}")
    trowel = Trowel() if trowel is None else trowel
    if not isinstance(trowel, Trowel):
        raise InvalidTypeError(f"trowel must be a plastr.Trowel, got {type(trowel).__name__}")
    if envelope is not None and not isinstance(envelope, Envelope):
        raise InvalidTypeError(f"envelope must be a plastr.robot.safety.Envelope, got {type(envelope).__name__}")
    spacing = _args.real(spacing, "spacing", positive=True, maximum=0.5)
    if isinstance(directions, bool) or not isinstance(directions, int) or not 1 <= directions <= 360:
        raise InvalidValueError(f"directions must be an int in 1..360, got {directions!r}")
    # the steepest pitch first: it fails most often, and reachability stops at a failure
    pitches = (float(trowel.pitch_max), float(trowel.pitch_min))
    xs, ys, ok, seconds = _grid(robot, base.distance, spacing, directions, pitches, envelope)
    e, a = base.placement_error
    shrunk = []
    for x0, y0, x1, y1 in _rectangles(xs, ys, ok):
        far = max(math.hypot(x, y) for x in (x0, x1) for y in (y0, y1))
        d = e + a * far
        if x1 - x0 > 2 * d and y1 - y0 > 2 * d:
            shrunk.append(((x0 + d, y0 + d, x1 - d, y1 - d), d))
    if not shrunk:
        raise InvalidValueError(
            f"no point of the wall {base.distance} m in front of the base is reached in all {directions} directions "
            f"from a base up to {e} m and {a} rad off"
        )
    best = max(shrunk, key=lambda s: (s[0][2] - s[0][0]) * (s[0][3] - s[0][1]))
    return Reach(
        rect=best[0],
        candidates=tuple(s[0] for s in shrunk),
        xs=xs,
        ys=ys,
        reachable=ok,
        distance=base.distance,
        ahead_height=_HEIGHT,
        spacing=spacing,
        directions=directions,
        pitches=pitches,
        placement_error=base.placement_error,
        shrink=best[1],
        overhang=(trowel.width / 2, trowel.length),
        enveloped=envelope is not None,
        seconds=seconds,
    )


# -- the station plan ------------------------------------------------------------------
@dataclass(frozen=True)
class Station:
    """One base placement: ``index`` (as the plan laid them out: the bottom row or the
    left column first), ``row`` and ``col`` (its line's and its place in it, from the
    bottom left), ``position`` (the map point straight ahead of the base),
    ``rect`` (the reach rectangle it uses, relative to the position) and ``area`` (its
    work area: the rectangle there, clipped to the wall)."""

    index: int
    row: int
    col: int
    position: Tuple[float, float]
    rect: Rect
    area: Rect

    def to_json(self) -> Dict[str, Any]:
        return {
            "index": self.index,
            "row": self.row,
            "col": self.col,
            "position": list(self.position),
            "rect": list(self.rect),
            "area": list(self.area),
        }

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> "Station":
        try:
            return cls(
                index=int(d["index"]),
                row=int(d["row"]),
                col=int(d["col"]),
                position=_xy(d["position"], "position"),
                rect=_rect(d["rect"], "rect"),
                area=_rect(d["area"], "area"),
            )
        except (KeyError, TypeError) as e:
            raise InvalidValueError(f"station: lacks or mistypes {e}") from None


@dataclass(frozen=True)
class StationPlan:
    """Where the base stands, in which order, and what that leaves (see
    :func:`plan_stations`). Lengths m, areas m², times s.

    ``stations`` (bottom row or left column first) and ``order`` (their indices as
    visited); ``reachable`` the part of the wall some admissible base
    position's work area covers (None: none) and ``unreachable`` the rest as disjoint
    rectangles, ``unreachable_area`` their area; ``lateral`` and ``lift`` the base
    path's lengths along the wall and up (the base drives and lifts in turn, never at
    once), ``move_time`` their time at the base's speeds and ``base_time`` that plus
    settling and re-registering at every station; ``serpentine``: "rows" (along the wall,
    lifting between rows) or "columns". On the count (see :func:`plan_stations`):
    ``area_bound`` (ceil of the reachable area over the largest work area's) and
    ``area_bound_with_overlap`` (the same for the areas' cores, the band taken off),
    lower bounds for any mixture of rectangles; ``packing_bound`` = ``fewest``, the
    exact fewest translates of one rectangle covering the reachable part without the
    band, and ``fewest_with_overlap`` with it, each least over the reach's rectangles
    (``fewest_how`` says how); the plan's count is at most the latter."""

    wall: Rect
    base: Base
    overlap: float
    stations: Tuple[Station, ...]
    order: Tuple[int, ...]
    reachable: Optional[Rect]
    unreachable: Tuple[Rect, ...]
    unreachable_area: float
    area_bound: int
    packing_bound: int
    fewest: int
    fewest_with_overlap: int
    area_bound_with_overlap: int
    fewest_how: str
    lateral: float
    lift: float
    move_time: float
    base_time: float
    serpentine: str

    @property
    def count(self) -> int:
        return len(self.stations)

    @property
    def rects(self) -> Tuple[Rect, ...]:
        """The reach rectangles the stations use (each line its own), bottom or left first."""
        return tuple(dict.fromkeys(s.rect for s in self.stations))

    @property
    def path_length(self) -> float:
        """The base path's length, m (along the wall and up)."""
        return self.lateral + self.lift

    def visits(self) -> List[Station]:
        """The stations in the order visited."""
        return [self.stations[i] for i in self.order]

    def unreachable_mask(self, resolution: float) -> npt.NDArray[np.bool_]:
        """The wall on a grid of ``resolution`` m from its corner (rows along y): True at
        the cells whose centres no station position reaches."""
        resolution = _args.real(resolution, "resolution", positive=True)
        x0, y0, x1, y1 = self.wall
        cols, rows = max(1, round((x1 - x0) / resolution)), max(1, round((y1 - y0) / resolution))
        if rows * cols > 10**8:
            raise InvalidValueError(f"resolution {resolution} m gives more than 1e8 cells over the wall")
        cx = x0 + (np.arange(cols) + 0.5) * resolution
        cy = y0 + (np.arange(rows) + 0.5) * resolution
        if self.reachable is None:
            return np.ones((rows, cols), dtype=bool)
        rx0, ry0, rx1, ry1 = self.reachable
        inside = ((cy >= ry0) & (cy <= ry1))[:, None] & ((cx >= rx0) & (cx <= rx1))[None, :]
        out: npt.NDArray[np.bool_] = ~inside
        return out

    def to_json(self) -> Dict[str, Any]:
        return {
            "format": STATIONS_FORMAT,
            "version": STATIONS_VERSION,
            "wall": list(self.wall),
            "base": self.base.to_json(),
            "overlap": self.overlap,
            "stations": [s.to_json() for s in self.stations],
            "order": list(self.order),
            "reachable": None if self.reachable is None else list(self.reachable),
            "unreachable": [list(r) for r in self.unreachable],
            "unreachable_area": self.unreachable_area,
            "area_bound": self.area_bound,
            "packing_bound": self.packing_bound,
            "fewest": self.fewest,
            "fewest_with_overlap": self.fewest_with_overlap,
            "area_bound_with_overlap": self.area_bound_with_overlap,
            "fewest_how": self.fewest_how,
            "lateral": self.lateral,
            "lift": self.lift,
            "move_time": self.move_time,
            "base_time": self.base_time,
            "serpentine": self.serpentine,
        }

    @classmethod
    def from_json(cls, doc: Any) -> "StationPlan":
        _check_format(doc, STATIONS_FORMAT, STATIONS_VERSION, "station plan")
        known = {"format", "version", *(f.name for f in fields(cls))}
        unknown = sorted(set(doc) - known)
        if unknown:
            raise InvalidValueError(f"station plan: unknown field {unknown[0]!r}")
        try:
            stations = tuple(Station.from_json(s) for s in doc["stations"])
            order = tuple(int(i) for i in doc["order"])
            if sorted(order) != list(range(len(stations))):
                raise InvalidValueError(f"station plan: order {list(order)} is no order of {len(stations)} stations")
            counts = ("area_bound", "packing_bound", "fewest", "fewest_with_overlap", "area_bound_with_overlap")
            ints: Dict[str, Any] = {k: int(doc[k]) for k in counts}
            reals: Dict[str, Any] = {
                k: _args.real(doc[k], k, minimum=0.0)
                for k in ("overlap", "unreachable_area", "lateral", "lift", "move_time", "base_time")
            }
            return cls(
                wall=_rect(doc["wall"], "wall"),
                base=Base.from_json(doc["base"]),
                stations=stations,
                order=order,
                reachable=None if doc["reachable"] is None else _rect(doc["reachable"], "reachable"),
                unreachable=tuple(_rect(r, "unreachable") for r in doc["unreachable"]),
                fewest_how=str(doc["fewest_how"]),
                serpentine=str(doc["serpentine"]),
                **ints,
                **reals,
            )
        except (KeyError, TypeError) as e:
            raise InvalidValueError(f"station plan: lacks or mistypes {e}") from None

    def picture(self, path: PathLike, pixels_per_metre: float = 100.0) -> Path:
        """Writes a PNG of the wall: the cells no station reaches in grey, each
        station's area outlined in its colour and numbered in the order visited (at its
        position, the point straight ahead of the base), the base path in black."""
        from PIL import Image, ImageDraw

        path = Path(_args.path(path, "path"))
        scale = _args.real(pixels_per_metre, "pixels_per_metre", positive=True, maximum=2000.0)
        x0, y0, x1, y1 = self.wall
        pad, top = 20, 40
        w, h = round((x1 - x0) * scale), round((y1 - y0) * scale)
        title = [
            f"{self.count} stations (fewest {self.fewest}; with the {self.overlap:g} m band "
            f"{self.fewest_with_overlap}), in the order numbered",
            f"base path {self.path_length:.2f} m, {self.base_time:.0f} s; "
            f"unreachable {self.unreachable_area:.3f} m2 (grey)",
        ]
        image = Image.new("RGB", (max(w + 2 * pad, 6 * max(len(t) for t in title) + 8), h + pad + top), "white")
        draw = ImageDraw.Draw(image, "RGBA")

        def px(x: float, y: float) -> Tuple[float, float]:
            return (pad + (x - x0) * scale, top + h - (y - y0) * scale)

        def box(r: Rect) -> List[Tuple[float, float]]:
            return [px(r[0], r[3]), px(r[2], r[1])]

        draw.rectangle(box(self.wall), fill=(235, 235, 235), outline="black")
        for r in self.unreachable:
            draw.rectangle(box(r), fill=(150, 150, 150, 255))
        palette = [(31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189), (140, 86, 75)]
        visits = self.visits()
        for k, s in enumerate(visits):
            colour = palette[k % len(palette)]
            draw.rectangle(box(s.area), fill=(*colour, 40), outline=colour, width=2)
        line = [px(*s.position) for s in visits]
        if len(line) > 1:
            draw.line(line, fill="black", width=2)
        for k, s in enumerate(visits):
            cx, cy = px(*s.position)
            draw.ellipse([cx - 9, cy - 9, cx + 9, cy + 9], fill="white", outline="black")
            draw.text((cx - 3 - 3 * (k >= 9), cy - 6), str(k + 1), fill="black")
        for k, t in enumerate(title):
            draw.text((4, 4 + 14 * k), t, fill="black")
        buf = io.BytesIO()
        image.save(buf, format="PNG")
        atomic_write(path, buf.getvalue())
        return path


def _count(length: float, w: float, overlap: float) -> int:
    """The fewest areas of width ``w`` covering ``length`` with ``overlap`` between
    neighbours (the 1-D core of the plan's exact count)."""
    return 1 if length <= w + _EPS else math.ceil((length - overlap) / (w - overlap) - _EPS)


def _stack(
    q0: float, q1: float, lo: float, hi: float, items: Sequence[Tuple[float, float, int]], overlap: float
) -> Optional[List[Tuple[int, float]]]:
    """Areas along one axis covering [q0, q1] (the part of the wall some position
    reaches), each neighbouring pair overlapping by ``overlap``: item i spans
    [p + d0, p + d1] at position p in [lo, hi] and costs its ``cost``; the cheapest
    sequence (item, position) from q0 up, or None. Search by cost (Dijkstra): each area
    is put as far on as the band allows, so the covered span's end is the state;
    then the slack is spread evenly over the seams (one area: centred)."""
    best: Optional[List[Tuple[int, float]]] = None
    heap: List[Tuple[int, float, List[Tuple[int, float]]]] = []
    for i, (d0, d1, cost) in enumerate(items):
        p = min(max(lo, q0 - d0), hi)
        if p + d0 <= q0 + _EPS:
            heapq.heappush(heap, (cost, -(p + d1), [(i, p)]))
    seen: List[Tuple[int, float]] = []
    while heap:
        cost, neg_top, seq = heapq.heappop(heap)
        top = -neg_top
        if any(c <= cost and t >= top - _EPS for c, t in seen):
            continue
        seen.append((cost, top))
        if top >= q1 - _EPS:
            best = seq
            break
        for i, (d0, d1, c) in enumerate(items):
            p = min(max(top - overlap - d0, lo), hi)
            if p + d0 <= top - overlap + _EPS and p + d1 > top + _EPS:
                heapq.heappush(heap, (cost + c, -(p + d1), seq + [(i, p)]))
    if best is None:
        return None
    (i_last, p_last), n = best[-1], len(best)
    slack = p_last + items[i_last][1] - q1
    if n == 1:
        d0, d1, _ = items[i_last]
        p = min(max(p_last - slack / 2, q1 - d1, lo), q0 - d0, hi)
        return [(i_last, p)]
    spread = [(i, p - slack * k / (n - 1)) for k, (i, p) in enumerate(best)]
    if all(lo - _EPS <= p <= hi + _EPS for _, p in spread):
        return spread
    return best


def _serpentine(lines: List[List[int]], reverse_lines: bool) -> List[int]:
    """The stations line by line (a row along the wall or a column), every other line
    reversed; the lines in their order or (``reverse_lines``) the other way."""
    seq = lines[::-1] if reverse_lines else lines
    return [i for k, line in enumerate(seq) for i in (line if k % 2 == 0 else line[::-1])]


def _layout(
    wall: Rect, q: Rect, rects: Sequence[Rect], base: Base, overlap: float, by_rows: bool
) -> Optional[Dict[str, Any]]:
    """Rows along the wall (``by_rows``) or columns, each its own rectangle of
    ``rects``, covering the reachable part ``q`` with the band, in the fewest
    stations."""
    x0, y0, x1, y1 = wall
    (alo, ahi), (llo, lhi) = base.along_bounds, base.lift
    qx0, qy0, qx1, qy1 = q
    # across: the lines (rows: up the wall); along: the stations in a line
    a_lo, a_hi, a_q0, a_q1 = (llo, lhi, qy0, qy1) if by_rows else (alo, ahi, qx0, qx1)
    b_lo, b_hi, b_q0, b_q1 = (alo, ahi, qx0, qx1) if by_rows else (llo, lhi, qy0, qy1)
    items: List[Tuple[float, float, int]] = []
    inner: List[Tuple[Rect, List[float]]] = []
    for r in rects:
        dx0, dy0, dx1, dy1 = r
        run = _stack(b_q0, b_q1, b_lo, b_hi, [(dx0, dx1, 1) if by_rows else (dy0, dy1, 1)], overlap)
        if run is None:
            continue
        inner.append((r, [p for _, p in run]))
        items.append((dy0, dy1, len(run)) if by_rows else (dx0, dx1, len(run)))
    lines = _stack(a_q0, a_q1, a_lo, a_hi, items, overlap) if items else None
    if lines is None:
        return None
    stations: List[Station] = []
    groups: List[List[int]] = []
    for k, (i, pa) in enumerate(lines):
        (dx0, dy0, dx1, dy1), along = inner[i]
        group = []
        for j, pb in enumerate(along):
            px, py = (pb, pa) if by_rows else (pa, pb)
            area = (max(x0, px + dx0), max(y0, py + dy0), min(x1, px + dx1), min(y1, py + dy1))
            row, col = (k, j) if by_rows else (j, k)
            group.append(len(stations))
            stations.append(Station(len(stations), row, col, (px, py), (dx0, dy0, dx1, dy1), area))
        groups.append(group)
    # rows bottom up, each left to right; columns left to right, each bottom up
    return {"stations": stations, "groups": groups, "by_rows": by_rows}


def _timed(layout: Dict[str, Any], base: Base, top_down: bool) -> Dict[str, Any]:
    stations, groups, by_rows = layout["stations"], layout["groups"], layout["by_rows"]
    if by_rows:  # the top row first where top_down
        order = _serpentine(groups, reverse_lines=top_down)
    else:  # the left column first, from its top where top_down
        order = _serpentine([g[::-1] for g in groups] if top_down else groups, reverse_lines=False)
    pts = [stations[i].position for i in order]
    lateral = sum(abs(b[0] - a[0]) for a, b in zip(pts, pts[1:]))
    lift = sum(abs(b[1] - a[1]) for a, b in zip(pts, pts[1:]))
    move = sum(base.travel_seconds(a, b) for a, b in zip(pts, pts[1:]))
    return {
        **layout,
        "order": order,
        "lateral": lateral,
        "lift": lift,
        "move_time": move,
        "base_time": move + len(stations) * (base.settle + base.register),
        "serpentine": "rows" if by_rows else "columns",
    }


def _regrid(layout: Dict[str, Any]) -> Optional[Dict[str, Any]]:
    """A layout of rows that all hold the same columns, as columns (the same stations,
    visited up and down): a grid may go either way."""
    stations, groups = layout["stations"], layout["groups"]
    xs = [[round(stations[i].position[0], 9) for i in g] for g in groups]
    if not layout["by_rows"] or any(x != xs[0] for x in xs):
        return None
    cols = [[g[c] for g in groups] for c in range(len(groups[0]))]
    return {**layout, "groups": cols, "by_rows": False}


def plan_stations(
    wall: Sequence[float], reach: Reach, base: Optional[Base] = None, overlap: float = OVERLAP, top_down: bool = True
) -> StationPlan:
    """Base positions whose work areas cover ``wall`` ((x0, y0, x1, y1), map) as far as
    ``base``'s bounds let any reach it, each neighbouring pair overlapping by at least
    ``overlap`` m (the seam band), in the fewest stations.

    The reachable part is the wall's largest box a single reach rectangle reaches from
    the base's bounds (``reachable``; the rest is ``unreachable``). It is covered in
    rows along the wall, each row of its own rectangle among the reach's candidates
    (a tall narrow one and a short wide one may do better together than either alone),
    its stations evenly spread along the row, the rows stacked up the wall with the band
    between them; or in columns, the same turned. Of both, the fewest stations, then
    the shortest base time. A search by count over the rows (each row costs its
    stations) finds the cheapest stack; each line's count is the exact fewest for its
    rectangle with the band (below).

    Visited in serpentine order: along each row and lifting between rows (or up and
    down each column, driving between columns, where the stations form a grid and
    that is faster at the base's speeds), from the top left (``top_down``:
    plasterers finish from the top so that droppings land on work not yet done) or the
    bottom left.

    The bounds (on the reachable part, W × H): ``area_bound`` = ceil(W·H / the largest
    rectangle's area), a bound for any mixture. ``packing_bound``/``fewest``: for one
    rectangle w × h, translated and never turned, points spaced just over w apart along
    x and h up (ceil(W/w)·ceil(H/h) of them) lie pairwise too far apart for one
    translate, and the grid of as many covers the part: the exact fewest without the
    band, least over the candidates. With the band, a rectangle holds the band around
    a point (half the overlap each way, clipped to the wall) only for points of its
    core, w − o wide (w − o/2 at the wall's ends), and the same argument on the cores
    gives ceil((W − o)/(w − o)) per axis, which the grid attains:
    ``fewest_with_overlap``, least over the candidates. Mixed rows can go below it,
    never below ``area_bound_with_overlap``: what the areas hold of the reachable part
    shrunk by half the band all round lies in their cores, so it takes at least
    ceil((W − o)(H − o) / the largest core's area) of any rectangles, anywhere."""
    wall_r = _rect(wall, "wall")
    if not isinstance(reach, Reach):
        raise InvalidTypeError(f"reach must be a plastr.wall.stations.Reach, got {type(reach).__name__}")
    base = Base(distance=reach.distance) if base is None else base
    if not isinstance(base, Base):
        raise InvalidTypeError(f"base must be a plastr.wall.stations.Base, got {type(base).__name__}")
    overlap = _args.real(overlap, "overlap", minimum=0.0)
    rects = [r for r in reach.candidates if overlap < min(r[2] - r[0], r[3] - r[1])]
    if not rects:
        raise InvalidValueError(
            f"overlap {overlap} m is not less than every reach rectangle's width and height "
            f"(the largest {reach.width:.3f} x {reach.height:.3f} m)"
        )
    x0, y0, x1, y1 = wall_r
    (alo, ahi), (llo, lhi) = base.along_bounds, base.lift
    wall_area = (x1 - x0) * (y1 - y0)

    def box(r: Rect) -> Rect:
        return (max(x0, alo + r[0]), max(y0, llo + r[1]), min(x1, ahi + r[2]), min(y1, lhi + r[3]))

    def size(b: Rect) -> float:
        return max(0.0, b[2] - b[0]) * max(0.0, b[3] - b[1])

    q = max((box(r) for r in rects), key=size)
    if size(q) <= 0:
        return StationPlan(
            wall_r, base, overlap, (), (), None, (wall_r,), wall_area, 0, 0, 0, 0, 0,
            "no admissible base position reaches the wall", 0.0, 0.0, 0.0, 0.0, "rows",
        )  # fmt: skip
    qx0, qy0, qx1, qy1 = q
    lx, ly = qx1 - qx0, qy1 - qy0
    # the rectangles that reach all of the part alone
    alone = [r for r in rects if all(abs(a - b) <= _EPS for a, b in zip(box(r), q))]
    layouts = []
    for by_rows in (True, False):
        lay = _layout(wall_r, q, alone, base, overlap, by_rows)
        if lay is not None:
            layouts.append(_timed(lay, base, top_down))
            turned = _regrid(lay)
            if turned is not None:
                layouts.append(_timed(turned, base, top_down))
    chosen = min(layouts, key=lambda p: (len(p["stations"]), p["base_time"]))
    largest = max(alone, key=lambda r: (r[2] - r[0]) * (r[3] - r[1]))
    # at least one per axis: a part thinner than _EPS (a sliver the bounds leave) still takes a station
    packing = {
        r: max(1, math.ceil(lx / (r[2] - r[0]) - _EPS)) * max(1, math.ceil(ly / (r[3] - r[1]) - _EPS)) for r in alone
    }
    banded = {r: _count(lx, r[2] - r[0], overlap) * _count(ly, r[3] - r[1], overlap) for r in alone}
    fewest_rect = min(alone, key=lambda r: packing[r])
    core = max((r[2] - r[0] - overlap) * (r[3] - r[1] - overlap) for r in alone)
    fewest, with_overlap = packing[fewest_rect], min(banded.values())
    fw, fh = fewest_rect[2] - fewest_rect[0], fewest_rect[3] - fewest_rect[1]
    how = (
        f"the packing bound. {len(alone)} of the reach's rectangles reach the whole {lx:.3f} x {ly:.3f} m part; "
        f"the {fw:.3f} x {fh:.3f} m one needs the fewest. Points spaced just over its width and height apart, "
        f"ceil(W/w)*ceil(H/h) = {fewest} of them, need one translate each, and {fewest} translates cover the part. "
        f"With the {overlap:g} m seam band the best single rectangle needs {with_overlap} (ceil((W-o)/(w-o)) per axis)."
    )
    return StationPlan(
        wall=wall_r,
        base=base,
        overlap=overlap,
        stations=tuple(chosen["stations"]),
        order=tuple(chosen["order"]),
        reachable=q,
        unreachable=tuple(
            r
            for r in ((x0, y0, x1, qy0), (x0, qy1, x1, y1), (x0, qy0, qx0, qy1), (qx1, qy0, x1, qy1))
            if r[2] - r[0] > _EPS and r[3] - r[1] > _EPS
        ),
        unreachable_area=max(0.0, wall_area - lx * ly),
        area_bound=max(1, math.ceil(lx * ly / ((largest[2] - largest[0]) * (largest[3] - largest[1])) - _EPS)),
        packing_bound=fewest,
        fewest=fewest,
        fewest_with_overlap=with_overlap,
        area_bound_with_overlap=max(1, math.ceil(max(lx - overlap, 0.0) * max(ly - overlap, 0.0) / core - _EPS)),
        fewest_how=how,
        lateral=chosen["lateral"],
        lift=chosen["lift"],
        move_time=chosen["move_time"],
        base_time=chosen["base_time"],
        serpentine=chosen["serpentine"],
    )


# -- bases -----------------------------------------------------------------------------
@dataclass(frozen=True)
class Placement:
    """Where a placed base actually stands relative to where it was asked to: its
    in-plane offset (``dx`` along the wall, ``dy`` up, m) and its ``rotation`` (rad,
    about the wall's normal through the point straight ahead, counter-clockwise seen
    from the arm); the work the arm does moves with it. ``known``: whether this is the
    truth (a simulation's) or zeros standing for an unknown (a manual base's, which
    :func:`register_station`'s measurement replaces)."""

    dx: float = 0.0
    dy: float = 0.0
    rotation: float = 0.0
    known: bool = True

    def __post_init__(self) -> None:
        for k in ("dx", "dy", "rotation"):
            object.__setattr__(self, k, _args.real(getattr(self, k), k))
        if not isinstance(self.known, bool):
            raise InvalidTypeError(f"known must be a bool, got {type(self.known).__name__}")

    @property
    def offset(self) -> float:
        return math.hypot(self.dx, self.dy)

    def matrix(self, at: Sequence[float]) -> Array:
        """The map-frame 4×4 taking where the work was asked to be to where it is, for
        a base asked to stand at ``at`` (its point straight ahead)."""
        cx, cy = _args.reals(at, "at", 2)
        c, s = math.cos(self.rotation), math.sin(self.rotation)
        m = np.eye(4)
        m[:2, :2] = [[c, -s], [s, c]]
        m[:2, 3] = np.array([cx + self.dx, cy + self.dy]) - m[:2, :2] @ np.array([cx, cy])
        return m

    @classmethod
    def of_matrix(cls, m: Array, at: Sequence[float]) -> "Placement":
        """The in-plane part of the map-frame transform ``m`` (see :meth:`matrix`)."""
        cx, cy = at
        rot = math.atan2(m[1, 0], m[0, 0])
        d = m[:2, 3] + m[:2, :2] @ np.array([cx, cy]) - np.array([cx, cy])
        return cls(float(d[0]), float(d[1]), rot)

    def to_json(self) -> Dict[str, Any]:
        return {"dx": self.dx, "dy": self.dy, "rotation": self.rotation, "known": self.known}


@runtime_checkable
class BaseDriver(Protocol):
    """A base the arm stands on: ``move_to(station)`` brings it to the station's
    position and returns where it landed (:class:`Placement`)."""

    def move_to(self, station: Station) -> Placement: ...


def _station(station: Any) -> Station:
    if not isinstance(station, Station):
        raise InvalidTypeError(f"station must be a plastr.wall.stations.Station, got {type(station).__name__}")
    return station


class SimulatedBase:
    """A simulated base that lands off where it is sent: an offset uniform over the
    disc of radius ``placement_error[0]`` m and a rotation uniform in
    ±``placement_error[1]`` rad (default: :class:`Base`'s), drawn from ``seed``, the
    station's index and how often the base was sent there before: the same on every
    run, and a new draw each time the base comes back to a station."""

    def __init__(self, seed: int = 0, placement_error: Optional[Tuple[float, float]] = None) -> None:
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise InvalidValueError(f"seed must be a non-negative int, got {seed!r}")
        self.seed = int(seed)
        err = (
            Base().placement_error if placement_error is None else Base(placement_error=placement_error).placement_error
        )
        self.placement_error: Tuple[float, float] = err
        self.log: List[Tuple[Station, Placement]] = []

    def move_to(self, station: Station) -> Placement:
        s = _station(station)
        before = sum(1 for t, _ in self.log if t.index == s.index)
        rng = np.random.default_rng([self.seed, s.index] + ([before] if before else []))
        e, a = self.placement_error
        r, phi = e * math.sqrt(rng.random()), 2 * math.pi * rng.random()
        p = Placement(r * math.cos(phi), r * math.sin(phi), a * (2 * rng.random() - 1))
        self.log.append((s, p))
        return p


class ManualBase:
    """A base a person moves: ``move_to`` tells them (``tell``) where to put it, along
    the wall and the lift's height, and how far from the last station, then waits for
    Enter (``ask``). Where it landed is unknown (zeros, ``known`` False) until the
    station is registered."""

    def __init__(self, ask: Callable[[str], Any] = input, tell: Callable[[str], Any] = print) -> None:
        if not callable(ask) or not callable(tell):
            raise InvalidTypeError("ask and tell must be callable")
        self.ask, self.tell = ask, tell
        self.last: Optional[Station] = None

    def move_to(self, station: Station) -> Placement:
        s = _station(station)
        x, y = s.position
        where = f"{x:.3f} m along the wall (map x) with the lift at {y:.3f} m (map y of the point straight ahead)"
        if self.last is None:
            how = "from where it stands"
        else:
            lx, ly = self.last.position
            how = f"{x - lx:+.3f} m along the wall and {y - ly:+.3f} m up from station {self.last.index}"
        self.tell(f"station {s.index}: move the base to {where}: {how}")
        self.ask("press Enter when the base stands there, braked")
        self.last = s
        return Placement(known=False)


# -- re-registration -------------------------------------------------------------------
#: How far a touched point lands off the one touched, m (standard deviation per axis):
#: the TCP touching by hand in freedrive (the UR10 repeats to 0.1 mm; the eye aims to a few tenths).
TOUCH_NOISE = 0.0003
#: The marks on the bare wall touched at a station, offsets (m) from its point straight
#: ahead: raised dabs (2 cm across, 8 mm proud) at known map positions, inside every
#: station's reach and the camera's view (its edge 0.57 m out at 0.9 m), spread as far as
#: that allows (the in-plane rotation is fitted to the touch noise over their spread), in
#: no symmetric pattern.
MARKS: Tuple[Tuple[float, float], ...] = ((-0.50, -0.30), (0.47, -0.27), (0.50, 0.33), (-0.47, 0.36))
#: The bare wall's points touched for its plane, offsets (m) from the point straight ahead.
WALL_POINTS: Tuple[Tuple[float, float], ...] = ((-0.45, -0.3), (0.45, -0.3), (0.45, 0.3), (-0.45, 0.3), (0.0, 0.0))
_MARK_RADIUS, _MARK_HEIGHT = 0.01, 0.008
#: The camera fixed on the base: this far out from the point straight ahead, looking at
#: it, as the simulated world's camera is (:class:`plastr.World`).
_CAMERA_DISTANCE = 0.9


@dataclass(frozen=True, eq=False)
class Registration:
    """What a station's registration found: ``placement`` the truth, ``estimate`` what
    the fits say of it (the planner plans with ``surface``, the estimated
    base-from-map pose; ``true_surface`` is the wall's real one), ``camera_pose`` the
    camera's estimated surface_from_camera (its scans' pose in the map; ``true_camera_pose``
    the real one), and the fits' RMS residuals (m): the wall's plane, the marks' in-plane
    fit and the camera's registration. ``registered`` False: none was made, the
    planner assumes the base stands where it was sent."""

    at: Tuple[float, float]
    placement: Placement
    estimate: Placement
    surface: Array
    true_surface: Array
    camera_pose: Array
    true_camera_pose: Array
    wall_residual: float = 0.0
    mark_error: float = 0.0
    camera_error: float = 0.0
    registered: bool = True

    @classmethod
    def nominal(
        cls, placement: Placement, at: Sequence[float] = (0.0, 0.0), base: Optional[Base] = None
    ) -> "Registration":
        """No registration: the planner takes the base to stand where it was sent."""
        if not isinstance(placement, Placement):
            raise InvalidTypeError(
                f"placement must be a plastr.wall.stations.Placement, got {type(placement).__name__}"
            )
        base = Base() if base is None else base
        if not isinstance(base, Base):
            raise InvalidTypeError(f"base must be a plastr.wall.stations.Base, got {type(base).__name__}")
        at2 = _xy(at, "at")
        t0 = wall_pose(distance=base.distance, height=_HEIGHT, centre=at2)
        truth = t0 @ np.linalg.inv(placement.matrix(at2))
        camera = t0 @ looking_at(at2, _CAMERA_DISTANCE)
        return cls(
            at=at2,
            placement=placement,
            estimate=Placement(),
            surface=t0,
            true_surface=truth,
            camera_pose=looking_at(at2, _CAMERA_DISTANCE),
            true_camera_pose=np.linalg.inv(truth) @ camera,
            registered=False,
        )

    def executed(
        self, start: Sequence[float], goal: Sequence[float]
    ) -> Tuple[Tuple[float, float], Tuple[float, float]]:
        """Where on the wall (map x, y) a sweep planned from ``start`` to ``goal`` lands:
        the arm goes where the estimate puts them, the wall is where the truth is."""
        land = np.linalg.inv(self.true_surface) @ self.surface
        out = []
        for p, name in ((start, "start"), (goal, "goal")):
            x, y = _args.reals(p, name, 2)
            q = land @ np.array([x, y, 0.0, 1.0])
            out.append((float(q[0]), float(q[1])))
        return out[0], out[1]

    def to_json(self) -> Dict[str, Any]:
        return {
            "at": list(self.at),
            "placement": self.placement.to_json(),
            "estimate": self.estimate.to_json(),
            "surface": self.surface.tolist(),
            "camera_pose": self.camera_pose.tolist(),
            "wall_residual": self.wall_residual,
            "mark_error": self.mark_error,
            "camera_error": self.camera_error,
            "registered": self.registered,
        }


def _offsets(points: Any, name: str) -> Array:
    p = _args.array(points, name)
    if p.ndim != 2 or p.shape[1] != 2 or not np.all(np.isfinite(p)):
        raise InvalidValueError(f"{name} must be finite (x, y) offsets (N x 2), got shape {p.shape}")
    return p


def register_station(
    placement: Placement,
    at: Union[Station, Sequence[float]] = (0.0, 0.0),
    base: Optional[Base] = None,
    noise: float = TOUCH_NOISE,
    seed: int = 0,
    marks: Sequence[Sequence[float]] = MARKS,
    wall_points: Sequence[Sequence[float]] = WALL_POINTS,
) -> Registration:
    """The wall registered again, in simulation, at a station whose base was asked to
    stand at ``at`` (a :class:`Station` or its position) and landed ``placement`` off,
    by the cell set-up's own fits on simulated touches (each touched point off by
    N(0, ``noise``²) per axis, drawn from ``seed``):

    1. the TCP touches ``wall_points`` of the bare wall (offsets from ``at``) and
       :func:`plastr.robot.cell.fit_wall` fits their plane (its normal, its distance);
    2. the TCP touches the ``marks`` (raised dabs at known map positions, offsets from
       ``at``) and the least-squares rigid fit of their map positions onto the touched
       ones laid on that plane (the cell's own) gives the map's offset and rotation in
       the plane: the estimated base-from-map pose;
    3. the camera, fixed on the base, scans the bare wall with the marks (the simulated
       world's depth noise) and :func:`plastr.robot.cell.register_camera` registers it to that
       pose from the marks it sees and the touched ones: its scans' pose.

    Refused (:class:`plastr.robot.cell.CellError`) where the set-up would refuse: a plane
    residual over 2 mm, a camera registration error over 5 mm, marks out of view."""
    nominal = Registration.nominal(placement, at.position if isinstance(at, Station) else at, base)
    at2, truth, t0 = nominal.at, nominal.true_surface, nominal.surface
    noise = _args.real(noise, "noise", minimum=0.0, maximum=0.01)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InvalidValueError(f"seed must be a non-negative int, got {seed!r}")
    mark_map = _offsets(marks, "marks") + at2
    wall_map = _offsets(wall_points, "wall_points") + at2
    if len(mark_map) < 2:
        raise InvalidValueError(f"marks must hold at least 2 marks, got {len(mark_map)}")
    rng = np.random.default_rng([int(seed), 27])

    def touch(points: Array, height: float) -> Array:
        p = truth @ np.c_[points, np.full(len(points), height), np.ones(len(points))].T
        out: Array = p[:3].T + rng.normal(0.0, noise, (len(points), 3))
        return out

    plane, residual = fit_wall(touch(wall_map, 0.0))
    touched = touch(mark_map, _MARK_HEIGHT)
    on_plane = (np.linalg.inv(plane) @ np.c_[touched, np.ones(len(touched))].T)[:2].T
    r, off = _rigid2(mark_map, on_plane)  # map -> the fitted plane's frame
    mark_error = float(np.sqrt(np.mean(np.sum((mark_map @ r.T + off - on_plane) ** 2, axis=1))))
    inplane = np.eye(4)
    inplane[:2, :2], inplane[:2, 3] = r, off
    surface = plane @ inplane
    estimate = Placement.of_matrix(np.linalg.inv(surface) @ t0, at2)
    # the camera: fixed on the base, set up looking at the point straight ahead
    true_camera = nominal.true_camera_pose
    spec = WorldSpec()
    res, half = 0.002, (0.75, 0.65)
    shape = (round(2 * half[1] / res), round(2 * half[0] / res))
    origin = (at2[0] - half[0], at2[1] - half[1])
    cy, cx = (np.mgrid[0 : shape[0], 0 : shape[1]] + 0.5) * res
    grid = np.zeros(shape)
    for mx, my in mark_map:
        grid[(cx + origin[0] - mx) ** 2 + (cy + origin[1] - my) ** 2 < _MARK_RADIUS**2] = _MARK_HEIGHT
    bare = _core.render_depth(
        KINECT_NFOV,
        true_camera,
        ElevationMap(grid, res, origin),
        sigma=spec.noise,
        quantum=spec.quantum,
        dropout=spec.dropout,
        seed=int(seed),
    )
    camera_pose, camera_error = register_camera(bare, KINECT_NFOV, surface, touched)
    return Registration(
        at=at2,
        placement=placement,
        estimate=estimate,
        surface=surface,
        true_surface=truth,
        camera_pose=camera_pose,
        true_camera_pose=true_camera,
        wall_residual=residual,
        mark_error=mark_error,
        camera_error=camera_error,
    )
