"""plastr.robot.cameras without hardware: the RealSense backend through pyrealsense2 itself
(recordings of a ``software_device`` made with the SDK's recorder and played back by
``realsense:FILE``), the folder format's round trip, the simulated world's camera, and
the clear errors of what cannot run here (pyk4a, which needs the Azure Kinect SDK;
a live camera)."""

import enum
import json
import os
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import plastr
from plastr import sensing as S
from plastr.errors import DeviceError, InvalidTypeError, InvalidValueError, MissingExtraError, SensingError
from plastr.robot import cameras as C

K4A_FIXTURE = Path(__file__).parent / "data" / "k4a" / "TestCalibration.json"
W, H = 64, 48
INTRINSICS = dict(fx=50.1, fy=50.3, ppx=31.5, ppy=23.7)
COEFFS = [0.1, -0.05, 0.001, 0.002, 0.01]


def realsense_or_skip():
    if os.environ.get("PLASTR_REQUIRE_REALSENSE") == "1":
        import pyrealsense2 as rs  # scripts/test.sh: must run (libusb-1.0 from .ci/run)
    else:
        rs = pytest.importorskip("pyrealsense2", reason="pyrealsense2 missing or without libusb-1.0")
    return rs


def plane_and_bump(i, zero_every=7):
    """A depth image in units: a tilted plane about 0.9 m with a Gaussian bump that
    moves with ``i``, and invalid pixels (0) on a lattice."""
    y, x = np.mgrid[0:H, 0:W]
    d = 9000 + 3 * x - 2 * y + 400 * np.exp(-((x - 20 - i) ** 2 + (y - 24) ** 2) / 40.0)
    d = np.round(d).astype(np.uint16)
    d[(y * W + x) % zero_every == 0] = 0
    return d


def software_depth(rs, units=0.0001, model="brown_conrady", coeffs=COEFFS):
    """A pyrealsense2 ``software_device`` with one depth sensor (``units`` m per unit)
    and a z16 stream of the intrinsics above with distortion ``model``: (device,
    sensor, profile)."""
    dev = rs.software_device()
    sensor = dev.add_sensor("Depth")
    intr = rs.intrinsics()
    intr.width, intr.height = W, H
    intr.fx, intr.fy, intr.ppx, intr.ppy = INTRINSICS["fx"], INTRINSICS["fy"], INTRINSICS["ppx"], INTRINSICS["ppy"]
    intr.model = getattr(rs.distortion, model)
    intr.coeffs = list(coeffs)
    vs = rs.video_stream()
    vs.type, vs.index, vs.uid = rs.stream.depth, 0, 0
    vs.width, vs.height, vs.fps, vs.bpp, vs.fmt = W, H, 30, 2, rs.format.z16
    vs.intrinsics = intr
    profile = sensor.add_video_stream(vs)
    sensor.add_read_only_option(rs.option.depth_units, units)
    return dev, sensor, profile


def inject(rs, sensor, profile, image, i):
    f = rs.software_video_frame()
    f.pixels, f.stride, f.bpp = image, W * 2, 2
    f.timestamp, f.domain, f.frame_number = i * 33.3, rs.timestamp_domain.hardware_clock, i
    f.profile = profile.as_video_stream_profile()
    sensor.on_video_frame(f)


def record(rs, path, images, **stream):
    """``images`` (uint16, H × W) recorded with the SDK's own recorder from a
    :func:`software_depth` device."""
    dev, sensor, profile = software_depth(rs, **stream)
    recorder = rs.recorder(str(path), dev)
    queue = rs.frame_queue(len(images) + 1)
    sensor.open(profile)
    sensor.start(queue)
    for i, image in enumerate(images):
        inject(rs, sensor, profile, image, i)
        assert queue.wait_for_frame(2000).get_frame_number() == i
    sensor.stop()
    sensor.close()
    del recorder  # the recorder writes the file out as it goes
    return path


def metres(image, per_metre):
    """The nearest float64 to image / per_metre."""
    out = image.astype(np.float64) / per_metre
    out[image == 0] = np.nan
    return out


