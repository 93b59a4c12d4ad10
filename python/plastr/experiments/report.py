"""Reports of an experiment, all derived from its episode records (``episodes.jsonl``):

- ``results.csv``: one row per episode, final metrics, named by where they come from
  (:data:`plastr.experiments.records.SOURCES`): ``true_completed_area``, ...
  (:data:`CSV_COLUMNS`), and where the episodes were measured ``measured_completed_area``,
  ... after them (:data:`MEASURED_CSV_COLUMNS`).
- ``table.md``: mean ± std (population std over the episodes) per planner, in the form
  of the paper's Table III; in the closed loop with the final measured completed area
  and RMSE beside the true ones, headed so, the actions used and the loop each planner
  ran in.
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
import functools
import io
import math
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np
import numpy.typing as npt

from .._core import ElevationMap
from .._files import atomic_write
from .records import Record, StateMetrics, load_scene, metric_name, named, replay

__all__ = [
    "CSV_COLUMNS",
    "MEASURED_CSV_COLUMNS",
    "results_csv",
    "table_markdown",
    "convergence_figure",
    "progress_curve_figure",
    "progress_figure",
    "wall_figure",
    "needs_figure",
    "low_cells",
    "LOW_COLOUR",
    "NEEDS_PICTURE_PX",
    "write_all",
    "RESULTS",
    "TABLE",
    "CONVERGENCE",
    "progress_name",
]

RESULTS = "results.csv"
TABLE = "table.md"
CONVERGENCE = "convergence.png"
#: A state's metrics as results.csv's columns name them after their source's prefix,
#: each in the unit its name says.
_CSV_METRICS = ("completed_area", "v_norm", "rmse_mm", "trowel_distance_m")
CSV_COLUMNS = (
    "scenario",
    "planner",
    "seed",
    "actions",
    *(metric_name("true", c) for c in _CSV_METRICS),
    "plan_seconds",
)
#: The columns after :data:`CSV_COLUMNS` where the episodes were measured (the closed
#: loop's, a robot's): the final measurement's metrics (empty for an episode without).
MEASURED_CSV_COLUMNS = tuple(metric_name("measured", c) for c in _CSV_METRICS)
#: The columns after those where the loop corrected the camera's error: the final raw
#: map's metrics (empty for an episode without).
RAW_CSV_COLUMNS = tuple(metric_name("raw", c) for c in _CSV_METRICS)
#: colour limits of the progress pictures, mm from the target
ERROR_RANGE_MM = 5.0


def progress_name(planner: str) -> str:
    return f"progress-{planner}.png"


def _final(rec: Record) -> StateMetrics:
    return rec.metrics[-1]


def _csv_metrics(source: str, m: StateMetrics, distance: Optional[float] = None) -> List[str]:
    """``m`` as results.csv's columns of ``source`` hold it (their names: :func:`named`)."""
    values = {
        "completed_area": m.completed_area,
        "v_norm": m.v_norm,
        "rmse_mm": m.rmse * 1e3,
        "trowel_distance_m": m.trowel_distance if distance is None else distance,
    }
    return [repr(v) for v in named(source, values).values()]


