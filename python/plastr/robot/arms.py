"""Robot arms behind one small interface: the force-controlled stroke of a sweep on a
UR arm, played on a real controller through ``ur_rtde``, on the simulated robot, or in
a dry run that records every call it would send.

A stroke (:meth:`UrArm.execute`), from a checked :class:`plastr.robot.Motion`:

1. ``moveJ`` to the motion's first posture on its IK branch, then (with a standoff)
   ``moveL`` in along the normal to the approach (the blade ``approach`` m out above
   the start);
2. ``zeroFtSensor`` there, away from contact (zeroed under load, the arm would push
   later by the load);
3. ``moveL`` to the search start, ``search`` m above the highest plaster measured under
   the blade's edge at the start, then ``moveUntilContact`` along the normal at
   ``contact_speed``: the blade touches the plaster (at worst the bare wall, gently:
   the controller stops on contact);
4. ``forceModeSetDamping`` and ``forceMode`` in the surface frame at the contact point,
   only the normal axis compliant (selection 0 0 1 0 0 0), the wrench the cell's
   ``contact_force`` into the wall, type 2 (the frame as given), limits: the speed
   along the normal ``compliance_speed``, the in-plane and angular deviations
   ``deviation_limit`` and ``angle_limit``;
5. ``moveL`` along the stroke to the goal at the planned speed, asynchronously, while
   plastr watches every control period (``initPeriod``/``waitPeriod``, the watchdog
   kicked): a protective stop, or after ``grace`` s the normal force leaving its band
   (``contact_force`` × (1 ± ``force_band``)) or the blade's edge leaving the planned
   plane (the target plane the planner's model puts it on) by ``deviation_limit``,
   stops the stroke (``stopL``);
6. ``forceModeStop``, ``moveL`` out to the retract pose (and on to the standoff).

Every move but ``moveUntilContact`` is sent asynchronously and waited for period by
period, so the RTDE watchdog (``setWatchdog``, the cell's frequency) is kicked and a
protective stop seen while the arm moves; ``moveUntilContact`` blocks (ur_rtde has no
asynchronous form), which is why it starts ``search`` above the plaster the camera
measured: the contact comes within a fraction of a second, and a blade that meets
nothing is stopped by the starved watchdog within 1/``watchdog`` s.

Why a deviation limit of 1 mm by default: the planner's model puts the edge on the
target plane and the finish asked for is ±2 mm (:data:`plastr.COMPLETED_TOLERANCE`);
an edge within half of it of the plane leaves the plaster where the plan expects it,
while a limit under a few tenths of a millimetre would trip on the force loop's own
ripple against a hard lump. The band of the force is wide (±60 % by default) because
the normal force on plaster varies with what the blade meets; it catches the blade
off the wall (no force) and a blade riding on something hard (much more).

Controllers (one flat interface of the RTDE calls the stroke uses; :data:`COMMANDS`
and the queries): :class:`UrRtde` (``ur_rtde``'s control, receive and IO interfaces
of a real arm), :class:`SimController` (the simulated robot: it tracks the commanded
TCP and, given a :class:`plastr.World`, trowels it along the strokes it executes) and
:class:`Recorder` (wraps any controller and keeps every command with its arguments).
The dry run of any robot is the recorder around the simulated robot without a world:
nothing reaches an arm, and the recorder holds every call that would have been sent.
:func:`open_robot` reads the command line's robot spec.

Faults: any failure (a protective stop, an exception from ``ur_rtde``, a lost
connection, Ctrl-C) during a stroke stops the arm (``forceModeStop``, ``stopL``),
retracts it along the normal where the controller still takes commands, and raises
:class:`plastr.errors.DeviceError` (or lets ``KeyboardInterrupt`` through) carrying the
:class:`Stroke` done so far (``error.stroke``): how far along the sweep the blade got.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, List, NoReturn, Optional, Sequence, Tuple

import numpy as np
import numpy.typing as npt

from .. import _args, _core
from ..errors import DeviceError, InvalidTypeError, InvalidValueError, MissingExtraError
from .kinematics import Motion

__all__ = [
    "COMMANDS",
    "StrokeSettings",
    "Stroke",
    "UrArm",
    "UrRtde",
    "SimController",
    "Recorder",
    "Fault",
    "open_robot",
    "robot_host",
    "edge_top",
    "pose_vector",
    "pose_matrix",
]

Array = npt.NDArray[np.float64]

#: The RTDE calls that command the arm (every other call plastr makes only reads its
#: state): what :class:`Recorder` keeps.
COMMANDS = (
    "setTcp",
    "setPayload",
    "setWatchdog",
    "kickWatchdog",
    "setSpeedSlider",
    "zeroFtSensor",
    "moveJ",
    "moveL",
    "moveUntilContact",
    "forceModeSetDamping",
    "forceMode",
    "forceModeStop",
    "stopL",
    "teachMode",
    "endTeachMode",
    "stopScript",
)
#: The speed slider's range the controller accepts: 0 protectively stops the next move.
SPEED_SLIDER_RANGE = (0.01, 1.0)


def pose_vector(t: npt.ArrayLike) -> List[float]:
    """A 4×4 pose as URScript's [x, y, z, rx, ry, rz] (rotation vector)."""
    m = _args.pose(t, "pose")
    return [float(v) for v in (*m[:3, 3], *_core.rotation_vector(m[:3, :3]))]


def pose_matrix(v: Sequence[float]) -> Array:
    """URScript's [x, y, z, rx, ry, rz] as a 4×4 pose."""
    x = _args.reals(v, "pose", 6)
    out = np.eye(4)
    out[:3, :3] = _core.rotation_matrix(np.asarray(x[3:]))
    out[:3, 3] = x[:3]
    return out


