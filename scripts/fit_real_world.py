"""Fits the simulated real world to the paper's real Table III, then tests it.

The fit: CMA-ES (the ``cma`` package, ``pip install plastr[fit]``) searches the world's
whole-episode effects (burrs, failing fills at the edges, the load that falls where the
trowel lifts off and the share of it lost: one value for both surfaces; the camera's tilt
per surface) and, per surface, a scale on the Table-I preset's transient effects (failed
adhesion, residue, smear), so that the
baselines' rows (random and strips: no parameters of their own) in the paper's real
protocol (:mod:`plastr.experiments.protocol`: the first FIT_WALLS paper-suite walls of
each surface, each run ended by the convergence rule, the camera's metrics, pooled over
both surfaces) land on the paper's real rows, while each surface's one-stroke gap
(Table I, strips on margin walls, nominal model) stays near the paper's. Each term of
the objective is 1 at its target's edge: (row − paper) / (0.5 SD) for the fitted rows'
completed area, V_norm and RMSE, (Table I − paper) / (15 % of the paper's) for each
surface's swept RMSE and area within ±2 mm; the objective is their sum of squares.

The test: the fitted worlds, unchanged, on the first TEST_WALLS walls of each surface,
all five of the paper's rows (the three PLASTR rows never seen by the fit), and Table I
on 6 margin walls per surface, as ``plastr record`` reports it.

Everything is kept under OUT (each evaluation's experiment folders, ``fit.jsonl``), so
a rerun with the same arguments resumes where it stopped and gives the same result.
Writes OUT/world-vertical.json and OUT/world-horizontal.json (the fitted WorldSpecs),
OUT/table.md (the test's tables beside the paper's) and OUT/convergence.png (measured
completed area against trowel distance per row, the paper's final values marked).

    .venv/bin/python scripts/fit_real_world.py OUT [--seed 0] [--evaluations 32]
        [--fit-walls 5] [--test-walls 10] [--workers 2]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import sys
import time
from pathlib import Path
from typing import Dict, List, Sequence, Tuple

import numpy as np

import plastr
from plastr.experiments import protocol
from plastr.experiments.driver import resolve_scenarios
from plastr.experiments.study import record_walls
from plastr.real import calibration
from plastr.real.world import SURFACES, WorldSpec

#: The fit's coordinates: (name, low, high). ``camera_tilt_<surface>`` is that
#: surface's camera tilt (each surface had its own camera set-up, so its own
#: calibration error); the other WorldSpec effects are shared by both surfaces;
#: ``transient_<surface>`` scales that surface's Table-I preset's fill failure,
#: residue and smear (errors later passes repair, where burrs and the tilt stay).
PARAMETERS: Tuple[Tuple[str, float, float], ...] = (
    ("burr", 0.0, 0.0025),
    ("camera_tilt_vertical", 0.0, 0.01),
    ("camera_tilt_horizontal", 0.0, 0.01),
    ("edge_failure", 0.0, 1.0),
    ("lift_off", 0.0, 0.8),
    ("lift_off_lost", 0.0, 1.0),
    ("transient_vertical", 0.2, 1.2),
    ("transient_horizontal", 0.2, 1.2),
)
#: Shared by both surfaces.
SHARED = ("burr", "edge_failure", "lift_off", "lift_off_lost")
#: Where the search starts (in the coordinates' units) and its first step (a fraction
#: of each range): 0.3.0's fit (docs/results.md, "The paper's real wall"), whose world
#: played its residue, smear and finish out after each sweep, from the whole blade;
#: since 0.4.0 they are the model's, in the cell update, from the cell's bin.
START = {
    "burr": 0.00116,
    "camera_tilt_vertical": 0.0071,
    "camera_tilt_horizontal": 0.00592,
    "edge_failure": 0.359,
    "lift_off": 0.534,
    "lift_off_lost": 0.459,
    "transient_vertical": 0.78,
    "transient_horizontal": 0.387,
}
SIGMA0 = 0.12
POPSIZE = 6
TRANSIENT = ("fill_failure", "residue", "smear")
#: The Table-I presets the fit starts from, per surface (0.2.0's, by name: the surfaces'
#: own presets are this fit's result).
BASE = {s: f"{s}-table-i" for s in SURFACES}
#: Table I's tolerance (the issue's ±15 %) and the fitted rows' (0.5 SD).
TABLE_I_TOLERANCE = 0.15
ROW_TOLERANCE = 0.5


def specs(x: Dict[str, float]) -> Dict[str, WorldSpec]:
    """The world per surface at the fit's coordinates ``x``."""
    out = {}
    for surface in SURFACES:
        base = WorldSpec(BASE[surface])
        scale = x[f"transient_{surface}"]
        effects = {
            **base.effects,
            **{k: min(1.0, getattr(base, k) * scale) for k in TRANSIENT},
            **{k: x[k] for k in SHARED},
            "camera_tilt": x[f"camera_tilt_{surface}"],
        }
        out[surface] = WorldSpec(surface, **effects)
    return out