def results_csv(records: Sequence[Record]) -> str:
    """One row per episode: its final true metrics (:data:`CSV_COLUMNS`), where any
    episode was measured, its final measurement's (:data:`MEASURED_CSV_COLUMNS`), and
    where any has raw metrics (the loop corrected the camera's error), its final raw
    map's (:data:`RAW_CSV_COLUMNS`)."""
    measured = any(r.measured_final is not None for r in records)
    raw = any(r.raw_final is not None for r in records)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS + (MEASURED_CSV_COLUMNS if measured else ()) + (RAW_CSV_COLUMNS if raw else ()))
    for r in records:
        true = _csv_metrics("true", _final(r), r.trowel_distance)
        row = [r.scenario, r.planner, r.seed, r.actions, *true, f"{r.plan_seconds:.4f}"]
        if measured:
            seen = r.measured_final
            row += _csv_metrics("measured", seen) if seen is not None else [""] * len(MEASURED_CSV_COLUMNS)
        if raw:
            got = r.raw_final
            row += _csv_metrics("raw", got) if got is not None else [""] * len(RAW_CSV_COLUMNS)
        w.writerow(row)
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
    and the actions used; where any corrected the camera's error, the raw maps' too."""
    measured = any(r.measured_metrics is not None for r in records)
    raw = any(r.raw_metrics is not None for r in records)
    if not measured:
        lines = [
            "| Method | Completed area | V_norm | RMSE [mm] | Trowel distance [m] | Episodes | Plan time [s/episode] |",
            "|---|---|---|---|---|---|---|",
        ]
    else:
        lines = [
            "| Method | true completed area | measured completed area | true V_norm | true RMSE [mm] "
            "| measured RMSE [mm] | Trowel distance [m] | Actions used | Episodes | Plan time [s/episode] | Loop |",
            "|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        if raw:
            lines = [
                lines[0]
                .replace("| true V_norm |", "| raw completed area | true V_norm |")
                .replace("| Trowel distance", "| raw RMSE [mm] | Trowel distance"),
                lines[1] + "---|---|",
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
            if raw:  # an episode without raw metrics read its maps as the camera gave them
                either = [r.raw_final or r.measured_final for r in rs]
                seen = [g for g in either if g is not None]
                q = np.array([[g.completed_area, g.rmse * 1e3] for g in seen]) if seen else np.full((1, 2), np.nan)
                cells.insert(2, mean_sd(q[:, 0]))
                cells.insert(6, mean_sd(q[:, 1]))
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
    large wall). The title and the areas' labels are in type sized to the picture's
    height (2.2 % and 3 %), so they read when it is viewed whole."""
    from matplotlib import colormaps
    from PIL import Image, ImageDraw

    error = np.flipud((emap.data - target_height) * 1e3)  # rows up the wall, as the figures
    rgba = colormaps["RdBu_r"]((error + ERROR_RANGE_MM) / (2 * ERROR_RANGE_MM), bytes=True)
    wall = Image.fromarray(rgba[:, :, :3]).resize(
        (max(1, round(emap.shape[1] * scale)), max(1, round(emap.shape[0] * scale))), Image.Resampling.NEAREST
    )
    # type that reads when the picture is viewed whole
    title_font, label_font = _font(_type_size(wall.height, 0.022, 11)), _font(_type_size(wall.height, 0.03, 11))
    pad = title_font.size + 10
    image = Image.new("RGB", (wall.width, wall.height + pad), "white")
    image.paste(wall, (0, pad))
    draw = ImageDraw.Draw(image)
    ox, oy = emap.origin

    def px(x: float, y: float) -> Any:
        return ((x - ox) / emap.resolution * scale, pad + wall.height - (y - oy) / emap.resolution * scale)

    for _, (a0, b0, a1, b1) in areas:
        draw.rectangle([px(a0, b1), px(a1, b0)], outline=(60, 60, 60), width=1)
    for label, (a0, _, _, b1) in areas:  # over every outline
        x, y = px(a0, b1)[0] + 3, px(a0, b1)[1] + 3
        box = draw.textbbox((x, y), label, font=label_font)
        draw.rectangle([box[0] - 3, box[1] - 3, box[2] + 3, box[3] + 3], fill="white", outline=(60, 60, 60))
        draw.text((x, y), label, fill="black", font=label_font)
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
    draw.text(
        (5, 5), f"{title}   (blue: below the target, red: above; ±{ERROR_RANGE_MM:g} mm)", fill="black", font=title_font
    )
    buf = io.BytesIO()
    image.save(buf, format="PNG")
    return buf.getvalue()


#: The operator's pictures (:func:`needs_figure`): the colour of the cells to add
#: plaster to, and the longest side a picture of a whole wall is drawn at, px.
LOW_COLOUR = (255, 120, 0)
NEEDS_PICTURE_PX = 1200


@functools.lru_cache(maxsize=16)
def _font(size: int) -> Any:
    """A bold sans of ``size`` px (matplotlib's DejaVu, which it always ships; else
    pillow's own)."""
    from PIL import ImageFont

    try:
        import matplotlib

        return ImageFont.truetype(str(Path(matplotlib.get_data_path()) / "fonts" / "ttf" / "DejaVuSans-Bold.ttf"), size)
    except OSError:
        return ImageFont.load_default(size)


def _type_size(height: int, share: float, least: int = 12) -> int:
    """Type ``share`` of a picture ``height`` px tall, at least ``least`` px: what reads
    when the picture is viewed whole."""
    return max(least, round(share * height))


