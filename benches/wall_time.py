"""A whole simulated wall's time (issue 27's targets: plan time at most 1 s per action on
2 threads, the whole 3.0 m x 2.5 m wall in at most 5 minutes on 2 cores).

    .venv/bin/python benches/wall_time.py [--walls 3] [--planners strips,plastr]

Plans the stations of each hand-applied 3.0 m x 2.5 m wall (seeds 100, 101, ...) for the
simulated cell's UR10 within its safety envelope, then trowels it station by station
with each planner on 2 threads (`plastr.wall.trowel_wall`), timing every plan call and
the whole run (stations, planning, simulation, metrics). Prints, per planner, the
median and the longest plan time per action and the whole wall's time, each over the
walls.
"""

from __future__ import annotations

import argparse
import statistics
import time
from typing import Any, List

from plastr import scenarios
from plastr.experiments.driver import make_planner
from plastr.wall import by_station as wall


class Timed:
    """A planner whose every plan call is timed."""

    def __init__(self, inner: Any, times: List[float]) -> None:
        self.inner, self.times = inner, times
        self.name = inner.name
        if hasattr(inner, "finished"):
            self.finished = inner.finished
        if hasattr(inner, "reset"):
            self.reset = inner.reset

    def plan(self, sim: Any) -> Any:
        t = time.perf_counter()
        out = self.inner.plan(sim)
        self.times.append(time.perf_counter() - t)
        return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--walls", type=int, default=3)
    ap.add_argument("--planners", default="strips,plastr")
    args = ap.parse_args()
    for name in args.planners.split(","):
        per_action: List[float] = []
        whole: List[float] = []
        longest: List[float] = []
        for i in range(args.walls):
            scene = scenarios.hand_applied(100 + i, work_width=3.0, work_height=2.5)
            times: List[float] = []
            wall.make_planner = lambda n, seed, threads, t=times: Timed(make_planner(n, seed, threads), t)  # type: ignore[assignment]
            start = time.perf_counter()
            plan = wall.station_plan(scene.work_area)
            run = wall.trowel_wall(scene, plan, name, seed=i, threads=2)
            whole.append(time.perf_counter() - start)
            per_action += times
            longest.append(max(times))
            print(
                f"{name} wall {100 + i}: {plan.count} stations, {run.actions} actions, "
                f"plan median {statistics.median(times):.3f} s, longest {max(times):.3f} s, "
                f"whole wall {whole[-1]:.1f} s",
                flush=True,
            )
        print(
            f"{name}: plan per action median {statistics.median(per_action):.3f} s, longest "
            f"{max(longest):.3f} s; whole wall median {statistics.median(whole):.1f} s, "
            f"longest {max(whole):.1f} s ({args.walls} walls, 2 threads)"
        )


if __name__ == "__main__":
    main()
