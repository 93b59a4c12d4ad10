"""A whole wall, trowelled station by station on one simulator.

The wall is one map and one scene: its target plane is the whole wall's (eq. 3 over
every cell), so the stations' seams meet. At each station of a
:class:`plastr.wall.stations.StationPlan` the simulator's work area becomes the station's
(:attr:`plastr.Simulator.work_area`): the planner plans only sweeps that station can
execute, and what it pushes over the station's border stays on the wall, in the next
station's cells. Every planner, baseline or ``plastr``, runs this way with the same
budget: :data:`ACTIONS_PER_M2` actions per m² of station area, the paper's 20 actions
per 0.6 m² work area. A station's share is what it may use on its first visit; a
planner that says its station is finished (``finished(sim)``) before its share is used
leaves the rest to later visits: after the first pass, the stations it does not call
finished are revisited (the one with the most area left to finish first, then the
nearest), while budget is left; a revisit the planner saw gain nothing ends that
station's visits.

At each station the base stands where it was placed, not where it was asked to go
(:class:`plastr.wall.stations.SimulatedBase`); the station is registered again and every
sweep lands where the registration's residual error puts it
(:meth:`plastr.wall.stations.Registration.executed`).

The result (:class:`WallRun`) measures the whole wall, the cells some station reaches,
the stations' interiors and the seam bands (cells two or more stations reach), and
says where the plaster went (:class:`WallLedger`). :class:`TimeModel` turns the run
into minutes per m².
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np
import numpy.typing as npt

from .. import _args
from .._core import FAMILY_AREA, ElevationMap, Metrics, Model, PlannerName, Simulator, Sweep
from .._files import atomic_write
from ..episode import play
from ..errors import InvalidTypeError, InvalidValueError, MissingExtraError
from ..experiments.driver import make_planner
from ..experiments.records import named, series_key
from ..experiments.report import needs_figure
from ..real import material as _material
from ..real.closed_loop import Loop, closed_loop
from ..real.world import KINECT_NFOV, WORLD_CAMERA_DISTANCE, World, WorldSpec
from ..robot import kinematics as robot
from ..robot.arms import StrokeSettings
from ..robot.cell import STANDOFF
from ..robot.kinematics import Robot, trowel_tool
from ..robot.safety import Envelope
from ..scene import Scene
from ..sensing.depth import looking_at, median_depth
from ..sensing.merge import Scan, merge_scans
from .stations import (
    OVERLAP,
    Base,
    Placement,
    Rect,
    Registration,
    SimulatedBase,
    StationPlan,
    plan_stations,
    reach,
    register_station,
)

__all__ = [
    "ACTIONS_PER_M2",
    "MAX_VISITS",
    "TimeModel",
    "Region",
    "WallLedger",
    "Visit",
    "WallRun",
    "regions",
    "station_regions",
    "trowel_wall",
]

#: The action budget per m² of station area: the paper's 20 actions per 0.6 m² work area.
ACTIONS_PER_M2 = 20 / FAMILY_AREA
#: A station is visited at most this often (its first visit and revisits).
MAX_VISITS = 3


@dataclass(frozen=True)
class TimeModel:
    """How long the robot takes, seconds: per sweep, the joint move from the sensing
    posture to the standoff (``transit``), in along the normal (``standoff`` at
    ``standoff_speed``, the last ``approach`` at ``approach_speed``), the search for
    contact (``search`` at ``contact_speed``), the stroke at ``stroke_speed``, back out
    the same way and back to sense (``transit``), and a capture (``sense``); per
    station, the base's move from the last one (along the wall at its ``speed``, up at
    its ``lift_speed``, one after the other), its ``settle`` and ``register`` time, and
    a first capture. Planning adds its measured time (it runs between a capture and the
    next sweep). The motion settings default to the robot cell's
    (:class:`plastr.robot.cell.Cell`), ``transit`` and ``sense`` are assumptions: a UR10
    joint move of about a radian at the cell's joint speed, and a median of a few
    depth frames at 30 fps with the arm settling. ``bucket``: the blade emptied into
    the bucket beside the base (a transit there, a scrape, a transit back); ``top_up``:
    an operator adding plaster to one region (fetching it, laying it from a hawk)
    while the arm waits; both assumptions."""

    stroke_speed: float = robot.STROKE_SPEED
    approach: float = robot.APPROACH
    approach_speed: float = robot.APPROACH_SPEED
    standoff: float = STANDOFF
    standoff_speed: float = robot.STANDOFF_SPEED
    search: float = StrokeSettings().search
    contact_speed: float = StrokeSettings().contact_speed
    transit: float = 2.0
    sense: float = 1.5
    bucket: float = 10.0
    top_up: float = 120.0

    def __post_init__(self) -> None:
        for f in fields(self):
            positive = f.name.endswith("speed")
            object.__setattr__(self, f.name, _args.real(getattr(self, f.name), f.name, positive=positive, minimum=0.0))
        if self.standoff < self.approach:
            raise InvalidValueError(f"standoff ({self.standoff} m) must be at least the approach ({self.approach} m)")

    def sweep_seconds(self, length: float) -> float:
        """One sweep of ``length`` m, from the sensing posture back to it, and its capture."""
        out = (self.standoff - self.approach) / self.standoff_speed + self.approach / self.approach_speed
        return 2 * (self.transit + out) + self.search / self.contact_speed + length / self.stroke_speed + self.sense

    def move_seconds(self, base: Base, frm: Optional[Tuple[float, float]], to: Tuple[float, float]) -> float:
        """The base's move from station position ``frm`` (None: it starts there) to
        ``to``, its settling and the station's registration and first capture."""
        if frm is None:
            travel = 0.0
        else:
            travel = base.travel_seconds(frm, to)
        return travel + base.settle + base.register + self.sense

    def to_json(self) -> Dict[str, float]:
        return asdict(self)


