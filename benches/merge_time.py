"""Time to merge 12 stations' scans of a 3.0 m x 2.5 m wall at 3 mm (1000 x 833 cells)
into one map (plastr.sensing.merge_scans), and what the merge is worth there: the merged
map's RMSE against the true wall beside a naive per-cell mean.

    .venv/bin/python benches/merge_time.py [--threads N]

The wall is scenarios.hand_applied(0, work_width=3.0, work_height=2.5), seen by the
simulated world's Kinect (NFOV unbinned, 640 x 576) from 4 x 3 stations 0.9 m out, each
scan registered with an error of about 1 mm along the normal and 0.05 degrees of tilt
(as tests/test_merge.py does). Rendering the scans is not timed as merging.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import time

import numpy as np

WIDTH, HEIGHT, DISTANCE = 3.0, 2.5, 0.9


def registration_error(rng: np.random.Generator, aim: tuple, offset: float = 0.001, tilt: float = 0.05) -> np.ndarray:
    """``offset`` m (sd) along the normal and ``tilt`` degrees about a random in-plane
    axis through the station's aim."""
    a, phi = math.radians(tilt), rng.uniform(0, 2 * math.pi)
    axis = np.array([math.cos(phi), math.sin(phi), 0.0])
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    r = np.eye(3) + math.sin(a) * k + (1 - math.cos(a)) * k @ k
    e = np.eye(4)
    e[:3, :3] = r
    c = np.array([aim[0], aim[1], 0.0])
    e[:3, 3] = c - r @ c + [0.0, 0.0, rng.normal(0.0, offset)]
    return e


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--threads", type=int, default=None, help="RAYON_NUM_THREADS (default: all cores)")
    p.add_argument("--repeat", type=int, default=3)
    args = p.parse_args()
    if args.threads:
        os.environ["RAYON_NUM_THREADS"] = str(args.threads)
    import plastr  # after RAYON_NUM_THREADS: the pool is made on first use
    from plastr import sensing as S
    from plastr.real.world import World

    t = time.perf_counter()
    scene = plastr.scenarios.hand_applied(0, work_width=WIDTH, work_height=HEIGHT)
    em = scene.elevation_map
    world = World(scene, seed=1)
    grid = (em.resolution, em.origin, em.shape)
    aims = [((i + 0.5) * WIDTH / 4, (j + 0.5) * HEIGHT / 3) for i in range(4) for j in range(3)]
    rng = np.random.default_rng(5)
    frames = [(S.looking_at(aim, DISTANCE), aim) for aim in aims]
    frames = [(pose, world.sense(1, camera_pose=pose)[0], registration_error(rng, aim)) for pose, aim in frames]
    print(
        f"wall {WIDTH} x {HEIGHT} m at {em.resolution * 1e3:.0f} mm: {em.shape[1]} x {em.shape[0]} cells; "
        f"12 scans of {world.camera.width} x {world.camera.height} rendered in {time.perf_counter() - t:.1f} s"
    )
    scans = [S.Scan(e @ pose, depth=d, camera=world.camera) for pose, d, e in frames]

    def timed(f):
        runs = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            out = f()
            runs.append(time.perf_counter() - t0)
        return out, runs

    merged, whole = timed(lambda: S.merge_scans(scans, *grid))
    given = [(S.as_metres(s.depth), s.camera, s.pose) for s in scans]
    noise = (S.KINECT_DEPTH_NOISE, S.KINECT_DEPTH_QUANTUM)
    _, core = timed(lambda: plastr._core.merge_scans(given, *grid, *noise))

    def ms(xs: list) -> str:
        return f"median {statistics.median(xs) * 1e3:.0f} ms (of {len(xs)}: {', '.join(f'{x * 1e3:.0f}' for x in xs)})"

    threads = os.environ.get("RAYON_NUM_THREADS", f"all {os.cpu_count()}")
    pixels = sum(int(np.isfinite(d).sum()) for d, _, _ in given)
    print(f"threads: {threads}; {pixels / 1e6:.2f} M valid pixels in all")
    print(f"merge_scans, 12 depth scans: {ms(whole)}")
    print(f"  of which the core (rays once, points, ingest, align, fuse, fill): {ms(core)}")

    truth = world.elevation
    covered = merged.covered
    stack = []
    for s in scans:
        emap, seen = S.depth_to_elevation(s.depth, s.camera, s.pose, *grid)
        stack.append(np.where(seen, emap.data, np.nan))
    stack = np.stack(stack)
    n = np.isfinite(stack).sum(axis=0)
    naive = np.where(n > 0, np.nansum(stack, axis=0) / np.maximum(n, 1), np.nan)
    clean = S.merge_scans([S.Scan(pose, depth=d, camera=world.camera) for pose, d, _ in frames], *grid)
    covered &= clean.covered  # the rims differ by a cell where the poses differ
    rmse = lambda a: float(np.sqrt(np.mean((a[covered] - truth[covered]) ** 2)) * 1e3)  # noqa: E731
    print(
        f"RMSE against the true wall over the {covered.mean():.1%} covered: merged {rmse(merged.heights):.3f} mm, "
        f"naive mean {rmse(naive):.3f} mm; the same scans perfectly registered, merged {rmse(clean.heights):.3f} mm"
    )
    print(f"scans per cell: {dict(enumerate(np.bincount(merged.count.ravel()).tolist()))}")


if __name__ == "__main__":
    main()
