"""Merging the stations' scans of one wall (plastr.sensing.merge_scans, rust/sensing/merge.rs): a
3.0 m x 2.5 m hand-applied wall (at 1 cm, to keep the tests fast) seen by simulated
station cameras 0.9 m out, each scan given a registration error of about 1 mm and
0.05 degrees."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import plastr
from plastr import sensing as S
from plastr.errors import InvalidTypeError, InvalidValueError, SensingError
from plastr.real.world import World

#: the tests sharing this module's fixtures run on one worker (scripts/test.sh: --dist loadgroup)
pytestmark = pytest.mark.xdist_group("merge")

WIDTH, HEIGHT, RES = 3.0, 2.5, 0.01
DISTANCE = 0.9
TILT = math.radians(0.05)


def stations(nx, ny):
    """The camera's aim of nx x ny stations spread evenly over the wall."""
    return [((i + 0.5) * WIDTH / nx, (j + 0.5) * HEIGHT / ny) for i in range(nx) for j in range(ny)]


def registration_error(rng, centre, offset=0.001, tilt=TILT):
    """A small rigid motion of the wall frame: ``offset`` (sd) along the normal and
    ``tilt`` about a random in-plane axis through the station's aim, so that a scan
    placed with it is off by a plane (to first order)."""
    phi = rng.uniform(0, 2 * math.pi)
    axis = np.array([math.cos(phi), math.sin(phi), 0.0])
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    r = np.eye(3) + math.sin(tilt) * k + (1 - math.cos(tilt)) * k @ k
    e = np.eye(4)
    e[:3, :3] = r
    c = np.array([centre[0], centre[1], 0.0])
    e[:3, 3] = c - r @ c + [0.0, 0.0, rng.normal(0.0, offset)]
    return e


def plane_of(e):
    """(a, b, c) of the heights a + b x + c y that the error ``e`` adds to a scan."""
    return np.array([e[2, 3], e[2, 0], e[2, 1]])


@pytest.fixture(scope="module")
def world():
    scene = plastr.scenarios.hand_applied(0, work_width=WIDTH, work_height=HEIGHT, resolution=RES)
    # a camera whose pose is what it is told: the registration errors are the tests' own
    # (the default world's camera is tilted, an error common to every scan)
    return World(scene, seed=1, surface="vertical-table-i")


@pytest.fixture(scope="module")
def grid(world):
    em = world.scene.elevation_map
    return em.resolution, em.origin, em.shape


@pytest.fixture(scope="module")
def twelve(world):
    """12 stations (4 x 3): their aims, true camera poses, depth frames and errors."""
    rng = np.random.default_rng(5)
    out = []
    for aim in stations(4, 3):
        pose = S.looking_at(aim, DISTANCE)
        out.append((aim, pose, world.sense(1, camera_pose=pose)[0], registration_error(rng, aim)))
    return out


def naive_mean(scans, grid):
    """Each scan ingested as depth_to_elevation does, averaged per cell where seen."""
    stack = []
    for s in scans:
        emap, seen = S.depth_to_elevation(s.depth, s.camera, s.pose, *grid)
        stack.append(np.where(seen, emap.data, np.nan))
    stack = np.stack(stack)
    n = np.isfinite(stack).sum(axis=0)
    return np.where(n > 0, np.nansum(stack, axis=0) / np.maximum(n, 1), np.nan)


def common_plane(err, where):
    """The least-squares plane through ``err`` over ``where``, on the whole grid."""
    rows, cols = np.indices(err.shape)
    a = np.c_[np.ones(where.sum()), cols[where], rows[where]]
    coef, *_ = np.linalg.lstsq(a, err[where], rcond=None)
    return coef[0] + coef[1] * cols + coef[2] * rows


def rmse_mm(a, truth, where):
    return float(np.sqrt(np.mean((a[where] - truth[where]) ** 2)) * 1e3)


