"""Trowelling a wall with a robot: the sense–plan–execute loop of ``plastr trowel``.

Every action: **sense** (the arm at the cell's posture out of the camera's view, the
camera's frames recorded), **ingest** (:func:`plastr.sensing.depth_to_elevation` onto
the cell's grid), **check** the measurement against the prediction (a hand in the
picture, a fallen blob: more than ``surprise_share`` of the swept cells further than
``surprise_sigmas`` × the one-step error the loop expects, √(model_sigma² +
camera_sigma²), stops the run), **fuse** and refit (:class:`plastr.real.closed_loop.Belief`, the
closed loop's own code), **plan** (the planner on the belief, the stop rule),
**check** the sweep's motion (reach, joint limits and speeds, the safety envelope;
a sweep that fails is shortened or re-planned), **execute** it as a force-controlled
stroke (:class:`plastr.robot.arms.UrArm`), and **record** the pair.

The run folder (``out``), written as the run goes, each file whole or not at all:

- ``run.json``: what was asked (the cell, robot, camera, planner, seed, actions, loop,
  model, frames, the fault thresholds); a resume reads it.
- ``state.json``: the actions so far (each sweep, its status: "done", "interrupted"
  with how far it got and why, or "unmeasured": executed, but the measurement after it
  failed or was rejected; its predicted and measured gain, time), the
  metrics after each action (``measured_metrics``, the camera's as the loop reads it,
  corrected by its estimate of the camera's error; with ``Loop.camera`` also
  ``raw_metrics``, the camera's raw maps'; with a simulated world also ``true_metrics``:
  :func:`plastr.robot.bag.run_metrics` reads them), the model in use, the loop's
  estimate of the camera's error after each measurement (``camera_errors``, a resume
  starts from the last), the target height the first map fixed, the run's status
  ("running", "stopped", "faulted", "finished") and the last fault. Rewritten after
  every action.
- ``maps/map-NNNNN.npz``: the map measured after action N, as the camera gave it
  (``map-00000`` the first, which fixes the target; after an interrupted or unmeasured
  action, the one a resume took), as a scenario file with the cell's work area
  (``plastr.Scene.load``).

The camera's error (``Loop.camera``) is estimated as in the simulated loop
(:class:`plastr.real.closed_loop.Belief`), starting from the cell's bare-wall
registration (:func:`camera_prior`: the camera's plane was fitted to the bare wall the
arm touched, so its error starts at none, as uncertain as the touched points' plane),
with the cell's margin outside the work area as bare wall.
- ``pairs/``: a recording (``scene.npz`` and ``pair-NNNNN.npz`` for each measured
  action N, the raw maps measured before and after it and the buffer the model
  predicted), what ``plastr calibrate out/pairs`` reads; ``window/``: the pairs the
  online refit used (the map planned on before the sweep), which a resume refits from.
- ``frames/``: every capture (:func:`plastr.robot.cameras.record_frames`), so ``--camera
  folder:out/frames`` replays the run's measurements.
- ``motions/motion-NNNNN.json`` (:meth:`plastr.robot.Motion.to_json`) and
  ``strokes/stroke-NNNNN.json`` (the controller's commands, the deviations and forces
  read back every period, :class:`plastr.robot.arms.Stroke`).
- ``episodes.jsonl``, ``results.csv``, ``table.md``, ``convergence.png``,
  ``progress-<planner>.png``: the report ``plastr experiment`` writes, of this one
  episode (the metrics measured by the camera; with the simulated world also the true
  ones), and ``progress.png``, the wall now, rewritten after every action so a person
  beside the robot can watch it.
- ``bag/``: the run as a ROS 2 bag (:mod:`plastr.robot.bag`), written at its end where
  ``rosbags`` is installed, unless the run was started with ``bag=False``
  (``--no-bag``): ``plastr export out/ --bag`` writes the same bag from the folder later.

A fault (Ctrl-C, a protective stop, a lost connection, a camera without a frame, a
surprising measurement) stops the arm, saves the state with the fault and raises
:class:`plastr.errors.DeviceError` (``KeyboardInterrupt`` for Ctrl-C) saying what
happened and how to go on: ``plastr trowel --resume out/``. A sweep cut off
mid-stroke is recorded as interrupted, with how far the blade got, and never
repeated: the resumed run measures the wall again and plans from what the camera sees.
"""

from __future__ import annotations

import io
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

from .._core import CameraPlane, ElevationMap, Metrics, Model, Simulator, Sweep, __version__
from .._files import atomic_write
from ..episode import Episode
from ..errors import DeviceError, InvalidTypeError, InvalidValueError, MissingExtraError, MotionError, PlastrError
from ..experiments import report
from ..experiments.records import Record, Settings, StateMetrics, named_all, series_key, series_of
from ..planners import planner as make_planner
from ..real import material
from ..real.closed_loop import Belief, Loop, finishing, margin
from ..real.recordings import SCENE_FILE, Pair, load_pairs, save_pairs
from ..real.world import World
from ..scene import Scene
from ..sensing.depth import depth_to_elevation, median_depth
from . import safety
from .arms import Stroke, UrArm, edge_top
from .cell import Cell
from .kinematics import Executable, Motion, Robot

__all__ = ["RUN_FILE", "STATE_FILE", "Trowelling", "trowel", "resume", "camera_prior"]

