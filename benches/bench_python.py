"""Timings of the robot and sensing calls docs/results.md quotes (best of 3, this machine).

.venv/bin/python benches/bench_python.py
"""

import time

import numpy as np

import plastr
from plastr import sensing
from plastr.robot import Robot, plan_motion, reachability, wall_pose
from plastr.world import KINECT_NFOV


def best(work, repeats: int = 3) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        work()
        times.append(time.perf_counter() - t)
    return min(times)


robot = Robot.ur10()
qs = np.random.default_rng(0).uniform(-3, 3, (2000, 6))
poses = [robot.fk(q) for q in qs]
count = sum(len(robot.ik(p, q)) for p, q in zip(poses, qs))
ik = best(lambda: [robot.ik(p, q) for p, q in zip(poses, qs)])
print(f"closed-form IK: {ik / len(qs) * 1e6:.1f} us per call, {count / len(qs):.1f} solutions on average")
scene = plastr.scenarios.builtin(0, "margin")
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
