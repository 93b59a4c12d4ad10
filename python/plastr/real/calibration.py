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
before each sweep and the blade's load (the recorded buffer where a recording starts or
breaks; along a recording, the one the model itself predicts, since no camera sees the
load), predicts the sweep, and is compared with the measured map after it. ``swept``
is over the cells of the swept rectangle (``Simulator.footprint``), ``noise`` over the
cells no sweep of the pair touched, where the difference is the camera's (and whatever the world did beyond the blade).

:func:`fit` finds the :class:`plastr.Model` that predicts a set of pairs best, every
field by the method that sees it (:data:`METHODS`: scipy's bounded least squares for
the means, the fills' likelihood, the spreads' moments), and says each field's
uncertainty and which ones the recordings cannot identify, and why (:class:`Estimate`);
the camera's estimated error is taken out of the maps first (:func:`corrected`).
:func:`save_model` / :func:`load_model` keep the model as JSON, and
``plastr.Simulator(scene, model=...)``, ``plastr experiment --model`` run under it.

The pairs need the scene they were planned on: its target height (fixed per episode
by the first measurement, eq. 3), work area and trowel are not in the measurements.

The files (pairs, recordings, model JSON) and :class:`Pair` itself are
:mod:`plastr.real.recordings`; their names are here too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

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
    "Estimate",
    "METHODS",
    "FIT_RANGES",
    "corrected",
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
_Sums = Tuple[_Row, _Row, _Row]


def _args(pairs: Sequence[Pair], scenes: Sequence[Scene]) -> List[Tuple[Any, ...]]:
    return [(sc, p.before, p.sweep.start, p.sweep.goal, p.after, p.buffer) for p, sc in zip(pairs, scenes)]


def _sums(pairs: Sequence[Pair], scenes: Sequence[Scene], model: Optional[Model]) -> _Sums:
    return _core.table_i(_args(pairs, scenes), model)


def accuracy(pairs: Sequence[Pair], scene: Union[Scene, Sequence[Scene]], model: Optional[Model] = None) -> TableI:
    """Table I of ``pairs`` for the simulator of ``scene`` under ``model`` (None:
    Algorithm 1): ``scene`` is the one the pairs' sweeps were planned on (its grid,
    work area, trowel and target height, which stays fixed over an episode; on a robot,
    the scene ingested from the first measurement), or one scene per pair, to pool
    pairs of several walls. Only measured cells in the work area count."""
    pairs = list(pairs)
    swept, noise, _ = _sums(pairs, _scenes(pairs, scene), model)
    return TableI(swept=_row(swept), noise=_row(noise))


# ------------------------------------------------------------------ the camera's plane


def _plane(plane: Any, what: str = "camera_plane") -> Tuple[float, float, float]:
    """(offset, slope_x, slope_y) of a plane given as an object with those attributes
    (``plastr.sensing.CameraPlane``) or as three numbers."""
    if all(hasattr(plane, k) for k in _PLANE):
        values = [getattr(plane, k) for k in _PLANE]
    elif isinstance(plane, (tuple, list)) and len(plane) == 3:
        values = list(plane)
    else:
        raise InvalidTypeError(
            f"{what} must have offset, slope_x and slope_y (a CameraPlane) or be 3 numbers, got {type(plane).__name__}"
        )
    out = []
    for k, v in zip(_PLANE, values):
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise InvalidTypeError(f"{what} {k} must be a number, got {type(v).__name__}")
        if not math.isfinite(v):
            raise InvalidValueError(f"{what} {k} must be finite, got {v!r}")
        out.append(float(v))
    return (out[0], out[1], out[2])


_PLANE = ("offset", "slope_x", "slope_y")


def _minus_plane(m: _core.ElevationMap, plane: Tuple[float, float, float]) -> _core.ElevationMap:
    rows, cols = m.shape
    x = m.origin[0] + (np.arange(cols) + 0.5) * m.resolution
    y = m.origin[1] + (np.arange(rows) + 0.5) * m.resolution
    at = plane[0] + plane[1] * x[None, :] + plane[2] * y[:, None]
    return _core.ElevationMap(m.data - at, m.resolution, m.origin)