@dataclass(frozen=True)
class Region:
    """The metrics over one part of the wall and its area (m²)."""

    area: float
    metrics: Optional[Metrics]

    def to_json(self) -> Dict[str, Any]:
        """The area and the true metrics (:func:`plastr.experiments.records.named`: ``true_rmse``)."""
        return {"area_m2": self.area, **(named("true", self.metrics) if self.metrics is not None else {})}


def regions(sim: Simulator, plan: StationPlan) -> Dict[str, npt.NDArray[np.bool_]]:
    """The map's cells as masks: ``"wall"`` (the scene's work area: the wall),
    ``"reachable"`` (in some station's work area), ``"interiors"`` (in exactly one),
    ``"bands"`` (in two or more: the seams), ``"stranded"`` (on the wall, in none),
    ``"outside"`` (on the map beyond the wall). The cells of an area are the
    simulator's (:attr:`plastr.Simulator.work_cells`); its work area is put back."""
    keep = sim.work_area
    count = np.zeros(sim.elevation.shape, dtype=np.int32)
    try:
        sim.work_area = sim.scene.work_area
        wall = sim.work_cells
        for s in plan.stations:
            sim.work_area = s.area
            count += sim.work_cells
    finally:
        sim.work_area = keep
    return {
        "wall": wall,
        "reachable": count > 0,
        "interiors": count == 1,
        "bands": count > 1,
        "stranded": wall & (count == 0),
        "outside": ~wall,
    }


def station_regions(sim: Simulator, plan: StationPlan) -> Dict[int, npt.NDArray[np.bool_]]:
    """The wall's reachable cells shared out among the stations (index in the plan's
    ``stations``: its mask): each cell to the nearest station centre of those that
    reach it, so a seam band is split down its middle. The regions the plaster's
    balance is kept over: a blade seldom carries plaster from one station to the next."""
    keep = sim.work_area
    em = sim.elevation_map()
    xs = em.origin[0] + (np.arange(em.shape[1]) + 0.5) * em.resolution
    ys = em.origin[1] + (np.arange(em.shape[0]) + 0.5) * em.resolution
    best = np.full(em.shape, np.inf)
    owner = np.full(em.shape, -1)
    try:
        for k, st in enumerate(plan.stations):
            sim.work_area = st.area
            cx, cy = (st.area[0] + st.area[2]) / 2, (st.area[1] + st.area[3]) / 2
            d = np.hypot(xs[None, :] - cx, ys[:, None] - cy)
            take = sim.work_cells & (d < best)
            best[take], owner[take] = d[take], k
    finally:
        sim.work_area = keep
    return {k: owner == k for k in range(len(plan.stations)) if (owner == k).any()}


@dataclass(frozen=True)
class WallLedger:
    """Where the plaster went, m³: ``initial`` (on the map at the start) + ``added``
    (the operator's top-ups) = ``reached`` (in cells some station reaches) +
    ``stranded`` (on the wall, in cells none reaches) + ``outside`` (on the map beyond
    the wall's edges: lost to the wall) + ``trowel`` (on the blade at the end) +
    ``lost`` (spilled off the blade or off the map; in the simulated real world also
    the fill that fell off) + ``recovered`` (the blade emptied into the bucket, for
    reuse); ``balance`` is what that misses (float rounding)."""

    initial: float
    reached: float
    stranded: float
    outside: float
    trowel: float
    lost: float
    added: float = 0.0
    recovered: float = 0.0

    @property
    def balance(self) -> float:
        return (
            self.initial
            + self.added
            - (self.reached + self.stranded + self.outside + self.trowel + self.lost + self.recovered)
        )

    @property
    def stranded_share(self) -> float:
        return self.stranded / self.initial if self.initial > 0 else 0.0

    def to_json(self) -> Dict[str, Any]:
        out: Dict[str, Any] = {k: v * 1e6 for k, v in asdict(self).items()}
        return {**out, "units": "cm3", "stranded_share": self.stranded_share}


@dataclass(frozen=True)
class Visit:
    """One station visit: the station (its index in the plan's ``stations``; pictures
    and printouts number stations in the plan's order), which visit of it, the actions used and their
    distance (m), the planner's time (s), the station's area's true metrics after it
    (their ``trowel_distance`` is the simulator's, 0 in the simulated real world, where
    the window's world trowels: ``distance`` is the visit's), where the base stood (its
    placement error) and what registration left of it."""

    station: int
    visit: int
    actions: int
    distance: float
    plan_seconds: float
    metrics: Metrics
    placement: Placement
    registration: Registration
    sweeps: List[Tuple[float, float, float, float]] = field(repr=False, default_factory=list)

    def to_json(self) -> Dict[str, Any]:
        return {
            "station": self.station,
            "visit": self.visit,
            "actions": self.actions,
            "distance_m": self.distance,
            "plan_seconds": self.plan_seconds,
            series_key("true"): self.metrics.as_dict(),
            "placement": self.placement.to_json(),
            "registration": self.registration.to_json(),
            "sweeps": [list(s) for s in self.sweeps],
        }


