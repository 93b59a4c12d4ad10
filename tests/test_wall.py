"""A whole wall station by station (plastr.wall), the building study (plastr.wall.building)
and ``plastr wall`` / ``plastr demo --wall``."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import plastr
from plastr import scenarios
from plastr.cli import main
from plastr.errors import ExperimentError, InvalidTypeError, InvalidValueError
from plastr.wall import building, stations
from plastr.wall import by_station as wall

#: the tests sharing this module's fixtures run on one worker (scripts/test.sh: --dist loadgroup).
#: Not the module's mark: a test's groups are joined into one name (pytest-xdist), and the
#: Ray test's must be "ray" alone to share the worker and the cluster of tests/test_experiment.py's.
shares_small = pytest.mark.xdist_group("wall")


@pytest.fixture(scope="module")
def small():
    """A 1.6 m x 1.2 m hand-applied wall at 6 mm cells and its stations."""
    scene = scenarios.hand_applied(4, work_width=1.6, work_height=1.2, resolution=0.006)
    return scene, wall.station_plan(scene.work_area)


@pytest.fixture(scope="module")
def strips_run(small):
    scene, plan = small
    return wall.trowel_wall(scene, plan, "strips", seed=3, snapshots=True)


@pytest.fixture(scope="module")
def plastr_run(small):
    scene, plan = small
    return wall.trowel_wall(scene, plan, "plastr", seed=5, threads=1)


@shares_small
def test_the_stations_cover_the_wall_and_the_regions_partition_it(small):
    scene, plan = small
    assert plan.count >= 2, "a wall wider than one reach takes several stations"
    sim = plastr.Simulator(scene)
    m = wall.regions(sim, plan)
    assert sim.work_area == scene.work_area, "put back"
    assert m["wall"].all()
    assert np.array_equal(m["reachable"], ~m["stranded"])
    assert np.array_equal(m["reachable"], m["interiors"] | m["bands"])
    assert not (m["interiors"] & m["bands"]).any()
    assert m["bands"].any(), "neighbouring stations overlap in seam bands"
    assert m["stranded"].sum() <= 0.01 * m["wall"].size


@shares_small
def test_a_run_spends_the_budget_per_m2_and_the_ledger_balances(small, strips_run):
    scene, plan = small
    r = strips_run
    shares = [
        max(1, round(wall.ACTIONS_PER_M2 * (s.area[2] - s.area[0]) * (s.area[3] - s.area[1]))) for s in plan.stations
    ]
    assert r.budget == sum(shares)
    assert r.actions == r.budget, "strips never says it is finished: it uses every share"
    assert [v.station for v in r.visits] == list(plan.order), "no budget left for revisits"
    assert all(v.actions == shares[v.station] for v in r.visits)
    assert r.ledger.initial == pytest.approx(plastr.Simulator(scene).ledger().total)
    assert abs(r.ledger.balance) < 1e-9 * max(r.ledger.initial, 1e-9)
    assert r.ledger.lost >= 0 and 0 <= r.ledger.stranded_share < 0.01
    # the one simulator holds the whole wall: the target is the scene's, the seams meet
    assert r.simulator.target_height == scene.target_height
    assert r.distance == pytest.approx(r.simulator.trowel_distance)
    assert len(r.states) == len(r.visits)
    done = r.regions["reachable"].metrics.completed_area
    assert done > plastr.Simulator(scene).metrics().completed_area + 0.1
    doc = r.to_json()
    assert doc["budget"] == r.budget and doc["regions"]["bands"]["area_m2"] > 0
    assert json.loads(json.dumps(doc)) == doc


@shares_small
def test_every_sweep_is_planned_in_its_station_and_lands_within_the_registration_error(small, strips_run):
    scene, plan = small
    tol = 0.005  # the re-registration leaves far less (tests/test_stations.py)
    for v in strips_run.visits:
        x0, y0, x1, y1 = plan.stations[v.station].area
        for sx, sy, gx, gy in v.sweeps:
            for x, y in ((sx, sy), (gx, gy)):
                assert x0 - tol <= x <= x1 + tol and y0 - tol <= y <= y1 + tol, (v.station, x, y)
        assert v.registration.registered


@shares_small
def test_the_same_seed_gives_the_same_wall(small, plastr_run):
    scene, plan = small
    a = plastr_run
    b = wall.trowel_wall(scene, plan, "plastr", seed=5, threads=2)
    assert [v.sweeps for v in a.visits] == [v.sweeps for v in b.visits]
    assert a.regions["reachable"].metrics.as_dict() == b.regions["reachable"].metrics.as_dict()
    # plastr finishes stations early and spends what is left on the ones it has not finished
    assert a.actions <= a.budget
    assert max(sum(v.station == k for v in a.visits) for k in range(plan.count)) <= wall.MAX_VISITS


@shares_small
def test_plastr_travels_far_less_than_strips_for_as_much_of_the_wall(strips_run, plastr_run):
    p = plastr_run
    done = lambda r: r.regions["reachable"].metrics.completed_area  # noqa: E731
    assert done(p) >= done(strips_run) - 0.01
    assert p.distance <= 0.6 * strips_run.distance


def test_the_time_model():
    tm = wall.TimeModel()
    out = (tm.standoff - tm.approach) / tm.standoff_speed + tm.approach / tm.approach_speed
    expected = 2 * (tm.transit + out) + tm.search / tm.contact_speed + 0.5 / tm.stroke_speed + tm.sense
    assert tm.sweep_seconds(0.5) == pytest.approx(expected)
    assert tm.sweep_seconds(1.0) - tm.sweep_seconds(0.5) == pytest.approx(0.5 / tm.stroke_speed)
    base = stations.Base()
    first = tm.move_seconds(base, None, (1.0, 1.0))
    assert first == pytest.approx(base.settle + base.register + tm.sense)
    assert tm.move_seconds(base, (0.0, 1.0), (1.0, 1.5)) == pytest.approx(
        first + 1.0 / base.speed + 0.5 / base.lift_speed
    )
    with pytest.raises(InvalidValueError, match="stroke_speed"):
        wall.TimeModel(stroke_speed=0.0)
    with pytest.raises(InvalidValueError, match="transit"):
        wall.TimeModel(transit=-1.0)
    with pytest.raises(InvalidValueError, match="standoff"):
        wall.TimeModel(standoff=0.01)


@shares_small
def test_minutes_per_m2_add_up(strips_run):
    r = strips_run
    tm = r.time_model
    sweeps = sum(tm.sweep_seconds(math.dist(s[:2], s[2:])) for v in r.visits for s in v.sweeps)
    assert r.seconds["sweeps"] == pytest.approx(sweeps)
    assert r.minutes_per_m2 == pytest.approx(sum(r.seconds.values()) / 60 / r.regions["reachable"].area)


@shares_small
def test_bad_arguments_name_what_is_wrong(small):
    scene, plan = small
    with pytest.raises(InvalidTypeError, match="scene"):
        wall.trowel_wall("wall", plan)
    with pytest.raises(InvalidTypeError, match="plan"):
        wall.trowel_wall(scene, [plan])
    with pytest.raises(InvalidValueError, match="actions_per_m2"):
        wall.trowel_wall(scene, plan, actions_per_m2=0.0)
    with pytest.raises(InvalidTypeError, match="world"):
        wall.trowel_wall(scene, plan, world="real")
    with pytest.raises(ValueError, match="planner"):
        wall.trowel_wall(scene, plan, "no-such-planner")


@shares_small
def test_the_simulated_real_world_path_trowels_each_station_in_its_window(small):
    scene, plan = small
    # the Table-I world, whose camera is where it is told: its survey is then within 1 mm (the
    # default world's camera tilt is common to every station's scan, which no overlap shows)
    world = plastr.WorldSpec("vertical-table-i")
    r = wall.trowel_wall(scene, plan, "strips", seed=1, world=world, actions_per_m2=2.0)
    assert r.actions == r.budget
    # the window's truth was written back into the whole wall: it changed where the stations worked
    assert r.regions["reachable"].metrics.completed_area > plastr.Simulator(scene).metrics().completed_area
    assert r.ledger.lost > 0, "the world's fill falls off"
    assert abs(r.ledger.balance) < 1e-9 * r.ledger.initial, r.ledger
    # the survey: every station's scan merged into one map, whose target the stations plan for
    assert r.survey["covered"] > 0.99
    assert r.survey["rmse_mm"] < 1.0 and abs(r.survey["target_error_mm"]) < 0.5, r.survey


@shares_small
def test_the_report_and_the_command_line(tmp_path, small, strips_run, capsys):
    scene, plan = small
    names = wall.write_report(tmp_path / "r", scene, plan, [strips_run], pictures=True)
    assert {"stations.json", "report.md", "before.png", "after-strips.png"} <= set(names)
    assert (tmp_path / "r" / "strips" / "station-01.png").stat().st_size > 0
    assert "| strips |" in (tmp_path / "r" / "report.md").read_text()
    assert main(["wall", "plan", "--width", "1.6", "--height", "1.2", "--out", str(tmp_path / "p")]) == 0
    held = stations.StationPlan.from_json(json.loads((tmp_path / "p" / "stations.json").read_text()))
    assert held.count == wall.station_plan((0.0, 0.0, 1.6, 1.2)).count
    assert (tmp_path / "p" / "stations.png").exists()
    scene.save(tmp_path / "w.npz")
    code = main(
        ["wall", "run", "--scenario", str(tmp_path / "w.npz"), "--stations", str(tmp_path / "p" / "stations.json")]
        + ["--planners", "strips", "--actions-per-m2", "5", "--no-pictures", "--out", str(tmp_path / "run")]
    )
    assert code == 0
    out = capsys.readouterr().out
    assert "station  1" in out and "min/m²" in out
    run = json.loads((tmp_path / "run" / "wall-strips.json").read_text())
    assert run["budget"] == sum(
        max(1, round(5 * (s.area[2] - s.area[0]) * (s.area[3] - s.area[1]))) for s in held.stations
    )
    assert main(["wall", "run", "--planners", "nope", "--out", str(tmp_path / "x")]) == 2


def test_a_building_study_resumes_and_refuses_other_settings(tmp_path):
    walls = tmp_path / "walls"
    walls.mkdir()
    for i in range(2):
        scenarios.hand_applied(i, work_width=1.2, work_height=1.0, resolution=0.006).save(walls / f"wall-{i}.npz")
    out = tmp_path / "study"
    b = building.run_building(out, walls, ["strips"], actions_per_m2=3.0, workers=1, progress=False)
    assert b.ran == 2 and len(b.records) == 2
    assert (out / building.TABLE).read_text().count("| strips |") == 1
    lines = (out / building.WALLS).read_text().splitlines()
    assert len(lines) == 2
    # a region's metrics are the true ones, named so; a study's lines from before (bare names) give the same
    header = (out / building.CSV).read_text().splitlines()[0].split(",")
    assert "reachable_true_completed_area" in header and "interiors_true_rmse_mm" in header
    old = [json.loads(x) for x in lines]
    for rec in old:
        assert "true_completed_area" in rec["regions"]["reachable"] and "true_metrics" in rec["visits"][0]
        rec["regions"] = {k: {n.removeprefix("true_"): v for n, v in r.items()} for k, r in rec["regions"].items()}
    assert building.csv(old) == (out / building.CSV).read_text()
    again = building.run_building(out, walls, ["strips"], actions_per_m2=3.0, workers=1, progress=False)
    assert again.ran == 0 and again.records == b.records
    with pytest.raises(ExperimentError, match="other settings"):
        building.run_building(out, walls, ["strips"], actions_per_m2=4.0, workers=1, progress=False)
    with pytest.raises(ExperimentError, match="unknown planner"):
        building.run_building(tmp_path / "o", walls, ["nope"], workers=1, progress=False)


@pytest.mark.slow
def test_a_wall_on_the_simulated_robot_goes_station_by_station_and_resumes(tmp_path):
    from plastr.wall import on_robot as wall_robot

    # a wall of two stations, two actions each, with strips (the robot loop, Loop(), is the same
    # for every planner): the robot loop's seams and resume, not the scale or the planner
    scene = scenarios.hand_applied(4, work_width=1.6, work_height=1.0, resolution=0.006)
    plan = wall.station_plan(scene.work_area)
    assert plan.count == 2
    run = dict(scene=scene, planner="strips", actions_per_m2=1.5)
    out = tmp_path / "robot"
    said = []

    def say(line: str) -> None:
        said.append(line)
        # the operator's Ctrl-C during the last station's second action
        if len(said) > 1 and said[-2].startswith(f"station {plan.count}/") and line.startswith("action 1/"):
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        wall_robot.trowel_wall_on_robot(plan, out, "sim", **run, say=say, pictures=False)
    first = (out / wall_robot.WALL_STATE).exists()
    rows = wall_robot.summary(out)["stations"]
    assert all(r["status"] in wall_robot.DONE for r in rows[:-1]), rows
    assert {"measured_completed_area", "true_completed_area"} <= set(rows[0]), "the simulated robot's: both, named so"
    assert rows[-1]["status"] not in wall_robot.DONE
    assert first, "the wall as the finished stations left it is kept"
    said.clear()
    eps = wall_robot.trowel_wall_on_robot(plan, out, "sim", **run, say=said.append, pictures=False)
    assert len(eps) == 1 and any("done before" in s for s in said), said
    assert all(r["status"] in wall_robot.DONE for r in wall_robot.summary(out)["stations"])
    # the wall changed where each station worked, and a rerun refuses other settings
    with np.load(out / wall_robot.WALL_STATE) as saved:
        assert sorted(saved["stations"].tolist()) == list(range(plan.count))
        assert not np.array_equal(saved["elevation"], scene.elevation_map.data)
    # a crash after the stations finished but before the wall was saved: each is rebuilt from its world's log
    with np.load(out / wall_robot.WALL_STATE) as saved:
        whole = saved["elevation"].copy()
    (out / wall_robot.WALL_STATE).unlink()
    assert wall_robot.trowel_wall_on_robot(plan, out, "sim", **run, say=said.append, pictures=False) == []
    with np.load(out / wall_robot.WALL_STATE) as saved:
        np.testing.assert_array_equal(saved["elevation"], whole)
        assert sorted(saved["stations"].tolist()) == list(range(plan.count))
    with pytest.raises(ExperimentError, match="another wall run"):
        wall_robot.trowel_wall_on_robot(plan, out, "sim", **{**run, "actions_per_m2": 5.0}, say=said.append)
    with pytest.raises(ExperimentError, match="cell"):
        wall_robot.trowel_wall_on_robot(plan, tmp_path / "ur", "ur://192.0.2.1", camera="realsense")


def _plain(records):
    """A study's records without the timings, which no two runs share."""
    out = []
    for r in records:
        r = json.loads(json.dumps(r))
        r.pop("seconds"), r.pop("minutes_per_m2")
        for v in r["visits"]:
            v.pop("plan_seconds")
        out.append(r)
    return sorted(out, key=lambda r: (r["wall"], r["planner"]))