RUN_FILE = "run.json"
STATE_FILE = "state.json"
RUN_FORMAT = "plastr-trowel"
#: A measurement further than this many one-step errors from the prediction ...
SURPRISE_SIGMAS = 6.0
#: ... in more than this share of the swept cells stops the run.
SURPRISE_SHARE = 0.2
#: At most this many pauses for the operator's plaster in one run: one that did not
#: bring the area to its target will not on a fourth try.
MAX_TOP_UPS = 3
#: The region an operator is asked to top up in one run: its whole work area (the
#: blade reaches every cell of it; the picture shows where its low cells are).
WORK_AREA = "work area"


@dataclass
class _Action:
    sweep: Sweep
    status: str
    fraction: float
    reason: str
    predicted_gain: float
    measured_gain: float
    seconds: float
    #: planning and checking it (the planner, the motion, the safety envelope), s
    plan: float = 0.0
    #: bringing the belief up to date after it (fusion and the refit), s
    update: float = 0.0
    #: the trowel's load after it, m³: the model's prediction and what the loop planned
    #: on with (read off the measured maps with ``Loop.buffer``)
    load_predicted: float = 0.0
    load_believed: float = 0.0

    def to_json(self) -> Dict[str, Any]:
        return {
            "sweep": list(self.sweep.as_tuple()),
            "status": self.status,
            "fraction": self.fraction,
            "reason": self.reason,
            "predicted_gain": self.predicted_gain,
            "measured_gain": self.measured_gain,
            "seconds": self.seconds,
            "plan": self.plan,
            "update": self.update,
            "load_predicted": self.load_predicted,
            "load_believed": self.load_believed,
        }

    @classmethod
    def from_json(cls, d: Dict[str, Any]) -> "_Action":
        s = d["sweep"]
        return cls(
            Sweep((s[0], s[1]), (s[2], s[3])),
            d["status"],
            d["fraction"],
            d["reason"],
            d["predicted_gain"],
            d["measured_gain"],
            d["seconds"],
            d.get("plan", 0.0),
            d.get("update", 0.0),
            d.get("load_predicted", 0.0),
            d.get("load_believed", 0.0),
        )


def _scene_bytes(scene: Scene) -> bytes:
    buf = io.BytesIO()
    scene.save(buf)
    return buf.getvalue()


