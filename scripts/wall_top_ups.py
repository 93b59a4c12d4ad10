"""The whole wall with the operator's top-ups and the bucket, against the same walls
without: docs/results.md, "A whole wall: plaster added and recovered".

Ten hand-applied 3.0 m x 2.5 m walls (seeds 100-109, as scripts/wall_study.sh) and the
demo's wall (seed 0), strips and plastr station by station in simulation (Algorithm 1),
once as before and once with ``--top-ups --recover``; each a resumable building study
under OUT. Prints, per wall and planner, the reachable cells completed, the plaster the
operator added and the bucket recovered, and the worst station's plaster left more than
the completed tolerance above the target (cm³), then the issue's targets.

    .venv/bin/python scripts/wall_top_ups.py OUT [--workers 2]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from plastr import scenarios
from plastr.wall import building

SEEDS = (*range(100, 110), 0)
PLANNERS = ("strips", "plastr")


def _done(r: dict) -> float:
    """The reachable cells' true completed area of a study's line (one written before the
    metrics' names said which: ``completed_area``)."""
    region = r["regions"]["reachable"]
    return float(region.get("true_completed_area", region.get("completed_area")))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("out", type=Path)
    p.add_argument("--workers", type=int, default=2)
    a = p.parse_args()
    walls = a.out / "walls"
    walls.mkdir(parents=True, exist_ok=True)
    for s in SEEDS:
        path = walls / f"wall-{s:03d}.npz"
        if not path.exists():
            scenarios.hand_applied(s, work_width=3.0, work_height=2.5).save(path)
    studies = {}
    for label, on in (("plain", False), ("top-ups", True)):
        b = building.run_building(
            a.out / label, walls, PLANNERS, workers=a.workers, top_ups=on, recover=on, progress=True
        )
        studies[label] = {(r["wall"], r["planner"]): r for r in b.records}
        print(f"\n{label}:\n{b.table()}")
    print(
        "| wall | planner | completed, plain | completed, top-ups | added cm³ | recovered cm³ | emptied "
        "| worst station high cm³ (plain / top-ups) | distance m (plain / top-ups) |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for (wall, planner), r in studies["top-ups"].items():
        q = studies["plain"][(wall, planner)]
        high = [max(n["high"] for n in x["left"]) for x in (q, r)]
        print(
            f"| {wall} | {planner} | {_done(q):.4f} "
            f"| {_done(r):.4f} | {r['ledger']['added']:.0f} "
            f"| {r['ledger']['recovered']:.0f} | {r['emptied']} | {high[0]:.1f} / {high[1]:.1f} "
            f"| {q['distance_m']:.1f} / {r['distance_m']:.1f} |"
        )
    done = [_done(r) for (w, p), r in studies["top-ups"].items() if p == "plastr"]
    met = sum(d >= 0.995 for d in done)
    print(f"\nplastr with top-ups: {met} of {len(done)} walls at >= 0.995, least {min(done):.4f}")


if __name__ == "__main__":
    main()
