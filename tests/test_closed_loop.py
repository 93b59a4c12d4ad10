"""The closed loop for the real world: fusion, online calibration, the stop rule."""

import numpy as np
import pytest

import plastr
from plastr import InvalidTypeError, InvalidValueError, Loop
from plastr.real.world import KINECT_NFOV, LEGACY_DEFAULT

SCENE = plastr.scenarios.builtin(1, "margin")
#: the world's camera in the Azure Kinect's binned narrow mode (NFOV_2X2BINNED, 320 x 288:
#: the default KINECT_NFOV at half the pixels each way, a third of the time to render and
#: ingest), for the tests of the loop's rules and readings, which do not hang on the
#: camera's resolution (the maps' load against the model's: 0.087 of its error binned, 0.11
#: with the default camera); the fusion's averaging of the noise keeps the default camera
K = KINECT_NFOV
BINNED = plastr.sensing.CameraModel(
    K.fx / 2, K.fy / 2, (K.cx + 0.5) / 2 - 0.5, (K.cy + 0.5) / 2 - 0.5, K.width // 2, K.height // 2, K.distortion
)


class Idle:
    """A planner whose every sweep misses the work area (a corner of the map)."""

    name = "idle"

    def plan(self, sim):
        return plastr.Sweep((0.0, 0.0), (0.003, 0.0))


def test_loop_parts_and_checks():
    assert Loop().parts == "fusion+calibrate+stop+finish+camera" and Loop.plain().parts == "plain"
    assert Loop.of("stop+fusion") == Loop(calibrate=False, finish=False, buffer=False, camera=False)
    assert Loop.of("plain") == Loop.plain()
    for bad in ("", "fusion+dance", "all"):
        with pytest.raises(InvalidValueError, match="loop parts must be"):
            Loop.of(bad)
    with pytest.raises(InvalidTypeError, match="loop parts must be text"):
        Loop.of(Loop())
    with pytest.raises(InvalidTypeError, match="fusion must be a bool"):
        Loop(fusion=1)
    with pytest.raises(InvalidValueError, match="calibration_window must be at least 1, got 0"):
        Loop(calibration_window=0)
    with pytest.raises(InvalidValueError, match="would never calibrate"):
        Loop(calibration_min_pairs=20)
    with pytest.raises(InvalidValueError, match="stop_gain must lie in"):
        Loop(stop_gain=-1)
    with pytest.raises(InvalidValueError, match="camera_sigma must be positive"):
        plastr.run_closed_loop(SCENE, plastr.Strips(), actions=1, loop=Loop(camera_sigma=0.0))
    with pytest.raises(InvalidTypeError, match="loop must be a plastr.Loop"):
        plastr.run_closed_loop(SCENE, plastr.Strips(), actions=1, loop="plain")


def test_fusion_averages_the_noise_of_untouched_cells_down():
    # the camera's noise, without the default world's tilt (an error no averaging removes)
    world = plastr.World(SCENE, seed=4, camera_tilt=0.0)
    ep = plastr.run_closed_loop(SCENE, plastr.Strips(), actions=4, world=world, loop=Loop.of("fusion"))
    untouched = ep.simulator.work_cells.copy()
    for s in ep.sweeps:
        untouched &= ~ep.simulator.footprint(s.start, s.goal)
    # grow by the fusion's margin: the cells next to a sweep count as touched
    assert untouched.sum() > 1000
    fused = (ep.simulator.elevation - world.elevation)[untouched]
    raw = (world.measure().data - world.elevation)[untouched]
    # five measurements averaged: about 1/√5 of one measurement's error
    assert np.sqrt(np.mean(fused**2)) < 0.6 * np.sqrt(np.mean(raw**2))


def test_fusion_objects_check_their_input():
    f = plastr._core.Fusion(SCENE.elevation_map, 0.0005, 0.002)
    np.testing.assert_array_equal(f.estimate().data, SCENE.elevation_map.data)
    assert f.variance.shape == SCENE.elevation_map.shape and np.all(f.variance == 0.0005**2)
    small = plastr.ElevationMap(np.zeros((3, 3)), 0.003)
    with pytest.raises(plastr.sensing.SensingError, match="does not fit the estimate"):
        f.correct(small)
    with pytest.raises(plastr.sensing.SensingError, match="footprint of 9 cells"):
        f.predict(SCENE.elevation_map, np.zeros((3, 3), bool))
    with pytest.raises(InvalidValueError, match="model_sigma must be positive"):
        plastr._core.Fusion(SCENE.elevation_map, 0.0005, -1.0)


