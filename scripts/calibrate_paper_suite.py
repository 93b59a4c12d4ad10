"""Chooses the paper suite's plaster family (``plastr.scenarios.FAMILY``, declared in
``rust/scenario.rs`` as ``Family::default``) so that the three baselines, which have
nothing to tune, land on the paper's simulated Table III rows.

The paper's 52 starting conditions were "collected from real-world data" and are not
public. This script searches the family's ranges: each candidate family generates the
52 paper-suite walls (the suite's own seeds, ``plastr.scenarios.seed(i)``), runs
random, high-to-low and strips for 20 actions on each (random seeded as in
``plastr experiment``), and scores the means against the paper's rows (completed
area, V_norm, RMSE; high-to-low's distance; strips' spread). Nelder-Mead, seeded,
deterministic; the search variables and their bounds are in ``VARIABLES``.

    .venv/bin/python scripts/calibrate_paper_suite.py            # search, print the family
    .venv/bin/python scripts/calibrate_paper_suite.py --check    # score the shipped family

The family it prints is then written into ``Family::default`` by hand (and the suite's
digests in ``tests/test_scenarios.py`` updated): the suite is fixed by the code, not by
this script, so it never changes behind anyone's back.

How the shipped family was reached: Nelder-Mead (250 iterations) from a family of 20
dollops on a 1.5 mm base coat, with the thickness range added once it showed that
strips' V_norm pins the applied volume (about 1900 cm³); it settled at score 24.6 with
strips at 0.988 ± 0.019, on the edge of the paper's band. A one-variable-at-a-time
probe around that point (``--start`` with one variable changed) found narrower dollop
radii (span 0.03 m) and taller small dollops (height from 12 mm) steadier for strips
(0.995 ± 0.014) at a slightly higher score; that point, rounded, is the start point
below and ``Family::default``. ``--check`` on it: score 37.6.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from typing import Dict, List, Sequence, Tuple

import numpy as np

from plastr import scenarios
from plastr.episode import run_episode
from plastr.experiments.driver import planner_seed
from plastr.planners import planner

ACTIONS = 20
BASELINES = ("random", "high-to-low", "strips")
#: The paper's simulated Table III rows: completed area, V_norm, RMSE (m), distance (m).
PAPER = {
    "random": (0.898, 0.849, 1.367e-3, 8.575),
    "high-to-low": (0.926, 0.879, 0.716e-3, 13.529),
    "strips": (0.994, 0.942, 0.277e-3, 13.720),
}
PAPER_STD = {"random": 0.040, "high-to-low": 0.067, "strips": 0.006}
#: What one unit of mismatch is worth in the score, per metric: completed area first
#: (the issue's targets), V_norm, RMSE and distance as guides.
SCALE = (0.01, 0.03, 0.5e-3, 3.0)

#: Search variables: (name, lower bound, upper bound, start); ``family()`` maps them
#: onto the family's ranges. The remaining ranges keep their shipped values.
VARIABLES: List[Tuple[str, float, float, float]] = [
    ("thickness_mid", 0.002, 0.005, 0.0032),
    ("dollops_mid", 2.0, 40.0, 18.5),
    ("radius_lo", 0.02, 0.10, 0.052),
    ("radius_span", 0.0, 0.08, 0.03),
    ("height_lo", 0.003, 0.03, 0.012),
    ("height_span", 0.0, 0.02, 0.02),
    ("base_mid", 0.0, 0.003, 0.00164),
    ("coverage_mid", 0.1, 0.9, 0.67),
    ("strokes_hi", 0.0, 8.0, 4.2),
    ("bands_hi", 0.0, 4.0, 2.2),
]


def family(x: Sequence[float]) -> Dict[str, Tuple[float, float]]:
    """The family ranges of search point ``x`` (rounded to 0.1 µm, 1e-4 in counts)."""
    v = dict(zip([n for n, *_ in VARIABLES], x))
    r = lambda lo, hi, d=7: (round(max(lo, 0.0), d), round(max(hi, lo, 0.0), d))  # noqa: E731
    return {
        "thickness": r(0.9 * v["thickness_mid"], 1.1 * v["thickness_mid"]),
        "dollops": r(0.75 * v["dollops_mid"], 1.25 * v["dollops_mid"], 4),
        "dollop_radius": r(v["radius_lo"], v["radius_lo"] + v["radius_span"]),
        "dollop_height": r(v["height_lo"], v["height_lo"] + v["height_span"]),
        "base": r(0.6 * v["base_mid"], 1.4 * v["base_mid"]),
        "coverage": r(max(v["coverage_mid"] - 0.2, 0.0), min(v["coverage_mid"] + 0.2, 1.0), 4),
        "strokes": r(0.0, v["strokes_hi"], 4),
        "bands": r(0.0, v["bands_hi"], 4),
    }


def wall(args: Tuple[int, Dict[str, Tuple[float, float]]]) -> Dict[str, Tuple[float, ...]]:
    """Final (completed, V_norm, RMSE, distance) of each baseline on paper wall ``i``."""
    i, fam = args
    scene = scenarios.hand_applied(scenarios.seed(i, "paper"), **fam)
    out = {}
    for name in BASELINES:
        kwargs = {"seed": planner_seed(f"paper-{i:02d}", 0)} if name == "random" else {}
        m = run_episode(scene, planner(name, **kwargs), ACTIONS).final
        out[name] = (m.completed_area, m.v_norm, m.rmse, m.trowel_distance)
    return out


def evaluate(fam: Dict[str, Tuple[float, float]], pool: ProcessPoolExecutor, walls: int = scenarios.COUNT):
    """Per baseline: the mean and std over the walls of (completed, V_norm, RMSE, distance)."""
    per = list(pool.map(wall, [(i, fam) for i in range(walls)]))
    return {b: (np.mean([p[b] for p in per], axis=0), np.std([p[b] for p in per], axis=0)) for b in BASELINES}


def score(stats) -> float:
    """Squared, scaled mismatch to the paper's rows; a steep penalty for a completed
    area outside 80 % of the paper's ± std, for breaking the order random <
    high-to-low < strips (with a 0.5 pp gap), and for strips spreading more than the
    paper's."""
    s = 0.0
    for b in BASELINES:
        mean, _ = stats[b]
        target = PAPER[b]
        for k in range(3):
            s += ((mean[k] - target[k]) / SCALE[k]) ** 2
        s += (max(0.0, abs(mean[0] - target[0]) - 0.8 * PAPER_STD[b]) / 0.002) ** 2
    s += ((stats["high-to-low"][0][3] - PAPER["high-to-low"][3]) / SCALE[3]) ** 2
    r, h, t = (stats[b][0][0] for b in BASELINES)
    s += (max(0.0, r - h + 0.005) / 0.002) ** 2 + (max(0.0, h - t + 0.005) / 0.002) ** 2
    s += (max(0.0, stats["strips"][1][0] - PAPER_STD["strips"]) / 0.005) ** 2
    return s


