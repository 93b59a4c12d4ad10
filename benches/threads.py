"""Throughput of independent simulators and planners in 1 vs 2 Python threads (the GIL is
released in every long call).

    .venv/bin/python benches/threads.py
"""

import threading
import time

import numpy as np

import plastr

SCENE = plastr.scenarios.builtin(0, "margin")
RNG = np.random.default_rng(0)
BATCH = np.column_stack(
    [
        RNG.uniform(0.15, 1.15, 4000),
        RNG.uniform(0.15, 0.75, 4000),
        RNG.uniform(0.15, 1.15, 4000),
        RNG.uniform(0.15, 0.75, 4000),
    ]
)


def sweeps() -> None:
    """5 × 4000 random sweeps, each batch on a fresh simulator."""
    for _ in range(5):
        plastr.Simulator(SCENE).sweeps(BATCH)


def plans() -> None:
    """A 10-action PLASTR 'greedy' episode on one rayon thread."""
    plastr.run_episode(SCENE, plastr.planner("plastr-greedy", threads=1), actions=10)


def best_seconds(work, threads: int, repeats: int = 3) -> float:
    """The fastest of ``repeats`` runs of ``work`` in ``threads`` threads at once."""
    best = float("inf")
    for _ in range(repeats):
        ts = [threading.Thread(target=work) for _ in range(threads)]
        t = time.perf_counter()
        for x in ts:
            x.start()
        for x in ts:
            x.join()
        best = min(best, time.perf_counter() - t)
    return best


for n in (1, 2):
    print(f"{n} thread(s): {n * 5 * 4000 / best_seconds(sweeps, n):.0f} sweeps/s")
for n in (1, 2):
    print(f"{n} planner thread(s): {n * 10 / best_seconds(plans, n):.1f} plans/s")
