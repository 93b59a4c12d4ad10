"""A simulated real world.

The paper's real-world runs lose performance to the gap between its simulator and the
plaster. :class:`World` plays that gap out in simulation: the planner's model is
Algorithm 1 with the scene's trowel, while the world is the same simulator under a
model the planner does not know (a trowel with ``b`` 1.5 × larger by default, so other
accumulation and deposition thresholds; edge spill, residue, smear, failed fills, a
rough finish, and the paper's whole-episode effects: lift-off, fills failing near the
border, burrs), with its draws on (``rust/sim/model.rs``, ``rust/real/world.rs``);
:meth:`WorldSpec.model` is that model, exactly. The planner never sees the world's state:
it sees depth images from a simulated Azure Kinect (NFOV unbinned, about 1 mm of depth
noise, millimetre quantisation, dropped pixels) looking at the wall from 0.9 m,
ingested by :func:`plastr.sensing.depth_to_elevation`.

:class:`WorldSpec` is one such world described whole (surface, the world's model, its
camera's errors), as an experiment's settings and records hold it; the
worlds of the project's own family (:mod:`plastr.real.families`) are specs too.

The closed loop that senses, plans and executes in it is :mod:`plastr.real.closed_loop`.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np
import numpy.typing as npt

from .. import _args, _core
from .._core import ElevationMap, Ledger, Metrics, Model, SweepResult, Trowel
from ..errors import InvalidTypeError, InvalidValueError, PlastrError
from ..scene import Scene
from ..sensing.depth import (
    KINECT_DEPTH_NOISE,
    KINECT_DEPTH_QUANTUM,
    CameraModel,
    depth_to_elevation,
    looking_at,
    median_depth,
)

__all__ = [
    "World",
    "WorldSpec",
    "KINECT_NFOV",
    "EFFECTS",
    "PROCESSES",
    "CAMERA_ERRORS",
    "CAMERA_KEYS",
    "NONE",
    "EFFECTS_0_2",
    "RENAMED",
    "SURFACES",
    "PRESETS",
    "LEGACY_DEFAULT",
]

#: A nominal Azure Kinect depth camera in NFOV unbinned mode (640 × 576, 75° × 65°),
#: with mild Brown–Conrady distortion of the size a device's calibration shows.
KINECT_NFOV = CameraModel(504.0, 504.2, 321.3, 288.9, 640, 576, [0.05, -0.02, 0.0005, -0.0003, 0.001])
#: How far out from a work area's centre the simulated world's camera looks at it, m.
WORLD_CAMERA_DISTANCE = 0.9

_TABLES = _core.field_tables()
#: The world's settings beyond the scene: the fields of its own :class:`plastr.Model`
#: but ``b`` (the world's trowel carries it: ``trowel_b_factor``), each a process of
#: the plaster the world plays out with draws (``rust/sim/model.rs`` says what each
#: does and checks it), then the camera's errors of the core's ``CameraErrors``
#: (``rust/real/world.rs``).
PROCESSES = tuple(f["name"] for f in _TABLES["Model"] if f["name"] != "b")
CAMERA_ERRORS = tuple(f["name"] for f in _TABLES["CameraErrors"])
EFFECTS = PROCESSES + CAMERA_ERRORS
#: Each effect's value where it does nothing (the core's defaults: Algorithm 1, a
#: camera without errors).
NONE: Dict[str, float] = {
    f["name"]: float(f["default"]) for t in ("Model", "CameraErrors") for f in _TABLES[t] if f["name"] in EFFECTS
}
#: The processes a world had in 0.2.0, before the paper's whole-episode ones (edge
#: failure, lift-off, burrs, camera tilt): the family's (:mod:`plastr.real.families`).
EFFECTS_0_2 = ("edge_spill", "fill_failure", "residue", "smear", "finish_spread")
#: The names of 0.3.0 and before, where a world's failed fills and finish had their
#: own names beside the model's: a flat spec with one of them is one of those.
RENAMED = {"adhesion_failure": "fill_failure", "roughness": "finish_spread"}
#: The keys of a spec's ``camera`` section: its errors, then its noise.
CAMERA_KEYS = (*CAMERA_ERRORS, "noise", "quantum", "dropout")
#: The surfaces with a preset of the effects (the core's): the default worlds, fitted to
#: the paper's real Table III with Table I kept (``rust/real/world.rs``).
SURFACES = tuple(_core.WORLD_SURFACES)
#: Every preset (the core's): the surfaces' and each surface's preset of 0.2.0, fitted
#: to Table I alone ("vertical-table-i": the default world of 0.2.0 and before).
PRESETS = tuple(_core.WORLD_PRESETS)
#: The default world of 0.2.0 and before: what a record or setting that names no world
#: of its own ran in.
LEGACY_DEFAULT = "vertical-table-i"
#: Largest factor on the scene's trowel ``b`` a world accepts: beyond it the world's
#: thresholds have nothing to do with the planner's trowel.
MAX_TROWEL_B_FACTOR = 10.0


@functools.lru_cache(maxsize=None)
def _resolve(surface: str, given: "tuple[tuple[str, float], ...]") -> Dict[str, float]:
    """The effects of ``surface``'s preset with ``given`` replacing theirs, checked by
    the core (a world on a one-cell wall costs nothing to make)."""
    tiny = Scene(ElevationMap(np.zeros((1, 1))))
    effects: Dict[str, Any] = dict(given)
    w = _core.World(tiny, surface, **effects)
    return {k: float(getattr(w, k)) for k in EFFECTS}


@dataclass(frozen=True)
class WorldSpec:
    """A simulated real world, described whole: what :class:`World` needs beyond the
    scene and the seed, as an experiment's settings and records hold it. Frozen,
    compared by value, to and from JSON.

    ``surface`` picks the preset (one of :data:`PRESETS`, ``rust/real/world.rs``); any
    of :data:`EFFECTS` given (not None) replaces its preset value, so
    ``WorldSpec("horizontal")`` is the horizontal preset and every field holds a number
    once made. The processes (:data:`PROCESSES`) and ``trowel_b_factor`` are the
    world's own model (:meth:`model`): its trowel is the scene's with ``b`` times the
    factor (a factor, so one spec fits every scene and suite). The camera
    (:data:`CAMERA_KEYS`): its tilt (rad), depth noise (m), quantisation (m) and
    fraction of dropped pixels; it is :data:`KINECT_NFOV` at 0.9 m in front of the work
    area's centre. JSON names the two: ``{"surface", "model": {...}, "camera": {...}}``;
    a flat spec of 0.3.0 or before still reads as the world it named."""

    surface: str = "vertical"
    capacity: Optional[float] = None
    edge_spill: Optional[float] = None
    deposition: Optional[float] = None
    residue: Optional[float] = None
    smear: Optional[float] = None
    fill_failure: Optional[float] = None
    finish_spread: Optional[float] = None
    edge_failure: Optional[float] = None
    lift_off: Optional[float] = None
    lift_off_lost: Optional[float] = None
    burr: Optional[float] = None
    camera_tilt: Optional[float] = None
    trowel_b_factor: float = 1.5
    noise: float = KINECT_DEPTH_NOISE
    quantum: float = KINECT_DEPTH_QUANTUM
    dropout: float = 0.005

    def __post_init__(self) -> None:
        if not isinstance(self.surface, str):
            raise InvalidTypeError(f"surface must be text, got {type(self.surface).__name__}")
        given = tuple((k, getattr(self, k)) for k in EFFECTS if getattr(self, k) is not None)
        for k, v in given:
            _real(k, v)
        for k, v in _resolve(self.surface, given).items():  # unknown surfaces, bad effects: the core's message
            object.__setattr__(self, k, v)
        f = _real("trowel_b_factor", self.trowel_b_factor)
        if not 0 < f <= MAX_TROWEL_B_FACTOR:
            raise InvalidValueError(f"trowel_b_factor must lie in (0, {MAX_TROWEL_B_FACTOR:g}], got {f!r}")
        _check_camera(*(_real(k, getattr(self, k)) for k in ("noise", "quantum", "dropout")))
        for k in ("trowel_b_factor", "noise", "quantum", "dropout"):
            object.__setattr__(self, k, float(getattr(self, k)))

    @property
    def effects(self) -> Dict[str, float]:
        """The processes and the camera's errors, as :attr:`World.effects` has them."""
        return {k: float(getattr(self, k)) for k in EFFECTS}

    def trowel(self, scene: Scene) -> Trowel:
        """The world's own trowel on ``scene``: the scene's with ``b`` × ``trowel_b_factor``."""
        return scene.trowel.replace(b=scene.trowel.b * self.trowel_b_factor)

    def world(self, scene: Scene, seed: Optional[int] = None) -> "World":
        """This world on ``scene``, its random effects and camera noise from ``seed``."""
        return World(scene, spec=self, seed=seed)

    def model(self, scene: Scene) -> Model:
        """The world's own :class:`plastr.Model` on ``scene``, exactly: the world is the
        simulator on ``scene`` under it, with draws (a planner given ``draws`` draws
        its own in the rollouts; elsewhere each process takes its expectation). The
        camera's errors are not the plaster's: they are not in it."""
        return Model(b=self.trowel(scene).b, **{k: getattr(self, k) for k in PROCESSES})

    def replace(self, **changes: Any) -> "WorldSpec":
        """A copy with ``changes``; a new ``surface`` alone brings its preset's effects."""
        if "surface" in changes:
            keep = {k: getattr(self, k) for k in ("trowel_b_factor", "noise", "quantum", "dropout")}
            return WorldSpec(**{**keep, **changes})
        return dataclasses.replace(self, **changes)

    def to_json(self) -> Dict[str, Any]:
        """``{"surface", "model": {its processes, "trowel_b_factor"}, "camera": {...}}``."""
        return {
            "surface": self.surface,
            "model": {k: getattr(self, k) for k in (*PROCESSES, "trowel_b_factor")},
            "camera": {k: getattr(self, k) for k in CAMERA_KEYS},
        }

    @classmethod
    def from_json(cls, doc: Mapping[str, Any]) -> "WorldSpec":
        """The spec of a JSON object as :meth:`to_json` writes it (keys left out take
        their preset's values), or a flat one of 0.3.0 and before (every field at the
        top, failed fills and the finish as ``adhesion_failure`` and ``roughness``;
        the processes it does not name did not exist then, and read as none). Raises
        InvalidValueError naming an unknown key."""
        if not isinstance(doc, Mapping):
            raise InvalidTypeError(f"a world spec is a JSON object, got {type(doc).__name__}")
        known = {f.name for f in dataclasses.fields(cls)}
        flat: Dict[str, Any] = {}
        sections = {"model": (*PROCESSES, "trowel_b_factor"), "camera": CAMERA_KEYS}
        for key, value in doc.items():
            if key in sections:
                if not isinstance(value, Mapping):
                    raise InvalidTypeError(f"a world spec's {key!r} is a JSON object, got {type(value).__name__}")
                for k in value:
                    if k not in sections[key]:
                        raise InvalidValueError(
                            f"unknown {key} setting {k!r} of a world spec; known: {', '.join(sections[key])}"
                        )
                flat.update(value)
            elif key in known or key in RENAMED:
                flat[key] = value
            else:
                raise InvalidValueError(
                    f"unknown world setting {key!r}; known: {', '.join(sorted({'surface', *sections}))}"
                )
        if any(k in flat for k in RENAMED):
            # a spec of 0.3.0 or before: it named every process its world had
            flat = {RENAMED.get(k, k): v for k, v in flat.items()}
            flat = {**{k: v for k, v in NONE.items() if k not in flat}, **flat}
        return cls(**flat)

    @classmethod
    def load(cls, path: Any) -> "WorldSpec":
        """The spec in a JSON file (as :meth:`to_json` writes it)."""
        import json

        with open(path, encoding="utf-8") as f:
            try:
                doc = json.load(f)
            except ValueError as e:
                raise InvalidValueError(f"{path}: not a world spec's JSON ({e})") from None
        return cls.from_json(doc)


