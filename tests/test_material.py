"""Plaster no sweep can make or unmake (plastr.real.material): the regions' balance against the
target, the operator's top-ups, the blade emptied into the bucket, and the whole wall's
run with both (plastr.wall.by_station.trowel_wall(top_ups=, recover=))."""

from __future__ import annotations

import json

import numpy as np
import pytest

import plastr
from plastr import scenarios
from plastr.errors import DeviceError, ExperimentError, InvalidTypeError, InvalidValueError
from plastr.experiments.report import needs_figure
from plastr.real import material
from plastr.wall import building
from plastr.wall import by_station as wall

pytestmark = pytest.mark.xdist_group("material")


@pytest.fixture(scope="module")
def scene():
    return scenarios.builtin(2, "margin")


def test_the_balance_is_the_deviation_from_the_target_split_in_two(scene):
    sim = plastr.Simulator(scene)
    cells = sim.work_cells
    below, above = sim.balance_in(cells)
    assert below > 0 and above > 0
    # what the cells hold over the plane, net, is their volume less the plane's
    area = scene.elevation_map.resolution**2
    net = sim.volume_in(cells) - sim.target_height * cells.sum() * area
    assert above - below == pytest.approx(net, rel=1e-9)
    # eq. 3 leaves the work area nu over its target
    assert above - below == pytest.approx(scene.nu, rel=1e-6)
    low, high = sim.balance_in(cells, plastr.COMPLETED_TOLERANCE)
    assert 0 <= low < below and 0 <= high < above
    for bad, says in (((np.ones((2, 2), bool), 0.0), "mask"), ((cells, -1e-3), "tolerance")):
        with pytest.raises(ValueError, match=says):
            sim.balance_in(*bad)


def test_a_region_lacks_what_its_low_cells_and_its_share_of_nu_need_and_no_more(scene):
    sim = plastr.Simulator(scene)
    regions = material.tiles(sim, 0.2)
    assert set(regions) >= {"A1", "B1", "A2"}, sorted(regions)
    union = np.zeros(sim.elevation.shape, bool)
    for m in regions.values():
        assert not (union & m).any(), "the tiles do not overlap"
        union |= m
    assert np.array_equal(union, sim.work_cells), "and cover the work area"
    rows = material.needs(sim, regions)
    area = sim.work_cells.sum() * scene.elevation_map.resolution**2
    assert sum(n.allowance for n in rows) == pytest.approx(material.LOSS_ALLOWANCE * area, rel=1e-9)
    assert material.LOSS_ALLOWANCE * 0.6 == pytest.approx(1e-4, rel=1e-3), "the paper's nu per its 0.6 m2"
    assert sum(n.spare for n in rows) == pytest.approx(scene.nu, rel=1e-6)
    for n in rows:
        assert 0 <= n.missing <= n.below
        assert n.missing == 0 or (n.low > 0 and n.spare < n.allowance)
        assert n.surplus == 0 or (n.high > 0 and n.spare > n.allowance)
        assert not (n.missing > 0 and n.surplus > 0)
        doc = n.to_json()
        assert doc["units"] == "cm3" and doc["missing"] == pytest.approx(n.missing * 1e6)
    assert any(n.missing > 0 for n in rows) and any(n.surplus > 0 for n in rows), "a hand-applied wall has both"
    assert material.asked(rows) == [n for n in rows if n.missing >= material.MIN_TOP_UP]
    text = material.table(rows)
    assert text.count("\n") == len(rows) + 2 and "missing cm³" in text
    png = needs_figure(sim, rows)
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(InvalidValueError, match="region 'x'"):
        material.needs(sim, {"x": np.zeros(sim.elevation.shape, bool)})
    with pytest.raises(InvalidValueError, match="size"):
        material.tiles(sim, 0.0)
    with pytest.raises(InvalidTypeError, match="sim"):
        material.needs(scene, regions)


