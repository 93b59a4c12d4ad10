"""Table I of the strokes the simulated robot executes (issue 26): the simulated world's
one-step prediction error, measured on the pairs `plastr trowel --robot sim --camera
world` records, beside the pairs `plastr record` keeps of the same sweeps executed
straight in the world.

    .venv/bin/python scripts/trowel_table_i.py [--walls 4] [--actions 8]

Each margin wall i runs strips (its sweeps do not depend on the measurements, so both
runs execute the same sweeps) in the default vertical world with seed i, in the paper's
loop; Table I is pooled over the walls, nominal model.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import plastr
from plastr.real import calibration
from plastr.real.closed_loop import Loop, belief_scene, record
from plastr.real.world import World
from plastr.robot.cell import Cell
from plastr.robot.trowel import LoggedWorld, open_devices, trowel


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--walls", type=int, default=4)
    ap.add_argument("--actions", type=int, default=8)
    args = ap.parse_args()
    robot_pairs, robot_scenes, direct_pairs, direct_scenes = [], [], [], []
    for i in range(args.walls):
        scene = plastr.scenarios.builtin(i, "margin")
        w = World(scene, seed=i)
        got = record(w, plastr.planner("strips"), args.actions)
        direct_pairs += got
        direct_scenes += [belief_scene(w, got)] * len(got)
        world = LoggedWorld(World(scene, seed=i))
        cell = Cell.simulated(scene, world.camera_pose)
        arm, cam = open_devices("sim", "world", cell, world=world)
        with tempfile.TemporaryDirectory() as d:
            out = Path(d) / "run"
            trowel(
                cell, arm, cam, out, "strips", args.actions, seed=i, loop=Loop.plain(), world=world, say=lambda s: None
            )
            pairs, scenes = calibration.load_recordings([out / "pairs"])
        robot_pairs += pairs
        robot_scenes += scenes
    print(f"{len(robot_pairs)} pairs of the simulated robot's strokes on {args.walls} margin walls:")
    print(calibration.accuracy(robot_pairs, robot_scenes))
    print(f"{len(direct_pairs)} pairs of the same sweeps executed in the world directly (plastr record):")
    print(calibration.accuracy(direct_pairs, direct_scenes))


if __name__ == "__main__":
    main()