def corrected(
    pairs: Sequence[Pair],
    plane: Any,
    scene: Union[Scene, Sequence[Scene], None] = None,
) -> Tuple[List[Pair], Optional[List[Scene]]]:
    """``pairs`` with the camera's systematic error taken out: ``plane`` (measured minus
    true over the map's frame, m: ``offset`` at the frame's (0, 0), ``slope_x``,
    ``slope_y``; a ``plastr.sensing.CameraPlane`` or three numbers, or one per pair)
    subtracted at every cell centre of each measured map, before and after; and
    ``scene`` (one, or one per pair) likewise, so its target height moves by the
    plane's mean over the work area as the measured maps do (None: no scenes). Pairs
    that shared a scene and a plane share the corrected scene, and a pair's after map
    stays its successor's before map, so a recording stays one chain. Returns the
    pairs and the scenes (None without ``scene``)."""
    pairs = list(pairs)
    for i, p in enumerate(pairs):
        if not isinstance(p, Pair):
            raise InvalidTypeError(f"pairs[{i}] must be a plastr.real.calibration.Pair, got {type(p).__name__}")
    planes = _planes(plane, len(pairs))
    scenes = None if scene is None else _scenes(pairs, scene)
    maps: Dict[Tuple[int, Tuple[float, float, float]], _core.ElevationMap] = {}

    def fix(m: _core.ElevationMap, q: Tuple[float, float, float]) -> _core.ElevationMap:
        # one corrected map per map and plane, so chains stay chains
        key = (id(m), q)
        if key not in maps:
            maps[key] = _minus_plane(m, q)
        return maps[key]

    out = []
    for p, q in zip(pairs, planes):
        out.append(Pair(fix(p.before, q), p.sweep, fix(p.after, q), p.buffer))
    if scenes is None:
        return out, None
    fixed: Dict[Tuple[int, Tuple[float, float, float]], Scene] = {}
    new_scenes = []
    for sc, q in zip(scenes, planes):
        key = (id(sc), q)
        if key not in fixed:
            fixed[key] = Scene(_minus_plane(sc.elevation_map, q), sc.work_area, sc.trowel, sc.nu)
        new_scenes.append(fixed[key])
    return out, new_scenes


# ------------------------------------------------------------------ the fit

#: The ranges :func:`fit` keeps each field in, its ``search`` in the core's table
#: (``rust/sim/model.rs``): a factor on the nominal value on a log scale (b, capacity:
#: a quarter to four times), or the value itself.
FIT_RANGES: Dict[str, Tuple[float, float]] = {
    f["name"]: (f["search"][0], f["search"][1]) for f in _core.field_tables()["Model"] if f["search"] is not None
}
_LOG = tuple(f["name"] for f in _core.field_tables()["Model"] if f["search"] is not None and f["search"][2])

#: Which of :func:`fit`'s methods fits each field, by what identifies it:
#:
#: - ``means``: the fields the model's expectation (no draws) moves, fitted to the
#:   one-step residuals over blocks of :data:`BLOCK` cells, least squares (by scipy's
#:   bounded Powell search, :func:`_means`; standard errors from the residuals'
#:   Jacobian, :func:`_jacobian_errors`): b and capacity (what the blade holds and fills),
#:   edge spill (beside the sweep), deposition (the mean hold of a fill), residue and
#:   smear (the swept cells), edge failure (fills that hold less toward the border),
#:   lift-off (its ridge ahead of where a sweep ends on the wall, and the load the
#:   next sweep lacks) and its loss (the ridge's size);
#: - ``moments``: the per-cell draws, which no expectation shows, from the residuals'
#:   second moments (:func:`_moments`): the failed fills (how much the fills' rises
#:   vary about their mean hold, which the means fitted), the finish (the scraped
#:   cells' spread) and the burrs (what survives passes: a cell's residuals over two
#:   sweeps covary).
METHODS: Dict[str, Tuple[str, ...]] = {
    "means": (
        "b",
        "capacity",
        "edge_spill",
        "deposition",
        "residue",
        "smear",
        "edge_failure",
        "lift_off",
        "lift_off_lost",
    ),
    "moments": ("fill_failure", "finish_spread", "burr"),
}
#: Side of the blocks the least-squares residuals sum over, cells (12 mm at 3 mm): far
#: finer than any process's reach, coarse enough to keep the Jacobian small.
BLOCK = 4
#: The finite-difference step of the residuals' Jacobian, in units of a field's
#: range: the simulator's thresholds make its prediction piecewise, so a step must
#: move many cells' outcomes, not one.
DIFF_STEP = 0.05
#: A field this close to a bound of its unit range is on it.
SNAP = 1e-6
#: A spread below this (m) is the round-off of exact maps, not a spread.
ROUND_OFF = 1e-9
#: The share of a means step's budget its least-squares stage may take (the rest: Powell).
LEAST_SQUARES_SHARE = 0.4
#: A field whose standard error exceeds this share of its range is not identified.
MAX_RELATIVE_ERROR = 0.25
#: Two fields whose estimates correlate beyond this cannot be told apart.
MAX_CORRELATION = 0.95
#: Fewer cells than this say too little to fit a fill's or a finish's statistics from.
MIN_SPREAD_CELLS = 50
#: Bootstrap replicates (over pairs) of the moments' standard errors, and their seed.
BOOTSTRAP = 200
BOOTSTRAP_SEED = 0
#: The largest finish spread a model takes (the core's check).
MAX_FINISH_SPREAD: float = next(f["max"] for f in _core.field_tables()["Model"] if f["name"] == "finish_spread")


