"""Plaster no sweep can make or unmake: where the wall lacks it, where it holds more
than it can use, and the operator who adds it.

A blade only moves plaster. Eq. 3 puts the target plane ν/A below the mean, so a work
area as a whole holds ν more than its target: what trowelling may lose on the way
(the paper's ν of 100 cm³ per 0.6 m² work area: :data:`LOSS_ALLOWANCE` per m²). A
*region* of the wall (a station's cells, say: the blade seldom carries plaster from one
station to the next; a station's own ν is what it holds over the whole wall's plane,
which may be less than nothing) needs that allowance for its area. A region whose spare
(the plaster above the plane less what its low cells lack: ``Simulator.balance_in``)
falls short of its allowance, and has cells below the plane by more than the completed
tolerance, lacks plaster no sweep can bring: :attr:`Need.missing` (never more than its
low cells lack, so a top-up fills low cells, not piles), which an operator
adds (:class:`SimulatedOperator` applies it as one would; :class:`ManualOperator` asks
a person). A region whose spare exceeds its allowance and has cells above the tolerance
holds :attr:`Need.surplus`: the blade scrapes it up and is emptied into the bucket
(``Simulator.empty_blade``), recovered for reuse, not lost. The operator's picture is
:func:`plastr.experiments.report.needs_figure`.

The balances are the core's (``Simulator.balance_in``), as are the top-up
(``Simulator.top_up``, ``World.top_up``: each low cell's share its deficit's, off by
:data:`plastr.TOP_UP_SPREAD`) and the emptied blade.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, List, Mapping, Optional, Protocol, Sequence, Tuple, runtime_checkable

import numpy as np
import numpy.typing as npt

from .._core import COMPLETED_TOLERANCE, LOSS_ALLOWANCE, MIN_RECOVERY, Simulator, loss_allowance
from ..errors import DeviceError, InvalidTypeError, InvalidValueError

__all__ = [
    "LOSS_ALLOWANCE",
    "allowance",
    "MIN_TOP_UP",
    "MIN_RECOVERY",
    "Need",
    "needs",
    "asked",
    "tiles",
    "table",
    "Operator",
    "SimulatedOperator",
    "ManualOperator",
]

Mask = npt.NDArray[np.bool_]
Rect = Tuple[float, float, float, float]

# LOSS_ALLOWANCE (m³ per m² of wall: eq. 3's ν over the paper's work area, the default
# 100 cm³ over 0.6 m²) and MIN_RECOVERY (the least load worth a trip to the bucket,
# 10 cm³) are the core's, as is the rule that empties the blade (Simulator.empties_blade).


def allowance(area: float) -> float:
    """What trowelling ``area`` m² of wall may lose, m³ (:data:`LOSS_ALLOWANCE` × the area)."""
    return loss_allowance(area)


#: The least top-up asked of an operator, m³: about a handful, the least one lays
#: with a trowel from a hawk (50 cm³; on a 0.9 m² station, 0.06 mm).
MIN_TOP_UP = 50e-6


@dataclass(frozen=True)
class Need:
    """One region's plaster against the target plane, m³: ``below`` (what its low
    cells lack), ``above`` (what its high ones hold over the plane), ``allowance``
    (what trowelling it may lose: :data:`LOSS_ALLOWANCE` × its area), ``low`` and
    ``high`` (the same beyond the completed tolerance: cells that fail). ``rect`` is
    the region's cells' bounding box (map frame, m) and ``mask`` its cells."""

    name: str
    rect: Rect
    area: float
    below: float
    above: float
    allowance: float
    low: float
    high: float
    mask: Mask = field(repr=False, compare=False)

    @property
    def spare(self) -> float:
        """Plaster over the plane beyond what the region's low cells lack (negative: short)."""
        return self.above - self.below

    @property
    def missing(self) -> float:
        """What the region lacks for its low cells and its allowance, where some of its
        cells fail low (else 0), and no more than its low cells lack (``below``): no
        sweep within it can bring that."""
        return min(self.below, max(0.0, self.allowance - self.spare)) if self.low > 0 else 0.0

    @property
    def surplus(self) -> float:
        """What the region holds beyond its low cells and its allowance, where some of
        its cells fail high (else 0): for the bucket."""
        return max(0.0, self.spare - self.allowance) if self.high > 0 else 0.0

    def to_json(self) -> Dict[str, Any]:
        cm3 = {k: getattr(self, k) * 1e6 for k in ("below", "above", "allowance", "low", "high", "missing", "surplus")}
        return {"name": self.name, "rect": list(self.rect), "area_m2": self.area, **cm3, "units": "cm3"}


