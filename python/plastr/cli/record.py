"""``plastr record``: trowel simulated real walls and keep each sweep's measured pair
(:mod:`plastr.real.recordings`), one recording folder per wall."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ..errors import ExperimentError
from ..experiments import study
from ..experiments.driver import resolve_scenarios
from ..planners import PLANNERS, is_planner
from ..real import calibration
from .options import positive, world_spec

__all__ = ["add_parser", "run"]


def add_parser(sub: Any) -> argparse.ArgumentParser:
    r: argparse.ArgumentParser = sub.add_parser(
        "record", help="trowel simulated real walls and keep each sweep's measured pair"
    )
    r.add_argument("--out", type=Path, required=True, help="folder of recordings, one per wall; re-running resumes")
    r.add_argument("--scenarios", default="margin", help="a suite (margin, paper) or a folder of .npz (default margin)")
    r.add_argument("--count", type=positive, default=6, help="the first COUNT walls (default 6)")
    r.add_argument("--planner", default="strips", help="the planner whose sweeps are recorded (default strips)")
    r.add_argument(
        "--actions",
        type=positive,
        default=study.RECORD_ACTIONS,
        help=f"sweeps per wall (default {study.RECORD_ACTIONS})",
    )
    r.add_argument("--surface", default=None, help="the world's surface: vertical (default) or horizontal")
    r.add_argument("--world-spec", default=None, metavar="FILE.json", help="the world as a WorldSpec's JSON")
    r.add_argument("--world-family", type=int, default=None, metavar="K", help="the K-th world of plastr.real.families")
    r.add_argument("--frames", type=positive, default=1, help="depth frames per measurement (default 1)")
    r.add_argument("--seed", type=int, default=0, help="seed of the worlds and planners (default 0)")
    return r


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Pairs from the simulated real world, one recording folder per wall."""
    if not is_planner(args.planner):
        raise ExperimentError(f"unknown planner {args.planner!r}; known: {', '.join(PLANNERS)}")
    walls = resolve_scenarios(args.scenarios, args.count)
    args.world = "real"
    spec = world_spec(args)
    pairs, scenes = study.record_walls(args.out, walls, spec, args.planner, args.actions, args.frames, args.seed)
    print(f"Table I of {len(pairs)} pairs from {len(walls)} walls ({spec.surface} world, nominal model):")
    print(calibration.accuracy(pairs, scenes))
    print(f"recordings in {args.out}/")
    return 0
