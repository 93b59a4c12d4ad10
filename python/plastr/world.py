"""A simulated real world.

The paper's real-world runs lose performance to the gap between its simulator and the
plaster. :class:`World` plays that gap out in simulation: the planner's model is
Algorithm 1 with the scene's trowel, while the world runs Algorithm 1 with a trowel the
planner does not know (``b`` 1.5 × larger by default, so other accumulation and
deposition thresholds), spills plaster sideways at the trowel's edges, and lets some
deposits fall off (see ``rust/world.rs``). The planner never sees the world's state:
it sees depth images from a simulated Azure Kinect (NFOV unbinned, about 1 mm of depth
noise, millimetre quantisation, dropped pixels) looking at the wall from 0.9 m,
ingested by :func:`plastr.sensing.depth_to_elevation`.

The closed loop that senses, plans and executes in it is :mod:`plastr.loop`
(``Loop``, ``closed_loop`` and ``run_closed_loop`` were here before; the old names
still work for one release, with a DeprecationWarning).
"""

from __future__ import annotations

import warnings
from typing import Any, Dict, List, Optional, Sequence

import numpy as np
import numpy.typing as npt

from . import _core
from ._core import ElevationMap, Ledger, Metrics, SweepResult, Trowel
from .errors import InvalidTypeError, InvalidValueError
from .scene import Scene
from .sensing import CameraModel, depth_to_elevation, looking_at, median_depth

__all__ = ["World", "KINECT_NFOV"]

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


#: Names that moved to :mod:`plastr.loop`; they resolve there for one release.
_MOVED_TO_LOOP = ("Loop", "OnSweep", "closed_loop", "run_closed_loop")


def __getattr__(name: str) -> Any:
    # Imported on first use, not at import time: plastr.loop imports this module.
    if name in _MOVED_TO_LOOP:
        warnings.warn(
            f"plastr.world.{name} moved to plastr.loop.{name}; the old name goes in the next release",
            DeprecationWarning,
            stacklevel=2,
        )
        from . import loop

        return getattr(loop, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