def _rect_of(mask: Mask, origin: Sequence[float], resolution: float) -> Rect:
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    x0, y0 = origin
    return (
        x0 + int(cols[0]) * resolution,
        y0 + int(rows[0]) * resolution,
        x0 + (int(cols[-1]) + 1) * resolution,
        y0 + (int(rows[-1]) + 1) * resolution,
    )


def needs(sim: Simulator, regions: Mapping[str, Mask]) -> List[Need]:
    """Each region's :class:`Need` on ``sim``'s grid as it is now (the truth, or a
    measured map ``observe``\\ d into it); ``regions`` maps names to bool masks of the
    map's shape."""
    if not isinstance(sim, Simulator):
        raise InvalidTypeError(f"sim must be a plastr.Simulator, got {type(sim).__name__}")
    em = sim.elevation_map()
    cell = em.resolution**2
    out = []
    for name, mask in regions.items():
        m = np.asarray(mask)
        if m.dtype != np.bool_ or m.shape != em.shape:
            raise InvalidValueError(f"region {name!r} must be a bool mask of shape {em.shape}, got {m.dtype} {m.shape}")
        if not m.any():
            raise InvalidValueError(f"region {name!r} has no cells")
        below, above = sim.balance_in(m)
        low, high = sim.balance_in(m, COMPLETED_TOLERANCE)
        area = int(m.sum()) * cell
        out.append(
            Need(
                name=name,
                rect=_rect_of(m, em.origin, em.resolution),
                area=area,
                below=below,
                above=above,
                allowance=allowance(area),
                low=low,
                high=high,
                mask=m,
            )
        )
    return out


def tiles(sim: Simulator, size: float = 0.2) -> Dict[str, Mask]:
    """The simulator's work area cut into tiles of about ``size`` m (at least one), as
    masks named as an operator reads a wall: columns A, B, … from the left, rows 1,
    2, … from the bottom ("B1"). The regions of one work area, where the blade reaches
    every tile: what it lacks is the area's, the tiles say where."""
    size = float(size)
    if not (math.isfinite(size) and size > 0):
        raise InvalidValueError(f"size must be a positive length in metres, got {size!r}")
    cells = sim.work_cells
    em = sim.elevation_map()
    x0, y0, x1, y1 = sim.work_area
    nx, ny = max(1, round((x1 - x0) / size)), max(1, round((y1 - y0) / size))
    if nx > 26:
        raise InvalidValueError(f"size {size} m cuts the work area into {nx} columns; at most 26 are named")
    cols = em.origin[0] + (np.arange(em.shape[1]) + 0.5) * em.resolution
    rows = em.origin[1] + (np.arange(em.shape[0]) + 0.5) * em.resolution
    ci = np.clip(((cols - x0) / (x1 - x0) * nx).astype(int), 0, nx - 1)
    ri = np.clip(((rows - y0) / (y1 - y0) * ny).astype(int), 0, ny - 1)
    out = {}
    for r in range(ny):
        for c in range(nx):
            m = cells & (ri[:, None] == r) & (ci[None, :] == c)
            if m.any():
                out[f"{chr(ord('A') + c)}{r + 1}"] = m
    return out


