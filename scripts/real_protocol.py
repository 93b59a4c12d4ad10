"""The paper's real-world protocol on the simulated real world: each row in the paper's
loop on the first COUNT paper-suite walls of each surface, each run ended where the
protocol's convergence rule ends it (40 actions at most) (plastr.experiments.protocol), the
camera's metrics beside the true ones and the paper's real rows, per surface and
pooled. Each surface's runs are a resumable experiment folder under OUT.

    .venv/bin/python scripts/real_protocol.py OUT [--count 10] [--planners random,strips]
        [--world-spec FILE.json] [--workers N]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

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
    a = p.parse_args()
    # the settings the file gives replace those of each surface's preset
    given = None if a.world_spec is None else json.loads(Path(a.world_spec).read_text())
    records = []
    for surface in SURFACES:
        spec = WorldSpec(surface) if given is None else WorldSpec.from_json({**given, "surface": surface})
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
            end="converged",
        )
        print(f"\n{surface} ({a.count} walls):\n{protocol.protocol_table(exp.records)}")
        records += exp.records
    print(f"\nboth surfaces ({2 * a.count} runs a row):\n{protocol.protocol_table(records)}")


if __name__ == "__main__":
    main()
