"""Experiments: the driver of every (scenario, planner, seed) episode, resumable, on
local workers or Ray (:mod:`.driver`), the records it writes and replays
(:mod:`.records`), the reports drawn from them (:mod:`.report`, the paper's Table III
and Fig. 7) and the study of planners in the simulated real world (:mod:`.study`).
"""

from __future__ import annotations

from . import driver, records, report, study
from .driver import Experiment, Job, parse_seeds, planner_seed, resolve_scenarios, run_experiment, run_job
from .records import EPISODES, Record, Settings, StateMetrics, load_records, load_scene, replay
from .study import Study, StudyRow, run_study

__all__ = [
    "driver",
    "records",
    "report",
    "study",
    "Experiment",
    "Job",
    "run_experiment",
    "run_job",
    "planner_seed",
    "resolve_scenarios",
    "parse_seeds",
    "Settings",
    "Record",
    "StateMetrics",
    "EPISODES",
    "load_records",
    "load_scene",
    "replay",
    "Study",
    "StudyRow",
    "run_study",
]
