"""plastr.real.calibration: pairs from the closed loop, their files, and Table I."""

import json
import pickle

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import plastr
from plastr import InvalidTypeError, InvalidValueError, ScenarioFileError
from plastr.real import calibration as cal

#: the tests that read the module's one recording (its fixture built once, on one worker)
RECORDED = pytest.mark.xdist_group("calibration-recorded")


@pytest.fixture(scope="module")
def recorded():
    scene = plastr.scenarios.builtin(2, "margin")
    world = plastr.World(scene, seed=3)
    return scene, world, plastr.real.closed_loop.record(world, plastr.Strips(), actions=4)


@RECORDED
def test_record_gives_one_pair_per_sweep_with_the_models_buffer(recorded):
    scene, world, pairs = recorded
    assert len(pairs) == 4 and world.sweep_count == 4
    assert all(p.before.shape == scene.elevation_map.shape for p in pairs)
    # each pair's after is the next one's before: one measurement per sweep
    for a, b in zip(pairs, pairs[1:]):
        np.testing.assert_array_equal(a.after.data, b.before.data)
    assert pairs[0].buffer.sum() == 0 and pairs[-1].buffer.sum() > 0
    # the sweeps are the planner's on the measured wall: strips' full-height sweeps
    x0, y0, x1, y1 = scene.work_area
    assert all(p.sweep.length == pytest.approx(y1 - y0) for p in pairs)


@RECORDED
def test_pairs_round_trip_through_their_files(recorded, tmp_path):
    scene, _, pairs = recorded
    paths = cal.save_pairs(pairs, tmp_path / "pairs")
    assert [p.name for p in paths] == [f"pair-{i:05d}.npz" for i in range(4)]
    back = cal.load_pairs(tmp_path / "pairs")
    for a, b in zip(pairs, back):
        np.testing.assert_array_equal(a.before.data, b.before.data)
        np.testing.assert_array_equal(a.after.data, b.after.data)
        np.testing.assert_array_equal(a.buffer, b.buffer)
        assert a.sweep == b.sweep
    assert cal.accuracy(back, scene) == cal.accuracy(pairs, scene)
    # a pair without a buffer (as from a robot bag) loads with buffer None
    z = dict(np.load(paths[0]))
    del z["buffer"]
    np.savez(tmp_path / "pairs" / "pair-99999.npz", **z)
    assert cal.load_pairs(tmp_path / "pairs")[-1].buffer is None


@RECORDED
def test_table_i_separates_model_error_from_camera_noise(recorded):
    scene, _, pairs = recorded
    t = cal.accuracy(pairs, scene)
    # unswept cells differ by the camera's noise (and the spill beyond the blade): the
    # paper's noise row is 0.78 mm, 99 % within ±2 mm
    assert 0.66e-3 < t.noise.rmse < 0.9e-3 and abs(t.noise.mean) < 1e-4 and t.noise.within_2mm > 0.95
    assert t.swept.cells > 0 and t.noise.cells > t.swept.cells
    # the swept cells add the world's effects: well above the noise
    assert t.swept.rmse > 1.5 * t.noise.rmse and 0 < t.swept.within_2mm < t.noise.within_2mm
    assert t.swept.rmse == pytest.approx(np.hypot(t.swept.mean, t.swept.std))
    assert "within ±2 mm" in str(t)
    # a quieter camera: a smaller noise row (both without the default world's camera tilt,
    # which moves what a 1 mm quantum leaves of the noise)
    q_spec = dict(seed=3, camera_tilt=0.0)
    t = cal.accuracy(plastr.real.closed_loop.record(plastr.World(scene, **q_spec), plastr.Strips(), actions=2), scene)
    quiet = plastr.World(scene, noise=0.0002, **q_spec)
    q = cal.accuracy(plastr.real.closed_loop.record(quiet, plastr.Strips(), actions=2), scene)
    assert q.noise.rmse < 0.6 * t.noise.rmse


def test_a_perfect_world_is_predicted_exactly():
    """With the model's own world and a perfect camera, the prediction is the truth."""
    scene = plastr.scenarios.builtin(4, "margin")
    sim = plastr.Simulator(scene)
    pairs = []
    for _ in range(3):
        s = plastr.Strips().plan(sim)
        before, buffer = sim.elevation_map(), sim.buffer
        sim.sweep(s.start, s.goal)
        pairs.append(cal.Pair(before, s, sim.elevation_map(), buffer))
    t = cal.accuracy(pairs, scene)
    assert t.swept.rmse < 1e-12 and t.noise.rmse == 0 and t.swept.within_2mm == 1