def test_the_stop_rule_ends_an_episode_and_says_when():
    plain = plastr.run_closed_loop(SCENE, plastr.Strips(), actions=2, seed=2, camera=BINNED, loop=Loop.plain())
    assert plain.actions_used == 2 and len(plain.metrics) == 3
    # a sweep that gains nothing (it misses the work area) is never worth it: the
    # episode ends before it and says why; the wall stays as it was
    never = plastr.run_closed_loop(SCENE, Idle(), actions=2, seed=2, camera=BINNED, loop=Loop())
    assert plain.ended == "actions" and never.ended.startswith("stop rule: the planned sweep's expected gain")
    assert never.actions_used == 0 and never.sweeps == [] and len(never.metrics) == 3
    assert never.metrics[-1].as_dict() == never.metrics[0].as_dict()
    # no bar at all: every action is used
    always = plastr.run_closed_loop(
        SCENE, plastr.Strips(), actions=2, seed=2, camera=BINNED, loop=Loop(stop_gain=0.0, calibrate=False)
    )
    assert always.actions_used == 2


def test_online_calibration_moves_the_model_and_is_deterministic():
    # a refit after every sweep: the second sweep is planned under the first refit
    loop = Loop(calibration_min_pairs=1, calibration_evaluations=6, stop=False)
    quick = dict(samples=16, children=8, iterations=2)  # a short elite search: the loop is under test
    a = plastr.run_closed_loop(
        SCENE, plastr.planner("plastr", seed=1, **quick), actions=2, seed=5, camera=BINNED, loop=loop
    )
    assert not a.simulator.model.is_nominal
    b = plastr.run_closed_loop(
        SCENE, plastr.planner("plastr", seed=1, **quick), actions=2, seed=5, camera=BINNED, loop=loop
    )
    assert a.sweeps == b.sweeps and a.simulator.model == b.simulator.model
    assert [m.as_dict() for m in a.metrics] == [m.as_dict() for m in b.metrics]
    # the same loop without the part: the one sweep it would have refitted after leaves the model as it was
    fixed = plastr.run_closed_loop(
        SCENE, plastr.Strips(), actions=1, seed=5, camera=BINNED, loop=loop.replace(calibrate=False)
    )
    assert fixed.simulator.model.is_nominal
    # the refit keeps the start's per-cell spreads unless told to read them off too
    assert not a.simulator.model.is_random and not Loop().calibration_spreads
    spread = loop.replace(calibration_spreads=True)
    c = plastr.run_closed_loop(SCENE, plastr.Strips(), actions=1, seed=5, camera=BINNED, loop=spread)
    assert c.simulator.model.is_random and c.simulator.model.finish_spread > 0.0


def test_the_real_world_experiment_records_its_loop(tmp_path):
    out = tmp_path / "real"
    common = dict(scenarios="margin", count=1, actions=2, workers=1, progress=False, pictures=False)
    exp = plastr.run_experiment(out, world="real", loop="stop+fusion", planners="strips", **common)
    assert exp.records[0].loop == "plain", "strips runs in the loop it was made for, the paper's"
    assert exp.records[0].actions_used == 2
    with pytest.raises(plastr.ExperimentError, match="holds an experiment with the loop 'fusion\\+stop'"):
        plastr.run_experiment(out, world="real", loop="plain", planners="strips", **common)
    with pytest.raises(InvalidValueError, match="loop parts must be"):
        plastr.run_experiment(tmp_path / "x", world="real", loop="nope", planners="strips", **common)
    with pytest.raises(InvalidValueError, match="loop parts must be"):
        plastr.run_experiment(tmp_path / "x", world="real", paper_loop="nope", planners="strips", **common)


def test_the_finish_part_gives_the_project_planner_the_completed_tolerance_only():
    from plastr.real.closed_loop import finishing

    mine = plastr.Elites(seed=5, threads=1, off=["refine"])
    made = finishing(mine, Loop())
    assert made is not mine and mine.finish_tolerance == 0.0, "the caller's planner is left as it is"
    assert made.finish_tolerance == plastr.COMPLETED_TOLERANCE and made.finish_sigma == Loop().camera_sigma
    assert (made.seed, made.off, made.samples, made.threads) == (5, ["refine"], mine.samples, 1)
    assert finishing(mine, Loop.plain()) is mine and finishing(mine, Loop(finish=False)) is mine
    own = plastr.Elites(finish_tolerance=0.001)
    assert finishing(own, Loop()) is own, "a tolerance the caller set stands"
    for other in ("strips", "plastr-greedy"):
        p = plastr.planner(other)
        assert finishing(p, Loop()) is p, "the baselines and PI2 plan with the paper's cost"