def test_the_merged_wall_beats_a_naive_mean(world, grid, twelve):
    truth = world.elevation
    scans = [S.Scan(e @ pose, depth=d, camera=world.camera) for _, pose, d, e in twelve]
    m = S.merge_scans(scans, *grid)
    covered = m.covered
    assert covered.all()  # 4 x 3 stations at 0.9 m see the whole wall
    merged, naive = rmse_mm(m.heights, truth, covered), rmse_mm(naive_mean(scans, grid), truth, covered)
    # the same scans perfectly registered: what the merge can at best reach at 1 cm
    clean = S.merge_scans([S.Scan(pose, depth=d, camera=world.camera) for _, pose, d, _ in twelve], *grid)
    floor = rmse_mm(clean.heights, truth, covered)
    # what no overlap can see: one plane common to all scans (the planes' mean error)
    planed = rmse_mm(m.heights - common_plane(m.heights - truth, covered), truth, covered)
    print(
        f"12 scans, 1 cm: merged RMSE {merged:.3f} mm ({planed:.3f} less the common plane), "
        f"naive mean {naive:.3f} mm, perfectly registered {floor:.3f} mm"
    )
    assert merged < 0.75 * naive
    assert planed < floor + 0.1
    # the planes found are the errors given, but for their mean (the gauge)
    given_planes = np.array([plane_of(e) for *_, e in twelve])
    given_planes -= given_planes.mean(axis=0)
    at_aim = lambda p, aim: p[0] + p[1] * aim[0] + p[2] * aim[1]  # noqa: E731
    off = [at_aim(m.planes[i] - given_planes[i], twelve[i][0]) for i in range(12)]
    assert np.sqrt(np.mean(np.square(off))) < 2.5e-4, off
    assert np.all(m.count <= 4) and (m.count >= 2).mean() > 0.35
    assert m.elevation_map.shape == truth.shape and np.array_equal(m.elevation_map.data, m.heights)
    assert np.nanmedian(m.spread[m.count > 1]) < 3 * np.nanmedian(m.sigma)


def test_a_known_offset_and_tilt_on_one_scan_is_recovered(world, grid, twelve):
    """Every scan registered perfectly but one, given 1.5 mm and 0.1 degrees: with the first
    scan as the reference, its plane comes back within the noise, the others stay near
    zero."""
    aim = twelve[5][0]
    e = registration_error(np.random.default_rng(2), aim, offset=0.0, tilt=math.radians(0.1))
    e[2, 3] += 0.0015
    scans = [
        S.Scan((e if i == 5 else np.eye(4)) @ pose, depth=d, camera=world.camera)
        for i, (_, pose, d, _) in enumerate(twelve)
    ]
    m = S.merge_scans(scans, *grid, reference=0)
    assert np.array_equal(m.planes[0], [0.0, 0.0, 0.0])
    want = plane_of(e)
    value = lambda p: p[0] + p[1] * aim[0] + p[2] * aim[1]  # noqa: E731
    assert abs(value(m.planes[5]) - value(want)) < 1.5e-4, (m.planes[5], want)
    assert np.abs(m.planes[5][1:] - want[1:]).max() < 4e-4, (m.planes[5], want)
    others = np.delete(m.planes, 5, axis=0)
    spurious = [value(p) for p in others]
    assert np.abs(spurious).max() < 2.5e-4, spurious