def _pixels(cells: npt.NDArray[Any], scale: float) -> npt.NDArray[Any]:
    """A map-shaped array (rows up the wall) as the picture's pixels, rows down, each
    pixel its cell's value (nearest, ``scale`` pixels a cell)."""
    h, w = cells.shape[:2]
    rows = np.minimum(((np.arange(max(1, round(h * scale))) + 0.5) / scale).astype(int), h - 1)
    cols = np.minimum(((np.arange(max(1, round(w * scale))) + 0.5) / scale).astype(int), w - 1)
    out: npt.NDArray[Any] = np.flipud(cells)[rows][:, cols]
    return out


def _edge(mask: npt.NDArray[np.bool_], width: int) -> npt.NDArray[np.bool_]:
    """The pixels of ``mask`` within ``width`` px of its outside (the picture's border
    counts as outside): its outline, drawn inward so neighbours' outlines do not cross."""
    inner = mask.copy()
    for _ in range(max(1, width)):
        shrunk = inner.copy()
        shrunk[1:, :] &= inner[:-1, :]
        shrunk[:-1, :] &= inner[1:, :]
        shrunk[:, 1:] &= inner[:, :-1]
        shrunk[:, :-1] &= inner[:, 1:]
        shrunk[0, :] = shrunk[-1, :] = False
        shrunk[:, 0] = shrunk[:, -1] = False
        inner = shrunk
    return mask & ~inner


def _error_rgb(emap: ElevationMap, target_height: float) -> npt.NDArray[np.uint8]:
    """The map minus the target in the figures' colours (±``ERROR_RANGE_MM``), rows up."""
    from matplotlib import colormaps

    error = (emap.data - target_height) * 1e3
    return colormaps["RdBu_r"]((error + ERROR_RANGE_MM) / (2 * ERROR_RANGE_MM), bytes=True)[:, :, :3]


def low_cells(emap: ElevationMap, target_height: float, need: Any) -> npt.NDArray[np.bool_]:
    """The cells of ``need``'s region (a :class:`plastr.real.material.Need`) that fail
    low on ``emap``: more than the completed tolerance below ``target_height``. Where
    the operator's plaster goes, and what :func:`needs_figure` marks."""
    from .._core import COMPLETED_TOLERANCE

    low: npt.NDArray[np.bool_] = np.asarray(need.mask, dtype=bool) & (emap.data < target_height - COMPLETED_TOLERANCE)
    return low


