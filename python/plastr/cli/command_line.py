"""The ``plastr`` command line: ``plastr demo``, ``plastr experiment``, ``plastr study``,
``plastr ingest``, ``plastr record``, ``plastr calibrate``, ``plastr wall`` (a whole wall,
station by station), and for a robot ``plastr cell``, ``plastr trowel`` and ``plastr
export`` (a run as a ROS 2 bag) and ``plastr view`` (a run in Rerun). Each
command is one module of this package (its parser and its run); this one assembles
them and says what went wrong."""

from __future__ import annotations

import argparse
import sys
from typing import Any, Dict, List, Optional, Protocol

from .._core import __version__
from ..errors import PlastrError
from . import calibrate, cell, demo, experiment, export, ingest, record, study, trowel, view, wall
from .options import Parser

__all__ = ["main", "COMMANDS"]


class Command(Protocol):
    """What each command's module holds: its parser and its run."""

    def add_parser(self, sub: Any) -> argparse.ArgumentParser: ...

    def run(self, args: argparse.Namespace, parser: argparse.ArgumentParser) -> int: ...


#: Every command's module, in the order ``plastr --help`` lists them.
COMMANDS: Dict[str, Command] = {
    "demo": demo,
    "experiment": experiment,
    "ingest": ingest,
    "record": record,
    "study": study,
    "calibrate": calibrate,
    "trowel": trowel,
    "cell": cell,
    "wall": wall,
    "export": export,
    "view": view,
}


def main(argv: Optional[List[str]] = None) -> int:
    parser = Parser(prog="plastr", description="Planning for robotic plaster trowelling.")
    parser.add_argument("-V", "--version", action="version", version=f"plastr {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    parsers = {name: module.add_parser(sub) for name, module in COMMANDS.items()}
    args = parser.parse_args(argv)
    try:
        return COMMANDS[args.command].run(args, parsers[args.command])
    except PlastrError as err:
        print(f"plastr {args.command}: error: {err}", file=sys.stderr)
        return 2
    except (OSError, ValueError) as err:  # unreadable or corrupt input files
        print(f"plastr {args.command}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        resumable = args.command in ("experiment", "study")
        saved = "; finished episodes are saved, run the same command to resume" if resumable else ""
        if args.command == "trowel":
            saved = (
                f"; the arm is stopped and the state saved: go on with plastr trowel --resume {args.resume or args.out}"
            )
        print(f"\nplastr {args.command}: interrupted{saved}", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