@dataclass(frozen=True)
class StrokeSettings:
    """How a stroke presses (the cell's; SI units). ``contact_force``: the normal force
    the blade presses with, N; ``force_band``: the fraction either side of it the
    measured normal force may stray before the stroke is stopped; ``deviation_limit``:
    the largest distance of the blade's edge from the planned plane, and of the TCP from
    the programmed path in the plane, m; ``angle_limit``: the largest angular deviation,
    rad; ``compliance_speed``: the fastest the compliant normal axis may move, m/s;
    ``contact_speed``: the speed of the search for contact, m/s; ``search``: where the
    search starts above the highest plaster under the edge, m; ``damping``: force mode's
    damping (0..1); ``grace``: how long after the stroke starts the force and the
    deviation may be out of bounds while the blade beds into the plaster, s;
    ``acceleration``: of the linear moves, m/s²; ``joint_speed``, ``joint_acceleration``:
    of ``moveJ``. The watch loop runs at the controller's period (``initPeriod`` /
    ``waitPeriod``: 8 ms on a CB3, 2 ms on an e-Series)."""

    contact_force: float = 20.0
    force_band: float = 0.6
    deviation_limit: float = 0.001
    angle_limit: float = 0.05
    compliance_speed: float = 0.02
    contact_speed: float = 0.01
    search: float = 0.005
    damping: float = 0.005
    grace: float = 0.2
    acceleration: float = 0.5
    joint_speed: float = 0.5
    joint_acceleration: float = 1.0

    def __post_init__(self) -> None:
        for k in (
            "contact_force",
            "deviation_limit",
            "angle_limit",
            "acceleration",
            "joint_speed",
            "joint_acceleration",
        ):
            object.__setattr__(self, k, _args.real(getattr(self, k), k, positive=True))
        # a search for contact or a compliant axis faster than these is no longer gentle
        for k, most in (("contact_speed", 0.05), ("compliance_speed", 0.1)):
            object.__setattr__(self, k, _args.real(getattr(self, k), k, positive=True, maximum=most))
        for k in ("search", "grace"):
            object.__setattr__(self, k, _args.real(getattr(self, k), k, minimum=0.0))
        object.__setattr__(self, "force_band", _args.real(self.force_band, "force_band", positive=True, maximum=1.0))
        object.__setattr__(self, "damping", _args.real(self.damping, "damping", minimum=0.0, maximum=1.0))

    def to_json(self) -> Dict[str, float]:
        return {k: float(getattr(self, k)) for k in self.__dataclass_fields__}

    @classmethod
    def from_json(cls, doc: Dict[str, Any]) -> "StrokeSettings":
        unknown = sorted(set(doc) - set(cls.__dataclass_fields__))
        if unknown:
            raise InvalidValueError(
                f"unknown stroke setting {unknown[0]!r}; known: {', '.join(cls.__dataclass_fields__)}"
            )
        return cls(**doc)


@dataclass
class Stroke:
    """What one stroke did: ``status`` "done", "stopped" (plastr stopped it: force or
    deviation out of bounds) or "fault" (the controller failed), the ``reason``, how far
    along the sweep the blade got (``fraction``, 0..1, of the planned stroke) and what
    was read back every period during it: times (s from contact), the edge's distance
    from the planned plane (m, + out of the wall) and the normal force (N, + pressing)."""

    status: str = "done"
    reason: str = ""
    fraction: float = 0.0
    times: List[float] = field(default_factory=list)
    deviation: List[float] = field(default_factory=list)
    force: List[float] = field(default_factory=list)

    def to_json(self) -> Dict[str, Any]:
        return {
            "status": self.status,
            "reason": self.reason,
            "fraction": self.fraction,
            "times": self.times,
            "deviation": self.deviation,
            "force": self.force,
        }


#: How long an asynchronous move may take to start before it counts as refused, s.
START_TIMEOUT = 1.0
#: How near its target a move must end, m (and rad for a joint move).
REACHED = 0.002