def test_a_realsense_recording_plays_back_pixel_for_pixel_in_metres(tmp_path):
    rs = realsense_or_skip()
    images = [plane_and_bump(i) for i in range(4)]
    path = record(rs, tmp_path / "wall.db3", images)
    with C.open_camera(f"realsense:{path}") as cam:
        assert cam.name == f"realsense:{path}" and cam.depth_units == 0.0001
        # the intrinsics as the SDK keeps them (float32), OpenCV's model
        f32 = [float(np.float32(v)) for v in (50.1, 50.3, 31.5, 23.7)]
        assert cam.model == S.CameraModel(*f32, W, H, [float(np.float32(c)) for c in COEFFS])
        assert isinstance(cam.model, S.CameraModel)
        first = cam.capture(3)
        last = cam.capture(1)
        for got, want in zip(first + last, images):
            assert got.dtype == np.float64 and got.shape == (H, W)
            np.testing.assert_array_equal(got, metres(want, 10000))
        with pytest.raises(DeviceError, match="recording ended"):
            cam.capture(1)
    # the model projects as the SDK does (its float32 arithmetic: 1e-3 px)
    intr = rs.intrinsics()
    intr.width, intr.height, intr.fx, intr.fy, intr.ppx, intr.ppy = W, H, *f32
    intr.model, intr.coeffs = rs.distortion.brown_conrady, COEFFS
    points = np.array([[0.3, -0.2, 1.0], [-0.25, 0.18, 0.9], [0.0, 0.0, 1.2], [0.4, 0.3, 1.1]])
    sdk = [rs.rs2_project_point_to_pixel(intr, list(p)) for p in points]
    np.testing.assert_allclose(cam.model.project(points), sdk, atol=1e-3)


def test_a_slow_caller_still_gets_every_recorded_frame_in_order(tmp_path):
    rs = realsense_or_skip()
    images = [plane_and_bump(i) for i in range(6)]
    path = record(rs, tmp_path / "slow.db3", images)
    with C.open_camera(f"realsense:{path}") as cam:
        got = []
        for _ in images:  # recorded at 30 fps, taken at under 10: real-time playback would skip frames
            got += cam.capture(1)
            time.sleep(0.1)
    np.testing.assert_array_equal(got, [metres(im, 10000) for im in images])


def test_millimetre_depth_units_come_out_exactly_as_as_metres_reads_millimetres(tmp_path):
    rs = realsense_or_skip()
    image = plane_and_bump(0) // 10  # ~0.9 m in millimetres
    path = record(rs, tmp_path / "mm.db3", [image], units=0.001, model="none", coeffs=[0] * 5)
    with C.open_camera(f"realsense:{path}") as cam:
        # the SDK keeps 0.001 as float32 (0.0010000000475); plastr takes the 0.001 it was set to
        assert cam.depth_units == 0.001
        (got,) = cam.capture(1)
    np.testing.assert_array_equal(got, S.as_metres(image))
    assert cam.model.distortion == [0.0] * 8


@pytest.mark.parametrize(
    "model, coeffs, accepted",
    [
        ("none", [0.3, 0, 0, 0, 0], True),  # the SDK ignores the coefficients of "none"
        ("modified_brown_conrady", [0] * 5, True),  # all zero: a pinhole
        ("inverse_brown_conrady", [0] * 5, True),
        ("modified_brown_conrady", COEFFS, False),
        ("inverse_brown_conrady", COEFFS, False),
        ("kannala_brandt4", [0.1, 0.01, 0, 0, 0], False),
        ("kannala_brandt4", [0] * 5, False),  # zero coefficients: an equidistant fisheye, no pinhole
        ("ftheta", [0.9, 0, 0, 0, 0], False),
    ],
)
def test_realsense_distortion_models_map_to_a_pinhole_or_are_refused_by_name(tmp_path, model, coeffs, accepted):
    rs = realsense_or_skip()
    path = record(rs, tmp_path / f"{model}.db3", [plane_and_bump(0)], model=model, coeffs=coeffs)
    if accepted:
        with C.open_camera(f"realsense:{path}") as cam:
            assert cam.model.distortion == [0.0] * 8
            assert cam.model.fx == float(np.float32(50.1))
    else:
        with pytest.raises(SensingError, match=f"distortion model '{model}'"):
            C.open_camera(f"realsense:{path}")


