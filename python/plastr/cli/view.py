"""``plastr view RUN``: a trowel run folder, an experiment, a bag or a wall report's bags
replayed in Rerun's 3-D view, or saved as a ``.rrd`` (:mod:`plastr.robot.view`)."""

from __future__ import annotations

import argparse
from typing import Any

from ..robot import view

__all__ = ["add_parser", "run"]


def add_parser(sub: Any) -> argparse.ArgumentParser:
    v: argparse.ArgumentParser = sub.add_parser(
        "view", help="a run in Rerun's 3-D view (the wall, the sweeps, the arm, the metrics); needs plastr[view]"
    )
    v.add_argument(
        "run",
        help="a plastr trowel run folder, an experiment folder (plastr experiment, plastr demo), a bag plastr "
        "wrote, or a folder of bags (a wall report's bag-<planner>/; these two need plastr[ros] too)",
    )
    v.add_argument("--out", default=None, metavar="FILE.rrd", help="save the recording instead (open: rerun FILE.rrd)")
    return v


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Replays the run."""
    path = view.view_run(args.run, args.out)
    print(f"wrote {path} (open it with: rerun {path})" if path else "sent to the Rerun viewer")
    return 0
