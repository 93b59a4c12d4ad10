"""Worlds of the project's own making: a family of imperfect simulated real worlds,
generated from a seed as the walls are, well apart from the two surface presets, so
that a planner is judged on worlds nobody tuned it on.

``family(k)`` is the k-th world (a :class:`plastr.real.world.WorldSpec`), the same on every
machine and release: its parameters are drawn from :data:`RANGES` by NumPy's PCG64
seeded with (:data:`FAMILY_SEED`, k), again until the world lies at least
:data:`MIN_DISTANCE` from both presets in the normalised parameter space (each
parameter scaled to [0, 1] over its range, Euclidean distance; the b factor on a log
scale). Even k are vertical walls, odd k horizontal ones. Every effect is drawn, so a
family world's surface only says which of the paper's two surfaces it stands for
(``plastr experiment --world-family 3``, a study's ``--world-family 3``). The camera's
quantisation stays the Kinect's whole millimetre (its reading, not a property of the
world).
"""

from __future__ import annotations

import math
from typing import Any, Dict, List, Tuple

import numpy as np

from ..errors import InvalidTypeError, InvalidValueError
from .world import EFFECTS_0_2, NONE, SURFACES, WorldSpec

__all__ = ["RANGES", "LOG_SCALE", "MIN_DISTANCE", "FAMILY_SEED", "MAX_INDEX", "WorldSpec", "family", "name", "distance"]

#: ``{WorldSpec field: (lo, hi)}``, each family world's draw. Wide enough to hold both
#: presets and worlds far from them on every side: a world trowel from 0.6 to 2.5 times
#: the planner's ``b`` (presets 1.5), up to twice the presets' spill, failed adhesion
#: from rare to most fills, residue and smear from none to half, a finish from 0.3 to
#: 1.6 mm, and a camera from better to worse than the Kinect's (noise 0.35–1.2 mm,
#: 0.2–3 % dropped pixels).
RANGES: Dict[str, Tuple[float, float]] = {
    "trowel_b_factor": (0.6, 2.5),
    "edge_spill": (0.0, 0.5),
    "fill_failure": (0.05, 0.65),
    "residue": (0.0, 0.5),
    "smear": (0.0, 0.5),
    "finish_spread": (0.0003, 0.0016),
    "noise": (0.00035, 0.0012),
    "dropout": (0.002, 0.03),
}
#: Parameters drawn (and measured) on a log scale: a factor, 0.6× is as far from 1× as 1.67×.
LOG_SCALE = ("trowel_b_factor",)
#: Least normalised distance of a family world from either preset: about as far as the
#: presets lie from each other (0.67). The cube has side 1 in 8 dimensions, so a uniform
#: draw lies about 1.1 from a preset and 0.6 turns away about 5 % of the draws.
MIN_DISTANCE = 0.6
#: The family's seed, apart from every other stream in plastr.
FAMILY_SEED = 0x504C_5753  # "PLWS"
#: The largest index: 2**32 worlds are enough for anyone.
MAX_INDEX = 2**32 - 1
#: The effects a 0.2.0 world did not have are none in every family world, so that the
#: family stays what it was (the paper's whole-episode effects are the presets' business).
_NONE_LATER = {k: v for k, v in NONE.items() if k not in EFFECTS_0_2}
#: Draws tried before giving up (never reached: 5 % of draws are turned away).
_TRIES = 1000


def _unit(spec: WorldSpec) -> "np.ndarray[Any, np.dtype[np.float64]]":
    out: List[float] = []
    for k, (lo, hi) in RANGES.items():
        v = float(getattr(spec, k))
        out.append((math.log(v / lo) / math.log(hi / lo)) if k in LOG_SCALE else (v - lo) / (hi - lo))
    return np.array(out)


def distance(a: WorldSpec, b: WorldSpec) -> float:
    """The normalised distance between two worlds' parameters of :data:`RANGES`."""
    return float(np.linalg.norm(_unit(a) - _unit(b)))


def presets() -> Tuple[WorldSpec, ...]:
    """The surface presets the family keeps away from: 0.2.0's, fitted to Table I
    alone, around which the family was drawn (so that it stays what it was)."""
    return tuple(WorldSpec(f"{s}-table-i") for s in SURFACES)


def name(k: int) -> str:
    """The k-th world's name in labels and folders: ``family-3``."""
    return f"family-{_index(k)}"


def _index(k: int) -> int:
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)):
        raise InvalidTypeError(f"a family world's index must be an int, got {type(k).__name__}")
    if not 0 <= k <= MAX_INDEX:
        raise InvalidValueError(f"a family world's index must lie in 0..{MAX_INDEX}, got {k}")
    return int(k)


def family(k: int) -> WorldSpec:
    """The k-th world of the family (see the module's description)."""
    k = _index(k)
    rng = np.random.Generator(np.random.PCG64([FAMILY_SEED, k]))
    surface = SURFACES[k % len(SURFACES)]
    near = presets()
    for _ in range(_TRIES):
        u = rng.random(len(RANGES))
        # three significant digits: a world one can write down, and the same JSON everywhere
        drawn = {
            key: float(f"{lo * (hi / lo) ** x if key in LOG_SCALE else lo + (hi - lo) * x:.3g}")
            for (key, (lo, hi)), x in zip(RANGES.items(), u)
        }
        spec = WorldSpec(surface, **drawn, **_NONE_LATER)
        if min(distance(spec, p) for p in near) >= MIN_DISTANCE:
            return spec
    raise AssertionError(f"family world {k}: no draw lies {MIN_DISTANCE} from the presets")  # pragma: no cover