def test_a_live_stream_gives_fresh_frames_and_silence_is_a_timeout():
    """A software_device is a live device to the backend: frames injected into it
    reach ``capture`` through the SDK, as a camera's would."""
    rs = realsense_or_skip()
    dev, sensor, profile = software_depth(rs)
    with C.RealSenseCamera(dev, "soft", timeout=0.3) as cam:
        assert cam.model.fx == float(np.float32(50.1)) and cam.depth_units == 0.0001
        start = time.monotonic()
        with pytest.raises(DeviceError, match=r"soft: no depth frame within 0.3 s \(frame 1 of 1\).*connected"):
            cam.capture(1)
        assert 0.3 <= time.monotonic() - start < 2
        for i in range(3):  # queued before the capture: stale, dropped
            inject(rs, sensor, profile, plane_and_bump(i), i)
        images = [plane_and_bump(10), plane_and_bump(11)]

        def later():
            time.sleep(0.1)
            for i, im in enumerate(images):
                inject(rs, sensor, profile, im, 10 + i)
                time.sleep(0.02)

        feeder = threading.Thread(target=later)
        feeder.start()
        got = cam.capture(2)
        feeder.join()
        np.testing.assert_array_equal(got, [metres(im, 10000) for im in images])
        with pytest.raises(DeviceError, match=r"frame 1 of 1"):  # nothing since
            cam.capture(1)


def test_realsense_files_that_cannot_play_are_clear_errors(tmp_path):
    rs = realsense_or_skip()
    with pytest.raises(FileNotFoundError, match="no RealSense recording at"):
        C.open_camera(f"realsense:{tmp_path / 'none.db3'}")
    for name in ("garbage.db3", "garbage.bag"):
        (tmp_path / name).write_bytes(b"not a recording")
        with pytest.raises(SensingError, match=f"{name}: not a RealSense recording.*{rs.__version__}"):
            C.open_camera(f"realsense:{tmp_path / name}")
    with pytest.raises(InvalidValueError, match="timeout must be > 0"):
        C.RealSenseCamera.playback(record(rs, tmp_path / "t.db3", [plane_and_bump(0)]), timeout=0)


def test_a_live_realsense_without_a_camera_says_what_to_check():
    rs = realsense_or_skip()
    if len(rs.context().query_devices()):
        pytest.skip("a RealSense camera is connected")
    with pytest.raises(DeviceError, match="no RealSense camera found: check.*USB 3.*rs-enumerate-devices"):
        C.open_camera("realsense")


def test_without_pyrealsense2_the_error_says_what_to_install(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "pyrealsense2", None)
    for spec in ("realsense", "realsense:x.db3"):
        with pytest.raises(MissingExtraError, match=r"pip install 'plastr\[realsense\]'.*libusb-1.0-0"):
            C.open_camera(spec)
    # installed, but its shared library does not load (the libusb-1.0 it links is missing)
    fake = tmp_path / "pyrealsense2"
    fake.mkdir()
    (fake / "__init__.py").write_text("raise ImportError('libusb-1.0.so.0: cannot open shared object file')\n")
    monkeypatch.delitem(sys.modules, "pyrealsense2")
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(MissingExtraError, match=r"installed but does not load \(libusb-1.0.so.0.*libusb-1.0-0"):
        C.open_camera("realsense")


# ----------------------------------------------------------------------------- Azure Kinect


def test_without_pyk4a_the_error_names_the_sdk_and_pyk4a():
    try:
        import pyk4a  # noqa: F401
    except (ImportError, OSError):
        pass
    else:
        pytest.skip("pyk4a is installed")
    for spec in ("k4a", "k4a:wall.mkv"):
        with pytest.raises(MissingExtraError, match="Azure Kinect Sensor SDK.*Orbbec.*then pip install pyk4a"):
            C.open_camera(spec)