@dataclass(frozen=True)
class WallRun:
    """A planner's whole wall: its visits, the budget (actions) and what it used, the
    regions' metrics (see :func:`regions`), the ledger and the time model's breakdown
    (seconds: ``sweeps``, ``planning``, ``stations``: base moves, settling,
    registration and first captures)."""

    planner: str
    budget: int
    visits: List[Visit]
    regions: Dict[str, Region]
    ledger: WallLedger
    seconds: Dict[str, float]
    time_model: TimeModel
    simulator: Simulator = field(repr=False)
    #: In the simulated real world: the survey's target error (mm), its map's RMSE
    #: against the wall (mm) and the share of the wall it saw.
    survey: Dict[str, float] = field(default_factory=dict)
    #: The wall after each visit (with ``snapshots``), for the pictures.
    states: List[ElevationMap] = field(repr=False, default_factory=list)
    #: Each pause for the operator: when (``"start"``, ``"after the first pass"``),
    #: the regions' needs as measured then (:meth:`plastr.real.material.Need.to_json`) and
    #: what was added to each (cm³).
    top_ups: List[Dict[str, Any]] = field(default_factory=list)
    #: How often the blade was emptied into the bucket.
    emptied: int = 0
    #: Each station's region at the end, as it truly is (:meth:`plastr.real.material.Need.to_json`):
    #: what is still missing, held over the plane beyond the tolerance (``high``), surplus.
    left: List[Dict[str, Any]] = field(default_factory=list)
    #: The operator's picture of each pause that asked for plaster (with ``snapshots``):
    #: (when, PNG), :func:`plastr.experiments.report.needs_figure`.
    top_up_pictures: List[Tuple[str, bytes]] = field(repr=False, default_factory=list)

    @property
    def actions(self) -> int:
        return sum(v.actions for v in self.visits)

    @property
    def distance(self) -> float:
        return sum(v.distance for v in self.visits)

    @property
    def minutes_per_m2(self) -> float:
        """The time model's total over the reached area."""
        return sum(self.seconds.values()) / 60 / self.regions["reachable"].area

    def to_json(self) -> Dict[str, Any]:
        return {
            "planner": self.planner,
            "budget": self.budget,
            "actions": self.actions,
            "distance_m": self.distance,
            "minutes_per_m2": self.minutes_per_m2,
            "seconds": dict(self.seconds),
            "time_model": self.time_model.to_json(),
            "survey": dict(self.survey),
            "regions": {k: r.to_json() for k, r in self.regions.items()},
            "ledger": self.ledger.to_json(),
            "top_ups": list(self.top_ups),
            "emptied": self.emptied,
            "left": list(self.left),
            "visits": [v.to_json() for v in self.visits],
        }


#: The robot loop's safety envelope as the cell has it by default.
_CELL_ENVELOPE = Envelope()


def station_plan(
    wall: Sequence[float],
    base: Optional[Base] = None,
    overlap: float = OVERLAP,
    trowel: Optional[Any] = None,
    envelope: Optional[Envelope] = _CELL_ENVELOPE,
) -> StationPlan:
    """The stations of the simulated cell's UR10 (its trowel tool, the cell's default)
    covering ``wall`` ((x0, y0, x1, y1), map) from ``base`` (default
    :class:`plastr.wall.stations.Base`), with seam bands of ``overlap`` m, within the robot
    loop's safety ``envelope`` (default: the cell's; None: the arm's reach alone)
    (:func:`plastr.wall.stations.reach`, :func:`plastr.wall.stations.plan_stations`)."""
    base = base or Base()
    return plan_stations(wall, reach(Robot.ur10(trowel_tool()), base, trowel, envelope), base, overlap)


def _budget(area: float, actions_per_m2: float) -> int:
    return max(1, round(actions_per_m2 * area))


class _Landed:
    """A simulated real world whose sweeps land where the station's registration error
    puts them (the loop plans in the map frame it believes)."""

    def __init__(self, world: World, registration: Registration) -> None:
        self._world, self._registration = world, registration

    def sweep(self, start: Sequence[float], goal: Sequence[float]) -> Any:
        a, b = self._registration.executed(start, goal)
        return self._world.sweep(a, b)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._world, name)