class Trowelling:
    """One ``plastr trowel`` run (see the module): ``arm`` (:class:`plastr.robot.arms.UrArm`),
    ``camera`` (:mod:`plastr.robot.cameras`), the ``cell``, the planner ``planner_name`` with
    ``seed``, ``actions`` sweeps at most, the closed ``loop`` (default :class:`Loop`
    ``()``), the starting ``model`` (None: Algorithm 1), ``frames`` per measurement,
    into the folder ``out``. ``world``: the simulated world, when the robot and camera
    are simulated (the records then hold its true metrics as well). ``say`` is told of
    the progress."""

    def __init__(
        self,
        cell: Cell,
        arm: UrArm,
        camera: Any,
        out: Path,
        run: Dict[str, Any],
        world: Any = None,
        robot: Optional[Robot] = None,
        say: Callable[[str], None] = print,
        operator: Optional[material.Operator] = None,
        view: Any = None,
    ) -> None:
        self.cell, self.arm, self.camera, self.out, self.run = cell, arm, camera, Path(out), run
        self.world, self.say = world, say
        if operator is None and (run.get("top_ups") or run.get("recover")):  # the simulated world's, or a person's
            operator = (
                material.SimulatedOperator(world.top_up, world.empty_blade)
                if world is not None
                else material.ManualOperator(tell=say, picture=str(self.out / "top-up.png"))
            )
        self.operator = operator
        self.top_ups: List[Dict[str, Any]] = []
        self.emptied: List[Dict[str, Any]] = []  # each time the blade went into the bucket
        # the live 3-D view (plastr.robot.view.View), on the run's clock as the bag's
        self.view, self.clock = view, 0.0
        self.robot = robot or Robot.ur10(tool=cell.tool)
        self.collision = safety.CollisionModel.ur10(cell.tool, cell.trowel)
        self.loop = Loop.of(run["loop"])
        self.planner = finishing(make_planner(run["planner"], seed=run["seed"], threads=run.get("threads")), self.loop)
        self.actions: List[_Action] = []
        self.metrics: List[Metrics] = []
        self.measured_metrics: List[Metrics] = []
        self.raw_metrics: List[Metrics] = []
        #: the loop's estimate of the camera's error after each measurement (dicts)
        self.camera_errors: List[Optional[Dict[str, Any]]] = []
        self.target_height: Optional[float] = None
        self.plan_seconds = 0.0
        self.captures = 0
        self.belief: Optional[Belief] = None
        self.status = "running"
        self.fault = ""

    # -- sensing ---------------------------------------------------------------------
    def sense(self) -> ElevationMap:
        """The arm out of the camera's view, ``frames`` depth images, recorded and
        ingested onto the cell's grid."""
        from .cameras import record_frames

        self.arm.move_to(self.cell.sense_q)
        frames = self.camera.capture(self.run["frames"])
        record_frames(self.out / "frames", self.captures, frames, self.camera.model)
        self.captures += 1
        g = self.cell.grid
        emap, _ = depth_to_elevation(
            median_depth(frames), self.camera.model, self.cell.camera_pose, g.resolution, g.origin, g.shape
        )
        return emap

    def truth(self, belief: Belief) -> Metrics:
        return self.world.metrics() if self.world is not None else belief.gauge()

    # -- the run ---------------------------------------------------------------------
    def start(self) -> Episode:
        self.out.mkdir(parents=True, exist_ok=True)
        for d in ("maps", "pairs", "window", "frames", "motions", "strokes"):
            (self.out / d).mkdir(exist_ok=True)
        atomic_write(self.out / RUN_FILE, (json.dumps(self.run, indent=1) + "\n").encode())
        return self._go(self._first)

    def _first(self) -> None:
        """The first measurement: it fixes the target (the scene every sweep is planned
        on), kept as map-00000 and as the recording's scene."""
        self.arm.start()
        first = self.sense()
        scene = self.cell.scene(first)
        atomic_write(self.out / "pairs" / SCENE_FILE, _scene_bytes(scene))
        atomic_write(self._map(0), _scene_bytes(scene))
        model = Model(**self.run["model"]) if self.run.get("model") else None
        self.belief = Belief(
            first,
            scene,
            self.loop,
            model,
            bare=self._bare(),
            prior=camera_prior(self.cell),
            camera_height=float(self.cell.camera_pose[2, 3]),
        )
        self.target_height = self.belief.sim.target_height
        self.metrics = [self.truth(self.belief)]
        self.measured_metrics, self.raw_metrics, self.camera_errors = [], [], []
        self._gauged()
        self._save()
        if self.view is not None:
            self.view.wall(0, first, scene.target_height, self.clock)
            self.view.metrics(0, self._named(), self.clock)
        self._actions()

    def resume(self) -> Episode:
        """Goes on from the saved state: the wall measured again, planning from it (a
        run that failed before its first measurement starts over)."""
        if not self._map(0).exists():
            return self._go(self._first)
        state = json.loads((self.out / STATE_FILE).read_text())
        self.actions = [_Action.from_json(a) for a in state["actions"]]
        self.measured_metrics = [_metrics(m) for m in state["measured_metrics"]]
        # a run before the loop corrected the camera's error read its raw maps
        self.raw_metrics = [_metrics(m) for m in series_of(state, "raw") or state["measured_metrics"]]
        self.camera_errors = list(state.get("camera_errors") or [None] * len(self.measured_metrics))
        self.target_height = state.get("target_height")
        # without a simulated world the run knows no truth: its metrics are the measured
        self.metrics = [_metrics(m) for m in series_of(state, "true") or state["measured_metrics"]]
        self.plan_seconds = state["plan_seconds"]
        self.captures = state["captures"]
        self.top_ups = list(state.get("top_ups", []))
        self.emptied = list(state.get("emptied", []))
        self.say(f"resuming after action {len(self.actions)} ({state['status']}: {state.get('fault') or 'no fault'})")
        self.status, self.fault = "running", ""
        model = Model(**state["model"]) if state.get("model") else None
        return self._go(lambda: self._again(model))

    def _again(self, model: Optional[Model]) -> None:
        scene = Scene.load(self._map(0))
        first = scene.elevation_map
        scene = self.cell.scene(first)
        window = sorted((self.out / "window").glob("pair-*.npz"))
        pairs = load_pairs(self.out / "window") if window else []
        self.arm.start()
        measured = self.sense()
        after = self._map(len(self.actions))
        if not after.exists():  # the last action was interrupted or not measured: this is its map
            atomic_write(after, _scene_bytes(self.cell.scene(measured)))
        last = self.camera_errors[-1] if self.camera_errors else None
        self.belief = Belief.resume(
            first,
            scene,
            self.loop,
            model,
            pairs,
            measured,
            target=self.target_height,
            bare=self._bare(),
            camera_error=CameraPlane(**last) if last else camera_prior(self.cell),
            camera_height=float(self.cell.camera_pose[2, 3]),
        )
        self._gauged()
        self._save()
        self.clock = sum(a.plan + a.seconds for a in self.actions)  # the run's clock, as the bag's
        if self.view is not None:
            self.view.wall(len(self.actions), measured, scene.target_height, self.clock)
        self._actions()

    def _map(self, k: int) -> Path:
        return self.out / "maps" / f"map-{k:05d}.npz"

    def _go(self, body: Callable[[], None]) -> Episode:
        try:
            body()
        except BaseException as e:  # noqa: B036 - Ctrl-C too: save, then say how to go on
            self.arm.stop()  # first: nothing may delay it
            self.status = "faulted"
            self.fault = "interrupted (Ctrl-C)" if isinstance(e, KeyboardInterrupt) else str(e) or type(e).__name__
            self._save()
            how = f"the state is saved; after fixing it, go on with: plastr trowel --resume {self.out}"
            if isinstance(e, KeyboardInterrupt):
                raise
            if isinstance(e, PlastrError) and not isinstance(e, (InvalidValueError, InvalidTypeError)):
                raise DeviceError(f"{e}; {how}") from e
            raise
        self._save()
        self._report()
        return self.episode()

    def _actions(self) -> None:
        assert self.belief is not None
        b = self.belief
        c = self.cell
        executable = Executable(
            self.planner,
            self.robot,
            c.surface,
            accept=self._accept,
            stroke_speed=c.stroke_speed,
            approach=c.approach,
            approach_speed=c.approach_speed,
            standoff=c.standoff,
            q_start=c.sense_q,
        )
        executable.reset()  # as every episode: the planner's warm start belongs to one run
        finished = getattr(self.planner, "finished", None)
        if not self.actions:
            self._top_up()
        while len(self.actions) < self.run["actions"]:
            if finished is not None and finished(b.sim):
                if self._top_up():
                    continue
                self.status = "finished"
                return
            t = time.perf_counter()
            try:
                sweep = executable.plan(b.sim)
            except MotionError as e:
                self.status, self.fault = "stopped", f"no executable sweep: {e}"
                return
            planned = time.perf_counter() - t
            self.plan_seconds += planned
            why = b.stop(sweep) if self.loop.stop else None
            if why:
                if self._top_up():
                    continue
                self.status, self.fault = "stopped", why  # the stop rule's words, in state.json
                return
            motion = executable.last_motion
            assert motion is not None
            self._act(sweep, motion, planned)
            self._recover()
        self.status = "finished"

    def _act(self, sweep: Sweep, motion: Motion, planned: float) -> None:
        assert self.belief is not None
        b = self.belief
        i = len(self.actions)
        t0 = time.perf_counter()
        prior = b.before(sweep)
        predicted = b.sim.copy()
        dev0 = predicted.deviation()
        predicted.sweep(sweep.start, sweep.goal)
        predicted_gain = dev0 - predicted.deviation()
        atomic_write(self.out / "motions" / f"motion-{i:05d}.json", motion.to_json().encode())
        d = np.subtract(sweep.goal, sweep.start)
        along = (-d[1], d[0]) if np.hypot(*d) > 0 else (1.0, 0.0)  # the edge: across the stroke
        top = max(b.sim.target_height, edge_top(prior.map, sweep.start, along, self.cell.trowel.width))
        calls = len(getattr(self.arm.c, "calls", []))
        before_measured = b.measured
        self.clock += planned
        if self.view is not None:  # the next sweep, and the arm along it, before it moves
            self.view.sweep(i, sweep.start, sweep.goal, b.sim.target_height, "planned")
            self.view.motion(json.loads(motion.to_json())["trajectory"], self.clock)
        try:
            stroke = self.arm.execute(motion, top)
        except BaseException as e:  # noqa: B036 - the sweep is recorded as interrupted first
            stroke = getattr(e, "stroke", None) or Stroke(status="fault", reason=str(e))
            self.actions.append(
                _Action(
                    sweep, "interrupted", stroke.fraction, stroke.reason or str(e), predicted_gain, 0.0, 0.0, planned
                )
            )
            self.metrics.append(self.metrics[-1])
            self._repeat()
            self._stroke_file(i, stroke, calls)
            raise
        # executed: kept at once, so a failure while sensing loses nothing
        action = _Action(sweep, "unmeasured", 1.0, "", predicted_gain, 0.0, time.perf_counter() - t0, planned)
        self.actions.append(action)
        self.metrics.append(self.truth(b) if self.world is not None else self.metrics[-1])
        self._repeat()
        self._save()
        self._stroke_file(i, stroke, calls)
        measured = self.sense()
        surprise = self._surprise(predicted.elevation_map(), measured, prior.footprint)
        if surprise:  # kept out of the belief and the calibration: a hand is no plaster
            action.reason = f"measurement rejected: {surprise}"
            self._save()
            raise DeviceError(f"after action {i + 1} the measurement is far from the prediction: {surprise}")
        t1 = time.perf_counter()
        fitted = b.update(sweep, prior, measured)
        action.update = time.perf_counter() - t1
        action.load_predicted, action.load_believed = b.loads[-1].predicted, b.loads[-1].believed
        g = b.sim.copy()  # the fall of Σ |G − T|·ρ² between the raw measurements
        g.observe(before_measured)
        measured_gain = g.deviation()
        g.observe(measured)
        measured_gain -= g.deviation()
        # the recording keeps the raw maps (as plastr record); the window, what the refit
        # used (the map planned on), for a resume to refit as the run would have
        save_pairs([Pair(before_measured, sweep, measured, prior.buffer)], self.out / "pairs", start=i + 1)
        if fitted is not None:
            save_pairs([fitted], self.out / "window", start=i + 1)
        atomic_write(self._map(i + 1), _scene_bytes(self.cell.scene(measured)))
        action.status, action.measured_gain, action.seconds = "done", measured_gain, time.perf_counter() - t0
        self.metrics[-1] = self.truth(b)
        self._gauged()
        self._save()
        m = self.measured_metrics[-1]
        cm3 = 1e6
        self.say(
            f"action {i + 1}/{self.run['actions']}: sweep {tuple(round(v, 3) for v in sweep.as_tuple())} m, "
            f"gain predicted {predicted_gain * cm3:.1f} cm³ measured {measured_gain * cm3:.1f} cm³, "
            f"trowel load {action.load_believed * cm3:.1f} cm³ (model {action.load_predicted * cm3:.1f}), "
            f"measured {m.completed_area:.1%} done RMSE {m.rmse * 1e3:.2f} mm, "
            f"distance {self.metrics[-1].trowel_distance:.2f} m, {time.perf_counter() - t0:.1f} s"
        )
        self._picture()
        self.clock += action.seconds
        if self.view is not None:
            self.view.sweep(i, sweep.start, sweep.goal, b.sim.target_height, "executed")
            self.view.wall(i + 1, measured, b.sim.target_height, self.clock)
            self.view.metrics(i + 1, self._named(), self.clock)

    def _named(self) -> Dict[str, float]:
        """The last state's metrics under their names (:data:`plastr.experiments.records.SOURCES`),
        as the view logs them and the bag holds them: measured, and true with a simulated world."""
        return named_all({s: ms[-1] for s, ms in self._series().items()})

    def _series(self) -> Dict[str, List[Metrics]]:
        """The run's metrics by source: the measured, and the true where there is a
        simulated world (without one, nothing knows the truth)."""
        series = {"true": self.metrics} if self.world is not None else {}
        raw = {"raw": self.raw_metrics} if self.loop.camera else {}
        return {**series, "measured": self.measured_metrics, **raw}

    def _gauged(self) -> None:
        """The last measurement's metrics (corrected and raw) and the camera's error then,
        as the state's last (the first measurement's: the first state)."""
        assert self.belief is not None
        b = self.belief
        plane = b.camera_error
        got = (b.gauge(), b.gauge_raw(), None if plane is None else dict(plane.as_dict()))
        if not self.measured_metrics:
            self.measured_metrics, self.raw_metrics, self.camera_errors = [got[0]], [got[1]], [got[2]]
        else:
            self.measured_metrics[-1], self.raw_metrics[-1], self.camera_errors[-1] = got

    def _repeat(self) -> None:
        """An action with no measurement after it: the last one's stand."""
        self.measured_metrics.append(self.measured_metrics[-1])
        self.raw_metrics.append(self.raw_metrics[-1])
        self.camera_errors.append(self.camera_errors[-1])

    def _bare(self) -> Optional[np.ndarray]:
        """The cell's bare wall: its grid's cells outside the work area (the grid covers
        the area with a bare margin, :meth:`Cell.scene`); None where the run says the
        margin is not bare (``bare_margin``: a station of a whole wall)."""
        if not self.run.get("bare_margin", True):
            return None
        g = self.cell.grid
        return margin(self.cell.scene(ElevationMap(np.zeros(g.shape), g.resolution, g.origin)))

    def _seen(self) -> Simulator:
        """The belief's simulator on the wall as last measured (its blade the belief's):
        what a top-up and the bucket are decided on."""
        assert self.belief is not None
        seen = self.belief.sim.copy()
        seen.observe(self.belief.measured)
        return seen

    def _work_area(self) -> Tuple[Simulator, material.Need]:
        """:meth:`_seen`, and its work area's plaster against the target."""
        seen = self._seen()
        (need,) = material.needs(seen, {WORK_AREA: seen.work_cells})
        return seen, need

    def _recover(self) -> None:
        """With ``recover``: where the core's rule (``Simulator.empties_blade``) says
        the blade is due for the bucket, on the work area as last measured and the load
        the loop believes the blade holds (at least :data:`plastr.real.material.MIN_RECOVERY`,
        with the area's loss allowance held over what its low cells lack without it),
        the run pauses at the sensing posture for the operator to scrape the blade into
        the bucket: recovered, not lost (as :func:`plastr.wall.by_station.trowel_wall`
        does it in simulation). The arm has no motion to a bucket: it waits, still,
        where it measures from. An operator who leaves the load on is not asked again
        in this run."""
        if not self.run.get("recover") or self.operator is None:
            return
        if any(e["recovered_cm3"] <= 0 for e in self.emptied):
            return
        assert self.belief is not None
        b = self.belief
        seen = self._seen()
        if not seen.empties_blade(seen.work_cells):  # the core's rule, the wall simulation's too
            return
        load = b.sim.ledger().buffer
        got = self.operator.empty_blade(load)
        self.emptied.append({"after": len(self.actions), "load_cm3": load * 1e6, "recovered_cm3": got * 1e6})
        self._save()
        if got <= 0:
            return
        b.sim.empty_blade()  # the belief's blade is empty too
        self.say(f"after action {len(self.actions)}: the blade was emptied into the bucket, {got * 1e6:.0f} cm³")

    def _top_up(self) -> bool:
        """With ``top_ups``: where the work area, as last measured, lacks plaster no
        sweep can bring (:attr:`plastr.real.material.Need.missing`, at least
        :data:`plastr.real.material.MIN_TOP_UP`), the run pauses for the operator (the
        table, ``top-up.png``), measures the wall again and plans on from it; at most
        :data:`MAX_TOP_UPS` times, once between two actions. Whether plaster was added."""
        if self.operator is None or len(self.top_ups) >= MAX_TOP_UPS:
            return False
        if self.top_ups and self.top_ups[-1]["after"] == len(self.actions):
            return False
        assert self.belief is not None
        seen, need = self._work_area()
        rows = [need]
        ask = material.asked(rows)
        if not ask:
            return False
        atomic_write(self.out / "top-up.png", report.needs_figure(seen, rows, f"after {len(self.actions)} actions"))
        got = self.operator.top_up(ask)
        added = sum(got.values())
        self.top_ups.append(
            {
                "after": len(self.actions),
                "needs": [n.to_json() for n in rows],
                "added_cm3": {k: v * 1e6 for k, v in got.items()},
            }
        )
        self._save()
        self.say(f"after action {len(self.actions)}: the operator added {added * 1e6:.0f} cm³ of plaster")
        if added <= 0:
            return False
        measured = self.sense()
        self.belief.restart(measured)
        atomic_write(self.out / "maps" / f"top-up-{len(self.top_ups):02d}.npz", _scene_bytes(self.cell.scene(measured)))
        self._gauged()
        if self.world is not None:
            self.metrics[-1] = self.truth(self.belief)
        self._save()
        return True

    def _surprise(self, predicted: ElevationMap, measured: ElevationMap, footprint: np.ndarray) -> str:
        lp = self.loop
        sigma = float(np.hypot(lp.model_sigma, lp.camera_sigma))
        cells = footprint.astype(bool)
        if not cells.any():
            return ""
        far = np.abs(measured.data - predicted.data)[cells] > self.run["surprise_sigmas"] * sigma
        share = float(far.mean())
        if share <= self.run["surprise_share"]:
            return ""
        return (
            f"{share:.0%} of the swept cells are more than {self.run['surprise_sigmas'] * sigma * 1e3:.1f} mm off "
            f"(at most {self.run['surprise_share']:.0%} may be): something in the picture (a hand, a tool) or plaster "
            "that fell; look at progress.png and the wall"
        )

    def _accept(self, motion: Motion) -> List[str]:
        """The safety envelope's verdict on ``motion``, against the plaster as the belief
        holds it (a height field: each body clears the plaster under it), the joint moves
        from the sensing posture to the approach and from the retract back to it (every
        body, the blade too), then the controller's own safety limits on its waypoints."""
        assert self.belief is not None
        emap = self.belief.sim.elevation_map()
        top = max(0.0, float(emap.data.max()))
        c = self.cell
        problems = safety.check(
            motion, self.robot, c.safety, c.surface, top, c.stroke.contact_force, self.collision, plaster=emap
        )
        if problems:
            return problems
        # the joint moves there from the sensing posture and back, and the controller's limits
        sense = np.asarray(c.sense_q, dtype=float)
        for what, a, b in (("to the approach", sense, motion.q[0]), ("back to sensing", motion.q[-1], sense)):
            problems += safety.check_transit(a, b, self.robot, c.safety, c.surface, emap, self.collision, what)
        return problems or self.arm.within_limits(motion)

    def _stroke_file(self, i: int, stroke: Stroke, calls_before: int) -> None:
        calls = getattr(self.arm.c, "calls", [])[calls_before:]
        doc = {"stroke": stroke.to_json(), "commands": [[n, _plain(a)] for n, a in calls]}
        atomic_write(self.out / "strokes" / f"stroke-{i:05d}.json", json.dumps(doc).encode())

    # -- state and report ------------------------------------------------------------
    def _save(self) -> None:
        model = self.belief.sim.model.as_dict() if self.belief is not None else self.run.get("model")
        state = {
            "format": RUN_FORMAT,
            "status": self.status,
            "fault": self.fault,
            "actions": [a.to_json() for a in self.actions],
            **{series_key(s): [StateMetrics.of(m).as_dict() for m in ms] for s, ms in self._series().items()},
            "plan_seconds": self.plan_seconds,
            "captures": self.captures,
            "model": model,
            "top_ups": self.top_ups,
            "emptied": self.emptied,
            "camera_errors": self.camera_errors,
            "target_height": self.target_height,
        }
        if isinstance(self.world, LoggedWorld):  # the simulated world, to rebuild on resume
            state["world_log"] = self.world.log
        atomic_write(self.out / STATE_FILE, (json.dumps(state, indent=1) + "\n").encode())

    def episode(self) -> Episode:
        assert self.belief is not None
        done = [a for a in self.actions]
        pad = self.run["actions"] - len(self.metrics) + 1
        planes = self.camera_errors[-1:] * pad
        return Episode(
            planner=self.run["planner"],
            sweeps=[a.sweep for a in done],
            results=[],
            metrics=self.metrics + [self.metrics[-1]] * pad,
            trowel_distance=self.metrics[-1].trowel_distance,
            plan_seconds=self.plan_seconds,
            simulator=self.belief.sim,
            actions_used=len(done),
            ended=self.fault if self.status == "stopped" and self.fault else "actions",
            measured_metrics=self.measured_metrics + [self.measured_metrics[-1]] * pad,
            raw_metrics=self.raw_metrics + [self.raw_metrics[-1]] * pad if self.loop.camera else None,
            camera_errors=[None if p is None else CameraPlane(**p) for p in self.camera_errors + planes]
            if self.loop.camera
            else None,
        )

    def record(self) -> Record:
        ep = self.episode()
        spec = getattr(self.world, "spec", None)
        settings = Settings(self.run["actions"], "robot", None, self.loop.parts, world_spec=spec)
        name = self.out.name
        return Record.of(
            ep,
            name,
            str(self.out / "maps" / "map-00000.npz"),
            self.run["planner"],
            self.run["seed"],
            self.run["seed"],
            settings,
            self.run.get("threads") or 0,
        )

    def _picture(self) -> None:
        """Rewrites progress.png: the wall as measured now, the sweeps so far."""
        assert self.belief is not None
        png = report.wall_figure(
            self.belief.measured,
            self.belief.sim.target_height,
            self.cell.work_area,
            [a.sweep for a in self.actions],
            f"{self.run['planner']} after {len(self.actions)} actions (measured)",
        )
        atomic_write(self.out / "progress.png", png)

    def _report(self) -> None:
        rec = self.record()
        atomic_write(self.out / "episodes.jsonl", (json.dumps(rec.to_json()) + "\n").encode())
        maps: List[ElevationMap] = []  # the map after each action (the one before where none was taken)
        for k in range(len(self.actions) + 1):
            p = self._map(k)
            maps.append(Scene.load(p).elevation_map if p.exists() else maps[-1])
        report.write_all(
            self.out, [rec], [rec.planner], pictures=self.run.get("pictures", True), states={rec.key: maps}
        )
        if self.run.get("bag", True):
            self._bag()

    def _bag(self) -> None:
        """The run as a ROS 2 bag (``bag/``, :mod:`plastr.robot.bag`) where ``rosbags`` is
        installed; without it the run says how to write one later, and goes on."""
        from . import bag

        try:
            bag.write_bag(self.out, overwrite=True)
        except MissingExtraError:
            self.say(f"no ROS 2 bag written (pip install 'plastr[ros]', then: plastr export {self.out} --bag)")
        except Exception as e:  # noqa: BLE001 - the run is saved: a viewer's file must not fail it
            self.say(f"the ROS 2 bag could not be written ({e}); the run is saved: plastr export {self.out} --bag")