class FakePyK4A:
    """pyk4a 1.5's playback API as its source has it (``PyK4APlayback.open``,
    ``configuration["depth_mode"]``, ``calibration_raw``, ``get_next_capture`` raising
    EOFError at the end, captures whose ``depth`` may be None): the plumbing of the
    k4a backend, not the SDK, which is not packaged for these machines."""

    class K4AException(Exception):
        pass

    class K4ATimeoutException(K4AException):
        pass

    DepthMode = enum.IntEnum("DepthMode", "OFF NFOV_2X2BINNED NFOV_UNBINNED PASSIVE_IR", start=0)

    def __init__(self, captures, mode="NFOV_UNBINNED"):
        fake = self

        class Capture:
            def __init__(self, depth):
                self.depth = depth

        class PyK4APlayback:
            def __init__(self, path):
                self.path, self.captures, self.closed = path, [Capture(d) for d in captures], None

            def open(self):
                self.closed = False

            def close(self):
                self.closed = True

            @property
            def configuration(self):
                return {"depth_mode": fake.DepthMode[mode]}

            @property
            def calibration_raw(self):
                return K4A_FIXTURE.read_text()

            def get_next_capture(self):
                if not self.captures:
                    raise EOFError()
                return self.captures.pop(0)

        self.PyK4APlayback = PyK4APlayback