@functools.lru_cache(maxsize=None)
def _check_camera(noise: float, quantum: float, dropout: float) -> None:
    """The core's checks of the camera's noise (``sigma`` there), by rendering one
    pixel with it."""
    pixel = CameraModel(1.0, 1.0, 0.0, 0.0, 1, 1, [])
    try:
        _core.render_depth(
            pixel, np.eye(4), ElevationMap(np.zeros((1, 1))), sigma=noise, quantum=quantum, dropout=dropout
        )
    except InvalidValueError as e:
        raise InvalidValueError(str(e).replace("sigma", "noise", 1)) from None


def _real(name: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise InvalidTypeError(f"{name} must be a number, got {type(v).__name__}")
    return float(v)


class World:
    """The real wall, simulated: ``sweep`` executes, ``sense`` returns depth frames as
    a Kinect would (uint16 millimetres, 0 invalid).

    ``surface``: "vertical" (default) or "horizontal", that surface's preset
    (``rust/real/world.rs``: fitted to the paper's real Table III, each one's one-step
    gap near its row of the paper's Table I), or one of the 0.2.0 presets fitted to
    Table I alone, "vertical-table-i" and "horizontal-table-i" (:data:`PRESETS`). The
    world is the simulator under its own :class:`plastr.Model` with draws from
    ``seed`` (:meth:`WorldSpec.model`): each process (:data:`PROCESSES`: ``capacity``,
    ``edge_spill``, ``deposition``, ``residue``, ``smear``, ``fill_failure``,
    ``finish_spread``, ``edge_failure``, ``lift_off``, ``lift_off_lost``, ``burr``; the
    Model's docs say what each does) given replaces its preset value, and so does
    ``camera_tilt``, the angle the camera's true pose is turned from the nominal one it
    is ingested with (rad). ``trowel``: the world's own trowel (default: the scene's
    with ``b`` × 1.5). ``noise``, ``quantum``, ``dropout``: the camera's depth noise
    (m), quantisation (m) and fraction of dropped pixels. ``spec``: all of these as one
    :class:`WorldSpec` instead (then give none of them); :attr:`spec` is the world's,
    None where a custom trowel or camera makes one that no spec describes."""

    def __init__(
        self,
        scene: Scene,
        surface: Optional[str] = None,
        capacity: Optional[float] = None,
        edge_spill: Optional[float] = None,
        deposition: Optional[float] = None,
        residue: Optional[float] = None,
        smear: Optional[float] = None,
        fill_failure: Optional[float] = None,
        finish_spread: Optional[float] = None,
        edge_failure: Optional[float] = None,
        lift_off: Optional[float] = None,
        lift_off_lost: Optional[float] = None,
        burr: Optional[float] = None,
        camera_tilt: Optional[float] = None,
        trowel: Optional[Trowel] = None,
        camera: Optional[_core.CameraModel] = None,
        camera_pose: Optional[npt.ArrayLike] = None,
        noise: Optional[float] = None,
        quantum: Optional[float] = None,
        dropout: Optional[float] = None,
        seed: Optional[int] = None,
        spec: Optional[WorldSpec] = None,
    ) -> None:
        if not isinstance(scene, _core.Scene):
            raise InvalidTypeError(f"scene must be a plastr.Scene, got {type(scene).__name__}")
        # None: the surface's preset (rust/real/world.rs), which also checks what is given
        given: Dict[str, Any] = {
            "surface": surface,
            "capacity": capacity,
            "edge_spill": edge_spill,
            "deposition": deposition,
            "residue": residue,
            "smear": smear,
            "fill_failure": fill_failure,
            "finish_spread": finish_spread,
            "edge_failure": edge_failure,
            "lift_off": lift_off,
            "lift_off_lost": lift_off_lost,
            "burr": burr,
            "camera_tilt": camera_tilt,
            "noise": noise,
            "quantum": quantum,
            "dropout": dropout,
        }
        if spec is not None:
            if not isinstance(spec, WorldSpec):
                raise InvalidTypeError(f"spec must be a plastr.WorldSpec, got {type(spec).__name__}")
            both = [k for k, v in given.items() if v is not None] + ["trowel"] * (trowel is not None)
            if both:
                raise InvalidValueError(f"give the world as spec= or as its settings, not both (got {both[0]} too)")
        else:
            spec = WorldSpec(**{k: v for k, v in given.items() if v is not None})
        if trowel is not None and not isinstance(trowel, _core.Trowel):
            raise InvalidTypeError(f"trowel must be a plastr.Trowel, got {type(trowel).__name__}")
        hidden = trowel or spec.trowel(scene)
        self.scene = scene
        self.spec: Optional[WorldSpec] = None if camera is not None or camera_pose is not None else spec
        if trowel is not None:
            try:  # a trowel that differs from the scene's in b alone is a b factor
                same = trowel == scene.trowel.replace(b=trowel.b)
                self.spec = self.spec.replace(trowel_b_factor=trowel.b / scene.trowel.b) if self.spec and same else None
            except PlastrError:
                self.spec = None
        effects: Dict[str, Any] = dict(spec.effects)
        if seed is not None:
            effects["seed"] = seed
        self._world = _core.World(
            Scene(scene.elevation_map, scene.work_area, hidden, scene.nu), spec.surface, **effects
        )
        x0, y0, x1, y1 = scene.work_area
        self.camera = camera or KINECT_NFOV
        self.camera_pose = np.asarray(
            camera_pose
            if camera_pose is not None
            else looking_at(((x0 + x1) / 2, (y0 + y1) / 2), WORLD_CAMERA_DISTANCE),
            dtype=float,
        )
        self.noise, self.quantum, self.dropout = spec.noise, spec.quantum, spec.dropout

    def sweep(self, start: Sequence[float], goal: Sequence[float]) -> SweepResult:
        return self._world.sweep((float(start[0]), float(start[1])), (float(goal[0]), float(goal[1])))

    def sense(self, frames: int = 1, camera_pose: Optional[npt.ArrayLike] = None) -> List[npt.NDArray[np.uint16]]:
        """``frames`` depth images of the wall as it is now (each with fresh noise), seen
        by the world's camera from :attr:`camera_pose`, or from ``camera_pose``
        (surface_from_camera in the map's frame: a station's camera, say)."""
        pose = self.camera_pose if camera_pose is None else _args.pose(camera_pose, "camera_pose")
        out = []
        for _ in range(_args.frames(frames)):
            d = self._world.render_depth(
                self.camera,
                pose,
                sigma=self.noise,
                quantum=self.quantum,
                dropout=self.dropout,
                max_incidence=np.radians(80),
            )
            out.append(np.where(np.isfinite(d), np.round(d * 1000), 0).astype(np.uint16))
        return out

    def measure(self, frames: int = 1, camera_pose: Optional[npt.ArrayLike] = None) -> ElevationMap:
        """The wall as the planner sees it: sensed (median over ``frames``, from
        ``camera_pose`` as :meth:`sense`), ingested onto the scene's grid."""
        return self.measure_seen(frames, camera_pose)[0]

    def measure_seen(
        self, frames: int = 1, camera_pose: Optional[npt.ArrayLike] = None
    ) -> Tuple[ElevationMap, npt.NDArray[np.bool_]]:
        """:meth:`measure`, and the mask of the grid's cells the camera saw."""
        em = self.scene.elevation_map
        pose = self.camera_pose if camera_pose is None else _args.pose(camera_pose, "camera_pose")
        return depth_to_elevation(
            median_depth(self.sense(frames, pose)), self.camera, pose, em.resolution, em.origin, em.shape
        )

    def metrics(self) -> Metrics:
        return self._world.metrics()

    def top_up(self, mask: npt.ArrayLike, volume: float) -> float:
        """An operator adds ``volume`` m³ on the cells of ``mask`` (bool, the map's
        shape) below the target, each cell's share its deficit's, off by
        :data:`plastr.TOP_UP_SPREAD`, as the world draws it; returns the volume added."""
        return float(self._world.top_up(mask, volume))

    def empty_blade(self) -> float:
        """Empties the blade into the bucket; returns its load, m³ (recovered)."""
        return float(self._world.empty_blade())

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
        """Of the ledger's spilled plaster, what fell off the wall (fills that did not
        hold, what dropped at lift-off), m³."""
        return float(self._world.lost)

    @property
    def seed(self) -> int:
        return int(self._world.seed)

    @property
    def surface(self) -> str:
        return str(self._world.surface)

    @property
    def effects(self) -> Dict[str, float]:
        """The world's processes and camera errors, as set."""
        return {k: float(getattr(self._world, k)) for k in EFFECTS}

    @property
    def sweep_count(self) -> int:
        return int(self._world.sweep_count)

    @property
    def camera_error(self) -> _core.CameraPlane:
        """The error the camera's tilt puts on every map :meth:`measure` makes: a plane over
        the map's frame, measured minus true (:class:`plastr.sensing.CameraPlane`, known
        exactly), from the tilt and the nominal :attr:`camera_pose` it renders from."""
        return self._world.camera_error(self.camera_pose)