def rows(folder: Path, spec: Dict[str, WorldSpec], walls: int, planners: str, workers: int) -> List[protocol.Record]:
    records = []
    for surface in SURFACES:
        exp = plastr.run_experiment(
            folder / surface,
            "paper",
            count=walls,
            planners=planners,
            actions=protocol.MAX_ACTIONS,
            workers=workers,
            world="real",
            world_spec=spec[surface],
            end="converged",
            progress=False,
            pictures=False,
        )
        records += exp.records
    return records


def table_i(folder: Path, spec: Dict[str, WorldSpec], walls: int) -> Dict[str, calibration.TableI]:
    margin = resolve_scenarios("margin", walls)
    out = {}
    for surface in SURFACES:
        pairs, scenes = record_walls(folder / f"table-i-{surface}", margin, spec[surface], log=False)
        out[surface] = calibration.accuracy(pairs, scenes)
    return out


def terms(records: Sequence[protocol.Record], t1: Dict[str, calibration.TableI]) -> Dict[str, float]:
    """Each target's term, 1 at its edge."""
    out = {k: v / ROW_TOLERANCE for k, v in protocol.misfit(records).items()}
    for surface, t in t1.items():
        rmse, within = protocol.PAPER_TABLE_I[surface]
        out[f"Table I {surface} RMSE"] = (t.swept.rmse * 1e3 - rmse) / (TABLE_I_TOLERANCE * rmse)
        out[f"Table I {surface} within"] = (t.swept.within_2mm - within) / (TABLE_I_TOLERANCE * within)
    return out


def coordinates(u: Sequence[float]) -> Dict[str, float]:
    """The fit's coordinates of a point of the unit cube CMA-ES searches (3 digits)."""
    return {n: float(f"{lo + (hi - lo) * min(max(v, 0.0), 1.0):.3g}") for (n, lo, hi), v in zip(PARAMETERS, u)}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("out", type=Path)
    p.add_argument("--seed", type=int, default=0, help="CMA-ES's seed (default 0)")
    p.add_argument("--evaluations", type=int, default=32, help="worlds the fit scores (default 32)")
    p.add_argument("--fit-walls", type=int, default=5, help="paper-suite walls per surface in the fit (default 5)")
    p.add_argument("--fit-table-i-walls", type=int, default=2, help="margin walls per surface for the fit's Table I")
    p.add_argument("--test-walls", type=int, default=10, help="paper-suite walls per surface in the test (default 10)")
    p.add_argument("--popsize", type=int, default=POPSIZE, help=f"worlds per CMA-ES generation (default {POPSIZE})")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument(
        "--ablation",
        action="store_true",
        help="after the fit: the fitted rows on the test's walls with each whole-episode effect off in turn",
    )
    a = p.parse_args()
    try:
        import cma
    except ImportError:
        sys.exit("fit_real_world.py needs CMA-ES: pip install 'plastr[fit]' (the cma package)")
    a.out.mkdir(parents=True, exist_ok=True)
    log = a.out / "fit.jsonl"
    start = time.perf_counter()
    u0 = [(START[n] - lo) / (hi - lo) for n, lo, hi in PARAMETERS]
    # cma's seed 0 means "from the clock": the seed is offset so every seed is fixed
    es = cma.CMAEvolutionStrategy(
        u0, SIGMA0, {"bounds": [0, 1], "seed": a.seed + 1, "popsize": a.popsize, "verbose": -9}
    )
    best: Tuple[float, Dict[str, float]] = (math.inf, {})
    done = 0
    while done < a.evaluations:  # whole generations: the last may go past the count
        asked = es.ask()
        scores = []
        for u in asked:
            x = coordinates(u)
            key = hashlib.blake2b(json.dumps(x, sort_keys=True).encode(), digest_size=6).hexdigest()
            folder = a.out / "evaluations" / key
            spec = specs(x)
            got = terms(
                rows(folder, spec, a.fit_walls, ",".join(protocol.FITTED), a.workers),
                table_i(folder, spec, a.fit_table_i_walls),
            )
            score = float(sum(v * v for v in got.values()))
            scores.append(score)
            done += 1
            if score < best[0]:
                best = (score, x)
            with open(log, "a", encoding="utf-8") as f:
                f.write(json.dumps({"evaluation": done, "x": x, "score": score, "terms": got}) + "\n")
            worst = max(got, key=lambda k: abs(got[k]))
            print(
                f"[{done}/{a.evaluations}] {time.perf_counter() - start:.0f} s: score {score:.2f} "
                f"(worst {worst} {got[worst]:+.2f}) at {x}",
                file=sys.stderr,
            )
        es.tell(asked, scores)
    score, x = best
    print(f"fit: best score {score:.2f} at {x}", file=sys.stderr)
    fitted = specs(x)
    for surface, spec in fitted.items():
        (a.out / f"world-{surface}.json").write_text(json.dumps(spec.to_json(), indent=2) + "\n")
    test(a, fitted, x, score, start)
    if a.ablation:
        ablation(a, fitted)


#: The effects the fit adds to the Table-I presets, each switched off in turn by the ablation.
WHOLE_EPISODE = ("burr", "camera_tilt", "edge_failure", "lift_off", "lift_off_lost")