class _Truth:
    """The whole wall the stations trowel: the simulator itself (Algorithm 1, or a
    model), or with ``world`` a simulated real world per station on the window of the
    wall the station can touch, its result written back into the whole wall (the
    simulator then holds the truth, observed). A station's world is planned through
    the closed loop (:func:`plastr.real.closed_loop.closed_loop`: the imperfect-world planner, with
    ``loop``), seeing the wall only through its camera."""

    def __init__(self, scene: Scene, model: Optional[Model], world: Optional[WorldSpec], loop: Optional[Loop]) -> None:
        self.scene, self.world, self.loop = scene, world, loop or Loop()
        self.model = model
        self.sim = Simulator(scene, model=None if world is not None else model)
        self.target: Optional[float] = None  # the target the planners plan for (the survey's)
        self.survey: Dict[str, float] = {}
        self.lost = 0.0  # the worlds' plaster lost (spilled, fallen off), m³
        self.trowel = 0.0  # left on the blade at the end of a station visit, m³
        self.recovered = 0.0  # emptied into the bucket, m³
        self.emptied = 0  # times the blade was emptied

    def _empty(self, empty: Callable[[], float]) -> None:
        load = empty()
        if load > 0:
            self.recovered += load
            self.emptied += 1

    def needs(self, parts: Dict[str, npt.NDArray[np.bool_]], areas: Dict[str, Rect], seed: int) -> List[_material.Need]:
        """The regions' needs as the run knows the wall: in simulation the wall itself;
        in the simulated real world each region as its own station's camera sees it now
        (``areas``: each region's station area), against the survey's target. A
        camera's calibration error (its tilt) has no mean over the area it looks at,
        where a map merged from every station's scan carries each scan's edge errors
        into its neighbours' regions (on the refitted world's walls 10 mm of mean per
        station: plaster asked where none was lacking)."""
        if self.world is None:
            return _material.needs(self.sim, parts)
        assert self.target is not None, "surveyed first"
        w = World(self._now(), spec=self.world, seed=seed)
        rows: List[_material.Need] = []
        for name, mask in parts.items():
            got, covered = w.measure_seen(1, camera_pose=_camera(areas[name]))
            own = Simulator(Scene.with_target(got, self.scene.work_area, self.scene.trowel, self.target))
            seen_cells = mask & covered
            rows += _material.needs(own, {name: seen_cells if seen_cells.any() else mask})
        return rows

    def picture_wall(self, plan: StationPlan, seed: int) -> Simulator:
        """The wall to draw the operator's picture on (its work area the whole wall's):
        in simulation the wall itself, in the simulated real world the merged survey."""
        if self.world is None:
            seen = self.sim.copy()
            seen.work_area = self.scene.work_area
            return seen
        assert self.target is not None, "surveyed first"
        merged = self._scan(plan, seed)
        return Simulator(Scene.with_target(merged, self.scene.work_area, self.scene.trowel, self.target))

    def top_up(self, need: _material.Need, seed: int) -> float:
        """The operator adds what ``need`` lacks on its region's low cells of the wall."""
        return self.sim.top_up(need.mask, need.missing, seed=seed)

    def visit(
        self,
        agent: Any,
        area: Tuple[float, float, float, float],
        actions: int,
        registration: Registration,
        seed: int,
        region: Optional[npt.NDArray[np.bool_]] = None,
    ) -> Tuple[List[Any], float, Metrics, bool, float]:
        """One station visit of at most ``actions`` sweeps: the sweeps' results, the
        planning time, the station area's true metrics after it, whether the station
        is done as far as the planner knows (it said finished, or the loop's stop rule
        ended it), and the completed area the planner saw after it (in simulation the
        truth, in the real world its last measurement). With ``region`` (the station's
        cells) the blade is emptied into the bucket after a sweep whenever the core's
        rule says so (``Simulator.empties_blade``: the robot loop's too); in the
        simulated real world, what the blade holds when the visit ends."""
        sim = self.sim
        sim.work_area = area
        if self.world is None:

            def execute(s: Sweep) -> Any:
                a, b = registration.executed(s.start, s.goal)
                r = sim.sweep(a, b)
                if region is not None and sim.empties_blade(region):
                    self._empty(sim.empty_blade)
                return r

            ep = play(agent, sim, actions, execute, sim.metrics)
            done = sim.metrics()
            return ep.results, ep.plan_seconds, done, ep.actions_used < actions, done.completed_area
        window = _window(sim, area, self.scene.trowel)
        w = World(_scene(sim, window, area), spec=self.world, seed=seed, camera_pose=_camera(area))
        before = w.ledger()
        landed = _Landed(w, registration)
        ep = closed_loop(landed, agent, actions, model=self.model, loop=self.loop, target=self.target, work_area=area)  # type: ignore[arg-type]
        if region is not None:
            self._empty(w.empty_blade)
        after = w.ledger()
        self.lost += after.spilled - before.spilled  # spilled, fill that fell off included
        self.trowel += after.buffer
        _write_back(sim, window, w.elevation)
        seen = ep.measured_metrics[-1].completed_area if ep.measured_metrics else math.nan
        return ep.results, ep.plan_seconds, sim.metrics(), ep.actions_used < actions, seen

    def survey_wall(self, plan: StationPlan, seed: int) -> None:
        """Before the first station: every station's camera scans the wall, the scans
        merged into one map (:func:`plastr.sensing.merge_scans`) whose eq. 3 target
        every station then plans for, so the seams meet on the wall as measured."""
        merged = self._merged(plan, seed, self.scene)
        self.target = Scene(merged.elevation_map, self.scene.work_area, self.scene.trowel, self.scene.nu).target_height
        em = self.scene.elevation_map
        seen = merged.covered
        error = merged.heights[seen] - em.data[seen]
        self.survey = {
            "target_error_mm": (self.target - self.scene.target_height) * 1e3,
            "rmse_mm": float(np.sqrt(np.mean(error**2))) * 1e3,
            "covered": float(seen.mean()),
        }

    def _merged(self, plan: StationPlan, seed: int, scene: Scene) -> Any:
        """Every station's camera scans the wall ``scene`` holds, merged into one map."""
        assert self.world is not None
        w = World(scene, spec=self.world, seed=seed)
        scans = [
            Scan(pose=_camera(s.area), depth=median_depth(w.sense(1, camera_pose=_camera(s.area))), camera=w.camera)
            for s in plan.stations
        ]
        em = self.scene.elevation_map
        return merge_scans(scans, em.resolution, em.origin, em.shape)

    def _now(self) -> Scene:
        """The wall as it is now, with the whole wall's target."""
        em, target = self.sim.elevation_map(), self.sim.target_height
        return Scene.with_target(em, self.scene.work_area, self.scene.trowel, target)

    def _scan(self, plan: StationPlan, seed: int) -> ElevationMap:
        """The wall as it is now, as the stations' cameras see it, merged."""
        out: ElevationMap = self._merged(plan, seed, self._now()).elevation_map
        return out

    def finished(self, agent: Any, area: Tuple[float, float, float, float]) -> bool:
        """Whether the planner calls the station finished, on the wall as the truth
        has it (the world path re-measures it on its next visit anyway)."""
        self.sim.work_area = area
        return bool(agent.finished(self.sim))