@pytest.mark.xdist_group("ray")
def test_a_building_study_on_ray_gives_the_local_results(tmp_path, ray_cluster):
    walls = tmp_path / "walls"
    walls.mkdir()
    scenarios.hand_applied(0, work_width=1.2, work_height=1.0, resolution=0.006).save(walls / "w0.npz")
    # one small wall (one station), two jobs: the executors are under test, not the scale
    run = dict(actions_per_m2=2.0, progress=False)
    local = building.run_building(tmp_path / "local", walls, ["strips", "plastr-no-free_fill"], workers=1, **run)
    on_ray = building.run_building(tmp_path / "ray", walls, ["strips", "plastr-no-free_fill"], executor="ray", **run)
    assert _plain(on_ray.records) == _plain(local.records)
    # the job's planner name keys the records, however the planner spells its own
    assert {r["planner"] for r in local.records} == {"strips", "plastr-no-free_fill"}
    assert (
        building.run_building(tmp_path / "local", walls, ["strips", "plastr-no-free_fill"], workers=1, **run).ran == 0
    )


def test_the_wall_demo(tmp_path, capsys, monkeypatch):
    # the demo's code on a wall of two stations (scripts/demo.sh runs the 3.0 m x 2.5 m one)
    from plastr.cli import wall as wall_cli

    monkeypatch.setattr(wall_cli, "DEMO_WIDTH", 1.6)
    monkeypatch.setattr(wall_cli, "DEMO_HEIGHT", 0.6)
    assert main(["demo", "--wall", "--out", str(tmp_path / "demo")]) == 0
    out = capsys.readouterr().out
    assert "1.6 m x 0.6 m" in out and "| strips |" in out and "| plastr |" in out
    written = {p.name for p in (tmp_path / "demo").iterdir()}
    assert {
        "report.md",
        "stations.json",
        "stations.png",
        "before.png",
        "after-plastr.png",
        "after-strips.png",
    } <= written
    count = len(json.loads((tmp_path / "demo" / "stations.json").read_text())["stations"])
    assert count >= 2 and len(list((tmp_path / "demo" / "plastr").glob("station-*.png"))) >= count