@dataclass(frozen=True)
class Estimate:
    """One fitted field: its ``value``, ``std_error`` (same units; inf where the
    recordings say nothing of it), the ``method`` of :data:`METHODS` that fitted it,
    and whether the recordings ``identified`` it, with ``why`` not where they did not
    (empty otherwise); ``flat``: no map of the recordings changes with it, so
    :func:`fit` keeps its starting value."""

    value: float
    std_error: float
    method: str
    identified: bool
    why: str = ""
    flat: bool = False

    def __str__(self) -> str:
        se = "?" if not math.isfinite(self.std_error) else f"{self.std_error:.3g}"
        out = f"{self.value:.4g} ± {se} ({self.method})"
        return out if self.identified else f"{out}, not identified: {self.why}"


@dataclass(frozen=True)
class Fit:
    """What :func:`fit` found: the ``model``, Table I of the pairs under the starting
    model (``before``) and under it (``after``), the models it scored
    (``evaluations``), each field's :class:`Estimate` (``estimates``; empty where
    :func:`fit` was asked for no uncertainty) and the camera plane taken out of the
    maps first (``camera_plane``, (offset, slope_x, slope_y) per pair; None: none)."""

    model: Model
    before: TableI
    after: TableI
    evaluations: int
    estimates: Dict[str, Estimate] = field(default_factory=dict)
    camera_plane: Optional[Tuple[Tuple[float, float, float], ...]] = None

    @property
    def unidentified(self) -> Dict[str, str]:
        """The fields the recordings cannot identify, and why."""
        return {k: e.why for k, e in self.estimates.items() if not e.identified}

    def __str__(self) -> str:
        lines = [str(self.model)]
        lines += [f"  {k}: {e}" for k, e in self.estimates.items()]
        return "\n".join(lines + [f"before:\n{self.before}", f"after:\n{self.after}"])

    def report_json(self) -> Dict[str, Any]:
        """What a model file keeps of the fit (:func:`plastr.real.recordings.save_model`)."""

        def finite(v: float) -> Optional[float]:  # JSON has no inf
            return v if math.isfinite(v) else None

        return {
            "evaluations": self.evaluations,
            **{
                when: {row: vars(getattr(table, row)) for row in ("swept", "noise")}
                for when, table in (("before", self.before), ("after", self.after))
            },
            "fields": {k: {**vars(e), "std_error": finite(e.std_error)} for k, e in self.estimates.items()},
            "camera_plane": None if self.camera_plane is None else [list(q) for q in self.camera_plane],
        }


class _Spent(Exception):
    """The fit's evaluations are spent."""


class _Objective:
    """The pairs as the core takes them, and every model scored on them, counted."""

    def __init__(self, pairs: Sequence[Pair], scenes: Sequence[Scene], evaluations: int) -> None:
        self.args = _args(pairs, scenes)
        self.b0 = scenes[0].trowel.b
        self.left = evaluations
        self.count = 0

    def data(self, model: Model, budgeted: bool = True) -> Dict[str, Any]:
        if budgeted:
            if self.left <= 0:
                raise _Spent
            self.left -= 1
            self.count += 1
        out: Dict[str, Any] = _core.fit_data(self.args, model, BLOCK)
        return out

    # a means field's unit coordinate: its place in its range (log for factors)
    def nominal(self, k: str) -> float:
        return self.b0 if k == "b" else float(getattr(Model(), k))

    def to_unit(self, k: str, v: Optional[float]) -> float:
        lo, hi = FIT_RANGES[k]
        v = self.b0 if v is None else v
        u = math.log(v / self.nominal(k) / lo) / math.log(hi / lo) if k in _LOG else (v - lo) / (hi - lo)
        return min(max(u, 0.0), 1.0)

    def from_unit(self, k: str, u: float) -> float:
        lo, hi = FIT_RANGES[k]
        return self.nominal(k) * lo * (hi / lo) ** u if k in _LOG else lo + u * (hi - lo)

    def per_unit(self, k: str, v: float) -> float:
        """d value / d unit at ``v``."""
        lo, hi = FIT_RANGES[k]
        return v * math.log(hi / lo) if k in _LOG else hi - lo