def report(stats) -> str:
    lines = [
        f"{'':12} {'completed':>16} {'paper':>14} {'V_norm':>7} {'paper':>6} "
        f"{'RMSE mm':>8} {'paper':>6} {'dist m':>7} {'paper':>7}"
    ]
    for b in BASELINES:
        (c, v, e, d), (cs, *_rest) = stats[b]
        pc, pv, pe, pd = PAPER[b]
        lines.append(
            f"{b:12} {c:>9.3f} ± {cs:.3f} {pc:>7.3f} ± {PAPER_STD[b]:.3f} {v:>7.3f} {pv:>6.3f} "
            f"{e * 1e3:>8.3f} {pe * 1e3:>6.3f} {d:>7.2f} {pd:>7.2f}"
        )
    return "\n".join(lines)


def nelder_mead(f, x0: np.ndarray, lo: np.ndarray, hi: np.ndarray, iterations: int, step: float = 0.15):
    """Minimises ``f`` over the box [lo, hi] (points clipped into it) from ``x0``."""
    clip = lambda x: np.minimum(np.maximum(x, lo), hi)  # noqa: E731
    simplex = [clip(x0)]
    for k in range(len(x0)):
        x = x0.copy()
        x[k] += step * (hi[k] - lo[k]) * (1 if x0[k] + step * (hi[k] - lo[k]) <= hi[k] else -1)
        simplex.append(clip(x))
    values = [f(x) for x in simplex]
    for _ in range(iterations):
        order = np.argsort(values)
        simplex, values = [simplex[i] for i in order], [values[i] for i in order]
        centroid = np.mean(simplex[:-1], axis=0)
        reflected = clip(centroid + (centroid - simplex[-1]))
        fr = f(reflected)
        if fr < values[0]:
            expanded = clip(centroid + 2 * (centroid - simplex[-1]))
            fe = f(expanded)
            simplex[-1], values[-1] = (expanded, fe) if fe < fr else (reflected, fr)
        elif fr < values[-2]:
            simplex[-1], values[-1] = reflected, fr
        else:
            contracted = clip(centroid + 0.5 * (simplex[-1] - centroid))
            fc = f(contracted)
            if fc < values[-1]:
                simplex[-1], values[-1] = contracted, fc
            else:  # shrink towards the best
                simplex = [simplex[0]] + [clip(simplex[0] + 0.5 * (x - simplex[0])) for x in simplex[1:]]
                values = [values[0]] + [f(x) for x in simplex[1:]]
    best = int(np.argmin(values))
    return simplex[best], values[best]


def main(argv: Sequence[str] = ()) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--check", action="store_true", help="score the shipped family (plastr.scenarios.FAMILY) and stop")
    p.add_argument("--iterations", type=int, default=200, help="Nelder-Mead iterations")
    p.add_argument("--walls", type=int, default=scenarios.COUNT, help="calibrate on the first WALLS walls")
    p.add_argument("--start", type=json.loads, default=None, help="start point, a JSON list of the variables")
    args = p.parse_args(argv or None)
    with ProcessPoolExecutor(2) as pool:
        if args.check:
            stats = evaluate(dict(scenarios.FAMILY), pool, args.walls)
            print(report(stats))
            print(f"score {score(stats):.2f}")
            return 0
        names = [n for n, *_ in VARIABLES]
        lo = np.array([v[1] for v in VARIABLES])
        hi = np.array([v[2] for v in VARIABLES])
        x0 = np.array(args.start if args.start is not None else [v[3] for v in VARIABLES], dtype=float)
        best = [np.inf]
        start = time.perf_counter()

        def f(x: np.ndarray) -> float:
            s = score(evaluate(family(x), pool, args.walls))
            if s < best[0]:
                best[0] = s
                print(
                    f"{time.perf_counter() - start:7.0f} s  score {s:8.2f}  "
                    f"x {json.dumps([round(float(v), 6) for v in x])}",
                    flush=True,
                )
            return s

        x, s = nelder_mead(f, x0, lo, hi, args.iterations)
        stats = evaluate(family(x), pool, args.walls)
        print(report(stats))
        print(f"score {s:.2f}; variables " + ", ".join(f"{n} {v:.6g}" for n, v in zip(names, x)))
        print("family: " + json.dumps(family(x)))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
