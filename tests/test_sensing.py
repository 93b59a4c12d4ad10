"""Sensing: render a known surface through a distorted camera and ingest it back;
calibrations, readers, bags, pose fitting, the simulated world, the closed loop."""

import json
import math
import os

import numpy as np
import pytest

import plastr
from plastr import sensing as S
from plastr._core import render_depth
from plastr.cli import main
from plastr.real.closed_loop import run_closed_loop
from plastr.real.world import World

RATIONAL = [0.35, 0.12, 0.0008, -0.0006, 0.004, 0.7, 0.2, 0.02]  # k1 k2 p1 p2 k3 k4 k5 k6


def tilted(point, distance, tilt):
    """A camera ``distance`` m from the surface point, tilted ``tilt`` rad about x."""
    c, s = math.cos(tilt), math.sin(tilt)
    rx = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    t = np.eye(4)
    t[:3, :3] = np.diag([1.0, -1.0, -1.0]) @ rx
    t[:3, 3] = np.asarray([point[0], point[1], 0.0]) - t[:3, 2] * distance
    return t


@pytest.fixture(scope="module")
def wall():
    return plastr.scenarios.builtin(4, "margin")


@pytest.fixture(scope="module")
def camera():
    return S.CameraModel(504.0, 504.2, 321.3, 288.9, 640, 576, RATIONAL)


def rmse_mm(a, b):
    return float(np.sqrt(np.mean((a - b) ** 2)) * 1e3)


def test_a_known_surface_comes_back_through_a_distorted_camera(wall, camera):
    em = wall.elevation_map
    pose = tilted((0.65, 0.45), 0.9, math.radians(12))
    depth = render_depth(camera, pose, em).astype(np.float32)  # float metres, NaN invalid
    assert np.isfinite(depth).mean() > 0.6, "the wall fills most of the tilted camera's view"
    emap, mask = S.depth_to_elevation(depth, camera, pose, em.resolution, em.origin, em.shape)
    x0, y0, x1, y1 = wall.work_area
    r0, r1 = int(y0 / em.resolution), int(y1 / em.resolution)
    c0, c1 = int(x0 / em.resolution), int(x1 / em.resolution)
    err = rmse_mm(emap.data[r0:r1, c0:c1], em.data[r0:r1, c0:c1])
    assert err <= 0.3, err
    assert mask.mean() > 0.5 and emap.shape == em.shape


def test_uint16_depth_with_noise_is_beaten_by_the_median_of_frames(wall, camera):
    em = wall.elevation_map
    pose = S.looking_at((0.65, 0.45), 0.9)
    frames = []
    for seed in range(7):
        d = render_depth(camera, pose, em, sigma=0.001, quantum=0.001, dropout=0.01, seed=seed)
        frames.append(np.where(np.isfinite(d), np.round(d * 1000), 0).astype(np.uint16))
    one, _ = S.depth_to_elevation(frames[0], camera, pose, em.resolution, em.origin, em.shape)
    many, _ = S.depth_to_elevation(S.median_depth(frames), camera, pose, em.resolution, em.origin, em.shape)
    e1, e7 = rmse_mm(one.data, em.data), rmse_mm(many.data, em.data)
    assert e7 < e1 and e7 <= 0.5, (e1, e7)


def k4a_json(path):
    """A raw calibration in the Sensor SDK's layout (values normalised to the sensor)."""
    params = [0.5021, 0.5103, 0.4921, 0.4923, 0.45, 0.11, 0.003, 0.78, 0.19, 0.016, 0.0, 0.0, -0.0001, 0.0002]
    data = {
        "CalibrationInformation": {
            "Cameras": [
                {
                    "Intrinsics": {
                        "ModelParameterCount": 14,
                        "ModelParameters": params,
                        "ModelType": "CALIBRATION_LensDistortionModelBrownConrady",
                    },
                    "Location": "CALIBRATION_CameraLocationD0",
                    "Purpose": "CALIBRATION_CameraPurposeDepth",
                    "SensorHeight": 1024,
                    "SensorWidth": 1024,
                    "Rt": {"Rotation": [1, 0, 0, 0, 1, 0, 0, 0, 1], "Translation": [0, 0, 0]},
                },
                {
                    "Intrinsics": {"ModelParameterCount": 14, "ModelParameters": [0.5] * 14},
                    "Location": "CALIBRATION_CameraLocationPV0",
                    "Purpose": "CALIBRATION_CameraPurposePhotoVideo",
                },
            ]
        }
    }
    path.write_text(json.dumps(data))
    return params