def test_every_planner_runs_in_the_loop_it_was_made_for():
    from plastr.experiments.records import Settings

    s = Settings(world="real")
    made = {n: s.loop_for(n) for n in plastr.PLANNERS}
    assert made == {
        **{n: "plain" for n in ("random", "high-to-low", "strips", "plastr-greedy", "plastr-strips", "plastr-random")},
        "plastr": "fusion+calibrate+stop+finish+camera",
    }
    assert s.loop_for("plastr-no-refine") == "fusion+calibrate+stop+finish+camera"
    assert Settings(world="real", loop="stop", paper_loop="fusion").loop_for("strips") == "fusion"
    assert Settings(world="real", loop="stop").loop_for("plastr") == "stop"
    assert all(Settings().loop_for(n) == "plain" for n in plastr.PLANNERS), "the sim world has no loop"
    with pytest.raises(InvalidValueError, match="unknown planner"):
        s.loop_for("nope")


def test_an_old_folder_with_one_loop_for_all_resumes_as_it_ran(tmp_path):
    import json

    from plastr.experiments.records import EPISODES, load_records

    out = tmp_path / "old"
    # an older plastr's world: the default then, which a folder with no world spec ran in
    common = dict(scenarios="margin", count=1, actions=1, workers=1, progress=False, pictures=False, world="real")
    common["world_spec"] = plastr.WorldSpec(LEGACY_DEFAULT)
    plastr.run_experiment(out, loop="stop", paper_loop="stop", planners="strips", **common)
    # as an older plastr wrote it: one loop, no paper_loop, records without the new keys
    doc = json.loads((out / "experiment.json").read_text())
    del doc["paper_loop"], doc["world_spec"]
    (out / "experiment.json").write_text(json.dumps(doc))
    lines = [json.loads(x) for x in (out / EPISODES).read_text().splitlines()]
    for line in lines:
        del line["world_spec"], line["measured_metrics"]
    (out / EPISODES).write_text("".join(json.dumps(x) + "\n" for x in lines))
    exp = plastr.run_experiment(out, loop="stop", planners="strips,random", **common)
    assert exp.ran == 1 and [r.loop for r in exp.records] == ["stop", "stop"], "random joins strips' loop"
    assert exp.settings.paper_loop == "stop" and len(load_records(out)) == 2
    # asked for another paper loop, it is another experiment
    with pytest.raises(plastr.ExperimentError, match="the paper's planners' loop 'stop', not 'plain'"):
        plastr.run_experiment(out, loop="stop", paper_loop="plain", planners="strips", **common)


def test_the_loop_reads_the_trowels_load_off_the_measured_maps():
    # strips in the default world (its fills fail, its blade drops load where a sweep
    # ends): the world's true load after each sweep against the loop's belief of it
    def run(loop, actions):
        world = plastr.World(SCENE, seed=3, camera=BINNED)
        truth = []
        sweep = world.sweep

        def counted(start, goal):
            r = sweep(start, goal)
            truth.append(world.ledger().buffer)
            return r

        world.sweep = counted
        ep = plastr.real.closed_loop.closed_loop(world, plastr.Strips(), actions, loop=loop)
        return ep, np.array(truth)

    read, truth = run(Loop.of("buffer"), 4)
    # off by default since issue 46 (it cost completed area with the stop rule on)
    assert not Loop().buffer and not Loop.plain().buffer and len(read.loads) == read.actions_used == 4
    believed = np.array([lo.believed for lo in read.loads])
    predicted = np.array([lo.predicted for lo in read.loads])
    assert np.all(believed >= 0.0) and not np.allclose(believed, predicted)
    # the model alone, from the load it last believed, errs more than the maps' reading
    # (0.55-0.67 of it on seeds 3-4 in the default world since 0.4.0)
    assert np.abs(believed - truth).sum() < 0.7 * np.abs(predicted - truth).sum(), (believed, predicted, truth)
    # without the part the loop plans with the model's open-loop load, as the paper's
    open_loop, _ = run(Loop.plain(), 2)
    assert len(open_loop.loads) == 2 and all(lo.believed == lo.predicted for lo in open_loop.loads)
    assert plastr.run_episode(SCENE, plastr.Strips(), actions=1).loads is None
    sim = plastr.Simulator(SCENE)
    r = sim.sweep((0.3, 0.3), (0.9, 0.3))
    with pytest.raises(plastr.InvalidTypeError, match="held"):
        plastr._core.measured_buffer(sim, r, SCENE.elevation_map, SCENE.elevation_map, SCENE.elevation_map, "x")
    other = plastr.scenarios.builtin(0, "paper").elevation_map
    with pytest.raises(plastr.sensing.SensingError, match="the map after .* is not on the simulator.s grid"):
        plastr._core.measured_buffer(sim, r, SCENE.elevation_map, SCENE.elevation_map, other, 0.0)
    with pytest.raises(plastr.InvalidTypeError, match="result must be a plastr.SweepResult"):
        plastr._core.measured_buffer(sim, None, SCENE.elevation_map, SCENE.elevation_map, SCENE.elevation_map, 0.0)


