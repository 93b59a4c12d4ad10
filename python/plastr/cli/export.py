"""``plastr export RUN --bag``: a run folder of ``plastr trowel``, or each episode of an
experiment's folder, as a ROS 2 bag, after the fact (:mod:`plastr.robot.bag`)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ..errors import ExperimentError
from ..robot import bag

__all__ = ["add_parser", "run"]


def add_parser(sub: Any) -> argparse.ArgumentParser:
    e: argparse.ArgumentParser = sub.add_parser(
        "export", help="a trowel run folder in the tools robotics people use: --bag (a ROS 2 bag, MCAP)"
    )
    e.add_argument(
        "run",
        help="a plastr trowel run folder (or a station's run of plastr wall run --robot), or an experiment's folder",
    )
    e.add_argument(
        "--bag",
        action="store_true",
        help="write RUN/bag/ (an experiment: RUN/bags/<episode>/; rosbag2, MCAP storage; needs plastr[ros])",
    )
    e.add_argument("--overwrite", action="store_true", help="replace a bag written before")
    return e


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Writes the run's bag."""
    if not args.bag:
        raise ExperimentError("say what to export: --bag")
    if (Path(args.run) / "run.json").exists() or not (Path(args.run) / "episodes.jsonl").exists():
        path = bag.write_bag(args.run, overwrite=args.overwrite)
        print(f"wrote {path}/ (play it with: ros2 bag play {path})")
        return 0
    paths = bag.write_experiment_bags(args.run, overwrite=args.overwrite)
    print(f"wrote {len(paths)} bags in {Path(args.run) / 'bags'}/ (play one with: ros2 bag play {paths[0]})")
    return 0