def ablation(a: argparse.Namespace, fitted: Dict[str, WorldSpec]) -> None:
    """The fitted rows (random, strips) on the test's walls with each whole-episode
    effect off in turn, and with the Table-I presets themselves: what each contributes."""
    worlds = {"fitted": fitted}
    for k in WHOLE_EPISODE:
        worlds[f"no {k}"] = {s: w.replace(**{k: 0.0}) for s, w in fitted.items()}
    worlds["Table-I presets (0.2.0)"] = {s: WorldSpec(f"{s}-table-i") for s in SURFACES}
    lines = [
        "| world | random: completed / V_norm / RMSE [mm] | strips: completed / V_norm / RMSE [mm] |",
        "|---|---|---|",
    ]
    for label, spec in worlds.items():
        folder = a.out / "test" if label == "fitted" else a.out / "ablation" / label.split(" (")[0].replace(" ", "-")
        means = protocol.row_means(rows(folder, spec, a.test_walls, ",".join(protocol.FITTED), a.workers))
        cells = [
            " / ".join(f"{v:.3f}" if i < 2 else f"{v:.2f}" for i, v in enumerate(means[n][:3])) for n in protocol.FITTED
        ]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
        print(lines[-1], file=sys.stderr)
    paper = [
        " / ".join(f"{m:.3f}" if i < 2 else f"{m:.2f}" for i, (m, _) in enumerate(protocol.PAPER_REAL[n][:3]))
        for n in protocol.FITTED
    ]
    lines.append("| paper, real | " + " | ".join(paper) + " |")
    (a.out / "ablation.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


def test(a: argparse.Namespace, fitted: Dict[str, WorldSpec], x: Dict[str, float], score: float, start: float) -> None:
    folder = a.out / "test"
    records = rows(folder, fitted, a.test_walls, ",".join(protocol.PAPER_REAL), a.workers)
    t1 = table_i(folder, fitted, 6)
    lines = [
        f"Fitted coordinates (CMA-ES seed {a.seed}, {a.evaluations} worlds, objective {score:.2f}): {x}",
        "",
        f"Both surfaces ({a.test_walls} paper-suite walls each, pooled):",
        "",
        protocol.protocol_table(records),
    ]
    for surface in SURFACES:
        lines += [
            "",
            f"{surface}:",
            "",
            protocol.protocol_table([r for r in records if r.world_spec == fitted[surface]]),
        ]
    lines += ["", "Table I (strips, 6 margin walls, 10 sweeps each, nominal model):", ""]
    lines += [
        "| surface | swept RMSE [mm] | within ±2 mm | noise RMSE [mm] | paper: RMSE | within |",
        "|---|---|---|---|---|---|",
    ]
    for surface, t in t1.items():
        rmse, within = protocol.PAPER_TABLE_I[surface]
        lines.append(
            f"| {surface} | {t.swept.rmse * 1e3:.2f} | {t.swept.within_2mm:.2f} | {t.noise.rmse * 1e3:.2f} "
            f"| {rmse:.2f} | {within:.2f} |"
        )
    lines += ["", "Targets (fitted rows within 0.5 SD, predicted within 1 SD of the paper's):", ""]
    for name, means in protocol.row_means(records).items():
        tol = ROW_TOLERANCE if name in protocol.FITTED else 1.0
        for metric, m, (mean, sd) in zip(protocol.MATCHED, means, protocol.PAPER_REAL[name]):
            off = (m - mean) / sd
            lines.append(
                f"- {name} {metric}: {m:.3f} vs {mean:.3f} ({off:+.2f} SD) {'met' if abs(off) <= tol else 'MISSED'}"
            )
    lines += ["", f"fit and test: {time.perf_counter() - start:.0f} s"]
    (a.out / "table.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    figure(records, a.out / "convergence.png")


def figure(records: Sequence[protocol.Record], path: Path) -> None:
    """Measured completed area against trowel distance, per row: the mean over runs of
    each action up to where the rule ended it (runs that ended earlier hold their end),
    with the paper's final (distance, completed area) marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for i, (name, cuts) in enumerate(protocol.cuts_by_planner(records).items()):
        k = max(c.actions for c in cuts)
        done = np.array(
            [[c.record.measured_metrics[min(j, c.actions)].completed_area for j in range(k + 1)] for c in cuts]
        )
        dist = np.array([[c.record.metrics[min(j, c.actions)].trowel_distance for j in range(k + 1)] for c in cuts])
        line = ax.plot(dist.mean(0), done.mean(0), label=f"{name} (sim.)", color=f"C{i}")[0]
        (c_mean, _), _, _, (d_mean, _) = protocol.PAPER_REAL[name]
        ax.plot([d_mean], [c_mean], marker="*", markersize=12, color=line.get_color(), linestyle="none")
    ax.plot([], [], marker="*", color="grey", linestyle="none", label="paper, real (final)")
    ax.set_xlabel("trowel distance [m]")
    ax.set_ylabel("completed area (measured)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


if __name__ == "__main__":
    main()