@RECORDED
def test_bad_pairs_and_files(recorded, tmp_path):
    scene, _, pairs = recorded
    p = pairs[0]
    small = plastr.ElevationMap(np.zeros((3, 3)), 0.003)
    with pytest.raises(InvalidValueError, match="before and after must share one grid"):
        cal.Pair(p.before, p.sweep, small)
    with pytest.raises(InvalidTypeError, match="sweep must be a plastr.Sweep"):
        cal.Pair(p.before, (0, 0, 1, 1), p.after)
    with pytest.raises(InvalidValueError, match="at least one pair"):
        cal.accuracy([], scene)
    with pytest.raises(InvalidValueError, match="one scene or one per pair, got 1 for 4 pairs"):
        cal.accuracy(pairs, [scene])
    assert cal.accuracy(pairs, [scene] * 4) == cal.accuracy(pairs, scene)
    with pytest.raises(InvalidTypeError, match="world must be a plastr.World"):
        plastr.real.closed_loop.record(scene, plastr.Strips())
    with pytest.raises(ScenarioFileError, match="no pair .npz files"):
        cal.load_pairs(tmp_path)
    (tmp_path / "pair-00000.npz").write_bytes(b"not a zip")
    with pytest.raises(ScenarioFileError, match="not a pair .npz file"):
        cal.load_pairs(tmp_path)
    np.savez(tmp_path / "pair-00000.npz", before=np.zeros((2, 2)))
    with pytest.raises(ScenarioFileError, match="missing 'after'"):
        cal.load_pairs(tmp_path)


def test_observe_takes_the_predicted_buffer():
    sim = plastr.Simulator(plastr.scenarios.builtin(0, "margin"))
    c = sim.copy()
    c.sweep((0.3, 0.2), (0.3, 0.7))
    sim.observe(c.elevation_map(), buffer=c.buffer)
    np.testing.assert_array_equal(sim.buffer, c.buffer)
    np.testing.assert_array_equal(sim.elevation, c.elevation)
    for bad, match in (([1.0], "buffer bins must lie in 16..=16, got 1"), ([-1.0] * 16, "buffer must lie in")):
        with pytest.raises(InvalidValueError, match=match):
            sim.observe(c.elevation_map(), buffer=bad)
    with pytest.raises(InvalidTypeError, match="buffer must be a sequence of real numbers"):
        sim.observe(c.elevation_map(), buffer="x")


points = st.tuples(st.floats(-0.1, 0.5), st.floats(-0.1, 0.4))


@settings(max_examples=60, deadline=None)
@given(
    data=st.integers(0, 2**32 - 1),
    start=points,
    goal=points,
)
def test_a_sweep_changes_only_cells_of_its_footprint(data, start, goal):
    rng = np.random.default_rng(data)
    emap = plastr.ElevationMap(rng.uniform(0.0, 0.01, (80, 100)), 0.004)
    sim = plastr.Simulator(plastr.Scene(emap, trowel=plastr.Trowel(width=0.1)))
    mask = sim.footprint(start, goal)
    assert mask.shape == emap.shape and mask.dtype == bool
    before = sim.elevation
    sim.sweep(start, goal)
    assert not np.any((sim.elevation != before) & ~mask)


def test_footprint_is_the_swept_rectangle():
    sim = plastr.Simulator(plastr.scenarios.builtin(0, "margin"))
    m = sim.footprint((0.3, 0.2), (0.3, 0.7))
    assert m.sum() * 0.003**2 == pytest.approx(0.28 * 0.5, rel=0.01)
    assert not sim.footprint((0.3, 0.2), (0.3, 0.2)).any()
    with pytest.raises(InvalidValueError):
        sim.footprint((np.nan, 0.0), (0.0, 0.0))


def _model_pairs(scene, truth, sweeps):
    """Pairs from the simulator under ``truth`` seen by a perfect camera."""
    sim = plastr.Simulator(scene, model=truth)
    pairs = []
    for _ in range(sweeps):
        s = plastr.Strips().plan(sim)
        before, buffer = sim.elevation_map(), sim.buffer
        sim.sweep(s.start, s.goal)
        pairs.append(cal.Pair(before, s, sim.elevation_map(), buffer))
    return pairs


TRUTH = plastr.Model(b=0.035, capacity=0.6, edge_spill=0.3, deposition=0.75)


