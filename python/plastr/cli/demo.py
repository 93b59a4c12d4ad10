"""``plastr demo``: a built-in simulated wall trowelled by the demo's planners, the
metrics printed side by side and a small report written (``--wall``: a whole wall,
:mod:`.wall`)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any, List, Optional

from .. import scenarios
from ..errors import ExperimentError
from ..experiments import report
from ..experiments.driver import SETTINGS, planner_names, run_experiment
from ..experiments.records import EPISODES, Record, StateMetrics
from ..planners import PLANNERS
from . import wall
from .options import positive, view_option
from .wall import DEMO_PLANNERS

__all__ = ["add_parser", "run", "demo", "DEMO_OUT"]

DEMO_OUT = "plastr-demo"


def add_parser(sub: Any) -> argparse.ArgumentParser:
    demo_help = (
        f"trowel a built-in simulated wall with the planners {DEMO_PLANNERS.replace(',', ' and ')}, "
        "print the metrics and write a small report"
    )
    d: argparse.ArgumentParser = sub.add_parser("demo", help=demo_help, description=demo_help)
    d.add_argument("--scenario", type=int, default=0, help=f"built-in wall, 0..{scenarios.COUNT - 1}")
    d.add_argument(
        "--suite",
        choices=scenarios.SUITES,
        default=scenarios.DEFAULT_SUITE,
        help=f"built-in suite (default {scenarios.DEFAULT_SUITE}: the paper's setting, map = work area; "
        "margin: the work area inside a bare margin, as on the robot)",
    )
    d.add_argument("--actions", type=positive, default=20, help="sweeps per planner (default 20)")
    d.add_argument(
        "--planners",
        default=DEMO_PLANNERS,
        help=f"comma-separated, from: {', '.join(PLANNERS)} (default {DEMO_PLANNERS})",
    )
    d.add_argument("--out", type=Path, default=Path(DEMO_OUT), help=f"report folder (default {DEMO_OUT})")
    d.add_argument("--no-pictures", action="store_true", help="skip the PNG pictures")
    d.add_argument(
        "--wall",
        action="store_true",
        help=f"a whole simulated {wall.DEMO_WIDTH} m x {wall.DEMO_HEIGHT} m wall instead, station by station "
        "(--scenario is its seed)",
    )
    wall.material_options(d)
    view_option(d, "the runs, one entity tree per planner,")
    return d


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    if args.wall:
        return wall.demo(
            args.out, args.planners, not args.no_pictures, args.scenario, args.top_ups, args.recover, args.view
        )
    if args.top_ups or args.recover:
        parser.error("--top-ups and --recover are for a whole wall: give --wall too")
    names = args.planners.split(",")
    if not 0 <= args.scenario < scenarios.COUNT:
        parser.error(f"--scenario {args.scenario} is outside 0..{scenarios.COUNT - 1}")
    return demo(args.scenario, args.actions, names, args.out, not args.no_pictures, args.suite, args.view)


def _cells(m: StateMetrics) -> str:
    return f"{m.completed_area:>9.3f} {m.v_norm:>7.3f} {m.rmse * 1e3:>8.3f} {m.trowel_distance:>7.2f}"


def _print_side_by_side(records: List[Record]) -> None:
    head = "".join(f" | {r.planner:^34}" for r in records)
    sub = "".join(f" | {'completed':>9} {'V_norm':>7} {'RMSE mm':>8} {'dist m':>7}" for _ in records)
    print(f"\n{'action':>6}{head}\n{'':>6}{sub}")
    for i in range(len(records[0].metrics)):
        print(f"{i:>6}" + "".join(f" | {_cells(r.metrics[i])}" for r in records))


def demo(
    scenario: int,
    actions: int,
    names: List[str],
    out: Path,
    pictures: bool,
    suite: str = scenarios.DEFAULT_SUITE,
    view: Optional[str] = None,
) -> int:
    # every argument is checked before the first line is printed
    names = planner_names(names)
    if out.exists() and not out.is_dir():
        raise ExperimentError(f"--out {out} is a file, not a folder")
    scene = scenarios.builtin(scenario, suite)
    print(
        f"plastr demo: {suite} wall {scenario}, work area {scene.work_area} m, "
        f"target height {scene.target_height * 1e3:.2f} mm, {actions} actions per planner"
    )
    # the demo always starts afresh: drop the files of an earlier demo in this folder
    for name in [EPISODES, SETTINGS, report.RESULTS, report.TABLE, report.CONVERGENCE]:
        (out / name).unlink(missing_ok=True)
    for stale in out.glob("progress-*.png") if out.is_dir() else []:
        stale.unlink()
    exp = run_experiment(
        out, [f"{suite}-{scenario}"], planners=names, actions=actions, workers=1, progress=False, pictures=pictures
    )
    _print_side_by_side(exp.records)
    print()
    for r in exp.records:
        print(f"{r.planner}: planned in {r.plan_seconds:.2f} s")
    print(f"\n{exp.table()}")
    print(f"report written to {out}/: {', '.join(sorted(p.name for p in out.iterdir() if not p.name.startswith('.')))}")
    wall.view_folder(view, out)
    return 0
