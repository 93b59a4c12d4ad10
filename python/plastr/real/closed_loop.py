"""The closed loop of the paper: sense the wall, ingest the measurement, plan on the
measured map (the trowel buffer cannot be measured: the paper's loop plans with the
model's prediction of it, ``Loop.buffer`` with what the maps say came off the wall),
execute in the world, sense again.

:func:`run_closed_loop` runs it against the simulated real world
(:class:`plastr.World`); :class:`Loop` says how it uses its measurements (fusion,
online calibration with :func:`plastr.real.calibration.fit`, the stop rule);
:func:`record` keeps each executed sweep as a :class:`plastr.real.calibration.Pair`, what
``plastr record`` writes. Metrics are the world's true state against the true target;
the episode's ``measured_metrics`` are those of each measurement as the loop reads it
(corrected by its estimate of the camera's error, ``Loop.camera``) against the target
the loop planned with, its ``raw_metrics`` those of the camera's raw maps, and its
``camera_error`` the loop's last estimate of that error.

The loop is the one module that knows both the world and the calibration, so neither of
those imports the other.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

from .. import _args, _core
from .._core import CameraError, CameraPlane, ElevationMap, Metrics, Model, Simulator, Sweep, SweepResult
from ..episode import Episode, play
from ..errors import InvalidTypeError, InvalidValueError
from ..planners import Planner
from ..scene import Scene
from . import calibration
from .recordings import Pair
from .world import World

__all__ = [
    "Loop",
    "Belief",
    "Prior",
    "Load",
    "Gain",
    "OnSweep",
    "Until",
    "closed_loop",
    "finishing",
    "run_closed_loop",
    "record",
    "belief_scene",
    "margin",
    "camera_planes",
]


class Loop(_core.Loop):
    """How the closed loop uses its measurements; each part can be switched off for the
    ablation (``Loop.plain()``: the paper's loop, plan on each raw measurement). The
    settings, their defaults and checks are the core's (``rust/real/closed_loop.rs``; each
    attribute's doc says what it does); frozen, compared and pickled by value.

    - ``fusion``: the planner's map is a per-cell estimate (:class:`plastr._core.Fusion`)
      fusing the model's prediction with each measurement by their variances
      (``camera_sigma``, ``model_sigma``, ``drift_sigma``).
    - ``calibrate``: after each executed sweep, once ``calibration_min_pairs`` pairs
      are in, the model is refitted (:func:`plastr.real.calibration.fit`, from the current
      one) to the last ``calibration_window`` pairs, scoring at most
      ``calibration_evaluations`` models.
    - ``stop``: the episode ends when the planned sweep's expected gain is below what
      the camera resolves (:meth:`Belief.stop`, which says why): the gain is the fall
      of the finish cost (each cell's expected deviation beyond
      :data:`plastr.COMPLETED_TOLERANCE` under the camera's noise,
      :meth:`plastr.Simulator.finish_cost`) the model predicts for the sweep, averaged
      over the model's own draws where it has spreads, times the efficiency the last
      ``stop_window`` sweeps realised (their measured gain over their predicted one, at
      most 1: a model that promises more than the wall gives is taken at its word's
      worth); what the camera resolves is ``stop_gain`` standard deviations of its
      reading of that fall, ``camera_sigma``·ρ²·√(cells swept) (docs/results.md has
      the measured trade-off).
    - ``finish``: the project's planner (:class:`plastr.Elites`, ``plastr``) plans to
      the finish asked for: its terminal cost leaves deviations within
      :data:`plastr.COMPLETED_TOLERANCE` (±2 mm) uncounted, as expected under the
      camera's noise (``Elites(finish_tolerance=..., finish_sigma=...)``), so it spends
      no sweeps polishing cells that are finished (:func:`finishing`). The
      paper's PI² and the baselines plan as the paper does.
    - ``buffer``: the trowel's load planned with after each sweep is read off the
      measured maps (:func:`plastr._core.measured_buffer`: what came off the wall, less
      the predicted fill that did not arrive), not the model's open-loop prediction;
      :attr:`Belief.loads` keeps both. Off by default (``Loop(buffer=True)`` or
      ``Loop.of("...+buffer")``): with the stop rule it cost completed area in every
      world it was measured in (docs/results.md, "Knowing when it is done").
    - ``camera``: the camera's systematic error (a plane, measured minus true:
      :class:`plastr.sensing.CameraPlane`) is estimated from the cells each sweep's
      blade set and from bare wall no sweep reached (:class:`plastr.sensing.CameraError`),
      and every map is corrected by the latest estimate before the rest of the loop
      reads it (:attr:`Belief.camera_error`).
    """

    __slots__ = ()
    PARTS = ("fusion", "calibrate", "stop", "finish", "buffer", "camera")

    @classmethod
    def plain(cls) -> "Loop":
        """The paper's loop: plan on each raw measurement, the model fixed, all actions."""
        return cls(**{n: False for n in cls.PARTS})

    @classmethod
    def of(cls, parts: str) -> "Loop":
        """The loop with the parts named, e.g. "fusion+stop" ("plain": none), the other
        settings their defaults."""
        if not isinstance(parts, str):
            raise InvalidTypeError(f"loop parts must be text, got {type(parts).__name__}")
        names = [] if parts == "plain" else [p.strip() for p in parts.split("+")]
        unknown = [n for n in names if n not in cls.PARTS]
        if unknown or not names and parts != "plain":
            raise InvalidValueError(f"loop parts must be 'plain' or of {'+'.join(cls.PARTS)}, got {parts!r}")
        return cls(**{n: n in names for n in cls.PARTS})

    @property
    def parts(self) -> str:
        """The parts switched on, e.g. "fusion+calibrate+stop+finish+camera" ("plain": none)."""
        on = [n for n in self.PARTS if getattr(self, n)]
        return "+".join(on) or "plain"


