"""Planner variants side by side: 20-action episodes on a suite or a folder of walls,
mean metrics per variant. Where ``plastr experiment`` takes planner names, this takes
a name with constructor arguments, to measure settings no name holds:

    .venv/bin/python scripts/compare_planners.py plastr 'plastr:horizon=2' \\
        'plastr:samples=128,children=64' --scenarios margin --count 13

A variant is ``NAME`` or ``NAME:key=value,...`` (values are ints, floats, or for
``off`` mechanisms joined by ``+``). Episodes use the same planner seeds as
``plastr experiment`` (its ``planner_seed`` of the scenario's name and seed 0), so a
variant without arguments gives the experiment's episodes. Episodes run on
``--workers`` processes with one planner thread each; plan time is per episode.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import multiprocessing as mp
import sys
from typing import Any, Dict, List, Tuple

import numpy as np

import plastr
from plastr.experiments.driver import planner_seed, resolve_scenarios
from plastr.experiments.records import load_scene


def variant(spec: str) -> Tuple[str, Dict[str, Any]]:
    name, _, args = spec.partition(":")
    kwargs: Dict[str, Any] = {}
    for item in filter(None, args.split(",")):
        key, value = item.split("=")
        if key == "off":
            kwargs[key] = value.split("+")
        else:
            kwargs[key] = float(value) if any(c in value for c in ".e") else int(value)
    return name, kwargs


def episode(spec: str, scenario: str, source: str) -> Tuple[str, List[float]]:
    name, kwargs = variant(spec)
    # seed and threads go to the planners that take them (the core's registry)
    kwargs = {"seed": planner_seed(scenario, 0), "threads": 1, **kwargs}
    ep = plastr.run_episode(load_scene(source), plastr.planner(name, **kwargs), actions=20)
    f = ep.final
    return spec, [f.completed_area, f.v_norm, f.rmse * 1e3, f.trowel_distance, ep.plan_seconds]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("variants", nargs="+")
    p.add_argument("--scenarios", default="margin", help="a suite or a folder of scenario .npz files")
    p.add_argument("--count", type=int, default=None)
    p.add_argument("--workers", type=int, default=2)
    a = p.parse_args()
    for spec in a.variants:
        name, _ = variant(spec)
        if not plastr.is_planner(name):
            sys.exit(f"unknown planner {name!r}")
    walls = resolve_scenarios(a.scenarios, a.count)
    jobs = [(spec, name, source) for spec in a.variants for name, source in walls]
    rows: Dict[str, List[List[float]]] = {spec: [] for spec in a.variants}
    with cf.ProcessPoolExecutor(a.workers, mp_context=mp.get_context("spawn")) as pool:
        for spec, row in pool.map(episode, *zip(*jobs)):
            rows[spec].append(row)
    print("| Variant | Completed area | V_norm | RMSE [mm] | Trowel distance [m] | Plan time [s/episode] |")
    print("|---|---|---|---|---|---|")
    for spec, r in rows.items():
        m, s = np.mean(r, axis=0), np.std(r, axis=0)
        cells = [f"{m[i]:.{d}f} ± {s[i]:.{d}f}" for i, d in ((0, 3), (1, 3), (2, 3), (3, 3))]
        print(f"| {spec} | {' | '.join(cells)} | {m[4]:.2f} |")


if __name__ == "__main__":
    main()