def test_an_outlier_patch_in_one_scan_is_rejected(world, grid, twelve):
    """Something 8 mm in front of the wall where four scans overlap, in one scan only."""
    truth = world.elevation
    clean = [S.Scan(pose, depth=d, camera=world.camera) for _, pose, d, _ in twelve]
    base = S.merge_scans(clean, *grid)
    four = base.count == 4
    r, c = next((r, c) for r, c in zip(*np.nonzero(four)) if four[r - 4 : r + 5, c - 4 : c + 5].all())
    x, y = (c + 0.5) * RES, (r + 0.5) * RES
    who = [i for i, (aim, *_) in enumerate(twelve) if abs(aim[0] - x) < 0.55 and abs(aim[1] - y) < 0.5]
    assert len(who) >= 3, who
    bad = who[0]
    pts = clean[bad].camera_points()
    on_wall = pts @ clean[bad].pose[:3, :3].T + clean[bad].pose[:3, 3]
    patch = (np.abs(on_wall[:, 0] - x) < 0.03) & (np.abs(on_wall[:, 1] - y) < 0.03)
    pts[patch] *= (1 - 0.008 / pts[patch, 2])[:, None]  # 8 mm nearer along each ray
    scans = list(clean)
    scans[bad] = S.Scan(clean[bad].pose, points=pts)
    m = S.merge_scans(scans, *grid)
    inside = np.zeros_like(m.covered)
    inside[r - 2 : r + 3, c - 2 : c + 3] = True
    assert np.all(m.count[inside] == base.count[inside] - 1)
    assert rmse_mm(m.heights, base.heights, inside) < 0.1
    assert rmse_mm(m.heights, truth, inside) < 1.0
    # with no rejection the patch is averaged in
    every = S.merge_scans(scans, *grid, k=math.inf)
    assert rmse_mm(every.heights, truth, inside) > 1.5


def test_cells_no_scan_saw_stay_nan_and_are_counted(world, grid):
    scans = []
    for aim in stations(2, 2):  # 1.14 m x 1.03 m views 1.5 m and 1.25 m apart: gaps
        pose = S.looking_at(aim, DISTANCE)
        scans.append(S.Scan(pose, depth=world.sense(1, camera_pose=pose)[0], camera=world.camera))
    m = S.merge_scans(scans, *grid)
    unseen = m.count == 0
    assert 0.3 < unseen.mean() < 0.5
    assert np.isnan(m.heights[unseen]).all() and np.isnan(m.spread[unseen]).all() and np.isnan(m.sigma[unseen]).all()
    assert np.isfinite(m.heights[~unseen]).all() and (m.count[~unseen] == 1).all()
    assert np.array_equal(m.covered, ~unseen)
    filled = m.elevation_map.data
    assert np.isfinite(filled).all() and np.array_equal(filled[~unseen], m.heights[~unseen])
    # no overlap, nothing to align: no plane removed
    assert np.array_equal(m.planes, np.zeros((4, 3)))


@settings(max_examples=25, deadline=None)
@given(
    st.integers(1, 4),
    st.integers(0, 2**32 - 1),
    st.floats(0.5, 1.2),
)
def test_fusing_identical_scans_returns_that_scan(copies, seed, distance):
    rng = np.random.default_rng(seed)
    aim = (0.2 + 0.2 * rng.uniform(), 0.15 + 0.1 * rng.uniform())
    pose = S.looking_at(aim, distance)
    xy = rng.uniform([0.0, 0.0], [0.5, 0.4], size=(4000, 2))
    wall = np.c_[xy, 0.004 + 0.001 * np.sin(20 * xy[:, 0]) + 0.0005 * rng.normal(size=len(xy))]
    cam = (wall - pose[:3, 3]) @ pose[:3, :3]  # into the camera's frame
    one = S.Scan(pose, points=cam)
    grid = (0.02, (0.0, 0.0), (20, 25))
    single = S.merge_scans([one], *grid)
    merged = S.merge_scans([one] * copies, *grid)
    np.testing.assert_allclose(merged.heights, single.heights, rtol=0, atol=1e-12)
    assert np.array_equal(np.isnan(merged.heights), np.isnan(single.heights))
    assert np.array_equal(merged.count, single.count * copies)
    assert np.abs(merged.planes).max() < 1e-12
    assert np.nanmax(merged.spread) < 1e-12
    np.testing.assert_allclose(merged.sigma, single.sigma / math.sqrt(copies), rtol=1e-12)


