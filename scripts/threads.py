"""Throughput of independent simulators and planners in 1 vs 2 Python threads (the GIL is
released in every long call).  .venv/bin/python scripts/threads.py"""
import threading, time, numpy as np, plastr
scene = plastr.scenarios.builtin(0)
rng = np.random.default_rng(0)
batch = np.column_stack([rng.uniform(0.15, 1.15, 4000), rng.uniform(0.15, 0.75, 4000),
                         rng.uniform(0.15, 1.15, 4000), rng.uniform(0.15, 0.75, 4000)])
def work():
    sim = plastr.Simulator(scene)
    for _ in range(5):
        sim = plastr.Simulator(scene); sim.sweeps(batch)
for n in (1, 2):
    best = 1e9
    for _ in range(3):
        ts = [threading.Thread(target=work) for _ in range(n)]
        t = time.perf_counter()
        for x in ts: x.start()
        for x in ts: x.join()
        best = min(best, time.perf_counter() - t)
    print(f"{n} thread(s): {n * 5 * 4000 / best:.0f} sweeps/s")
# planners: two PLASTR planners, one thread each
def plan():
    p = plastr.planner("plastr-greedy", threads=1)
    plastr.run_episode(scene, p, actions=10)
for n in (1, 2):
    best = 1e9
    for _ in range(3):
        ts = [threading.Thread(target=plan) for _ in range(n)]
        t = time.perf_counter()
        for x in ts: x.start()
        for x in ts: x.join()
        best = min(best, time.perf_counter() - t)
    print(f"{n} planner thread(s): {n * 10 / best:.1f} plans/s")