def test_the_k4a_backend_replays_a_recording_with_the_sdk_calibration(monkeypatch, tmp_path):
    images = [plane_and_bump(i)[:8, :8] // 10 for i in range(3)]
    monkeypatch.setitem(sys.modules, "pyk4a", FakePyK4A([images[0], None, images[1], images[2]]))
    (tmp_path / "wall.mkv").write_bytes(b"")
    with C.open_camera(f"k4a:{tmp_path / 'wall.mkv'}") as cam:
        assert cam.model == S.CameraModel.from_k4a_json(K4A_FIXTURE, "NFOV_UNBINNED")
        assert cam.model.lens == "rational_6kt"
        got = cam.capture(2)  # the capture without a depth image is skipped
        np.testing.assert_array_equal(got, images[:2])
        with pytest.raises(DeviceError, match="recording ended.*frame 2 of 2"):
            cam.capture(2)
    assert cam._device.closed
    monkeypatch.setitem(sys.modules, "pyk4a", FakePyK4A([], mode="PASSIVE_IR"))
    with pytest.raises(SensingError, match="PASSIVE_IR has no depth"):
        C.open_camera(f"k4a:{tmp_path / 'wall.mkv'}")
    with pytest.raises(FileNotFoundError, match="no Azure Kinect recording"):
        C.open_camera(f"k4a:{tmp_path / 'none.mkv'}")


# ----------------------------------------------------------------------------- folder


def k4a_model():
    """A camera with every field set: Rational 6KT, centre of distortion, metric radius."""
    return S.CameraModel.from_k4a_json(K4A_FIXTURE, "NFOV_2X2BINNED")


@pytest.mark.parametrize(
    "model",
    [
        S.CameraModel(504.0, 504.2, 321.3, 288.9, 640, 576, [0.05, -0.02, 0.0005, -0.0003, 0.001]),
        S.CameraModel(1.0 / 3.0, 2.0 / 7.0, 0.1, 0.2, 5, 4),
        k4a_model(),
    ],
)
def test_a_camera_model_round_trips_exactly_through_its_json(model):
    doc = json.loads(json.dumps(model.to_json()))
    back = S.CameraModel.from_json(doc)
    assert back == model and back.to_json() == model.to_json()
    assert list(doc) == list(S.CameraModel.JSON_KEYS)
    for k in S.CameraModel.JSON_KEYS:  # bit for bit, every field (inf stays inf through null)
        assert getattr(back, k) == getattr(model, k), k


def test_a_camera_model_json_names_what_is_wrong():
    doc = k4a_model().to_json()
    with pytest.raises(InvalidValueError, match="unknown camera model key 'fov'"):
        S.CameraModel.from_json({**doc, "fov": 1.0})
    with pytest.raises(InvalidValueError, match="has no 'cy'"):
        S.CameraModel.from_json({k: v for k, v in doc.items() if k != "cy"})
    with pytest.raises(SensingError, match='unknown lens model "fisheye"'):
        S.CameraModel.from_json({**doc, "lens": "fisheye"})
    with pytest.raises(InvalidTypeError, match="JSON object"):
        S.CameraModel.from_json([1, 2])
    assert (
        S.CameraModel.from_json({"fx": 1, "fy": 1, "cx": 0, "cy": 0, "width": 2, "height": 2}).lens == "brown_conrady"
    )


def test_a_folder_of_captures_replays_what_was_recorded(tmp_path):
    model = k4a_model()
    h, w = model.height, model.width
    rng = np.random.default_rng(3)
    mm = [rng.integers(0, 3000, (h, w)).astype(np.uint16) for _ in range(3)]
    m = rng.uniform(0.5, 1.0, (2, h, w)).astype(np.float32)
    m[0, 3, 4] = np.nan
    folder = tmp_path / "run" / "captures"
    assert C.record_frames(folder, 0, mm, model) == folder / "frames-00000.npz"
    C.record_frames(folder, 7, list(m), model)  # gaps in the indices are fine
    C.record_frames(folder, 3, mm[:1], model)
    assert json.loads((folder / "camera.json").read_text()) == model.to_json()
    with C.open_camera(f"folder:{folder}") as cam:
        assert cam.model == model and cam.name == f"folder:{folder}"
        np.testing.assert_array_equal(cam.capture(3), mm)
        (got,) = cam.capture(1)
        assert got.dtype == np.uint16
        np.testing.assert_array_equal(got, mm[0])
        C.record_frames(folder, 9, mm[1:2], model)  # written while replaying: still replayed
        second = cam.capture(1)  # fewer frames than the capture holds: the first ones
        assert second[0].dtype == np.float32
        np.testing.assert_array_equal(second, m[:1])
        np.testing.assert_array_equal(cam.capture(1), mm[1:2])
        with pytest.raises(DeviceError, match="recording ended after 4 capture"):
            cam.capture(1)
    # the same index again replaces that capture
    C.record_frames(folder, 0, mm[2:3], model)
    with C.open_camera(f"folder:{folder}") as cam:
        np.testing.assert_array_equal(cam.capture(1), mm[2:3])
        with pytest.raises(DeviceError, match="holds 1 frame.*2 asked for"):
            cam.capture(2)


def test_record_frames_refuses_what_it_could_not_replay(tmp_path):
    model = S.CameraModel(50.0, 50.0, 3.5, 2.5, 8, 6)
    ok = [np.ones((6, 8), np.uint16)]
    with pytest.raises(InvalidValueError, match=r"frame 0 has shape \(8, 6\).*\(6, 8\)"):
        C.record_frames(tmp_path, 0, [np.ones((8, 6), np.uint16)], model)
    with pytest.raises(InvalidTypeError, match="dtype int64"):
        C.record_frames(tmp_path, 0, [np.ones((6, 8), np.int64)], model)
    with pytest.raises(InvalidValueError, match="share one dtype"):
        C.record_frames(tmp_path, 0, [ok[0], ok[0].astype(np.float32)], model)
    with pytest.raises(InvalidValueError, match="number of frames must lie in 1..1000, got 0"):
        C.record_frames(tmp_path, 0, [], model)
    with pytest.raises(InvalidValueError, match="index must be >= 0"):
        C.record_frames(tmp_path, -1, ok, model)
    with pytest.raises(InvalidTypeError, match="index must be an int"):
        C.record_frames(tmp_path, 1.0, ok, model)
    with pytest.raises(InvalidTypeError, match="model must be a plastr.sensing.CameraModel"):
        C.record_frames(tmp_path, 0, ok, "camera.json")
    assert not list(tmp_path.iterdir())  # nothing written by a refused call
    C.record_frames(tmp_path, 0, ok, model)
    other = S.CameraModel(50.0, 50.0, 3.5, 2.6, 8, 6)
    with pytest.raises(InvalidValueError, match="holds captures of another camera"):
        C.record_frames(tmp_path, 1, ok, other)


def test_a_folder_without_a_good_camera_json_is_a_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="no folder of captures"):
        C.open_camera(f"folder:{tmp_path / 'none'}")
    with pytest.raises(FileNotFoundError, match="has no camera.json"):
        C.open_camera(f"folder:{tmp_path}")
    (tmp_path / "camera.json").write_text("{not json")
    with pytest.raises(SensingError, match="camera.json: not a camera model"):
        C.open_camera(f"folder:{tmp_path}")
    (tmp_path / "camera.json").write_text(json.dumps({"fx": 1.0}))
    with pytest.raises(SensingError, match="camera.json: not a camera model.*has no 'fy'"):
        C.open_camera(f"folder:{tmp_path}")
    model = S.CameraModel(50.0, 50.0, 3.5, 2.5, 8, 6)
    (tmp_path / "camera.json").write_text(json.dumps(model.to_json()))
    (tmp_path / "frames-00000.npz").write_bytes(b"PK broken")
    with C.open_camera(f"folder:{tmp_path}") as cam:
        with pytest.raises(SensingError, match="frames-00000.npz: not a capture"):
            cam.capture(1)
    np.savez(tmp_path / "frames-00000.npz", depth=np.ones((1, 5, 8), np.uint16))
    with C.open_camera(f"folder:{tmp_path}") as cam:
        with pytest.raises(SensingError, match=r"depth must be \(frames, 6, 8\)"):
            cam.capture(1)