def test_the_loop_reports_each_raw_measurement_against_the_target_it_planned_with():
    ep = plastr.run_closed_loop(SCENE, plastr.Strips(), actions=3, seed=6, camera=BINNED, loop=Loop.of("fusion"))
    got = ep.measured_metrics
    assert got is not None and len(got) == len(ep.metrics) == 4
    # the initial one, by hand: the first measurement of the same world is the map planned on
    first = plastr.World(SCENE, seed=6, camera=BINNED).measure()
    gauge = plastr.Simulator(plastr.Scene(first, SCENE.work_area, SCENE.trowel, SCENE.nu))
    assert got[0].as_dict() == gauge.metrics().as_dict()
    for m, t in zip(got, ep.metrics):
        assert m.trowel_distance == pytest.approx(t.trowel_distance)
    # the camera's noise is in them: they are not the true state
    assert [m.rmse for m in got] != [m.rmse for m in ep.metrics]
    assert got[-1].completed_area > got[0].completed_area
    # a loop that stops at once: the first measurement stands for every action
    never = plastr.run_closed_loop(SCENE, Idle(), actions=2, seed=6, camera=BINNED, loop=Loop())
    assert never.actions_used == 0 and [m.as_dict() for m in never.measured_metrics] == [got[0].as_dict()] * 3
    assert plastr.run_episode(SCENE, plastr.Strips(), actions=1).measured_metrics is None


def test_records_and_tables_carry_the_measured_metrics(tmp_path):
    from plastr.experiments.records import Record, load_records

    common = dict(scenarios="margin", count=1, planners="strips", actions=2, workers=1, progress=False)
    exp = plastr.run_experiment(tmp_path / "r", world="real", pictures=False, **common)
    rec = exp.records[0]
    assert rec.measured_metrics is not None and len(rec.measured_metrics) == 3
    assert load_records(tmp_path / "r")[0] == rec and rec.measured_final == rec.measured_metrics[-1]
    head, _, row = (tmp_path / "r" / "table.md").read_text().splitlines()
    cells = [c.strip() for c in row.split("|")[1:-1]]
    assert "measured" in head and "Actions used" in head and cells[-1] == "plain"
    assert cells[2] == f"{rec.measured_final.completed_area:.3f} ± 0.000"
    assert cells[5] == f"{rec.measured_final.rmse * 1e3:.3f} ± 0.000" and cells[7] == f"{rec.actions_used:.1f}"
    # an older record has none, and says so by leaving the key out
    old = rec.to_json()
    del old["measured_metrics"]
    assert Record.from_json(old).measured_metrics is None
    sim = plastr.run_experiment(tmp_path / "s", pictures=False, **common).records[0]
    assert sim.measured_metrics is None and "measured_metrics" not in sim.to_json()
    assert "measured" not in (tmp_path / "s" / "table.md").read_text()


def test_the_stop_rule_weighs_the_model_s_promise_by_what_the_last_sweeps_realised():
    from plastr.real.closed_loop import Belief, Gain

    world = plastr.World(SCENE, seed=3, camera=BINNED)
    b = Belief(world.measure(), SCENE, Loop(calibrate=False))
    assert b.efficiency == 1.0 and b.stopped is None
    sweep = plastr.Strips().plan(b.sim)
    gain, cells = b.expected_gain(sweep)
    assert gain > 0 and cells == int(b.sim.footprint(sweep.start, sweep.goal).sum())
    prior = b.before(sweep)
    world.sweep(sweep.start, sweep.goal)
    b.update(sweep, prior, world.measure())
    (g,) = b.gains
    assert g.predicted == pytest.approx(gain) and g.realized != g.predicted
    assert b.efficiency == pytest.approx(min(max(g.realized / g.predicted, 0.0), 1.0))
    # a window of sweeps that realised half their promise, then none of it
    b.gains = [Gain(2.0, 1.0), Gain(2.0, 1.0)]
    assert b.efficiency == pytest.approx(0.5)
    b.gains = [Gain(1.0, -1.0)] * 3
    assert b.efficiency == 0.0
    why = b.stop(plastr.Strips().plan(b.sim))
    assert why is not None and why == b.stopped and "0.00 of the" in why
