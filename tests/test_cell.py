"""Setting a cell up: the wall from touched points, the camera from marks, the cell file."""

import json

import numpy as np
import pytest

import plastr
from plastr import ElevationMap
from plastr.real.world import KINECT_NFOV
from plastr.robot import Robot, wall_pose
from plastr.robot.arms import SimController, StrokeSettings, UrArm
from plastr.robot.cell import Cell, CellError, Grid, find_marks, fit_wall, register_camera, setup, work_area_of
from plastr.sensing import looking_at

SURFACE = wall_pose()
#: The marks on the bare wall (map x, y), and where the camera looks from.
MARKS = np.array([[0.25, 0.22], [1.02, 0.25], [1.05, 0.68], [0.28, 0.7]])
CENTRE = (0.65, 0.45)


def _base(points_xy, height=0.0):
    p = np.c_[points_xy, np.full(len(points_xy), height), np.ones(len(points_xy))]
    return (SURFACE @ p.T).T[:, :3]


def _camera_pose(angle=0.03, shift=(0.01, -0.02)):
    """surface_from_camera: looking at the centre from 0.9 m, turned and shifted a little."""
    t = looking_at(CENTRE, 0.9)
    c, s = np.cos(angle), np.sin(angle)
    turn = np.eye(4)
    turn[:2, :2] = [[c, -s], [s, c]]
    turn[:2, 3] = shift
    return turn @ t


def _bare_wall_depth(pose, seed=0, marks=MARKS):
    res = 0.002
    shape = (int(1.0 / res), int(1.4 / res))
    grid = np.zeros(shape)
    ys, xs = (np.mgrid[0 : shape[0], 0 : shape[1]] + 0.5) * res - 0.05  # cell centres
    for x, y in marks:  # 2 cm round dabs, 8 mm proud
        grid[(xs - x) ** 2 + (ys - y) ** 2 < 0.01**2] = 0.008
    em = ElevationMap(grid, res, (-0.05, -0.05))
    d = plastr._core.render_depth(KINECT_NFOV, pose, em, sigma=0.0005, quantum=0.001, dropout=0.002, seed=seed)
    return np.where(np.isfinite(d), np.round(d * 1000), 0).astype(np.uint16)


def test_the_wall_is_the_plane_of_the_touched_points():
    rng = np.random.default_rng(1)
    pts = _base(np.r_[MARKS, [[0.6, 0.4], [0.8, 0.5]]]) + rng.normal(0, 0.0003, (6, 3))
    surface, residual = fit_wall(pts)
    assert residual < 0.0005
    assert np.allclose(surface[:3, 2], SURFACE[:3, 2], atol=2e-3)  # the normal, towards the base
    assert np.allclose(surface[:3, 1], SURFACE[:3, 1], atol=2e-3)  # y up
    assert np.allclose(surface[:3, 0], SURFACE[:3, 0], atol=2e-3)  # x to the right seen from the arm
    x0, y0, x1, y1 = work_area_of(surface, pts[:4])
    assert x1 - x0 == pytest.approx(0.8, abs=0.002) and y1 - y0 == pytest.approx(0.48, abs=0.002)
    bumpy = pts.copy()
    bumpy[2] += SURFACE[:3, 2] * 0.008  # one point touched on plaster
    with pytest.raises(CellError, match="mm RMS off their plane"):
        fit_wall(bumpy)
    with pytest.raises(CellError, match="on a line"):
        fit_wall(_base([[0.1, 0.1], [0.5, 0.1], [0.9, 0.1]]))
    with pytest.raises(CellError, match="at least 3"):
        fit_wall(pts[:2])


def test_a_table_gets_y_away_from_the_base():
    table = plastr.robot.table_pose()
    p = (table @ np.c_[MARKS, np.zeros(4), np.ones(4)].T).T[:, :3]
    surface, _ = fit_wall(p)
    assert np.allclose(surface[:3, 2], table[:3, 2], atol=1e-6)
    assert np.allclose(surface[:3, 1], table[:3, 1], atol=1e-6)