def _with(model: Model, **kw: Any) -> Model:
    return Model(**{**model.as_dict(), **kw})


def _means(obj: _Objective, model: Model, names: Sequence[str], budget: int) -> Model:
    """The means' step: ``names`` of ``model`` that minimise the block residuals' sum
    of squares within their ranges, at most ``budget`` models scored, the best seen
    kept: scipy's bounded trust-region least squares first (each step moves every
    field, from the residuals' Jacobian), with at most :data:`LEAST_SQUARES_SHARE` of
    the budget, then scipy's bounded Powell search from the best seen (derivative-free:
    the simulator's thresholds make its prediction piecewise in the fields, which
    stalls a Gauss–Newton step's model of it short of the optimum)."""
    from scipy.optimize import least_squares, minimize  # type: ignore[import-untyped]

    x0 = np.array([obj.to_unit(k, getattr(model, k)) for k in names])
    best: List[Any] = [math.inf, x0]
    spend = [budget]

    last: Dict[bytes, npt.NDArray[np.float64]] = {}

    def residuals(u: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        # on the bounds exactly where scipy's interior start leaves a field a hair off
        # them: a process off stays off, and the simulator's fast walk stays open
        u = np.where(u < SNAP, 0.0, np.where(u > 1.0 - SNAP, 1.0, u))
        if u.tobytes() in last:  # the Jacobian's base point: scored just before
            return last[u.tobytes()]
        if spend[0] <= 0:
            raise _Spent
        spend[0] -= 1
        r: npt.NDArray[np.float64] = obj.data(_with(model, **dict(zip(names, map(obj.from_unit, names, u)))))["blocks"]
        last.clear()
        last[u.tobytes()] = r
        c = float(r @ r)
        if c < best[0]:
            best[0], best[1] = c, u
        return r

    def jacobian(u: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        # forward differences, stepping inward at a bound (scipy's own finite
        # differences gave a field starting on its bound no column)
        u = np.clip(u, 0.0, 1.0)
        r0 = residuals(u)
        out = np.empty((len(r0), len(u)))
        for j in range(len(u)):
            step = DIFF_STEP if u[j] + DIFF_STEP <= 1.0 else -DIFF_STEP
            v = u.copy()
            v[j] += step
            out[:, j] = (residuals(v) - r0) / step
        return out

    stop = budget - int(LEAST_SQUARES_SHARE * budget)
    try:
        residuals(x0)  # the start itself, so the step never ends worse than it
        # the least-squares stage may start on the bounds (0: a process off); scipy
        # moves such a start just inside
        spend[0] = budget - stop
        least_squares(residuals, x0, jac=jacobian, bounds=(0.0, 1.0), method="trf", x_scale="jac")
    except _Spent:
        pass
    spend[0] += stop
    try:
        minimize(
            lambda u: float((lambda r: r @ r)(residuals(u))),
            best[1],
            method="Powell",
            bounds=[(0.0, 1.0)] * len(names),
            options={"xtol": 1e-2, "ftol": 1e-6},
        )
    except _Spent:
        pass
    # a field the search left where it was keeps its value exactly (no round trip)
    moved = {k: obj.from_unit(k, u) for k, u, u0 in zip(names, best[1], x0) if u != u0}
    return _with(model, **moved)


def _inverse(a: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """The inverse of a symmetric matrix, infinite along directions it does not
    constrain (the pseudo-inverse's null space)."""
    vals, vecs = np.linalg.eigh(a)
    tiny = vals <= 1e-12 * max(float(np.max(np.abs(vals))), 1e-300)
    inv: npt.NDArray[np.float64] = (vecs[:, ~tiny] / vals[~tiny]) @ vecs[:, ~tiny].T
    flat = np.any(np.abs(vecs[:, tiny]) > 1e-6, axis=1) if tiny.any() else np.zeros(len(a), bool)
    inv[flat, flat] = math.inf
    return inv


def _correlation(cov: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
    with np.errstate(invalid="ignore", divide="ignore"):
        out: npt.NDArray[np.float64] = cov / np.outer(sd, sd)
    return np.where(np.isfinite(out), out, 0.0)


def _corr_note(names: Sequence[str], corr: npt.NDArray[np.float64]) -> str:
    """ "" (the fields are told apart), or which pair of ``names`` is not (for
    :func:`_judge`, joined by ``|`` per field: ``name:other:rho``)."""
    notes = []
    for i, a in enumerate(names):
        for j, b in enumerate(names):
            if j != i and abs(corr[i, j]) > MAX_CORRELATION:
                notes.append(f"{a}:{b}:{corr[i, j]:.3f}")
    return "|".join(notes)


def _moments(
    data: Dict[str, Any], model: Model, kept: float, uncertainty: bool
) -> Tuple[Model, Dict[str, Tuple[float, float]], Dict[str, str]]:
    """The moments' step: the per-cell spreads, which the model's expectation does not
    show, each from the residuals' second moments, divided by ``kept`` (the share of a
    per-cell variance the camera's maps keep, :func:`fit`'s ``cell_variance_kept``):

    - ``burr``: the covariance of the residuals of cells two sweeps of one wall worked
      (a burr is each cell's own, and every pass leaves it);
    - ``finish_spread``: the variance of the scraped cells' residuals less the burr's,
      the camera's after the sweep and the share of the camera's before it that the
      residue keeps (the prediction starts from a measured map);
    - ``fill_failure``: the variance of the interior fills' rise per deficit beyond the
      camera's and the finish's is the hold's, a Bernoulli draw of ``deposition``: its
      variance ``deposition² f (1 − f)`` with the mean hold ``deposition (1 − f)`` the
      means fitted kept, so ``deposition`` follows (at most 1).

    The camera's variance per measurement is half that of the unswept cells'
    differences. Standard errors by a bootstrap over pairs (:data:`BOOTSTRAP`,
    seeded). Returns the model, each field's (value, standard error) and why a field
    was not fitted."""
    twice, scraped, noise, fills = data["twice"], data["scraped"], data["noise"], data["fills"]
    count = len(twice)
    inner = fills[fills[:, 3] == 0]
    pair = inner[:, 0].astype(int)
    ratio = inner[:, 2] / inner[:, 1]
    per_pair = np.stack(
        [
            np.bincount(pair, weights=w, minlength=count)
            for w in (np.ones(len(ratio)), ratio, ratio**2, inner[:, 1] ** -2.0)
        ],
        axis=1,
    )
    hold = model.deposition * (1.0 - model.fill_failure)
    why: Dict[str, str] = {}

    def estimate(rows: npt.NDArray[np.int64]) -> Tuple[float, ...]:
        t, s, n, f = (a[rows].sum(axis=0) for a in (twice, scraped, noise, per_pair))
        camera = (n[2] / n[0] - (n[1] / n[0]) ** 2) / 2 if n[0] > 0 else 0.0
        burr_sq = max(t[3] / t[0] - (t[1] / t[0]) * (t[2] / t[0]), 0.0) / kept if t[0] > 0 else 0.0
        spread = s[2] / s[0] - (s[1] / s[0]) ** 2 if s[0] > 0 else 0.0
        finish_sq = max((spread - camera * (1 + model.residue**2)) / kept - burr_sq, 0.0)
        failure = model.fill_failure
        if f[0] > 0 and hold > 0:
            var, inv_sq = f[2] / f[0] - (f[1] / f[0]) ** 2, f[3] / f[0]
            for _ in range(4):  # the noise terms depend on the split itself
                dep = hold / (1 - failure)
                noise_r = camera * inv_sq * (1 + failure + (1 - failure) * (1 - dep) ** 2)
                finish_r = kept * (1 - failure) * (finish_sq + burr_sq) * inv_sq
                odds = max(var - noise_r - finish_r, 0.0) / (kept * hold**2)
                failure = min(odds / (1 + odds), FIT_RANGES["fill_failure"][1], 1 - hold)
        # a spread of round-off (a model world seen exactly) is none
        return tuple(0.0 if v < ROUND_OFF else v for v in (math.sqrt(burr_sq), math.sqrt(finish_sq))) + (failure,)

    every = np.arange(count)
    burr, finish, failure = estimate(every)
    ses = (math.nan, math.nan, math.nan)
    if uncertainty:
        rng = np.random.default_rng(BOOTSTRAP_SEED)
        reps = np.array([estimate(rng.integers(0, count, count)) for _ in range(BOOTSTRAP)])
        ses = (float(reps[:, 0].std()), float(reps[:, 1].std()), float(reps[:, 2].std()))
    kw: Dict[str, float] = {}
    out: Dict[str, Tuple[float, float]] = {}
    if twice[:, 0].sum() >= MIN_SPREAD_CELLS:
        kw["burr"] = min(burr, MAX_FINISH_SPREAD)
        out["burr"] = (kw["burr"], ses[0])
    else:
        why["burr"] = (
            f"only {int(twice[:, 0].sum())} cells were worked by two sweeps of one wall (at least "
            f"{MIN_SPREAD_CELLS}): a burr is an offset that survives passes, which one pass per cell cannot show"
        )
    if scraped[:, 0].sum() >= MIN_SPREAD_CELLS and noise[:, 0].sum() >= MIN_SPREAD_CELLS:
        kw["finish_spread"] = min(finish, MAX_FINISH_SPREAD)
        out["finish_spread"] = (kw["finish_spread"], ses[1])
    else:
        why["finish_spread"] = (
            f"only {int(scraped[:, 0].sum())} scraped cells from 2 mm or more above the plane "
            f"(at least {MIN_SPREAD_CELLS})"
        )
    if len(inner) >= MIN_SPREAD_CELLS and hold > 0:
        kw["fill_failure"] = failure
        kw["deposition"] = min(hold / (1 - failure), 1.0)
        out["fill_failure"] = (failure, ses[2])
    else:
        why["fill_failure"] = (
            f"only {len(inner)} fills from 2 mm or more below the plane away from the border (at least "
            f"{MIN_SPREAD_CELLS}): the means show only the hold deposition × (1 − fill_failure)"
        )
    return _with(model, **kw), out, why


def _jacobian_errors(
    obj: _Objective, model: Model, names: Sequence[str]
) -> Tuple[Dict[str, float], npt.NDArray[np.float64], npt.NDArray[np.float64], Dict[str, Any]]:
    """Standard errors of the means' fields at ``model``: the sandwich
    (cluster-robust, the pairs the clusters) of the block residuals' forward-difference
    Jacobian, so cells' unequal spreads (draws the expectation does not see) and
    errors shared within a pair do not make it overconfident. Costs len(names) + 1
    models, beyond the fit's. Returns the errors, the Jacobian's column norms, the
    correlation matrix and the data at ``model``."""
    base = obj.data(model, budgeted=False)
    r0 = base["blocks"]
    u0 = np.array([obj.to_unit(k, getattr(model, k)) for k in names])
    jac = np.zeros((len(r0), len(names)))
    for j, k in enumerate(names):
        step = DIFF_STEP if u0[j] + DIFF_STEP <= 1.0 else -DIFF_STEP
        r = obj.data(_with(model, **{k: obj.from_unit(k, u0[j] + step)}), budgeted=False)["blocks"]
        jac[:, j] = (r - r0) / step
    bread = _inverse(jac.T @ jac)
    edges = np.concatenate([[0], np.cumsum(base["block_counts"])]).astype(int)
    meat = np.zeros((len(names), len(names)))
    for a, b in zip(edges[:-1], edges[1:]):
        g = jac[a:b].T @ r0[a:b]
        meat += np.outer(g, g)
    finite = np.isfinite(np.diag(bread))
    cov = np.full_like(bread, math.inf)
    sub = np.ix_(finite, finite)
    cov[sub] = bread[sub] @ meat[sub] @ bread[sub]
    errors = {
        k: abs(obj.per_unit(k, float(getattr(model, k) if getattr(model, k) is not None else obj.b0)))
        * math.sqrt(max(cov[j, j], 0.0))
        for j, k in enumerate(names)
    }
    return errors, np.linalg.norm(jac, axis=0), _correlation(np.where(np.isfinite(cov), cov, 0.0)), base


def fit(
    pairs: Sequence[Pair],
    scene: Union[Scene, Sequence[Scene]],
    start: Optional[Model] = None,
    evaluations: int = 200,
    fit_spreads: bool = True,
    camera_plane: Any = None,
    uncertainty: bool = True,
    cell_variance_kept: float = 1.0,
) -> Fit:
    """The :class:`plastr.Model` under which the simulator predicts ``pairs`` best,
    every field fitted within its range (:data:`FIT_RANGES`) by the method of
    :data:`METHODS` that sees it, from ``start`` (None: the nominal model), alternating
    the least-squares fit of the means with the draws' moments (``fit_spreads``;
    without, ``start``'s stay), as long as the ``evaluations`` (models scored on all
    pairs) last. ``camera_plane``: the camera's estimated error
    (:func:`corrected`), taken out of every measured map first. With ``uncertainty``,
    each field's :class:`Estimate` (its standard error, and whether and why not the
    recordings identify it), at ``len(METHODS["means"]) + 1`` models beyond
    the budget. ``cell_variance_kept``: the share of a per-cell variance the camera's
    maps keep (1: a camera that resolves each cell; one that mixes each cell with its
    neighbours keeps less, and the draws' spreads look that much smaller). Deterministic;
    the pairs are scored in parallel in the core."""
    if isinstance(evaluations, bool) or not isinstance(evaluations, int):
        raise InvalidTypeError(f"evaluations must be an int, got {type(evaluations).__name__}")
    if not 1 <= evaluations <= 100_000:
        raise InvalidValueError(f"evaluations must lie in 1..100000, got {evaluations}")
    if start is not None and not isinstance(start, Model):
        raise InvalidTypeError(f"start must be a plastr.Model, got {type(start).__name__}")
    kept = _kept(cell_variance_kept)
    pairs = list(pairs)
    scenes = _scenes(pairs, scene)
    planes = None
    if camera_plane is not None:
        pairs, fixed = corrected(pairs, camera_plane, scenes)
        assert fixed is not None
        scenes = fixed
        planes = tuple(_planes(camera_plane, len(pairs)))
    start = start or Model()
    before = accuracy(pairs, scenes, start)
    obj = _Objective(pairs, scenes, evaluations)
    means = METHODS["means"]
    model = start
    moments: Dict[str, Tuple[float, float]] = {}
    moments_why: Dict[str, str] = {}
    # two rounds with the spreads (the second's means under the first's draws), the
    # first taking at most two thirds of the budget; each round's moments cost one model
    rounds = 2 if fit_spreads else 1
    for round_ in range(rounds):
        share = obj.left - (1 if fit_spreads else 0)
        if round_ == 0 and rounds == 2:
            share = max(1, (2 * share) // 3)
        if share > 0:
            model = _means(obj, model, means, share)
        if not fit_spreads:
            break
        try:
            data = obj.data(model)
        except _Spent:
            break
        model, moments, moments_why = _moments(data, model, kept, uncertainty)
    estimates: Dict[str, Estimate] = {}
    if uncertainty:
        estimates = _judge(obj, model, moments, moments_why, fit_spreads)
        # what no map changes with, the search left anywhere: it keeps its start (a
        # lift-off the recordings never saw is not one that drops the whole load)
        flat = {k: getattr(start, k) for k, e in estimates.items() if e.flat}
        if flat:
            model = model.replace(**flat)
            for k, v in flat.items():
                e = estimates[k]
                v = obj.b0 if v is None else float(v)
                estimates[k] = Estimate(v, e.std_error, e.method, e.identified, e.why, e.flat)
    return Fit(
        model=model,
        before=before,
        after=accuracy(pairs, scenes, model),
        evaluations=obj.count,
        estimates=estimates,
        camera_plane=planes,
    )


def _kept(v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise InvalidTypeError(f"cell_variance_kept must be a number, got {type(v).__name__}")
    if not 0 < v <= 1:
        raise InvalidValueError(f"cell_variance_kept must lie in (0, 1], got {v!r}")
    return float(v)


def _planes(plane: Any, count: int) -> List[Tuple[float, float, float]]:
    """One (offset, slope_x, slope_y) per pair: ``plane`` for all, or one given per pair
    (a sequence of ``count`` planes, each not a number)."""
    each = (
        isinstance(plane, (list, tuple))
        and len(plane) == count
        and not any(isinstance(v, (int, float)) and not isinstance(v, bool) for v in plane)
    )
    if each:
        return [_plane(q, f"camera_plane[{i}]") for i, q in enumerate(plane)]
    return [_plane(plane)] * count


def _judge(
    obj: _Objective,
    model: Model,
    moments: Dict[str, Tuple[float, float]],
    moments_why: Dict[str, str],
    fit_spreads: bool,
) -> Dict[str, Estimate]:
    """Each field's :class:`Estimate`: its standard error, and whether the recordings
    identify it: not where the objective is flat in it (no map changes with it, for
    the reason the recordings show), where its error spans more than
    :data:`MAX_RELATIVE_ERROR` of its range, or where it correlates with another field
    beyond :data:`MAX_CORRELATION` (the recordings cannot tell the two apart)."""
    means = METHODS["means"]
    errors, norms, corr, data = _jacobian_errors(obj, model, means)
    lands = data["lands"]
    chained = _chained(obj.args)
    flat_reason = {
        "lift_off_lost": (
            "no sweep's lift-off lands on the map (every sweep ends at or past the map's border), so what it "
            "loses on the wall shows in no map"
        )
        if not np.any(lands > 0)
        else "",
        "lift_off": (
            "no sweep's lift-off lands on the map and no pair carries the blade's load on from the one before it, "
            "so neither its ridge nor the load it takes away shows"
        )
        if not np.any(lands > 0) and not chained
        else "",
    }
    out: Dict[str, Estimate] = {}
    top = float(np.max(norms)) if len(norms) else 0.0
    for j, k in enumerate(means):
        v = getattr(model, k)
        v = obj.b0 if v is None else float(v)
        lo, hi = FIT_RANGES[k]
        span = abs(obj.from_unit(k, 1.0) - obj.from_unit(k, 0.0))
        why = ""
        flat = bool(norms[j] <= 1e-9 * max(top, 1e-300) or flat_reason.get(k))
        if flat:
            why = flat_reason.get(k) or "flat objective: no map of these recordings changes with it"
        else:
            others = [(means[i], corr[j, i]) for i in range(len(means)) if i != j and abs(corr[j, i]) > MAX_CORRELATION]
            if others:
                o, rho = max(others, key=lambda t: abs(t[1]))
                why = f"cannot be told apart from {o} (correlation {rho:+.3f})"
            elif not errors[k] <= MAX_RELATIVE_ERROR * span:
                why = f"weakly determined: its standard error is {errors[k] / span:.0%} of its range"
        out[k] = Estimate(v, errors[k] if not why.startswith("no sweep") else math.inf, "means", not why, why, flat)
    for k in METHODS["moments"]:
        v = float(getattr(model, k))
        if not fit_spreads:
            out[k] = Estimate(v, math.inf, "moments", False, "not fitted (fit_spreads=False)")
            continue
        if k not in moments:
            out[k] = Estimate(v, math.inf, "moments", False, moments_why.get(k, ""))
            continue
        se = moments[k][1]
        lo, hi = FIT_RANGES[k]
        why = "" if se <= MAX_RELATIVE_ERROR * (hi - lo) else f"weakly determined: its standard error is {se:.3g} m"
        out[k] = Estimate(v, se, "moments", not why, why)
    return {k: out[k] for k in FIT_RANGES}


def _chained(args: Sequence[Tuple[Any, ...]]) -> bool:
    """Whether any pair carries on from the one before (the core's rule: same scene,
    its before map the other's after map), so a model's buffer is carried along."""
    return any(a[0] is b[0] and np.array_equal(a[4].data, b[1].data) for a, b in zip(args, args[1:]))


def spreads(
    pairs: Sequence[Pair],
    scene: Union[Scene, Sequence[Scene]],
    model: Model,
    cell_variance_kept: float = 1.0,
    uncertainty: bool = False,
) -> Model:
    """``model`` with the per-cell randomness ``pairs`` show (:func:`fit`'s second step;
    the least-squares fit of the means cannot see it, since the model predicts its
    expectation): ``fill_failure`` (and ``deposition`` with it, the mean hold kept),
    ``burr`` and ``finish_spread`` (:func:`_moments`); each left as ``model`` has it
    where too few cells show it. One model scored."""
    kept = _kept(cell_variance_kept)
    pairs = list(pairs)
    scenes = _scenes(pairs, scene)
    data = _Objective(pairs, scenes, 1).data(model)
    model, _, _ = _moments(data, model, kept, uncertainty)
    return model