def test_a_top_up_lands_on_the_low_cells_asked_and_the_ledger_counts_it(scene):
    sim = plastr.Simulator(scene)
    n = max(material.needs(sim, material.tiles(sim, 0.2)), key=lambda n: n.missing)
    before, total = sim.elevation.copy(), sim.ledger().total
    added = material.SimulatedOperator(lambda m, v: sim.top_up(m, v, seed=5)).top_up([n])
    assert added == {n.name: pytest.approx(n.missing, rel=1e-9)}
    assert sim.ledger().total == pytest.approx(total + n.missing, rel=1e-12)
    rose = sim.elevation > before
    assert rose.any() and not (rose & ~n.mask).any(), "only the region's cells"
    assert (before[rose] < sim.target_height).all(), "and only its low ones"
    # the same seed lays it the same way; no spread lays each cell's deficit's share
    again = plastr.Simulator(scene)
    again.top_up(n.mask, n.missing, seed=5)
    assert np.array_equal(again.elevation, sim.elevation)
    exact = plastr.Simulator(scene)
    exact.top_up(n.mask, n.missing, spread=0.0)
    gain = exact.elevation - before
    low = n.mask & (before < sim.target_height)
    share = (sim.target_height - before[low]) / (sim.target_height - before[low]).sum()
    assert gain[low] == pytest.approx(share * n.missing / scene.elevation_map.resolution**2, rel=1e-9)
    for kwargs, says in (
        (dict(volume=-1e-6), "top-up volume"),
        (dict(volume=1e-6, spread=9.0), "top-up spread"),
        (dict(volume=float("nan")), "top-up volume"),
    ):
        with pytest.raises(ValueError, match=says):
            sim.top_up(n.mask, **kwargs)
    with pytest.raises(ValueError, match="below the target"):
        sim.top_up(sim.elevation > 1.0, 1e-6)  # no cell at all


def test_the_blade_empties_into_the_bucket(scene):
    sim = plastr.Simulator(scene)
    x0, y0, x1, y1 = scene.work_area
    sim.sweep((x0 + 0.05, (y0 + y1) / 2), (x1 - 0.05, (y0 + y1) / 2))
    load = sim.ledger().buffer
    assert load > 0
    assert sim.empty_blade() == pytest.approx(load, rel=1e-12)
    assert sim.ledger().buffer == 0 and sim.empty_blade() == 0


def test_the_blade_is_due_for_the_bucket_only_with_a_load_worth_it_where_the_area_can_spare_it(scene):
    """The one rule the robot loop and the wall's simulation share (Simulator.empties_blade)."""
    x0, y0, x1, y1 = scene.work_area
    rows = {}
    for nu in (6e-4, 1e-5):  # a target far below the plaster's mean, and one just under it
        sim = plastr.Simulator(plastr.Scene(scene.elevation_map, scene.work_area, scene.trowel, nu))
        assert not sim.empties_blade(sim.work_cells), "an empty blade is not worth a trip"
        sim.sweep((x0 + 0.05, (y0 + y1) / 2), (x1 - 0.05, (y0 + y1) / 2))
        assert sim.ledger().buffer >= material.MIN_RECOVERY
        (need,) = material.needs(sim, {"area": sim.work_cells})
        rows[nu] = (sim.empties_blade(sim.work_cells), need)
    (due, rich), (kept, poor) = rows[6e-4], rows[1e-5]
    assert due and rich.spare >= rich.allowance, "spare beyond the allowance without the load: emptied"
    assert not kept and poor.spare < poor.allowance, "an area that needs what it holds keeps the load"
    assert material.allowance(plastr.scenarios.FAMILY_AREA) == pytest.approx(plastr._core.DEFAULT_NU, rel=1e-12)
    with pytest.raises(ValueError, match="mask"):
        sim.empties_blade(np.ones((2, 2), bool))
    with pytest.raises(ValueError, match="area"):
        material.allowance(-1.0)


