"""Episode records: what ``episodes.jsonl`` holds, one JSON object per finished
episode, and the scenes and states they replay on. Shared by the experiment driver
(which writes them) and the reports (which draw them), so neither imports the other.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple, Union

from . import scenarios
from ._core import __version__
from ._files import atomic_write
from .errors import ExperimentError
from .scene import Scene

__all__ = ["EPISODES", "Record", "Key", "episode_record", "load_records", "load_scene", "replay", "source_suite"]

EPISODES = "episodes.jsonl"

PathLike = Union[str, "os.PathLike[str]"]
Record = Dict[str, Any]
#: (scenario, planner, seed): what identifies an episode in an experiment
Key = Tuple[str, str, int]


#: The source prefix of records written before there were two suites: those walls are
#: today's margin suite.
LEGACY_SOURCE = "builtin"


def source_suite(source: str) -> Optional[str]:
    """The built-in suite of a job's ``source`` (``paper:7`` -> ``paper``), None for a file."""
    prefix, colon, index = source.partition(":")
    if colon and index.isdigit():
        if prefix == LEGACY_SOURCE:
            return "margin"
        if prefix in scenarios.SUITES:
            return prefix
    return None


def load_scene(source: str) -> Scene:
    """The scene of a job's ``source``: ``<suite>:<index>`` or a scenario file."""
    suite = source_suite(source)
    if suite is not None:
        return scenarios.builtin(int(source.partition(":")[2]), suite)
    return Scene.load(source)


def episode_record(
    scenario: str,
    source: str,
    planner: str,
    seed: int,
    planner_seed: int,
    actions: int,
    world: str,
    ep: Any,
    threads: int,
    model: Any = None,
) -> Record:
    """The record of episode ``ep`` (a :class:`plastr.Episode`); ``model``: the
    :class:`plastr.Model` the planner's simulator ran under (None: Algorithm 1)."""
    return {
        "scenario": scenario,
        "source": source,
        "planner": planner,
        "seed": seed,
        "planner_seed": planner_seed,
        "actions": actions,
        "world": world,
        "model": model.as_dict() if model is not None else None,
        "metrics": [m.as_dict() for m in ep.metrics],
        "sweeps": [list(s.as_tuple()) for s in ep.sweeps],
        "trowel_distance": ep.trowel_distance,
        "plan_seconds": ep.plan_seconds,
        "threads": threads,
        "plastr": __version__,
    }


def replay(record: Record, scene: Optional[Scene] = None) -> Any:
    """A fresh state to replay ``record``'s sweeps on (``sweep``, ``metrics``,
    ``elevation``, ``target_height``): the simulator, or for a real-world record the
    world with its seed, which reproduces the recorded true states exactly."""
    scene = scene or load_scene(record["source"])
    if record.get("world", "sim") == "real":
        from .world import World

        return World(scene, seed=record["planner_seed"])
    from ._core import Model, Simulator

    model = record.get("model")
    return Simulator(scene, model=Model(**model) if model else None)


def load_records(out: PathLike) -> List[Record]:
    """The finished episodes of the experiment in ``out`` (empty when there is none).
    A last line cut short by a crash is not an episode and is dropped from the file."""
    path = Path(out) / EPISODES
    if not path.exists():
        return []
    raw = path.read_bytes()
    lines = raw.split(b"\n")
    records: List[Record] = []
    good = 0  # bytes of complete, valid lines
    for n, line in enumerate(lines):
        last = n == len(lines) - 1
        if not line.strip():
            good += len(line) + (0 if last else 1)
            continue
        try:
            rec = json.loads(line)
            if last or not isinstance(rec, dict):
                raise ValueError  # a line without its newline was cut short
            _ = (rec["scenario"], rec["planner"], rec["seed"], rec["metrics"])
        except (ValueError, KeyError, TypeError):
            if last:
                break
            raise ExperimentError(
                f"{path}: line {n + 1} is not an episode record; the file was changed by hand?"
            ) from None
        records.append(rec)
        good += len(line) + 1
    if good < len(raw):  # drop the torn tail so appends start on a fresh line
        atomic_write(path, raw[:good])
    return records
