"""The safety envelope checked before anything moves, and the UR10's collision model.

**The collision model** (:class:`CollisionModel`) is a set of bodies fixed in the frames
of the arm's chain (:meth:`plastr.Robot.frames`: 0 the base, i after joint i, dof + 1 the
TCP), each a *sphere-swept point set*: the convex hull of its points grown by a radius.
:meth:`CollisionModel.ur10` loads the UR10's links from ``data/ur10_collision.json`` (the
convex hulls of the collision meshes of example-robot-data's UR10, in plastr's frames;
``scripts/ur10_collision.py`` made it) and adds the trowel in the TCP frame:

- ``blade``: the blade (``Trowel.width`` along the edge × ``Trowel.length`` from it ×
  ``blade_thickness``) with the stem that holds it, up to ``stem`` m above it;
- ``handle``: a capsule of ``handle_radius`` from the stem's top up the flange's axis to
  the flange.

The clearance of a body to a half-space {x : n·x ≤ d} (a wall, with n its normal
towards the robot) is exact, min_i (n·p_i − d) − r, computed in Rust
(:meth:`plastr.Robot.clearances`); it agrees with coal through pinocchio on the same
geometry (``tests/test_safety.py``; the numbers are in docs/design.md).

**The envelope** (:class:`Envelope`, the cell file's ``"safety"``) and :func:`check`,
which every :class:`plastr.robot.Motion` passes before it is sent:

- every waypoint within the joint limits and speeds (``motion.problems``, from
  :func:`plastr.robot.plan_motion`);
- the TCP inside the envelope's box at every sample;
- the contact force and the stroke speed within their limits;
- every body but the blade at least ``margin`` from the wall at every sample, the wall
  being the plaster's height field given the map (``plaster=``: each body clears the
  plaster under it), else the surface's plane moved out by the highest plaster
  (:func:`wall`), so the arm clears the plaster, not only the bare wall;
- every body, the blade included, at least ``margin`` from each of the envelope's other
  half-spaces (a floor, a ceiling).

The blade is the one part allowed to touch: it is exempt from the wall in the approach,
the stroke and the retract alike, since the approach ends on the plaster (its last
sample is the contact) and the retract starts there, and a blade coming down onto
plaster that stands above the target plane touches it before the contact. What holds
it to its task instead: it never goes below the plane its edge is planned on (the
contact waypoint's, parallel to the wall), to :data:`BLADE_DEPTH`.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, fields
from importlib import resources
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np
import numpy.typing as npt

from .. import _args, _core
from .._core import ElevationMap, Trowel
from ..errors import InvalidTypeError, InvalidValueError
from .kinematics import Motion, Robot, trowel_tool

__all__ = ["MARGIN", "BLADE_DEPTH", "TRANSIT_STEP", "CollisionModel", "Envelope", "wall", "check", "check_transit"]

Array = npt.NDArray[np.float64]

#: The clearance every body but the blade keeps from the wall, m (1 cm).
MARGIN = 0.01
#: How far below the plane its edge is planned on the blade may reach, m: rounding only
#: (inverse kinematics reaches its poses to 1 µm and 1 µrad; the blade's far corners lie
#: within 0.2 m of the TCP).
BLADE_DEPTH = 1e-5


class CollisionModel:
    """Bodies of ``robot`` for clearance checks: ``bodies`` is a sequence of ``(name,
    frame, points (k × 3, m), radius (m))`` (see the module); ``blade`` names the body
    that may touch the wall."""

    def __init__(self, robot: Robot, bodies: Sequence[Tuple[str, int, npt.ArrayLike, float]], blade: str = "blade"):
        if not isinstance(robot, _core.Robot):
            raise InvalidTypeError(f"robot must be a plastr.Robot, got {type(robot).__name__}")
        self.robot = robot
        self.bodies = _core.CollisionBodies(bodies)
        self.names: List[str] = list(self.bodies.names)
        if blade not in self.names:
            raise InvalidValueError(f"blade {blade!r} is none of the bodies {self.names}")
        self.blade = blade

    @classmethod
    def ur10(
        cls,
        tool: Optional[npt.ArrayLike] = None,
        trowel: Optional[Trowel] = None,
        handle_radius: float = 0.02,
        stem: float = 0.08,
        blade_thickness: float = 0.003,
    ) -> "CollisionModel":
        """The UR10's links (``data/ur10_collision.json``) and a trowel at the TCP of
        ``tool`` (tool0-from-TCP, default :func:`plastr.robot.trowel_tool`) whose blade has
        ``trowel``'s size (default ``plastr.Trowel()``) and is ``blade_thickness`` m thick; a
        stem holds it, ``stem`` m high above the flange's foot on the blade, and a handle of
        ``handle_radius`` m runs from the stem up to the flange (both lengths assumptions
        about the tool: a 40 mm mount, with the part within 8 cm of the blade allowed near
        the plaster like the blade)."""
        tool = trowel_tool() if tool is None else _args.pose(tool, "tool")
        trowel = Trowel() if trowel is None else trowel
        if not isinstance(trowel, Trowel):
            raise InvalidTypeError(f"trowel must be a plastr.Trowel, got {type(trowel).__name__}")
        r = _args.real(handle_radius, "handle_radius", positive=True)
        stem = _args.real(stem, "stem", minimum=0.0)
        t = _args.real(blade_thickness, "blade_thickness", positive=True)
        robot = Robot.ur10(tool)
        doc = json.loads(resources.files("plastr").joinpath("data/ur10_collision.json").read_text())
        bodies: List[Tuple[str, int, npt.ArrayLike, float]] = [
            (b["name"], b["frame"], b["points"], 0.0) for b in doc["bodies"]
        ]
        flange = np.linalg.inv(tool)[:3, 3]  # the flange's origin in the TCP frame
        top = t + stem
        if not flange[2] > top:
            raise InvalidValueError(
                f"the tool puts the flange {flange[2]:.4g} m above the blade; this trowel's blade and stem "
                f"need more than {top:.4g} m"
            )
        w, length = trowel.width, trowel.length
        plate = [(x, y, z) for x in (-w / 2, w / 2) for y in (0.0, length) for z in (0.0, t)]
        # the stem's top: a square around the flange's axis enclosing its section
        stem_top = [(flange[0] + sx * r, flange[1] + sy * r, top) for sx in (-1, 1) for sy in (-1, 1)]
        tcp = robot.dof + 1
        bodies.append(("handle", tcp, [(flange[0], flange[1], top), tuple(flange)], r))
        bodies.append(("blade", tcp, plate + stem_top, 0.0))
        return cls(robot, bodies, blade="blade")

    def clearance(self, q: npt.ArrayLike, planes: npt.ArrayLike) -> Array:
        """The signed clearance (m; negative: overlap) of every body to every half-space
        in ``planes`` (rows (nx, ny, nz, d) of {x : n·x ≤ d}, robot base): (bodies,
        planes) for one joint vector ``q``, (samples, bodies, planes) for a trajectory."""
        qa = _args.array(q, "q")
        one = qa.ndim == 1
        out: Array = self.robot.clearances(qa[None, :] if one else qa, self.bodies, planes)
        return out[0] if one else out

    def fits(self, robot: Robot) -> bool:
        """Whether ``robot`` has this model's kinematics and TCP (its frames agree at its
        start posture), so the bodies sit where its links are."""
        if robot.dof != self.robot.dof:
            return False
        q = robot.start()
        return bool(np.allclose(robot.frames(q), self.robot.frames(q), atol=1e-9))


@dataclass(frozen=True)
class Envelope:
    """The limits a motion must keep (see the module); the cell file's ``"safety"``
    (:meth:`to_json` / :meth:`from_json`). The defaults suit a UR10 in front of a wall."""

    #: The TCP's box in the robot base, lower corner (x, y, z), m: the UR10's 1.3 m
    #: reach around the base, down to 0.3 m below it.
    box_min: Tuple[float, float, float] = (-1.3, -1.3, -0.3)
    #: Its upper corner, m.
    box_max: Tuple[float, float, float] = (1.3, 1.3, 1.5)
    #: The largest contact force the blade may be pressed with, N.
    max_force: float = 50.0
    #: The fastest stroke, m/s (250 mm/s: ISO 10218's reduced speed; the paper strokes at 0.1).
    max_stroke_speed: float = 0.25
    #: The clearance every body but the blade keeps from the wall and every body from the
    #: other half-spaces, m.
    margin: float = MARGIN
    #: Other half-spaces the arm must keep out of, each (nx, ny, nz, d) for the solid
    #: {x : n·x ≤ d} in the robot base (n pointing out of it, towards the robot), m: a
    #: floor 0.8 m below the base is (0, 0, 1, -0.8).
    halfspaces: Tuple[Tuple[float, float, float, float], ...] = ()

    def __post_init__(self) -> None:
        lo = _args.reals(self.box_min, "box_min", 3)
        hi = _args.reals(self.box_max, "box_max", 3)
        if not all(a < b for a, b in zip(lo, hi)):
            raise InvalidValueError(f"box_min {lo} must lie below box_max {hi} on every axis")
        set_ = object.__setattr__  # frozen: the fields are normalised once, here
        set_(self, "box_min", lo)
        set_(self, "box_max", hi)
        set_(self, "max_force", _args.real(self.max_force, "max_force", positive=True))
        set_(self, "max_stroke_speed", _args.real(self.max_stroke_speed, "max_stroke_speed", positive=True))
        set_(self, "margin", _args.real(self.margin, "margin", minimum=0.0))
        if isinstance(self.halfspaces, (str, bytes)) or not hasattr(self.halfspaces, "__iter__"):
            raise InvalidTypeError(f"halfspaces must be a sequence of (nx, ny, nz, d), got {self.halfspaces!r}")
        set_(self, "halfspaces", tuple(_args.reals(h, f"halfspaces[{i}]", 4) for i, h in enumerate(self.halfspaces)))

    def to_json(self) -> Dict[str, Any]:
        """The fields as a JSON-ready dict."""
        return {
            f.name: [list(h) for h in self.halfspaces] if f.name == "halfspaces" else _plain(getattr(self, f.name))
            for f in fields(self)
        }

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> "Envelope":
        """The envelope of a :meth:`to_json` dict; fields left out keep their defaults,
        unknown ones are refused."""
        return cls(**_args.fields_of(cls, d, "envelope", "an"))


def _plain(v: Any) -> Any:
    return list(v) if isinstance(v, tuple) else v


def wall(surface: npt.ArrayLike, plaster_height: float) -> Array:
    """The wall as the half-space (nx, ny, nz, d) in the robot base: the surface pose's
    plane (its z the normal towards the robot) moved out by ``plaster_height`` m, the
    highest plaster on the map (surface frame z)."""
    s = _args.pose(surface, "surface")
    h = _args.real(plaster_height, "plaster_height")
    n = s[:3, 2]
    return np.array([*n, float(n @ s[:3, 3]) + h])


_FACES = ("x", "y", "z")
_MODELS: Dict[bytes, CollisionModel] = {}


def _ur10_model(tool: Array) -> CollisionModel:
    key = np.ascontiguousarray(tool, dtype=float).tobytes()
    if key not in _MODELS:
        _MODELS[key] = CollisionModel.ur10(tool)
    return _MODELS[key]


def _when(motion: Motion, k: int) -> str:
    return f"t = {motion.times[k]:.2f} s ({motion.segments[k]})"


def check(
    motion: Motion,
    robot: Robot,
    envelope: Envelope,
    surface: npt.ArrayLike,
    plaster_height: float,
    contact_force: float,
    model: Optional[CollisionModel] = None,
    plaster: Optional[ElevationMap] = None,
) -> List[str]:
    """What keeps ``motion`` (of ``robot``, against the wall at ``surface`` whose highest
    plaster stands ``plaster_height`` m out, pressed with ``contact_force`` N) from being
    sent: ``motion.problems`` and every breach of ``envelope`` (see the module), each
    naming the body, the clearance and the time; empty when it is safe. ``model``
    defaults to :meth:`CollisionModel.ur10` at ``robot``'s tool. With ``plaster`` (the
    map of the wall as measured, heights in the surface frame) the wall is that height
    field rather than a plane at the highest plaster: each body must clear the plaster
    under it (:class:`plastr._core.HeightField`; the bare wall beyond the map), so a pile
    at one end of the wall does not fence the arm off the other."""
    if not isinstance(motion, Motion):
        raise InvalidTypeError(f"motion must be a plastr.robot.Motion, got {type(motion).__name__}")
    if not isinstance(envelope, Envelope):
        raise InvalidTypeError(f"envelope must be a plastr.robot.safety.Envelope, got {type(envelope).__name__}")
    if not isinstance(robot, _core.Robot):
        raise InvalidTypeError(f"robot must be a plastr.Robot, got {type(robot).__name__}")
    force = _args.real(contact_force, "contact_force", minimum=0.0)
    the_wall = wall(surface, plaster_height)
    wall_name = f"the wall (its plaster {float(plaster_height) * 1e3:.1f} mm out)"
    if model is None:
        model = _ur10_model(np.asarray(robot.tool))
    elif not isinstance(model, CollisionModel):
        raise InvalidTypeError(f"model must be a plastr.robot.safety.CollisionModel, got {type(model).__name__}")
    if not model.fits(robot):
        raise InvalidValueError("the collision model is not of this robot (its frames differ at the start posture)")
    problems = list(motion.problems)
    if force > envelope.max_force:
        problems.append(f"contact force {force:g} N exceeds the envelope's {envelope.max_force:g} N")
    speed = motion.speeds.get("stroke", 0.0)
    if speed > envelope.max_stroke_speed:
        problems.append(f"stroke speed {speed:g} m/s exceeds the envelope's {envelope.max_stroke_speed:g} m/s")
    q = np.asarray(motion.q, dtype=float).reshape(-1, robot.dof)
    if not len(q):
        return problems

    def when(k: int) -> str:  # the time and segment of sample k
        return _when(motion, k)

    problems += _box(robot, envelope, q, when)
    # the plane the blade's edge is planned on: through the contact, parallel to the wall
    contact = np.asarray(motion.waypoints["contact"])[:3, 3]
    edge = np.array([*the_wall[:3], float(the_wall[:3] @ contact)])
    planes = np.array([the_wall, edge, *envelope.halfspaces]).reshape(-1, 4)
    c = model.clearance(q, planes)
    margin = envelope.margin
    if plaster is not None:
        if not isinstance(plaster, ElevationMap):
            raise InvalidTypeError(f"plaster must be a plastr.ElevationMap, got {type(plaster).__name__}")
        field = _core.HeightField(surface, plaster)
        c[:, :, 0] = model.robot.field_clearances(q, model.bodies, field, margin)
        wall_name = "the plaster under it"
    for b, name in enumerate(model.names):
        blade = name == model.blade
        if blade:
            k = int(np.argmin(c[:, b, 1]))
            if c[k, b, 1] < -BLADE_DEPTH:
                problems.append(
                    f"{name} {-c[k, b, 1] * 1e3:.1f} mm below the plane its edge is planned on at {when(k)}"
                )
        else:
            problems += _near(name, c[:, b, 0], margin, wall_name, when)
        for i, h in enumerate(envelope.halfspaces):
            problems += _near(name, c[:, b, 2 + i], margin, _half(i, h), when)
    return problems


def _half(i: int, h: Sequence[float]) -> str:
    return f"half-space {i} ({', '.join(f'{v:g}' for v in h)})"


def _near(name: str, clearance: Array, margin: float, what: str, when: Callable[[int], str]) -> List[str]:
    """The breach of ``margin`` by body ``name``'s clearances (per sample) to ``what``,
    named at its deepest sample (``when(k)`` says where that is)."""
    k = int(np.argmin(clearance))
    v = float(clearance[k])
    if v >= margin:
        return []
    where = f"{v * 1e3:.1f} mm from" if v >= 0 else f"{-v * 1e3:.1f} mm into"
    return [f"{name} {where} {what} at {when(k)}; it must keep {margin * 1e3:.0f} mm"]


#: The largest joint step between the samples of a transit that :func:`check_transit`
#: checks, rad (at 1.3 m from the base, 13 mm of travel).
TRANSIT_STEP = 0.01


def check_transit(
    q_from: npt.ArrayLike,
    q_to: npt.ArrayLike,
    robot: Robot,
    envelope: Envelope,
    surface: npt.ArrayLike,
    plaster: ElevationMap,
    model: Optional[CollisionModel] = None,
    what: str = "transit",
) -> List[str]:
    """What keeps the joint move from ``q_from`` to ``q_to`` (``moveJ``: a straight line
    in joint space, sampled every :data:`TRANSIT_STEP`) from being sent: every body at
    least the margin from the plaster
    under it (the height field of ``plaster``) but the blade, which may touch plaster
    (the move ends or starts at the approach over the plaster it trowels) but not the
    bare wall, and from the other half-spaces; the TCP in the box, the joints within
    their limits. Named ``what`` in the messages."""
    if not isinstance(plaster, ElevationMap):
        raise InvalidTypeError(f"plaster must be a plastr.ElevationMap, got {type(plaster).__name__}")
    a = _args.array(q_from, "q_from").ravel()
    b = _args.array(q_to, "q_to").ravel()
    if a.shape != (robot.dof,) or b.shape != (robot.dof,):
        raise InvalidValueError(f"q_from and q_to must hold {robot.dof} joint values, got {a.size} and {b.size}")
    if model is None:
        model = _ur10_model(np.asarray(robot.tool))
    steps = max(1, int(np.ceil(np.abs(b - a).max() / TRANSIT_STEP)))
    q = a + (b - a) * np.linspace(0.0, 1.0, steps + 1)[:, None]
    lo, hi = robot.limits[:, 0], robot.limits[:, 1]
    problems = [
        f"{what}: {robot.joint_names[j]} at {v:.3f} rad is beyond its limits"
        for j, v in enumerate(b)
        if not lo[j] <= v <= hi[j]
    ]
    margin = envelope.margin
    field = _core.HeightField(surface, plaster)
    gap = model.robot.field_clearances(q, model.bodies, field, margin)
    half = np.array(envelope.halfspaces).reshape(-1, 4)
    other = model.clearance(q, half) if len(half) else np.zeros((len(q), len(model.names), 0))
    bare = model.clearance(q, wall(surface, 0.0)[None])[:, :, 0]

    def when(k: int) -> str:
        return f"{k / steps:.0%} of the move"

    found: List[str] = []
    for i, name in enumerate(model.names):
        if name == model.blade:
            # the one part allowed to touch: the move ends (or starts) at the approach, over
            # the plaster it trowels, and a pile may stand higher; never into the bare wall
            found += _near(name, bare[:, i], 0.0, "the bare wall", when)
        else:
            found += _near(name, gap[:, i], margin, "the plaster under it", when)
        for h, plane in enumerate(envelope.halfspaces):
            found += _near(name, other[:, i, h], margin, _half(h, plane), when)
    found += _box(robot, envelope, q, when)
    return problems + [f"{what}: {p}" for p in found]


def _box(robot: Robot, envelope: Envelope, q: Array, when: Callable[[int], str]) -> List[str]:
    """The TCP against the box's faces: a point body at the TCP, each face the outside
    beyond it as a half-space, the same clearance as the bodies'."""
    tcp = _core.CollisionBodies([("TCP", robot.dof + 1, [[0.0, 0.0, 0.0]], 0.0)])
    faces = []
    for axis in range(3):
        e = np.eye(3)[axis]
        faces.append([*e, envelope.box_min[axis]])  # beyond the lower face: x ≤ min
        faces.append([*-e, -envelope.box_max[axis]])  # beyond the upper face: x ≥ max
    c = robot.clearances(q, tcp, np.array(faces))[:, 0, :]
    out = []
    for f in range(6):
        k = int(np.argmin(c[:, f]))  # the deepest beyond the face
        if c[k, f] < 0:
            side, name = ("min", "max")[f % 2], _FACES[f // 2]
            bound = (envelope.box_min, envelope.box_max)[f % 2][f // 2]
            out.append(f"TCP {-c[k, f] * 1e3:.1f} mm beyond the box's {name} {side} ({bound:g} m) at {when(k)}")
    return out
