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
    folder = Path(args.run)
    if not (folder / "run.json").exists() and any(folder.glob("wall-*.json")):
        # a wall report in simulation: its bags are written as it runs, from the states it
        # holds then; the report keeps no map of each visit to write them from afterwards
        bags = sorted(p.name for p in folder.glob("bag-*") if bag.is_bag(p))
        if not bags:
            raise ExperimentError(
                f"{folder} is a wall report without bags: a wall in simulation writes bag-<planner>/ as it runs "
                "where plastr[ros] is installed; a robot's wall has a run folder per station to export"
            )
        print(f"{folder} holds its bags already: {', '.join(bags)} (play one with: ros2 bag play {folder / bags[0]})")
        return 0
    if (folder / "run.json").exists() or not (folder / "episodes.jsonl").exists():
        path = bag.write_bag(args.run, overwrite=args.overwrite)
        print(f"wrote {path}/ (play it with: ros2 bag play {path})")
        return 0
    paths = bag.write_experiment_bags(args.run, overwrite=args.overwrite)
    print(f"wrote {len(paths)} bags in {Path(args.run) / 'bags'}/ (play one with: ros2 bag play {paths[0]})")
    return 0
