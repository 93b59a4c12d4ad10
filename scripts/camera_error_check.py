"""The closed loop's estimate of the camera's error against the world's own (issue 45).

On the default world of each surface (its camera tilted: ``WorldSpec(surface).camera_tilt``),
``plastr`` in its default loop trowels COUNT walls of the paper suite for 20 actions
(world seeds 200 + wall, planner seeds the wall, as scripts/closed_loop_ablation.py).
Per wall it prints the world's plane (``World.camera_error``) and the loop's estimate
after ACTION actions and at the end: slope magnitude (mm/m) and its error, direction
and its error; and a fresh measurement of the final wall, raw and corrected by the
final estimate (its frames ingested again with ``CameraPlane.corrected_pose``; and the
raw map corrected as the loop corrects its maps, ``CameraPlane.correct`` with the
camera's height: the plane and the sideways shift of the same turn, resampled), as RMS
off the true wall over the work area. Per surface: the worst
slope and direction errors after ACTION actions, the mean and worst RMS.

    python scripts/camera_error_check.py --count 13 --surfaces vertical,horizontal
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

import plastr
from plastr.sensing import depth_to_elevation, median_depth


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--count", type=int, default=13)
    p.add_argument("--first", type=int, default=0, help="the first paper wall")
    p.add_argument("--surfaces", default="vertical,horizontal")
    p.add_argument("--actions", type=int, default=20)
    p.add_argument("--at", type=int, default=10, help="the action after which the estimate is judged")
    p.add_argument("--loop", default=None, help="the loop's parts (default: Loop()'s)")
    a = p.parse_args()
    loop = plastr.Loop() if a.loop is None else plastr.Loop.of(a.loop)
    for surface in a.surfaces.split(","):
        spec = plastr.WorldSpec(surface)
        rows = []
        for i in range(a.first, a.first + a.count):
            t = time.perf_counter()
            scene = plastr.scenarios.builtin(i, "paper")
            world = spec.world(scene, seed=200 + i)
            truth = world.camera_error
            ep = plastr.run_closed_loop(scene, plastr.planner("plastr", seed=i), a.actions, world=world, loop=loop)
            at = ep.camera_errors[min(a.at, len(ep.camera_errors) - 1)] if ep.camera_errors else None
            final = ep.camera_error
            frames = world.sense()
            em = scene.elevation_map
            fresh, _ = depth_to_elevation(
                median_depth(frames), world.camera, world.camera_pose, em.resolution, em.origin, em.shape
            )
            cells = plastr.Simulator(scene).work_cells
            true = world.elevation
            raw_rms = _rms(fresh.data - true, cells)
            height = float(world.camera_pose[2, 3])
            resampled = _rms((final.correct(fresh, height) if final else fresh).data - true, cells)
            pose = final.corrected_pose(world.camera_pose) if final else world.camera_pose
            again, _ = depth_to_elevation(median_depth(frames), world.camera, pose, em.resolution, em.origin, em.shape)
            fixed_rms = _rms(again.data - true, cells)
            slope_err, turn = _against(at, truth)
            rows.append((slope_err, turn, raw_rms, fixed_rms, resampled))
            print(
                f"{surface:10s} paper:{i:02d} world {_slope(truth)}"
                f" | after {a.at}: {_slope(at)} ({slope_err:+.1%}, {turn:+.1f}°) | final {_slope(final)}"
                f" | fresh map off the wall: raw {raw_rms * 1e3:.2f} mm, corrected {fixed_rms * 1e3:.2f} mm"
                f" (the map resampled {resampled * 1e3:.2f} mm)"
                f" | completed true {ep.final.completed_area:.3f}"
                f" measured {ep.measured_metrics[-1].completed_area:.3f} raw {ep.raw_metrics[-1].completed_area:.3f}"
                f", {ep.actions_used} actions, {time.perf_counter() - t:.0f} s",
                flush=True,
            )
        r = np.array(rows)
        print(
            f"{surface}: {len(rows)} walls; after {a.at} actions slope error worst {np.abs(r[:, 0]).max():.1%} "
            f"(mean {r[:, 0].mean():+.1%}), direction worst {np.abs(r[:, 1]).max():.1f}°; fresh map off the wall "
            f"raw {r[:, 2].mean() * 1e3:.2f} mm (worst {r[:, 2].max() * 1e3:.2f}), corrected "
            f"{r[:, 3].mean() * 1e3:.2f} mm (worst {r[:, 3].max() * 1e3:.2f}); the corrected map resampled "
            f"{r[:, 4].mean() * 1e3:.2f} mm (worst {r[:, 4].max() * 1e3:.2f})",
            flush=True,
        )


def _rms(d: np.ndarray, cells: np.ndarray) -> float:
    return float(np.sqrt(np.mean(d[cells] ** 2)))


def _slope(p: object) -> str:
    if p is None:
        return "none"
    return f"{p.slope * 1e3:5.2f} ± {math.hypot(*p.std_errors[1:]) * 1e3:.2f} mm/m at {math.degrees(p.direction):7.1f}°"


def _against(p: object, truth: plastr.sensing.CameraPlane) -> "tuple[float, float]":
    """The estimate's slope error (a fraction of the world's) and direction error (°)."""
    if p is None:
        return (-1.0, 180.0)
    turn = math.degrees(math.remainder(p.direction - truth.direction, math.tau))
    return (p.slope / truth.slope - 1.0, turn)


if __name__ == "__main__":
    main()
