"""A rerunnable study of the simulated real world: the real-world table of one suite,
world and count, each planner in the loop it was made for, ``plastr`` with the nominal
model, with the model ``plastr calibrate`` fits to recordings of the same world on
other walls, and with the world's own model.

A study lives in one folder (``plastr study --out DIR``), resumable as an experiment
is (everything in it is one of :func:`plastr.run_experiment`'s folders or a cache):

- ``study.json``: what every part shares (suite, world, the calibration's walls and
  settings); a rerun must agree with it.
- ``nominal/``: the baselines, PLASTR's three Table II presets (the paper's loop) and
  ``plastr`` (its own loop), all with the nominal model.
- ``recordings/`` and ``calibrated-model.json``: ``plastr record``'s recordings of
  the same world on walls outside the evaluated ones (:data:`CALIBRATION_WALLS`) and
  the model ``plastr calibrate`` fits to them; ``calibrated/``: ``plastr`` under it.
- ``world-model/``: ``plastr`` under the world's own model, :meth:`plastr.real.world.WorldSpec.model`.
- ``ceiling/`` (``--ceiling``): strips, the presets and ``plastr`` with more actions
  (default 40), to measure the world's ceiling: the most any row reaches.
- ``study.md`` (the table, see :func:`table`) and ``study-completed.png`` (completed
  area against trowel distance per action, every row; ``study-ceiling.png`` the same
  for the ceiling run).
"""

from __future__ import annotations

import dataclasses
import inspect
import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from .. import scenarios
from .._core import Model
from .._files import atomic_write
from ..errors import ExperimentError, InvalidTypeError
from ..real import calibration
from ..real.closed_loop import belief_scene
from ..real.closed_loop import record as record_pairs
from ..real.world import WorldSpec
from .driver import make_planner, planner_seed, resolve_scenarios, run_experiment
from .records import Record, load_scene
from .report import mean_sd

__all__ = [
    "CALIBRATION_WALLS",
    "PAPER_ROWS",
    "CEILING_ROWS",
    "StudyRow",
    "Study",
    "record_walls",
    "run_study",
    "table",
    "STUDY",
    "TABLE",
    "FIGURE",
]

PathLike = Union[str, "Path"]

STUDY = "study.json"
TABLE = "study.md"
FIGURE = "study-completed.png"
CEILING_FIGURE = "study-ceiling.png"
MODEL = "calibrated-model.json"
#: The walls of a suite the calibration records on, outside every evaluated count
#: (a study evaluates at most the first 40): six walls, as ``plastr record``'s default.
CALIBRATION_WALLS = tuple(range(40, 46))
#: The planners made for the paper's loop, in the table's order (the paper's Table II).
PAPER_ROWS = ("strips", "random", "high-to-low", "plastr-greedy", "plastr-strips", "plastr-random")
#: The rows of the ceiling run: strips, the presets and the project's planner.
CEILING_ROWS = ("strips", "plastr-greedy", "plastr-strips", "plastr-random", "plastr")
#: The project's planner, in its own loop.
PLASTR = "plastr"
#: Defaults of a study: the issue's 13 walls, and the ceiling at twice the 20 actions.
COUNT = 13
CEILING_ACTIONS = 40
#: Sweeps recorded per calibration wall, as ``plastr record``'s default.
RECORD_ACTIONS = 10


@dataclass(frozen=True)
class StudyRow:
    """One row of the table: ``planner`` under the model ``model`` ("nominal",
    "calibrated", "world"), its episodes in the sub-folder ``folder``."""

    label: str
    planner: str
    model: str
    folder: str


def _rows() -> List[StudyRow]:
    rows = [StudyRow(p, p, "nominal", "nominal") for p in PAPER_ROWS]
    rows.append(StudyRow(PLASTR, PLASTR, "nominal", "nominal"))
    rows.append(StudyRow(f"{PLASTR} [calibrated]", PLASTR, "calibrated", "calibrated"))
    rows.append(StudyRow(f"{PLASTR} [world model]", PLASTR, "world", "world-model"))
    return rows