class UrArm:
    """A UR arm holding the trowel, commanded through ``controller`` (any of
    :class:`UrRtde`, :class:`SimController`, :class:`Recorder`) with the cell's
    ``settings``, ``tool`` (tool0-from-TCP, 4×4), ``payload`` (kg, centre of gravity
    from the flange, m), speed slider, watchdog (Hz) and ``retract`` (the distance, m,
    and speed, m/s, the blade backs off the wall after a fault: the cell's approach);
    ``surface`` is the surface pose in the robot base (4×4). :meth:`of` takes them from a
    :class:`plastr.robot.cell.Cell`. :meth:`start` sets the arm up and starts feeding the
    watchdog, :meth:`execute` runs one stroke, :meth:`move_to` a posture (the one out of
    the camera's view while it senses), :meth:`stop` halts (and backs off the wall if
    the blade is near it), :meth:`close` ends the session.

    Every controller call goes through one lock: a thread kicks the watchdog from
    :meth:`start` to :meth:`close` (twice per watchdog period) while nothing else is on
    the controller; the blocking ``moveUntilContact`` holds the lock, so the watchdog
    bounds it."""

    def __init__(
        self,
        controller: Any,
        surface: npt.ArrayLike,
        settings: StrokeSettings,
        tool: npt.ArrayLike,
        payload: Tuple[float, Sequence[float]],
        speed_slider: float,
        watchdog: float,
        retract: Tuple[float, float],
    ) -> None:
        if not isinstance(settings, StrokeSettings):
            raise InvalidTypeError(f"settings must be plastr.robot.arms.StrokeSettings, got {type(settings).__name__}")
        self.c = controller
        self.surface = _args.pose(surface, "surface")
        self.settings = settings
        self.tool = _args.pose(tool, "tool")
        mass = _args.real(payload[0], "payload mass", minimum=0.0)
        self.payload = (mass, list(_args.reals(payload[1], "payload centre of gravity", 3)))
        lo, hi = SPEED_SLIDER_RANGE
        # the controller protectively stops on a slider of 0; clamp as its ROS driver does
        self.speed_slider = min(hi, max(lo, _args.real(speed_slider, "speed_slider")))
        self.watchdog = _args.real(watchdog, "watchdog", positive=True)
        self.retract = (
            _args.real(retract[0], "retract distance", positive=True),
            _args.real(retract[1], "retract speed", positive=True),
        )
        self.in_force_mode = False
        self.near_wall = False  # from the search for contact until the blade is back out
        self.halted = True  # at rest (or stopped): stop() has nothing to halt
        self.lock = threading.RLock()
        self.normal = self.surface[:3, 2]
        self._stop_feeding = threading.Event()
        self._feeder: Optional[threading.Thread] = None

    @classmethod
    def of(cls, controller: Any, cell: Any) -> "UrArm":
        """The arm of ``cell`` (a :class:`plastr.robot.cell.Cell`) on ``controller``."""
        return cls(
            controller,
            cell.surface,
            cell.stroke,
            cell.tool,
            (cell.payload_mass, cell.payload_cog),
            cell.speed_slider,
            cell.watchdog,
            (cell.approach, cell.approach_speed),
        )

    # -- session -------------------------------------------------------------------
    def set_tool(self) -> None:
        """The trowel's TCP and payload on the controller (so every pose read or sent is
        the trowel's, not the pendant's TCP)."""
        self._call("setTcp", pose_vector(self.tool))
        self._call("setPayload", self.payload[0], self.payload[1])

    def start(self) -> None:
        """TCP, payload, speed slider and the RTDE watchdog, then the thread that feeds
        it; refuses a protectively stopped or disconnected arm."""
        self._healthy("starting")
        self.set_tool()
        self._call("setSpeedSlider", self.speed_slider)
        self._call("setWatchdog", self.watchdog)
        self._stop_feeding.clear()
        self.kick()
        self._feeder = threading.Thread(target=self._feed, daemon=True)
        self._feeder.start()

    def _feed(self) -> None:
        while not self._stop_feeding.wait(0.5 / self.watchdog):
            try:
                self.kick()
            except DeviceError:  # the next command meets the failure and reports it
                return

    def kick(self) -> None:
        """Feeds the controller's watchdog."""
        self._call("kickWatchdog")

    def within_limits(self, motion: Motion) -> List[str]:
        """What the controller's own safety limits (its safety planes, TCP orientation
        limits and reach: ``isPoseWithinSafetyLimits``) refuse of ``motion``'s waypoints;
        empty when it takes them all."""
        out = []
        for name, pose in motion.waypoints.items():
            if not self._call("isPoseWithinSafetyLimits", pose_vector(pose)):
                out.append(
                    f"the controller's safety limits refuse the {name} pose {np.round(pose[:3, 3], 3).tolist()} m"
                )
        return out

    def close(self) -> None:
        """Ends the session: the watchdog's feeder, the script, the connection. Never
        raises (it runs after a fault too, which must not be masked)."""
        self._stop_feeding.set()
        if self._feeder is not None:
            self._feeder.join(timeout=5.0)
        for name in ("stopScript", "disconnect"):
            try:
                if hasattr(self.c, name):
                    self._call(name)
            except (DeviceError, RuntimeError):
                pass

    def move_to(self, q: Sequence[float]) -> None:
        """A joint move to ``q`` (waited for, the watchdog fed)."""
        self._healthy("moving")
        self.halted = False
        self._move("moveJ", [float(v) for v in q], self.settings.joint_speed, self.settings.joint_acceleration)
        self.halted = True

    def tcp_pose(self) -> Array:
        """The TCP's pose in the robot base, 4×4 (as the controller reports it)."""
        return pose_matrix(self._call("getActualTCPPose"))

    def joints(self) -> Array:
        """The arm's joint positions, rad."""
        return np.asarray(self._call("getActualQ"), dtype=float)

    def teach(self, on: bool) -> None:
        """Freedrive (teach mode) on or off: the arm moves by hand, for touching points."""
        self._call("teachMode" if on else "endTeachMode")

    # -- the stroke ------------------------------------------------------------------
    def execute(self, motion: Motion, plaster_top: float) -> Stroke:
        """Runs ``motion`` as a force-controlled stroke (the module's steps).
        ``plaster_top``: the highest plaster measured under the edge at the start, m
        above the surface frame's origin plane (where the search for contact begins).
        Returns the :class:`Stroke`; on a failure the arm is stopped (and backed off the
        wall) and :class:`DeviceError` raised with ``.stroke``."""
        if not isinstance(motion, Motion):
            raise InvalidTypeError(f"motion must be a plastr.robot.Motion, got {type(motion).__name__}")
        motion.check()
        plaster_top = _args.real(plaster_top, "plaster_top")
        stroke = Stroke(status="fault")
        try:
            self._stroke(motion, plaster_top, stroke)
        except BaseException as e:  # noqa: B036 - Ctrl-C too: the arm must stop first
            self.stop()
            if isinstance(e, (DeviceError, KeyboardInterrupt)):
                setattr(e, "stroke", stroke)  # noqa: B010 - the loop reads how far it got
                raise
            raise _fault(f"the controller failed during the stroke: {e}", stroke) from e
        return stroke

    def _stroke(self, motion: Motion, plaster_top: float, stroke: Stroke) -> None:
        s = self.settings
        n = self.normal
        w = motion.waypoints
        contact, goal = w["contact"], w["goal"]
        plane_point = contact[:3, 3]  # the edge on the planned plane at the start
        self._healthy("the stroke")
        self.halted = False
        expect = getattr(self.c, "expect", None)
        if expect is not None:  # the simulated robot without a world: no plaster to meet
            expect(self._height(plane_point), plaster_top)
        self._move("moveJ", motion.q[0].tolist(), s.joint_speed, s.joint_acceleration)
        if "standoff_in" in w:  # in along the normal from where the joint move ended
            self._move("moveL", pose_vector(w["approach"]), motion.speeds["standoff_in"], s.acceleration)
        self._call("zeroFtSensor")
        lift = max(0.0, plaster_top - self._height(plane_point)) + s.search
        search = contact.copy()
        search[:3, 3] = plane_point + n * min(lift, float(n @ (w["approach"][:3, 3] - plane_point)))
        self.near_wall = True
        self._move("moveL", pose_vector(search), motion.speeds["approach"], s.acceleration)
        into = [*(-n * s.contact_speed), 0.0, 0.0, 0.0]
        # blocks until contact: starting it `search` above the plaster measured under the
        # edge bounds it to a fraction of a second (and the watchdog, to 1/watchdog s)
        if not self._call("moveUntilContact", into, [*(-n), 0.0, 0.0, 0.0], s.acceleration):
            raise _fault("no contact with the wall along the normal", stroke)
        frame = self.surface.copy()
        frame[:3, 3] = self._call("getActualTCPPose")[:3]
        wrench = [0.0, 0.0, -s.contact_force, 0.0, 0.0, 0.0]
        limits = [s.deviation_limit, s.deviation_limit, s.compliance_speed, s.angle_limit, s.angle_limit, s.angle_limit]
        self._call("forceModeSetDamping", s.damping)
        self._call("forceMode", pose_vector(frame), [0, 0, 1, 0, 0, 0], wrench, 2, limits)
        self.in_force_mode = True
        self._call("moveL", pose_vector(goal), motion.speeds["stroke"], s.acceleration, True)
        self._watch(stroke, plane_point, contact[:3, 3], goal[:3, 3])
        self._call("forceModeStop")
        self.in_force_mode = False
        self._move("moveL", pose_vector(w["retract"]), motion.speeds["retract"], s.acceleration)
        self.near_wall = False
        if "standoff_out" in w:
            self._move("moveL", pose_vector(w["standoff_out"]), motion.speeds["standoff_out"], s.acceleration)
        self.halted = True
        stroke.status = "done"

    def _move(self, name: str, *args: Any) -> None:
        """``name`` (moveJ to joints, moveL to a pose) asynchronously, then every control
        period until it ends: the watchdog kicked, a protective stop caught (a blocking
        move would starve the watchdog and hide the stop until it returned). It must
        start within :data:`START_TIMEOUT` and end at its target (:data:`REACHED`)."""
        target = np.asarray(args[0], dtype=float)
        self._call(name, *args, True)

        def there() -> float:
            if name == "moveJ":
                return float(np.abs(self.joints() - target).max())
            return float(np.linalg.norm(self.tcp_pose()[:3, 3] - target[:3]))

        started, t0 = False, self._now()
        while True:
            tick = self._call("initPeriod")
            self.kick()
            if self._call("isProtectiveStopped"):
                raise DeviceError(f"the arm is protectively stopped during {name}")
            if self._running():
                started = True
            elif started or there() < REACHED:
                break
            elif self._now() - t0 > START_TIMEOUT:
                raise DeviceError(f"the controller did not start {name} within {START_TIMEOUT:g} s")
            self._call("waitPeriod", tick)
        off = there()
        if off >= REACHED:
            raise DeviceError(f"{name} ended {off * 1e3:.1f} {'mrad' if name == 'moveJ' else 'mm'} short of its target")

    def _now(self) -> float:
        clock = getattr(self.c, "clock", None)  # the simulated robot's own time
        return float(clock) if clock is not None else time.monotonic()

    def _watch(self, stroke: Stroke, plane_point: Array, a: Array, b: Array) -> None:
        """The stroke's watch loop: every control period until the asynchronous move
        ends, read the TCP and the force and check them (after ``grace`` s, while the
        blade beds into the plaster): the edge within ``deviation_limit`` of the planned
        plane, the normal force (the wall's reaction on the blade, along the normal)
        within its band; a protective stop ends it too, and it must end at the goal."""
        s = self.settings
        n = self.normal
        t0 = self._now()
        length = float(np.linalg.norm(b - a))
        started = False
        while True:
            tick = self._call("initPeriod")
            self.kick()
            if self._call("isProtectiveStopped"):
                raise _fault("the arm is protectively stopped", stroke)
            p = np.asarray(self._call("getActualTCPPose")[:3], dtype=float)
            force = np.asarray(self._call("getActualTCPForce")[:3], dtype=float)
            t = self._now() - t0
            dev = float(n @ (p - plane_point))
            f_n = float(n @ force)
            stroke.times.append(t)
            stroke.deviation.append(dev)
            stroke.force.append(f_n)
            stroke.fraction = float(np.clip((p - a) @ (b - a) / length**2, 0.0, 1.0)) if length > 0 else 1.0
            if t >= s.grace:
                if abs(dev) >= s.deviation_limit:
                    self._stopped(
                        stroke,
                        f"the blade left the planned plane by {dev * 1e3:.2f} mm at {stroke.fraction:.0%} of the "
                        f"stroke (limit {s.deviation_limit * 1e3:g} mm, at {f_n:.1f} N)",
                    )
                if abs(f_n - s.contact_force) > s.force_band * s.contact_force:
                    self._stopped(
                        stroke,
                        f"the normal force {f_n:.1f} N left its band {s.contact_force * (1 - s.force_band):.1f}–"
                        f"{s.contact_force * (1 + s.force_band):.1f} N at {stroke.fraction:.0%} of the stroke",
                    )
            if self._running():
                started = True
            elif started or stroke.fraction >= 1.0 - REACHED / max(length, REACHED):
                break
            elif t > START_TIMEOUT:
                raise _fault(f"the controller did not start the stroke within {START_TIMEOUT:g} s", stroke)
            self._call("waitPeriod", tick)
        if length * (1.0 - stroke.fraction) >= REACHED:
            raise _fault(f"the stroke ended at {stroke.fraction:.0%} of its length", stroke)

    def _running(self) -> bool:
        return bool(self._call("getAsyncOperationProgressEx").isAsyncOperationRunning())

    def _stopped(self, stroke: Stroke, reason: str) -> NoReturn:
        stroke.status, stroke.reason = "stopped", reason
        raise _fault(f"stroke stopped: {reason}", stroke, status="stopped")

    def _height(self, p: Array) -> float:
        """Height of the base-frame point ``p`` above the surface frame's origin plane."""
        return float(self.normal @ (p - self.surface[:3, 3]))

    def stop(self) -> None:
        """Stops the arm (``forceModeStop`` in force mode, ``stopL``) and, if the blade is
        near the wall, backs it off along the normal by the cell's approach distance
        (where the controller still takes commands and its safety limits take the pose);
        never raises (it runs while handling a fault). Once stopped it stays so: a second
        call sends nothing."""
        if self.halted:
            return
        self.halted = True
        for name, args in (("forceModeStop", ()), ("stopL", (self.settings.acceleration * 4,))):
            if name == "forceModeStop" and not self.in_force_mode:
                continue
            try:
                self._call(name, *args)
            except BaseException:  # noqa: B036 - stopping must go on whatever failed
                pass
        self.in_force_mode = False
        if not self.near_wall:
            return
        try:
            if self._call("isProtectiveStopped") or not self._call("isConnected"):
                return
            p = self.tcp_pose()
            p[:3, 3] += self.normal * self.retract[0]
            if self._call("isPoseWithinSafetyLimits", pose_vector(p)):
                self._move("moveL", pose_vector(p), self.retract[1], self.settings.acceleration)
                self.near_wall = False
        except BaseException:  # noqa: B036
            pass

    # -- helpers -------------------------------------------------------------------
    def _call(self, name: str, *args: Any) -> Any:
        """One controller call, under the lock; ur_rtde's RuntimeError (a lost
        connection, a script that stopped) becomes DeviceError, a refused command too."""
        with self.lock:
            try:
                out = getattr(self.c, name)(*args)
            except RuntimeError as e:
                raise DeviceError(f"the robot failed in {name}: {e}") from e
        if out is False and name in COMMANDS and name != "moveUntilContact":
            raise DeviceError(f"the robot refused {name}: check the controller's log and the teach pendant")
        return out

    def _healthy(self, what: str) -> None:
        if not self._call("isConnected"):
            raise DeviceError(f"the robot is not connected ({what}): check the network and that it is on")
        if self._call("isProtectiveStopped"):
            raise DeviceError(
                f"the robot is protectively stopped ({what}): find the cause, unlock it on the teach pendant "
                "(not within 5 s of the stop), then resume"
            )


