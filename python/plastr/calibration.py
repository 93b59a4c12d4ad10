"""Sim-to-real calibration data and the paper's Table I: how well the planner's
simulator predicts one sweep on the wall as measured.

A :class:`Pair` is one executed sweep between two measurements of the wall: the
measured map before it, the sweep, the measured map after it, and (optionally) the
trowel buffer the model predicted before it, which no camera sees. :func:`record`
collects pairs from the simulated real world (:class:`plastr.World`) in the closed
loop; pairs from a robot (a bag of depth frames ingested with ``plastr ingest`` and
the sweeps executed) are saved the same way and load with :func:`load_pairs`.

:func:`accuracy` is the paper's Table I protocol (computed in ``rust/calibration.rs``):
the simulator (nominal, or under a :class:`plastr.Model`) is set to the measured map
before each sweep (and the recorded buffer), predicts the sweep, and is compared with
the measured map after it. ``swept`` is over the cells of the swept rectangle
(``Simulator.footprint``), ``noise`` over the cells no sweep of the pair touched,
where the difference is the camera's (and whatever the world did beyond the blade).

:func:`fit` finds the :class:`plastr.Model` that predicts a set of pairs best (least
squared one-step error over the work area), by a bounded pattern search from the
nominal model; :func:`save_model` / :func:`load_model` keep it as JSON, and
``plastr.Simulator(scene, model=...)``, ``plastr experiment --model`` run under it.

The pairs need the scene they were planned on: its target height (fixed per episode
by the first measurement, eq. 3), work area and trowel are not in the measurements.

The model file format (JSON): ``{"format": "plastr-model", "version": 1, "model":
{...}}``, the model's fields by name (``Model.as_dict()``; ``b`` in metres or null; a
field left out is its default), and optionally ``"fit"``: the fit's report (pairs,
Table I before and after), for people.

A recording (what ``plastr record`` writes, one folder per wall) is a pair folder with
``scene.npz``, the scene the sweeps were planned on (:func:`belief_scene`), beside
the pairs: :func:`save_recording`, :func:`load_recordings`.

The pair file format (one ``.npz`` per pair, ``pair-00000.npz``, ... in a folder):
``before`` and ``after`` (2-D float64, metres, rows along y, the same grid),
``resolution`` (m), ``origin`` (x, y, m), ``sweep`` (x_start, y_start, x_goal,
y_goal, m), and optionally ``buffer`` (the predicted bin volumes, m³; absent or
empty: none).
"""

from __future__ import annotations

import io
import json
import math
import os
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

from . import _core
from ._core import ElevationMap, Model, Sweep
from ._files import atomic_write
from .errors import InvalidTypeError, InvalidValueError, ScenarioFileError
from .planners import Planner
from .scene import Scene
from .world import Loop, World, closed_loop

__all__ = [
    "Pair",
    "Row",
    "TableI",
    "Fit",
    "record",
    "save_pairs",
    "load_pairs",
    "accuracy",
    "fit",
    "save_model",
    "load_model",
    "belief_scene",
    "save_recording",
    "load_recordings",
]