def record_walls(
    out: PathLike,
    walls: Sequence[Tuple[str, str]],
    spec: WorldSpec,
    planner: str = "strips",
    actions: int = 10,
    frames: int = 1,
    seed: int = 0,
    log: bool = True,
) -> Tuple[List[Any], List[Any]]:
    """What ``plastr record`` does: ``planner`` trowels each wall of ``walls`` (name,
    source) in the world ``spec`` (its seed per wall :func:`planner_seed` (name,
    ``seed``)) in the paper's loop, and each wall's pairs go to a folder ``out/<name>``
    (kept: a folder recorded before is read back, so a rerun resumes). Returns the
    pairs and the scene each was planned on."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    pairs: List[Any] = []
    scenes: List[Any] = []
    for i, (name, source) in enumerate(walls):
        folder = out / name
        if (folder / calibration.SCENE_FILE).exists():  # recorded before: resume
            got, sc = calibration.load_recordings([folder])
            scene = sc[0]
            said = f"{len(got)} pairs already recorded"
        else:
            s = planner_seed(name, seed)
            world = spec.world(load_scene(source), seed=s)
            got = record_pairs(world, make_planner(planner, s), actions=actions, frames=frames)
            scene = belief_scene(world, got)
            calibration.save_recording(got, scene, folder)
            said = f"{len(got)} pairs"
        if log:
            print(f"[{i + 1}/{len(walls)}] {name}: {said}", file=sys.stderr)
        pairs += got
        scenes += [scene] * len(got)
    return pairs, scenes


@dataclass
class Study:
    """A finished study: its folder, the records of each row and of the ceiling run."""

    out: Path
    rows: Dict[str, List[Record]]
    ceiling: Dict[str, List[Record]]
    calibrated: Model
    world_model: Model

    def table(self) -> str:
        return table(self.rows, self.ceiling)


def _study_doc(suite: str, spec: WorldSpec, record_planner: str, record_actions: int, evaluations: int) -> Any:
    return {
        "suite": suite,
        "world_spec": spec.to_json(),
        "calibration_walls": list(CALIBRATION_WALLS),
        "record_planner": record_planner,
        "record_actions": record_actions,
        "evaluations": evaluations,
    }


def _check_study(out: Path, doc: Dict[str, Any]) -> None:
    path = out / STUDY
    if path.exists():
        try:
            held = json.loads(path.read_text())
        except ValueError as e:
            raise ExperimentError(f"{path} is not a plastr study's settings ({e})") from None
        if isinstance(held, dict) and isinstance(held.get("world_spec"), dict):
            held["world_spec"] = WorldSpec.from_json(held["world_spec"]).to_json()
        if not isinstance(held, dict):
            raise ExperimentError(f"{path} is not a plastr study's settings (not a JSON object)")
        differ = [k for k in doc if held.get(k) != doc[k]]
        if differ:
            raise ExperimentError(
                f"{out} holds a study with another {', '.join(differ)} ({held.get(differ[0])!r}, "
                f"not {doc[differ[0]]!r}); use another output folder"
            )
    else:
        atomic_write(path, (json.dumps(doc, indent=1) + "\n").encode())


def run_study(
    out: PathLike,
    suite: str = scenarios.DEFAULT_SUITE,
    count: int = COUNT,
    spec: Optional[WorldSpec] = None,
    actions: int = 20,
    ceiling: bool = False,
    ceiling_actions: int = CEILING_ACTIONS,
    loop: Optional[str] = None,
    seeds: Any = "0",
    workers: Optional[int] = None,
    record_planner: str = "strips",
    record_actions: int = RECORD_ACTIONS,
    evaluations: Optional[int] = None,
    progress: bool = True,
    pictures: bool = True,
) -> Study:
    """Runs (or resumes) the study in ``out`` (see the module's description) on the
    first ``count`` walls of the built-in ``suite`` in the world ``spec`` (None: the
    default vertical world), ``actions`` sweeps per episode, ``plastr``'s loop
    ``loop`` (None: ``Loop()``), and with ``ceiling`` the ceiling run at
    ``ceiling_actions``. The calibration records ``record_actions`` sweeps of
    ``record_planner`` on each of the suite's :data:`CALIBRATION_WALLS` and fits at
    most ``evaluations`` models (None: :func:`plastr.real.calibration.fit`'s default).
    Writes ``study.md`` and the figures; returns the records."""
    spec = WorldSpec() if spec is None else spec
    if not isinstance(spec, WorldSpec):
        raise InvalidTypeError(f"spec must be a plastr.WorldSpec, got {type(spec).__name__}")
    if suite not in scenarios.SUITES:
        raise ExperimentError(f"a study runs on a built-in suite ({', '.join(scenarios.SUITES)}), got {suite!r}")
    if isinstance(count, bool) or not isinstance(count, int):
        raise InvalidTypeError(f"count must be an int, got {type(count).__name__}")
    if not 1 <= count <= CALIBRATION_WALLS[0]:
        raise ExperimentError(
            f"count must lie in 1..{CALIBRATION_WALLS[0]}: walls {CALIBRATION_WALLS[0]}–{CALIBRATION_WALLS[-1]} "
            f"are the calibration's, got {count}"
        )
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ExperimentError(f"output folder {str(out)!r} is a file")
    out.mkdir(parents=True, exist_ok=True)
    if evaluations is None:
        evaluations = int(inspect.signature(calibration.fit).parameters["evaluations"].default)
    _check_study(out, _study_doc(suite, spec, record_planner, record_actions, evaluations))
    first_scene = scenarios.builtin(0, suite)
    world_model = spec.model(first_scene)

    common: Dict[str, Any] = dict(
        scenarios=suite, count=count, seeds=seeds, workers=workers, progress=progress, pictures=pictures
    )
    real: Dict[str, Any] = dict(world="real", world_spec=spec, loop=loop)

    def say(what: str) -> None:
        if progress:
            print(f"plastr study: {what}", file=sys.stderr)

    say("the baselines, PLASTR's presets and plastr, nominal model")
    nominal = run_experiment(out / "nominal", planners=[*PAPER_ROWS, PLASTR], actions=actions, **common, **real).records
    model_path = out / MODEL
    if model_path.exists():
        fitted = calibration.load_model(model_path)
    else:
        say(f"recording walls {CALIBRATION_WALLS[0]}–{CALIBRATION_WALLS[-1]} of the {suite} suite to calibrate on")
        walls = resolve_scenarios([f"{suite}-{i:02d}" for i in CALIBRATION_WALLS])
        pairs, scenes = record_walls(out / "recordings", walls, spec, record_planner, record_actions, log=progress)
        fit = calibration.fit(pairs, scenes, evaluations=evaluations)
        calibration.save_model(fit.model, model_path, report=fit)
        fitted = fit.model
    say(f"plastr, calibrated model {fitted}")
    calibrated = run_experiment(out / "calibrated", planners=[PLASTR], actions=actions, model=fitted, **common, **real)
    say(f"plastr, the world's own model {world_model}")
    own = run_experiment(out / "world-model", planners=[PLASTR], actions=actions, model=world_model, **common, **real)
    by_folder = {"nominal": nominal, "calibrated": calibrated.records, "world-model": own.records}
    rows = {r.label: [x for x in by_folder[r.folder] if x.planner == r.planner] for r in _rows()}
    top: Dict[str, List[Record]] = {}
    if ceiling:
        say(f"the ceiling: {', '.join(CEILING_ROWS)} at {ceiling_actions} actions")
        top_records = run_experiment(
            out / "ceiling", planners=list(CEILING_ROWS), actions=ceiling_actions, **common, **real
        ).records
        top = {p: [x for x in top_records if x.planner == p] for p in CEILING_ROWS}
    elif (out / "ceiling" / "episodes.jsonl").exists():  # run before: report it
        from .records import load_records

        held = load_records(out / "ceiling")
        top = {p: [x for x in held if x.planner == p] for p in CEILING_ROWS if any(x.planner == p for x in held)}
    study = Study(out, rows, top, fitted, world_model)
    header = f"Study: {suite} suite, walls 0–{count - 1}, {actions} actions, world {spec}\n\n"
    atomic_write(out / TABLE, (header + study.table()).encode())
    if pictures:
        from .report import progress_curve_figure

        labelled = [dataclasses.replace(x, planner=label) for label, rs in rows.items() for x in rs]
        atomic_write(out / FIGURE, progress_curve_figure(labelled, list(rows)))
        if top:
            atomic_write(out / CEILING_FIGURE, progress_curve_figure([x for rs in top.values() for x in rs], list(top)))
    return study


def _paired(a: Sequence[Record], b: Sequence[Record]) -> Tuple[float, float, int]:
    """Mean and standard error of a's final completed area minus b's, over the
    (scenario, seed) both ran; n the pairs (se NaN below 2)."""
    theirs = {(r.scenario, r.seed): r.final.completed_area for r in b}
    d = np.array([r.final.completed_area - theirs[(r.scenario, r.seed)] for r in a if (r.scenario, r.seed) in theirs])
    if len(d) == 0:
        return math.nan, math.nan, 0
    se = float(d.std(ddof=1) / math.sqrt(len(d))) if len(d) > 1 else math.nan
    return float(d.mean()), se, len(d)


def table(rows: Dict[str, List[Record]], ceiling: Optional[Dict[str, List[Record]]] = None) -> str:
    """The study's table in Markdown: per row the final completed area (true and
    measured: the camera's last measurement against the planned target), RMSE (true and
    measured), trowel distance and its ratio to strips', actions used and plan time per
    action (mean ± population std over the walls); then for each ``plastr`` row the
    paired difference of completed area against every other row (mean ± standard error
    over the same walls and world seeds); then the ceiling run's rows, if any, and the
    ceiling (the most any of its rows reaches)."""
    strips = rows.get("strips", [])
    strips_distance = float(np.mean([r.trowel_distance for r in strips])) if strips else math.nan
    lines = [
        "| Row | Loop | true completed area | measured completed area | true RMSE [mm] | measured RMSE [mm] "
        "| Trowel distance [m] | / strips' | Actions used | Plan time [s/action] | Walls |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for label, rs in rows.items():
        if not rs:
            continue
        measured = [r.measured_final for r in rs if r.measured_final is not None]
        seen_c = mean_sd([m.completed_area for m in measured]) if measured else "—"
        seen_e = mean_sd([m.rmse * 1e3 for m in measured]) if measured else "—"
        dist = float(np.mean([r.trowel_distance for r in rs]))
        used = sum(r.actions_used for r in rs)
        plan = sum(r.plan_seconds for r in rs) / max(1, used)
        loops = ", ".join(sorted({r.loop for r in rs}))
        lines.append(
            f"| {label} | {loops} | {mean_sd([r.final.completed_area for r in rs])} | {seen_c} "
            f"| {mean_sd([r.final.rmse * 1e3 for r in rs])} | {seen_e} | {mean_sd([r.trowel_distance for r in rs])} "
            f"| {dist / strips_distance:.0%} | {used / len(rs):.1f} | {plan:.2f} | {len(rs)} |"
        )
    ours = [label for label in rows if label.split(" [")[0] == PLASTR and rows[label]]
    others = [label for label in rows if rows[label]]
    if ours:
        lines += [
            "",
            "Paired difference of true completed area, row − column (mean ± standard error over the same walls):",
            "",
            "| Row | " + " | ".join(others) + " |",
            "|---|" + "---|" * len(others),
        ]
        for label in ours:
            cells = []
            for other in others:
                if other == label:
                    cells.append("—")
                    continue
                mean, se, n = _paired(rows[label], rows[other])
                cells.append("—" if n == 0 else f"{mean:+.3f} ± {se:.3f}" if n > 1 else f"{mean:+.3f}")
            lines.append(f"| {label} | " + " | ".join(cells) + " |")
    if ceiling:
        actions = max(r.actions for rs in ceiling.values() for r in rs)
        lines += [
            "",
            f"The world's ceiling: the same walls, {actions} actions:",
            "",
            "| Row | Loop | true completed area | measured completed area | Trowel distance [m] "
            "| Actions used | Walls |",
            "|---|---|---|---|---|---|---|",
        ]
        best = ("", -math.inf)
        for label, rs in ceiling.items():
            if not rs:
                continue
            c = float(np.mean([r.final.completed_area for r in rs]))
            best = max(best, (label, c), key=lambda t: t[1])
            measured = [r.measured_final for r in rs if r.measured_final is not None]
            seen_c = mean_sd([m.completed_area for m in measured]) if measured else "—"
            loops = ", ".join(sorted({r.loop for r in rs}))
            lines.append(
                f"| {label} | {loops} | {mean_sd([r.final.completed_area for r in rs])} | {seen_c} "
                f"| {mean_sd([r.trowel_distance for r in rs])} | {np.mean([r.actions_used for r in rs]):.1f} "
                f"| {len(rs)} |"
            )
        lines += ["", f"Ceiling: {best[1]:.3f} completed ({best[0]}, {actions} actions)."]
        for label in ours:
            c = float(np.mean([r.final.completed_area for r in rows[label]]))
            lines.append(f"- {label}: {c - best[1]:+.3f} from the ceiling")
    return "\n".join(lines) + "\n"
