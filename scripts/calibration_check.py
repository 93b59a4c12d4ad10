"""Does calibration close the sim-to-real gap on walls it has not seen?

Records pairs (strips sweeps, as ``plastr record``) in a simulated real world whose
trowel and plaster differ from the planner's model far more than the default world's,
fits a model on some walls and reports Table I of other walls under the nominal and
the fitted model, with the share of the gap between the nominal model's swept RMSE and
the camera's noise floor (the noise row) that the fit closes.

    python scripts/calibration_check.py [--train 6] [--test 6] [--actions 10] [--surface vertical]
"""

from __future__ import annotations

import argparse
import time

import plastr
from plastr.experiments.driver import planner_seed
from plastr.real import calibration as cal
from plastr.real import closed_loop as loop

#: The far world: b 2.5 × the model's, a 0.09 m blade (the model's 0.12 m), twice the
#: default edge spill and more failed deposits.
FAR = {"b": 2.5, "length": 0.09, "edge_spill": 0.5, "fill_failure": 0.6}


def far_world(scene: plastr.Scene, surface: str, seed: int) -> plastr.World:
    t = scene.trowel
    trowel = plastr.Trowel(
        width=t.width,
        length=FAR["length"],
        bins=t.bins,
        b=t.b * FAR["b"],
        pitch_min=t.pitch_min,
        pitch_max=t.pitch_max,
        clearance=t.clearance,
    )
    return plastr.World(
        scene,
        surface=surface,
        trowel=trowel,
        edge_spill=FAR["edge_spill"],
        fill_failure=FAR["fill_failure"],
        seed=seed,
    )


def pairs_of(walls: range, actions: int, surface: str, suite: str):
    pairs, scenes = [], []
    for i in walls:
        name = f"{suite}-{i:02d}"
        seed = planner_seed(name, 0)
        world = far_world(plastr.scenarios.builtin(i, suite), surface, seed)
        got = loop.record(world, plastr.Strips(), actions=actions)
        pairs += got
        scenes += [loop.belief_scene(world, got)] * len(got)
    return pairs, scenes


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--train", type=int, default=6)
    p.add_argument("--test", type=int, default=6)
    p.add_argument("--actions", type=int, default=10)
    p.add_argument("--surface", default="vertical")
    p.add_argument("--suite", default="margin")
    a = p.parse_args()
    t0 = time.perf_counter()
    train = pairs_of(range(a.train), a.actions, a.surface, a.suite)
    test = pairs_of(range(a.train, a.train + a.test), a.actions, a.surface, a.suite)
    f = cal.fit(*train)
    print(f"world: {FAR}, {a.surface} presets otherwise")
    print(f"fitted on {len(train[0])} pairs of {a.train} walls in {f.evaluations} models: {f.model}")
    print(f"training walls, nominal:\n{f.before}\ntraining walls, fitted:\n{f.after}")
    before, after = cal.accuracy(*test), cal.accuracy(*test, model=f.model)
    print(f"held-out walls ({len(test[0])} pairs), nominal:\n{before}\nheld-out walls, fitted:\n{after}")
    floor = before.noise.rmse
    closed = (before.swept.rmse - after.swept.rmse) / (before.swept.rmse - floor)
    print(
        f"held-out swept RMSE {before.swept.rmse * 1e3:.2f} -> {after.swept.rmse * 1e3:.2f} mm, noise floor "
        f"{floor * 1e3:.2f} mm: the fit closes {closed:.0%} of the gap ({time.perf_counter() - t0:.0f} s)"
    )


if __name__ == "__main__":
    main()
