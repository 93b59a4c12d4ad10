"""Timings of the Python calls docs/results.md quotes (best of 3, this machine): the
simulator called sweep by sweep against its batch call, the robot and sensing calls.

.venv/bin/python benches/bench_python.py
"""

import time

import numpy as np

import plastr
from plastr import sensing
from plastr.real.world import KINECT_NFOV
from plastr.robot import Robot, plan_motion, reachability, wall_pose


def best(work, repeats: int = 3) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        work()
        times.append(time.perf_counter() - t)
    return min(times)


# 0.4 m sweeps in random directions from random points of the work area, 20 an
# episode from the initial wall: one Simulator.sweep call each, or one sweeps call
scene = plastr.scenarios.builtin(0, "margin")
rng = np.random.default_rng(0)
x0, y0, x1, y1 = scene.work_area
starts = np.c_[rng.uniform(x0, x1, 2000), rng.uniform(y0, y1, 2000)]
turn = rng.uniform(0, 2 * np.pi, 2000)
rows = np.c_[starts, starts + 0.4 * np.c_[np.cos(turn), np.sin(turn)]]


def episodes(batch: bool) -> None:
    for e in range(0, len(rows), 20):
        sim = plastr.Simulator(scene)
        if batch:
            sim.sweeps(rows[e : e + 20])
        else:
            for x, y, u, v in rows[e : e + 20]:
                sim.sweep((x, y), (u, v))


one, many = best(lambda: episodes(False)), best(lambda: episodes(True))
print(
    f"Simulator.sweep per 0.4 m sweep: {one / len(rows) * 1e6:.0f} us, "
    f"sweeps (batch): {many / len(rows) * 1e6:.0f} us per sweep, ratio {one / many:.2f}"
)

robot = Robot.ur10()
qs = np.random.default_rng(0).uniform(-3, 3, (2000, 6))
poses = [robot.fk(q) for q in qs]
count = sum(len(robot.ik(p, q)) for p, q in zip(poses, qs))
ik = best(lambda: [robot.ik(p, q) for p, q in zip(poses, qs)])
print(f"closed-form IK: {ik / len(qs) * 1e6:.1f} us per call, {count / len(qs):.1f} solutions on average")
print(
    f"reachability map of the work area (0.05 m, 8 directions): "
    f"{best(lambda: reachability(robot, wall_pose(), scene.work_area, spacing=0.05)):.2f} s"
)
sweep = plastr.Sweep((0.3, 0.2), (0.9, 0.6))
motion = plan_motion(robot, wall_pose(), sweep, 0.2, 0.003)
print(
    f"plan_motion of a 0.72 m sweep ({len(motion.times)} samples): "
    f"{best(lambda: plan_motion(robot, wall_pose(), sweep, 0.2, 0.003)) * 1e3:.1f} ms"
)
em = scene.elevation_map
pose = sensing.looking_at((0.65, 0.45), 0.9)
depth = plastr._core.render_depth(KINECT_NFOV, pose, em)
print(f"render one 640 x 576 Kinect frame: {best(lambda: plastr._core.render_depth(KINECT_NFOV, pose, em)):.3f} s")
print(
    f"depth_to_elevation of that frame: "
    f"{best(lambda: sensing.depth_to_elevation(depth, KINECT_NFOV, pose, em.resolution, em.origin, em.shape)):.3f} s"
)
# a measurement of the simulated real world (render + read back; the camera's rays are
# computed once per camera, not per frame)
for suite in ("paper", "margin"):
    world = plastr.WorldSpec("horizontal").world(plastr.scenarios.builtin(0, suite), seed=0)
    world.measure()
    print(f"World.measure() on {suite} wall 0: {best(world.measure, repeats=5):.3f} s")