@shares_small
def test_a_plan_for_another_wall_is_refused(small):
    scene, _ = small
    other = wall.station_plan((0.0, 0.0, 1.2, 1.0))
    with pytest.raises(InvalidValueError, match="plan is for the wall"):
        wall.trowel_wall(scene, other)


def test_a_building_study_runs_in_the_workers_asked_for(tmp_path, monkeypatch):
    walls = tmp_path / "walls"
    walls.mkdir()
    scenarios.hand_applied(0, work_width=1.2, work_height=1.0, resolution=0.006).save(walls / "w.npz")
    asked = []
    real = building._run_local

    def spy(jobs, workers, run):
        asked.append(workers)
        return real(jobs, workers, run)

    monkeypatch.setattr(building, "_run_local", spy)
    building.run_building(
        tmp_path / "s", walls, ["strips", "high-to-low"], actions_per_m2=2.0, workers=1, progress=False
    )
    assert asked == [1], "one worker: in this process"
    with pytest.raises(ExperimentError, match="workers must be at least 1"):
        building.run_building(tmp_path / "t", walls, ["strips"], workers=0, progress=False)
    with pytest.raises(InvalidTypeError, match="workers must be an int"):
        building.run_building(tmp_path / "t", walls, ["strips"], workers="2", progress=False)
