"""Built-in scenarios: pre-applied plaster like the paper's starting conditions.

Several dollops of plaster, a few mm to a few cm high, with rough surfaces, all inside
a 1.0 m × 0.6 m work area with a 0.15 m bare margin around it, on 3 mm cells. The
generator is in the Rust core and seeded, so ``builtin(i)`` is the same wall on every
machine; the fixed suite has :data:`COUNT` = 52 walls, as the paper's 52 starting
conditions.
"""

from __future__ import annotations

from typing import Iterator, Optional

from . import _core
from .scene import Scene

__all__ = ["COUNT", "builtin", "generate", "suite"]

COUNT: int = _core.BUILTIN_COUNT


def builtin(index: int, trowel: Optional[_core.Trowel] = None, nu: float = _core.DEFAULT_NU) -> Scene:
    """Built-in scenario ``index`` (0 ≤ index < 52) as a :class:`Scene`."""
    emap, work_area = _core.builtin_scenario(index)
    return Scene(emap, work_area, trowel, nu)


def generate(
    seed: int,
    work_width: float = 1.0,
    work_height: float = 0.6,
    margin: float = 0.15,
    resolution: float = 0.003,
    trowel: Optional[_core.Trowel] = None,
    nu: float = _core.DEFAULT_NU,
) -> Scene:
    """A new wall from ``seed``: ``work_width`` × ``work_height`` metres of work area
    inside a bare ``margin``, with as many dollops per square metre as the built-ins."""
    emap, work_area = _core.generate_scenario(seed, work_width, work_height, margin, resolution)
    return Scene(emap, work_area, trowel, nu)


def suite() -> Iterator[Scene]:
    """All built-in scenarios in order."""
    return (builtin(i) for i in range(COUNT))
