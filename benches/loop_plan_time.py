"""Plan time per action of `plastr` in its default closed loop, on 2 threads, the
online refit included (issue 25's target: at most 1 s per action).

    .venv/bin/python benches/loop_plan_time.py [--model world]

Runs paper and margin walls 0-2 in the default vertical world for 20 actions and times
planning (the episode's plan_seconds) and every `calibration.fit` the loop calls.
``--model world``: the planner models the world with its own model
(``WorldSpec.model``, every process and its draws in the rollouts) instead of the
nominal one.
"""

from __future__ import annotations

import argparse
import time
from typing import Any, List

import plastr
from plastr.experiments.driver import planner_seed
from plastr.experiments.records import load_scene
from plastr.real import calibration
from plastr.real import closed_loop as closed

fits: List[float] = []
_fit = calibration.fit


def _timed_fit(*args: Any, **kwargs: Any) -> Any:
    t = time.perf_counter()
    try:
        return _fit(*args, **kwargs)
    finally:
        fits.append(time.perf_counter() - t)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--model", choices=("nominal", "world"), default="nominal")
    a = p.parse_args()
    calibration.fit = _timed_fit  # the loop calls it through the module
    plan = fit = 0.0
    actions = 0
    for suite in ("paper", "margin"):
        for i in range(3):
            name = f"{suite}-{i:02d}"
            seed = planner_seed(name, 0)
            scene = load_scene(f"{suite}:{i}")
            fits.clear()
            world = plastr.World(scene, seed=seed)
            model = None if a.model == "nominal" else world.spec.model(scene)
            ep = closed.run_closed_loop(
                scene, plastr.planner("plastr", seed=seed, threads=2), actions=20, world=world, model=model
            )
            plan, fit, actions = plan + ep.plan_seconds, fit + sum(fits), actions + ep.actions_used
            print(
                f"{name}: {ep.actions_used} actions, plan {ep.plan_seconds / ep.actions_used:.3f} s/action, "
                f"refit {sum(fits) / ep.actions_used:.3f} s/action (longest {max(fits, default=0.0):.3f} s)",
                flush=True,
            )
    print(f"all: plan {plan / actions:.3f} + refit {fit / actions:.3f} = {(plan + fit) / actions:.3f} s per action")


if __name__ == "__main__":
    main()