def finishing(planner: Planner, loop: Loop) -> Planner:
    """The planner ``loop`` plans with: with ``loop.finish``, the project's planner
    (:class:`plastr.Elites`) at its default ``finish_tolerance`` 0 becomes a copy of it
    with ``finish_tolerance`` :data:`plastr.COMPLETED_TOLERANCE` and ``finish_sigma``
    the loop's ``camera_sigma`` (its terminal cost is then each cell's expected
    deviation beyond ±2 mm, given the noise its result is measured with); any other
    planner, or a tolerance the caller set, is left as it is."""
    if not (loop.finish and isinstance(planner, _core.Elites) and planner.finish_tolerance == 0.0):
        return planner
    settings = {f["name"]: getattr(planner, f["name"]) for f in _core.field_tables()["Elites"]}
    settings["finish_tolerance"] = _core.COMPLETED_TOLERANCE
    settings["finish_sigma"] = loop.camera_sigma
    return type(planner)(threads=planner.threads, off=planner.off, **settings)


#: An experiment's end rule: told the measured metrics so far (the first measurement's,
#: then one after each action), says whether the episode is over
#: (:func:`plastr.experiments.protocol.converged`, the paper's real protocol).
Until = Callable[[Sequence[Metrics]], bool]


def run_closed_loop(
    scene: Scene,
    planner: Planner,
    actions: int = 20,
    world: Optional[World] = None,
    frames: int = 1,
    progress: Optional[Callable[[int, Metrics], None]] = None,
    model: Optional[Model] = None,
    loop: Optional[Loop] = None,
    until: Optional[Until] = None,
    bare: Optional[npt.ArrayLike] = None,
    **world_args: Any,
) -> Episode:
    """``planner`` trowels the simulated real world of ``scene`` for ``actions``
    sweeps, planning each on the wall as measured after the last one with the simulator
    under ``model`` (None: Algorithm 1; e.g. one from :func:`plastr.real.calibration.fit`),
    the measurements used as ``loop`` says (default :class:`Loop` ``()``: fusion,
    online calibration and the stop rule). ``until``, ``bare``: as :func:`closed_loop`'s.
    The episode's metrics are the world's true ones; its ``simulator`` is the planner's
    belief."""
    w = world or World(scene, **world_args)
    return closed_loop(w, planner, actions, frames, progress, model=model, loop=loop or Loop(), until=until, bare=bare)