def needs_figure(sim: Any, needs: Sequence[Any], title: str = "plaster to add", scale: Optional[float] = None) -> bytes:
    """The operator's picture, a PNG: where to add plaster and how much. Over the wall
    against its target, muted (:func:`wall_figure`'s colours, paled), each region of
    ``needs`` (:class:`plastr.real.material.Need`) that lacks at least
    :data:`plastr.real.material.MIN_TOP_UP` has its cells that fail low
    (:func:`low_cells`) hatched in :data:`LOW_COLOUR`, its cells outlined (the
    region's own outline, not its bounding box) and one label, "station 1" over "add
    790 cm³", white-boxed at the centre of its low cells in type 3.2 % of the
    picture's height (moved off another label, it points at that centre); the other
    regions are outlined thin and grey. The title says what is asked in all.
    ``scale``: pixels a cell (default: 2, or less so that the longer side is
    :data:`NEEDS_PICTURE_PX`); the PNG is drawn in a palette of 64 colours."""
    from PIL import Image, ImageDraw

    from ..real.material import asked

    emap, target = sim.elevation_map(), sim.target_height
    if scale is None:
        scale = min(2.0, NEEDS_PICTURE_PX / max(emap.shape))
    muted = (0.35 * _error_rgb(emap, target) + 0.65 * 235.0).astype(np.uint8)
    wall = _pixels(muted, scale).copy()
    height, width = wall.shape[:2]
    ask = asked(needs)
    asked_ids = {id(n) for n in ask}
    line = max(2, round(max(height, width) / 400))
    hatch = max(3, line * 2)
    yy, xx = np.indices((height, width))
    stripes = ((yy + xx) // hatch) % 2 == 0
    for n in needs:
        if id(n) not in asked_ids:
            wall[_edge(_pixels(np.asarray(n.mask, dtype=bool), scale), 1)] = (150, 150, 150)
    marks = []
    for n in ask:
        low = _pixels(low_cells(emap, target, n), scale)
        region = _pixels(np.asarray(n.mask, dtype=bool), scale)
        wall[low & ~stripes] = (0.5 * wall[low & ~stripes] + 0.5 * np.array(LOW_COLOUR)).astype(np.uint8)
        wall[low & stripes] = LOW_COLOUR
        wall[_edge(region, line)] = (25, 25, 25)
        at = low if low.any() else region
        ys, xs = np.nonzero(at)
        marks.append((f"{n.name}\nadd {n.missing * 1e6:.0f} cm³", float(xs.mean()), float(ys.mean())))

    head_font, key_font = _font(_type_size(height, 0.03, 14)), _font(_type_size(height, 0.02, 11))
    gap = max(4, round(height * 0.008))
    head = gap + head_font.size + gap + key_font.size + gap
    image = Image.new("RGB", (width, height + head), "white")
    image.paste(Image.fromarray(wall), (0, head))
    draw = ImageDraw.Draw(image)
    total = sum(n.missing for n in ask) * 1e6
    says = f"{total:.0f} cm³ in all, in {len(ask)} region{'s' * (len(ask) != 1)}" if ask else "nothing to add"
    draw.text((gap, gap), f"{title} — {says}", fill="black", font=head_font)
    key_y = gap + head_font.size + gap
    swatch = key_font.size
    draw.rectangle([gap, key_y, gap + swatch, key_y + swatch], fill=LOW_COLOUR, outline=(25, 25, 25))
    draw.text(
        (gap + swatch + gap, key_y),
        f"add plaster here: more than {_tolerance_mm():g} mm below the target. "
        f"Wall: blue below, red above (±{ERROR_RANGE_MM:g} mm)",
        fill="black",
        font=key_font,
    )
    label_font = _font(_type_size(height, 0.032, 15))
    placed: List[Tuple[float, float, float, float]] = []
    for text, cx, cy in marks:
        box = _label_box(draw, text, label_font, cx, head + cy, (width, height + head), head, placed)
        if not (box[0] <= cx <= box[2] and box[1] <= head + cy <= box[3]):  # moved off its cells: point at them
            near = (min(max(cx, box[0]), box[2]), min(max(head + cy, box[1]), box[3]))
            draw.line([near, (cx, head + cy)], fill=(25, 25, 25), width=line)
            r = 2 * line
            draw.ellipse([cx - r, head + cy - r, cx + r, head + cy + r], fill=(25, 25, 25))
        draw.rectangle(box, fill="white", outline=(25, 25, 25), width=line)
        pad = label_font.size * 0.3
        draw.multiline_text(
            ((box[0] + box[2]) / 2, box[1] + pad), text, fill="black", font=label_font, anchor="ma", align="center"
        )
        placed.append(box)
    buf = io.BytesIO()
    # a palette of 64 colours: the hatching over a noisy map makes a full-colour PNG 4 times the size
    image.quantize(64, method=Image.Quantize.FASTOCTREE).save(buf, format="PNG")
    return buf.getvalue()


def _tolerance_mm() -> float:
    from .._core import COMPLETED_TOLERANCE

    return round(COMPLETED_TOLERANCE * 1e3, 3)


def _label_box(
    draw: Any,
    text: str,
    font: Any,
    cx: float,
    cy: float,
    size: Tuple[int, int],
    top: float,
    placed: Sequence[Tuple[float, float, float, float]],
) -> Tuple[float, float, float, float]:
    """A label's white box centred on (``cx``, ``cy``), kept inside the picture (below
    ``top``) and moved down, then up, off the boxes already ``placed``."""
    x0, y0, x1, y1 = draw.multiline_textbbox((0, 0), text, font=font, align="center")
    pad = font.size * 0.3
    w, h = x1 + 2 * pad, y1 + 2 * pad
    left = min(max(0.0, cx - w / 2), size[0] - w)

    def at(y: float) -> Tuple[float, float, float, float]:
        y = min(max(top, y), size[1] - h)
        return (left, y, left + w, y + h)

    def free(b: Tuple[float, float, float, float]) -> bool:
        return all(b[2] <= p[0] or p[2] <= b[0] or b[3] <= p[1] or p[3] <= b[1] for p in placed)

    for k in range(0, 40):
        for y in (cy - h / 2 + k * h * 0.5, cy - h / 2 - k * h * 0.5):
            if free(at(y)):
                return at(y)
    return at(cy - h / 2)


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