def test_k4a_calibration_json_gives_the_mode_intrinsics(tmp_path):
    p = k4a_json(tmp_path / "calib.json")
    nfov = S.CameraModel.from_k4a_json(tmp_path / "calib.json", "NFOV_UNBINNED")
    assert (nfov.width, nfov.height) == (640, 576)
    assert nfov.fx == pytest.approx(p[2] * 1024) and nfov.fy == pytest.approx(p[3] * 1024)
    assert nfov.cx == pytest.approx(p[0] * 1024 - 192 - 0.5) and nfov.cy == pytest.approx(p[1] * 1024 - 180 - 0.5)
    # OpenCV order: k1 k2 p1 p2 k3 k4 k5 k6 from the SDK's k1..k6, codx, cody, p2, p1
    assert nfov.distortion == pytest.approx([p[4], p[5], p[13], p[12], p[6], p[7], p[8], p[9]])
    binned = S.CameraModel.from_k4a_json(tmp_path / "calib.json", "WFOV_2X2BINNED")
    assert (binned.width, binned.height) == (512, 512) and binned.fx == pytest.approx(p[2] * 512)
    with pytest.raises(S.SensingError, match="unknown Azure Kinect depth mode 'NFOV'"):
        S.CameraModel.from_k4a_json(tmp_path / "calib.json", "NFOV")
    (tmp_path / "bad.json").write_text('{"CalibrationInformation": {"Cameras": []}}')
    with pytest.raises(S.SensingError, match="no depth camera"):
        S.CameraModel.from_k4a_json(tmp_path / "bad.json")


def test_camera_info_in_ros1_and_ros2_spelling():
    ros1 = {
        "K": [500, 0, 320, 0, 501, 240, 0, 0, 1],
        "D": [0.1, -0.2, 0.001, 0.002, 0.05],
        "distortion_model": "plumb_bob",
        "width": 640,
        "height": 480,
    }
    ros2 = {k.lower() if len(k) == 1 else k: v for k, v in ros1.items()}
    for msg in (ros1, ros2):
        c = S.CameraModel.from_camera_info(msg)
        assert (c.fx, c.fy, c.cx, c.cy, c.width, c.height) == (500, 501, 320, 240, 640, 480)
        assert c.distortion[:5] == pytest.approx([0.1, -0.2, 0.001, 0.002, 0.05])
    with pytest.raises(S.SensingError, match="equidistant"):
        S.CameraModel.from_camera_info({**ros1, "distortion_model": "equidistant"})


def test_project_agrees_with_opencv_conventions(camera):
    uv = camera.project([[0.0, 0.0, 1.0], [0.1, -0.05, 0.8], [0, 0, -1]])
    assert uv[0] == pytest.approx([camera.cx, camera.cy])
    x, y = 0.1 / 0.8, -0.05 / 0.8
    k1, k2, p1, p2, k3, k4, k5, k6 = RATIONAL
    r2 = x * x + y * y
    radial = (1 + k1 * r2 + k2 * r2**2 + k3 * r2**3) / (1 + k4 * r2 + k5 * r2**2 + k6 * r2**3)
    xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    assert uv[1] == pytest.approx([camera.fx * xd + camera.cx, camera.fy * yd + camera.cy])
    assert np.isnan(uv[2]).all()


def test_the_pose_of_a_bare_surface_is_fitted(camera):
    bare = plastr.ElevationMap(np.zeros((300, 433)), 0.003)
    truth = tilted((0.65, 0.45), 0.85, math.radians(15))
    d = render_depth(camera, truth, bare, sigma=0.0005, seed=1)
    fitted = S.fit_surface_pose(d, camera)
    # the same plane: the fitted frame's z = 0 is the true z = 0
    rel = fitted @ np.linalg.inv(truth)
    assert abs(rel[2, 3]) < 1e-4 and abs(rel[2, 2]) > 1 - 1e-6
    assert fitted[2, 3] == pytest.approx(truth[2, 3], abs=1e-4)  # the camera's height above the plane


