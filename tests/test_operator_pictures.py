"""The operator's pictures and the wall report's opening (issue 44): the cells that want
plaster marked on the wall with each region's volume in type that reads at the picture's
size, and the report's first lines saying what was done and how well."""

from __future__ import annotations

import io
import re

import numpy as np
import pytest
from PIL import Image

import plastr
from plastr import scenarios
from plastr.experiments import report
from plastr.real import material
from plastr.wall import by_station as wall

pytestmark = pytest.mark.xdist_group("operator-pictures")


@pytest.fixture(scope="module")
def tiles():
    """A margin wall cut into 0.2 m tiles, some of which lack plaster."""
    sim = plastr.Simulator(scenarios.builtin(2, "margin"))
    rows = material.needs(sim, material.tiles(sim, 0.2))
    assert len(material.asked(rows)) >= 2
    return sim, rows


def _map_pixels(png: bytes, shape, scale: int):
    """The picture's map part (below its title) as RGB, and the head's height."""
    image = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)
    head = image.shape[0] - shape[0] * scale
    assert head > 0 and image.shape[1] == shape[1] * scale
    return image[head:], image.shape[0]


def _cells_as_pixels(mask, scale: int):
    return np.repeat(np.repeat(np.flipud(mask), scale, axis=0), scale, axis=1)


def _orange(rgb):
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    want = report.LOW_COLOUR
    return (abs(r - want[0]) < 30) & (abs(g - want[1]) < 30) & (abs(b - want[2]) < 30)


def test_the_low_cells_are_a_regions_cells_more_than_the_tolerance_below_the_target(tiles):
    sim, rows = tiles
    em = sim.elevation_map()
    for n in rows:
        low = report.low_cells(em, sim.target_height, n)
        assert not (low & ~n.mask).any()
        assert np.array_equal(low, n.mask & (em.data < sim.target_height - plastr.COMPLETED_TOLERANCE))
        # what the core counts as failing low is on exactly those cells
        assert (n.low > 0) == low.any()


def test_the_picture_marks_the_asked_regions_low_cells_and_nothing_else(tiles):
    sim, rows = tiles
    em, scale = sim.elevation_map(), 2
    asked = material.asked(rows)
    png = report.needs_figure(sim, rows, scale=scale)
    rgb, height = _map_pixels(png, em.shape, scale)
    marked = _orange(rgb)
    want = np.zeros(em.shape, bool)
    for n in asked:
        want |= report.low_cells(em, sim.target_height, n)
    inside = _cells_as_pixels(want, scale)
    assert marked.any() and not (marked & ~inside).any(), "orange only on the asked regions' low cells"
    for n in asked:
        cells = _cells_as_pixels(report.low_cells(em, sim.target_height, n), scale)
        assert (marked & cells).sum() > 0.2 * cells.sum(), f"{n.name}'s low cells are marked"
    # a region not asked for plaster, though it has low cells, is left unmarked
    others = [n for n in rows if n not in asked and n.low > 0]
    for n in others:
        assert not (marked & _cells_as_pixels(n.mask, scale)).any()
    # the outline follows the region's cells: dark pixels on its edge, none across its inside
    n = asked[0]
    region = _cells_as_pixels(n.mask, scale)
    dark = (rgb < 60).all(axis=2)
    ys, xs = np.nonzero(region)
    assert dark[ys.min(), xs.min() : xs.max() + 1].mean() > 0.9, "its top edge is drawn"


def test_each_regions_label_is_large_and_sits_on_its_low_cells(tiles):
    sim, rows = tiles
    em, scale = sim.elevation_map(), 2
    n = max(material.asked(rows), key=lambda n: n.missing)
    png = report.needs_figure(sim, [n], scale=scale)  # one region, one label
    rgb, height = _map_pixels(png, em.shape, scale)
    white = (rgb > 250).all(axis=2)  # the muted map is never pure white: only the label's box is
    ys, xs = np.nonzero(white)
    assert len(ys), "a white-boxed label"
    assert ys.max() - ys.min() > 0.05 * height, "two lines of type over 2 % of the picture's height each"
    low = np.nonzero(_cells_as_pixels(report.low_cells(em, sim.target_height, n), scale))
    cy, cx = low[0].mean(), low[1].mean()
    assert ys.min() <= cy <= ys.max() and xs.min() <= cx <= xs.max(), "at the centre of its low cells"
    assert xs.max() - xs.min() < rgb.shape[1] / 2, "one label, not a banner"


def test_nothing_asked_draws_the_wall_without_marks(tiles):
    sim, rows = tiles
    em = sim.elevation_map()
    quiet = [n for n in rows if n not in material.asked(rows)]
    rgb, _ = _map_pixels(report.needs_figure(sim, quiet, scale=1), em.shape, 1)
    assert not _orange(rgb).any()


@pytest.fixture(scope="module")
def topped_up():
    """A 1.6 m x 1.0 m wall trowelled by strips with the operator's top-ups, few actions."""
    scene = scenarios.hand_applied(4, work_width=1.6, work_height=1.0, resolution=0.006)
    plan = wall.station_plan(scene.work_area)
    run = wall.trowel_wall(scene, plan, "strips", seed=3, top_ups=True, snapshots=True, actions_per_m2=3.0)
    assert run.top_up_pictures, "a pause asked for plaster"
    return scene, plan, run


def test_the_wall_report_opens_with_what_was_done_and_how_well(tmp_path, topped_up):
    scene, plan, run = topped_up
    wall.write_report(tmp_path, scene, plan, [run], pictures=False, title="w")
    text = (tmp_path / "report.md").read_text()
    lines = [line for line in text.splitlines() if line.strip()]
    assert lines[0] == "# w"
    assert lines[1].startswith(
        f"strips trowelled the wall at {len(plan.stations)} stations with the operator's top-ups"
    )
    m = run.regions["reachable"].metrics
    assert lines[2].startswith(f"- **strips**: {m.completed_area:.1%} completed, RMSE {m.rmse * 1e3:.2f} mm")
    assert f"{run.actions} actions of {run.budget}" in lines[2]
    assert f"the operator added {run.ledger.added * 1e6:.0f} cm³" in lines[2]
    # the reasoning behind the count after the results, in sentences one reads
    table, counted = text.index("| planner |"), text.index("## How the stations were counted")
    assert table < counted
    section = text[counted:].split("\n\n")[1]
    assert f"The plan has {len(plan.stations)} stations" in section and "packing bound" in section
    sentences = [s for s in re.split(r"(?<=[.;])\s+", section) if s]
    assert len(sentences) >= 4 and max(map(len, sentences)) < 200, sentences


def test_the_top_up_picture_is_a_sensible_size(topped_up):
    _, _, run = topped_up
    when, png = run.top_up_pictures[0]
    image = Image.open(io.BytesIO(png))
    assert when == "start" and max(image.size) <= 2 * report.NEEDS_PICTURE_PX
    assert len(png) < 1_000_000