def test_the_camera_is_registered_from_the_marks_in_any_order():
    truth = _camera_pose()
    depth = _bare_wall_depth(truth)
    seen = find_marks(depth, KINECT_NFOV, truth)
    assert len(seen) == 4
    for m in MARKS:
        assert np.min(np.linalg.norm(seen - m, axis=1)) < 0.002
    touched = _base(MARKS[[2, 0, 3, 1]], 0.008)
    pose, error = register_camera(depth, KINECT_NFOV, SURFACE, touched)
    assert error < 0.002
    # the camera's position to 3 mm and its axes to a few milliradians
    assert np.linalg.norm(pose[:3, 3] - truth[:3, 3]) < 0.003
    assert np.abs(pose[:3, :3] - truth[:3, :3]).max() < 0.005
    with pytest.raises(CellError, match="finds 3 marks"):
        register_camera(_bare_wall_depth(truth, marks=MARKS[:3]), KINECT_NFOV, SURFACE, touched)
    wrong = touched.copy()
    wrong[0] += SURFACE[:3, 0] * 0.03  # a mark touched 3 cm off
    with pytest.raises(CellError, match="registration error"):
        register_camera(depth, KINECT_NFOV, SURFACE, wrong)


def test_setup_touches_the_wall_and_the_marks_and_writes_the_cell(tmp_path):
    robot = Robot.ur10()
    sim = SimController(None, np.eye(4), robot=robot)
    arm = UrArm(sim, np.eye(4), StrokeSettings(), robot.tool, (1.5, (0, 0, 0.1)), 1.0, 1.0, (0.05, 0.05))
    truth = _camera_pose()
    depth = _bare_wall_depth(truth)
    corners = _base(np.array([[0.2, 0.15], [1.1, 0.15], [1.1, 0.75], [0.2, 0.75]]))
    touches = [*corners, None, *_base(MARKS, 0.008), None, "out of view"]
    prompts = []

    def touch(prompt):
        prompts.append(prompt)
        t = touches.pop(0)
        if t is None:
            return None
        if not isinstance(t, str):
            sim.tcp = np.eye(4)
            sim.tcp[:3, 3] = t
        return arm.tcp_pose()

    class Camera:
        model = KINECT_NFOV

        def capture(self, frames):
            return [depth] * frames

    c = setup(arm, Camera(), touch, frames=3, say=lambda s: None, payload_mass=2.0)
    assert not touches and "wall point 1" in prompts[0] and "mark 1" in prompts[5]
    assert np.allclose(c.surface[:3, :3], SURFACE[:3, :3], atol=1e-6)
    x0, y0, x1, y1 = c.work_area
    assert (x1 - x0, y1 - y0) == pytest.approx((0.9, 0.6), abs=1e-6)
    # the camera in the new surface frame sees the wall as the true camera does
    base_from_camera = c.surface @ c.camera_pose
    assert np.linalg.norm(base_from_camera[:3, 3] - (SURFACE @ truth)[:3, 3]) < 0.003
    assert c.fit["registration_error"] < 0.002 and c.fit["wall_residual"] < 1e-9
    assert c.payload_mass == 2.0
    assert c.grid.shape[0] * c.grid.resolution >= y1 - y0
    path = c.save(tmp_path / "cell.json")
    back = Cell.load(path)
    assert back.to_json() == c.to_json()


def test_cell_files_round_trip_and_bad_ones_say_why(tmp_path):
    scene = plastr.scenarios.builtin(0, "margin")
    c = Cell.simulated(scene, looking_at(CENTRE, 0.9), stroke=StrokeSettings(contact_force=35.0))
    p = c.save(tmp_path / "c.json")
    back = Cell.load(p)
    assert back.to_json() == c.to_json() and back.stroke.contact_force == 35.0
    assert back.grid == Grid(scene.elevation_map.resolution, scene.elevation_map.origin, scene.elevation_map.shape)
    doc = json.loads(p.read_text())
    for change, message in (
        ({"format": "x"}, "not a plastr cell"),
        ({"version": 9}, "cell version 9"),
        ({"colour": "red"}, "unknown cell setting 'colour'"),
        ({"work_area": [1, 1, 0, 0]}, "work_area must be"),
        ({"stroke": {"contact_force": -1}}, "contact_force must be > 0"),
        ({"surface": [[1, 0], [0, 1]]}, "surface must be a 4x4"),
    ):
        bad = tmp_path / "bad.json"
        bad.write_text(json.dumps({**doc, **change}))
        with pytest.raises(CellError, match=message):
            Cell.load(bad)
    bad.write_text("{not json")
    with pytest.raises(CellError, match="not JSON"):
        Cell.load(bad)