def table(rows: Sequence[Need]) -> str:
    """The regions' plaster (markdown, cm³): what each lacks and holds beyond the
    plane, its allowance, and what is missing (for the operator) and surplus (for the
    bucket)."""
    lines = [
        "| region | area m² | below cm³ | above cm³ | allowance cm³ | missing cm³ | surplus cm³ |",
        "|---|---|---|---|---|---|---|",
    ]
    for n in rows:
        lines.append(
            f"| {n.name} | {n.area:.3f} | {n.below * 1e6:.0f} | {n.above * 1e6:.0f} | {n.allowance * 1e6:.0f} "
            f"| {n.missing * 1e6:.0f} | {n.surplus * 1e6:.0f} |"
        )
    return "\n".join(lines) + "\n"


@runtime_checkable
class Operator(Protocol):
    """The person beside the robot who adds plaster where it is asked:
    ``top_up(asked)`` returns the volume added to each region (its name: m³);
    ``empty_blade(load)`` scrapes the blade into the bucket (``load``: what the run
    believes it holds, m³) and returns what was recovered, m³."""

    def top_up(self, asked: Sequence[Need]) -> Dict[str, float]: ...

    def empty_blade(self, load: float) -> float: ...


class SimulatedOperator:
    """Adds what each region asked lacks (:attr:`Need.missing`) through ``apply(mask,
    volume)``, a world's or a simulator's ``top_up``, as an operator would: on the
    region's low cells, with the core's spread; empties the blade through ``empty()``
    (a world's ``empty_blade``: what its blade really held)."""

    def __init__(self, apply: Callable[[Mask, float], float], empty: Optional[Callable[[], float]] = None) -> None:
        for name, f in (("apply", apply), ("empty", empty)):
            if f is not None and not callable(f):
                raise InvalidTypeError(f"{name} must be callable, got {type(f).__name__}")
        self._apply, self._empty = apply, empty

    def top_up(self, asked: Sequence[Need]) -> Dict[str, float]:
        return {n.name: float(self._apply(n.mask, n.missing)) for n in asked}

    def empty_blade(self, load: float) -> float:
        if self._empty is None:
            raise InvalidValueError("this operator has no blade to empty: give SimulatedOperator(apply, empty)")
        return float(self._empty())


class ManualOperator:
    """Asks a person: ``tell`` shows what to add where (the table, and the picture's
    path when there is one), ``ask`` waits until it is done. An answer of "skip" adds
    nothing; any other (Enter) says it was added as asked."""

    def __init__(
        self, ask: Callable[[str], Any] = input, tell: Callable[[str], Any] = print, picture: Optional[str] = None
    ) -> None:
        self._ask, self._tell, self.picture = ask, tell, picture

    def top_up(self, asked: Sequence[Need]) -> Dict[str, float]:
        total = sum(n.missing for n in asked)
        where = f" (picture: {self.picture})" if self.picture else ""
        self._tell(f"plaster to add, {total * 1e6:.0f} cm³ in all{where}:\n" + table(asked))
        try:
            answer = str(self._ask("add it where each region's low cells are, then press Enter ('skip' adds none): "))
        except EOFError:  # no terminal to ask on: say so rather than fail with the bare EOF
            raise DeviceError(
                "plaster is missing, and there is no one to ask: run on a terminal, or without --top-ups"
            ) from None
        if answer.strip().lower() == "skip":
            return {n.name: 0.0 for n in asked}
        return {n.name: n.missing for n in asked}

    def empty_blade(self, load: float) -> float:
        """Asks for the blade to be scraped into the bucket; what it held is the run's
        belief (``load``), as no one weighs it."""
        self._tell(f"the blade holds about {load * 1e6:.0f} cm³ the wall does not need (as read off the maps)")
        try:
            answer = str(self._ask("scrape it into the bucket, then press Enter ('skip' leaves it on): "))
        except EOFError:
            raise DeviceError(
                "the blade is to be emptied, and there is no one to ask: run on a terminal, or without --recover"
            ) from None
        return 0.0 if answer.strip().lower() == "skip" else float(load)


def asked(rows: Sequence[Need]) -> List[Need]:
    """The regions to top up: those missing at least :data:`MIN_TOP_UP`."""
    return [n for n in rows if n.missing >= MIN_TOP_UP]
