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
- :class:`Plastr`: Algorithm 2, receding-horizon PI² over simulator rollouts.
- :class:`Elites`: the project's own planner, ``planner("plastr")``, the one to pick:
  an elite search over the same simulator and cost as PLASTR. ``"plastr-no-<mechanism>"``
  names it with a mechanism of :data:`ELITE_MECHANISMS` switched off (hyphens for
  underscores, e.g. ``"plastr-no-keep-elites"``), for ablations.
"""

from __future__ import annotations

import functools
from typing import Any, Callable, Dict, Protocol

from ._core import (
    ELITE_MECHANISMS,
    PLASTR_PRESETS,
    Elites,
    HighToLow,
    PlanReport,
    Plastr,
    Random,
    Simulator,
    Strips,
    Sweep,
    elites_off,
)
from .errors import InvalidValueError

__all__ = [
    "Planner",
    "Random",
    "HighToLow",
    "Strips",
    "Plastr",
    "Elites",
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


#: Table II by name, then the project's own planner. PLASTR presets (the core's
#: ``PLASTR_PRESETS``): 'greedy' (strips init, N = 1), 'strips' (strips init, N = 5),
#: 'random' (random init, N = 5); all K = 25, σ = 0.1 m, β_V = β_d = 2. 'plastr':
#: :class:`Elites` with its defaults.
PLANNERS: Dict[str, Callable[..., Planner]] = {
    "random": Random,
    "high-to-low": HighToLow,
    "strips": Strips,
    **{f"plastr-{p}": functools.partial(Plastr, preset=p) for p in PLASTR_PRESETS},
    "plastr": Elites,
}


def is_planner(name: str) -> bool:
    """Whether :func:`planner` knows ``name``."""
    if not isinstance(name, str):
        return False
    if name in PLANNERS:
        return True
    try:
        return elites_off(name) is not None
    except (ValueError, TypeError):
        return False


def planner(name: str, **kwargs: Any) -> Planner:
    """A planner by name (see :data:`PLANNERS`, and ``"plastr-no-<mechanism>"`` for
    :class:`Elites` with mechanisms off); ``kwargs`` go to its constructor (e.g.
    ``seed``, ``threads``)."""
    make = PLANNERS.get(name) if isinstance(name, str) else None
    if make is not None:
        return make(**kwargs)
    off = elites_off(name) if isinstance(name, str) else None
    if off is None:
        raise InvalidValueError(f"unknown planner {name!r}; known: {', '.join(PLANNERS)}")
    return Elites(off=off, **kwargs)
