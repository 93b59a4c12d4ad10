"""A simulated real world, and the closed loop that senses it, plans and executes.

The paper's real-world runs lose performance to the gap between its simulator and the
plaster. :class:`World` plays that gap out in simulation: the planner's model is
Algorithm 1 with the scene's trowel, while the world runs Algorithm 1 with a trowel the
planner does not know (``b`` 1.5 × larger by default, so other accumulation and
deposition thresholds), spills plaster sideways at the trowel's edges, and lets some
deposits fall off (see ``rust/world.rs``). The planner never sees the world's state:
it sees depth images from a simulated Azure Kinect (NFOV unbinned, about 1 mm of depth
noise, millimetre quantisation, dropped pixels) looking at the wall from 0.9 m,
ingested by :func:`plastr.sensing.depth_to_elevation`.

:func:`run_closed_loop` is the loop of the paper: sense, ingest, plan on the measured
map (the trowel buffer is the model's own prediction, it cannot be measured), execute
in the world, sense again. Metrics are the world's true state against the true target.
"""

from __future__ import annotations

from typing import Any, Callable, Dict, List, Optional, Sequence

import numpy as np
import numpy.typing as npt

from . import _core
from ._core import ElevationMap, Ledger, Metrics, Model, Simulator, Sweep, SweepResult, Trowel
from .episode import Episode, play
from .errors import InvalidTypeError, InvalidValueError
from .planners import Planner
from .scene import Scene
from .sensing import CameraModel, depth_to_elevation, looking_at, median_depth

__all__ = ["World", "Loop", "KINECT_NFOV", "run_closed_loop"]

#: A nominal Azure Kinect depth camera in NFOV unbinned mode (640 × 576, 75° × 65°),
#: with mild Brown–Conrady distortion of the size a device's calibration shows.
KINECT_NFOV = CameraModel(504.0, 504.2, 321.3, 288.9, 640, 576, [0.05, -0.02, 0.0005, -0.0003, 0.001])


