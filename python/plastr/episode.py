"""Episodes: a planner trowelling a scene for a number of actions, in simulation."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Callable, List, Optional, Union

from ._core import Metrics, Model, Simulator, Sweep, SweepResult
from .errors import InvalidTypeError, InvalidValueError
from .planners import Planner
from .scene import Scene

__all__ = ["Episode", "run_episode", "MAX_ACTIONS"]

#: More sweeps than this in one episode is a mistake (a million sweeps is hours).
MAX_ACTIONS = 1_000_000


@dataclass(frozen=True)
class Episode:
    """What happened: the executed sweeps, the metrics of the initial state and after
    every action, and how long planning took."""

    planner: str
    sweeps: List[Sweep]
    results: List[SweepResult]
    #: ``metrics[0]`` is the initial state, ``metrics[i]`` the state after action i.
    metrics: List[Metrics]
    trowel_distance: float
    plan_seconds: float
    simulator: Simulator = field(repr=False)
    #: Sweeps executed: fewer than asked for when a stop rule ended the episode, or the
    #: planner said the wall was finished (the metrics then repeat the final state up
    #: to the actions asked for).
    actions_used: int = -1
    #: In the closed loop: the metrics of each camera measurement as the loop reads it
    #: (corrected by its estimate of the camera's error, with ``Loop.camera``; the raw
    #: map without) (the initial one, then one after every action; padded as
    #: ``metrics``) over the work area against the target the loop planned with, as the
    #: paper's real rows report them. None in simulation, where the planner sees the
    #: true wall.
    measured_metrics: Optional[List[Metrics]] = None
    #: In the closed loop: the trowel's load after each executed sweep
    #: (:class:`plastr.real.closed_loop.Load`: the model's prediction and what the loop
    #: planned with). None in simulation, where the planner's buffer is the true one.
    loads: Optional[List[Any]] = None
    #: In the closed loop with ``Loop.camera``: the metrics of each raw camera map, as
    #: ``measured_metrics`` (without it those are the raw maps'). None in simulation.
    raw_metrics: Optional[List[Metrics]] = None
    #: In the closed loop with ``Loop.camera``: its estimate of the camera's systematic
    #: error (:class:`plastr.sensing.CameraPlane`, measured minus true) after each
    #: measurement, as ``measured_metrics`` (None where it had no evidence enough yet).
    #: None in simulation and without ``Loop.camera``.
    camera_errors: Optional[List[Any]] = None
    #: Why the episode ended: ``"actions"`` (every action asked for was used),
    #: ``"finished"`` (the planner said nothing is left to do), ``"until"`` (the
    #: experiment's end rule), or the stop rule's own words (``"stop rule: ..."``).
    ended: str = "actions"

    def __post_init__(self) -> None:
        if self.actions_used < 0:
            object.__setattr__(self, "actions_used", len(self.sweeps))

    @property
    def final(self) -> Metrics:
        return self.metrics[-1]

    @property
    def camera_error(self) -> Optional[Any]:
        """The loop's last estimate of the camera's error (``camera_errors[-1]``)."""
        return self.camera_errors[-1] if self.camera_errors else None


def play(
    planner: Planner,
    belief: Simulator,
    actions: int,
    execute: Callable[[Sweep], SweepResult],
    truth: Callable[[], Metrics],
    progress: Optional[Callable[[int, Metrics], None]] = None,
    stop: Optional[Callable[[Sweep], Union[bool, Optional[str]]]] = None,
    until: Optional[Callable[[], bool]] = None,
) -> Episode:
    """The loop every episode runs: ``planner`` plans on ``belief``, ``execute`` carries
    the sweep out (and brings ``belief`` up to date), ``truth()`` measures the result;
    ``actions`` times, or until ``stop(sweep)`` says the planned sweep is not worth
    executing (true, or the reason why: the episode's ``ended``), or until the
    planner's ``finished(belief)`` (where it has one) says there is nothing left to
    do, or until ``until()`` (an experiment's end rule, asked before each plan) says
    the episode is over. Checks the planner and the count, and resets the planner
    first (PLASTR's warm start belongs to one episode)."""
    if isinstance(actions, bool) or not isinstance(actions, int):
        raise InvalidTypeError(f"actions must be an int, got {type(actions).__name__}")
    if not 0 <= actions <= MAX_ACTIONS:
        raise InvalidValueError(f"actions must lie in 0..{MAX_ACTIONS}, got {actions}")
    if not callable(getattr(planner, "plan", None)):
        raise InvalidTypeError(f"planner must have a plan(sim) method, got {type(planner).__name__}")
    if hasattr(planner, "reset"):
        planner.reset()
    metrics = [truth()]
    sweeps: List[Sweep] = []
    results: List[SweepResult] = []
    planning = 0.0
    finished = getattr(planner, "finished", None)
    ended = "actions"
    for i in range(actions):
        if until is not None and until():
            ended = "until"
            break
        if finished is not None and finished(belief):
            ended = "finished"
            break
        t = time.perf_counter()
        sweep = planner.plan(belief)
        planning += time.perf_counter() - t
        why = None if stop is None else stop(sweep)
        if why:
            ended = why if isinstance(why, str) else "stop rule"
            break
        results.append(execute(sweep))
        sweeps.append(sweep)
        metrics.append(truth())
        if progress is not None:
            progress(i + 1, metrics[-1])
    used = len(sweeps)
    metrics += [metrics[-1]] * (actions - used)  # stopped: the wall stays as it is
    return Episode(
        planner=getattr(planner, "name", type(planner).__name__),
        sweeps=sweeps,
        results=results,
        metrics=metrics,
        trowel_distance=metrics[-1].trowel_distance,
        plan_seconds=planning,
        simulator=belief,
        actions_used=used,
        ended=ended,
    )


def run_episode(
    scene: Scene,
    planner: Planner,
    actions: int = 20,
    progress: Optional[Callable[[int, Metrics], None]] = None,
    model: Optional[Model] = None,
) -> Episode:
    """Runs ``planner`` on ``scene`` for ``actions`` sweeps: plan, execute in the
    simulator (under ``model``, None: Algorithm 1), measure, repeat. A planner with
    ``reset()`` (PLASTR) is reset first, so episodes do not share warm starts. The
    episode ends early when the planner says the wall is finished (``plastr``: every
    cell of the work area at the target); ``actions_used`` says how many ran.
    ``progress(i, metrics)`` is called after each action."""
    sim = Simulator(scene, model=model)
    return play(planner, sim, actions, lambda s: sim.sweep(s.start, s.goal), sim.metrics, progress)
