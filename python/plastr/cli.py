"""The ``plastr`` command line."""

from __future__ import annotations

import argparse
import sys
import time
from typing import List, Optional

from . import scenarios
from ._core import Metrics
from .episode import run_episode
from .errors import PlastrError
from .planners import PLANNERS, planner

DEMO_PLANNERS = "strips,plastr-random"


def _cells(m: Metrics) -> str:
    return f"{m.completed_area:>9.3f} {m.v_norm:>7.3f} {m.rmse * 1e3:>8.3f} {m.trowel_distance:>7.2f}"


def demo(scenario: int, actions: int, names: List[str]) -> int:
    scene = scenarios.builtin(scenario)
    print(f"plastr demo: built-in scenario {scenario}, work area {scene.work_area} m, "
          f"target height {scene.target_height * 1e3:.2f} mm, {actions} actions per planner\n")
    episodes = []
    for name in names:
        t = time.perf_counter()
        episodes.append(run_episode(scene, planner(name), actions=actions))
        print(f"  {name}: planned and trowelled in {time.perf_counter() - t:.2f} s")
    head = "".join(f" | {n:^34}" for n in names)
    sub = "".join(f" | {'completed':>9} {'V_norm':>7} {'RMSE mm':>8} {'dist m':>7}" for _ in names)
    print(f"\n{'action':>6}{head}\n{'':>6}{sub}")
    for i in range(actions + 1):
        print(f"{i:>6}" + "".join(f" | {_cells(ep.metrics[i])}" for ep in episodes))
    print()
    for ep in episodes:
        ledger = ep.simulator.ledger()
        print(f"{ep.planner}: volume ledger (cm³) grid {ledger.grid * 1e6:.1f} + buffer {ledger.buffer * 1e6:.1f} "
              f"+ spilled {ledger.spilled * 1e6:.1f} = {ledger.total * 1e6:.1f}")
    return 0


def main(argv: Optional[List[str]] = None) -> int:
    parser = argparse.ArgumentParser(prog="plastr", description="Planning for robotic plaster trowelling.")
    sub = parser.add_subparsers(dest="command", required=True)
    d = sub.add_parser("demo", help="trowel a built-in simulated wall with two planners and print the metrics")
    d.add_argument("--scenario", type=int, default=0, help=f"built-in scenario, 0..{scenarios.COUNT - 1}")
    d.add_argument("--actions", type=int, default=20, help="sweeps per planner (default 20)")
    d.add_argument("--planners", default=DEMO_PLANNERS,
                   help=f"comma-separated, from: {', '.join(PLANNERS)} (default {DEMO_PLANNERS})")
    args = parser.parse_args(argv)
    try:
        if args.command == "demo":
            if args.actions < 1:
                parser.error("--actions must be at least 1")
            names = [n.strip() for n in args.planners.split(",") if n.strip()]
            for n in names:
                if n not in PLANNERS:
                    parser.error(f"unknown planner {n!r}; known: {', '.join(PLANNERS)}")
            if not names:
                parser.error("--planners names no planner")
            return demo(args.scenario, args.actions, names)
    except PlastrError as e:
        print(f"plastr: error: {e}", file=sys.stderr)
        return 2
    return 1


if __name__ == "__main__":
    sys.exit(main())
