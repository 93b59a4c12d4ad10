"""``plastr calibrate``: fit the simulator's model to recordings and print Table I
before and after (:mod:`plastr.real.calibration`)."""

from __future__ import annotations

import argparse
from typing import Any

from ..real import calibration, recordings
from .options import positive

__all__ = ["add_parser", "run"]


def add_parser(sub: Any) -> argparse.ArgumentParser:
    c: argparse.ArgumentParser = sub.add_parser(
        "calibrate", help="fit the simulator's model to recordings; print Table I before and after"
    )
    c.add_argument("pairs", nargs="+", help="recording folders (from 'plastr record', or a robot's)")
    c.add_argument("--out", required=True, help="model JSON to write")
    c.add_argument("--evaluations", type=positive, default=200, help="most models to score (default 200)")
    c.add_argument("--check", nargs="+", default=None, help="held-out recordings to report Table I on")
    return c


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Fits a model to recordings and writes it as JSON."""
    pairs, scenes = recordings.load_recordings(args.pairs)
    f = calibration.fit(pairs, scenes, evaluations=args.evaluations)
    print(f"fitted on {len(pairs)} pairs ({f.evaluations} models scored): {f.model}")
    print(f"Table I, nominal model:\n{f.before}\nTable I, fitted model:\n{f.after}")
    if args.check:
        held, held_scenes = recordings.load_recordings(args.check)
        print(f"Table I of the {len(held)} held-out pairs, nominal model:")
        print(calibration.accuracy(held, held_scenes))
        print("held-out, fitted model:")
        print(calibration.accuracy(held, held_scenes, f.model))
    recordings.save_model(f.model, args.out, report=f)
    print(f"wrote {args.out}")
    return 0
