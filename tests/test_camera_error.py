"""The camera's systematic error (rust/sensing/camera_error.rs, plastr.sensing.CameraPlane
and CameraError): the closed loop finds a tilted camera's plane from what the blade
leaves, finds none on a level camera, and reports corrected and raw metrics apart."""

import json
import math
import pickle
from pathlib import Path

import numpy as np
import pytest

import plastr
from plastr.experiments.records import Record, load_records
from plastr.real.closed_loop import Belief, Loop, margin
from plastr.real.world import KINECT_NFOV, World
from plastr.robot.cell import Cell
from plastr.robot.trowel import camera_prior
from plastr.sensing import CameraError, CameraPlane

DATA = Path(__file__).parent / "data"
#: the Kinect's binned narrow mode: a quarter of the pixels, the same geometry
K = KINECT_NFOV
BINNED = plastr.sensing.CameraModel(
    K.fx / 2, K.fy / 2, (K.cx + 0.5) / 2 - 0.5, (K.cy + 0.5) / 2 - 0.5, K.width // 2, K.height // 2, K.distortion
)
#: a small wall: the paper's first, in the vertical world
SCENE = plastr.scenarios.builtin(0, "paper")


def _episode(tilt, actions, seed=200):
    world = World(SCENE, surface="vertical", camera_tilt=tilt, camera=BINNED, seed=seed)
    ep = plastr.run_closed_loop(SCENE, plastr.planner("high-to-low"), actions, world=world, loop=Loop())
    return world, ep


def _slope_and_turn(got, want):
    turn = math.degrees(math.remainder(got.direction - want.direction, math.tau))
    return got.slope / want.slope - 1.0, turn


def test_the_loop_recovers_a_tilted_cameras_plane_and_corrects_its_maps():
    world, ep = _episode(0.012, 5)
    truth = world.camera_error
    assert 0.011 < truth.slope < 0.013  # a turn of 0.012 rad tilts the wall by as much
    got = ep.camera_error
    assert got is not None and len(ep.camera_errors) == 6 and ep.camera_errors[0] is None
    slope, turn = _slope_and_turn(got, truth)
    # one wall, five actions: within a fifth (the 15 % and 15° are measured on
    # 13 walls per surface after 10 actions: scripts/camera_error_check.py)
    assert abs(slope) < 0.2 and abs(turn) < 15, (got, truth)
    assert all(s > 0 for s in got.std_errors)
    # the maps the loop read were corrected, the raw ones not: they differ, and the
    # corrected ones say what the true wall says far better
    measured, raw, true = ep.measured_metrics[-1], ep.raw_metrics[-1], ep.metrics[-1]
    assert measured.rmse != raw.rmse
    assert abs(measured.completed_area - true.completed_area) < abs(raw.completed_area - true.completed_area)
    # a fresh frame ingested with the corrected pose is as near the true wall as the
    # untilted camera's, the raw one far off
    frames = world.sense()
    em = SCENE.elevation_map
    ingest = plastr.sensing.depth_to_elevation
    depth = plastr.sensing.median_depth(frames)
    raw_map, _ = ingest(depth, BINNED, world.camera_pose, em.resolution, em.origin, em.shape)
    fixed, _ = ingest(depth, BINNED, got.corrected_pose(world.camera_pose), em.resolution, em.origin, em.shape)
    off = lambda m: float(np.sqrt(np.mean((m.data - world.elevation) ** 2)))  # noqa: E731
    assert off(fixed) < 0.6 * off(raw_map), (off(fixed), off(raw_map))


def test_a_level_camera_gives_a_near_zero_plane():
    world, ep = _episode(0.0, 4)
    assert world.camera_error == CameraPlane()
    got = ep.camera_error
    assert got is not None
    assert got.slope < 0.001, got  # a tilt of the default worlds' is 6-7 mm/m
    x0, y0, x1, y1 = SCENE.work_area
    assert abs(got.at((x0 + x1) / 2, (y0 + y1) / 2)) < 0.0006, got


def test_without_the_camera_part_nothing_is_corrected():
    world = World(SCENE, surface="vertical", camera=BINNED, seed=200)
    ep = plastr.run_closed_loop(SCENE, plastr.planner("high-to-low"), 1, world=world, loop=Loop.of("fusion"))
    assert ep.camera_errors is None and ep.camera_error is None
    assert ep.raw_metrics is None and ep.measured_metrics is not None  # what it read was raw
    assert "camera" in Loop().parts and not Loop.plain().camera


def test_bare_wall_gives_the_plane_before_any_sweep():
    scene = plastr.scenarios.builtin(1, "margin")
    world = World(scene, surface="vertical", camera=BINNED, seed=3)
    belief = Belief(world.measure(), scene, Loop(), bare=margin(scene), camera_height=world.camera_pose[2, 3])
    got, truth = belief.camera_error, world.camera_error
    assert got is not None
    slope, turn = _slope_and_turn(got, truth)
    assert abs(slope) < 0.1 and abs(turn) < 10, (got, truth)
    x0, y0, x1, y1 = scene.work_area
    centre = ((x0 + x1) / 2, (y0 + y1) / 2)
    assert abs(got.at(*centre) - truth.at(*centre)) < 0.0005
    # the scene planned on is the first map corrected: its target is the true one's
    assert abs(belief.sim.target_height - world.target_height) < 0.0005


