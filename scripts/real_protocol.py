"""The paper's real-world protocol on the simulated real world: each row in the paper's
loop on the first COUNT paper-suite walls of each surface, each run ended where the
protocol's convergence rule ends it (40 actions at most) (plastr.experiments.protocol), the
camera's metrics beside the true ones and the paper's real rows, per surface and
pooled. Each surface's runs are a resumable experiment folder under OUT.

    .venv/bin/python scripts/real_protocol.py OUT [--count 10] [--planners random,strips]
        [--world-spec FILE.json] [--workers N] [--end actions] [--model closest]

``--end actions`` runs every episode to the 40 actions instead of stopping it where the
rule ends it (the rows printed are still cut there) and prints the ceiling beside them:
what each row's camera measures at the 40th action and at its best along the way, the
issue's "the most any planner reaches there in 40 actions". ``--model world``: every
row's planner models each surface's world with its own ``Model``
(``WorldSpec.model``), the world's own model.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

import plastr
from plastr.experiments import protocol
from plastr.real.world import SURFACES, WorldSpec


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("out", type=Path)
    p.add_argument("--count", type=int, default=10, help="paper-suite walls per surface (default 10)")
    p.add_argument("--planners", default=",".join(protocol.PAPER_REAL), help="the rows (default: the paper's five)")
    p.add_argument(
        "--world-spec", default=None, help="a WorldSpec JSON: what it gives replaces each surface preset's settings"
    )
    p.add_argument("--workers", type=int, default=None)
    p.add_argument("--end", choices=("converged", "actions"), default="converged")
    p.add_argument("--model", choices=("nominal", "world"), default="nominal")
    a = p.parse_args()
    # the settings the file gives replace those of each surface's preset
    given = None if a.world_spec is None else json.loads(Path(a.world_spec).read_text())
    records = []
    for surface in SURFACES:
        spec = WorldSpec(surface) if given is None else WorldSpec.from_json({**given, "surface": surface})
        # the paper suite's walls share one scene's trowel, so one world model a surface
        model = None if a.model == "nominal" else spec.model(plastr.scenarios.builtin(0, "paper"))
        exp = plastr.run_experiment(
            a.out / surface,
            "paper",
            count=a.count,
            planners=a.planners,
            actions=protocol.MAX_ACTIONS,
            workers=a.workers,
            world="real",
            world_spec=spec,
            pictures=False,
            end=a.end,
            model=model,
        )
        print(f"\n{surface} ({a.count} walls):\n{protocol.protocol_table(exp.records)}")
        records += exp.records
    print(f"\nboth surfaces ({2 * a.count} runs a row):\n{protocol.protocol_table(records)}")
    if a.end == "actions":
        print(f"\nthe ceiling, both surfaces:\n{ceiling_table(records)}")


def ceiling_table(records: list) -> str:
    """Markdown: per row, the measured (camera's) and the true completed area at the last
    action and at each run's best along the way, mean ± SE over the runs."""
    rows: dict = {}
    for r in records:
        rows.setdefault(r.planner, []).append(r)
    lines = [
        "| row | runs | measured at the end | measured, best along the way | true at the end | true, best |",
        "|---|---|---|---|---|---|",
    ]
    for name, rs in rows.items():
        seen = [[m.completed_area for m in r.measured_metrics] for r in rs]
        true = [[m.completed_area for m in r.metrics] for r in rs]
        cells = [[s[-1] for s in seen], [max(s) for s in seen], [t[-1] for t in true], [max(t) for t in true]]
        lines.append(f"| {name} | {len(rs)} | " + " | ".join(_mean_se(c) for c in cells) + " |")
    return "\n".join(lines)


def _mean_se(xs: list) -> str:
    return f"{np.mean(xs):.3f} ± {np.std(xs, ddof=1) / np.sqrt(len(xs)):.3f}" if len(xs) > 1 else f"{xs[0]:.3f}"


if __name__ == "__main__":
    main()
