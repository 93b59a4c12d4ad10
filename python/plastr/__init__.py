"""plastr: planning for autonomous sampling-based plaster trowelling.

A fast 2.5-D trowelling simulator (the PLASTR paper's Algorithm 1), the paper's PLASTR
planner (Algorithm 2, ``Pi2``) with its baselines, and the project's own planner
``plastr`` (``Elites``, the one to use), in Rust, driven from Python::

    import plastr
    scene = plastr.scenarios.builtin(0)
    sim = plastr.Simulator(scene)
    result = sim.sweep((0.3, 0.2), (0.3, 0.7))
    print(result.scraped, sim.metrics())
    episode = plastr.run_episode(scene, plastr.planner("plastr"), actions=20)
    print(episode.final, episode.trowel_distance)

Units are SI throughout: metres, m³, radians. Points are (x, y) in the map frame.
"""

from __future__ import annotations

from . import arms, calibration, cameras, cell, loop, safety, scenarios, sensing, stations, trowel, worlds
from ._core import (
    BUILTIN_COUNT,
    COMPLETED_TOLERANCE,
    MAX_SWEEP_LENGTH,
    ElevationMap,
    Ledger,
    Metrics,
    Model,
    PlanReport,
    Simulator,
    Sweep,
    SweepResult,
    Trowel,
    __version__,
)
from .episode import Episode, run_episode
from .errors import ExperimentError, InvalidTypeError, InvalidValueError, PlastrError, ScenarioFileError
from .experiment import Experiment, run_experiment
from .loop import Loop, run_closed_loop
from .planners import (
    ELITE_MECHANISMS,
    PLANNERS,
    PLASTR_PRESETS,
    Elites,
    HighToLow,
    Pi2,
    Plastr,
    Random,
    Strips,
    is_planner,
    planner,
)
from .robot import Robot
from .scene import Scene
from .world import World, WorldSpec

__all__ = [
    "__version__",
    "PLANNERS",
    "PLASTR_PRESETS",
    "ELITE_MECHANISMS",
    "Elites",
    "Episode",
    "Experiment",
    "ExperimentError",
    "HighToLow",
    "PlanReport",
    "Pi2",
    "Plastr",
    "Random",
    "Robot",
    "World",
    "WorldSpec",
    "worlds",
    "Loop",
    "run_closed_loop",
    "loop",
    "arms",
    "cameras",
    "cell",
    "trowel",
    "sensing",
    "calibration",
    "safety",
    "stations",
    "Strips",
    "Sweep",
    "planner",
    "is_planner",
    "run_episode",
    "run_experiment",
    "BUILTIN_COUNT",
    "COMPLETED_TOLERANCE",
    "MAX_SWEEP_LENGTH",
    "ElevationMap",
    "InvalidTypeError",
    "InvalidValueError",
    "Ledger",
    "Metrics",
    "Model",
    "PlastrError",
    "Scene",
    "ScenarioFileError",
    "Simulator",
    "SweepResult",
    "Trowel",
    "scenarios",
]