def trowel_wall(
    scene: Scene,
    plan: StationPlan,
    planner: str = "plastr",
    seed: int = 0,
    threads: Optional[int] = None,
    actions_per_m2: float = ACTIONS_PER_M2,
    model: Optional[Model] = None,
    world: Optional[WorldSpec] = None,
    loop: Optional[Loop] = None,
    base: Optional[Any] = None,
    time_model: Optional[TimeModel] = None,
    progress: Optional[Callable[[Visit], None]] = None,
    snapshots: bool = False,
    top_ups: bool = False,
    recover: bool = False,
) -> WallRun:
    """``planner`` (a name of :data:`plastr.PLANNERS`) trowels the whole wall
    ``scene`` station by station as ``plan`` orders them (see the module): in the
    simulator under ``model`` (None: Algorithm 1), or with ``world`` (a
    :class:`plastr.real.world.WorldSpec`) in that simulated real world through the closed
    loop ``loop`` (None: the loop the planner was made for, as in experiments: the
    paper's ``Loop.plain()`` for the baselines and PLASTR's presets, ``Loop()`` for
    ``plastr``), planning under ``model``. ``base``: what places
    the base at each station (default :class:`plastr.wall.stations.SimulatedBase` with
    ``seed``, whose placement errors the stations' re-registration then measures);
    ``progress(visit)`` is told of every station visit as it ends; ``snapshots`` keeps
    the wall after every visit (:attr:`WallRun.states`).

    ``top_ups``: the run pauses for the operator (simulated: :class:`plastr.real.material.SimulatedOperator`
    on the wall, the core's spread) before the first station and again after the first
    pass while budget is left; each time every station whose region
    (:func:`station_regions`) lacks plaster no sweep can bring
    (:attr:`plastr.real.material.Need.missing`, at least :data:`plastr.real.material.MIN_TOP_UP`), as
    the run knows the wall (in the simulated real world: each station's own camera scan), gets it, and
    a station topped up after the first pass is revisited. ``recover``: the blade is
    emptied into the bucket whenever the station's region holds its loss allowance
    (:data:`plastr.real.material.LOSS_ALLOWANCE`) without
    its load (in the simulated real world: when each visit ends), recovered, not lost.
    Both are counted in the ledger and the time model (:attr:`TimeModel.top_up`,
    :attr:`TimeModel.bucket`)."""
    if not isinstance(scene, Scene):
        raise InvalidTypeError(f"scene must be a plastr.Scene, got {type(scene).__name__}")
    if not isinstance(plan, StationPlan):
        raise InvalidTypeError(f"plan must be a plastr.wall.stations.StationPlan, got {type(plan).__name__}")
    if world is not None and not isinstance(world, WorldSpec):
        raise InvalidTypeError(f"world must be a plastr.real.world.WorldSpec, got {type(world).__name__}")
    if not np.allclose(plan.wall, scene.work_area, rtol=0.0, atol=1e-9):
        raise InvalidValueError(
            f"plan is for the wall {plan.wall}, not this scene's wall (work area) {scene.work_area}"
        )
    actions_per_m2 = _args.real(actions_per_m2, "actions_per_m2", positive=True)
    time_model = time_model or TimeModel()
    base = base if base is not None else SimulatedBase(seed, plan.base.placement_error)
    if loop is None:  # each planner in the loop it was made for, as experiments run them
        loop = Loop.plain() if PlannerName(planner).paper_loop else Loop()
    truth = _Truth(scene, model, world, loop)
    if world is not None:
        truth.survey_wall(plan, _mix(seed, 1 << 20))
    masks = regions(truth.sim, plan)
    initial = truth.sim.ledger().total
    parts = station_regions(truth.sim, plan)
    named = {f"station {plan.order.index(k) + 1}": m for k, m in parts.items()}
    station_of = {f"station {plan.order.index(k) + 1}": k for k in parts}
    areas = {name: plan.stations[k].area for name, k in station_of.items()}
    pauses: List[Dict[str, Any]] = []
    pictures: List[Tuple[str, bytes]] = []
    added = 0.0
    agent = make_planner(planner, seed, threads)
    finished = getattr(agent, "finished", None)
    budgets = [_budget(_area(s.area), actions_per_m2) for s in plan.stations]
    budget = sum(budgets)
    visits: List[Visit] = []
    states: List[ElevationMap] = []
    seconds = {"sweeps": 0.0, "planning": 0.0, "stations": 0.0, "top_ups": 0.0, "bucket": 0.0}
    where: Optional[Tuple[float, float]] = None
    left = budget
    done = [False] * len(plan.stations)
    stuck = [False] * len(plan.stations)
    completed = [-math.inf] * len(plan.stations)  # as the planner saw it after its last visit

    def visit(k: int) -> None:
        nonlocal where, left
        station = plan.stations[k]
        seconds["stations"] += time_model.move_seconds(plan.base, where, station.position)
        where = station.position
        placement = base.move_to(station)
        n = sum(1 for x in visits if x.station == k)
        registration = register_station(placement, station, plan.base, seed=_mix(seed, k, n))
        actions = min(budgets[k], left)
        region = parts[k] if recover and k in parts else None
        results, planning, metrics, ended, seen = truth.visit(
            agent, station.area, actions, registration, _mix(seed, k, n, 1), region
        )
        left -= len(results)
        seconds["planning"] += planning
        seconds["sweeps"] += sum(time_model.sweep_seconds(r.length) for r in results)
        # a revisit that the planner saw gain nothing will not gain on the next either
        stuck[k] = n > 0 and not seen > completed[k]
        done[k] = ended or finished is None
        completed[k] = seen
        v = Visit(
            station=k,
            visit=n + 1,
            actions=len(results),
            distance=math.fsum(r.length for r in results),
            plan_seconds=planning,
            metrics=metrics,
            placement=placement,
            registration=registration,
            sweeps=[(*r.start, *r.goal) for r in results],
        )
        visits.append(v)
        if snapshots:
            states.append(truth.sim.elevation_map())
        if progress is not None:
            progress(v)

    def pause(when: str, salt: int) -> List[int]:
        """The operator tops up every station lacking plaster; the stations topped up."""
        nonlocal added
        rows = truth.needs(named, areas, _mix(seed, 1 << 21, salt))
        ask = _material.asked(rows)
        if snapshots and ask:
            seen = truth.picture_wall(plan, _mix(seed, 1 << 21, salt))
            pictures.append(
                (when, needs_figure(seen, rows, f"{getattr(agent, 'name', planner)}: plaster to add, {when}"))
            )
        got = {}
        for i, n in enumerate(ask):
            got[n.name] = truth.top_up(n, _mix(seed, 1 << 22, salt, i))
        added += sum(got.values())
        seconds["top_ups"] += time_model.top_up * len(ask)
        pauses.append(
            {"when": when, "needs": [n.to_json() for n in rows], "added_cm3": {k: v * 1e6 for k, v in got.items()}}
        )
        return [station_of[name] for name, v in got.items() if v > 0]

    if top_ups:
        pause("start", 0)
    for k in plan.order:
        visit(k)
    if top_ups and left > 0:
        for k in pause("after the first pass", 1):
            done[k] = stuck[k] = False
    # revisits, while budget lasts: of the stations its planner does not call finished,
    # the one with the most area left to finish (then the nearest)
    while left > 0 and finished is not None:
        visited = [sum(v.station == k for v in visits) for k in range(len(plan.stations))]
        if world is None:  # a later neighbour may have undone a finished station's seam
            done = [d and truth.finished(agent, plan.stations[k].area) for k, d in enumerate(done)]
        todo = [k for k in plan.order if not (done[k] or stuck[k]) and visited[k] < MAX_VISITS]
        if not todo:
            break
        here = where or plan.stations[plan.order[0]].position

        def rank(j: int, here: Tuple[float, float] = here) -> Tuple[float, float]:
            return (
                -(1 - completed[j]) * _area(plan.stations[j].area),
                plan.base.travel_seconds(here, plan.stations[j].position),
            )

        visit(min(todo, key=rank))

    sim = truth.sim
    measured = {
        name: Region(_cells(m) * _cell_area(scene), sim.metrics_in(m) if m.any() else None) for name, m in masks.items()
    }
    led = sim.ledger()
    ledger = WallLedger(
        initial=initial,
        reached=sim.volume_in(masks["reachable"]),
        stranded=sim.volume_in(masks["stranded"]),
        outside=sim.volume_in(masks["outside"]),
        trowel=led.buffer if world is None else truth.trowel,
        lost=led.spilled if world is None else truth.lost,
        added=added,
        recovered=truth.recovered,
    )
    seconds["bucket"] = time_model.bucket * truth.emptied
    end = sim.copy()
    end.work_area = scene.work_area
    remaining = [n.to_json() for n in _material.needs(end, named)] if named else []
    return WallRun(
        planner=getattr(agent, "name", planner),
        budget=budget,
        visits=visits,
        regions=measured,
        ledger=ledger,
        seconds=seconds,
        time_model=time_model,
        simulator=sim,
        survey=truth.survey,
        states=states,
        top_ups=pauses,
        emptied=truth.emptied,
        top_up_pictures=pictures,
        left=remaining,
    )