def test_accuracy_under_a_model_is_that_simulators_prediction():
    scene = plastr.scenarios.builtin(5, "margin")
    pairs = _model_pairs(scene, TRUTH, sweeps=3)
    exact = cal.accuracy(pairs, scene, TRUTH)
    assert exact.swept.rmse < 1e-12 and exact.noise.rmse < 1e-12
    nominal = cal.accuracy(pairs, scene)
    assert nominal.swept.rmse > 1e-4 and nominal == cal.accuracy(pairs, scene, plastr.Model())
    # the same number by hand, from Simulator(scene, model=...)
    p = pairs[1]
    sim = plastr.Simulator(scene, model=plastr.Model(edge_spill=0.1))
    sim.observe(p.before, buffer=p.buffer)
    fp = sim.footprint(p.sweep.start, p.sweep.goal)
    sim.sweep(p.sweep.start, p.sweep.goal)
    err = (sim.elevation - p.after.data)[sim.work_cells & fp]
    t = cal.accuracy([p], scene, plastr.Model(edge_spill=0.1))
    assert t.swept.cells == err.size
    assert t.swept.rmse == pytest.approx(np.sqrt(np.mean(err**2)), rel=1e-9)
    assert t.swept.within_2mm == pytest.approx(np.mean(np.abs(err) <= 0.002))


def test_fit_recovers_what_a_model_world_does():
    scene = plastr.scenarios.builtin(5, "margin")
    pairs = _model_pairs(scene, TRUTH, sweeps=4)
    f = cal.fit(pairs, scene)
    assert f.before == cal.accuracy(pairs, scene)
    assert f.after == cal.accuracy(pairs, scene, f.model)
    assert f.after.swept.rmse < 0.3 * f.before.swept.rmse
    assert 1 <= f.evaluations <= 200 and "before:" in str(f) and "after:" in str(f)
    # every field reported, each with its error
    assert list(f.estimates) == list(cal.FIT_RANGES) and f.estimates["b"].std_error > 0
    # deterministic, and a bound on the work
    assert cal.fit(pairs, scene) == f
    assert cal.fit(pairs, scene, evaluations=5).evaluations == 5
    # from the truth there is nothing to gain
    assert cal.fit(pairs, scene, start=TRUTH).model == TRUTH


def _drawn_pairs(scene, truth, sweeps, seed=3, planner=None):
    """Pairs from the simulator under ``truth`` with its draws on (a world of only those
    processes), seen by a perfect camera."""
    sim = plastr.Simulator(scene, model=truth)
    sim.draws = seed
    pairs = []
    for _ in range(sweeps):
        s = (planner or plastr.Strips()).plan(sim)
        before, buffer = sim.elevation_map(), sim.buffer
        sim.sweep(s.start, s.goal)
        pairs.append(cal.Pair(before, s, sim.elevation_map(), buffer))
    return pairs


def test_fit_recovers_lift_off_where_sweeps_end_on_the_wall():
    # margin walls: strips end inside the map, so the lift-off's ridge lands on the wall
    scene = plastr.scenarios.builtin(2, "margin")
    truth = plastr.Model(lift_off=0.5)
    pairs = _model_pairs(scene, truth, sweeps=4)
    f = cal.fit(pairs, scene, evaluations=250, fit_spreads=False)
    assert f.model.lift_off == pytest.approx(0.5, abs=0.05)
    assert f.after.swept.rmse < 0.2 * f.before.swept.rmse
    e = f.estimates["lift_off"]
    assert e.identified and e.method == "means" and 0 < e.std_error < 0.05
    # the draws were not fitted, and the report says so
    assert not f.estimates["burr"].identified and "fit_spreads=False" in f.estimates["burr"].why


def test_the_report_names_what_the_recordings_cannot_identify():
    # paper walls: the map is the work area, every strip ends at its border, so what the
    # lift-off drops lands off the map and its loss on the wall shows nowhere
    scene = plastr.scenarios.builtin(0, "paper")
    f = cal.fit(_model_pairs(scene, plastr.Model(lift_off=0.4), sweeps=3), scene, evaluations=12)
    lost = f.estimates["lift_off_lost"]
    assert not lost.identified and "lands on the map" in lost.why and lost.std_error == float("inf")
    # what no map changes with keeps where the fit started (none), wherever the search left it
    assert lost.flat and f.model.lift_off_lost == plastr.Model().lift_off_lost == lost.value
    start = plastr.Model(lift_off_lost=0.3)
    again = cal.fit(_model_pairs(scene, plastr.Model(lift_off=0.4), sweeps=3), scene, start=start, evaluations=12)
    assert again.model.lift_off_lost == 0.3
    assert "lift_off_lost" in f.unidentified and "not identified" in str(f)
    doc = f.report_json()["fields"]
    assert doc["lift_off_lost"]["identified"] is False and doc["lift_off_lost"]["std_error"] is None
    # one pass per cell: no burr can show (a burr is what survives passes)
    one = cal.fit(_drawn_pairs(scene, plastr.Model(burr=0.001), sweeps=1), scene, evaluations=4)
    assert not one.estimates["burr"].identified and "two sweeps" in one.estimates["burr"].why