def _fault(message: str, stroke: Stroke, status: str = "fault") -> DeviceError:
    if stroke.status != "stopped":
        stroke.status = status
    if not stroke.reason:
        stroke.reason = message
    e = DeviceError(message)
    e.stroke = stroke  # type: ignore[attr-defined]
    return e


def edge_top(emap: Any, point: npt.ArrayLike, along: npt.ArrayLike, width: float) -> float:
    """The highest plaster (m) of the map ``emap`` under a blade edge ``width`` m long,
    centred on the map point ``point`` and running along ``along`` (x, y): where the
    search for contact starts, and where the simulated robot finds it. The map's edge
    cells stand for what lies beyond it."""
    x, y = _args.reals(point, "point", 2)
    u = np.asarray(_args.reals(along, "along", 2))
    norm = float(np.hypot(*u))
    if not norm > 0:
        raise InvalidValueError(f"along must be a non-zero direction, got {tuple(u)}")
    ts = np.linspace(-0.5, 0.5, max(2, int(np.ceil(width / emap.resolution)) + 1)) * width
    pts = np.array([x, y])[None, :] + ts[:, None] * (u / norm)[None, :]
    r = np.clip(np.floor((pts[:, 1] - emap.origin[1]) / emap.resolution).astype(int), 0, emap.shape[0] - 1)
    c = np.clip(np.floor((pts[:, 0] - emap.origin[0]) / emap.resolution).astype(int), 0, emap.shape[1] - 1)
    return float(emap.data[r, c].max())