class World:
    """The real wall, simulated: ``sweep`` executes, ``sense`` returns depth frames as
    a Kinect would (uint16 millimetres, 0 invalid).

    ``surface``: "vertical" (default) or "horizontal", which sets the effects below to
    that surface's preset (``rust/world.rs``; each preset's one-step gap matches its row
    of the paper's Table I); any effect given replaces its preset value.
    ``edge_spill``: fraction of the plaster scraped within a bin of the trowel's edges
    that escapes sideways; ``adhesion_failure``: probability that a filled cell does not
    hold; ``residue``: fraction of a scraped cell's excess the blade rides over and
    leaves; ``smear``: fraction of a swept cell's deficit smeared into it where the
    model's threshold would leave it; ``roughness``: standard deviation of the finish a
    worked cell is left with (m). ``trowel``: the world's own trowel (default: the
    scene's with ``b`` × 1.5). ``noise``, ``quantum``, ``dropout``: the camera's depth
    noise (m), quantisation (m) and fraction of dropped pixels."""

    def __init__(
        self,
        scene: Scene,
        surface: str = "vertical",
        edge_spill: Optional[float] = None,
        adhesion_failure: Optional[float] = None,
        residue: Optional[float] = None,
        smear: Optional[float] = None,
        roughness: Optional[float] = None,
        trowel: Optional[Trowel] = None,
        camera: Optional[_core.CameraModel] = None,
        camera_pose: Optional[npt.ArrayLike] = None,
        noise: float = 0.00065,
        quantum: float = 0.001,
        dropout: float = 0.005,
        seed: Optional[int] = None,
    ) -> None:
        if not isinstance(scene, _core.Scene):
            raise InvalidTypeError(f"scene must be a plastr.Scene, got {type(scene).__name__}")
        # None: the surface's preset (rust/world.rs), which also checks what is given
        given = {
            "edge_spill": edge_spill,
            "adhesion_failure": adhesion_failure,
            "residue": residue,
            "smear": smear,
            "roughness": roughness,
            "seed": seed,
        }
        effects: Dict[str, Any] = {k: v for k, v in given.items() if v is not None}
        hidden = trowel or scene.trowel.replace(b=scene.trowel.b * 1.5)
        self.scene = scene
        self._world = _core.World(Scene(scene.elevation_map, scene.work_area, hidden, scene.nu), surface, **effects)
        x0, y0, x1, y1 = scene.work_area
        self.camera = camera or KINECT_NFOV
        self.camera_pose = np.asarray(
            camera_pose if camera_pose is not None else looking_at(((x0 + x1) / 2, (y0 + y1) / 2), 0.9), dtype=float
        )
        self.noise, self.quantum, self.dropout = noise, quantum, dropout

    def sweep(self, start: Sequence[float], goal: Sequence[float]) -> SweepResult:
        return self._world.sweep((float(start[0]), float(start[1])), (float(goal[0]), float(goal[1])))

    def sense(self, frames: int = 1) -> List[npt.NDArray[np.uint16]]:
        """``frames`` depth images of the wall as it is now (each with fresh noise)."""
        if isinstance(frames, bool) or not isinstance(frames, int):
            raise InvalidTypeError(f"frames must be an int, got {type(frames).__name__}")
        if not 1 <= frames <= 1000:
            raise InvalidValueError(f"frames must lie in 1..1000, got {frames}")
        out = []
        for _ in range(frames):
            d = self._world.render_depth(
                self.camera,
                self.camera_pose,
                sigma=self.noise,
                quantum=self.quantum,
                dropout=self.dropout,
                max_incidence=np.radians(80),
            )
            out.append(np.where(np.isfinite(d), np.round(d * 1000), 0).astype(np.uint16))
        return out

    def measure(self, frames: int = 1) -> ElevationMap:
        """The wall as the planner sees it: sensed (median over ``frames``), ingested
        onto the scene's grid."""
        em = self.scene.elevation_map
        emap, _ = depth_to_elevation(
            median_depth(self.sense(frames)), self.camera, self.camera_pose, em.resolution, em.origin, em.shape
        )
        return emap

    def metrics(self) -> Metrics:
        return self._world.metrics()

    def ledger(self) -> Ledger:
        return self._world.ledger()

    def elevation_map(self) -> ElevationMap:
        return self._world.elevation_map()

    @property
    def elevation(self) -> npt.NDArray[np.float64]:
        """The true elevation grid (a copy), as ``Simulator.elevation``."""
        out: npt.NDArray[np.float64] = self._world.elevation_map().data
        return out

    @property
    def target_height(self) -> float:
        return float(self._world.target_height)

    @property
    def lost(self) -> float:
        """Plaster that fell off the wall (failed adhesion), m³."""
        return float(self._world.lost)

    @property
    def seed(self) -> int:
        return int(self._world.seed)

    @property
    def surface(self) -> str:
        return str(self._world.surface)

    @property
    def effects(self) -> Dict[str, float]:
        """The world's effects beyond Algorithm 1, as set."""
        names = [f["name"] for f in _core.field_tables()["WorldParams"] if f["name"] != "seed"]
        return {k: float(getattr(self._world, k)) for k in names}

    @property
    def sweep_count(self) -> int:
        return int(self._world.sweep_count)


class Loop(_core.Loop):
    """How the closed loop uses its measurements; each part can be switched off for the
    ablation (``Loop.plain()``: the paper's loop, plan on each raw measurement). The
    settings, their defaults and checks are the core's (``rust/closed_loop.rs``; each
    attribute's doc says what it does); frozen, compared and pickled by value.

    - ``fusion``: the planner's map is a per-cell estimate (:class:`plastr._core.Fusion`)
      fusing the model's prediction with each measurement by their variances
      (``camera_sigma``, ``model_sigma``, ``drift_sigma``).
    - ``calibrate``: after each executed sweep, once ``calibration_min_pairs`` pairs
      are in, the model is refitted (:func:`plastr.calibration.fit`, from the current
      one) to the last ``calibration_window`` pairs, scoring at most
      ``calibration_evaluations`` models.
    - ``stop``: the episode ends when the planned sweep's predicted gain (the fall of
      Σ |G − T|·ρ² over the work area) per cell it sweeps is below ``stop_gain`` ×
      ``camera_sigma``: a change the camera sees in a cell only at that signal-to-noise
      ratio is not worth a sweep (docs/results.md has the measured trade-off).
    """

    __slots__ = ()
    PARTS = ("fusion", "calibrate", "stop")

    @classmethod
    def plain(cls) -> "Loop":
        """The paper's loop: plan on each raw measurement, the model fixed, all actions."""
        return cls(fusion=False, calibrate=False, stop=False)

    @classmethod
    def of(cls, parts: str) -> "Loop":
        """The loop with the parts named, e.g. "fusion+stop" ("plain": none), the other
        settings their defaults."""
        if not isinstance(parts, str):
            raise InvalidTypeError(f"loop parts must be text, got {type(parts).__name__}")
        names = [] if parts == "plain" else [p.strip() for p in parts.split("+")]
        unknown = [n for n in names if n not in cls.PARTS]
        if unknown or not names and parts != "plain":
            raise InvalidValueError(f"loop parts must be 'plain' or of fusion+calibrate+stop, got {parts!r}")
        return cls(**{n: n in names for n in cls.PARTS})

    @property
    def parts(self) -> str:
        """The parts switched on, e.g. "fusion+calibrate+stop" ("plain": none)."""
        on = [n for n in self.PARTS if getattr(self, n)]
        return "+".join(on) or "plain"


