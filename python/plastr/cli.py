"""The ``plastr`` command line: ``plastr demo`` and ``plastr experiment``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any, Dict, List, NoReturn, Optional

from . import report, scenarios
from .errors import ExperimentError, PlastrError
from .experiment import DEFAULT_PLANNERS, EPISODES, SETTINGS, Record, run_experiment
from .planners import PLANNERS

DEMO_PLANNERS = "strips,plastr-random"
DEMO_OUT = "plastr-demo"


class _Parser(argparse.ArgumentParser):
    """Bad arguments give one line, not the usage block."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _cells(m: Dict[str, float]) -> str:
    return f"{m['completed_area']:>9.3f} {m['v_norm']:>7.3f} {m['rmse'] * 1e3:>8.3f} {m['trowel_distance']:>7.2f}"


def _print_side_by_side(records: List[Record]) -> None:
    head = "".join(f" | {r['planner']:^34}" for r in records)
    sub = "".join(f" | {'completed':>9} {'V_norm':>7} {'RMSE mm':>8} {'dist m':>7}" for _ in records)
    print(f"\n{'action':>6}{head}\n{'':>6}{sub}")
    for i in range(len(records[0]["metrics"])):
        print(f"{i:>6}" + "".join(f" | {_cells(r['metrics'][i])}" for r in records))


def demo(scenario: int, actions: int, names: List[str], out: Path, pictures: bool) -> int:
    scene = scenarios.builtin(scenario)
    print(f"plastr demo: built-in scenario {scenario}, work area {scene.work_area} m, "
          f"target height {scene.target_height * 1e3:.2f} mm, {actions} actions per planner")
    unknown = [n for n in names if n not in PLANNERS]
    if unknown or not names:
        raise ExperimentError(f"unknown planner {unknown[0]!r}; known: {', '.join(PLANNERS)}" if unknown
                              else "--planners names no planner")
    # the demo always starts afresh: drop the files of an earlier demo in this folder
    for name in [EPISODES, SETTINGS, report.RESULTS, report.TABLE, report.CONVERGENCE]:
        (out / name).unlink(missing_ok=True)
    for stale in out.glob("progress-*.png") if out.is_dir() else []:
        stale.unlink()
    exp = run_experiment(out, [f"builtin-{scenario}"], planners=names, actions=actions, workers=1, progress=False,
                         pictures=pictures)
    _print_side_by_side(exp.records)
    print()
    for r in exp.records:
        print(f"{r['planner']}: planned in {r['plan_seconds']:.2f} s")
    print(f"\n{exp.table()}")
    print(f"report written to {out}/: {', '.join(sorted(p.name for p in out.iterdir() if not p.name.startswith('.')))}")
    return 0


def experiment(args: argparse.Namespace) -> int:
    source: Any = args.scenarios
    exp = run_experiment(args.out, source, count=args.count, planners=args.planners, actions=args.actions,
                         seeds=args.seeds, workers=args.workers, executor=args.executor, address=args.address,
                         progress=not args.quiet, pictures=not args.no_pictures, world=args.world)
    print(exp.table())
    print(f"{len(exp.records)} episodes ({exp.ran} run now, {len(exp.records) - exp.ran} already done) "
          f"in {exp.seconds:.0f} s; results in {exp.out}/")
    return 0


def _positive(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {v}")
    return v


def main(argv: Optional[List[str]] = None) -> int:
    parser = _Parser(prog="plastr", description="Planning for robotic plaster trowelling.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    d = sub.add_parser("demo", help="trowel a built-in simulated wall with strips and PLASTR, print the metrics "
                                    "and write a small report")
    d.add_argument("--scenario", type=int, default=0, help=f"built-in scenario, 0..{scenarios.COUNT - 1}")
    d.add_argument("--actions", type=_positive, default=20, help="sweeps per planner (default 20)")
    d.add_argument("--planners", default=DEMO_PLANNERS,
                   help=f"comma-separated, from: {', '.join(PLANNERS)} (default {DEMO_PLANNERS})")
    d.add_argument("--out", type=Path, default=Path(DEMO_OUT), help=f"report folder (default {DEMO_OUT})")
    d.add_argument("--no-pictures", action="store_true", help="skip the PNG pictures")

    e = sub.add_parser("experiment", help="run scenarios × planners × seeds episodes (resumable) and report them "
                                          "like the paper's Table III and Fig. 7")
    e.add_argument("--scenarios", default="builtin", help="'builtin' or a folder of scenario .npz files")
    e.add_argument("--count", type=_positive, default=None, help="use only the first COUNT scenarios")
    e.add_argument("--planners", default=",".join(DEFAULT_PLANNERS), help="comma-separated (default: all six)")
    e.add_argument("--actions", type=_positive, default=20, help="sweeps per episode (default 20)")
    e.add_argument("--seeds", default="0", help="planner seeds, e.g. '0', '0,1,2' or '0-4' (default 0)")
    e.add_argument("--out", type=Path, required=True, help="output folder; re-running with it resumes")
    e.add_argument("--workers", type=_positive, default=None, help="local worker processes (default: one per core)")
    e.add_argument("--executor", choices=("local", "ray"), default="local", help="where episodes run")
    e.add_argument("--address", default=None, help="Ray cluster address (with --executor ray)")
    e.add_argument("--world", choices=("sim", "real"), default="sim",
                   help="'sim': the planner's simulator; 'real': the closed loop against the simulated real world, "
                        "sensed through a simulated depth camera")
    e.add_argument("--no-pictures", action="store_true", help="skip convergence.png and the progress pictures")
    e.add_argument("--quiet", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    try:
        if args.command == "demo":
            names = [n.strip() for n in args.planners.split(",") if n.strip()]
            if not 0 <= args.scenario < scenarios.COUNT:
                d.error(f"--scenario {args.scenario} is outside 0..{scenarios.COUNT - 1}")
            return demo(args.scenario, args.actions, names, args.out, not args.no_pictures)
        return experiment(args)
    except PlastrError as err:
        print(f"plastr {args.command}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"\nplastr {args.command}: interrupted; finished episodes are saved, run the same command to resume",
              file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