def margin(scene: Scene) -> npt.NDArray[np.bool_]:
    """The cells of ``scene``'s map outside its work area: bare wall where the plaster
    was kept to the work area (the 'margin' suite, a robot cell's grid, :mod:`plastr.robot.cell`),
    what ``bare`` says to the loop's estimate of the camera's error."""
    out: npt.NDArray[np.bool_] = ~Simulator(scene).work_cells
    return out


#: Told of every executed sweep: the measured map before it, the sweep, the measured
#: map after it, and the trowel buffer the model predicted before it.
OnSweep = Callable[[ElevationMap, Sweep, ElevationMap, npt.NDArray[np.float64]], None]


class Belief:
    """What the loop believes of the wall, built from the first measurement and kept up
    to date after every executed sweep as ``loop`` says: the scene planned on (the first
    measurement with the work area, trowel and ν of ``template``, so the target height
    stays the one the first measurement fixed), the planner's simulator ``sim`` (under
    ``model``, refitted with ``calibrate``), the fused estimate (``fusion``), the window
    of calibration pairs, the stop rule, and with ``camera`` the estimate of the camera's
    error (``camera``, :class:`plastr.sensing.CameraError`: from ``prior``, the bare
    cells ``bare`` where the map has some, and the blade's cells of every sweep), by
    which every map is corrected before anything else reads it (as a camera
    ``camera_height`` m above the wall sees it: :meth:`plastr.sensing.CameraPlane.correct`). The simulated loop
    (:func:`closed_loop`) and the robot's (:mod:`plastr.robot.trowel`) both run on it;
    :meth:`resume` rebuilds it after a crash from what was saved, planning on from a new
    measurement. ``raw`` is the last map as the camera gave it, ``measured`` the same
    corrected."""

    def __init__(
        self,
        first: ElevationMap,
        template: Scene,
        loop: Loop,
        model: Optional[Model] = None,
        target: Optional[float] = None,
        bare: Optional[npt.ArrayLike] = None,
        prior: Optional[CameraPlane] = None,
        camera_height: float = 0.0,
    ) -> None:
        if not isinstance(loop, Loop):
            raise InvalidTypeError(f"loop must be a plastr.Loop, got {type(loop).__name__}")
        self.loop = loop
        self.camera_height = _args.real(camera_height, "camera_height")
        self.camera = CameraError(first, bare, prior) if loop.camera else None
        self.plane = CameraPlane()  # what the maps the belief holds were corrected by
        if self.camera is not None:
            self.camera.observe(first)
            self.plane = self.camera.estimate() or self.plane
        self.raw = first
        corrected = self._correct(self.plane, first)
        if target is None:
            self.planned_on = Scene(corrected, template.work_area, template.trowel, template.nu)
        else:  # a station of a whole wall, or a resumed run: the target it had
            self.planned_on = Scene.with_target(
                corrected, template.work_area, template.trowel, _args.real(target, "target")
            )
        self.sim = Simulator(self.planned_on, model=model)
        self.fusion = self._fusion(corrected)
        self.pairs: List[calibration.Pair] = []
        #: the camera's error (offset, slope_x, slope_y, measured minus true;
        #: :func:`plastr.real.calibration.corrected`) the refit takes out of its window's
        #: maps; None: none (the maps ``Loop.camera`` corrected already)
        self.camera_plane: Optional[Any] = None
        self.measured = corrected
        #: the trowel's load after each executed sweep: the model's prediction and what
        #: the loop planned with
        self.loads: List[Load] = []
        #: each executed sweep's gain (the fall of the finish cost, m³): as the model
        #: predicted it and as the measurements before and after it realised it
        self.gains: List[Gain] = []
        #: why the stop rule last said stop (None: it has not)
        self.stopped: Optional[str] = None

    def _fusion(self, measured: ElevationMap) -> Optional[_core.Fusion]:
        lp = self.loop
        return _core.Fusion(measured, lp.camera_sigma, lp.model_sigma, lp.drift_sigma) if lp.fusion else None

    @property
    def camera_error(self) -> Optional[CameraPlane]:
        """The loop's estimate of the camera's error (None without ``Loop.camera``, or
        while it has neither a prior nor evidence enough)."""
        return None if self.camera is None else self.camera.estimate()

    def _read(self, raw: ElevationMap) -> ElevationMap:
        """A raw map taken in: its bare cells are evidence, the estimate is brought up to
        date (what the belief holds moved to it), and the map comes back corrected."""
        self.raw = raw
        if self.camera is None:
            return raw
        self.camera.observe(raw)
        new = self.camera.estimate() or CameraPlane()
        if self.fusion is not None and new != self.plane:  # what it fused, seen as the next map is
            self.fusion.shift(_change(self.plane, new), self.camera_height)
        self.plane = new  # the planner's simulator observes the next map, corrected so
        return self._correct(new, raw)

    def _correct(self, plane: CameraPlane, m: ElevationMap) -> ElevationMap:
        return m if plane == CameraPlane() else plane.correct(m, self.camera_height)

    @classmethod
    def resume(
        cls,
        first: ElevationMap,
        template: Scene,
        loop: Loop,
        model: Optional[Model],
        pairs: Sequence[calibration.Pair],
        measured: ElevationMap,
        target: Optional[float] = None,
        bare: Optional[npt.ArrayLike] = None,
        camera_error: Optional[CameraPlane] = None,
        camera_height: float = 0.0,
    ) -> "Belief":
        """The belief of a loop that stopped (a crash, a fault) and goes on: planned on
        ``first`` as before (at ``target``, the run's target height; None: the one
        ``first`` fixes), under the ``model`` it had fitted, with its calibration
        ``pairs``, observing ``measured`` (taken now, raw) as a fresh start of the fusion;
        the camera's error starts from the estimate the run had (``camera_error``, a
        prior; None: from ``bare`` alone). The trowel buffer the model predicted is not
        carried over: the arm was retracted and the blade's load is unknown, so the
        belief starts it empty."""
        b = cls(first, template, loop, model, target, bare, camera_error, camera_height)
        b.pairs = list(pairs)[-loop.calibration_window :]
        if b.camera is not None:  # the estimate already holds what the first map said
            b.camera = CameraError(first, bare, camera_error)
        b.observe(measured)
        return b

    def restart(self, measured: ElevationMap) -> None:
        """The wall changed by what no sweep did (an operator's plaster): the fusion
        starts again from ``measured`` (raw), which the planner's simulator observes; the
        model, its calibration window, the blade's load and the camera's error stay."""
        corrected = self._read(measured)
        self.fusion = self._fusion(corrected)
        self.sim.observe(corrected)
        self.measured = corrected

    def gauge(self) -> Metrics:
        """The core's metrics of the last measurement, corrected, against the planned target."""
        return self._gauge(self.measured)

    def gauge_raw(self) -> Metrics:
        """The core's metrics of the last measurement as the camera gave it."""
        return self._gauge(self.raw)

    def _gauge(self, m: ElevationMap) -> Metrics:
        g = self.sim.copy()
        g.observe(m)
        return g.metrics()

    def before(self, sweep: Sweep) -> "Prior":
        """What the update after ``sweep`` needs from before it: the model's buffer, the
        map planned on and the sweep's footprint."""
        return Prior(self.sim.buffer, self.sim.elevation_map(), self.sim.footprint(sweep.start, sweep.goal))

    def update(self, sweep: Sweep, prior: "Prior", measured: ElevationMap) -> Optional[calibration.Pair]:
        """After ``sweep`` was executed and the wall ``measured`` (raw): with ``camera``
        the cells the model says the blade set bring the camera's error up to date and
        the map is corrected by it; the model's prediction, fused with the measurement
        (or the measurement alone), becomes the belief, its trowel buffer read off the
        measurements with ``buffer`` (:func:`_core.measured_buffer`; else the model's
        prediction); with ``calibrate`` the model is refitted to the window of pairs.
        Returns the pair kept for the calibration (None without it)."""
        predicted_gain, _ = self.expected_gain(sweep)  # what the stop rule weighed it by
        result = self.sim.sweep(sweep.start, sweep.goal)  # the buffer (and map) as the model predicts them
        predicted = self.sim.buffer
        last = self.raw
        was = self.plane
        if self.camera is not None:
            self.camera.sweep(self.sim, result, prior.map, measured)
        corrected = self._read(measured)
        # the maps before and after, and the map planned on, seen through one correction
        before = self._correct(self.plane, last)
        planned = self._correct(_change(was, self.plane), prior.map)
        buffer = (
            _core.measured_buffer(self.sim, result, prior.map, before, corrected, float(prior.buffer.sum()))
            if self.loop.buffer
            else None
        )
        self.loads.append(Load(float(predicted.sum()), float((predicted if buffer is None else buffer).sum())))
        self.gains.append(Gain(predicted_gain, self._measured_cost(before) - self._measured_cost(corrected)))
        self.measured = corrected
        if self.fusion is not None:
            self.fusion.predict(self.sim.elevation_map(), prior.footprint)
            self.fusion.correct(corrected)
            self.sim.observe(self.fusion.estimate(), buffer=buffer)
        else:
            self.sim.observe(corrected, buffer=buffer)
        if not self.loop.calibrate:
            return None
        # the map planned on (the fused estimate, with fusion) and the measurement after
        pair = calibration.Pair(planned, sweep, corrected, prior.buffer)
        self.pairs.append(pair)
        del self.pairs[: -self.loop.calibration_window]  # only the window is ever fitted
        if len(self.pairs) >= self.loop.calibration_min_pairs:
            fit = calibration.fit(
                self.pairs,
                self.planned_on,
                start=self.sim.model,
                evaluations=self.loop.calibration_evaluations,
                fit_spreads=self.loop.calibration_spreads,
                camera_plane=self.camera_plane,
                uncertainty=False,  # the loop plans with the model, reports no errors
            )
            self.sim.model = fit.model
        return pair

    def observe(self, measured: ElevationMap) -> None:
        """A measurement (raw) with no sweep before it (after an interrupted sweep): the
        wall is what the camera sees, corrected, the fusion starts afresh from it."""
        corrected = self._read(measured)
        self.measured = corrected
        self.fusion = self._fusion(corrected)
        self.sim.observe(corrected)

    def _finish_cost(self, sim: Simulator) -> float:
        """The finish cost the stop rule weighs gains by (m³): each work cell's expected
        deviation beyond the completed area's tolerance under the camera's noise."""
        return float(sim.finish_cost(_core.COMPLETED_TOLERANCE, self.loop.camera_sigma))

    def _measured_cost(self, m: ElevationMap) -> float:
        g = self.sim.copy()
        g.observe(m)
        return self._finish_cost(g)

    @property
    def efficiency(self) -> float:
        """What the last ``Loop.stop_window`` executed sweeps realised of the gain the
        model predicted for them, in [0, 1] (1 before any sweep, or where they
        predicted none)."""
        window = self.gains[-self.loop.stop_window :]
        predicted = sum(g.predicted for g in window)
        if predicted <= 0.0:
            return 1.0
        return min(max(sum(g.realized for g in window) / predicted, 0.0), 1.0)

    def expected_gain(self, sweep: Sweep) -> Tuple[float, int]:
        """The fall of the finish cost (m³) the model predicts for ``sweep`` (the mean
        over :data:`STOP_DRAWS` of its draws where it has per-cell spreads, so a pass
        that scatters finished cells counts against itself), and the cells it sweeps."""
        before = self._finish_cost(self.sim)
        # draws of their own for every plan (the simulator keys each sweep's by its
        # sweep count too)
        keys: Sequence[Optional[int]] = (
            [self.sim.sweep_count * STOP_DRAWS + k for k in range(STOP_DRAWS)] if self.sim.model.is_random else [None]
        )
        gains = []
        for key in keys:
            trial = self.sim.copy()
            trial.draws = key
            trial.sweep(sweep.start, sweep.goal)
            gains.append(before - self._finish_cost(trial))
        return float(np.mean(gains)), int(self.sim.footprint(sweep.start, sweep.goal).sum())

    def stop(self, sweep: Sweep) -> Optional[str]:
        """The stop rule: why the planned ``sweep`` is not worth executing (None: it
        is), as :class:`Loop` says: its expected gain, at the efficiency the last sweeps
        realised, below ``Loop.stop_gain`` standard deviations of the camera's reading
        of it."""
        gain, cells = self.expected_gain(sweep)
        eta = self.efficiency
        resolvable = (
            self.loop.stop_gain * self.loop.camera_sigma * self.planned_on.elevation_map.resolution**2 * np.sqrt(cells)
        )
        if eta * gain > 0.0 and eta * gain >= resolvable:
            return None  # (a sweep that gains nothing is never worth it, however few its cells)
        self.stopped = (
            f"stop rule: the planned sweep's expected gain {eta * gain * 1e6:.4f} cm³ "
            f"({eta:.2f} of the {gain * 1e6:.4f} cm³ the model predicts) is below what the camera "
            f"resolves over its {cells} cells ({resolvable * 1e6:.4f} cm³)"
        )
        return self.stopped


