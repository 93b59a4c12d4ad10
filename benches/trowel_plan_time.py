"""Plan and check time per action of `plastr trowel` on 2 threads (issue 26's target: at
most 1 s per action, so the arm waits on the camera, not on plastr).

    .venv/bin/python benches/trowel_plan_time.py [--actions 12] [--walls 3] [--view]

``--view`` logs each run to Rerun's 3-D view (a .rrd) as it goes: issue 36's "plan time
per action within 5 % of the run without it".

Runs the loop with the simulated robot and camera (`--robot sim --camera world`, the
default simulated cell) on margin walls 0-2 and reads each action's times from the run's
state: `plan` (the planner, the sweep's motion, the safety envelope: what runs between
two strokes before the arm may move) and `update` (fusion and the online refit, which
run after the measurement), and the whole action (stroke, sensing, files, picture).
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
from pathlib import Path

import plastr
from plastr.real.world import World
from plastr.robot.cell import Cell
from plastr.robot.trowel import STATE_FILE, LoggedWorld, open_devices, trowel


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--actions", type=int, default=12)
    ap.add_argument("--walls", type=int, default=3)
    ap.add_argument("--view", action="store_true", help="log each run to Rerun's view (a .rrd) as it goes")
    args = ap.parse_args()
    plan, update, whole = [], [], []
    for i in range(args.walls):
        scene = plastr.scenarios.builtin(i, "margin")
        world = LoggedWorld(World(scene, seed=i))
        cell = Cell.simulated(scene, world.camera_pose)
        arm, cam = open_devices("sim", "world", cell, world=world)
        with tempfile.TemporaryDirectory() as d:
            out = Path(d) / "run"
            live = None
            if args.view:
                from plastr.robot.view import View

                live = View(Path(d) / "view.rrd", cell, cam.model)
            trowel(
                cell, arm, cam, out, actions=args.actions, seed=i, threads=2, world=world, say=lambda s: None, view=live
            )
            if live is not None:
                live.close()
            state = json.loads((out / STATE_FILE).read_text())
        acts = [a for a in state["actions"] if a["status"] == "done"]
        plan += [a["plan"] for a in acts]
        update += [a["update"] for a in acts]
        whole += [a["seconds"] for a in acts]
        print(
            f"margin-{i:02d}: {len(acts)} actions, plan+check median {statistics.median(a['plan'] for a in acts):.3f} s"
            f" (longest {max(a['plan'] for a in acts):.3f}), update median "
            f"{statistics.median(a['update'] for a in acts):.3f} s",
            flush=True,
        )
    print(
        f"all {len(plan)} actions: plan+check median {statistics.median(plan):.3f} s, longest {max(plan):.3f} s; "
        f"update (fusion + refit) median {statistics.median(update):.3f} s, longest {max(update):.3f} s; "
        f"plan+check+update longest {max(p + u for p, u in zip(plan, update)):.3f} s; "
        f"whole action in simulation median {statistics.median(whole):.2f} s"
    )


if __name__ == "__main__":
    main()