class UrRtde:
    """A real UR arm at ``host`` through ``ur_rtde`` (``pip install 'plastr[ur]'``):
    its control, receive and IO interfaces behind one object with the calls
    :class:`UrArm` makes. The control interface needs the arm in remote control mode
    (ur_rtde checks it when connecting)."""

    def __init__(self, host: str) -> None:
        try:
            import rtde_control  # type: ignore[import-not-found, unused-ignore]
            import rtde_io  # type: ignore[import-not-found, unused-ignore]
            import rtde_receive  # type: ignore[import-not-found, unused-ignore]
        except ImportError:
            raise MissingExtraError("a UR arm needs ur_rtde: pip install 'plastr[ur]'") from None
        try:
            self.control = rtde_control.RTDEControlInterface(host)
            self.receive = rtde_receive.RTDEReceiveInterface(host)
            self.io = rtde_io.RTDEIOInterface(host)
        except RuntimeError as e:
            raise DeviceError(
                f"cannot connect to the UR arm at {host}: {e}. Check the address, that the arm is powered and in "
                "remote control mode (teach pendant, top right), and that nothing else holds its RTDE connection"
            ) from None
        self.host = host

    _RECEIVE = (
        "getActualTCPPose",
        "getActualTCPForce",
        "getActualQ",
        "isProtectiveStopped",
        "isEmergencyStopped",
        "getSafetyMode",
    )

    def __getattr__(self, name: str) -> Any:
        if name in self._RECEIVE:
            return getattr(self.receive, name)
        if name == "setSpeedSlider":
            return self.io.setSpeedSlider
        return getattr(self.control, name)

    def isConnected(self) -> bool:  # noqa: N802 - ur_rtde's name
        return bool(self.control.isConnected() and self.receive.isConnected())

    def disconnect(self) -> None:
        for i in (self.control, self.receive, self.io):
            try:
                i.disconnect()
            except RuntimeError:
                pass


