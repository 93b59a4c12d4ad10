"""Built-in scenarios: two suites of 52 walls of pre-applied plaster, and generators
for walls of other kinds.

- ``"paper"`` (the default): the paper's simulation setting. The map *is* the work
  area, 0.875 m × 0.686 m = 0.600 m², 3 mm cells, holding hand-applied plaster of the
  family :data:`FAMILY` (a rough base coat in patches, dollops, trowel strokes,
  sprayed bands, grain). The paper's own starting conditions are not public; the
  family's ranges were chosen by ``scripts/calibrate_paper_suite.py`` so that the
  three baselines, which have nothing to tune, land on the paper's simulated Table III
  rows (docs/results.md gives the residuals).
- ``"margin"``: a 1.0 m × 0.6 m work area inside a bare 0.15 m margin, as the wall
  continues on the robot; sweeps near an edge lay plaster outside the work area, where
  it is lost to the metrics, so it is the harder suite.

The generators are in the Rust core and seeded, so ``builtin(i, suite)`` is the same
wall on every machine and release.
"""

from __future__ import annotations

from typing import Any, Dict, Iterator, Optional, Tuple

from . import _core
from .scene import Scene

__all__ = [
    "COUNT",
    "SUITES",
    "DEFAULT_SUITE",
    "FAMILY",
    "FAMILY_AREA",
    "builtin",
    "generate",
    "hand_applied",
    "seed",
    "suite",
]

COUNT: int = _core.BUILTIN_COUNT
#: The built-in suites; the first is the default.
SUITES: Tuple[str, ...] = tuple(_core.SUITES)
DEFAULT_SUITE: str = SUITES[0]
#: The paper suite's plaster family, ``{range name: (lo, hi)}``: each wall draws its own
#: value from every range (see :func:`hand_applied`).
FAMILY: Dict[str, Tuple[float, float]] = dict(_core.paper_family())
#: The wall area (m²) the family's counts are per, and the default ν is for: the paper
#: suite's 0.875 m × 0.686 m.
FAMILY_AREA: float = _core.FAMILY_AREA


def builtin(
    index: int, suite: str = DEFAULT_SUITE, trowel: Optional[_core.Trowel] = None, nu: float = _core.DEFAULT_NU
) -> Scene:
    """Built-in wall ``index`` (0 ≤ index < 52) of ``suite`` as a :class:`Scene`."""
    emap, work_area = _core.builtin_scenario(index, suite)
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
    """A new wall of the margin suite's kind from ``seed``: ``work_width`` ×
    ``work_height`` metres of work area inside a bare ``margin``, with as many dollops
    per square metre as the margin walls."""
    emap, work_area = _core.generate_scenario(seed, work_width, work_height, margin, resolution)
    return Scene(emap, work_area, trowel, nu)


def hand_applied(seed: int, trowel: Optional[_core.Trowel] = None, nu: Optional[float] = None, **options: Any) -> Scene:
    """A new wall of the paper suite's kind from ``seed``, whose map is the work area.
    ``options``: ``work_width``, ``work_height``, ``resolution`` (default the paper
    suite's 0.875 m × 0.686 m at 3 mm) and any range of :data:`FAMILY` as ``(lo, hi)``,
    e.g. ``hand_applied(3, dollops=(20, 30), bands=(0, 0))`` for a wall of many dollops
    and no sprayed bands. The family's counts (dollops, strokes, bands) are per
    :data:`FAMILY_AREA` (the paper suite's 0.600 m²) and ν (``nu``, None: the default
    per that area) scales with the wall too, so a 3.0 m × 2.5 m wall gets 12.5 times
    the paper wall's elements and excess volume."""
    emap, (x0, y0, x1, y1) = _core.family_scenario(seed, **options)
    if nu is None:
        nu = _core.DEFAULT_NU * ((x1 - x0) * (y1 - y0) / FAMILY_AREA)  # exactly the default at its area
    return Scene(emap, (x0, y0, x1, y1), trowel, nu)


def seed(index: int, suite: str = DEFAULT_SUITE) -> int:
    """The generator seed of built-in wall ``index`` of ``suite``: ``builtin(i)`` is
    ``hand_applied(seed(i))`` for the paper suite and ``generate(seed(i, "margin"))``
    for the margin suite."""
    return _core.suite_seed(index, suite)


def suite(name: str = DEFAULT_SUITE) -> Iterator[Scene]:
    """All walls of the built-in suite ``name``, in order."""
    seed(0, name)  # an unknown name fails here, not at the first next()
    return (builtin(i, name) for i in range(COUNT))