def test_the_draws_are_read_off_the_recordings():
    # a world whose only processes are draws: failed fills, a rough finish, burrs
    scene = plastr.scenarios.builtin(2, "margin")
    truth = plastr.Model(fill_failure=0.3, finish_spread=0.001, burr=0.001)
    pairs = _drawn_pairs(scene, truth, sweeps=6)
    # from the mean hold the means see, deposition × (1 − fill_failure) = 0.7, kept
    m = cal.spreads(pairs, scene, plastr.Model(deposition=0.7))
    assert m.deposition * (1 - m.fill_failure) == pytest.approx(0.7)
    assert m.fill_failure == pytest.approx(0.3, abs=0.08) and m.deposition > 0.9
    assert m.finish_spread == pytest.approx(0.001, rel=0.25) and m.burr == pytest.approx(0.001, rel=0.25)
    # a hold of 1 leaves no fill to fail
    assert cal.spreads(pairs, scene, plastr.Model()).fill_failure == 0
    # a camera that keeps half of each cell's variance: the spreads are that much larger
    half = cal.spreads(pairs, scene, plastr.Model(deposition=0.7), cell_variance_kept=0.5)
    assert half.burr == pytest.approx(m.burr * np.sqrt(2), rel=1e-6)
    # a world without draws: none
    none = cal.spreads(_drawn_pairs(scene, plastr.Model(), sweeps=4), scene, plastr.Model())
    assert none.fill_failure == 0 and none.finish_spread == 0 and none.burr == 0
    # too few cells say nothing: the model as it was (a sweep of no length works none)
    p = pairs[0]
    idle = cal.Pair(p.before, plastr.Sweep(p.sweep.start, p.sweep.start), p.after, p.buffer)
    start = plastr.Model(fill_failure=0.1, finish_spread=0.002)
    assert cal.spreads([idle], scene, start) == start
    with pytest.raises(InvalidValueError, match="cell_variance_kept must lie in"):
        cal.spreads(pairs, scene, start, cell_variance_kept=0.0)


def test_the_camera_plane_comes_off_every_map_exactly():
    scene = plastr.scenarios.builtin(4, "margin")
    pairs = _model_pairs(scene, TRUTH, sweeps=2)
    plane = (0.002, -0.003, 0.004)
    fixed, scenes = cal.corrected(pairs, plane, scene)
    em = pairs[0].before
    rows, cols = em.shape
    x = em.origin[0] + (np.arange(cols) + 0.5) * em.resolution
    y = em.origin[1] + (np.arange(rows) + 0.5) * em.resolution
    at = 0.002 - 0.003 * x[None, :] + 0.004 * y[:, None]
    for p, q in zip(pairs, fixed):
        np.testing.assert_allclose(p.before.data - q.before.data, at, rtol=0, atol=1e-15)
        np.testing.assert_allclose(p.after.data - q.after.data, at, rtol=0, atol=1e-15)
        assert q.sweep == p.sweep and q.buffer is p.buffer
    # a recording stays one chain, its pairs one scene, whose target moves by the plane
    np.testing.assert_array_equal(fixed[0].after.data, fixed[1].before.data)
    assert scenes[0] is scenes[1]
    mean = at[plastr.Simulator(scene).work_cells].mean()
    assert scenes[0].target_height == pytest.approx(scene.target_height - mean, abs=1e-12)
    # an object with the plane's fields does as well, one per pair too; the fit takes it
    # out first, so a plane added to a model world's maps and taken out again costs nothing
    Plane = type("Plane", (), {"offset": 0.002, "slope_x": -0.003, "slope_y": 0.004})
    again, _ = cal.corrected(pairs, [Plane(), plane])
    np.testing.assert_array_equal(again[1].after.data, fixed[1].after.data)

    def tilt(m):
        return plastr.ElevationMap(m.data + at, m.resolution, m.origin)

    tilted = [cal.Pair(tilt(p.before), p.sweep, tilt(p.after), p.buffer) for p in pairs]
    t_scene = plastr.Scene(tilt(scene.elevation_map), scene.work_area, scene.trowel, scene.nu)
    f = cal.fit(tilted, t_scene, start=TRUTH, evaluations=3, camera_plane=plane, uncertainty=False)
    assert f.after.swept.rmse < 1e-9 and f.camera_plane == (plane, plane)
    for bad, err, match in (
        ("plane", InvalidTypeError, "camera_plane must have offset, slope_x and slope_y"),
        ((0.0, float("nan"), 0.0), InvalidValueError, "camera_plane slope_x must be finite, got nan"),
        ((0.0, "a", 0.0), InvalidTypeError, "camera_plane slope_x must be a number, got str"),
    ):
        with pytest.raises(err, match=match):
            cal.corrected(pairs, bad)


