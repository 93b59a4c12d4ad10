"""Sim-to-real calibration data and the paper's Table I: how well the planner's
simulator predicts one sweep on the wall as measured.

A :class:`Pair` is one executed sweep between two measurements of the wall: the
measured map before it, the sweep, the measured map after it, and (optionally) the
trowel buffer the model predicted before it, which no camera sees. :func:`record`
collects pairs from the simulated real world (:class:`plastr.World`) in the closed
loop; pairs from a robot (a bag of depth frames ingested with ``plastr ingest`` and
the sweeps executed) are saved the same way and load with :func:`load_pairs`.

:func:`accuracy` is the paper's Table I protocol: the nominal simulator is set to the
measured map before each sweep (and the recorded buffer), predicts the sweep, and is
compared with the measured map after it. ``swept`` is over the cells of the swept
rectangle (``Simulator.footprint``), ``noise`` over the cells no sweep of the pair
touched, where the difference is the camera's alone.

The pair file format (one ``.npz`` per pair, ``pair-00000.npz``, ... in a folder):
``before`` and ``after`` (2-D float64, metres, rows along y, the same grid),
``resolution`` (m), ``origin`` (x, y, m), ``sweep`` (x_start, y_start, x_goal,
y_goal, m), and optionally ``buffer`` (the predicted bin volumes, m³; absent or
empty: none).
"""

from __future__ import annotations

import io
import os
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import List, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

from ._core import ElevationMap, Simulator, Sweep
from ._files import atomic_write
from .errors import InvalidTypeError, InvalidValueError, ScenarioFileError
from .planners import Planner
from .scene import Scene
from .world import World, closed_loop

__all__ = ["Pair", "Row", "TableI", "record", "save_pairs", "load_pairs", "accuracy"]

PathLike = Union[str, "os.PathLike[str]"]

#: The paper's Table I tolerance: a cell's prediction is within ±2 mm of the measurement.
WITHIN = 0.002


@dataclass(frozen=True)
class Pair:
    """One executed sweep between two measured maps of the same grid; ``buffer``: the
    model's predicted bins before it (m³), or None (an empty buffer)."""

    before: ElevationMap
    sweep: Sweep
    after: ElevationMap
    buffer: Optional[npt.NDArray[np.float64]] = None

    def __post_init__(self) -> None:
        for name in ("before", "after"):
            value = getattr(self, name)
            if not isinstance(value, ElevationMap):
                raise InvalidTypeError(f"{name} must be a plastr.ElevationMap, got {type(value).__name__}")
        if not isinstance(self.sweep, Sweep):
            raise InvalidTypeError(f"sweep must be a plastr.Sweep, got {type(self.sweep).__name__}")
        b, a = self.before, self.after
        if (b.shape, b.resolution, b.origin) != (a.shape, a.resolution, a.origin):
            raise InvalidValueError(
                f"before and after must share one grid, got {b.shape} at {b.resolution} m from {b.origin} "
                f"and {a.shape} at {a.resolution} m from {a.origin}"
            )


@dataclass(frozen=True)
class Row:
    """One row of Table I: the prediction error (predicted − measured) over some cells:
    ``mean``, ``std`` and ``rmse`` in metres, ``within_2mm`` the fraction of cells
    within ±2 mm, ``cells`` how many cells."""

    mean: float
    std: float
    rmse: float
    within_2mm: float
    cells: int

    def __str__(self) -> str:
        return (
            f"RMSE {self.rmse * 1e3:.2f} mm, {self.mean * 1e3:+.2f} ± {self.std * 1e3:.2f} mm, "
            f"{self.within_2mm:.0%} within ±2 mm ({self.cells} cells)"
        )


@dataclass(frozen=True)
class TableI:
    """The paper's Table I for a set of pairs: ``swept`` (the swept rectangles' cells)
    and ``noise`` (cells no sweep touched)."""

    swept: Row
    noise: Row

    def __str__(self) -> str:
        return f"swept: {self.swept}\nnoise: {self.noise}"


def _row(errors: npt.NDArray[np.float64]) -> Row:
    if errors.size == 0:
        nan = float("nan")
        return Row(nan, nan, nan, nan, 0)
    return Row(
        mean=float(errors.mean()),
        std=float(errors.std()),
        rmse=float(np.sqrt(np.mean(errors**2))),
        within_2mm=float(np.mean(np.abs(errors) <= WITHIN)),
        cells=int(errors.size),
    )


