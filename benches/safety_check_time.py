"""Time of the safety check (plastr.robot.safety.check) per sweep's motion, beside the motion
planning it follows (plastr.robot.plan_motion), for the sweeps `plastr` plans (issue
26's target: plan and check per action at most 1 s on 2 threads).

    .venv/bin/python benches/safety_check_time.py

Plans 20 actions with `plastr` (2 threads) on paper and margin walls 0-2, then replays them: each
sweep becomes its motion on the UR10 in front of the default wall (wall_pose()), is
checked against the default envelope with the wall moved out by the map's highest
plaster, and is executed in the simulator.
"""

from __future__ import annotations

import statistics
import time

import numpy as np

import plastr
from plastr import robot as R
from plastr.experiments.driver import planner_seed
from plastr.robot import safety


def main() -> None:
    robot, surface, envelope = plastr.Robot.ur10(), R.wall_pose(), safety.Envelope()
    t = time.perf_counter()
    model = safety.CollisionModel.ur10(robot.tool)
    print(f"CollisionModel.ur10(): {(time.perf_counter() - t) * 1e3:.1f} ms (once)")
    rows = []
    for suite, i in [(s, i) for s in ("paper", "margin") for i in range(3)]:
        scene = plastr.scenarios.builtin(i, suite)
        planner = plastr.planner("plastr", seed=planner_seed(f"{suite}-{i:02d}", 0), threads=2)
        ep = plastr.run_episode(scene, planner, actions=20)
        sim = plastr.Simulator(scene)
        for sweep in ep.sweeps:
            t0 = time.perf_counter()
            m = R.plan_motion(robot, surface, sweep, sim.pitch_for(sweep.start, sweep.goal), sim.target_height)
            t1 = time.perf_counter()
            problems = safety.check(m, robot, envelope, surface, float(np.max(sim.elevation_map().data)), 20.0, model)
            t2 = time.perf_counter()
            rows.append((sweep.length, len(m.q), t1 - t0, t2 - t1, len(problems)))
            sim.sweep(sweep.start, sweep.goal)
    ms = lambda xs: f"median {statistics.median(xs) * 1e3:.1f} ms, longest {max(xs) * 1e3:.1f} ms"  # noqa: E731
    # the planners end an episode with short touch-ups: the long sweeps are what matters
    for label, keep in (("all", rows), ("0.5 m or longer", [r for r in rows if r[0] >= 0.5])):
        lengths, samples, motion, check, refused = zip(*keep)
        print(
            f"{label}: {len(keep)} sweeps, median {statistics.median(lengths):.2f} m, "
            f"{statistics.median(samples):.0f} samples; plan_motion {ms(motion)}; "
            f"safety.check {ms(check)} ({sum(1 for r in refused if r)} refused)"
        )
    print(f"check per sample: {sum(r[3] for r in rows) / sum(r[1] for r in rows) * 1e6:.1f} µs")


if __name__ == "__main__":
    main()
