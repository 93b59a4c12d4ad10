"""The closed loop's parts and models across worlds, wall by wall, resumable.

Runs one planner in one loop (``default``: ``plastr.Loop()``; else parts as
``Loop.of`` takes them) under one model (``nominal``: Algorithm 1; ``world``: the
world's own, ``WorldSpec.model``) on the walls named (``hand:1000-1007``: the paper
suite's kind, made from seeds nobody tuned on; ``paper:0-12``, ``margin:0-5``: the
built-in suites), in one world (``default``: the ``--surface`` preset; a preset's name,
e.g. ``vertical-table-i``; ``family:K``: the project's own world K), world seed 200 +
wall, planner seed the wall, one thread per episode and ``--procs`` episodes at once.
Each episode is a line of OUT (JSON: the true and the corrected-measured completed
area, the raw camera's, RMSE and trowel distance after every action, the actions
used, why the episode ended, the plan time); walls already in OUT are skipped, so a
stopped run goes on where it stopped. Prints a summary (mean ± SE over walls) at the
end, and ``--summary`` prints it for files already written.

    python scripts/loop_parts.py out.jsonl --walls hand:1000-1007 --surface vertical
    python scripts/loop_parts.py strips.jsonl --planner strips --loop plain
    python scripts/loop_parts.py --summary out.jsonl strips.jsonl
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from multiprocessing import Pool
from pathlib import Path
from typing import Any, Dict, List, Tuple

import numpy as np

import plastr
from plastr.real.families import family


def walls(spec: str) -> List[Tuple[str, int]]:
    kind, span = spec.split(":")
    lo, hi = (int(v) for v in span.split("-"))
    return [(kind, i) for i in range(lo, hi + 1)]


def scene_of(kind: str, i: int) -> plastr.Scene:
    if kind == "hand":
        return plastr.scenarios.hand_applied(i)
    return plastr.scenarios.builtin(i, kind)


def world_spec(name: str, surface: str) -> plastr.WorldSpec:
    if name == "default":
        return plastr.WorldSpec(surface)
    if name.startswith("family:"):
        return family(int(name.split(":")[1]))
    return plastr.WorldSpec(name)


def episode(job: Tuple[str, int, Dict[str, Any]]) -> Dict[str, Any]:
    kind, i, a = job
    scene = scene_of(kind, i)
    spec = world_spec(a["world"], a["surface"])
    world = spec.world(scene, seed=200 + i)
    planner = plastr.planner(a["planner"], seed=i, threads=1)
    model = spec.model(scene) if a["model"] == "world" else None
    loop = plastr.Loop() if a["loop"] == "default" else plastr.Loop.of(a["loop"])
    if a["stop_gain"] is not None:
        loop = loop.replace(stop_gain=a["stop_gain"])
    t = time.perf_counter()
    ep = plastr.run_closed_loop(scene, planner, actions=a["actions"], world=world, loop=loop, model=model)
    measured = ep.measured_metrics or ep.metrics
    return dict(
        kind=kind,
        wall=i,
        used=ep.actions_used,
        ended=ep.ended,
        plan=ep.plan_seconds,
        secs=time.perf_counter() - t,
        true=[m.completed_area for m in ep.metrics],
        dist=[m.trowel_distance for m in ep.metrics],
        rmse=[m.rmse for m in ep.metrics],
        meas=[m.completed_area for m in measured],
        raw=[m.completed_area for m in (ep.raw_metrics or measured)],
    )


def summary(path: Path) -> str:
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    if not rows:
        return f"{path.name}: no episodes"

    def ms(values: List[float]) -> str:
        v = np.asarray(values, float)
        se = v.std(ddof=1) / np.sqrt(len(v)) if len(v) > 1 else 0.0
        return f"{v.mean():.3f} ± {se:.3f}"

    used = sum(r["used"] for r in rows)
    stopped = sum(1 for r in rows if r.get("ended", "actions").startswith("stop rule"))
    return (
        f"{path.name}: {len(rows)} walls, true {ms([r['true'][-1] for r in rows])}, "
        f"measured {ms([r['meas'][-1] for r in rows])}, raw {ms([r['raw'][-1] for r in rows])}, "
        f"distance {ms([r['dist'][-1] for r in rows])} m, actions {used / len(rows):.1f}, "
        f"stopped by the rule {stopped}, plan {sum(r['plan'] for r in rows) / max(used, 1):.2f} s/action"
    )


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("out", nargs="+", type=Path)
    p.add_argument("--walls", default="hand:1000-1007")
    p.add_argument("--surface", default="vertical")
    p.add_argument("--world", default="default")
    p.add_argument("--planner", default="plastr")
    p.add_argument("--loop", default="default")
    p.add_argument("--model", choices=("nominal", "world"), default="nominal")
    p.add_argument("--actions", type=int, default=20)
    p.add_argument("--stop-gain", type=float, default=None)
    p.add_argument("--procs", type=int, default=2)
    p.add_argument("--summary", action="store_true", help="only summarise the files named")
    a = p.parse_args()
    if a.summary:
        for path in a.out:
            print(summary(path))
        return
    (out,) = a.out
    done = set()
    if out.exists():
        done = {(r["kind"], r["wall"]) for r in map(json.loads, out.read_text().splitlines()) if r}
    jobs = [(k, i, vars(a)) for k, i in walls(a.walls) if (k, i) not in done]
    with Pool(a.procs) as pool, out.open("a") as f:
        for r in pool.imap(episode, jobs):
            f.write(json.dumps(r) + "\n")
            f.flush()
            print(
                f"{r['kind']} {r['wall']}: {r['used']} actions, completed {r['true'][-1]:.3f}, "
                f"{r['dist'][-1]:.2f} m, {r['ended'][:40]}",
                file=sys.stderr,
            )
    print(summary(out))


if __name__ == "__main__":
    main()
