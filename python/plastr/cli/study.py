"""``plastr study``: the real-world table of one suite, world and count
(:mod:`plastr.experiments.study`)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from .. import scenarios
from ..experiments import study
from ..real.world import PRESETS
from .options import positive, world_spec

__all__ = ["add_parser", "run"]


def add_parser(sub: Any) -> argparse.ArgumentParser:
    st: argparse.ArgumentParser = sub.add_parser(
        "study",
        help="the real-world table of one suite, world and count: the baselines and PLASTR's presets in the "
        "paper's loop, plastr in its own with the nominal, the calibrated and the world's own model (resumable)",
    )
    st.add_argument("--out", type=Path, required=True, help="the study's folder; re-running with it resumes")
    st.add_argument(
        "--suite",
        choices=scenarios.SUITES,
        default=scenarios.DEFAULT_SUITE,
        help=f"built-in suite (default {scenarios.DEFAULT_SUITE})",
    )
    st.add_argument(
        "--count",
        type=positive,
        default=study.COUNT,
        help=f"the first COUNT walls (default {study.COUNT}, at most {study.CALIBRATION_WALLS[0]}: "
        "the calibration records on the walls after them)",
    )
    st.add_argument("--actions", type=positive, default=20, help="sweeps per episode (default 20)")
    st.add_argument("--seeds", default="0", help="planner and world seeds, as plastr experiment's (default 0)")
    st.add_argument("--surface", choices=PRESETS, default=None, help="the world's surface preset")
    st.add_argument("--world-spec", default=None, metavar="FILE.json", help="the world as a WorldSpec's JSON")
    st.add_argument(
        "--world-family", type=int, default=None, metavar="K", help="the K-th world of plastr.real.families"
    )
    st.add_argument("--loop", default=None, help="plastr's loop parts (default fusion+calibrate+stop+finish+camera)")
    st.add_argument(
        "--ceiling", action="store_true", help="also run strips, the presets and plastr at --ceiling-actions"
    )
    st.add_argument(
        "--ceiling-actions",
        type=positive,
        default=study.CEILING_ACTIONS,
        help=f"actions of the ceiling run (default {study.CEILING_ACTIONS})",
    )
    st.add_argument(
        "--record-actions",
        type=positive,
        default=study.RECORD_ACTIONS,
        help=f"sweeps recorded per calibration wall (default {study.RECORD_ACTIONS})",
    )
    st.add_argument(
        "--evaluations", type=positive, default=None, help="most models the calibration scores (default: as calibrate)"
    )
    st.add_argument("--workers", type=positive, default=None, help="local worker processes (default: one per core)")
    st.add_argument("--no-pictures", action="store_true", help="skip the figures")
    st.add_argument("--quiet", action="store_true", help="no progress")
    return st


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """The real-world table of one suite, world and count (plastr.experiments.study)."""
    args.world = "real"
    spec = world_spec(args)
    got = study.run_study(
        args.out,
        suite=args.suite,
        count=args.count,
        spec=spec,
        actions=args.actions,
        ceiling=args.ceiling,
        ceiling_actions=args.ceiling_actions,
        loop=args.loop,
        seeds=args.seeds,
        workers=args.workers,
        record_actions=args.record_actions,
        evaluations=args.evaluations,
        progress=not args.quiet,
        pictures=not args.no_pictures,
    )
    print(got.table())
    print(f"study in {got.out}/ (table: study.md)")
    return 0