# ----------------------------------------------------------------------------- world


def test_the_world_camera_sees_what_world_sense_renders(scene0):
    world, twin = plastr.World(scene0, seed=11), plastr.World(scene0, seed=11)
    with C.open_camera("world", world=world) as cam:
        assert cam.model == world.camera and isinstance(cam.model, S.CameraModel)
        got = cam.capture(2)
        want = twin.sense(2)
        assert len(got) == 2 and all(g.dtype == np.uint16 for g in got)
        np.testing.assert_array_equal(got, want)
        assert (got[0] != got[1]).any()  # fresh noise per frame, as world.sense


def test_the_world_camera_and_depth_to_elevation_give_world_measure(scene0):
    world, twin = plastr.World(scene0, seed=5), plastr.World(scene0, seed=5)
    em = scene0.elevation_map
    cam = C.open_camera("world", world=world)
    emap, _ = S.depth_to_elevation(
        S.median_depth(cam.capture(3)), cam.model, world.camera_pose, em.resolution, em.origin, em.shape
    )
    np.testing.assert_array_equal(emap.data, twin.measure(3).data)


def test_the_world_camera_needs_the_simulated_world(scene0):
    with pytest.raises(InvalidValueError, match="needs the simulated world"):
        C.open_camera("world")
    with pytest.raises(InvalidTypeError, match="world must be a plastr.World"):
        C.open_camera("world", world=scene0)
    with pytest.raises(InvalidValueError, match="world= is for the camera 'world'"):
        C.open_camera("folder:x", world=plastr.World(scene0))


# ----------------------------------------------------------------------------- specs, counts


def test_bad_specs_are_refused_listing_the_known_ones():
    for spec in ("kinect", "world:x", "folder", "REALSENSE", ""):
        with pytest.raises(InvalidValueError, match="unknown camera") as e:
            C.open_camera(spec)
        assert all(known in str(e.value) for known in C.SPECS)
    for spec in ("realsense:", "k4a:", "folder:"):
        with pytest.raises(InvalidValueError, match="after the colon"):
            C.open_camera(spec)
    with pytest.raises(InvalidTypeError, match="spec must be text"):
        C.open_camera(Path("folder:x"))


def test_bad_frame_counts_and_a_closed_camera(scene0):
    cam = C.open_camera("world", world=plastr.World(scene0, seed=1))
    for bad, error, message in [
        (0, InvalidValueError, "frames must lie in 1..1000, got 0"),
        (1001, InvalidValueError, "frames must lie in 1..1000, got 1001"),
        (-3, InvalidValueError, "got -3"),
        (2.0, InvalidTypeError, "frames must be an int, got float"),
        (True, InvalidTypeError, "got bool"),
        ("3", InvalidTypeError, "got str"),
    ]:
        with pytest.raises(error, match=message):
            cam.capture(bad)
    assert len(cam.capture(np.int64(1))) == 1
    with cam:
        pass
    with pytest.raises(InvalidValueError, match="camera world is closed"):
        cam.capture(1)
    cam.close()  # again: nothing happens