def test_readers(tmp_path, wall, camera):
    from PIL import Image

    depth = render_depth(camera, S.looking_at((0.65, 0.45), 0.9), wall.elevation_map, quantum=0.001)
    mm = np.where(np.isfinite(depth), np.round(depth * 1000), 0).astype(np.uint16)
    Image.fromarray(mm).save(tmp_path / "d.png")
    assert np.array_equal(S.read_depth(tmp_path / "d.png"), mm)
    np.save(tmp_path / "d.npy", mm)
    np.savez(tmp_path / "d.npz", depth=depth, other=np.zeros(3))
    assert np.array_equal(S.read_depth(tmp_path / "d.npy"), mm)
    assert np.array_equal(S.read_depth(tmp_path / "d.npz"), depth, equal_nan=True)
    Image.fromarray(np.zeros((4, 4), np.uint8)).save(tmp_path / "rgb.png")
    with pytest.raises(S.SensingError, match="16-bit"):
        S.read_depth(tmp_path / "rgb.png")
    pts = np.random.default_rng(0).normal(size=(50, 3))
    header = (
        "ply\nformat {}\nelement vertex 50\nproperty float x\nproperty float y\nproperty float z\n"
        "property uchar r\nend_header\n"
    )
    (tmp_path / "a.ply").write_text(header.format("ascii 1.0") + "".join(f"{a} {b} {c} 7\n" for a, b, c in pts))
    assert np.allclose(S.read_ply(tmp_path / "a.ply"), pts, atol=1e-6)
    rec = np.zeros(50, dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("r", "u1")])
    rec["x"], rec["y"], rec["z"] = pts.T
    (tmp_path / "b.ply").write_bytes(header.format("binary_little_endian 1.0").encode() + rec.tobytes())
    assert np.allclose(S.read_ply(tmp_path / "b.ply"), pts.astype(np.float32))
    (tmp_path / "c.ply").write_bytes(header.format("binary_little_endian 1.0").encode() + rec.tobytes()[:100])
    with pytest.raises(S.SensingError, match="truncated"):
        S.read_ply(tmp_path / "c.ply")


def rosbags_or_skip():
    if os.environ.get("PLASTR_REQUIRE_ROSBAGS") == "1":
        import rosbags
    else:
        rosbags = pytest.importorskip("rosbags")
    return rosbags


