"""The walls of a building as one resumable study: every (wall, planner) of a folder of
scenario files trowelled station by station (:func:`plastr.wall.trowel_wall`), in local
processes or on a Ray cluster, as :func:`plastr.run_experiment` runs single work
areas.

A study lives in one folder (``plastr wall study --walls DIR --out OUT``):

- ``building.json``: what decides every result (the base, the overlap, the budget per
  m², the world); a rerun must agree with it.
- ``walls.jsonl``: one line per finished (wall, planner), appended as each finishes
  and synced, so an interrupted study resumes where it stopped.
- ``walls.csv`` and ``walls.md``: the results, per wall and per planner (mean ± std
  over the walls), with each planner's distance against strips-per-station's on the
  same walls and stations.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from .._files import atomic_write
from ..errors import ExperimentError, InvalidTypeError
from ..experiments.driver import (
    EXECUTORS,
    _Progress,
    _run_local,
    _run_ray,
    planner_names,
    planner_seed,
    resolve_scenarios,
    worker_count,
)
from ..experiments.records import load_scene, metric_name
from ..experiments.report import mean_sd
from ..real.world import WorldSpec
from . import stations as plastr_stations
from .by_station import ACTIONS_PER_M2, station_plan, trowel_wall
from .stations import OVERLAP

__all__ = ["BUILDING", "WALLS", "CSV", "TABLE", "WallJob", "Building", "run_building", "table"]

BUILDING = "building.json"
WALLS = "walls.jsonl"
CSV = "walls.csv"
TABLE = "walls.md"
FORMAT = "plastr-building"
#: The planners a building study runs by default.
DEFAULT_PLANNERS = ("strips", "plastr")


@dataclass(frozen=True)
class WallJob:
    """One wall (its name and scenario source) with one planner, under the study's
    settings (``building.json``'s document)."""

    wall: str
    source: str
    planner: str
    settings: Dict[str, Any]

    @property
    def key(self) -> str:
        return f"{self.wall}\0{self.planner}"


def _plan(job: WallJob, scene: Any) -> Any:
    s = job.settings
    return station_plan(scene.work_area, plastr_stations.Base.from_json(s["base"]), s["overlap"], scene.trowel)


def run_wall_job(job: WallJob, threads: int = 1) -> Dict[str, Any]:
    """Runs one (wall, planner) and returns its record (a line of ``walls.jsonl``)."""
    scene = load_scene(job.source)
    plan = _plan(job, scene)
    seed = planner_seed(job.wall, 0)
    w = job.settings["world"]
    world = None if w == "sim" else WorldSpec.from_json(w)
    run = trowel_wall(
        scene,
        plan,
        job.planner,
        seed=seed,
        threads=threads,
        actions_per_m2=job.settings["actions_per_m2"],
        world=world,
        top_ups=job.settings.get("top_ups", False),
        recover=job.settings.get("recover", False),
    )
    # the job's planner name keys the record (the run's is the planner's own spelling)
    return {
        **run.to_json(),
        "wall": job.wall,
        "source": job.source,
        "planner": job.planner,
        "planner_name": run.planner,
        "stations": len(plan.stations),
        "fewest": plan.fewest,
    }


@dataclass
class Building:
    """A finished study: its folder and the records in (wall, planner) order."""

    out: Path
    records: List[Dict[str, Any]]
    ran: int

    def table(self) -> str:
        return table(self.records)


def run_building(
    out: Union[str, "os.PathLike[str]"],
    walls: Union[str, "os.PathLike[str]", Sequence[str]],
    planners: Sequence[str] = DEFAULT_PLANNERS,
    base: Optional[plastr_stations.Base] = None,
    overlap: float = OVERLAP,
    actions_per_m2: float = ACTIONS_PER_M2,
    workers: Optional[int] = None,
    executor: str = "local",
    address: Optional[str] = None,
    progress: bool = True,
    world: Optional[WorldSpec] = None,
    top_ups: bool = False,
    recover: bool = False,
) -> Building:
    """Runs every (wall, planner) of ``walls`` (a folder of scenario files, or a list of
    scenario sources, as :func:`plastr.experiments.driver.resolve_scenarios` reads them) not yet
    in ``out``, and writes the results (see the module). ``workers`` local processes
    (default one per core), or ``executor="ray"`` at ``address``. ``world``: trowel
    each wall in that simulated real world (:class:`plastr.real.world.WorldSpec`) through
    the closed loop, instead of in the simulator. ``top_ups``, ``recover``: as
    :func:`plastr.wall.by_station.trowel_wall` has them (the settings name them where set,
    so a study of before them resumes)."""
    names = planner_names(planners)
    if executor not in EXECUTORS:
        raise ExperimentError(f"executor must be one of {', '.join(EXECUTORS)}, got {executor!r}")
    workers = worker_count(workers)
    base = base or plastr_stations.Base()
    if not isinstance(base, plastr_stations.Base):
        raise InvalidTypeError(f"base must be a plastr.wall.stations.Base, got {type(base).__name__}")
    found = resolve_scenarios(walls)
    settings = {
        "format": FORMAT,
        "base": base.to_json(),
        "overlap": float(overlap),
        "actions_per_m2": float(actions_per_m2),
        "world": "sim" if world is None else world.to_json(),
        **({"top_ups": True} if top_ups else {}),
        **({"recover": True} if recover else {}),
    }
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ExperimentError(f"output folder {str(out)!r} is a file")
    out.mkdir(parents=True, exist_ok=True)
    path = out / BUILDING
    if path.exists():
        held_settings = json.loads(path.read_text())
        if held_settings != settings:
            raise ExperimentError(f"{out} is a study under other settings ({path}); use another output folder")
    else:
        atomic_write(path, (json.dumps(settings, indent=1) + "\n").encode())
    jobs = [WallJob(name, source, p, settings) for name, source in found for p in names]
    held: Dict[str, Dict[str, Any]] = {}
    log_path = out / WALLS
    if log_path.exists():
        for line in log_path.read_text().splitlines():
            if line.strip():
                rec = json.loads(line)
                held.setdefault(f"{rec['wall']}\0{rec['planner']}", rec)
    todo = [j for j in jobs if j.key not in held]
    bar = _Progress(len(jobs), len(jobs) - len(todo), progress, unit="wall runs")
    if todo:
        stream = (
            _run_ray(todo, address, run_wall_job)
            if executor == "ray"
            else _run_local(todo, min(workers, len(todo)), run_wall_job)
        )
        with contextlib.closing(stream), open(log_path, "ab") as log:
            for rec in stream:
                log.write((json.dumps(rec) + "\n").encode())
                log.flush()
                os.fsync(log.fileno())
                held[f"{rec['wall']}\0{rec['planner']}"] = rec
                bar.step()
    records = [held[j.key] for j in jobs]
    atomic_write(out / CSV, csv(records).encode())
    atomic_write(out / TABLE, table(records).encode())
    return Building(out, records, ran=len(todo))


def _region(r: Dict[str, Any], name: str, key: str, scale: float = 1.0) -> float:
    """A region's true metric ``key`` of a record (``true_<key>``; a line written before
    the names said which: ``<key>``); NaN where the wall has no such region (one
    station: no seam bands)."""
    region = r["regions"][name]
    v = region.get(metric_name("true", key), region.get(key))
    return math.nan if v is None else float(v) * scale


#: The columns of ``walls.csv``: (header, how a record gives it); a region's metrics are
#: the true ones, named so (docs/design.md, "Metric names").
COLUMNS: Tuple[Tuple[str, Callable[[Dict[str, Any]], Any]], ...] = (
    ("wall", lambda r: r["wall"]),
    ("planner", lambda r: r["planner"]),
    ("stations", lambda r: r["stations"]),
    ("fewest", lambda r: r["fewest"]),
    ("actions", lambda r: r["actions"]),
    ("budget", lambda r: r["budget"]),
    ("reachable_true_completed_area", lambda r: _region(r, "reachable", "completed_area")),
    ("wall_true_completed_area", lambda r: _region(r, "wall", "completed_area")),
    ("interiors_true_completed_area", lambda r: _region(r, "interiors", "completed_area")),
    ("bands_true_completed_area", lambda r: _region(r, "bands", "completed_area")),
    ("interiors_true_rmse_mm", lambda r: _region(r, "interiors", "rmse", 1e3)),
    ("bands_true_rmse_mm", lambda r: _region(r, "bands", "rmse", 1e3)),
    ("stranded_share", lambda r: r["ledger"]["stranded_share"]),
    ("lost_cm3", lambda r: r["ledger"]["lost"]),
    ("added_cm3", lambda r: r["ledger"].get("added", 0.0)),
    ("recovered_cm3", lambda r: r["ledger"].get("recovered", 0.0)),
    ("distance_m", lambda r: r["distance_m"]),
    ("minutes_per_m2", lambda r: r["minutes_per_m2"]),
    ("plan_s_per_action", lambda r: r["seconds"]["planning"] / max(r["actions"], 1)),
)


def csv(records: Sequence[Dict[str, Any]]) -> str:
    lines = [",".join(h for h, _ in COLUMNS)]
    for r in records:
        lines.append(",".join(f"{v:.6g}" if isinstance(v, float) else str(v) for v in (f(r) for _, f in COLUMNS)))
    return "\n".join(lines) + "\n"


def table(records: Sequence[Dict[str, Any]]) -> str:
    """Per planner, mean ± std over the walls: completed area (reachable cells, whole
    wall, interiors, seam bands), RMSE (interiors, bands), the plaster stranded, lost,
    added by the operator and recovered in the bucket, distance and its ratio to
    strips' on the same walls, minutes per m² and plan seconds per action."""
    planners = list(dict.fromkeys(r["planner"] for r in records))
    strips = {r["wall"]: r["distance_m"] for r in records if r["planner"] == "strips"}
    head = (
        "| planner | walls | reachable completed | wall completed | interiors completed | bands completed "
        "| interiors RMSE mm | bands RMSE mm | stranded | lost cm³ | added cm³ | recovered cm³ | distance m "
        "| vs strips | min/m² | plan s/action |"
    )
    lines = [head, "|" + "---|" * 16]
    col = dict(COLUMNS)
    for p in planners:
        rs = [r for r in records if r["planner"] == p]

        def cell(name: str, rs: List[Dict[str, Any]] = rs) -> str:
            return mean_sd(np.array([col[name](r) for r in rs], dtype=float))

        ratio = [r["distance_m"] / strips[r["wall"]] for r in rs if strips.get(r["wall"])]
        lines.append(
            f"| {p} | {len(rs)} | {cell('reachable_true_completed_area')} | {cell('wall_true_completed_area')} | "
            f"{cell('interiors_true_completed_area')} | {cell('bands_true_completed_area')} | "
            f"{cell('interiors_true_rmse_mm')} | {cell('bands_true_rmse_mm')} | {cell('stranded_share')} | "
            f"{cell('lost_cm3')} | {cell('added_cm3')} | "
            f"{cell('recovered_cm3')} | {cell('distance_m')} | "
            f"{mean_sd(np.array(ratio)) if ratio else '—'} | {cell('minutes_per_m2')} | {cell('plan_s_per_action')} |"
        )
    return "\n".join(lines) + "\n"
