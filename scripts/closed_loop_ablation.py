"""The closed loop in the simulated real world, part by part.

Runs each planner on the first COUNT walls of a suite in the world of a surface,
20 actions, once per loop setting and planner's model (``nominal``: Algorithm 1;
``world``: the world's own ``Model``, ``WorldSpec.model``; ``world-mean``: its failed
fills and finish as their expectation, no per-cell draws of them; ``world-fills``,
``world-spread``: one of those two draws alone; ``world-no-burr``: its burrs (an offset
fixed per cell, which no pass changes) left out; ``calibrated``: the model
``calibration.fit`` fits to strips' recordings of the same world on the suite's walls
40–45, as ``plastr study`` makes it, never evaluated), and prints completed area, RMSE,
trowel distance, V_norm, the actions the stop rule left used, the planning time per
action (2 threads here) and the camera-measured completed area (the paper's measure on
its real wall). World seeds are 200 + wall, planner seeds the wall index.

    python scripts/closed_loop_ablation.py --planners strips,plastr \
        --loops plain,fusion,fusion+stop,fusion+calibrate+stop --models nominal,world
"""

from __future__ import annotations

import argparse
import tempfile
import time

import numpy as np

import plastr


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--planners", default="strips,plastr")
    p.add_argument("--loops", default="plain,fusion+calibrate+stop")
    p.add_argument("--count", type=int, default=6)
    p.add_argument("--suite", default="margin")
    p.add_argument("--surface", default="vertical")
    p.add_argument("--models", default="nominal", help="the planner's models: nominal, world, calibrated, ...")
    p.add_argument("--stop-gain", type=float, default=None, help="Loop.stop_gain (default: the Loop's)")
    p.add_argument("--draws", default=None, help="plastr's draws per candidate, comma-separated (default: its own)")
    a = p.parse_args()
    spec = plastr.WorldSpec(a.surface)
    calibrated = calibrate(spec, a.suite) if "calibrated" in a.models.split(",") else None
    for name in a.planners.split(","):
        for parts in a.loops.split(","):
            loop = plastr.Loop.of(parts)
            if a.stop_gain is not None:
                loop = loop.replace(stop_gain=a.stop_gain)
            for model, draws in [(m, d) for m in a.models.split(",") for d in (a.draws or "").split(",")]:
                rows, plan, t = [], 0.0, time.perf_counter()
                for i in range(a.count):
                    scene = plastr.scenarios.builtin(i, a.suite)
                    world = spec.world(scene, seed=200 + i)
                    extra = {"draws": int(draws)} if draws else {}
                    planner = plastr.planner(name, seed=i, **extra)  # the seed goes where it is taken
                    own = spec.model(scene)
                    # world-mean: failed fills as a deposition, no spread
                    mean = {"deposition": 1.0 - own.fill_failure, "fill_failure": 0.0, "finish_spread": 0.0}
                    # world-fills / world-spread: one of the two draws alone, the other as
                    # its expectation
                    fills = {"finish_spread": 0.0}
                    spread = {"deposition": 1.0 - own.fill_failure, "fill_failure": 0.0}
                    m_ = {
                        "nominal": None,
                        "world": own,
                        "world-mean": own.replace(**mean),
                        "world-fills": own.replace(**fills),
                        "world-spread": own.replace(**spread),
                        "world-no-burr": own.replace(burr=0.0),
                        "calibrated": calibrated,
                    }[model]
                    ep = plastr.run_closed_loop(scene, planner, actions=20, world=world, loop=loop, model=m_)
                    m, seen = world.metrics(), ep.measured_metrics[-1]
                    rows.append(
                        (m.completed_area, m.rmse, m.trowel_distance, m.v_norm, ep.actions_used, seen.completed_area)
                    )
                    plan += ep.plan_seconds
                r = np.array(rows)
                print(
                    f"{name:14s} {loop.parts:36s} {model:8s} {'draws ' + draws if draws else ''} "
                    f"completed {r[:, 0].mean():.3f} ± {r[:, 0].std():.3f}  "
                    f"RMSE {r[:, 1].mean() * 1e3:.2f} mm  distance {r[:, 2].mean():5.2f} m  "
                    f"V_norm {r[:, 3].mean():.3f}  "
                    f"actions {r[:, 4].mean():4.1f}  plan {plan / max(r[:, 4].sum(), 1):.2f} s/action  "
                    f"measured completed {r[:, 5].mean():.3f} ± {r[:, 5].std():.3f} ({time.perf_counter() - t:.0f} s)",
                    flush=True,
                )


def calibrate(spec: plastr.WorldSpec, suite: str) -> plastr.Model:
    """What ``plastr study`` plans with as its calibrated model: strips recorded on the
    suite's walls 40–45 in ``spec``'s world, 10 sweeps each, and ``calibration.fit``."""
    from plastr.experiments import study
    from plastr.experiments.driver import resolve_scenarios
    from plastr.real import calibration

    walls = resolve_scenarios([f"{suite}-{i:02d}" for i in study.CALIBRATION_WALLS])
    with tempfile.TemporaryDirectory() as tmp:
        pairs, scenes = study.record_walls(tmp, walls, spec, log=False)
    fit = calibration.fit(pairs, scenes)
    print(f"calibrated on {suite} walls {study.CALIBRATION_WALLS[0]}–{study.CALIBRATION_WALLS[-1]}:\n{fit}", flush=True)
    return fit.model


if __name__ == "__main__":
    main()