def test_the_world_tops_up_and_empties_as_its_operator_would(scene):
    w = plastr.World(scene, seed=3)
    sim = plastr.Simulator(scene)
    n = max(material.needs(sim, material.tiles(sim, 0.2)), key=lambda n: n.missing)
    held = w.ledger().total
    assert w.top_up(n.mask, n.missing) == pytest.approx(n.missing, rel=1e-9)
    assert w.ledger().total == pytest.approx(held + n.missing, rel=1e-12)
    x0, y0, x1, y1 = scene.work_area
    w.sweep((x0 + 0.05, (y0 + y1) / 2), (x1 - 0.05, (y0 + y1) / 2))
    load = w.ledger().buffer
    assert w.empty_blade() == pytest.approx(load) and w.ledger().buffer == 0
    # a second top-up draws its own spread
    a = plastr.World(scene, seed=3)
    a.top_up(n.mask, n.missing)
    b = a.elevation.copy()
    a.top_up(n.mask, n.missing)
    assert not np.allclose(a.elevation - b, b - scene.elevation_map.data)


def test_a_person_asked_to_top_up(scene):
    sim = plastr.Simulator(scene)
    ask = material.asked(material.needs(sim, material.tiles(sim, 0.2)))
    assert ask
    told = []
    person = material.ManualOperator(ask=lambda q: "", tell=told.append, picture="need.png")
    assert person.top_up(ask) == {n.name: n.missing for n in ask}
    assert "need.png" in told[0] and ask[0].name in told[0]
    assert material.ManualOperator(ask=lambda q: "skip", tell=told.append).top_up(ask) == {n.name: 0.0 for n in ask}
    assert isinstance(person, material.Operator)

    def closed(q):
        raise EOFError

    with pytest.raises(DeviceError, match="no one to ask"):
        material.ManualOperator(ask=closed, tell=told.append).top_up(ask)
    # the blade scraped into the bucket: what the run believes it held, or nothing if left on
    assert person.empty_blade(20e-6) == 20e-6 and "20 cm³" in told[-1]
    assert material.ManualOperator(ask=lambda q: "skip", tell=told.append).empty_blade(20e-6) == 0.0
    with pytest.raises(DeviceError, match="without --recover"):
        material.ManualOperator(ask=closed, tell=told.append).empty_blade(20e-6)
    with pytest.raises(InvalidValueError, match="no blade to empty"):
        material.SimulatedOperator(lambda m, v: v).empty_blade(20e-6)


@pytest.fixture(scope="module")
def small():
    scene = scenarios.hand_applied(4, work_width=1.6, work_height=1.2, resolution=0.006)
    return scene, wall.station_plan(scene.work_area)


def test_a_wall_with_top_ups_and_recovery_completes_more_and_the_ledger_balances(small):
    scene, plan = small
    parts = wall.station_regions(plastr.Simulator(scene), plan)
    assert sorted(parts) == list(range(plan.count))
    union = sum(m.astype(int) for m in parts.values())
    assert union.max() == 1, "a cell belongs to one station's region"
    # strips at 10 actions/m² (the planner and the scale are not the point): its loads are
    # worth a trip to the bucket, so the recovery runs too
    plain = wall.trowel_wall(scene, plan, "strips", seed=3, actions_per_m2=10.0)
    assert plain.ledger.added == 0 and plain.ledger.recovered == 0 and plain.top_ups == []
    full = wall.trowel_wall(scene, plan, "strips", seed=3, actions_per_m2=10.0, top_ups=True, recover=True)
    assert full.top_ups[0]["when"] == "start" and full.ledger.added > 0
    assert full.ledger.added * 1e6 == pytest.approx(sum(sum(p["added_cm3"].values()) for p in full.top_ups))
    assert abs(full.ledger.balance) < 1e-9 * full.ledger.initial, full.ledger
    assert full.emptied > 0 and full.ledger.recovered > 0
    assert full.seconds["top_ups"] > 0 and full.seconds["bucket"] == full.time_model.bucket * full.emptied
    done = lambda r: r.regions["reachable"].metrics.completed_area  # noqa: E731
    assert done(full) > done(plain)
    doc = full.to_json()
    assert doc["ledger"]["added"] == pytest.approx(full.ledger.added * 1e6) and doc["top_ups"] == full.top_ups
    # what is left at the end, per station: less missing than without the operator
    assert len(full.left) == len(plain.left) == plan.count
    assert sum(n["missing"] for n in full.left) < sum(n["missing"] for n in plain.left)


