"""``plastr trowel``: the robot's sense-plan-check-execute loop on a wall, resumable
(:mod:`plastr.robot.trowel`); ``--robot sim --camera world`` on a simulated wall."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any, Dict, List, Optional

from .. import scenarios
from ..errors import ExperimentError, PlastrError
from ..real.closed_loop import Loop
from ..real.world import PRESETS, WorldSpec
from ..robot import trowel
from ..robot.arms import robot_host
from ..robot.cell import Cell
from .options import load_model, positive, view_option, view_target, world_spec

__all__ = ["add_parser", "run"]


def add_parser(sub: Any) -> argparse.ArgumentParser:
    t: argparse.ArgumentParser = sub.add_parser(
        "trowel",
        help="trowel a wall with a robot and a depth camera: sense, plan, check, execute, record (resumable); "
        "--robot sim --camera world runs it on a simulated wall",
    )
    t.add_argument(
        "--cell", default=None, help="the cell JSON from 'plastr cell' (default with --robot sim: the simulated cell)"
    )
    t.add_argument("--robot", default=None, help="ur://HOST (a UR arm through ur_rtde) or sim (default sim)")
    t.add_argument(
        "--camera",
        default=None,
        help="realsense, realsense:FILE (.db3/.bag playback), k4a, k4a:FILE.mkv, folder:DIR (a run's frames/), "
        "or world (the simulated world's; default with --robot sim)",
    )
    t.add_argument("--dry-run", action="store_true", help="send nothing to the arm; print every call it would get")
    t.add_argument("--out", default=None, help="the run's folder (must not hold a run)")
    t.add_argument("--resume", default=None, metavar="OUT", help="go on with the run in OUT after a crash or fault")
    t.add_argument("--planner", default="plastr", help="the planner (default plastr)")
    t.add_argument("--actions", type=positive, default=20, help="sweeps at most (default 20)")
    t.add_argument("--seed", type=int, default=0, help="the planner's seed (and the simulated world's)")
    t.add_argument("--loop", default=None, help="the closed loop's parts (default fusion+calibrate+stop+finish+camera)")
    t.add_argument("--model", default=None, help="a model JSON from 'plastr calibrate' to start from")
    t.add_argument("--frames", type=positive, default=1, help="depth frames per measurement (default 1)")
    t.add_argument("--threads", type=positive, default=None, help="planner threads (default: all cores)")
    t.add_argument("--suite", choices=scenarios.SUITES, default="margin", help="simulated wall's suite (margin)")
    t.add_argument("--scenario", type=int, default=0, help="simulated wall, 0..99 (default 0)")
    t.add_argument("--surface", choices=PRESETS, default=None, help="simulated world's surface")
    t.add_argument("--world-spec", default=None, metavar="FILE.json", help="the simulated world as a WorldSpec's JSON")
    t.add_argument("--world-family", type=int, default=None, metavar="K", help="the K-th world of plastr.real.families")
    t.add_argument("--no-pictures", action="store_true", help="skip the report's pictures (progress.png stays)")
    t.add_argument(
        "--no-bag",
        action="store_true",
        help="write no ROS 2 bag at the run's end (nor at a resume's): 'plastr export OUT --bag' writes it later",
    )
    view_option(t, "the run, logged as it goes,")
    t.add_argument(
        "--top-ups",
        action="store_true",
        help="pause for the operator to add plaster where the work area lacks what no sweep can bring "
        "(the simulated world's operator with --robot sim)",
    )
    t.add_argument(
        "--recover",
        action="store_true",
        help="pause for the operator to scrape the blade into the bucket where the work area holds more than it "
        "needs (recovered, not lost; the simulated world's operator with --robot sim)",
    )
    return t


def _sim_world(sim: Dict[str, Any], log: Optional[List[Any]] = None) -> Any:
    """The simulated world of a trowel run's ``sim`` settings (suite, scenario, world
    spec, seed), brought to where ``log`` left it."""
    scene = scenarios.builtin(sim["scenario"], sim["suite"])
    world = WorldSpec.from_json(sim["world_spec"]).world(scene, seed=sim["seed"])
    return trowel.LoggedWorld.replayed(world, log or [])


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """The robot's sense-plan-execute loop (plastr.robot.trowel)."""
    if (args.out is None) == (args.resume is None):
        parser.error("give --out OUT for a new run or --resume OUT to go on with one")
    resume = args.resume is not None
    out = Path(args.resume if resume else args.out)
    started: Dict[str, Any] = trowel.read_run(out) if resume else {}
    if resume:  # a run goes on with the robot, camera and dry run it began with
        given = {"robot": args.robot, "camera": args.camera, "dry_run": args.dry_run or None}
        for k, v in given.items():
            if v is not None and v != started.get(k, False if k == "dry_run" else None):
                raise ExperimentError(f"{out} ran with {k} {started.get(k)!r}: a resume goes on with it, not {v!r}")
    robot = started.get("robot") or args.robot or "sim"
    dry_run = bool(started.get("dry_run", args.dry_run))
    robot_host(robot)  # a bad spec is the first thing said
    camera = started.get("camera") or args.camera or ("world" if robot == "sim" else None)
    if camera is None:
        raise ExperimentError("a real robot needs a camera: --camera realsense, k4a, folder:DIR (or world)")
    real_arm = robot != "sim" and not dry_run
    if real_arm and camera == "world":
        raise ExperimentError("a real arm cannot trowel the simulated world: give a real camera, or --dry-run")
    sim: Optional[Dict[str, Any]] = started.get("sim")
    world = None
    if robot == "sim" or camera == "world":
        if sim is None:
            args.world = "real"
            spec = world_spec(args)
            sim = {"suite": args.suite, "scenario": args.scenario, "world_spec": spec.to_json(), "seed": args.seed}
        state = json.loads((out / trowel.STATE_FILE).read_text()) if resume else {}
        world = _sim_world(sim, state.get("world_log"))
    if resume:
        cell = Cell.from_json(started["cell"], str(out / trowel.RUN_FILE))
    elif args.cell:
        cell = Cell.load(args.cell)
    elif world is not None and not real_arm:
        cell = Cell.simulated(world.scene, world.camera_pose)
    else:
        raise ExperimentError("a real robot needs its cell: --cell cell.json (from 'plastr cell')")
    arm, cam = trowel.open_devices(robot, camera, cell, world, dry_run=dry_run)
    live = None
    if args.view is not None:
        from ..robot.view import View

        live = View(view_target(args.view), cell, cam.model)
    try:
        if resume:
            ep = trowel.resume(out, arm, cam, world=world, view=live)
        else:
            model = load_model(args.model)
            loop = None if args.loop is None else Loop.of(args.loop)
            spec = {"robot": robot, "camera": camera, "dry_run": dry_run, **({"sim": sim} if sim else {})}
            ep = trowel.trowel(
                cell,
                arm,
                cam,
                out,
                planner=args.planner,
                actions=args.actions,
                seed=args.seed,
                loop=loop,
                model=model,
                frames=args.frames,
                threads=args.threads,
                world=world,
                pictures=not args.no_pictures,
                bag=not args.no_bag,
                spec=spec,
                top_ups=args.top_ups,
                recover=args.recover,
                view=live,
            )
    finally:  # neither close may hide the error that ended the run
        try:
            cam.close()
        except (PlastrError, OSError, RuntimeError):
            pass
        arm.close()
        if live is not None:
            live.close()
    m = (ep.measured_metrics or ep.metrics)[-1]
    raw = f" (raw {ep.raw_metrics[-1].completed_area:.1%})" if ep.raw_metrics and ep.camera_error is not None else ""
    camera = ""
    if ep.camera_error is not None:
        p = ep.camera_error
        camera = f"; the camera's error {p.slope * 1e3:.2f} mm/m at {math.degrees(p.direction):.0f}°"
    print(
        f"{ep.actions_used} sweeps, {ep.trowel_distance:.2f} m trowelled; measured {m.completed_area:.1%} done{raw}, "
        f"RMSE {m.rmse * 1e3:.2f} mm{camera}; the run is in {out}/ (table.md, progress.png)"
    )
    if ep.ended != "actions":
        print(f"ended: {ep.ended}")
    return 0