def test_records_keep_raw_metrics_and_the_estimate_and_old_ones_still_load(tmp_path):
    _, ep = _episode(0.007, 2)
    settings = plastr.experiments.records.Settings(2, "real", loop=Loop().parts)
    rec = Record.of(ep, "paper-00", "paper:0", "high-to-low", 200, 200, settings, 1)
    back = Record.from_json(json.loads(json.dumps(rec.to_json())))
    assert back == rec and back.raw_metrics is not None and back.camera_error == ep.camera_error
    assert "raw_metrics" in rec.to_json() and rec.to_json()["camera_error"]["slope_x"] == ep.camera_error.slope_x
    table = plastr.experiments.report.table_markdown([rec])
    assert "raw completed area" in table and "raw RMSE" in table
    csv = plastr.experiments.report.results_csv([rec]).splitlines()
    assert "raw_completed_area" in csv[0] and len(csv[0].split(",")) == len(csv[1].split(","))
    # records written before the camera's error was corrected: no raw metrics, no estimate
    old = load_records(DATA / "experiment-0.3.0-real")
    assert old and all(r.raw_metrics is None and r.camera_error is None for r in old)
    assert "raw" not in plastr.experiments.report.table_markdown(old)


def test_a_cells_registration_is_the_prior_and_a_plane_survives_json_and_pickle():
    world = World(SCENE, camera=BINNED)
    cell = Cell.simulated(SCENE, world.camera_pose)
    assert camera_prior(cell) is None  # the simulated cell touched no wall
    corners = [(0.0, 0.0), (0.8, 0.0), (0.8, 0.6), (0.0, 0.6)]
    touched = [(cell.surface @ np.array([x, y, 0.0, 1.0]))[:3].tolist() for x, y in corners]
    prior = camera_prior(cell.replace(fit={"wall_points": touched, "wall_residual": 0.0}))
    assert prior is not None and prior.slope == 0.0 and prior.offset == 0.0
    assert 0.0 < prior.std_errors[1] < 0.002 and 0.0002 < prior.std_errors[0] < 0.001
    p = CameraPlane(0.001, 0.002, -0.003, np.diag([1e-8, 1e-6, 1e-6]))
    assert CameraPlane(**p.as_dict()) == p and pickle.loads(pickle.dumps(p)) == p
    assert "mm/m" in repr(p)


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: CameraPlane(offset=float("nan")), "offset"),
        (lambda: CameraPlane(slope_x="steep"), "slope_x"),
        (lambda: CameraPlane(covariance=np.eye(2)), "3 x 3"),
        (lambda: CameraPlane(covariance=-np.eye(3)), "negative variance"),
        (lambda: CameraError(SCENE.elevation_map, bare=np.zeros((2, 2), bool)), "bare"),
        (lambda: CameraError(SCENE.elevation_map, prior=CameraPlane()), "positive definite"),
        (lambda: CameraError(SCENE.elevation_map, prior="flat"), "prior"),
        (lambda: CameraPlane().correct(SCENE.elevation_map, camera_height=float("inf")), "camera_height"),
        (lambda: Belief(SCENE.elevation_map, SCENE, Loop(), camera_height="high"), "camera_height"),
    ],
)
def test_bad_input_names_the_value(make, message):
    with pytest.raises((ValueError, TypeError), match=message):
        make()


def test_an_estimator_refuses_maps_of_another_grid():
    e = CameraError(SCENE.elevation_map)
    assert e.estimate() is None and e.cells == (0, 0)
    with pytest.raises(ValueError, match="grid"):
        e.observe(plastr.ElevationMap(np.zeros((3, 3))))


def test_a_robot_run_saves_its_estimate_and_a_resume_starts_from_it(tmp_path):
    from plastr.robot.trowel import STATE_FILE, LoggedWorld, open_devices, trowel

    world = LoggedWorld(World(SCENE, surface="vertical", camera_tilt=0.012, camera=BINNED, seed=200))
    cell = Cell.simulated(SCENE, world.camera_pose)
    arm, cam = open_devices("sim", "world", cell, world=world)
    out = tmp_path / "run"
    ep = trowel(cell, arm, cam, out, planner="high-to-low", actions=3, world=world, say=lambda s: None, bag=False)
    state = json.loads((out / STATE_FILE).read_text())
    assert len(state["raw_metrics"]) == len(state["measured_metrics"]) == 4
    assert state["camera_errors"][0] is None and CameraPlane(**state["camera_errors"][-1]) == ep.camera_error
    assert state["target_height"] == pytest.approx(ep.simulator.target_height)
    slope, turn = _slope_and_turn(ep.camera_error, world.camera_error)
    assert abs(slope) < 0.25 and abs(turn) < 20, (ep.camera_error, world.camera_error)
    assert ep.raw_metrics[-1].rmse != ep.measured_metrics[-1].rmse
    # a resume's belief starts from the saved estimate (no bare wall here: it alone)
    saved = CameraPlane(**state["camera_errors"][-1])
    first = plastr.Scene.load(out / "maps" / "map-00000.npz").elevation_map
    target = state["target_height"]
    b = Belief.resume(first, SCENE, Loop(), None, [], world.measure(), target=target, camera_error=saved)
    assert b.camera_error == saved and b.sim.target_height == pytest.approx(state["target_height"])