def _camera(area: Sequence[float]) -> npt.NDArray[np.float64]:
    """The station camera's pose in the map: straight out from the area's centre, far
    enough that the simulated world's camera (:data:`plastr.real.world.KINECT_NFOV`) sees the
    whole area with 5 % to spare, and no nearer than the single-area world's 0.9 m."""
    x0, y0, x1, y1 = area
    c = KINECT_NFOV
    need = max((x1 - x0) / 2 * c.fx / (c.width / 2), (y1 - y0) / 2 * c.fy / (c.height / 2))
    return looking_at(((x0 + x1) / 2, (y0 + y1) / 2), max(WORLD_CAMERA_DISTANCE, 1.05 * need))


def _mix(*parts: int) -> int:
    """A seed for one part of a run (a station's visit, its world), stable across runs."""
    h = 0
    for p in parts:
        h = (h * 1_000_003 + int(p)) % (1 << 63)
    return h


def _window(sim: Simulator, area: Tuple[float, float, float, float], trowel: Any) -> Tuple[slice, slice]:
    """The rows and columns of the map a station working ``area`` can touch: the area
    and a blade's length around it (a sweep's ends lie in the area, its blade reaches
    half a length past them, edge spill a bin further)."""
    e = sim.elevation_map()
    x0, y0, x1, y1 = e.extent
    m = max(trowel.length, trowel.width)
    keep = sim.work_area
    try:
        sim.work_area = (max(x0, area[0] - m), max(y0, area[1] - m), min(x1, area[2] + m), min(y1, area[3] + m))
        cells = sim.work_cells
    finally:
        sim.work_area = keep
    rows, cols = np.flatnonzero(cells.any(axis=1)), np.flatnonzero(cells.any(axis=0))
    return slice(int(rows[0]), int(rows[-1]) + 1), slice(int(cols[0]), int(cols[-1]) + 1)


