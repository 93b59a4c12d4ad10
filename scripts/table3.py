"""The simulated half of the paper's Table III on the 52 built-in walls.

    .venv/bin/python scripts/table3.py [--count 52] [--actions 20] [--planners a,b,...]

Prints a markdown table: mean ± std of completed area, V_norm, RMSE (mm) and trowel
distance (m) per planner, plus planning time. (Issue 4 turns this into
`plastr experiment`, resumable and parallel.)
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

import plastr


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--count", type=int, default=plastr.scenarios.COUNT)
    ap.add_argument("--actions", type=int, default=20)
    ap.add_argument("--planners", default=",".join(plastr.PLANNERS))
    args = ap.parse_args()
    names = args.planners.split(",")
    rows = {n: [] for n in names}
    start = time.perf_counter()
    for i in range(args.count):
        scene = plastr.scenarios.builtin(i)
        for n in names:
            kwargs = {"seed": i} if n == "random" else {}
            ep = plastr.run_episode(scene, plastr.planner(n, **kwargs), actions=args.actions)
            m = ep.final
            rows[n].append((m.completed_area, m.v_norm, m.rmse * 1e3, ep.trowel_distance, ep.plan_seconds))
        print(f"scenario {i + 1}/{args.count} done, {time.perf_counter() - start:.0f} s", file=sys.stderr)
    print(f"| Planner | Completed area | V_norm | RMSE [mm] | Trowel distance [m] | plan time per episode [s] |")
    print("|---|---|---|---|---|---|")
    for n in names:
        a = np.asarray(rows[n])
        mu, sd = a.mean(0), a.std(0)
        cells = [f"{mu[j]:.3f} ± {sd[j]:.3f}" for j in range(4)]
        print(f"| {n} | " + " | ".join(cells) + f" | {mu[4]:.2f} |")
    print(f"\n{args.count} scenarios × {len(names)} planners × {args.actions} actions in "
          f"{time.perf_counter() - start:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
