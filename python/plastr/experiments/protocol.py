"""The paper's real-world protocol (section IV-D, Table III bottom): each planner
trowels a wall in the paper's loop, and a run ends when its measured result has
converged after at least 15 actions; every metric is the camera's. This module holds
the paper's real rows and the convergence rule, and cuts real-world records
(``plastr experiment --world real --actions 40``) where the rule ends them.

The paper does not say what "converged" means. :func:`converged_at` is this
project's rule, applied to every row alike: a run ends at the first action k ≥
:data:`MIN_ACTIONS` at which the measured completed area gained less than
:data:`PLATEAU` over the last :data:`WINDOW` actions (a plateau of the paper's main
metric, as seen by the camera), and at :data:`MAX_ACTIONS` at the latest. Deciding
after the run on the record's measurements is the same as deciding during it: an
episode's first k actions do not depend on the ones after them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, List, Protocol, Sequence, Tuple

import numpy as np

from ..errors import ExperimentError
from .records import Record, StateMetrics

__all__ = [
    "PAPER_REAL",
    "MIN_ACTIONS",
    "MAX_ACTIONS",
    "WINDOW",
    "PLATEAU",
    "PAPER_TABLE_I",
    "FITTED",
    "MATCHED",
    "converged",
    "converged_at",
    "cuts_by_planner",
    "row_means",
    "misfit",
    "Cut",
    "cut",
    "protocol_table",
]

#: Table III, the paper's real rows (its robot, 5 runs on a vertical and 5 on a
#: horizontal surface, the Azure Kinect's measurements): (mean, SD) of completed area,
#: V_norm, RMSE [mm] and trowel distance [m].
PAPER_REAL: Dict[str, Tuple[Tuple[float, float], ...]] = {
    "random": ((0.573, 0.108), (0.766, 0.074), (2.626, 0.577), (8.108, 1.73)),
    "strips": ((0.693, 0.038), (0.734, 0.066), (2.148, 0.113), (10.049, 0.65)),
    "plastr-greedy": ((0.657, 0.057), (0.792, 0.060), (1.973, 0.176), (14.546, 1.54)),
    "plastr-strips": ((0.682, 0.066), (0.824, 0.028), (1.997, 0.204), (10.807, 1.17)),
    "plastr-random": ((0.702, 0.046), (0.781, 0.059), (2.008, 0.234), (11.475, 2.14)),
}
#: Table I, the paper's one-stroke gap per surface and the camera's noise (rows
#: "Vertical", "Horizontal", "Noise"): the RMSE [mm] and the area within ±2 mm.
PAPER_TABLE_I: Dict[str, Tuple[float, float]] = {
    "vertical": (1.95, 0.70),
    "horizontal": (1.38, 0.84),
    "noise": (0.78, 0.99),
}
#: The fitted rows: the baselines, which have no parameters of their own.
FITTED = ("random", "strips")
#: The metrics of PAPER_REAL that a fit matches (the distance follows the rule).
MATCHED = ("completed area", "V_norm", "RMSE")
#: The paper's minimum: no run ended before 15 actions.
MIN_ACTIONS = 15
#: The latest a run ends (the paper gives none; its runs ended well before).
MAX_ACTIONS = 40
#: The plateau: less than PLATEAU of measured completed area gained over WINDOW actions.
WINDOW = 5
PLATEAU = 0.01


class _Measured(Protocol):
    @property
    def completed_area(self) -> float: ...


def converged(measured: Sequence[_Measured]) -> bool:
    """Whether the rule ends a run after the last of ``measured`` (its camera's
    metrics: the initial measurement's, then one after each action, k of them): k ≥
    :data:`MAX_ACTIONS`, or k ≥ :data:`MIN_ACTIONS` and ``completed[k] -
    completed[k - WINDOW] < PLATEAU``. An experiment's episodes end by it with
    ``end="converged"`` (:class:`plastr.experiments.records.Settings`)."""
    k = len(measured) - 1
    if k >= MAX_ACTIONS:
        return True
    return k >= MIN_ACTIONS and measured[k].completed_area - measured[k - WINDOW].completed_area < PLATEAU


def converged_at(measured: Sequence[_Measured]) -> int:
    """The action at which the rule ends a run whose camera measurements are
    ``measured`` (the initial one, then one after each action): the first k at which
    :func:`converged` says so. The run must hold at least MIN_ACTIONS actions; one that
    holds fewer than MAX_ACTIONS without converging ends at its last (an episode ended
    by the rule and padded after it ends where the rule ended it)."""
    actions = len(measured) - 1
    if actions < MIN_ACTIONS:
        raise ExperimentError(f"the protocol needs at least {MIN_ACTIONS} actions, the run holds {actions}")
    for k in range(MIN_ACTIONS, min(actions, MAX_ACTIONS) + 1):
        if converged(measured[: k + 1]):
            return k
    return min(actions, MAX_ACTIONS)


@dataclass(frozen=True)
class Cut:
    """A real-world record where the protocol ends it: its action and the measured and
    true metrics there (the trowel distance is the same in both)."""

    record: Record
    actions: int
    measured: StateMetrics
    true: StateMetrics


def cut(record: Record) -> Cut:
    """``record`` cut where :func:`converged_at` ends it; it must be a real-world record
    (with camera measurements)."""
    if record.measured_metrics is None:
        raise ExperimentError(
            f"{record.scenario} / {record.planner} has no camera measurements: run it in --world real"
        )
    k = converged_at(record.measured_metrics)
    return Cut(record, k, record.measured_metrics[k], record.metrics[k])


def cuts_by_planner(records: Sequence[Record]) -> Dict[str, List[Cut]]:
    """Each planner's records of ``records``, in their order, cut where the rule ends them."""
    rows: Dict[str, List[Cut]] = {}
    for r in records:
        rows.setdefault(r.planner, []).append(cut(r))
    return rows


def row_means(records: Sequence[Record]) -> Dict[str, Tuple[float, float, float, float]]:
    """Per planner, the protocol's mean measured completed area, V_norm, RMSE [mm] and
    the trowel distance [m] over ``records``, each cut where the rule ends it."""
    return {
        name: (
            float(np.mean([c.measured.completed_area for c in cuts])),
            float(np.mean([c.measured.v_norm for c in cuts])),
            float(np.mean([c.measured.rmse * 1e3 for c in cuts])),
            float(np.mean([c.true.trowel_distance for c in cuts])),
        )
        for name, cuts in cuts_by_planner(records).items()
    }


def misfit(records: Sequence[Record]) -> Dict[str, float]:
    """How far the rows of ``records`` lie from the paper's real rows, in the paper's
    SDs: ``{"random completed area": (mean - paper) / SD, ...}``, for each planner of
    ``records`` with a paper row and each metric of :data:`MATCHED`."""
    out: Dict[str, float] = {}
    for name, means in row_means(records).items():
        paper = PAPER_REAL.get(name)
        if paper is None:
            continue
        for metric, m, (mean, sd) in zip(MATCHED, means, paper):
            out[f"{name} {metric}"] = (m - mean) / sd
    return out


def _mean_sd(values: Sequence[float]) -> str:
    """``mean ± SD`` with the sample SD, as the paper gives its rows over 5 runs (the
    experiment reports' cells use the population std, :func:`report.mean_sd`)."""
    a = np.asarray(values, dtype=float)
    return f"{a.mean():.3f} ± {a.std(ddof=1) if len(a) > 1 else 0.0:.3f}"


def protocol_table(records: Sequence[Record]) -> str:
    """Markdown: per planner, the protocol's measured completed area, V_norm and RMSE
    (mean ± SD over the runs, as the paper's), the true ones, the trowel distance and
    the actions, beside the paper's real row where it has one."""
    lines = [
        "| planner | runs | actions | measured: completed | V_norm | RMSE [mm] | true: completed | RMSE [mm] "
        "| distance [m] | paper: completed | V_norm | RMSE [mm] | distance [m] |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, cuts in cuts_by_planner(records).items():
        paper = PAPER_REAL.get(name)
        theirs = ["—"] * 4 if paper is None else [f"{m:.3f} ± {sd:.3f}" for m, sd in paper]
        cells = [
            _mean_sd([c.actions for c in cuts]),
            _mean_sd([c.measured.completed_area for c in cuts]),
            _mean_sd([c.measured.v_norm for c in cuts]),
            _mean_sd([c.measured.rmse * 1e3 for c in cuts]),
            _mean_sd([c.true.completed_area for c in cuts]),
            _mean_sd([c.true.rmse * 1e3 for c in cuts]),
            _mean_sd([c.true.trowel_distance for c in cuts]),
        ]
        lines.append(f"| {name} | {len(cuts)} | " + " | ".join(cells + theirs) + " |")
    return "\n".join(lines)
