"""Does calibration recover every process of the default world, and predict as well as
the world's own model?

Records ``plastr record``-style pairs (strips, 10 sweeps per wall, the paper's loop) in
the default world (``plastr.WorldSpec(surface)``) on paper-suite walls 40–45, fits every
field of the model to them (:func:`plastr.real.calibration.fit`), and prints each fitted
field against the world's own (``WorldSpec.model(scene)``) with the target (within 25 %,
or 0.05 absolute for fractions below 0.2) unless the report names it unidentified; then
the one-step swept RMSE on walls 46–48, which the fit did not see, under the fitted
model and the world's own (target: within 10 %).

The camera's tilt is taken out first with each wall's own camera plane, computed here
from the world (a noiseless flat wall rendered with and without the tilt, the plane
fitted to the difference), and the camera's share of a per-cell variance it keeps
(``cell_variance_kept``) is measured the same way, on a wall of random per-cell steps.

    python scripts/calibration_targets.py [--surface vertical horizontal] [--evaluations 300]
"""

from __future__ import annotations

import argparse
import time
from typing import List, Tuple

import numpy as np

import plastr
from plastr.experiments.driver import planner_seed
from plastr.real import calibration as cal
from plastr.real import closed_loop as loop

FIT_WALLS = range(40, 46)
TEST_WALLS = range(46, 49)
SUITE = "paper"


def quiet(spec: plastr.WorldSpec, **changes: float) -> plastr.WorldSpec:
    """``spec``'s camera without noise, quantisation or dropped pixels."""
    return spec.replace(noise=1e-9, quantum=1e-7, dropout=0.0, **changes)


def camera_plane(spec: plastr.WorldSpec, scene: plastr.Scene, seed: int) -> Tuple[float, float, float]:
    """The world's camera error on ``scene`` (its tilt's direction is the seed's): a
    flat wall measured with the tilt minus without it, the plane fitted to it."""
    em = scene.elevation_map
    flat = plastr.Scene(plastr.ElevationMap(np.full(em.shape, 0.01), em.resolution, em.origin), scene.work_area)
    tilted = quiet(spec).world(flat, seed=seed).measure().data
    level = quiet(spec, camera_tilt=0.0).world(flat, seed=seed).measure().data
    rows, cols = em.shape
    x = em.origin[0] + (np.arange(cols) + 0.5) * em.resolution
    y = em.origin[1] + (np.arange(rows) + 0.5) * em.resolution
    xx, yy = np.meshgrid(x, y)
    ok = np.isfinite(tilted) & np.isfinite(level)
    a = np.stack([np.ones(ok.sum()), xx[ok], yy[ok]], axis=1)
    coef = np.linalg.lstsq(a, (tilted - level)[ok], rcond=None)[0]
    return (float(coef[0]), float(coef[1]), float(coef[2]))


def variance_kept(spec: plastr.WorldSpec, scene: plastr.Scene) -> float:
    """The share of a per-cell variance the world's camera keeps: a wall of random
    0 / 3 mm cells, measured without noise, over its truth's variance."""
    em = scene.elevation_map
    z = 0.01 + np.random.default_rng(0).choice([0.0, 0.003], size=em.shape)
    wall = plastr.Scene(plastr.ElevationMap(z, em.resolution, em.origin), scene.work_area)
    m = quiet(spec, camera_tilt=0.0).world(wall, seed=1).measure().data
    inner = (slice(20, -20), slice(20, -20))
    return float(np.nanvar(m[inner]) / np.var(z[inner]))


def record(spec: plastr.WorldSpec, walls: range) -> Tuple[List[cal.Pair], List[plastr.Scene], List[Tuple[float, ...]]]:
    pairs: List[cal.Pair] = []
    scenes: List[plastr.Scene] = []
    planes: List[Tuple[float, ...]] = []
    for i in walls:
        name = f"{SUITE}-{i:02d}"
        seed = planner_seed(name, 0)
        source = plastr.scenarios.builtin(i, SUITE)
        world = spec.world(source, seed=seed)
        got = loop.record(world, plastr.Strips(), actions=10)
        pairs += got
        scenes += [loop.belief_scene(world, got)] * len(got)
        planes += [camera_plane(spec, source, seed)] * len(got)
    return pairs, scenes, planes


def within(name: str, got: float, want: float) -> bool:
    fraction = name not in ("b", "capacity", "finish_spread", "burr")
    if fraction and want < 0.2:
        return abs(got - want) <= 0.05
    return abs(got - want) <= 0.25 * abs(want)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--surface", nargs="+", default=["vertical", "horizontal"])
    p.add_argument("--evaluations", type=int, default=300)
    a = p.parse_args()
    for surface in a.surface:
        t0 = time.perf_counter()
        spec = plastr.WorldSpec(surface)
        pairs, scenes, planes = record(spec, FIT_WALLS)
        test, test_scenes, test_planes = record(spec, TEST_WALLS)
        kept = variance_kept(spec, plastr.scenarios.builtin(FIT_WALLS[0], SUITE))
        t1 = time.perf_counter()
        f = cal.fit(pairs, scenes, evaluations=a.evaluations, camera_plane=planes, cell_variance_kept=kept)
        t2 = time.perf_counter()
        truth = spec.model(scenes[0])
        print(
            f"\n== {surface} world: {len(pairs)} pairs of paper walls {FIT_WALLS.start}-{FIT_WALLS.stop - 1}, "
            f"camera plane taken out per wall, cell_variance_kept {kept:.3f}; {f.evaluations} models in {t2 - t1:.0f} s"
        )
        print(f"{'field':<14}{'world':>10}{'fitted':>11}{'± s.e.':>10}  target")
        met = 0
        for name, e in f.estimates.items():
            want = getattr(truth, name)
            ok = within(name, e.value, want)
            verdict = "met" if ok else ("named: " + e.why if not e.identified else "MISSED")
            met += ok or not e.identified
            print(f"{name:<14}{want:>10.4g}{e.value:>11.4g}{e.std_error:>10.2g}  {verdict}")
        fixed, fixed_scenes = cal.corrected(test, test_planes, test_scenes)
        own = cal.accuracy(fixed, fixed_scenes, truth).swept.rmse
        fitted = cal.accuracy(fixed, fixed_scenes, f.model).swept.rmse
        nominal = cal.accuracy(fixed, fixed_scenes).swept.rmse
        print(f"{met}/{len(f.estimates)} fields met or named")
        print(
            f"held-out walls {TEST_WALLS.start}-{TEST_WALLS.stop - 1} ({len(test)} pairs), swept RMSE: nominal "
            f"{nominal * 1e3:.3f} mm, fitted {fitted * 1e3:.3f} mm, world's own model {own * 1e3:.3f} mm: "
            f"fitted/own {fitted / own:.3f} (target <= 1.10); {time.perf_counter() - t0:.0f} s in all"
        )


if __name__ == "__main__":
    main()