PathLike = Union[str, "os.PathLike[str]"]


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
    within ±2 mm (``plastr._core.TABLE_I_WITHIN``), ``cells`` how many cells."""

    mean: float
    std: float
    rmse: float
    within_2mm: float
    cells: int

    def __str__(self) -> str:
        return (
            f"RMSE {self.rmse * 1e3:.2f} mm, {self.mean * 1e3:+.2f} ± {self.std * 1e3:.2f} mm, "
            f"{self.within_2mm:.0%} within ±{_core.TABLE_I_WITHIN * 1e3:g} mm ({self.cells} cells)"
        )


@dataclass(frozen=True)
class TableI:
    """The paper's Table I for a set of pairs: ``swept`` (the swept rectangles' cells)
    and ``noise`` (cells no sweep touched)."""

    swept: Row
    noise: Row

    def __str__(self) -> str:
        return f"swept: {self.swept}\nnoise: {self.noise}"


def _row(sums: Tuple[int, float, float, int]) -> Row:
    cells, total, total_sq, within = sums
    if cells == 0:
        nan = float("nan")
        return Row(nan, nan, nan, nan, 0)
    mean, mean_sq = total / cells, total_sq / cells
    return Row(
        mean=mean,
        std=math.sqrt(max(mean_sq - mean * mean, 0.0)),
        rmse=math.sqrt(mean_sq),
        within_2mm=within / cells,
        cells=cells,
    )


def _scenes(pairs: Sequence[Pair], scene: Union[Scene, Sequence[Scene]]) -> List[Scene]:
    if not pairs:
        raise InvalidValueError("pairs must hold at least one pair")
    scenes = [scene] * len(pairs) if isinstance(scene, Scene) else list(scene)
    if len(scenes) != len(pairs):
        raise InvalidValueError(f"scene must be one scene or one per pair, got {len(scenes)} for {len(pairs)} pairs")
    for i, (p, sc) in enumerate(zip(pairs, scenes)):
        if not isinstance(sc, Scene):
            raise InvalidTypeError(f"scene[{i}] must be a plastr.Scene, got {type(sc).__name__}")
        if not isinstance(p, Pair):
            raise InvalidTypeError(f"pairs[{i}] must be a plastr.calibration.Pair, got {type(p).__name__}")
    return scenes


_Sums = Tuple[Tuple[int, float, float, int], Tuple[int, float, float, int]]


def _sums(pairs: Sequence[Pair], scenes: Sequence[Scene], model: Optional[Model]) -> _Sums:
    args = [(sc, p.before, p.sweep.start, p.sweep.goal, p.after, p.buffer) for p, sc in zip(pairs, scenes)]
    return _core.table_i(args, model)


def accuracy(pairs: Sequence[Pair], scene: Union[Scene, Sequence[Scene]], model: Optional[Model] = None) -> TableI:
    """Table I of ``pairs`` for the simulator of ``scene`` under ``model`` (None:
    Algorithm 1): ``scene`` is the one the pairs' sweeps were planned on (its grid,
    work area, trowel and target height, which stays fixed over an episode; on a robot,
    the scene ingested from the first measurement), or one scene per pair, to pool
    pairs of several walls. Only measured cells in the work area count."""
    pairs = list(pairs)
    swept, noise = _sums(pairs, _scenes(pairs, scene), model)
    return TableI(swept=_row(swept), noise=_row(noise))


@dataclass(frozen=True)
class Fit:
    """What :func:`fit` found: the ``model``, Table I of the pairs under the starting
    model (``before``) and under it (``after``), and the models it scored."""

    model: Model
    before: TableI
    after: TableI
    evaluations: int

    def __str__(self) -> str:
        return f"{self.model}\nbefore:\n{self.before}\nafter:\n{self.after}"


#: The ranges :func:`fit` searches, each field's ``search`` in the core's table
#: (``rust/sim/model.rs``): a factor on the nominal value on a log scale (b, capacity:
#: a quarter to four times), or the fraction itself.
FIT_RANGES: Dict[str, Tuple[float, float]] = {
    f["name"]: (f["search"][0], f["search"][1]) for f in _core.field_tables()["Model"] if f["search"] is not None
}
_LOG = tuple(f["name"] for f in _core.field_tables()["Model"] if f["search"] is not None and f["search"][2])


def fit(
    pairs: Sequence[Pair],
    scene: Union[Scene, Sequence[Scene]],
    start: Optional[Model] = None,
    evaluations: int = 200,
) -> Fit:
    """The :class:`plastr.Model` under which the simulator predicts ``pairs`` best: the
    least mean squared one-step error over the work area's measured cells (as
    :func:`accuracy`), found by a pattern search over the parameters of
    :data:`FIT_RANGES` from ``start`` (None: the nominal model), halving its step when
    no move helps, with at most ``evaluations`` models scored. Deterministic; the
    pairs are scored in parallel in the core."""
    if isinstance(evaluations, bool) or not isinstance(evaluations, int):
        raise InvalidTypeError(f"evaluations must be an int, got {type(evaluations).__name__}")
    if not 1 <= evaluations <= 100_000:
        raise InvalidValueError(f"evaluations must lie in 1..100000, got {evaluations}")
    if start is not None and not isinstance(start, Model):
        raise InvalidTypeError(f"start must be a plastr.Model, got {type(start).__name__}")
    pairs = list(pairs)
    scenes = _scenes(pairs, scene)
    start = start or Model()
    b0 = scenes[0].trowel.b
    # a factor's nominal value is the default, or for b (default None) the trowel's
    nominal = {k: b0 if k == "b" else float(getattr(Model(), k)) for k in _LOG}

    def to_unit(m: Model) -> List[float]:
        out = []
        for k, (lo, hi) in FIT_RANGES.items():
            v = getattr(m, k)
            if k == "b" and v is None:
                v = b0
            if k in _LOG:
                u = math.log(v / nominal[k] / lo) / math.log(hi / lo)
            else:
                u = (v - lo) / (hi - lo)
            out.append(min(max(u, 0.0), 1.0))
        return out

    def to_model(u: Sequence[float]) -> Model:
        kw: Dict[str, Any] = {}
        for x, (k, (lo, hi)) in zip(u, FIT_RANGES.items()):
            kw[k] = nominal[k] * lo * (hi / lo) ** x if k in _LOG else lo + x * (hi - lo)
        return Model(**kw)

    count = 0

    def score(u: Sequence[float]) -> float:
        nonlocal count
        count += 1
        swept, noise = _sums(pairs, scenes, to_model(u))
        return (swept[2] + noise[2]) / max(swept[0] + noise[0], 1)

    before = accuracy(pairs, scenes, start)
    best_u = to_unit(start)
    best_model = start
    best = score(best_u)
    step = 0.25
    while step >= 1 / 256 and count < evaluations:
        moved = False
        for k in range(len(best_u)):
            for sign in (1.0, -1.0):
                if count >= evaluations:
                    break
                u = list(best_u)
                u[k] = min(max(u[k] + sign * step, 0.0), 1.0)
                if u == best_u:
                    continue
                s = score(u)
                if s < best:
                    best, best_u, best_model, moved = s, u, to_model(u), True
                    break
        if not moved:
            step /= 2
    return Fit(model=best_model, before=before, after=accuracy(pairs, scenes, best_model), evaluations=count)


MODEL_FORMAT = "plastr-model"


def save_model(model: Model, path: PathLike, report: Optional[Fit] = None) -> Path:
    """Writes ``model`` as JSON (format in the module docs), whole or not at all, with
    ``report``'s Table I before and after for people; returns the path."""
    if not isinstance(model, Model):
        raise InvalidTypeError(f"model must be a plastr.Model, got {type(model).__name__}")
    doc: Dict[str, Any] = {
        "format": MODEL_FORMAT,
        "version": 1,
        "model": model.as_dict(),
    }
    if report is not None:
        doc["fit"] = {
            "evaluations": report.evaluations,
            **{
                when: {row: vars(getattr(table, row)) for row in ("swept", "noise")}
                for when, table in (("before", report.before), ("after", report.after))
            },
        }
    out = Path(path)
    atomic_write(out, (json.dumps(doc, indent=2) + "\n").encode())
    return out


