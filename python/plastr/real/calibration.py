"""Sim-to-real calibration data and the paper's Table I: how well the planner's
simulator predicts one sweep on the wall as measured.

A :class:`Pair` (:mod:`plastr.real.recordings`) is one executed sweep between two
measurements of the wall: the measured map before it, the sweep, the measured map after
it, and (optionally) the trowel buffer the model predicted before it, which no camera
sees. :func:`plastr.real.closed_loop.record` collects pairs from the simulated real world
(:class:`plastr.World`) in the closed loop; pairs from a robot (a bag of depth frames
ingested with ``plastr ingest`` and the sweeps executed) are saved the same way and
load with :func:`load_pairs`.

:func:`accuracy` is the paper's Table I protocol (computed in ``rust/real/calibration.rs``):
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

The files (pairs, recordings, model JSON) and :class:`Pair` itself are
:mod:`plastr.real.recordings`; their names are here too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

from .. import _core
from .._core import Model
from ..errors import InvalidTypeError, InvalidValueError
from ..scene import Scene
from .recordings import (
    MODEL_FORMAT,
    SCENE_FILE,
    Pair,
    load_model,
    load_pairs,
    load_recordings,
    save_model,
    save_pairs,
    save_recording,
)

__all__ = [
    "Pair",
    "Row",
    "TableI",
    "Fit",
    "save_pairs",
    "load_pairs",
    "accuracy",
    "fit",
    "spreads",
    "save_model",
    "load_model",
    "save_recording",
    "load_recordings",
    "MODEL_FORMAT",
    "SCENE_FILE",
]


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
            raise InvalidTypeError(f"pairs[{i}] must be a plastr.real.calibration.Pair, got {type(p).__name__}")
    return scenes


_Row = Tuple[int, float, float, int]
_Sums = Tuple[_Row, _Row, _Row, Tuple[int, int]]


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
    swept, noise, _, _ = _sums(pairs, _scenes(pairs, scene), model)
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

    def report_json(self) -> Dict[str, Any]:
        """What a model file keeps of the fit (:func:`plastr.real.recordings.save_model`)."""
        return {
            "evaluations": self.evaluations,
            **{
                when: {row: vars(getattr(table, row)) for row in ("swept", "noise")}
                for when, table in (("before", self.before), ("after", self.after))
            },
        }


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
    fit_spreads: bool = True,
) -> Fit:
    """The :class:`plastr.Model` under which the simulator predicts ``pairs`` best: the
    least mean squared one-step error over the work area's measured cells (as
    :func:`accuracy`), found by a pattern search over the parameters of
    :data:`FIT_RANGES` from ``start`` (None: the nominal model), halving its step when
    no move helps, with at most ``evaluations`` models scored; then, with ``fit_spreads``,
    its per-cell randomness as the pairs show it (:func:`spreads`; without, the start's
    stays). Deterministic; the pairs are scored in parallel in the core."""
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
        swept, noise, _, _ = _sums(pairs, scenes, to_model(u))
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
    if fit_spreads:
        best_model = spreads(pairs, scenes, best_model)
    return Fit(model=best_model, before=before, after=accuracy(pairs, scenes, best_model), evaluations=count)


#: Fewer cells than this say too little to fit a spread or a share of failed fills from.
MIN_SPREAD_CELLS = 50


def spreads(pairs: Sequence[Pair], scene: Union[Scene, Sequence[Scene]], model: Model) -> Model:
    """``model`` with the per-cell randomness ``pairs`` show (:func:`fit`'s last step;
    the mean fit cannot see it, since the model predicts its expectation):

    - ``fill_failure``: the share of the cells the model filled from 2 mm or more below
      the plane whose measured rise was less than half their deficit, and
      ``deposition`` such that the expected fraction that holds,
      ``deposition·(1 − fill_failure)``, stays the mean fit's (as far as a deposition of
      at most 1 allows);
    - ``finish_spread``: the spread of the worked cells' measurements about the
      prediction beyond the camera's, whose variance is half that of the unswept
      cells' differences (two measurements).

    Each is left as ``model`` has it where fewer than :data:`MIN_SPREAD_CELLS` cells
    show it."""
    pairs = list(pairs)
    _, noise, worked, (fills, failed) = _sums(pairs, _scenes(pairs, scene), model)
    kw = model.as_dict()
    if fills >= MIN_SPREAD_CELLS:
        holds = model.deposition * (1.0 - model.fill_failure)
        kw["fill_failure"] = failed / fills
        kw["deposition"] = min(holds / (1.0 - kw["fill_failure"]), 1.0) if failed < fills else 1.0
    if worked[0] >= MIN_SPREAD_CELLS and noise[0] >= MIN_SPREAD_CELLS:
        spread_sq = _row(worked).std ** 2 - _row(noise).std ** 2 / 2.0
        kw["finish_spread"] = min(math.sqrt(max(spread_sq, 0.0)), MAX_FINISH_SPREAD)
    return Model(**kw)


#: The largest finish spread a model takes (the core's check).
MAX_FINISH_SPREAD: float = next(f["max"] for f in _core.field_tables()["Model"] if f["name"] == "finish_spread")
