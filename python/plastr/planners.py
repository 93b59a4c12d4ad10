"""Planners: the paper's baselines (Table II) and PLASTR.

Every planner has ``name`` and ``plan(sim) -> Sweep``: the next sweep for the
simulator's state, with start and goal in the work area and at least one cell long.
``plan`` never changes ``sim``. The computation is in the Rust core; these classes
hold the parameters.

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
"""

from __future__ import annotations

import math
from typing import Any, Callable, Dict, Protocol

from . import _core
from ._core import PlanReport, Plastr, Simulator, Sweep
from .errors import InvalidTypeError, InvalidValueError

__all__ = ["Planner", "Random", "HighToLow", "Strips", "Plastr", "PlanReport", "Sweep", "planner", "PLANNERS"]


class Planner(Protocol):
    name: str

    def plan(self, sim: Simulator) -> Sweep: ...


def _count(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise InvalidTypeError(f"{name} must be an int, got {type(value).__name__}")
    if value < 1:
        raise InvalidValueError(f"{name} must be at least 1, got {value}")
    return value


class Random:
    """Random baseline: start and goal uniform in the work area."""

    name = "random"

    def __init__(self, seed: int = 0) -> None:
        if isinstance(seed, bool) or not isinstance(seed, int):
            raise InvalidTypeError(f"seed must be an int, got {type(seed).__name__}")
        if not 0 <= seed < 2**64:
            raise InvalidValueError(f"seed must be an integer in [0, 2**64), got {seed}")
        self.seed = seed

    def plan(self, sim: Simulator) -> Sweep:
        return _core.random_sweep(sim, self.seed)

    def __repr__(self) -> str:
        return f"Random(seed={self.seed})"


class HighToLow:
    """High-to-low baseline: highest to lowest cell, extended at both ends."""

    name = "high-to-low"

    def __init__(self, extension: float = 0.1) -> None:
        if isinstance(extension, bool) or not isinstance(extension, (int, float)):
            raise InvalidTypeError(f"extension must be a length in metres, got {type(extension).__name__}")
        extension = float(extension)
        if not (math.isfinite(extension) and extension >= 0):
            raise InvalidValueError(f"extension must be a finite length >= 0, got {extension}")
        self.extension = extension

    def plan(self, sim: Simulator) -> Sweep:
        return _core.high_to_low(sim, self.extension)

    def __repr__(self) -> str:
        return f"HighToLow(extension={self.extension})"


class Strips:
    """Strips baseline: alternate collect / lay sweeps along vertical sections."""

    name = "strips"

    def __init__(self, sections: int = 20) -> None:
        self.sections = _count("sections", sections)

    def plan(self, sim: Simulator) -> Sweep:
        return _core.strips(sim, self.sections)

    def __repr__(self) -> str:
        return f"Strips(sections={self.sections})"


def _plastr(preset: str) -> Callable[..., Plastr]:
    init, horizon = {"greedy": ("strips", 1), "strips": ("strips", 5), "random": ("random", 5)}[preset]

    def make(**kwargs: Any) -> Plastr:
        kwargs.setdefault("init", init)
        kwargs.setdefault("horizon", horizon)
        return Plastr(**kwargs)

    return make


#: Table II by name. PLASTR presets: 'greedy' (strips init, N = 1), 'strips' (strips
#: init, N = 5), 'random' (random init, N = 5); all K = 25, σ = 0.1 m, β_V = β_d = 2.
PLANNERS: Dict[str, Callable[..., Any]] = {
    "random": Random,
    "high-to-low": HighToLow,
    "strips": Strips,
    "plastr-greedy": _plastr("greedy"),
    "plastr-strips": _plastr("strips"),
    "plastr-random": _plastr("random"),
}


def planner(name: str, **kwargs: Any) -> Any:
    """A planner of Table II by name (see :data:`PLANNERS`); ``kwargs`` go to its
    constructor (e.g. ``seed``, ``threads``)."""
    try:
        make = PLANNERS[name]
    except (KeyError, TypeError):
        raise InvalidValueError(f"unknown planner {name!r}; known: {', '.join(PLANNERS)}") from None
    return make(**kwargs)
