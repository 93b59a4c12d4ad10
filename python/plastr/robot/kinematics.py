"""The robot side: UR10 kinematics, the trowel's tool frame, and sweeps turned into
motion the arm can execute.

Frames (all right-handed, metres, radians):

- **Robot base**: the URDF's base link. For the shipped UR10 it is the controller's base
  frame, so poses here are URScript poses. (In ROS's ``ur_description`` that frame is
  the link ``base``, not ``base_link``: pass ``base="base"`` there.)
- **Surface frame**: the map frame of plastr's elevation maps (x, y on the surface, as
  in scenario files) with z the surface normal pointing out of the wall towards the
  robot; plaster thickness is measured along +z. Its pose in the robot base is the
  4×4 ``surface`` argument; :func:`wall_pose` and :func:`table_pose` place the default
  work area in front of a UR10 on a vertical wall and on a horizontal table.
- **Trowel TCP** (:func:`trowel_tool`): origin at the middle of the trailing edge, y along
  the blade from the trailing edge towards its front, x along the edge, z the blade's
  normal pointing away from the surface.

A sweep becomes, in the surface frame: approach (``approach`` m above the start along
the normal), contact at the start, the stroke to the goal at ``stroke_speed`` (0.1 m/s
as in the paper) with the edge perpendicular to the motion and the blade pitched up by
the sweep's α, and retract above the goal. The edge runs at the simulator's target height
(the target plane). :func:`plan_motion` samples that path in time, solves IK at every
sample on one continuous branch (each sample takes the solution nearest the previous
one) and checks reach, joint limits, joint speeds and jumps.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from dataclasses import dataclass, field
from importlib import resources
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

from .. import _args, _core
from .._core import Simulator, Sweep
from ..errors import InvalidTypeError, InvalidValueError, MotionError, PlastrError
from ..planners import Planner

__all__ = [
    "Robot",
    "UR10_HOME",
    "trowel_tool",
    "wall_pose",
    "table_pose",
    "contact_pose",
    "Motion",
    "plan_motion",
    "urscript",
    "Reachability",
    "reachability",
    "Executable",
    "execute",
    "MotionError",
]

PathLike = Union[str, "os.PathLike[str]"]
Array = npt.NDArray[np.float64]

#: A UR10 posture facing +x with the elbow up and the flange pointing forward: the
#: default start of the first IK branch.
UR10_HOME: Tuple[float, ...] = (0.0, -math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2, 0.0)
#: Largest joint step (rad) between consecutive samples before it counts as a jump.
MAX_JUMP = 0.2
#: A sweep's motion by default (a cell's unless it says otherwise): the stroke's speed
#: (0.1 m/s, the paper's), m/s; how far out from the plane the blade starts down, m; and
#: how fast it goes down and back, m/s.
STROKE_SPEED = 0.1
APPROACH = 0.05
APPROACH_SPEED = 0.05
#: Speed of the moves along the normal between the standoff and the approach, m/s.
STANDOFF_SPEED = 0.25
#: Fastest TCP speed a motion may ask for, m/s.
MAX_TCP_SPEED = 10.0


def trowel_tool(handle: float = 0.15, blade_length: Optional[float] = None) -> Array:
    """tool0-from-TCP for a trowel whose blade, perpendicular to the flange axis at
    ``handle`` m from the flange and centred on it, has its trailing edge at the
    flange's −y side (see the module's frames). ``blade_length`` defaults to the
    default :class:`plastr.Trowel`'s."""
    handle = _args.real(handle, "handle", minimum=0.0)
    blade_length = _args.real(
        _core.Trowel().length if blade_length is None else blade_length, "blade_length", minimum=0.0
    )
    t = np.diag([-1.0, 1.0, -1.0, 1.0])  # Ry(π): TCP z back towards the flange
    t[:3, 3] = (0.0, -blade_length / 2, handle)
    return t