#: The least error of a point the TCP touches on the bare wall, m: three touched points
#: fit their plane exactly, which says nothing of how well they were touched.
TOUCH_ERROR = 0.0005


def camera_prior(cell: Cell) -> Optional[CameraPlane]:
    """What the cell's bare-wall registration says of the camera's error: the camera's
    plane was fitted to the bare wall (:func:`plastr.robot.cell.register_camera`), so in
    the plane the arm touched the error starts at none, as uncertain as that plane: the
    least-squares covariance of the touched points' plane (``fit["wall_points"]``), their
    RMS residual (``fit["wall_residual"]``, at least :data:`TOUCH_ERROR`) each point's
    error. None for a cell set up without touching the wall (the simulated one)."""
    points = cell.fit.get("wall_points")
    if not points or len(points) < 3:
        return None
    p = np.asarray(points, dtype=float)
    local = (np.linalg.inv(cell.surface) @ np.c_[p, np.ones(len(p))].T).T[:, :2]
    a = np.c_[np.ones(len(p)), local]
    sigma = max(float(cell.fit.get("wall_residual", 0.0)), TOUCH_ERROR)
    try:
        cov = sigma**2 * np.linalg.inv(a.T @ a)
    except np.linalg.LinAlgError:
        return None  # points on a line: fit_wall refuses them, a hand-made cell may not
    return CameraPlane(0.0, 0.0, 0.0, (cov + cov.T) / 2)