@dataclass(frozen=True)
class Fault:
    """A fault the simulated controller injects: at the ``nth`` call (1-based) of
    ``call``, ``kind`` "protective_stop" (the arm stops; with ``fraction`` during an
    asynchronous stroke, once that fraction is done), "exception" (the call raises
    RuntimeError as ur_rtde does), "disconnect" (the connection is lost: this call and
    every later one raise) or "interrupt" (Ctrl-C: KeyboardInterrupt)."""

    kind: str
    call: str
    nth: int = 1
    fraction: Optional[float] = None

    KINDS = ("protective_stop", "exception", "disconnect", "interrupt")

    def __post_init__(self) -> None:
        if self.kind not in self.KINDS:
            raise InvalidValueError(f"fault kind must be one of {', '.join(self.KINDS)}, got {self.kind!r}")


class _Status:
    def __init__(self, running: bool) -> None:
        self.running = running

    def isAsyncOperationRunning(self) -> bool:  # noqa: N802 - ur_rtde's name
        return self.running


class SimController:
    """The simulated robot: the RTDE calls :class:`UrArm` makes, played on a perfect
    arm whose TCP goes where it is commanded (``clock`` is its time, s). Given the
    simulated ``world`` (:class:`plastr.World`) and the cell's ``surface`` pose, a
    stroke in force mode trowels it from where the blade touched to where it got
    (the whole sweep, or the part before a stop), with the blade's edge on the planned
    plane; contact is found on the world's plaster under the edge; the normal force
    reads the commanded wrench with ``force_noise`` N of noise (seeded). ``faults``
    are injected (:class:`Fault`). Without a world (the dry run) nothing is trowelled
    and contact is found on the planned plane."""

    def __init__(
        self,
        world: Any = None,
        surface: Optional[npt.ArrayLike] = None,
        tool: Optional[npt.ArrayLike] = None,
        robot: Any = None,
        faults: Sequence[Fault] = (),
        force_noise: float = 0.5,
        seed: int = 0,
        start: Optional[npt.ArrayLike] = None,
    ) -> None:
        self.world = world
        self.robot = robot
        self.surface = np.eye(4) if surface is None else _args.pose(surface, "surface")
        self.edge = _core.Trowel().width if world is None else world.scene.trowel.width
        self.tcp = np.eye(4) if start is None else _args.pose(start, "start")
        self.clock = 0.0
        self.faults = list(faults)
        self.counts: Dict[str, int] = {}
        self.force_noise = _args.real(force_noise, "force_noise", minimum=0.0)
        self.rng = np.random.default_rng(seed)
        self.connected, self.protective_stop = True, False
        self.force_mode: Optional[List[float]] = None
        self.moving: Optional[Tuple[Array, Array, float, float]] = None  # from, to, speed, start time
        self.trowelled: List[Tuple[Tuple[float, float], Tuple[float, float]]] = []
        self.contact_at: Optional[Array] = None
        # the plane the blade settles on, and the plaster top without a world (expect())
        self.plane = 0.0 if world is None else float(world.target_height)
        self.top = self.plane

    # faults: every call passes here first
    def _enter(self, name: str) -> None:
        if not self.connected:
            raise RuntimeError("RTDE control interface is not connected to the robot")
        self.counts[name] = self.counts.get(name, 0) + 1
        for f in list(self.faults):
            if f.call == name and f.nth == self.counts[name]:
                if f.fraction is not None:
                    self._stop_at = (f, f.fraction)
                    continue
                self._fire(f)

    def _fire(self, f: Fault) -> None:
        self.faults.remove(f)
        if f.kind == "protective_stop":
            self._halt()
            self.protective_stop = True
        elif f.kind == "exception":
            raise RuntimeError(f"injected: {f.call} failed")
        elif f.kind == "disconnect":
            self._halt()
            self.connected = False
            raise RuntimeError("RTDE receive interface lost its connection to the robot")
        else:
            raise KeyboardInterrupt

    _stop_at: Optional[Tuple[Fault, float]] = None

    # --- commands ---
    def setTcp(self, pose: Sequence[float]) -> bool:  # noqa: N802 - ur_rtde's names below
        self._enter("setTcp")
        return True

    def setPayload(self, mass: float, cog: Sequence[float]) -> bool:  # noqa: N802
        self._enter("setPayload")
        return True

    def setSpeedSlider(self, speed: float) -> bool:  # noqa: N802
        self._enter("setSpeedSlider")
        return 0 < speed <= 1

    def setWatchdog(self, min_frequency: float = 10.0) -> bool:  # noqa: N802
        self._enter("setWatchdog")
        return True

    def kickWatchdog(self) -> bool:  # noqa: N802
        self._enter("kickWatchdog")
        return True

    def zeroFtSensor(self) -> bool:  # noqa: N802
        self._enter("zeroFtSensor")
        return True

    def teachMode(self) -> bool:  # noqa: N802
        self._enter("teachMode")
        return True

    def endTeachMode(self) -> bool:  # noqa: N802
        self._enter("endTeachMode")
        return True

    def moveJ(
        self, q: Sequence[float], speed: float = 1.05, acceleration: float = 1.4, asynchronous: bool = False
    ) -> bool:  # noqa: N802
        self._enter("moveJ")
        if self.protective_stop:
            return False
        self.q = list(q)
        if self.robot is not None:  # the TCP where the posture puts it
            self.tcp = self.robot.fk(np.asarray(q, dtype=float))
        self.clock += 1.0
        return True

    def moveL(
        self, pose: Sequence[float], speed: float = 0.25, acceleration: float = 1.2, asynchronous: bool = False
    ) -> bool:  # noqa: N802
        self._enter("moveL")
        if self.protective_stop:
            return False
        target = pose_matrix(pose)
        if asynchronous:
            self.moving = (self.tcp[:3, 3].copy(), target[:3, 3].copy(), float(speed), self.clock)
            self._target = target
            return True
        self.clock += float(np.linalg.norm(target[:3, 3] - self.tcp[:3, 3])) / float(speed)
        self.tcp = target
        return True

    def moveUntilContact(self, xd: Sequence[float], direction: Sequence[float], acceleration: float = 1.2) -> bool:  # noqa: N802
        self._enter("moveUntilContact")
        if self.protective_stop:
            return False
        d = np.asarray(xd[:3], dtype=float)
        d /= np.linalg.norm(d)
        n = self.surface[:3, 2]
        here = self.tcp[:3, 3]
        height = float(n @ (here - self.surface[:3, 3]))
        top = self._plaster_top(here)
        # contact where the edge meets the plaster (or the plane itself, without a world)
        travel = max(0.0, (height - top) / float(-(n @ d)))
        self.clock += travel / float(np.linalg.norm(xd[:3]))
        self.tcp = self.tcp.copy()
        self.tcp[:3, 3] = here + d * travel
        return True

    def forceModeSetDamping(self, damping: float) -> bool:  # noqa: N802
        self._enter("forceModeSetDamping")
        return True

    def forceMode(  # noqa: N802
        self,
        task_frame: Sequence[float],
        selection: Sequence[int],
        wrench: Sequence[float],
        kind: int,
        limits: Sequence[float],
    ) -> bool:
        self._enter("forceMode")
        self.force_mode = list(wrench)
        # the blade settles onto the planned plane: the plaster yields under the force
        self.contact_at = self.tcp[:3, 3].copy()
        self.tcp = self.tcp.copy()
        n = self.surface[:3, 2]
        self.tcp[:3, 3] -= n * (n @ (self.tcp[:3, 3] - self.surface[:3, 3]) - self.plane)
        return True

    def forceModeStop(self) -> bool:  # noqa: N802
        self._enter("forceModeStop")
        self._halt()
        self.force_mode = None
        return True

    def stopL(self, a: float = 10.0, asynchronous: bool = False) -> None:  # noqa: N802
        self._enter("stopL")
        self._halt()

    def stopScript(self) -> None:  # noqa: N802
        self._enter("stopScript")

    def disconnect(self) -> None:
        self.connected = False

    # --- the clock and queries ---
    def initPeriod(self) -> float:  # noqa: N802
        return self.clock

    def waitPeriod(self, t: float) -> None:  # noqa: N802
        self.clock = t + 0.008
        self._advance()

    def _advance(self) -> None:
        if self.moving is None:
            return
        a, b, v, t0 = self.moving
        length = float(np.linalg.norm(b - a))
        done = 1.0 if length == 0 else min(1.0, v * (self.clock - t0) / length)
        if self._stop_at is not None and done >= self._stop_at[1]:
            f, frac = self._stop_at
            self._stop_at = None
            self.tcp = self.tcp.copy()
            self.tcp[:3, 3] = a + (b - a) * frac
            self._fire(f)
            return
        self.tcp = self._target.copy() if done >= 1.0 else self.tcp.copy()
        self.tcp[:3, 3] = a + (b - a) * done
        if done >= 1.0:
            self._halt()

    def _halt(self) -> None:
        """Ends an asynchronous move where the TCP is; a stroke in force mode trowels the
        world from where it began to here."""
        if self.moving is None:
            return
        a, _, _, _ = self.moving
        self.moving = None
        if self.force_mode is not None and self.world is not None:
            inv = np.linalg.inv(self.surface)
            p, q = (inv @ [*a, 1.0])[:2], (inv @ [*self.tcp[:3, 3], 1.0])[:2]
            start, goal = (float(p[0]), float(p[1])), (float(q[0]), float(q[1]))
            self.world.sweep(start, goal)
            self.trowelled.append((start, goal))

    def _plaster_top(self, here: Array) -> float:
        """The highest plaster under the blade's edge at the TCP (the plane without a
        world)."""
        if self.world is None:
            return self.top
        inv = np.linalg.inv(self.surface)
        local = inv @ [*here, 1.0]
        along = (inv[:3, :3] @ self.tcp[:3, 0])[:2]
        return max(self.plane, edge_top(self.world.elevation_map(), local[:2], along, self.edge))

    def expect(self, plane: float, top: float) -> None:
        """Without a world: the planned plane and the plaster top the stroke expects, so
        the dry run meets the plaster where the plan says (a world has its own)."""
        if self.world is None:
            self.plane, self.top = float(plane), float(top)

    def getActualTCPPose(self) -> List[float]:  # noqa: N802
        self._enter("getActualTCPPose")
        return pose_vector(self.tcp)

    def getActualTCPForce(self) -> List[float]:  # noqa: N802
        self._enter("getActualTCPForce")
        n = self.surface[:3, 2]
        f = 0.0 if self.force_mode is None else -self.force_mode[2] + self.force_noise * float(self.rng.normal())
        return [*(n * f), 0.0, 0.0, 0.0]  # the wall's reaction on the blade, out along the normal

    def getActualQ(self) -> List[float]:  # noqa: N802
        return list(getattr(self, "q", [0.0] * 6))

    def isProtectiveStopped(self) -> bool:  # noqa: N802
        self._enter("isProtectiveStopped")
        return self.protective_stop

    def isConnected(self) -> bool:  # noqa: N802
        return self.connected

    def getAsyncOperationProgressEx(self) -> _Status:  # noqa: N802
        self._enter("getAsyncOperationProgressEx")
        return _Status(self.moving is not None)

    def isPoseWithinSafetyLimits(self, pose: Sequence[float]) -> bool:  # noqa: N802
        self._enter("isPoseWithinSafetyLimits")
        return True