@RECORDED
def test_fit_never_does_worse_than_its_start(recorded):
    scene, _, pairs = recorded
    f = cal.fit(pairs, scene, evaluations=40)
    squares = lambda t: t.swept.rmse**2 * t.swept.cells + t.noise.rmse**2 * t.noise.cells  # noqa: E731
    assert squares(f.after) <= squares(f.before)
    with pytest.raises(InvalidValueError, match="evaluations must lie in 1..100000, got 0"):
        cal.fit(pairs, scene, evaluations=0)
    with pytest.raises(InvalidTypeError, match="start must be a plastr.Model"):
        cal.fit(pairs, scene, start={"b": 0.02})
    with pytest.raises(InvalidTypeError, match="cell_variance_kept must be a number, got str"):
        cal.fit(pairs, scene, cell_variance_kept="all")


@RECORDED
def test_models_round_trip_through_json(recorded, tmp_path):
    scene, _, pairs = recorded
    f = cal.fit(pairs[:2], scene, evaluations=10)
    path = cal.save_model(f.model, tmp_path / "model.json", report=f)
    assert cal.load_model(path) == f.model
    doc = json.loads(path.read_text())
    assert doc["format"] == "plastr-model" and doc["fit"]["after"]["swept"]["rmse"] == f.after.swept.rmse
    assert cal.load_model(cal.save_model(plastr.Model(), tmp_path / "m.json")).is_nominal
    for text, match in (
        ("{", "not a plastr model JSON file"),
        ('{"format": "other"}', "not a plastr model file"),
        ('{"format": "plastr-model", "version": 2, "model": {}}', "version 2"),
        ('{"format": "plastr-model", "version": 1, "model": {"bee": 1}}', "unknown model parameter"),
        ('{"format": "plastr-model", "version": 1, "model": {"deposition": 3}}', "model deposition must lie in"),
        ('{"format": "plastr-model", "version": 1, "model": {"b": "x"}}', "b must be"),
    ):
        (tmp_path / "bad.json").write_text(text)
        with pytest.raises(ScenarioFileError, match=match):
            cal.load_model(tmp_path / "bad.json")
    with pytest.raises(InvalidTypeError, match="model must be a plastr.Model"):
        cal.save_model("model", tmp_path / "x.json")


def test_the_simulator_runs_under_a_model():
    scene = plastr.scenarios.builtin(0, "margin")
    sim = plastr.Simulator(scene, model=TRUTH)
    assert sim.model == TRUTH and plastr.Simulator(scene).model.is_nominal
    assert sim.copy().model == TRUTH
    total = sim.ledger().total
    for s in ((0.3, 0.2), (0.3, 0.7)), ((0.6, 0.7), (0.6, 0.2)), ((0.2, 0.4), (1.0, 0.45)):
        sim.sweep(*s)
    assert sim.ledger().total == pytest.approx(total, rel=1e-9)
    # planners plan on the model they are given
    a = plastr.planner("plastr", seed=1).plan(plastr.Simulator(scene))
    b = plastr.planner("plastr", seed=1).plan(plastr.Simulator(scene, model=TRUTH))
    assert a != b
    with pytest.raises(InvalidTypeError, match="model must be a plastr.Model"):
        plastr.Simulator(scene, model="nominal")
    with pytest.raises(InvalidValueError, match="model capacity must be positive"):
        plastr.Model(capacity=0)
    assert pickle.loads(pickle.dumps(TRUTH)) == TRUTH and hash(TRUTH) == hash(pickle.loads(pickle.dumps(TRUTH)))