def test_in_the_simulated_real_world_the_operator_is_told_from_the_stations_cameras(small):
    scene, plan = small
    r = wall.trowel_wall(
        scene, plan, "strips", seed=1, world=plastr.WorldSpec("vertical-table-i"), actions_per_m2=2.0,
        top_ups=True, recover=True,
    )  # fmt: skip
    start = r.top_ups[0]
    assert start["when"] == "start" and sum(start["added_cm3"].values()) > 0
    # told from each station's own scan: what the regions lack as measured, near what they lack
    sim = plastr.Simulator(scene)
    parts = wall.station_regions(sim, plan)
    truth = {
        n.name: n for n in material.needs(sim, {f"station {plan.order.index(k) + 1}": m for k, m in parts.items()})
    }
    seen = {n["name"]: n for n in start["needs"]}
    assert seen.keys() == truth.keys()
    assert any(seen[k]["below"] != pytest.approx(truth[k].below * 1e6, rel=1e-6) for k in seen), "measured"
    for k in seen:
        assert seen[k]["below"] == pytest.approx(truth[k].below * 1e6, rel=0.5), k
    assert r.ledger.recovered > 0 and r.emptied > 0, "each visit's load goes to the bucket"
    assert r.ledger.trowel == 0
    assert abs(r.ledger.balance) < 1e-9 * r.ledger.initial, r.ledger


def test_the_command_line_tops_up_and_reports_it(tmp_path, small, capsys):
    from plastr.cli import main

    scene, _ = small
    scene.save(tmp_path / "w.npz")
    code = main(
        ["wall", "run", "--scenario", str(tmp_path / "w.npz"), "--planners", "strips", "--actions-per-m2", "2"]
        + ["--top-ups", "--recover", "--out", str(tmp_path / "run")]
    )
    assert code == 0
    out = capsys.readouterr().out
    assert "operator (start): added" in out and "added cm³" in out
    run = json.loads((tmp_path / "run" / "wall-strips.json").read_text())
    assert run["ledger"]["added"] > 0 and run["top_ups"][0]["when"] == "start"
    report = (tmp_path / "run" / "report.md").read_text()
    assert "plaster added by the operator (start): station" in report
    assert (tmp_path / "run" / "top-up-strips-start.png").stat().st_size > 0
    # a building study names them in its settings, so a study without them is another
    walls = tmp_path / "walls"
    walls.mkdir()
    scene.save(walls / "w.npz")
    b = building.run_building(tmp_path / "b", walls, ["strips"], actions_per_m2=3.0, workers=1, progress=False,
                              top_ups=True, recover=True)  # fmt: skip
    assert b.records[0]["ledger"]["added"] > 0 and "| strips |" in b.table()
    with pytest.raises(ExperimentError, match="other settings"):
        building.run_building(tmp_path / "b", walls, ["strips"], actions_per_m2=3.0, workers=1, progress=False)
    # the plan says beforehand what each station lacks
    assert main(["wall", "plan", "--scenario", str(tmp_path / "w.npz"), "--out", str(tmp_path / "plan")]) == 0
    said = capsys.readouterr().out
    assert "plaster the stations lack that no sweep can bring" in said and "| station 1 |" in said
    assert (tmp_path / "plan" / "needs.png").stat().st_size > 0
    assert (tmp_path / "plan" / "needs.md").read_text().startswith("| region |")
    # on the robot, each station's run pauses for the blade to be emptied (plastr trowel --recover)
    robot = ["wall", "run", "--scenario", str(tmp_path / "w.npz"), "--planners", "strips", "--robot", "sim"]
    assert main(robot + ["--recover", "--actions-per-m2", "1", "--no-pictures", "--out", str(tmp_path / "robot")]) == 0
    from plastr.robot.trowel import read_run

    stations = sorted((tmp_path / "robot").glob("station-*/run"))
    assert stations and all(read_run(s)["recover"] is True for s in stations)
    with pytest.raises(SystemExit):
        main(["demo", "--top-ups", "--out", str(tmp_path / "d")])
    assert "give --wall too" in capsys.readouterr().err