class Recorder:
    """Wraps a controller and keeps every command it passes on (:data:`COMMANDS`), with
    its arguments, in ``calls`` (``echo``, if given, is told of each as text); the
    queries go to the wrapped controller unrecorded. The watchdog's kicks are counted
    (``kicks``), not kept: a thread sends them while plastr plans, so their number
    depends on the clock."""

    def __init__(self, inner: Any, echo: Optional[Callable[[str], None]] = None) -> None:
        self.inner, self.echo = inner, echo
        self.calls: List[Tuple[str, Tuple[Any, ...]]] = []
        self.kicks = 0

    def kickWatchdog(self) -> Any:  # noqa: N802 - ur_rtde's name
        self.kicks += 1
        return self.inner.kickWatchdog()

    def __getattr__(self, name: str) -> Any:
        target = getattr(self.inner, name)
        if name not in COMMANDS:
            return target

        def call(*args: Any) -> Any:
            self.calls.append((name, args))
            if self.echo is not None:
                self.echo(f"{name}({', '.join(_show(a) for a in args)})")
            return target(*args)

        return call


def _show(v: Any) -> str:
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_show(x) for x in v) + "]"
    if isinstance(v, float):
        return f"{v:.6f}"
    return repr(v)


#: Robot specs :func:`open_robot` reads.
ROBOT_SPECS = ("ur://HOST", "sim")