def _scene(sim: Simulator, window: Tuple[slice, slice], area: Tuple[float, float, float, float]) -> Scene:
    """The window of the wall as it is now, as a scene whose work area is the wall's
    part in it (what a station pushes past its own area but not off the wall stays on
    the wall) and whose target plane is the whole wall's."""
    e = sim.elevation_map()
    r, c = window
    ox, oy = e.origin
    sub = ElevationMap(e.data[r, c], e.resolution, (ox + c.start * e.resolution, oy + r.start * e.resolution))
    a, w = sub.extent, sim.scene.work_area
    part = (max(a[0], w[0]), max(a[1], w[1]), min(a[2], w[2]), min(a[3], w[3]))
    return Scene.with_target(sub, part, sim.scene.trowel, sim.target_height)


def _write_back(sim: Simulator, window: Tuple[slice, slice], data: npt.NDArray[np.float64]) -> None:
    e = sim.elevation_map()
    whole = e.data
    whole[window] = data
    sim.observe(ElevationMap(whole, e.resolution, e.origin))


def _area(r: Sequence[float]) -> float:
    return (r[2] - r[0]) * (r[3] - r[1])


def _cells(mask: npt.NDArray[np.bool_]) -> int:
    return int(mask.sum())


def _cell_area(scene: Scene) -> float:
    return float(scene.elevation_map.resolution**2)


def table(runs: Sequence[WallRun]) -> str:
    """The runs side by side (markdown): completed area over the reachable cells, the
    whole wall, the interiors and the seam bands, their RMSE, where the plaster went
    (lost, added by the operator, recovered in the bucket),
    distance, actions, and the time model's minutes per m²."""
    head = (
        "| planner | reachable completed | wall completed | interiors / bands completed | interiors / bands RMSE mm "
        "| stranded | lost cm³ | added cm³ | recovered cm³ | distance m | actions (budget) | plan s/action | min/m² |"
    )
    lines = [head, "|" + "---|" * 13]

    def done(r: WallRun, k: str) -> str:
        m = r.regions[k].metrics
        return f"{m.completed_area:.4f}" if m is not None else "—"

    def rmse(r: WallRun, k: str) -> str:
        m = r.regions[k].metrics
        return f"{m.rmse * 1e3:.3f}" if m is not None else "—"

    for r in runs:
        per = r.seconds["planning"] / max(r.actions, 1)
        lines.append(
            f"| {r.planner} | {done(r, 'reachable')} | {done(r, 'wall')} | {done(r, 'interiors')} / {done(r, 'bands')} "
            f"| {rmse(r, 'interiors')} / {rmse(r, 'bands')} | {r.ledger.stranded_share:.2%} "
            f"| {r.ledger.lost * 1e6:.1f} | {r.ledger.added * 1e6:.1f} | {r.ledger.recovered * 1e6:.1f} "
            f"| {r.distance:.2f} | {r.actions} ({r.budget}) | {per:.3f} "
            f"| {r.minutes_per_m2:.2f} |"
        )
    return "\n".join(lines) + "\n"


def _summary(scene: Scene, plan: StationPlan, runs: Sequence[WallRun]) -> List[str]:
    """A wall report's opening (markdown): what was done (the planners, the stations,
    the operator's pauses) and how well, a line per run: the share of the reachable
    cells completed (against the wall's before) and their RMSE, the actions and the
    distance, the time model's minutes per m², the plaster added and recovered."""
    from .._core import COMPLETED_TOLERANCE

    if not runs:
        return [f"No planner ran; the plan has {len(plan.stations)} stations.\n"]
    names = [r.planner for r in runs]
    who = names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]
    sim = Simulator(scene)
    reach = regions(sim, plan)["reachable"]
    was = f" ({sim.metrics_in(reach).completed_area:.1%} before)" if reach.any() else ""
    paused = " with the operator's top-ups" if any(r.top_ups for r in runs) else ""
    lines = [
        f"{who}{' each' * (len(runs) > 1)} trowelled the wall at {len(plan.stations)} stations{paused} "
        f"(base path {plan.path_length:.2f} m). "
        f"Completed: the share of the {runs[0].regions['reachable'].area:.2f} m² the stations reach that is within "
        f"{COMPLETED_TOLERANCE * 1e3:g} mm of the target{was}.\n"
    ]
    for r in runs:
        m = r.regions["reachable"].metrics
        done = f"{m.completed_area:.1%} completed, RMSE {m.rmse * 1e3:.2f} mm" if m is not None else "nothing reached"
        plaster = ""
        if r.ledger.added > 0:
            plaster += f"; the operator added {r.ledger.added * 1e6:.0f} cm³"
        if r.ledger.recovered > 0:
            plaster += f"; {r.ledger.recovered * 1e6:.0f} cm³ recovered in the bucket"
        lines.append(
            f"- **{r.planner}**: {done}; {r.actions} actions of {r.budget}, {r.distance:.1f} m trowelled, "
            f"{r.minutes_per_m2:.2f} min/m²{plaster}."
        )
    lines[-1] += "\n"
    return lines


def _counted(plan: StationPlan) -> List[str]:
    """The reasoning behind the plan's station count (markdown), for after the results."""
    how = plan.fewest_how.rstrip()
    how += "" if how.endswith(".") else "."  # a plan of before says it in one clause
    return [
        "## How the stations were counted\n",
        f"The plan has {len(plan.stations)} stations, with a {plan.overlap:g} m seam band between neighbours. "
        f"No fewer than {plan.fewest} can cover the wall: {how} "
        f"Cells no station reaches: {plan.unreachable_area:.3f} m².\n",
    ]