def _plain(v: Any) -> Any:
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    return v


def _metrics(d: Dict[str, float]) -> Any:
    return StateMetrics(**d)


def trowel(
    cell: Cell,
    arm: UrArm,
    camera: Any,
    out: Path,
    planner: str = "plastr",
    actions: int = 20,
    seed: int = 0,
    loop: Optional[Loop] = None,
    model: Optional[Model] = None,
    frames: int = 1,
    threads: Optional[int] = None,
    world: Any = None,
    surprise_sigmas: float = SURPRISE_SIGMAS,
    surprise_share: float = SURPRISE_SHARE,
    pictures: bool = True,
    say: Callable[[str], None] = print,
    spec: Optional[Dict[str, str]] = None,
    top_ups: bool = False,
    operator: Optional[material.Operator] = None,
    view: Any = None,
    recover: bool = False,
    bag: bool = True,
    bare_margin: bool = True,
) -> Episode:
    """A fresh run into ``out`` (which must not hold one): see :class:`Trowelling`.
    ``top_ups``: pause for the operator where the work area lacks plaster
    (:meth:`Trowelling._top_up`); ``recover``: pause for the operator to empty the
    blade into the bucket where the area holds more than it needs
    (:meth:`Trowelling._recover`); ``operator`` (default: the simulated world's, or a
    person asked on the terminal) does both; ``view``: a :class:`plastr.robot.view.View` the
    run logs to as it goes; ``bag``: write the run's ROS 2 bag at its end (and at a
    resume's), False to leave it to ``plastr export OUT --bag``: a bag holds every joint
    state and depth image (8 actions of the simulated cell: 27 MB, 1.1 s to write).
    ``bare_margin``: the grid's margin around the work area is bare wall, evidence of
    the camera's error; False where it is not (a station of a whole wall, whose margin
    holds its neighbours' plaster)."""
    out = Path(out)
    if (out / RUN_FILE).exists():
        raise InvalidValueError(
            f"{out} holds a trowelling run already: resume it (--resume {out}) or give a new folder"
        )
    if isinstance(actions, bool) or not isinstance(actions, int) or actions < 1:
        raise InvalidValueError(f"actions must be an int >= 1, got {actions!r}")
    if loop is not None and not isinstance(loop, Loop):
        raise InvalidTypeError(f"loop must be a plastr.Loop, got {type(loop).__name__}")
    run = {
        "format": RUN_FORMAT,
        "plastr": __version__,
        "cell": cell.to_json(),
        "planner": planner,
        "seed": int(seed),
        "actions": actions,
        "loop": (loop or Loop()).parts,
        "model": model.as_dict() if model is not None else None,
        "frames": int(frames),
        "threads": threads,
        "surprise_sigmas": float(surprise_sigmas),
        "surprise_share": float(surprise_share),
        "pictures": bool(pictures),
        **({"top_ups": True} if top_ups else {}),
        **({"recover": True} if recover else {}),
        **({} if bag else {"bag": False}),
        **({} if bare_margin else {"bare_margin": False}),
        **(spec or {}),
    }
    make_planner(planner)  # an unknown planner fails before the arm moves
    return Trowelling(cell, arm, camera, out, run, world=world, say=say, operator=operator, view=view).start()