def open_robot(
    spec: str,
    *,
    world: Any = None,
    surface: Optional[npt.ArrayLike] = None,
    robot: Any = None,
    dry_run: bool = False,
    faults: Sequence[Fault] = (),
) -> Tuple[Any, Recorder]:
    """The controller of a robot spec: ``ur://HOST`` (a real UR arm through ur_rtde) or
    ``sim`` (the simulated robot, trowelling ``world``), wrapped in a
    :class:`Recorder`. With ``dry_run`` nothing is sent to any arm: the simulated robot
    without a world stands in, and the recorder keeps what would have been sent."""
    host = robot_host(spec)
    if host is not None:
        if dry_run:
            return _dry(surface, robot, faults)
        rec = Recorder(UrRtde(host))
        return rec, rec
    if dry_run:
        return _dry(surface, robot, faults)
    if world is None:
        raise InvalidValueError("robot 'sim' trowels the simulated world: give the world (camera 'world')")
    rec = Recorder(SimController(world, surface, robot=robot, faults=faults))
    return rec, rec


def robot_host(spec: str) -> Optional[str]:
    """The host of a robot spec ``ur://HOST``, None for ``sim``; any other spec is refused."""
    if not isinstance(spec, str):
        raise InvalidTypeError(f"the robot must be given as text, got {type(spec).__name__}")
    if spec.startswith("ur://"):
        host = spec[len("ur://") :].strip("/")
        if not host:
            raise InvalidValueError(f"robot {spec!r} names no host: ur://192.168.1.10, for instance")
        return host
    if spec != "sim":
        raise InvalidValueError(f"unknown robot {spec!r}; known: {', '.join(ROBOT_SPECS)}")
    return None


def _dry(surface: Optional[npt.ArrayLike], robot: Any, faults: Sequence[Fault]) -> Tuple[Any, Recorder]:
    rec = Recorder(SimController(None, surface, robot=robot, faults=faults), echo=lambda c: print(f"[dry run] {c}"))
    return rec, rec