def write_report(
    out: Path, scene: Scene, plan: StationPlan, runs: Sequence[WallRun], pictures: bool = True, title: str = "wall"
) -> List[str]:
    """Writes a wall's report into ``out``: ``stations.json`` (the plan),
    ``wall-<planner>.json`` (each run), ``report.md`` (first what was done and how well,
    a line per run; then the table, how the stations were counted, the time model, and
    each pause for the operator's plaster: what each station got), and with
    ``pictures`` ``stations.png`` (the plan on the wall as it was), ``before.png``,
    ``after-<planner>.png``, ``top-up-<planner>-<when>.png`` (where to add how much, at
    each pause that asked) and ``<planner>/station-NN.png`` (the wall after each
    station visit, that station's sweeps drawn), and where ``rosbags`` is installed
    ``bag-<planner>/`` (a ROS 2 bag: :func:`wall_events`).
    Returns the names written."""
    from ..experiments.report import wall_figure

    out.mkdir(parents=True, exist_ok=True)
    written: List[str] = []

    def put(name: str, data: bytes) -> None:
        (out / name).parent.mkdir(parents=True, exist_ok=True)
        atomic_write(out / name, data)
        written.append(name)

    put("stations.json", (json.dumps(plan.to_json(), indent=1) + "\n").encode())
    for r in runs:
        put(f"wall-{_safe(r.planner)}.json", (json.dumps(r.to_json()) + "\n").encode())
    tm = runs[0].time_model if runs else TimeModel()
    text = [f"# {title}\n", *_summary(scene, plan, runs), table(runs), *_counted(plan)]
    text.append(
        f"Budget: {ACTIONS_PER_M2:.2f} actions per m² of station area (the paper's 20 per 0.6 m²). "
        f"Time model (s, m/s): {json.dumps(tm.to_json())}; base: {json.dumps(plan.base.to_json())}.\n"
    )
    for r in runs:
        for pause in r.top_ups:
            got = pause["added_cm3"]
            where = ", ".join(f"{k} {v:.0f} cm³" for k, v in got.items()) if got else "no station lacked any"
            text.append(f"{r.planner}, plaster added by the operator ({pause['when']}): {where}.\n")
        if r.emptied:
            text.append(
                f"{r.planner}: blade emptied into the bucket {r.emptied} times, "
                f"{r.ledger.recovered * 1e6:.0f} cm³ recovered.\n"
            )
    put("report.md", "\n".join(text).encode())
    from ..robot import bag

    for r in runs:  # each run as a ROS 2 bag, where rosbags is installed
        folder = out / f"bag-{_safe(r.planner)}"
        try:
            if folder.exists():
                import shutil

                shutil.rmtree(folder)
            bag.write_events(folder, wall_events(r, scene))
            written.append(folder.name + "/")
        except MissingExtraError:
            break
    if not pictures:
        return written
    areas = [(str(i + 1), plan.stations[k].area) for i, k in enumerate(plan.order)]
    path = [plan.stations[k].position for k in plan.order]
    em, h = scene.elevation_map, scene.target_height
    scale = min(1.0, 1200 / max(em.shape))
    whole = (*em.origin, em.origin[0] + em.shape[1] * em.resolution, em.origin[1] + em.shape[0] * em.resolution)
    put("stations.png", wall_figure(em, h, whole, [], f"{title}: stations in order, base path", areas, scale, path))
    put("before.png", wall_figure(em, h, whole, [], f"{title} before", areas, scale))
    for r in runs:
        p = _safe(r.planner)
        put(
            f"after-{p}.png",
            wall_figure(r.simulator.elevation_map(), h, whole, [], f"{r.planner}: after", areas, scale),
        )
        for when, png in r.top_up_pictures:
            put(f"top-up-{p}-{_safe(when)}.png", png)
        for i, (v, state) in enumerate(zip(r.visits, r.states)):
            label = f"{r.planner}: station {plan.order.index(v.station) + 1}, visit {v.visit} ({v.actions} sweeps)"
            sweeps = [Sweep(s[:2], s[2:]) for s in v.sweeps]
            put(
                f"{p}/station-{i + 1:02d}.png",
                wall_figure(state, h, plan.stations[v.station].area, sweeps, label, areas, scale),
            )
    return written


def wall_events(run: WallRun, scene: Scene) -> List[Tuple[str, int, Any]]:
    """A wall run as a bag's events (:func:`plastr.robot.bag.write_events`): each visit's
    sweeps as planned and as they landed (the station's registration error), the wall
    after the visit (with ``snapshots``) and the station area's true metrics (named as
    everywhere: ``true_rmse``), on the time model's clock (each sweep's seconds; the
    base's moves are not drawn)."""
    from ..robot.bag import map_event

    ns = 1_000_000_000
    target = scene.target_height
    sim = Simulator(scene)
    work = sim.work_cells
    events: List[Tuple[str, int, Any]] = [
        ("map", 0, map_event(scene.elevation_map, target, work)),
        ("metrics", 0, {"station": -1.0, **named("true", sim.metrics())}),
    ]
    t = 0.0
    k = 0
    for i, v in enumerate(run.visits):
        for s in v.sweeps:
            a, b = (s[0], s[1]), (s[2], s[3])
            events.append(("planned", round(t * ns), (k, a, b, target)))
            t += run.time_model.sweep_seconds(math.hypot(b[0] - a[0], b[1] - a[1]))
            got = v.registration.executed(a, b)
            events.append(("executed", round(t * ns), (k, got[0], got[1], target)))
            k += 1
        if i < len(run.states):
            events.append(("map", round(t * ns), map_event(run.states[i], target, work)))
        events.append(("metrics", round(t * ns), {"station": float(v.station), **named("true", v.metrics)}))
    return events


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in name)
