"""A simulated real world.

The paper's real-world runs lose performance to the gap between its simulator and the
plaster. :class:`World` plays that gap out in simulation: the planner's model is
Algorithm 1 with the scene's trowel, while the world runs Algorithm 1 with a trowel the
planner does not know (``b`` 1.5 × larger by default, so other accumulation and
deposition thresholds), spills plaster sideways at the trowel's edges, and lets some
deposits fall off (see ``rust/real/world.rs``). The planner never sees the world's state:
it sees depth images from a simulated Azure Kinect (NFOV unbinned, about 1 mm of depth
noise, millimetre quantisation, dropped pixels) looking at the wall from 0.9 m,
ingested by :func:`plastr.sensing.depth_to_elevation`.

:class:`WorldSpec` is one such world described whole (surface, effects, the world's
trowel, the camera's noise), as an experiment's settings and records hold it; the
worlds of the project's own family (:mod:`plastr.real.families`) are specs too.

The closed loop that senses, plans and executes in it is :mod:`plastr.real.closed_loop`.
"""

from __future__ import annotations

import dataclasses
import functools
import math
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
    "EFFECTS_0_2",
    "EARLIER_EFFECTS",
    "SURFACES",
    "PRESETS",
    "LEGACY_DEFAULT",
]

#: A nominal Azure Kinect depth camera in NFOV unbinned mode (640 × 576, 75° × 65°),
#: with mild Brown–Conrady distortion of the size a device's calibration shows.
KINECT_NFOV = CameraModel(504.0, 504.2, 321.3, 288.9, 640, 576, [0.05, -0.02, 0.0005, -0.0003, 0.001])
#: How far out from a work area's centre the simulated world's camera looks at it, m.
WORLD_CAMERA_DISTANCE = 0.9