def read_run(out: Path) -> Dict[str, Any]:
    """The ``run.json`` of a run folder (what :func:`resume` goes on with)."""
    p = Path(out) / RUN_FILE
    if not p.exists():
        raise InvalidValueError(f"{out} holds no trowelling run ({RUN_FILE} missing)")
    run: Dict[str, Any] = json.loads(p.read_text())
    if run.get("format") != RUN_FORMAT:
        raise InvalidValueError(f"{p} is not a plastr trowel run")
    return run


def resume(
    out: Path,
    arm: UrArm,
    camera: Any,
    world: Any = None,
    say: Callable[[str], None] = print,
    view: Any = None,
) -> Episode:
    """Goes on with the run in ``out`` after a crash or a fault (see the module);
    ``view`` logs the rest of it (:class:`plastr.robot.view.View`)."""
    run = read_run(out)
    cell = Cell.from_json(run["cell"], str(Path(out) / RUN_FILE))
    return Trowelling(cell, arm, camera, Path(out), run, world=world, say=say, view=view).resume()


class LoggedWorld(World):
    """The simulated world of a run, keeping the log of what changed it or drew from its
    random stream (each sweep, each capture, each top-up: its cells and volume, each
    emptied blade) in order, so a resumed run in a new
    process rebuilds it exactly (:meth:`replayed`): the simulated robot's resume then
    meets the wall it left. A :class:`plastr.World` wrapping ``world``: everything but
    ``sweep`` and ``sense`` is the wrapped world's."""

    def __init__(self, world: World, log: Optional[List[List[Any]]] = None) -> None:  # noqa: B027
        if not isinstance(world, World):
            raise InvalidTypeError(f"world must be a plastr.World, got {type(world).__name__}")
        self.world = world
        self.log: List[List[Any]] = log if log is not None else []

    def sweep(self, start: Sequence[float], goal: Sequence[float]) -> Any:
        self.log.append(["sweep", [float(v) for v in start], [float(v) for v in goal]])
        return self.world.sweep(start, goal)

    def sense(self, frames: int = 1, camera_pose: Any = None) -> Any:
        self.log.append(["sense", int(frames)])  # the noise follows the frame count, not the pose
        return self.world.sense(frames) if camera_pose is None else self.world.sense(frames, camera_pose)

    def top_up(self, mask: Any, volume: float) -> float:
        m = np.asarray(mask, dtype=bool)
        self.log.append(["top_up", _runs(m), float(volume)])
        return self.world.top_up(m, volume)

    def empty_blade(self) -> float:
        self.log.append(["empty_blade"])
        return float(self.world.empty_blade())

    def __getattr__(self, name: str) -> Any:
        return getattr(self.world, name)

    @classmethod
    def replayed(cls, world: Any, log: Sequence[Sequence[Any]]) -> "LoggedWorld":
        """``world`` (fresh, with the run's seed) brought to where the log left it."""
        for entry in log:
            if entry[0] == "sweep":
                world.sweep(tuple(entry[1]), tuple(entry[2]))
            elif entry[0] == "top_up":
                mask = np.zeros(world.elevation.shape, dtype=bool)
                for start, count in entry[1]:
                    mask.flat[start : start + count] = True
                world.top_up(mask, float(entry[2]))
            elif entry[0] == "empty_blade":
                world.empty_blade()
            else:
                world.sense(int(entry[1]))
        return cls(world, [list(e) for e in log])