class Robot(_core.Robot):
    """A serial arm from a URDF. ``fk(q)`` → 4×4, ``jacobian(q)`` → 6×n,
    ``ik(pose, q_near=None)`` → joint vectors within the limits, nearest first;
    ``joint_names``, ``limits`` (n×2), ``velocity_limits``, ``tool`` (4×4 after the tip),
    ``closed_form`` (UR geometry recognised). ``home`` is the default IK start."""

    home: Tuple[float, ...] = ()

    @classmethod
    def ur10(cls, tool: Optional[npt.ArrayLike] = None) -> "Robot":
        """The shipped UR10 (base_link … tool0), with ``tool`` (default
        :func:`trowel_tool`) after tool0; ``np.eye(4)`` for the bare flange."""
        text = resources.files("plastr").joinpath("data/ur10.urdf").read_text()
        robot = cls(text, "base_link", "tool0", trowel_tool() if tool is None else tool)
        robot.home = UR10_HOME
        return robot

    @classmethod
    def from_urdf(
        cls, path: PathLike, base: str = "base_link", tip: str = "tool0", tool: Optional[npt.ArrayLike] = None
    ) -> "Robot":
        """The chain from link ``base`` to link ``tip`` of the URDF file ``path``. A file
        that cannot be read raises ``OSError``; one that is not a usable URDF,
        :class:`plastr.InvalidValueError`."""
        with open(path, encoding="utf-8") as f:
            text = f.read()
        return cls(text, base, tip, tool)

    def start(self) -> Array:
        return np.asarray(self.home if len(self.home) == self.dof else np.zeros(self.dof), dtype=float)


def _surface_pose(x: Array, y: Array, origin: Array) -> Array:
    t = np.eye(4)
    t[:3, 0], t[:3, 1] = x, y
    t[:3, 2] = np.cross(x, y)
    t[:3, 3] = origin
    return t


def _placed(x: Sequence[float], y: Sequence[float], point: Sequence[float], centre: Sequence[float]) -> Array:
    ax, ay = np.asarray(x, float), np.asarray(y, float)
    origin = np.asarray(point, float) - centre[0] * ax - centre[1] * ay
    return _surface_pose(ax, ay, origin)


def wall_pose(distance: float = 0.75, height: float = 0.2, centre: Tuple[float, float] = (0.65, 0.45)) -> Array:
    """Surface pose of a vertical wall ``distance`` m in front of the base (along +x),
    with the map point ``centre`` (default: the built-in work area's centre) straight
    ahead at ``height`` m above the base; map x runs to the robot's right (−y), map y
    up, the normal towards the robot."""
    return _placed((0.0, -1.0, 0.0), (0.0, 0.0, 1.0), (distance, 0.0, height), centre)


def table_pose(distance: float = 0.65, height: float = -0.1, centre: Tuple[float, float] = (0.65, 0.45)) -> Array:
    """Surface pose of a horizontal table whose map point ``centre`` lies ``distance`` m
    in front of the base at ``height`` m (below the base when negative); map y points
    away from the robot, the normal up."""
    return _placed((0.0, -1.0, 0.0), (1.0, 0.0, 0.0), (distance, 0.0, height), centre)


def contact_pose(
    surface: npt.ArrayLike, point: Sequence[float], direction: Sequence[float], pitch: float, lift: float = 0.0
) -> Array:
    """Base-from-TCP pose with the trailing edge's middle at ``point`` (x, y, z in the
    surface frame), moving along ``direction`` (x, y), the blade pitched by ``pitch``
    rad, ``lift`` m further out along the normal."""
    return _core.contact_pose(surface, point, direction, pitch, lift)


def _ur_pose(t: Array) -> str:
    v = [*t[:3, 3], *_core.rotation_vector(t[:3, :3])]
    return "p[" + ", ".join(f"{x:.6f}" for x in v) + "]"


def _ur_joints(q: Array) -> str:
    return "[" + ", ".join(f"{x:.6f}" for x in q) + "]"