def _change(old: CameraPlane, new: CameraPlane) -> CameraPlane:
    """The plane by which ``new`` exceeds ``old``: what moves a map corrected by ``old``
    to one corrected by ``new``."""
    return CameraPlane(new.offset - old.offset, new.slope_x - old.slope_x, new.slope_y - old.slope_y)


@dataclasses.dataclass(frozen=True)
class Load:
    """The trowel's load after a sweep, m³: what the model predicted (open loop, from
    the load planned with before it) and what the loop planned on with (read off the
    measured maps with ``Loop.buffer``, else the prediction)."""

    predicted: float
    believed: float


@dataclasses.dataclass(frozen=True)
class Gain:
    """An executed sweep's gain, the fall of the finish cost (m³, :meth:`Belief.stop`):
    as the model predicted it, and as the corrected measurements before and after it
    realised it."""

    predicted: float
    realized: float


#: The model's draws the stop rule averages a sweep's gain over (under a model with
#: per-cell spreads): two, as the planner's own rollouts (``Elites.draws``).
STOP_DRAWS = 2


@dataclasses.dataclass(frozen=True)
class Prior:
    """The belief just before a sweep: the model's trowel buffer (m³ per bin), the map
    planned on, the sweep's footprint."""

    buffer: npt.NDArray[np.float64]
    map: ElevationMap
    footprint: npt.NDArray[np.bool_]