def test_a_bag_written_with_rosbags_is_read_back(tmp_path, camera, wall):
    rosbags_or_skip()
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    stamp = T["builtin_interfaces/msg/Time"](sec=1, nanosec=0)
    header = T["std_msgs/msg/Header"](stamp=stamp, frame_id="depth_camera_link")
    depth = render_depth(camera, S.looking_at((0.65, 0.45), 0.9), wall.elevation_map, quantum=0.001)
    mm = np.where(np.isfinite(depth), np.round(depth * 1000), 0).astype(np.uint16)
    img = T["sensor_msgs/msg/Image"](
        header=header,
        height=576,
        width=640,
        encoding="16UC1",
        is_bigendian=0,
        step=1280,
        data=np.frombuffer(mm.tobytes(), dtype=np.uint8),
    )
    roi = T["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
    info = T["sensor_msgs/msg/CameraInfo"](
        header=header,
        height=576,
        width=640,
        distortion_model="rational_polynomial",
        d=np.array(camera.distortion),
        k=np.array([camera.fx, 0, camera.cx, 0, camera.fy, camera.cy, 0, 0, 1.0]),
        r=np.eye(3).ravel(),
        p=np.zeros(12),
        binning_x=0,
        binning_y=0,
        roi=roi,
    )
    pts = np.random.default_rng(1).normal(size=(20, 3)).astype(np.float32)
    field = T["sensor_msgs/msg/PointField"]
    cloud = T["sensor_msgs/msg/PointCloud2"](
        header=header,
        height=1,
        width=20,
        fields=[field(name=n, offset=4 * i, datatype=7, count=1) for i, n in enumerate("xyz")],
        is_bigendian=False,
        point_step=12,
        row_step=240,
        data=np.frombuffer(pts.tobytes(), dtype=np.uint8),
        is_dense=True,
    )
    with Writer(tmp_path / "bag", version=9) as w:
        for topic, msg, typ in [
            ("/depth/image_raw", img, "sensor_msgs/msg/Image"),
            ("/depth/camera_info", info, "sensor_msgs/msg/CameraInfo"),
            ("/points", cloud, "sensor_msgs/msg/PointCloud2"),
        ]:
            conn = w.add_connection(topic, typ, typestore=ts)
            w.write(conn, 1_000_000_000, ts.serialize_cdr(msg, typ))
    data = S.read_bag(tmp_path / "bag", "/depth/image_raw")
    assert len(data.frames) == 1 and np.array_equal(data.frames[0], mm)
    assert data.camera == camera
    assert np.allclose(S.read_bag(tmp_path / "bag", "/points").clouds[0], pts)
    with pytest.raises(S.SensingError, match="no topic '/rgb'"):
        S.read_bag(tmp_path / "bag", "/rgb")
    with pytest.raises(S.SensingError, match="not Image or PointCloud2"):
        S.read_bag(tmp_path / "bag", "/depth/camera_info")


@pytest.mark.parametrize(
    "call, match",
    [
        (
            lambda c: S.depth_to_elevation(np.zeros((10, 10), np.float32), c, np.eye(4), 0.003, (0, 0), (5, 5)),
            "no valid pixel",
        ),
        (
            lambda c: S.depth_to_elevation(np.ones((10, 10), np.float32), c, np.eye(4), 0.003, (0, 0), (5, 5)),
            r"depth has shape \(10, 10\) but the camera is 640 x 576",
        ),
        (
            lambda c: S.depth_to_elevation(np.ones((576, 640), np.int32), c, np.eye(4), 0.003, (0, 0), (5, 5)),
            "uint16 millimetres or float32/float64 metres",
        ),
        (
            lambda c: S.depth_to_elevation(np.ones((576, 640), np.float32), c, np.eye(4), 0.003, (0, 0), (0, 5)),
            "shape must be two positive",
        ),
        (
            lambda c: S.depth_to_elevation(np.ones((576, 640), np.float32), c, np.eye(4) * 2, 0.003, (0, 0), (5, 5)),
            "surface_from_camera",
        ),
        (
            lambda c: S.depth_to_elevation(np.ones((576, 640), np.float32), c, np.eye(4), 0.003),
            "origin=.*shape=.*required",
        ),
        (lambda c: S.CameraModel(500, 500, 320, 240, 640, 480, [0.1, 0.2, 0.3]), "0, 4, 5 or 8 coefficients"),
        (lambda c: S.CameraModel(-5, 500, 320, 240, 640, 480), "fx must be a finite focal length"),
        (lambda c: S.CameraModel(500, 500, 320, 240, 0, 480), "image size"),
        (lambda c: S.median_depth([]), "at least one frame"),
    ],
)
def test_bad_sensing_input(camera, call, match):
    with pytest.raises((ValueError, TypeError), match=match) as e:
        call(camera)
    assert isinstance(e.value, plastr.PlastrError)


def test_the_world_keeps_its_books_and_is_not_the_model(wall):
    w = World(wall, seed=3)
    sim = plastr.Simulator(wall)
    total = w.ledger().total
    for s in [((0.3, 0.2), (0.3, 0.7)), ((0.5, 0.7), (0.5, 0.2)), ((0.2, 0.4), (1.0, 0.45)), ((0.8, 0.2), (0.8, 0.7))]:
        w.sweep(*s)
        sim.sweep(*s)
    assert w.ledger().total == pytest.approx(total, rel=1e-9)
    assert w.lost > 0 and not np.array_equal(w.elevation, sim.elevation)
    again = World(wall, seed=3)
    for s in [((0.3, 0.2), (0.3, 0.7)), ((0.5, 0.7), (0.5, 0.2)), ((0.2, 0.4), (1.0, 0.45)), ((0.8, 0.2), (0.8, 0.7))]:
        again.sweep(*s)
    assert np.array_equal(again.elevation, w.elevation), "deterministic for a seed"
    frames = w.sense(2)
    assert frames[0].dtype == np.uint16 and frames[0].shape == (576, 640) and (frames[0] == 0).any()
    assert not np.array_equal(frames[0], frames[1]), "fresh noise per frame"
    with pytest.raises(plastr.InvalidValueError, match="edge_spill"):
        World(wall, edge_spill=2.0)


def test_the_closed_loop_trowels_the_measured_wall(wall):
    # high-to-low: a planner that reads the map (its highest and lowest cells), in one step
    ep = run_closed_loop(wall, plastr.planner("high-to-low"), actions=2, seed=1)
    assert len(ep.metrics) == 3 and ep.final.completed_area > ep.metrics[0].completed_area
    sim = plastr.run_episode(wall, plastr.planner("high-to-low"), actions=2)
    assert ep.metrics[0].as_dict() == sim.metrics[0].as_dict(), "both start from the true wall"
    assert ep.sweeps != sim.sweeps, "the planner sees the measured wall, not the true one"


def test_experiment_in_the_real_world_replays_exactly(tmp_path):
    out = tmp_path / "real"
    # two episodes, each replayed in its own world (random: a cheap planner whose sweeps are not strips')
    exp = plastr.run_experiment(
        out, count=1, planners="strips,random", actions=2, workers=1, world="real", progress=False
    )
    assert all(r.world == "real" for r in exp.records)
    from plastr.experiments.driver import replay

    for r in exp.records:
        state = replay(r)
        for s, m in zip(r.sweeps, r.metrics[1:]):
            state.sweep(s.start, s.goal)
            assert state.metrics().as_dict() == m.as_dict()
    assert (out / "progress-strips.png").exists()
    with pytest.raises(plastr.ExperimentError, match="'real' world, not 'sim'"):
        plastr.run_experiment(out, count=1, planners="strips", actions=2, progress=False)


def test_ingest_cli_writes_a_scenario(tmp_path, wall, capsys):
    k4a_json(tmp_path / "calib.json")
    cam = S.CameraModel.from_k4a_json(tmp_path / "calib.json")
    pose = S.looking_at((0.65, 0.45), 0.9)
    em = wall.elevation_map
    for i in range(3):
        d = render_depth(cam, pose, em, sigma=0.001, quantum=0.001, seed=i)
        np.save(tmp_path / f"d{i}.npy", np.where(np.isfinite(d), np.round(d * 1000), 0).astype(np.uint16))
    np.save(tmp_path / "pose.npy", pose)
    args = [
        "ingest",
        "--depth",
        *[str(tmp_path / f"d{i}.npy") for i in range(3)],
        "--camera",
        str(tmp_path / "calib.json"),
        "--pose",
        str(tmp_path / "pose.npy"),
        "--origin",
        "0",
        "0",
        "--shape",
        *map(str, em.shape),
        "--work-area",
        *map(str, wall.work_area),
        "--out",
        str(tmp_path / "wall.npz"),
    ]
    assert main(args) == 0
    assert "measured" in capsys.readouterr().out
    back = plastr.Scene.load(tmp_path / "wall.npz")
    assert back.work_area == wall.work_area
    assert rmse_mm(back.elevation_map.data, em.data) < 0.8
    assert main(args[:-2] + ["--mode", "NFOV", "--out", str(tmp_path / "x.npz")]) == 2
    assert "unknown Azure Kinect depth mode" in capsys.readouterr().err
    assert not (tmp_path / "x.npz").exists()


def test_the_worlds_frames_are_seeded_in_the_core(wall):
    a, b = World(wall, seed=4), World(wall, seed=4)
    assert a.seed == 4 and World(wall).seed == 0
    fa, fb = a.sense(2), b.sense(1) + b.sense(1)
    assert all(np.array_equal(x, y) for x, y in zip(fa, fb)), "frame n's noise depends on (seed, n) only"
    assert not np.array_equal(fa[0], World(wall, seed=5).sense(1)[0])
    with pytest.raises(plastr.InvalidValueError, match="dropout"):
        a._world.render_depth(a.camera, a.camera_pose, dropout=2.0)


def test_points_in_the_camera_frame_are_moved_to_the_surface_in_the_core():
    pose = S.looking_at((0.05, 0.05), 0.5)
    surface = np.array([[0.01, 0.02, 0.003], [0.07, 0.04, 0.004]])
    camera = (surface - pose[:3, 3]) @ pose[:3, :3]  # the inverse transform, row by row
    ref, m1 = S.points_to_elevation(surface, 0.03, (0.0, 0.0), (3, 3))
    got, m2 = S.points_to_elevation(camera, 0.03, (0.0, 0.0), (3, 3), surface_from_camera=pose)
    assert np.array_equal(m1, m2) and np.allclose(got.data, ref.data, atol=1e-12)
