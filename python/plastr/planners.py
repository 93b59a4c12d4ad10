"""Planners: the paper's baselines (Table II), PLASTR and the project's own planner.

Every planner has ``name`` and ``plan(sim) -> Sweep``: the next sweep for the
simulator's state, with start and goal in the work area and at least one cell long.
``plan`` never changes ``sim``. The planners are the Rust core's (``rust/plan``), with
their defaults and checks; this module names them (Table II) and types them
(:class:`Planner`).

- :class:`Random`: start and goal uniform in the work area. The draw is keyed by the
  seed and the simulator's sweep count, so the same state gives the same sweep.
- :class:`HighToLow`: from the highest to the lowest cell of the work area, extended
  by ``extension`` metres at each end and clipped to the work area.
- :class:`Strips`: the work area in ``sections`` vertical sections; sweeps run along a
  section's centre line over the work area's full height. They alternate with the
  simulator's sweep count: even counts take the section with the most excess plaster
  and sweep upwards (+y) to collect it; odd counts take the section with the most
  missing plaster and sweep downwards to lay it.
- :class:`Pi2`: the paper's PLASTR (Algorithm 2), receding-horizon PI² over simulator
  rollouts; ``planner("plastr-greedy")``, ``"plastr-strips"`` and ``"plastr-random"`` are
  its Table II configurations.
- :class:`Elites`: the project's own planner, ``planner("plastr")``, the one to pick:
  an elite search over the same simulator and cost as PLASTR. ``"plastr-no-<mechanism>"``
  names it with a mechanism of :data:`ELITE_MECHANISMS` switched off (hyphens for
  underscores, e.g. ``"plastr-no-keep-elites"``), for ablations. It says when the wall
  is finished (``finished(sim)``: every cell of the work area at the target), and an
  episode then ends early.

The names are parsed once, in the core (:class:`PlannerName`), and :func:`planner`
makes the planner a name names.
"""

from __future__ import annotations

import functools
from typing import Any, Callable, Dict, Optional, Protocol, cast

from ._core import (
    ELITE_MECHANISMS,
    PLANNER_NAMES,
    PLASTR_PRESETS,
    Elites,
    HighToLow,
    Pi2,
    PlannerName,
    PlanReport,
    Random,
    SamplingPlanner,
    Simulator,
    Strips,
    Sweep,
    by_name,
)

__all__ = [
    "Planner",
    "Random",
    "HighToLow",
    "Strips",
    "Pi2",
    "Elites",
    "SamplingPlanner",
    "PlannerName",
    "ELITE_MECHANISMS",
    "PlanReport",
    "Sweep",
    "planner",
    "is_planner",
    "PLANNERS",
    "PLASTR_PRESETS",
]


class Planner(Protocol):
    @property
    def name(self) -> str: ...

    def plan(self, sim: Simulator) -> Sweep: ...


#: Table II by name, then the project's own planner (the core's ``PLANNER_NAMES``).
#: PLASTR presets (the core's ``PLASTR_PRESETS``): 'greedy' (strips init, N = 1),
#: 'strips' (strips init, N = 5), 'random' (random init, N = 5); all K = 25,
#: σ = 0.1 m, β_V = β_d = 2, as :class:`Pi2`. 'plastr': :class:`Elites` with its
#: defaults.
PLANNERS: Dict[str, Callable[..., Planner]] = {name: functools.partial(by_name, name) for name in PLANNER_NAMES}


def is_planner(name: str) -> bool:
    """Whether :func:`planner` knows ``name``."""
    if not isinstance(name, str):
        return False
    try:
        PlannerName(name)
    except ValueError:
        return False
    return True


def planner(name: str, seed: Optional[int] = None, threads: Optional[int] = None, **kwargs: Any) -> Planner:
    """A planner by name (see :data:`PLANNERS`, and ``"plastr-no-<mechanism>"`` for
    :class:`Elites` with mechanisms off): ``seed`` and ``threads`` go to the planners
    that take them (None: their default), ``kwargs`` to its constructor (e.g.
    ``sections``, ``max_iterations``)."""
    return cast(Planner, by_name(name, seed, threads, **kwargs))
