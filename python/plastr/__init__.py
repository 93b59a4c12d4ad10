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

The subpackages show the system: :mod:`plastr.real` (the simulated real world, the
closed loop, calibration), :mod:`plastr.sensing` (depth frames to maps),
:mod:`plastr.robot` (the UR10, its devices, the cell, the safety envelope, the
trowelling loop), :mod:`plastr.wall` (a wall beyond one reach, station by station),
:mod:`plastr.experiments` (experiments, studies, records, reports) and
:mod:`plastr.cli` (the command line).
"""

from __future__ import annotations

from . import experiments, real, robot, scenarios, sensing, wall
from ._core import (
    BUILTIN_COUNT,
    COMPLETED_TOLERANCE,
    MAX_SWEEP_LENGTH,
    TOP_UP_SPREAD,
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
from .experiments.driver import Experiment, run_experiment
from .planners import (
    ELITE_MECHANISMS,
    PLANNERS,
    PLASTR_PRESETS,
    Elites,
    HighToLow,
    Pi2,
    Random,
    Strips,
    is_planner,
    planner,
)
from .real.closed_loop import Loop, run_closed_loop
from .real.world import World, WorldSpec
from .robot.kinematics import Robot
from .scene import Scene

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
    "Random",
    "Robot",
    "World",
    "WorldSpec",
    "Loop",
    "run_closed_loop",
    "real",
    "sensing",
    "robot",
    "wall",
    "experiments",
    "Strips",
    "Sweep",
    "planner",
    "is_planner",
    "run_episode",
    "run_experiment",
    "BUILTIN_COUNT",
    "COMPLETED_TOLERANCE",
    "TOP_UP_SPREAD",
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
