"""The ``plastr`` command line."""

from __future__ import annotations

import argparse
import sys
import time
from typing import List, Optional, Sequence

import numpy as np

from . import scenarios
from ._core import Metrics, Simulator
from .errors import PlastrError


def _row(label: str, m: Metrics) -> str:
    return (
        f"{label:<14} {m.completed_area:>10.3f} {m.v_norm:>8.3f} {m.rmse * 1e3:>9.3f} {m.trowel_distance:>10.2f}"
    )


def serpentine(work_area: Sequence[float], lanes: int) -> np.ndarray:
    """Sweeps up and down the centre lines of ``lanes`` equal vertical lanes of the
    work area, alternating direction: a fixed pattern, no planning."""
    x0, y0, x1, y1 = work_area
    xs = x0 + (np.arange(lanes) + 0.5) * (x1 - x0) / lanes
    rows = [(x, y0, x, y1) if i % 2 == 0 else (x, y1, x, y0) for i, x in enumerate(xs)]
    return np.asarray(rows, dtype=np.float64)


def demo(scenario: int, lanes: int, passes: int) -> int:
    scene = scenarios.builtin(scenario)
    sim = Simulator(scene)
    print(f"plastr demo: built-in scenario {scenario}, work area {scene.work_area} m, "
          f"target height {scene.target_height * 1e3:.2f} mm")
    print(f"{passes} serpentine pass(es) over {lanes} vertical lanes (a fixed pattern; no planner)\n")
    print(f"{'':<14} {'completed':>10} {'V_norm':>8} {'RMSE mm':>9} {'distance m':>10}")
    print(_row("initial", sim.metrics()))
    pattern = serpentine(scene.work_area, lanes)
    t = time.perf_counter()
    for p in range(passes):
        sim.sweeps(pattern)
        print(_row(f"after pass {p + 1}", sim.metrics()))
    elapsed = time.perf_counter() - t
    ledger = sim.ledger()
    print(f"\nsimulated {sim.trowel_distance:.1f} m of trowelling in {elapsed * 1e3:.1f} ms")
    print(f"volume ledger (cm³): grid {ledger.grid * 1e6:.2f} + buffer {ledger.buffer * 1e6:.2f} "
          f"+ spilled {ledger.spilled * 1e6:.2f} = {ledger.total * 1e6:.2f}")
    return 0


def main(argv: Optional[List[str]] = None) -> int:
    parser = argparse.ArgumentParser(prog="plastr", description="Planning for robotic plaster trowelling.")
    sub = parser.add_subparsers(dest="command", required=True)
    d = sub.add_parser("demo", help="sweep a built-in simulated wall and print the metrics")
    d.add_argument("--scenario", type=int, default=0, help=f"built-in scenario, 0..{scenarios.COUNT - 1}")
    d.add_argument("--lanes", type=int, default=20, help="vertical lanes per pass (default 20)")
    d.add_argument("--passes", type=int, default=2, help="serpentine passes (default 2)")
    args = parser.parse_args(argv)
    try:
        if args.command == "demo":
            if args.lanes < 1 or args.passes < 1:
                parser.error("--lanes and --passes must be at least 1")
            return demo(args.scenario, args.lanes, args.passes)
    except PlastrError as e:
        print(f"plastr: error: {e}", file=sys.stderr)
        return 2
    return 1


if __name__ == "__main__":
    sys.exit(main())