def closed_loop(
    world: World,
    planner: Planner,
    actions: int,
    frames: int = 1,
    progress: Optional[Callable[[int, Metrics], None]] = None,
    on_sweep: Optional[OnSweep] = None,
    model: Optional[Model] = None,
    loop: Optional[Loop] = None,
    target: Optional[float] = None,
    work_area: Optional[Tuple[float, float, float, float]] = None,
    until: Optional[Until] = None,
    bare: Optional[npt.ArrayLike] = None,
) -> Episode:
    """The loop of :func:`run_closed_loop` on ``world`` (``loop`` None: ``Loop.plain()``);
    ``on_sweep`` is told of every executed sweep (how :func:`record`
    collects its pairs). ``target``: the target height to plan for (a station of a
    whole wall: the wall's, from its survey) instead of the one the first measurement
    and the scene's ν fix; ``work_area``: where to plan within the scene's (a station's
    area in a window of the wall: what leaves it but stays in the scene's is not
    lost). ``until(measured)``: asked before each plan with the measured metrics so
    far, ends the episode when it says so (the rest padded as a stopped episode's).
    ``bare``: the cells known bare (a bool array of the map's shape, the substrate at 0:
    a margin the plaster was kept off), evidence of the camera's error with
    ``Loop.camera``; None: none."""
    loop = loop or Loop.plain()
    if not isinstance(loop, Loop):
        raise InvalidTypeError(f"loop must be a plastr.Loop, got {type(loop).__name__}")
    planner = finishing(planner, loop)
    # the target is fixed by the first measurement, as on the robot
    height = float(world.camera_pose[2, 3])  # the camera's centre above the wall
    belief = Belief(world.measure(frames), world.scene, loop, model, target, bare, camera_height=height)
    if work_area is not None:
        belief.sim.work_area = work_area
    gauged = [belief.gauge()]
    raw = [belief.gauge_raw()]
    planes = [belief.camera_error]

    def execute(sweep: Sweep) -> SweepResult:
        prior = belief.before(sweep)
        result = world.sweep(sweep.start, sweep.goal)
        before = belief.measured
        belief.update(sweep, prior, world.measure(frames))
        gauged.append(belief.gauge())
        raw.append(belief.gauge_raw())
        planes.append(belief.camera_error)
        if on_sweep is not None:
            on_sweep(before, sweep, belief.measured, prior.buffer)
        return result

    ep = play(
        planner,
        belief.sim,
        actions,
        execute,
        world.metrics,
        progress,
        stop=belief.stop if loop.stop else None,
        until=None if until is None else lambda: until(gauged),
    )
    gauged += [gauged[-1]] * (len(ep.metrics) - len(gauged))  # stopped: the last measurement stands
    raw += [raw[-1]] * (len(ep.metrics) - len(raw))
    planes += [planes[-1]] * (len(ep.metrics) - len(planes))
    return dataclasses.replace(
        ep,
        measured_metrics=gauged,
        raw_metrics=raw if loop.camera else None,  # without, the maps read are the raw ones
        loads=list(belief.loads),
        camera_errors=planes if loop.camera else None,
    )