@dataclass
class Motion:
    """A sweep as executable motion: the waypoints (base-from-TCP), the time-sampled
    joint trajectory on one IK branch, and what stands in the way of executing it
    (``problems``; empty when ``ok``)."""

    sweep: Sweep
    pitch: float
    joint_names: List[str]
    tool: Array
    waypoints: Dict[str, Array]
    speeds: Dict[str, float]
    times: Array
    q: Array
    segments: List[str]
    problems: List[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.problems

    @property
    def duration(self) -> float:
        return float(self.times[-1]) if len(self.times) else 0.0

    def check(self) -> "Motion":
        """Raises :class:`MotionError` listing the problems, if any."""
        if self.problems:
            raise MotionError(f"sweep {self.sweep.as_tuple()} cannot be executed: " + "; ".join(self.problems))
        return self

    def to_urscript(self, name: str = "plastr_sweep") -> str:
        return urscript([self], name=name)

    def to_json(self) -> str:
        return json.dumps(
            {
                "sweep": list(self.sweep.as_tuple()),
                "pitch": self.pitch,
                "joint_names": self.joint_names,
                "tool": self.tool.tolist(),
                "waypoints": {k: v.tolist() for k, v in self.waypoints.items()},
                "speeds": self.speeds,
                "trajectory": [
                    {"t": float(t), "q": q.tolist(), "segment": s} for t, q, s in zip(self.times, self.q, self.segments)
                ],
                "ok": self.ok,
                "problems": self.problems,
            },
            indent=1,
        )


def plan_motion(
    robot: Robot,
    surface: npt.ArrayLike,
    sweep: Sweep,
    pitch: float,
    target_height: float,
    q_start: Optional[npt.ArrayLike] = None,
    stroke_speed: float = STROKE_SPEED,
    approach: float = APPROACH,
    approach_speed: float = APPROACH_SPEED,
    dt: float = 0.02,
    standoff: float = 0.0,
    standoff_speed: float = STANDOFF_SPEED,
) -> Motion:
    """``sweep`` (surface frame) with blade pitch ``pitch`` and the edge at height
    ``target_height`` (the simulator's) as a :class:`Motion` of ``robot``. The first
    sample takes the IK solution nearest ``q_start`` (default: the robot's home). With a
    ``standoff`` beyond ``approach`` the motion begins and ends that far out from the
    plane (waypoints "standoff_in", "standoff_out"), moving straight along the normal at
    ``standoff_speed`` to the approach and back from the retract: the joint moves to and
    from it then stay that far from the wall."""
    if not isinstance(sweep, Sweep):
        raise InvalidTypeError(f"sweep must be a plastr.Sweep, got {type(sweep).__name__}")
    # no arm moves a tool faster than this; beyond it the sampling degenerates
    stroke_speed = _args.real(stroke_speed, "stroke_speed", positive=True, maximum=MAX_TCP_SPEED)
    approach_speed = _args.real(approach_speed, "approach_speed", positive=True, maximum=MAX_TCP_SPEED)
    dt = _args.real(dt, "dt", positive=True)
    approach = _args.real(approach, "approach", minimum=0.0)
    standoff = _args.real(standoff, "standoff", minimum=0.0)
    standoff_speed = _args.real(standoff_speed, "standoff_speed", positive=True, maximum=MAX_TCP_SPEED)
    target_height = _args.real(target_height, "target_height")
    pitch = _args.real(pitch, "pitch")
    for name, v in (("stroke", sweep.length / stroke_speed), ("approach", approach / approach_speed)):
        if v / dt > 1e6:
            raise InvalidValueError(f"the {name} would take {v / dt:.3g} samples of dt = {dt} s; at most 1e6")
    s = _args.pose(surface, "surface")
    start = np.array([*sweep.start, target_height])
    goal = np.array([*sweep.goal, target_height])
    direction = goal[:2] - start[:2]
    if np.hypot(*direction) == 0:
        direction = np.array([0.0, 1.0])

    def pose(p: Array, lift: float = 0.0) -> Array:
        return contact_pose(s, tuple(p), tuple(direction), pitch, lift)

    waypoints = {
        "approach": pose(start, approach),
        "contact": pose(start),
        "goal": pose(goal),
        "retract": pose(goal, approach),
    }
    plan = [
        ("approach", waypoints["approach"], waypoints["contact"], approach_speed),
        ("stroke", waypoints["contact"], waypoints["goal"], stroke_speed),
        ("retract", waypoints["goal"], waypoints["retract"], approach_speed),
    ]
    speeds = {"approach": approach_speed, "stroke": stroke_speed, "retract": approach_speed}
    begin = "approach"
    if standoff > approach:
        waypoints = {"standoff_in": pose(start, standoff), **waypoints, "standoff_out": pose(goal, standoff)}
        plan = [
            ("standoff_in", waypoints["standoff_in"], waypoints["approach"], standoff_speed),
            *plan,
            ("standoff_out", waypoints["retract"], waypoints["standoff_out"], standoff_speed),
        ]
        speeds.update(standoff_in=standoff_speed, standoff_out=standoff_speed)
        begin = "standoff_in"
    times, poses, labels = [0.0], [waypoints[begin]], [begin]
    for label, a, b, v in plan:
        length = float(np.linalg.norm(b[:3, 3] - a[:3, 3]))
        steps = max(1, math.ceil(length / (v * dt) - 1e-9))
        for k in range(1, steps + 1):
            p = a.copy()
            p[:3, 3] = a[:3, 3] + (b[:3, 3] - a[:3, 3]) * (k / steps)
            times.append(times[-1] + length / v / steps)
            poses.append(p)
            labels.append(label)
    near = robot.start() if q_start is None else np.asarray(q_start, dtype=float)
    # one IK branch per start solution, nearest first: the first that runs through
    # without a problem wins (a branch can meet a wrist singularity another avoids)
    starts = robot.ik(poses[0], q_near=near)
    if not starts:
        qs: List[Array] = []
        problems = [f"approach unreachable (TCP at {np.round(poses[0][:3, 3], 4).tolist()} m)"]
    else:
        first = None
        for q0 in starts:
            qs, problems = _follow(robot, times, poses, labels, q0)
            if not problems:
                break
            first = first or (qs, problems)
        else:
            qs, problems = first or ([], [])
    n = len(qs)
    return Motion(
        sweep=sweep,
        pitch=float(pitch),
        joint_names=list(robot.joint_names),
        tool=np.asarray(robot.tool),
        waypoints=waypoints,
        speeds=speeds,
        times=np.asarray(times[:n]),
        q=np.asarray(qs).reshape(n, robot.dof),
        segments=labels[:n],
        problems=problems,
    )


def _follow(
    robot: Robot, times: List[float], poses: List[Array], labels: List[str], q0: Array
) -> Tuple[List[Array], List[str]]:
    """The joint path through ``poses`` from ``q0``, each sample nearest the one before,
    and the problems met (reach, jumps, speeds); it stops at the first unreachable
    sample or jump."""
    qs, problems = [q0], []
    vmax = robot.velocity_limits
    for i in range(1, len(poses)):
        sols = robot.ik(poses[i], q_near=qs[-1])
        if not sols:
            problems.append(
                f"{labels[i]} unreachable at t = {times[i]:.2f} s (TCP at {np.round(poses[i][:3, 3], 4).tolist()} m)"
            )
            break
        q = sols[0]
        step = np.abs(q - qs[-1])
        if step.max() > MAX_JUMP:
            problems.append(
                f"IK branch jump of {step.max():.3f} rad in {robot.joint_names[int(np.argmax(step))]} "
                f"at t = {times[i]:.2f} s"
            )
            break
        speed = step / (times[i] - times[i - 1])
        j = int(np.argmax(speed / vmax))
        if speed[j] > vmax[j]:
            problems.append(
                f"{robot.joint_names[j]} at {speed[j]:.3f} rad/s exceeds its {vmax[j]:.3f} rad/s "
                f"at t = {times[i]:.2f} s"
            )
        qs.append(q)
    return qs, problems


def urscript(
    motions: Sequence[Motion],
    name: str = "plastr_sweeps",
    blend: float = 0.02,
    joint_speed: float = 0.5,
    joint_acceleration: float = 1.0,
    acceleration: float = 0.5,
) -> str:
    """A URScript program running ``motions`` in order: ``set_tcp`` to the trowel,
    ``movej`` to each approach on the planned IK branch, then ``movel`` down to contact
    and along the stroke at its speed, each ending exactly (r = 0) so the blade touches
    where the plan says, and the retract, blended by ``blend`` m into the next sweep's
    approach."""
    if not motions:
        raise InvalidValueError("urscript needs at least one motion")
    for m in motions:
        m.check()
    lines = [
        f"def {name}():",
        f"  # plastr: {len(motions)} sweep(s); poses are TCP poses in the robot base frame",
        f"  set_tcp({_ur_pose(motions[0].tool)})",
    ]
    for i, m in enumerate(motions):
        r = blend if i + 1 < len(motions) else 0.0  # the retract blends into the next sweep's approach
        lines += [
            f"  # sweep {i + 1}: {tuple(round(v, 4) for v in m.sweep.as_tuple())} m, pitch {m.pitch:.4f} rad",
            f"  movej({_ur_joints(m.q[0])}, a={joint_acceleration}, v={joint_speed}, r=0.0)",
            f"  movel({_ur_pose(m.waypoints['contact'])}, a={acceleration}, v={m.speeds['approach']}, r=0.0)",
            f"  movel({_ur_pose(m.waypoints['goal'])}, a={acceleration}, v={m.speeds['stroke']}, r=0.0)",
            f"  movel({_ur_pose(m.waypoints['retract'])}, a={acceleration}, v={m.speeds['retract']}, r={r})",
        ]
    lines += ["end", f"{name}()", ""]
    return "\n".join(lines)


@dataclass
class Reachability:
    """Which points of a work area the arm can trowel: ``fraction[r, c]`` of the stroke
    directions at the point (``xs[c]``, ``ys[r]``) whose contact pose has an IK
    solution; ``reachable`` where all of them do."""

    xs: Array
    ys: Array
    fraction: Array

    @property
    def reachable(self) -> npt.NDArray[np.bool_]:
        out: npt.NDArray[np.bool_] = self.fraction >= 1.0
        return out


def reachability(
    robot: Robot,
    surface: npt.ArrayLike,
    work_area: Tuple[float, float, float, float],
    target_height: float = 0.0,
    spacing: float = 0.05,
    directions: int = 8,
    pitch: Union[float, Sequence[float]] = math.radians(10),
) -> Reachability:
    """A reachability map of ``work_area`` (x0, y0, x1, y1) for the arm at the given
    surface placement, on a grid of ``spacing`` m, for ``directions`` stroke directions.
    ``pitch``: the blade's pitch (rad), or several, each of which a direction must
    reach (tried in the order given: put the likeliest to fail first)."""
    x0, y0, x1, y1 = _args.reals(work_area, "work_area", 4)
    spacing = _args.real(spacing, "spacing", positive=True)
    if isinstance(directions, bool) or not isinstance(directions, int) or not 1 <= directions <= 360:
        raise InvalidValueError(f"directions must be an int in 1..360, got {directions!r}")
    if (x1 - x0) / spacing * (y1 - y0) / spacing > 1e6:
        raise InvalidValueError(f"spacing {spacing} m gives more than a million points over {work_area}")
    xs = np.linspace(x0, x1, max(2, round((x1 - x0) / spacing) + 1))
    ys = np.linspace(y0, y1, max(2, round((y1 - y0) / spacing) + 1))
    many = isinstance(pitch, (Sequence, np.ndarray)) and not isinstance(pitch, str)
    given: Sequence[Any] = pitch if many else [pitch]  # type: ignore[assignment]
    pitches = [_args.real(p, "pitch") for p in given]
    if not pitches:
        raise InvalidValueError("pitch must be a number or a non-empty sequence of them")
    angles = [2 * math.pi * k / directions for k in range(directions)]
    frac = robot.reachability(surface, xs, ys, target_height, angles, pitches, robot.start())
    return Reachability(xs, ys, frac)


class Executable:
    """Wraps a planner so that it plans only sweeps the arm can execute: a planned
    sweep whose motion fails is cut to its longest executable stretch (sampled every
    ``step`` m along it), then halved towards its end that moves well;
    :class:`MotionError` if none is at least a cell long.

    ``accept``, when given, is asked about every motion the arm can execute and returns
    what else stands in its way (an empty list: none), e.g. the safety envelope's
    verdict, ``lambda m: plastr.robot.safety.check(m, robot, envelope, surface, height,
    force)``; a motion it refuses counts as failed, and of a refused sweep's halves the
    one towards its start is tried first, then the other. ``q_start``: the posture the
    arm moves from (its IK branch is the one nearest it); ``motion``:
    :func:`plan_motion`'s speeds and approach (a cell's)."""

    def __init__(
        self,
        planner: Planner,
        robot: Robot,
        surface: npt.ArrayLike,
        step: float = 0.02,
        accept: Optional[Callable[[Motion], List[str]]] = None,
        q_start: Optional[npt.ArrayLike] = None,
        **motion: float,
    ) -> None:
        if not callable(getattr(planner, "plan", None)):
            raise InvalidTypeError(f"planner must have a plan(sim) method, got {type(planner).__name__}")
        if accept is not None and not callable(accept):
            raise InvalidTypeError(f"accept must be callable, got {type(accept).__name__}")
        step = _args.real(step, "step", positive=True)
        self.planner, self.robot, self.surface, self.step = planner, robot, _args.pose(surface, "surface"), step
        self.accept = accept
        unknown = sorted(
            set(motion) - {"stroke_speed", "approach", "approach_speed", "dt", "standoff", "standoff_speed"}
        )
        if unknown:
            raise InvalidValueError(
                f"unknown motion setting {unknown[0]!r} (stroke_speed, approach, approach_speed, dt)"
            )
        self.motion_settings = motion
        # the IK branch nearest the posture the arm starts from (the robot's home if None)
        self.q_start = None if q_start is None else np.asarray(q_start, dtype=float)
        self.name = f"{getattr(planner, 'name', type(planner).__name__)}+executable"
        self.last_motion: Optional[Motion] = None

    def reset(self) -> None:
        if hasattr(self.planner, "reset"):
            self.planner.reset()

    def motion(self, sim: Simulator, sweep: Sweep) -> Motion:
        """The motion of ``sweep``; one the arm can execute carries ``accept``'s problems."""
        pitch = sim.pitch_for(sweep.start, sweep.goal)
        m = plan_motion(
            self.robot, self.surface, sweep, pitch, sim.target_height, q_start=self.q_start, **self.motion_settings
        )
        if m.ok and self.accept is not None:
            refused = list(self.accept(m))
            if refused:
                m = dataclasses.replace(m, problems=refused)
        return m

    def plan(self, sim: Simulator) -> Sweep:
        sweep: Sweep = self.planner.plan(sim)
        m = self.motion(sim, sweep)
        if not m.ok:
            cut = self._cut(sim, sweep)
            if cut.as_tuple() != sweep.as_tuple():  # all reachable: the same motion again
                sweep, m = cut, self.motion(sim, cut)
        for _ in range(12):  # halve towards the end that moves well until it does
            if m.ok:
                break
            a, b = np.asarray(sweep.start), np.asarray(sweep.goal)
            stroke = [t for t, lab in zip(m.times, m.segments) if lab == "stroke"]
            keep_start = bool(stroke)  # it failed during the stroke: keep its start
            mid = (a + b) / 2
            halves = [Sweep(tuple(a), tuple(mid)), Sweep(tuple(mid), tuple(b))]
            if not keep_start:
                halves.reverse()
            sweep = halves[0]
            if sweep.length < sim.elevation_map().resolution:
                break
            m = self.motion(sim, sweep)
            if not m.ok and self.accept is not None:
                # a refusal says nothing of which end is at fault: try the other half too
                other = self.motion(sim, halves[1])
                if other.ok:
                    sweep, m = halves[1], other
        self.last_motion = m.check()
        return sweep

    def _cut(self, sim: Simulator, sweep: Sweep) -> Sweep:
        """The longest stretch of ``sweep`` whose contact poses all have IK solutions."""
        a, b = np.asarray(sweep.start), np.asarray(sweep.goal)
        n = max(2, math.ceil(sweep.length / self.step) + 1)
        pts = [a + (b - a) * k / (n - 1) for k in range(n)]
        pitch = sim.pitch_for(sweep.start, sweep.goal)
        ok = [
            bool(self.robot.ik(contact_pose(self.surface, (*p, sim.target_height), b - a, pitch), self.robot.start()))
            for p in pts
        ]
        best, run = (0, 0), 0
        for i, good in enumerate(ok):
            run = run + 1 if good else 0
            if run > best[1] - best[0]:
                best = (i - run + 1, i + 1)
        if best[1] - best[0] < 2:
            raise MotionError(f"no part of sweep {sweep.as_tuple()} is reachable")
        return Sweep(tuple(pts[best[0]]), tuple(pts[best[1] - 1]))


def execute(
    motions: Sequence[Motion],
    host: Optional[str] = None,
    dry_run: bool = True,
    joint_speed: float = 0.5,
    joint_acceleration: float = 1.0,
    acceleration: float = 0.5,
) -> List[str]:
    """Runs ``motions`` on a real UR arm at ``host`` through ``ur_rtde``
    (``pip install 'plastr[ur]'``): setTcp, then per sweep moveJ to the approach and
    moveL down, along the stroke and up. With ``dry_run`` (the default) nothing is
    sent: the calls are printed and returned."""
    if not motions:
        raise InvalidValueError("execute needs at least one motion")
    for m in motions:
        m.check()
    tcp = [*motions[0].tool[:3, 3], *_core.rotation_vector(motions[0].tool[:3, :3])]
    steps: List[Tuple[str, Any]] = [("setTcp", (tcp,))]
    for m in motions:
        steps.append(("moveJ", (m.q[0].tolist(), joint_speed, joint_acceleration)))
        for w, s in (("contact", "approach"), ("goal", "stroke"), ("retract", "retract")):
            pose = m.waypoints[w]
            steps.append(("moveL", ([*pose[:3, 3], *_core.rotation_vector(pose[:3, :3])], m.speeds[s], acceleration)))

    def show(v: Any) -> str:
        return "[" + ", ".join(f"{x:.6f}" for x in v) + "]" if isinstance(v, list) else repr(v)

    calls = [f"{name}({', '.join(show(a) for a in args)})" for name, args in steps]
    if dry_run:
        for c in calls:
            print(f"[dry run] rtde_control.{c}")
        return calls
    if not host:
        raise InvalidValueError("execute needs the robot's host unless dry_run=True")
    try:
        import rtde_control  # type: ignore[import-not-found, unused-ignore]
    except ImportError:
        raise PlastrError("executing on a robot needs ur_rtde: pip install 'plastr[ur]'") from None
    rtde = rtde_control.RTDEControlInterface(host)
    try:
        for name, args in steps:
            if getattr(rtde, name)(*args) is False:
                raise MotionError(f"the robot refused {name}{args}")
    finally:
        rtde.stopScript()
    return calls