#: The world's effects beyond Algorithm 1: the fields of the core's ``WorldParams``
#: but its seed (``rust/real/world.rs`` says what each does and checks it).
EFFECTS = tuple(f["name"] for f in _core.field_tables()["WorldParams"] if f["name"] != "seed")
#: The effects a world had in 0.2.0, before the paper's whole-episode effects
#: (edge failure, lift-off, burrs, camera tilt): a world spec of 0.2.0, as its
#: records hold it, names all of these and none of the others, which were none then.
EFFECTS_0_2 = ("edge_spill", "adhesion_failure", "residue", "smear", "roughness")
#: The effects of every earlier world, oldest first: 0.2.0's, and the first fit's of the
#: paper's real Table III (before ``lift_off_lost``). A spec of one of them (a record's)
#: names all of its effects and none of the later ones, which read as none.
EARLIER_EFFECTS = (EFFECTS_0_2, (*EFFECTS_0_2, "edge_failure", "lift_off", "burr", "camera_tilt"))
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

    ``surface`` picks the preset of the effects (one of :data:`PRESETS`,
    ``rust/real/world.rs``); any of
    :data:`EFFECTS` given (not None) replaces its preset value, so
    ``WorldSpec("horizontal")`` is the horizontal preset and every field holds a number
    once made. ``trowel_b_factor``: the world's trowel is the scene's with ``b`` times
    this (a factor, not a trowel, so one spec fits every scene and suite: scenes carry
    their own trowel, and the world differs from the planner's trowel by the factor).
    ``noise``, ``quantum``, ``dropout``: the camera's depth noise (m), quantisation (m)
    and fraction of dropped pixels. The camera itself is :data:`KINECT_NFOV` at 0.9 m
    in front of the work area's centre."""

    surface: str = "vertical"
    edge_spill: Optional[float] = None
    adhesion_failure: Optional[float] = None
    residue: Optional[float] = None
    smear: Optional[float] = None
    roughness: Optional[float] = None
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
        """The effects, as :attr:`World.effects` has them."""
        return {k: float(getattr(self, k)) for k in EFFECTS}

    def trowel(self, scene: Scene) -> Trowel:
        """The world's own trowel on ``scene``: the scene's with ``b`` × ``trowel_b_factor``."""
        return scene.trowel.replace(b=scene.trowel.b * self.trowel_b_factor)

    def world(self, scene: Scene, seed: Optional[int] = None) -> "World":
        """This world on ``scene``, its random effects and camera noise from ``seed``."""
        return World(scene, spec=self, seed=seed)

    def closest_model(self, scene: Scene) -> Model:
        """The closest :class:`plastr.Model` to this world's effects on ``scene``:
        ``Model(b = the world trowel's b, edge_spill, fill_failure = adhesion_failure,
        residue, smear, finish_spread = √(roughness² + burr²))``: the world's per-cell
        draws as the model's (drawn in the rollouts of a planner given ``draws``,
        expected elsewhere). Not
        the world: its residue and smear act after the sweep, its burrs are fixed per
        cell where the model draws them afresh, and the rest of the whole-episode effects
        (edge failure, lift-off, camera tilt) have no model field."""
        e = self.effects
        return Model(
            b=self.trowel(scene).b,
            edge_spill=e["edge_spill"],
            fill_failure=e["adhesion_failure"],
            residue=e["residue"],
            smear=e["smear"],
            finish_spread=math.hypot(e["roughness"], e["burr"]),
        )

    def replace(self, **changes: Any) -> "WorldSpec":
        """A copy with ``changes``; a new ``surface`` alone brings its preset's effects."""
        if "surface" in changes:
            keep = {k: getattr(self, k) for k in ("trowel_b_factor", "noise", "quantum", "dropout")}
            return WorldSpec(**{**keep, **changes})
        return dataclasses.replace(self, **changes)

    def to_json(self) -> Dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    @classmethod
    def from_json(cls, doc: Mapping[str, Any]) -> "WorldSpec":
        """The spec of a JSON object (keys left out take their defaults); raises
        InvalidValueError naming an unknown key."""
        if not isinstance(doc, Mapping):
            raise InvalidTypeError(f"a world spec is a JSON object, got {type(doc).__name__}")
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(doc) - known)
        if unknown:
            raise InvalidValueError(f"unknown world setting {unknown[0]!r}; known: {', '.join(sorted(known))}")
        for earlier in EARLIER_EFFECTS:
            later = [k for k in EFFECTS if k not in earlier]
            if all(k in doc for k in earlier) and not any(k in doc for k in later):
                # an earlier world's spec (a record's): the effects it lacks did not exist
                return cls(**{**doc, **{k: 0.0 for k in later}})
        return cls(**doc)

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

    ``surface``: "vertical" (default) or "horizontal", which sets the effects below to
    that surface's preset (``rust/real/world.rs``: fitted to the paper's real Table III,
    each one's one-step gap near its row of the paper's Table I), or one of the 0.2.0
    presets fitted to Table I alone, "vertical-table-i" and "horizontal-table-i"
    (:data:`PRESETS`); any effect given replaces its preset value.
    ``edge_spill``: fraction of the plaster scraped within a bin of the trowel's edges
    that escapes sideways; ``adhesion_failure``: probability that a filled cell does not
    hold; ``residue``: fraction of a scraped cell's excess the blade rides over and
    leaves; ``smear``: fraction of a swept cell's deficit smeared into it where the
    model's threshold would leave it; ``roughness``: standard deviation of the finish a
    worked cell is left with (m); ``edge_failure``: extra failure of fills at the work
    area's border (a fraction of the fills adhesion leaves, falling to none 5 cm
    inside); ``lift_off``: fraction of each bin's load that falls off where a sweep
    ends (onto the wall there, lost where that is off the map); ``lift_off_lost``:
    fraction of what falls onto the wall there that drops off it, lost; ``burr``: standard
    deviation of each cell's fixed offset that every pass leaves (m); ``camera_tilt``:
    angle the camera's true pose is turned from the nominal one it is ingested with
    (rad). ``trowel``: the world's own trowel (default: the scene's with ``b`` × 1.5).
    ``noise``, ``quantum``, ``dropout``: the camera's depth noise (m), quantisation (m)
    and fraction of dropped pixels. ``spec``: all of these
    as one :class:`WorldSpec` instead (then give none of them); :attr:`spec` is the
    world's, None where a custom trowel or camera makes one that no spec describes."""

    def __init__(
        self,
        scene: Scene,
        surface: Optional[str] = None,
        edge_spill: Optional[float] = None,
        adhesion_failure: Optional[float] = None,
        residue: Optional[float] = None,
        smear: Optional[float] = None,
        roughness: Optional[float] = None,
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
            "edge_spill": edge_spill,
            "adhesion_failure": adhesion_failure,
            "residue": residue,
            "smear": smear,
            "roughness": roughness,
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
