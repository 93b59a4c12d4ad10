"""Reports of an experiment, all derived from its episode records (``episodes.jsonl``):

- ``results.csv``: one row per episode, final metrics.
- ``table.md``: mean ± std (population std over the episodes) per planner, in the form
  of the paper's Table III; in the closed loop with the final measured completed area
  and RMSE beside the true ones, the actions used and the loop each planner ran in.
- ``convergence.png``: RMSE against trowelled distance per planner, log scale (Fig. 7),
  linear below 0.01 mm so a finished wall's RMSE 0 is drawn. Per action index, the
  mean trowelled distance of the planner's episodes against their mean RMSE (an
  episode that ended early counts with its last state); the band is the 25–75 % range.
- ``progress-<planner>.png``: one episode per planner (the first scenario and seed),
  the elevation minus the target over the work area after a few actions, with the
  sweeps drawn (Figs. 4 and 6). The states are replayed in the simulator from the
  recorded sweeps, which reproduces them exactly.

Every file is written to a temporary name and renamed, so none is ever half-written.
Pictures use matplotlib's Agg canvas directly: no pyplot, no global backend change.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np
import numpy.typing as npt

from .._core import ElevationMap
from .._files import atomic_write
from .records import Record, StateMetrics, load_scene, replay

__all__ = [
    "CSV_COLUMNS",
    "results_csv",
    "table_markdown",
    "convergence_figure",
    "progress_curve_figure",
    "progress_figure",
    "wall_figure",
    "needs_figure",
    "write_all",
    "RESULTS",
    "TABLE",
    "CONVERGENCE",
    "progress_name",
]

RESULTS = "results.csv"
TABLE = "table.md"
CONVERGENCE = "convergence.png"
CSV_COLUMNS = (
    "scenario",
    "planner",
    "seed",
    "actions",
    "completed_area",
    "v_norm",
    "rmse_mm",
    "trowel_distance_m",
    "plan_seconds",
)
#: colour limits of the progress pictures, mm from the target
ERROR_RANGE_MM = 5.0


def progress_name(planner: str) -> str:
    return f"progress-{planner}.png"


def _final(rec: Record) -> StateMetrics:
    return rec.metrics[-1]


def results_csv(records: Sequence[Record]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for r in records:
        m = _final(r)
        w.writerow(
            [
                r.scenario,
                r.planner,
                r.seed,
                r.actions,
                repr(m.completed_area),
                repr(m.v_norm),
                repr(m.rmse * 1e3),
                repr(r.trowel_distance),
                f"{r.plan_seconds:.4f}",
            ]
        )
    return buf.getvalue()


def _by_planner(records: Sequence[Record], planners: Sequence[str]) -> Dict[str, List[Record]]:
    groups: Dict[str, List[Record]] = {p: [] for p in dict.fromkeys(planners)}
    for r in records:
        groups.setdefault(r.planner, []).append(r)
    return {p: rs for p, rs in groups.items() if rs}


def mean_sd(values: npt.ArrayLike) -> str:
    """``mean ± std`` of ``values`` (population std), as every table cell of a
    planner's metrics is written."""
    a = np.asarray(values, dtype=float)
    return f"{a.mean():.3f} ± {a.std():.3f}"


def table_markdown(records: Sequence[Record], planners: Sequence[str] = ()) -> str:
    """Mean ± std per planner of the final completed area, V_norm, RMSE (mm) and trowel
    distance (m), with the episode count and the mean planning time per episode. With
    the closed loop's records (they hold measurements), also the final *measured*
    completed area and RMSE beside the true ones (what the paper's real rows report)
    and the actions used."""
    measured = any(r.measured_metrics is not None for r in records)
    if not measured:
        lines = [
            "| Method | Completed area | V_norm | RMSE [mm] | Trowel distance [m] | Episodes | Plan time [s/episode] |",
            "|---|---|---|---|---|---|---|",
        ]
    else:
        lines = [
            "| Method | Completed area | measured | V_norm | RMSE [mm] | measured [mm] | Trowel distance [m] "
            "| Actions used | Episodes | Plan time [s/episode] | Loop |",
            "|---|---|---|---|---|---|---|---|---|---|---|",
        ]
    for p, rs in _by_planner(records, planners).items():
        a = np.array(
            [[_final(r).completed_area, _final(r).v_norm, _final(r).rmse * 1e3, r.trowel_distance] for r in rs]
        )
        cells = [mean_sd(a[:, j]) for j in range(4)]
        plan = float(np.mean([r.plan_seconds for r in rs]))
        if measured:
            got = [r.measured_final for r in rs if r.measured_final is not None]
            m = np.array([[g.completed_area, g.rmse * 1e3] for g in got]) if got else np.full((1, 2), np.nan)
            cells.insert(1, mean_sd(m[:, 0]))
            cells.insert(4, mean_sd(m[:, 1]))
            cells.append(f"{np.mean([r.actions_used for r in rs]):.1f}")
        loops = f" {', '.join(sorted({r.loop for r in rs}))} |" if measured else ""
        lines.append(f"| {p} | {' | '.join(cells)} | {len(rs)} | {plan:.2f} |{loops}")
    return "\n".join(lines) + "\n"