def _runs(mask: np.ndarray) -> List[List[int]]:
    """A mask's set cells as runs of flat indices, [start, count]: a work area's mask
    is a few hundred runs, not tens of thousands of indices."""
    flat = np.flatnonzero(mask.ravel())
    if flat.size == 0:
        return []
    breaks = np.flatnonzero(np.diff(flat) != 1) + 1
    starts = np.concatenate(([0], breaks))
    ends = np.concatenate((breaks, [flat.size]))
    return [[int(flat[a]), int(b - a)] for a, b in zip(starts, ends)]


def open_devices(
    robot: str,
    camera: str,
    cell: Cell,
    world: Any = None,
    dry_run: bool = False,
    faults: Sequence[Any] = (),
) -> "tuple[UrArm, Any]":
    """The arm and the camera of the command line's specs (:func:`plastr.robot.arms.open_robot`,
    :func:`plastr.robot.cameras.open_camera`) for ``cell``; ``world`` is the simulated world
    the ``sim`` robot trowels and the ``world`` camera sees."""
    from .arms import open_robot
    from .cameras import open_camera

    tool_robot = Robot.ur10(tool=cell.tool)
    controller, _ = open_robot(
        robot, world=world, surface=cell.surface, robot=tool_robot, dry_run=dry_run, faults=faults
    )
    arm = UrArm.of(controller, cell)
    cam = open_camera(camera, world=world)
    return arm, cam


__all__ += ["read_run", "LoggedWorld", "open_devices"]
