"""``plastr experiment``: scenarios × planners × seeds episodes, resumable, reported
like the paper's Table III and Fig. 7 (:mod:`plastr.experiments.driver`)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from .. import scenarios
from ..experiments.driver import DEFAULT_PLANNERS, resolve_scenarios, run_experiment
from ..real.world import PRESETS
from .options import WORLD_MODEL, load_model, positive, world_spec

__all__ = ["add_parser", "run"]


def add_parser(sub: Any) -> argparse.ArgumentParser:
    e: argparse.ArgumentParser = sub.add_parser(
        "experiment",
        help="run scenarios × planners × seeds episodes (resumable) and report them "
        "like the paper's Table III and Fig. 7",
    )
    e.add_argument(
        "--scenarios",
        default=scenarios.DEFAULT_SUITE,
        help=f"a built-in suite ({', '.join(scenarios.SUITES)}; 'builtin' is the default, "
        f"{scenarios.DEFAULT_SUITE}) or a folder of scenario .npz files",
    )
    e.add_argument("--count", type=positive, default=None, help="use only the first COUNT scenarios")
    e.add_argument("--planners", default=",".join(DEFAULT_PLANNERS), help="comma-separated (default: all seven)")
    e.add_argument("--actions", type=positive, default=20, help="sweeps per episode (default 20)")
    e.add_argument("--seeds", default="0", help="planner seeds, e.g. '0', '0,1,2' or '0-4' (default 0)")
    e.add_argument("--out", type=Path, required=True, help="output folder; re-running with it resumes")
    e.add_argument("--workers", type=positive, default=None, help="local worker processes (default: one per core)")
    e.add_argument("--executor", choices=("local", "ray"), default="local", help="where episodes run")
    e.add_argument("--address", default=None, help="Ray cluster address (with --executor ray)")
    e.add_argument(
        "--world",
        choices=("sim", "real"),
        default="sim",
        help="'sim': the planner's simulator; 'real': the closed loop against the simulated real world, "
        "sensed through a simulated depth camera",
    )
    e.add_argument(
        "--loop",
        default=None,
        help="with --world real: the closed loop's parts for the project's planner (plastr, plastr-no-...), "
        "'plain' or some of fusion+calibrate+stop+finish+buffer+camera (default all but buffer); the baselines "
        "and PLASTR's presets run in the loop they were made for, the paper's (--paper-loop)",
    )
    e.add_argument(
        "--paper-loop",
        default=None,
        help="with --world real: the loop of the planners made for the paper's loop (random, high-to-low, strips, "
        "plastr-greedy, plastr-strips, plastr-random), as --loop (default plain: the paper's loop)",
    )
    e.add_argument(
        "--model",
        default=None,
        help="a model JSON from 'plastr calibrate': the planner's simulator runs under it; "
        f"'{WORLD_MODEL}' (with --world real): the world's own model (WorldSpec.model), every process it plays out",
    )
    e.add_argument(
        "--surface",
        choices=PRESETS,
        default=None,
        help="with --world real: the world's surface, whose preset effects it has (default vertical)",
    )
    e.add_argument(
        "--world-spec",
        default=None,
        metavar="FILE.json",
        help="with --world real: the world as a JSON object of plastr.real.WorldSpec's fields "
        "(surface, its effects, trowel_b_factor, noise, quantum, dropout; left out: the surface's preset)",
    )
    e.add_argument(
        "--world-family",
        type=int,
        default=None,
        metavar="K",
        help="with --world real: the K-th world of the project's own family (plastr.real.families.family(K), "
        "well apart from the two presets; even K vertical, odd K horizontal)",
    )
    e.add_argument("--no-pictures", action="store_true", help="skip convergence.png and the progress pictures")
    e.add_argument("--quiet", action="store_true", help="no progress bar")
    return e


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    source: Any = args.scenarios
    spec = world_spec(args)
    model = load_model(args.model, spec, resolve_scenarios(source, args.count) if args.model == WORLD_MODEL else ())
    exp = run_experiment(
        args.out,
        source,
        count=args.count,
        planners=args.planners,
        actions=args.actions,
        seeds=args.seeds,
        workers=args.workers,
        executor=args.executor,
        address=args.address,
        progress=not args.quiet,
        pictures=not args.no_pictures,
        world=args.world,
        model=model,
        loop=args.loop,
        world_spec=spec,
        paper_loop=args.paper_loop,
    )
    print(exp.table())
    print(
        f"{len(exp.records)} episodes ({exp.ran} run now, {len(exp.records) - exp.ran} already done) "
        f"in {exp.seconds:.0f} s; results in {exp.out}/"
    )
    return 0