def _png(fig: Any) -> bytes:
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return buf.getvalue()


#: mm: the convergence figure's RMSE axis is logarithmic above this and linear below
#: it, so a wall finished to RMSE 0 is drawn down to 0 instead of falling off the axis
RMSE_LINEAR_BELOW = 0.01


def _ended(rs: Sequence[Record], key: str, scale: float = 1.0) -> Any:
    """``key`` of every episode's metrics per action index, an episode that ended
    early (fewer actions) holding its last value, so each curve runs to the end."""
    n = max(len(r.metrics) for r in rs)
    values = [[getattr(m, key) * scale for m in r.metrics] for r in rs]
    return np.array([v + v[-1:] * (n - len(v)) for v in values])


def _convergence(records: Sequence[Record], planners: Sequence[str] = (), metric: str = "rmse") -> Any:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 4.2))
    fig.subplots_adjust(left=0.12, right=0.97, bottom=0.12, top=0.92)  # by hand, as progress_figure
    ax = fig.add_subplot()
    scale = 1e3 if metric == "rmse" else 1.0
    for p, rs in _by_planner(records, planners).items():
        dist, y = _ended(rs, "trowel_distance"), _ended(rs, metric, scale)
        x = dist.mean(0)
        ax.plot(x, y.mean(0), marker=".", label=f"{p} ({len(rs)})")
        lo, hi = np.percentile(y, [25, 75], axis=0)
        ax.fill_between(x, lo, hi, alpha=0.15)
    if metric == "rmse":
        ax.set_yscale("symlog", linthresh=RMSE_LINEAR_BELOW, linscale=0.5)
        ax.set_ylim(bottom=0)
        ax.set_ylabel(f"RMSE [mm] (log; linear below {RMSE_LINEAR_BELOW:g}, so 0 shows)")
        ax.set_title("Convergence: mean RMSE per action (band: 25–75 %)")
    else:
        ax.set_ylim(top=1.0)
        ax.set_ylabel("completed area (true)")
        ax.set_title("Completed area per action against trowel distance (band: 25–75 %)")
    ax.set_xlim(left=0)
    ax.set_xlabel("trowelled distance [m]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize="small")
    return fig


def convergence_figure(records: Sequence[Record], planners: Sequence[str] = ()) -> bytes:
    """The paper's Fig. 7 as PNG bytes: each planner's mean RMSE per action against its
    mean trowelled distance, over its whole distance (an episode that ended early keeps
    its last state); the RMSE axis is linear below ``RMSE_LINEAR_BELOW`` mm so 0 shows."""
    return _png(_convergence(records, planners))


def progress_curve_figure(records: Sequence[Record], planners: Sequence[str] = ()) -> bytes:
    """As :func:`convergence_figure`, with the mean completed area per action in place
    of the RMSE: the trade-off of coverage against trowel distance, one curve per
    planner (the study labels its rows as planners)."""
    return _png(_convergence(records, planners, "completed_area"))


def _panels(actions: int) -> List[int]:
    return sorted({0, math.ceil(actions / 4), math.ceil(actions / 2), math.ceil(3 * actions / 4), actions})


def progress_figure(record: Record, states: Optional[Sequence[ElevationMap]] = None) -> bytes:
    """Progress pictures of one episode (Figs. 4 and 6) as PNG bytes. The states are
    replayed from the record's sweeps, or with ``states`` (a robot's run: the map
    measured before each action, then after the last) taken from them, with the
    measured metrics."""
    from matplotlib.figure import Figure

    scene = load_scene(record.source)
    sim: Any = replay(record, scene) if states is None else _Measured(scene, states, record)
    sweeps = record.sweeps
    panels = [a for a in _panels(len(sweeps))]
    x0, y0, x1, y1 = scene.work_area
    ex0, ey0, ex1, ey1 = scene.elevation_map.extent
    pad = 0.03
    width, height = 3.1 * len(panels) + 0.8, 3.1 * (y1 - y0 + 2 * pad) / (x1 - x0 + 2 * pad) + 0.9
    # margins in inches, laid out by hand: matplotlib's constrained layout measures
    # every tick label and draws the figure twice, most of a picture's time
    left, right, bottom, top, gap = 0.55, 1.05, 0.45, 0.8, 0.12
    fig = Figure(figsize=(width, height))
    axes = fig.subplots(
        1,
        len(panels),
        sharey=True,
        squeeze=False,
        gridspec_kw=dict(
            left=left / width,
            right=1 - right / width,
            bottom=bottom / height,
            top=1 - top / height,
            wspace=gap * len(panels) / (width - left - right),
        ),
    )[0]
    done = 0
    image = None
    for ax, upto in zip(axes, panels):
        while done < upto:
            s = sweeps[done]
            sim.sweep(s.start, s.goal)
            done += 1
        m = sim.metrics()
        error = (sim.elevation - sim.target_height) * 1e3
        image = ax.imshow(
            error,
            origin="lower",
            extent=(ex0, ex1, ey0, ey1),
            cmap="RdBu_r",
            vmin=-ERROR_RANGE_MM,
            vmax=ERROR_RANGE_MM,
            interpolation="nearest",
        )
        ax.add_patch(_rectangle(x0, y0, x1, y1))
        previous = panels[panels.index(upto) - 1] if upto else 0
        for i in range(upto):
            s = sweeps[i]
            recent = i >= previous
            ax.annotate(
                "",
                xy=s.goal,
                xytext=s.start,
                arrowprops=dict(
                    arrowstyle="-|>",
                    lw=1.4 if recent else 0.6,
                    color="magenta" if recent else "0.45",
                    shrinkA=0,
                    shrinkB=0,
                ),
            )
            if recent:
                ax.text(s.start[0], s.start[1], str(i + 1), fontsize=6, color="magenta")
        ax.set_xlim(x0 - pad, x1 + pad)
        ax.set_ylim(y0 - pad, y1 + pad)
        ax.set_aspect("equal")
        ax.set_title(f"after {upto} actions\n{m.completed_area:.1%} done, RMSE {m.rmse * 1e3:.2f} mm", fontsize=8)
        ax.set_xlabel("x [m]", fontsize=8)
        ax.tick_params(labelsize=7)
    axes[0].set_ylabel("y [m]", fontsize=8)
    if image is not None:
        plot = (height - top - bottom) / height
        bar = fig.add_axes((1 - (right - 0.15) / width, bottom / height + 0.1 * plot, 0.12 / width, 0.8 * plot))
        fig.colorbar(image, cax=bar, label="elevation − target [mm]")
    where = {"real": " in the simulated real world", "robot": " on the robot (measured)"}.get(record.world, "")
    fig.suptitle(f"{record.planner} on {record.scenario} (seed {record.seed}){where}", fontsize=9)
    return _png(fig)


class _Measured:
    """A robot run's measured maps standing in for a replay: ``sweep`` steps to the next
    map, ``metrics`` are the measured ones."""

    def __init__(self, scene: Any, states: Sequence[ElevationMap], record: Record) -> None:
        from .._core import Simulator

        self.states, self.i = list(states), 0
        self.metrics_of = record.measured_metrics or record.metrics
        self.target_height = Simulator(scene).target_height

    def sweep(self, start: Any, goal: Any) -> None:
        self.i = min(self.i + 1, len(self.states) - 1)

    def metrics(self) -> StateMetrics:
        return self.metrics_of[min(self.i, len(self.metrics_of) - 1)]

    @property
    def elevation(self) -> npt.NDArray[np.float64]:
        out: npt.NDArray[np.float64] = self.states[self.i].data
        return out


def wall_figure(
    emap: ElevationMap,
    target_height: float,
    work_area: Sequence[float],
    sweeps: Sequence[Any],
    title: str,
    areas: Sequence[Tuple[str, Sequence[float]]] = (),
    scale: float = 2,
    path: Sequence[Tuple[float, float]] = (),
) -> bytes:
    """The wall as one PNG (the map minus the target, ±``ERROR_RANGE_MM`` in the
    figures' colours, the work area's outline, the sweeps so far as lines from their
    start, the last three in magenta and numbered, and ``title``): what ``plastr
    trowel`` rewrites after every action for the person beside the robot. Drawn with
    pillow at 2 pixels a cell in a few milliseconds, so the loop never waits on it
    (matplotlib's figures take half a second). A whole wall's picture adds ``areas``
    (label, rectangle): the stations' work areas, outlined and labelled, and ``path``:
    the base's path, in the map frame; ``scale`` is pixels a cell (below 1 for a
    large wall)."""
    from matplotlib import colormaps
    from PIL import Image, ImageDraw

    pad = 24
    error = np.flipud((emap.data - target_height) * 1e3)  # rows up the wall, as the figures
    rgba = colormaps["RdBu_r"]((error + ERROR_RANGE_MM) / (2 * ERROR_RANGE_MM), bytes=True)
    wall = Image.fromarray(rgba[:, :, :3]).resize(
        (max(1, round(emap.shape[1] * scale)), max(1, round(emap.shape[0] * scale))), Image.Resampling.NEAREST
    )
    image = Image.new("RGB", (wall.width, wall.height + pad), "white")
    image.paste(wall, (0, pad))
    draw = ImageDraw.Draw(image)
    ox, oy = emap.origin

    def px(x: float, y: float) -> Any:
        return ((x - ox) / emap.resolution * scale, pad + wall.height - (y - oy) / emap.resolution * scale)

    for label, (a0, b0, a1, b1) in areas:
        draw.rectangle([px(a0, b1), px(a1, b0)], outline=(60, 60, 60), width=1)
        draw.text((px(a0, b1)[0] + 3, px(a0, b1)[1] + 2), label, fill="black")
    if len(path) > 1:
        draw.line([px(*p) for p in path], fill=(0, 150, 0), width=2)
    x0, y0, x1, y1 = work_area
    draw.rectangle([px(x0, y1), px(x1, y0)], outline="black", width=2 if areas else 1)
    for i, s in enumerate(sweeps):
        recent = i >= len(sweeps) - 3
        a, b = px(*s.start), px(*s.goal)
        draw.line([a, b], fill="magenta" if recent else (110, 110, 110), width=3 if recent else 1)
        draw.ellipse([b[0] - 3, b[1] - 3, b[0] + 3, b[1] + 3], fill="magenta" if recent else (110, 110, 110))
        if recent:
            draw.text(a, str(i + 1), fill="magenta")
    draw.text((4, 4), f"{title}   (blue: below the target, red: above; ±{ERROR_RANGE_MM:g} mm)", fill="black")
    buf = io.BytesIO()
    image.save(buf, format="PNG")
    return buf.getvalue()


def needs_figure(sim: Any, needs: Sequence[Any], title: str = "plaster to add") -> bytes:
    """The wall against its target (:func:`wall_figure`'s colours) with each region of
    ``needs`` (:class:`plastr.real.material.Need`) that lacks at least
    :data:`plastr.real.material.MIN_TOP_UP` outlined and labelled with what to add there,
    cm³: a PNG for the operator."""
    from ..real.material import asked

    areas = [(f"{n.name}: add {n.missing * 1e6:.0f} cm3", n.rect) for n in asked(needs)]
    return wall_figure(sim.elevation_map(), sim.target_height, sim.work_area, [], title, areas)


def _rectangle(x0: float, y0: float, x1: float, y1: float) -> Any:
    from matplotlib.patches import Rectangle

    return Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, lw=0.8, ls="--", color="k")


def write_all(
    out: Path,
    records: Sequence[Record],
    planners: Sequence[str],
    pictures: bool = True,
    states: Optional[Dict[Any, Sequence[ElevationMap]]] = None,
) -> None:
    """Writes results.csv and table.md, and with ``pictures`` convergence.png and a
    progress picture per planner (its first record; ``states``: the measured maps of a
    robot's run, by record key, see :func:`progress_figure`)."""
    out = Path(out)
    atomic_write(out / RESULTS, results_csv(records).encode())
    atomic_write(out / TABLE, table_markdown(records, planners).encode())
    if not pictures or not records:
        return
    atomic_write(out / CONVERGENCE, convergence_figure(records, planners))
    for p, rs in _by_planner(records, planners).items():
        atomic_write(out / progress_name(p), progress_figure(rs[0], (states or {}).get(rs[0].key)))