def record(world: World, planner: Planner, actions: int = 20, frames: int = 1) -> List[Pair]:
    """``planner`` trowels ``world`` in the paper's closed loop (``Loop.plain()``: each
    sweep planned on the raw measurement) for ``actions`` sweeps; every executed sweep
    becomes a :class:`plastr.real.calibration.Pair` of the wall measured before and after it (median of
    ``frames`` depth images), with the buffer the model predicted before it."""
    if not isinstance(world, World):
        raise InvalidTypeError(f"world must be a plastr.World, got {type(world).__name__}")
    pairs: List[Pair] = []

    def keep(before: ElevationMap, sweep: Sweep, after: ElevationMap, buffer: npt.NDArray[np.float64]) -> None:
        pairs.append(Pair(before, sweep, after, buffer))

    closed_loop(world, planner, actions, frames, on_sweep=keep, loop=Loop.plain())
    return pairs


def camera_planes(pairs: Sequence[Pair], scene: Union[Scene, Sequence[Scene]], bare: bool = True) -> List[CameraPlane]:
    """The camera's error each of ``pairs`` was measured with, estimated from the
    recordings themselves as the closed loop estimates it (:class:`plastr.sensing.CameraError`):
    per recording (a chain of pairs, each after map the next before map, on one scene),
    from its first map's bare wall (``bare``: the cells outside the scene's work area, as
    the margin suite and a robot cell keep them) and the cells the nominal model says
    each sweep's blade set. One plane per pair, its recording's last estimate
    (``CameraPlane()``, none, where the recording carries too little); what
    :func:`plastr.real.calibration.corrected` takes out."""
    pairs = list(pairs)
    scenes = calibration._scenes(pairs, scene)
    planes: List[CameraPlane] = []
    start = 0
    while start < len(pairs):
        end = start + 1
        while end < len(pairs) and pairs[end].before is pairs[end - 1].after and scenes[end] is scenes[start]:
            end += 1
        sc = scenes[start]
        first = pairs[start].before
        error = CameraError(first, margin(sc) if bare else None)
        error.observe(first)
        for p in pairs[start:end]:
            sim = Simulator(sc)
            sim.observe(p.before, p.buffer)
            result = sim.sweep(p.sweep.start, p.sweep.goal)
            error.sweep(sim, result, p.before, p.after)
            error.observe(p.after)
        planes += [error.estimate() or CameraPlane()] * (end - start)
        start = end
    return planes


def belief_scene(world: World, pairs: Sequence[Pair]) -> Scene:
    """The scene ``pairs`` recorded from ``world`` were planned on, as the closed loop
    builds it: the first measurement (``pairs[0].before``) with the world's work area,
    trowel and ν; so its target height is the one the sweeps ran at."""
    s = world.scene
    return Scene(pairs[0].before, s.work_area, s.trowel, s.nu)
