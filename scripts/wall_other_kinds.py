"""Whole walls of kinds the study's 3.0 m x 2.5 m walls are not: a 5.0 m x 2.7 m wall, a
wall of dollops alone, a wall of sprayed bands alone (hand-applied plaster with some of
the family's elements switched off), each trowelled station by station with strips and
plastr in simulation (plastr.wall.trowel_wall), side by side.

    .venv/bin/python scripts/wall_other_kinds.py
"""

from __future__ import annotations

from plastr import scenarios
from plastr.wall import by_station as wall

CASES = [
    ("5.0 m x 2.7 m, the family's ranges", dict(work_width=5.0, work_height=2.7), 200),
    (
        "3.0 m x 2.5 m, dollops only (no bands, no strokes)",
        dict(work_width=3.0, work_height=2.5, bands=(0, 0), strokes=(0, 0)),
        201,
    ),
    ("2.4 m x 2.6 m, sprayed bands only (no dollops)", dict(work_width=2.4, work_height=2.6, dollops=(0, 0)), 202),
]


def main() -> None:
    for label, options, seed in CASES:
        scene = scenarios.hand_applied(seed, **options)
        plan = wall.station_plan(scene.work_area)
        runs = [wall.trowel_wall(scene, plan, p, seed=seed, threads=2) for p in ("strips", "plastr")]
        print(f"{label} (seed {seed}): {plan.count} stations (fewest {plan.fewest})")
        print(wall.table(runs), flush=True)


if __name__ == "__main__":
    main()