def load_model(path: PathLike) -> Model:
    """The model of a JSON file written by :func:`save_model`; a file that is not one
    raises ScenarioFileError naming it and the problem."""
    p = Path(path)
    try:
        doc = json.loads(p.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ScenarioFileError(f"{p}: not a plastr model JSON file ({e})") from e
    if not isinstance(doc, dict) or doc.get("format") != MODEL_FORMAT or not isinstance(doc.get("model"), dict):
        raise ScenarioFileError(f"{p}: not a plastr model file (no format {MODEL_FORMAT!r} with a 'model' object)")
    if doc.get("version") != 1:
        raise ScenarioFileError(f"{p}: model file version {doc.get('version')!r}, this plastr reads version 1")
    fields = doc["model"]
    unknown = sorted(set(fields) - set(Model().as_dict()))
    if unknown:
        raise ScenarioFileError(f"{p}: unknown model parameter(s) {', '.join(map(repr, unknown))}")
    try:
        return Model(**fields)
    except (InvalidValueError, InvalidTypeError) as e:
        raise ScenarioFileError(f"{p}: {e}") from e


def record(world: World, planner: Planner, actions: int = 20, frames: int = 1) -> List[Pair]:
    """``planner`` trowels ``world`` in the paper's closed loop (``Loop.plain()``: each
    sweep planned on the raw measurement) for ``actions`` sweeps; every executed sweep
    becomes a :class:`Pair` of the wall measured before and after it (median of
    ``frames`` depth images), with the buffer the model predicted before it."""
    if not isinstance(world, World):
        raise InvalidTypeError(f"world must be a plastr.World, got {type(world).__name__}")
    pairs: List[Pair] = []

    def keep(before: ElevationMap, sweep: Sweep, after: ElevationMap, buffer: npt.NDArray[np.float64]) -> None:
        pairs.append(Pair(before, sweep, after, buffer))

    closed_loop(world, planner, actions, frames, on_sweep=keep, loop=Loop.plain())
    return pairs


def belief_scene(world: World, pairs: Sequence[Pair]) -> Scene:
    """The scene ``pairs`` recorded from ``world`` were planned on, as the closed loop
    builds it: the first measurement (``pairs[0].before``) with the world's work area,
    trowel and ν; so its target height is the one the sweeps ran at."""
    s = world.scene
    return Scene(pairs[0].before, s.work_area, s.trowel, s.nu)


SCENE_FILE = "scene.npz"


def save_recording(pairs: Sequence[Pair], scene: Scene, folder: PathLike) -> Path:
    """Writes ``pairs`` (:func:`save_pairs`) and then ``scene`` as ``scene.npz`` in
    ``folder``: a folder with its scene file is a whole recording. Returns the folder."""
    out = Path(folder)
    save_pairs(pairs, out)
    buf = io.BytesIO()
    scene.save(buf)
    atomic_write(out / SCENE_FILE, buf.getvalue())
    return out


def load_recordings(folders: Sequence[PathLike]) -> Tuple[List[Pair], List[Scene]]:
    """The pairs of every recording in ``folders`` (each a recording, or a folder of
    recordings, searched one level down, in name order) and one scene per pair; the
    scenes' trowel is the default :class:`plastr.Trowel` (the scene file does not hold
    it)."""
    pairs: List[Pair] = []
    scenes: List[Scene] = []
    for f in folders:
        f = Path(f)
        found = [f] if (f / SCENE_FILE).exists() else sorted(d for d in f.iterdir() if (d / SCENE_FILE).exists())
        if not found:
            raise ScenarioFileError(f"{str(f)!r} holds no recording (a folder with {SCENE_FILE} and pair files)")
        for d in found:
            scene = Scene.load(d / SCENE_FILE)
            got = load_pairs(d)
            pairs += got
            scenes += [scene] * len(got)
    return pairs, scenes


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
    """The pairs of ``folder``'s ``*.npz`` files but ``scene.npz``, sorted by name
    (format in the module docs); a bad file raises ScenarioFileError naming it."""
    files = sorted(f for f in Path(folder).glob("*.npz") if f.name != SCENE_FILE)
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
