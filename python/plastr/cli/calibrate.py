"""``plastr calibrate``: fit every field of the simulator's model to recordings, print
each with its standard error and the fields the recordings cannot identify (and why),
and Table I before and after (:mod:`plastr.real.calibration`); the model JSON keeps the
same report under ``fit``."""

from __future__ import annotations

import argparse
from typing import Any

from ..real import calibration, closed_loop, recordings
from .options import positive

__all__ = ["add_parser", "run"]


def add_parser(sub: Any) -> argparse.ArgumentParser:
    c: argparse.ArgumentParser = sub.add_parser(
        "calibrate", help="fit the simulator's model to recordings; print Table I before and after"
    )
    c.add_argument("pairs", nargs="+", help="recording folders (from 'plastr record', or a robot's)")
    c.add_argument("--out", required=True, help="model JSON to write")
    c.add_argument("--evaluations", type=positive, default=300, help="most models to score (default 300)")
    c.add_argument(
        "--camera-plane",
        nargs=3,
        type=float,
        metavar=("OFFSET", "SLOPE_X", "SLOPE_Y"),
        help="the camera's error (m, m/m: measured minus true over the map's frame), taken out first "
        "(default: estimated from each recording, as the closed loop does: closed_loop.camera_planes)",
    )
    c.add_argument(
        "--camera-as-is",
        action="store_true",
        help="fit the maps as the camera gave them, its error left in",
    )
    c.add_argument(
        "--cell-variance-kept",
        type=float,
        default=1.0,
        help="share of a per-cell variance the camera's maps keep (default 1: it resolves each cell)",
    )
    c.add_argument("--check", nargs="+", default=None, help="held-out recordings to report Table I on")
    return c


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Fits a model to recordings and writes it as JSON."""
    pairs, scenes = recordings.load_recordings(args.pairs)
    plane = args.camera_plane
    if plane is None and not args.camera_as_is:
        plane = closed_loop.camera_planes(pairs, scenes)
        slopes = sorted({round(1e3 * q.slope, 2) for q in plane})
        print(f"the camera's error, estimated from the recordings: slopes {', '.join(map(str, slopes))} mm/m")
    f = calibration.fit(
        pairs,
        scenes,
        evaluations=args.evaluations,
        camera_plane=plane,
        cell_variance_kept=args.cell_variance_kept,
    )
    print(f"fitted on {len(pairs)} pairs ({f.evaluations} models scored): {f.model}")
    print("each field, ± its standard error (method):")
    for name, e in f.estimates.items():
        print(f"  {name}: {e}")
    if f.unidentified:
        print(f"these recordings cannot identify: {', '.join(f.unidentified)}")
    print(f"Table I, nominal model:\n{f.before}\nTable I, fitted model:\n{f.after}")
    if args.check:
        held, held_scenes = recordings.load_recordings(args.check)
        held_plane = args.camera_plane
        if held_plane is None and not args.camera_as_is:
            held_plane = closed_loop.camera_planes(held, held_scenes)
        if held_plane is not None:
            held, fixed = calibration.corrected(held, held_plane, held_scenes)
            held_scenes = fixed or held_scenes
        print(f"Table I of the {len(held)} held-out pairs, nominal model:")
        print(calibration.accuracy(held, held_scenes))
        print("held-out, fitted model:")
        print(calibration.accuracy(held, held_scenes, f.model))
    recordings.save_model(f.model, args.out, report=f)
    print(f"wrote {args.out}")
    return 0
