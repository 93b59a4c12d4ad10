"""The real-world half of Table III from `plastr experiment --world real` folders.

Rows are planner × the loop it ran in (each record says which: in a folder of this
release the baselines and PLASTR's presets ran in the paper's loop, ``plastr`` in
``--loop``; in an older one every planner in the folder's loop), beside the paper's
real rows (Table III, bottom: its robot, vertical and horizontal surfaces, 5 runs each;
camera measurements, so compare them with the measured columns). Optionally writes the
convergence picture (Fig. 7) of all rows together.

    python scripts/real_table_iii.py realP_plain realP_fusion realP_loop \
        --figure docs/figures/real-convergence-paper.png
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np

from plastr.experiments import protocol, report
from plastr.experiments.records import load_records

#: Table III, real world: completed area, V_norm, RMSE [mm], trowel distance [m] (means)
PAPER_REAL = {name: tuple(mean for mean, _ in row) for name, row in protocol.PAPER_REAL.items()}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("folders", nargs="+", type=Path)
    p.add_argument("--figure", type=Path, help="write the convergence picture of all rows here")
    a = p.parse_args()
    rows = []
    for folder in a.folders:
        for r in load_records(folder):
            rows.append(dataclasses.replace(r, planner=f"{r.planner} [{r.loop}]"))
    print(
        "| Method [loop] | true completed area | measured completed area | true V_norm | true RMSE [mm] "
        "| measured RMSE [mm] | Trowel distance [m] | actions used | plan time [s/action] | walls "
        "| paper (real, measured): completed, V_norm, RMSE, distance |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for label, rs in report._by_planner(rows, []).items():
        final = [r.final for r in rs]  # padded with the last state where the loop stopped
        a4 = np.array([[m.completed_area, m.v_norm, m.rmse * 1e3, r.trowel_distance] for m, r in zip(final, rs)])
        # the measured map's, where the records have it (older ones do not: —)
        got = [r.measured_final for r in rs if r.measured_final is not None]
        m2 = np.array([[g.completed_area, g.rmse * 1e3] for g in got]) if got else None
        seen = ["—", "—"] if m2 is None else [report.mean_sd(m2[:, j]) for j in range(2)]
        true = [report.mean_sd(a4[:, j]) for j in range(4)]
        cells = " | ".join([true[0], seen[0], true[1], true[2], seen[1], true[3]])
        used = np.mean([r.actions_used for r in rs])
        plan = np.sum([r.plan_seconds for r in rs]) / max(1, np.sum([r.actions_used for r in rs]))
        paper = PAPER_REAL.get(label.split(" [")[0])
        ref = ", ".join(f"{v:.3f}" for v in paper) if paper else "—"
        print(f"| {label} | {cells} | {used:.1f} | {plan:.2f} | {len(rs)} | {ref} |")
    if a.figure:
        a.figure.write_bytes(report.convergence_figure(rows))
        print(f"wrote {a.figure}")


if __name__ == "__main__":
    main()