def test_the_camera_on_the_wall_is_the_base_camera_seen_from_the_stations_surface(world):
    cell = plastr.robot.cell.Cell.simulated(world.scene, world.camera_pose)
    np.testing.assert_allclose(S.camera_in_wall(cell.surface, cell.base_from_camera), cell.camera_pose, atol=1e-12)
    # the base moved: the wall's pose in it changes, the camera's on the base does not
    moved = cell.surface.copy()
    moved[:3, 3] += [0.02, -0.01, 0.03]
    seen = S.camera_in_wall(moved, cell.base_from_camera)
    np.testing.assert_allclose(moved @ seen, cell.base_from_camera, atol=1e-12)
    with pytest.raises(InvalidValueError, match="surface"):
        S.camera_in_wall(np.eye(3), cell.base_from_camera)


def test_the_world_is_seen_from_a_station_and_by_default_as_before(world):
    scene = world.scene
    a, b = World(scene, seed=4), World(scene, seed=4)
    np.testing.assert_array_equal(a.sense(2)[1], b.sense(2, camera_pose=b.camera_pose)[1])
    np.testing.assert_array_equal(
        World(scene, seed=4).measure(1).data, World(scene, seed=4).measure(1, camera_pose=a.camera_pose).data
    )
    corner = S.looking_at((0.4, 0.4), DISTANCE)
    d = World(scene, seed=4).sense(1, camera_pose=corner)[0]
    pts = S.Scan(corner, depth=d, camera=world.camera).camera_points()
    on_wall = pts @ corner[:3, :3].T + corner[:3, 3]
    assert on_wall[:, 0].max() < 1.05 and on_wall[:, 1].max() < 1.0
    emap = World(scene, seed=4).measure(1, camera_pose=corner)
    assert emap.shape == scene.elevation_map.shape
    with pytest.raises(InvalidValueError, match="camera_pose"):
        world.sense(1, camera_pose=np.eye(3))


def test_bad_input_is_refused_by_name(world, grid, twelve):
    _, pose, d, _ = twelve[0]
    good = S.Scan(pose, depth=d, camera=world.camera)
    with pytest.raises(InvalidTypeError, match="scans"):
        S.merge_scans(good, *grid)
    with pytest.raises(InvalidTypeError, match=r"scans\[1\]"):
        S.merge_scans([good, "scan"], *grid)
    with pytest.raises(InvalidValueError, match="one of the two"):
        S.Scan(pose)
    with pytest.raises(InvalidValueError, match="one of the two"):
        S.Scan(pose, depth=d, camera=world.camera, points=np.zeros((3, 3)))
    with pytest.raises(InvalidTypeError, match="camera"):
        S.Scan(pose, depth=d)
    with pytest.raises(InvalidValueError, match="pose"):
        S.Scan(np.eye(3), depth=d, camera=world.camera)
    with pytest.raises(InvalidValueError, match=r"scans\[0\] pose"):  # a reflection is no pose
        S.merge_scans([S.Scan(np.diag([1.0, 1.0, -1.0, 1.0]), points=np.ones((3, 3)))], *grid)
    with pytest.raises(InvalidValueError, match=r"scans\[0\] points"):
        S.merge_scans([S.Scan(pose, points=np.ones((5, 2)))], *grid)
    with pytest.raises(SensingError, match="scan 0: no point"):
        S.merge_scans([S.Scan(S.looking_at((9.0, 9.0), 0.9), depth=d, camera=world.camera)], *grid)
    with pytest.raises(SensingError, match=r"scans\[0\].*no valid|scan 0"):
        S.merge_scans([S.Scan(pose, depth=np.zeros_like(d), camera=world.camera)], *grid)
    for name, value in (("reference", 1), ("reference", -1), ("k", 0.0), ("k", math.nan), ("iterations", 0)):
        with pytest.raises(InvalidValueError, match=name):
            S.merge_scans([good], *grid, **{name: value})
    with pytest.raises(InvalidTypeError, match="align"):
        S.merge_scans([good], *grid, align="yes")
    with pytest.raises(SensingError, match="noise"):
        S.merge_scans([good], *grid, sigma=0.0, quantum=0.0)
    with pytest.raises(InvalidValueError, match="sigma"):
        S.merge_scans([good], *grid, sigma=-1.0)
    with pytest.raises(InvalidValueError, match="shape"):
        S.merge_scans([good], grid[0], grid[1], (0, 5))