def run_closed_loop(
    scene: Scene,
    planner: Planner,
    actions: int = 20,
    world: Optional[World] = None,
    frames: int = 1,
    progress: Optional[Callable[[int, Metrics], None]] = None,
    model: Optional[Model] = None,
    loop: Optional[Loop] = None,
    **world_args: Any,
) -> Episode:
    """``planner`` trowels the simulated real world of ``scene`` for ``actions``
    sweeps, planning each on the wall as measured after the last one with the simulator
    under ``model`` (None: Algorithm 1; e.g. one from :func:`plastr.calibration.fit`),
    the measurements used as ``loop`` says (default :class:`Loop` ``()``: fusion,
    online calibration and the stop rule). The episode's metrics are the world's true
    ones; its ``simulator`` is the planner's belief."""
    w = world or World(scene, **world_args)
    return closed_loop(w, planner, actions, frames, progress, model=model, loop=loop or Loop())


#: Told of every executed sweep: the measured map before it, the sweep, the measured
#: map after it, and the trowel buffer the model predicted before it.
OnSweep = Callable[[ElevationMap, Sweep, ElevationMap, npt.NDArray[np.float64]], None]


def closed_loop(
    world: World,
    planner: Planner,
    actions: int,
    frames: int = 1,
    progress: Optional[Callable[[int, Metrics], None]] = None,
    on_sweep: Optional[OnSweep] = None,
    model: Optional[Model] = None,
    loop: Optional[Loop] = None,
) -> Episode:
    """The loop of :func:`run_closed_loop` on ``world`` (``loop`` None: ``Loop.plain()``);
    ``on_sweep`` is told of every executed sweep (how :func:`plastr.calibration.record`
    collects its pairs)."""
    from . import calibration

    loop = loop or Loop.plain()
    if not isinstance(loop, Loop):
        raise InvalidTypeError(f"loop must be a plastr.Loop, got {type(loop).__name__}")
    scene = world.scene
    # the target is fixed by the first measurement, as on the robot
    measured = [world.measure(frames)]  # the last two are used
    planned_on = Scene(measured[0], scene.work_area, scene.trowel, scene.nu)
    belief = Simulator(planned_on, model=model)
    fusion = _core.Fusion(measured[0], loop.camera_sigma, loop.model_sigma, loop.drift_sigma) if loop.fusion else None
    pairs: List[calibration.Pair] = []

    def execute(sweep: Sweep) -> SweepResult:
        buffer, before = belief.buffer, belief.elevation_map()
        footprint = belief.footprint(sweep.start, sweep.goal)
        result = world.sweep(sweep.start, sweep.goal)
        belief.sweep(sweep.start, sweep.goal)  # the buffer (and map) as the model predicts them
        measured.append(world.measure(frames))
        del measured[:-2]
        if fusion is not None:
            fusion.predict(belief.elevation_map(), footprint)
            fusion.correct(measured[-1])
            belief.observe(fusion.estimate())
        else:
            belief.observe(measured[-1])
        if on_sweep is not None:
            on_sweep(measured[-2], sweep, measured[-1], buffer)
        if loop.calibrate:
            # the map planned on (the fused estimate, with fusion) and the raw measurement after
            pairs.append(calibration.Pair(before, sweep, measured[-1], buffer))
            del pairs[: -loop.calibration_window]  # only the window is ever fitted
        if loop.calibrate and len(pairs) >= loop.calibration_min_pairs:
            fit = calibration.fit(pairs, planned_on, start=belief.model, evaluations=loop.calibration_evaluations)
            belief.model = fit.model
        return result

    def stop(sweep: Sweep) -> bool:
        trial = belief.copy()
        before = trial.deviation()
        cells = int(trial.footprint(sweep.start, sweep.goal).sum())
        trial.sweep(sweep.start, sweep.goal)
        resolvable = loop.stop_gain * loop.camera_sigma * cells * planned_on.elevation_map.resolution**2
        return bool(before - trial.deviation() < resolvable)

    return play(planner, belief, actions, execute, world.metrics, progress, stop=stop if loop.stop else None)