def test_world_surfaces():
    scene = plastr.scenarios.builtin(0, "margin")
    v, h = plastr.World(scene), plastr.World(scene, surface="horizontal")
    assert v.surface == "vertical" and h.surface == "horizontal" and v.effects != h.effects
    assert plastr.World(scene, surface="horizontal", smear=0.5).effects == {**h.effects, "smear": 0.5}
    with pytest.raises(InvalidValueError, match="unknown surface 'ceiling'; known: vertical, horizontal"):
        plastr.World(scene, surface="ceiling")
    with pytest.raises(InvalidValueError, match="residue must lie in"):
        plastr.World(scene, residue=1.5)


def test_record_and_calibrate_from_the_command_line(tmp_path, capsys):
    from plastr.cli import main

    rec = tmp_path / "rec"
    assert main(["record", "--out", str(rec), "--count", "2", "--actions", "1"]) == 0
    out = capsys.readouterr().out
    assert "Table I of 2 pairs from 2 walls (vertical world, nominal model)" in out and "swept: RMSE" in out
    assert sorted(p.name for p in (rec / "margin-00").iterdir()) == ["pair-00000.npz", "scene.npz"]
    pairs, scenes = cal.load_recordings([rec])
    assert len(pairs) == len(scenes) == 2
    # the scene is the one the sweeps were planned on: the first measurement
    np.testing.assert_array_equal(scenes[0].elevation_map.data, pairs[0].before.data)
    # resumed: nothing recorded again
    assert main(["record", "--out", str(rec), "--count", "2", "--actions", "1"]) == 0
    assert "already recorded" in capsys.readouterr().err
    model = tmp_path / "model.json"
    args = ["calibrate", str(rec / "margin-00"), "--check", str(rec / "margin-01"), "--out", str(model)]
    assert main([*args, "--evaluations", "8"]) == 0
    out = capsys.readouterr().out
    assert "Table I, nominal model:" in out and "held-out, fitted model:" in out
    fitted = cal.load_model(model)
    # an experiment under the model, resumable only with it
    exp = tmp_path / "exp"
    base = ["experiment", "--out", str(exp), "--scenarios", "margin", "--count", "1", "--planners", "strips"]
    assert main([*base, "--actions", "2", "--model", str(model), "--quiet", "--no-pictures"]) == 0
    rec0 = plastr.experiments.records.load_records(exp)[0]
    assert rec0.model == fitted and rec0.settings.model == fitted
    assert json.loads((exp / "episodes.jsonl").read_text().splitlines()[0])["model"] == fitted.as_dict()
    # the replay runs under the model and gives the recorded metrics back
    sim = plastr.experiments.records.replay(rec0)
    assert sim.model == fitted
    for s in rec0.sweeps:
        sim.sweep(s.start, s.goal)
    assert sim.metrics().as_dict() == rec0.metrics[-1].as_dict()
    assert main([*base, "--actions", "2", "--quiet", "--no-pictures"]) == 2
    assert "holds an experiment with the model" in capsys.readouterr().err
    assert main(["calibrate", str(tmp_path / "nothing"), "--out", str(model)]) == 2
    assert main(["record", "--out", str(rec), "--planner", "nope"]) == 2
    assert main(["record", "--out", str(tmp_path / "r2"), "--count", "1", "--surface", "ceiling"]) == 2
    assert "unknown surface 'ceiling'" in capsys.readouterr().err


def test_the_cameras_error_is_estimated_from_the_recordings_themselves():
    # strips recorded on a margin wall (bare margin) of the default world, its camera tilted
    scene = plastr.scenarios.builtin(2, "margin")
    world = plastr.WorldSpec("vertical").world(scene, seed=3)
    pairs = plastr.real.closed_loop.record(world, plastr.Strips(), actions=4)
    planes = plastr.real.closed_loop.camera_planes(pairs, plastr.real.closed_loop.belief_scene(world, pairs))
    truth = world.camera_error
    assert len(planes) == 4 and len({(q.offset, q.slope_x, q.slope_y) for q in planes}) == 1, "one per recording"
    assert planes[0].slope == pytest.approx(truth.slope, rel=0.2)
    # an untilted camera: next to none
    level = plastr.WorldSpec("vertical", camera_tilt=0.0).world(scene, seed=3)
    flat = plastr.real.closed_loop.camera_planes(
        plastr.real.closed_loop.record(level, plastr.Strips(), actions=4), scene
    )
    assert flat[0].slope < 0.2 * truth.slope