def accuracy(pairs: Sequence[Pair], scene: Union[Scene, Sequence[Scene]]) -> TableI:
    """Table I of ``pairs`` for the simulator of ``scene``: the scene the pairs'
    sweeps were planned on (its grid, work area, trowel and target height, which stays
    fixed over an episode; on a robot, the scene ingested from the first measurement),
    or one scene per pair, to pool pairs of several walls. Only cells in the work area
    count."""
    pairs = list(pairs)
    if not pairs:
        raise InvalidValueError("pairs must hold at least one pair")
    scenes = [scene] * len(pairs) if isinstance(scene, Scene) else list(scene)
    if len(scenes) != len(pairs):
        raise InvalidValueError(f"scene must be one scene or one per pair, got {len(scenes)} for {len(pairs)} pairs")
    for i, sc in enumerate(scenes):
        if not isinstance(sc, Scene):
            raise InvalidTypeError(f"scene[{i}] must be a plastr.Scene, got {type(sc).__name__}")
    swept: List[npt.NDArray[np.float64]] = []
    noise: List[npt.NDArray[np.float64]] = []
    for i, (p, scene) in enumerate(zip(pairs, scenes)):
        if not isinstance(p, Pair):
            raise InvalidTypeError(f"pairs[{i}] must be a plastr.calibration.Pair, got {type(p).__name__}")
        sim = Simulator(scene)
        sim.observe(p.before, buffer=p.buffer if p.buffer is not None else np.zeros_like(sim.buffer))
        work = sim.work_cells
        footprint = sim.footprint(p.sweep.start, p.sweep.goal)
        sim.sweep(p.sweep.start, p.sweep.goal)
        error = sim.elevation - p.after.data
        # unmeasured cells (NaN in an ingested map) are left out
        valid = work & np.isfinite(error)
        swept.append(error[valid & footprint])
        noise.append(error[valid & ~footprint])
    return TableI(swept=_row(np.concatenate(swept)), noise=_row(np.concatenate(noise)))


def record(world: World, planner: Planner, actions: int = 20, frames: int = 1) -> List[Pair]:
    """``planner`` trowels ``world`` in the closed loop (as :func:`plastr.run_closed_loop`)
    for ``actions`` sweeps; every executed sweep becomes a :class:`Pair` of the wall
    measured before and after it (median of ``frames`` depth images), with the buffer
    the model predicted before it."""
    if not isinstance(world, World):
        raise InvalidTypeError(f"world must be a plastr.World, got {type(world).__name__}")
    pairs: List[Pair] = []

    def keep(before: ElevationMap, sweep: Sweep, after: ElevationMap, buffer: npt.NDArray[np.float64]) -> None:
        pairs.append(Pair(before, sweep, after, buffer))

    closed_loop(world, planner, actions, frames, on_sweep=keep)
    return pairs


def save_pairs(pairs: Sequence[Pair], folder: PathLike) -> List[Path]:
    """Writes each pair as ``folder/pair-NNNNN.npz`` (format in the module docs), each
    file whole or not at all; returns the paths."""
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for i, p in enumerate(pairs):
        if not isinstance(p, Pair):
            raise InvalidTypeError(f"pairs[{i}] must be a plastr.calibration.Pair, got {type(p).__name__}")
        # no buffer (a robot's pairs): an empty array, which loads as None
        buffer = np.asarray(p.buffer if p.buffer is not None else [], dtype=np.float64)
        path = out / f"pair-{i:05d}.npz"
        buf = io.BytesIO()
        np.savez(
            buf,
            before=p.before.data,
            after=p.after.data,
            resolution=np.float64(p.before.resolution),
            origin=np.asarray(p.before.origin, dtype=np.float64),
            sweep=np.asarray(p.sweep.as_tuple(), dtype=np.float64),
            buffer=buffer,
        )
        atomic_write(path, buf.getvalue())
        paths.append(path)
    return paths


def load_pairs(folder: PathLike) -> List[Pair]:
    """The pairs of ``folder``'s ``*.npz`` files, sorted by name (format in the module
    docs); a bad file raises ScenarioFileError naming it."""
    files = sorted(Path(folder).glob("*.npz"))
    if not files:
        raise ScenarioFileError(f"no pair .npz files in {str(folder)!r}")
    pairs = []
    for path in files:
        try:
            with np.load(path, allow_pickle=False) as z:
                missing = [k for k in ("before", "after", "resolution", "origin", "sweep") if k not in z.files]
                if missing:
                    raise ScenarioFileError(f"{path}: missing {', '.join(repr(k) for k in missing)}")
                res, origin = float(z["resolution"]), tuple(float(v) for v in z["origin"])
                s = [float(v) for v in z["sweep"]]
                if len(s) != 4 or len(origin) != 2:
                    raise ScenarioFileError(f"{path}: 'sweep' must hold 4 numbers and 'origin' 2")
                pairs.append(
                    Pair(
                        ElevationMap(np.asarray(z["before"], dtype=np.float64), res, origin),
                        Sweep((s[0], s[1]), (s[2], s[3])),
                        ElevationMap(np.asarray(z["after"], dtype=np.float64), res, origin),
                        np.asarray(z["buffer"], dtype=np.float64) if "buffer" in z.files and z["buffer"].size else None,
                    )
                )
        except ScenarioFileError:
            raise
        except (zipfile.BadZipFile, ValueError, EOFError, TypeError) as e:
            raise ScenarioFileError(f"{path}: not a pair .npz file ({e})") from e
    return pairs
