"""Depth cameras behind one small interface, for the loop on a real wall.

:func:`open_camera` takes a spec, as the command line names a camera:

- ``realsense``: the first Intel RealSense camera found, live, through pyrealsense2
  (``pip install 'plastr[realsense]'``; the wheel needs the system's libusb-1.0,
  Debian ``libusb-1.0-0``), its z16 depth stream at the SDK's default size.
- ``realsense:FILE``: a RealSense recording played back through the SDK, every frame
  in order (real-time playback off): ROS 2 ``.db3`` (what SDK 2.55 and later record)
  or ROS 1 ``.bag`` (older SDKs; 2.59 still reads them).
- ``k4a`` / ``k4a:FILE.mkv``: an Azure Kinect (or an Orbbec Femto through Orbbec's
  K4A wrapper), live or a recording, through pyk4a, which builds only against an
  installed Azure Kinect Sensor SDK (see :data:`K4A_INSTALL`). The depth camera's
  model comes from the device's raw calibration, as the Sensor SDK computes it
  (:meth:`plastr.sensing.CameraModel.from_k4a_raw`).
- ``folder:DIR``: captures written by :func:`record_frames`, replayed in order.
- ``world``: the simulated :class:`plastr.World`'s camera (give it as ``world=``).

A :class:`Camera` has ``name``, ``model`` (the depth stream's
:class:`~plastr.sensing.CameraModel`), ``capture(frames)`` (a list of depth images as
:func:`plastr.sensing.as_metres` takes them: uint16 millimetres with 0 invalid, or
float metres with NaN invalid), ``close()``, and is a context manager. A camera that
sends no frame in time, or a recording that has ended, raises
:class:`plastr.errors.DeviceError` saying which and what to check.

The folder format (what :func:`record_frames` writes and ``folder:DIR`` replays):

- ``DIR/camera.json``: the depth camera, :meth:`CameraModel.to_json
  <plastr.sensing.CameraModel.to_json>` (fx, fy, cx, cy, width, height, the eight
  distortion coefficients, lens, codx, cody, metric_radius or null); it reads back
  equal, bit for bit.
- ``DIR/frames-NNNNN.npz``: one capture, its index in five or more digits, holding one
  array ``depth`` of shape (frames, height, width): uint16 millimetres (0 invalid) or
  float32/float64 metres (NaN invalid), as captured. Each file is written whole or not
  at all; a capture written again under the same index replaces it.

Replay takes the captures in the order of their indices (gaps allowed), one file per
``capture`` call; the folder is listed afresh on every call, so a folder still being
written replays too. A call asking for more frames than its capture holds, and a call
after the last capture, raise DeviceError.

The device libraries are imported only when a camera is opened; without them,
:class:`plastr.errors.MissingExtraError` names what to install.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import queue
import re
import time
import zipfile
from pathlib import Path
from typing import Any, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

from .. import _args, _core
from .._files import atomic_write
from ..errors import DeviceError, InvalidTypeError, InvalidValueError, MissingExtraError, SensingError
from ..sensing.depth import CameraModel

__all__ = [
    "Camera",
    "RealSenseCamera",
    "K4ACamera",
    "FolderCamera",
    "WorldCamera",
    "open_camera",
    "record_frames",
    "SPECS",
    "FRAME_TIMEOUT",
    "K4A_INSTALL",
    "REALSENSE_INSTALL",
]

#: The camera specs :func:`open_camera` knows (FILE, DIR: a path after the colon).
SPECS = ("realsense", "realsense:FILE", "k4a", "k4a:FILE.mkv", "folder:DIR", "world")
#: Seconds a live camera may take to send a frame before capture gives up.
FRAME_TIMEOUT = 5.0
#: What the RealSense backend needs.
REALSENSE_INSTALL = (
    "pip install 'plastr[realsense]' (pyrealsense2; its wheel needs the system's libusb-1.0, Debian libusb-1.0-0)"
)
#: What the K4A backend needs: pyk4a builds against the native SDK, so no extra.
K4A_INSTALL = (
    "install the Azure Kinect Sensor SDK (libk4a1.4 and libk4a1.4-dev, with its depth engine) or, for an Orbbec "
    "Femto, Orbbec's K4A wrapper (OrbbecSDK-K4A-Wrapper), then pip install pyk4a"
)

Depth = npt.NDArray[Any]
PathLike = Union[str, "os.PathLike[str]"]

_CAMERA_FILE = "camera.json"
_FRAMES_FILE = re.compile(r"^frames-(\d{5,})\.npz$")
_DEPTH_TYPES = (np.dtype(np.uint16), np.dtype(np.float32), np.dtype(np.float64))


class Camera:
    """A depth camera: ``name`` (what it is, for messages), ``model`` (its depth
    stream's :class:`~plastr.sensing.CameraModel`), :meth:`capture`, :meth:`close`;
    a context manager that closes it. Backends implement ``_capture`` and ``_close``."""

    name: str
    model: CameraModel

    def __init__(self, name: str, model: CameraModel) -> None:
        self.name = name
        self.model = model
        self._closed = False

    def capture(self, frames: int = 1) -> List[Depth]:
        """``frames`` depth images taken after this call (uint16 mm with 0 invalid, or
        float metres with NaN invalid), each of the model's height × width; raises
        DeviceError when a frame does not come in time or a recording has ended."""
        n = _args.frames(frames)
        if self._closed:
            raise InvalidValueError(f"camera {self.name} is closed; open it again with open_camera")
        return self._capture(n)

    def close(self) -> None:
        """Stops the camera (a second call does nothing)."""
        if not self._closed:
            self._closed = True
            self._close()

    def _capture(self, frames: int) -> List[Depth]:
        raise NotImplementedError

    def _close(self) -> None:
        pass

    def __enter__(self) -> "Camera":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.name} {self.model.width}x{self.model.height}>"


# ----------------------------------------------------------------------------- RealSense


def _pyrealsense2() -> Any:
    try:
        import pyrealsense2 as rs  # type: ignore[import-not-found, import-untyped, unused-ignore]
    except ModuleNotFoundError:
        raise MissingExtraError(f"the RealSense camera needs pyrealsense2: {REALSENSE_INSTALL}") from None
    except ImportError as e:  # installed, but its library does not load (no libusb-1.0, mostly)
        raise MissingExtraError(f"pyrealsense2 is installed but does not load ({e}); {REALSENSE_INSTALL}") from None
    return rs


def _realsense_model(intrinsics: Any) -> CameraModel:
    """The CameraModel of a pyrealsense2 ``intrinsics``. The SDK's Brown–Conrady is
    OpenCV's (k1, k2, p1, p2, k3, projecting); its modified and inverse variants apply
    the tangential terms to radially distorted points, or undistort rather than
    distort, and the fisheye models (Kannala–Brandt, F-theta) are not pinholes: those
    are refused, but for the Brown–Conrady variants with all coefficients zero (a
    rectified stream, as D400 depth streams report it)."""
    kind = getattr(intrinsics.model, "name", str(intrinsics.model))
    coeffs = [float(c) for c in intrinsics.coeffs]
    if kind == "brown_conrady":
        distortion = coeffs[:5]
    elif kind == "none" or (kind in ("modified_brown_conrady", "inverse_brown_conrady") and not any(coeffs)):
        distortion = []
    else:
        raise SensingError(
            f"the RealSense depth stream's distortion model {kind!r} (coefficients {coeffs}) is not supported: "
            "plastr projects brown_conrady (OpenCV's model), and none"
        )
    return CameraModel(
        intrinsics.fx, intrinsics.fy, intrinsics.ppx, intrinsics.ppy, intrinsics.width, intrinsics.height, distortion
    )


class RealSenseCamera(Camera):
    """The depth sensor of a pyrealsense2 device, live or a playback: open one with
    :meth:`live` or :meth:`playback` (or ``open_camera("realsense[:FILE]")``), or
    give any device with a depth sensor (a ``software_device`` too).

    The stream is the sensor's default z16 depth profile; the model is its intrinsics.
    Depth units come from the sensor's ``get_depth_scale()``, so the images are
    float64 metres (NaN where the camera measured nothing). The SDK keeps the units as
    a float32; the shortest decimal that rounds to it (0.001, 0.0001, ...) is taken,
    as the device was set to, and depth over units per metre is the nearest float to
    it: millimetres come out as :func:`~plastr.sensing.as_metres` reads them.

    Frames arrive through the sensor's callback into a short queue. Live, a full queue
    drops its oldest frame and ``capture`` first empties it (frames from before the
    call may show the arm). A playback runs with real time off and its callback waits
    for room, so the caller gets every frame in order however slowly it asks (the
    pipeline API drops frames there). ``device`` and ``sensor`` are pyrealsense2's,
    for the sensor's own options (presets, laser power)."""

    def __init__(self, device: Any, name: str, *, timeout: float = FRAME_TIMEOUT) -> None:
        self._rs = rs = _pyrealsense2()
        self._timeout = _args.real(timeout, "timeout", positive=True)
        self.device = device
        self._playback = device.as_playback() if device.is_playback() else None
        try:
            self.sensor = device.first_depth_sensor()
            scale = self.sensor.get_depth_scale()
        except RuntimeError as e:
            raise SensingError(f"{name}: no depth sensor with depth units ({e})") from None
        if not (math.isfinite(scale) and scale > 0):
            raise SensingError(f"{name}: the depth units must be > 0 m, got {scale}")
        self.depth_units = float(str(np.float32(scale)))
        depth = [
            p
            for p in self.sensor.get_stream_profiles()
            if p.stream_type() == rs.stream.depth and p.format() == rs.format.z16
        ]
        if not depth:
            raise SensingError(f"{name}: the depth sensor has no z16 depth stream")
        profile = next((p for p in depth if p.is_default()), depth[0]).as_video_stream_profile()
        model = _realsense_model(profile.get_intrinsics())
        super().__init__(name, model)
        self._frames: "queue.Queue[Depth]" = queue.Queue(maxsize=4)
        self._played = self._ended = False
        if self._playback is not None:
            self._playback.set_status_changed_callback(self._status)
            self._playback.set_real_time(False)  # before the sensor starts: real time drops frames
        self.sensor.open(profile)
        try:
            self.sensor.start(self._receive)
        except BaseException:
            self.sensor.close()
            raise

    @classmethod
    def live(cls, *, timeout: float = FRAME_TIMEOUT) -> "RealSenseCamera":
        """The first RealSense camera connected."""
        rs = _pyrealsense2()
        devices = rs.context().query_devices()
        if not len(devices):
            raise DeviceError(
                "no RealSense camera found: check that it is plugged into a USB 3 port, that this user may open it "
                "(librealsense's udev rules, 99-realsense-libusb.rules) and that rs-enumerate-devices lists it"
            )
        device = devices[0]
        return cls(device, f"realsense {device.get_info(rs.camera_info.serial_number)}", timeout=timeout)

    @classmethod
    def playback(cls, path: PathLike, *, timeout: float = FRAME_TIMEOUT) -> "RealSenseCamera":
        """A recording (``.db3``, or ``.bag`` of older SDKs) played once, every frame
        in order."""
        rs = _pyrealsense2()
        p = Path(_args.path(path, "path"))
        if not p.is_file():
            raise FileNotFoundError(f"no RealSense recording at {p}")
        try:
            device = rs.context().load_device(str(p))
        except RuntimeError as e:
            raise SensingError(
                f"{p}: not a RealSense recording that this SDK ({rs.__version__}) plays ({e}); it plays .db3 "
                "(SDK 2.55 and later) and .bag"
            ) from None
        return cls(device, f"realsense:{p}", timeout=timeout)

    def _status(self, status: Any) -> None:
        if status == self._rs.playback_status.playing:
            self._played = True
        elif status == self._rs.playback_status.stopped and self._played:
            self._ended = True

    def _receive(self, frame: Any) -> None:
        """The sensor's callback, on the SDK's thread: a copy of the frame (the SDK
        reuses its memory), queued."""
        image = np.array(frame.get_data(), dtype=np.uint16, copy=True)
        if self._playback is None:
            try:
                self._frames.put_nowait(image)
            except queue.Full:  # live: the oldest frame goes
                with contextlib.suppress(queue.Empty):
                    self._frames.get_nowait()
                with contextlib.suppress(queue.Full):
                    self._frames.put_nowait(image)
            return
        while not self._closed:  # a playback waits for room (close ends the wait)
            with contextlib.suppress(queue.Full):
                self._frames.put(image, timeout=0.1)
                return

    def _capture(self, frames: int) -> List[Depth]:
        if self._playback is None:
            with contextlib.suppress(queue.Empty):
                while True:
                    self._frames.get_nowait()
        return [self._frame(i, frames) for i in range(frames)]

    def _frame(self, i: int, frames: int) -> Depth:
        deadline = time.monotonic() + self._timeout
        while True:
            try:
                raw = self._frames.get(timeout=0.1)
            except queue.Empty:
                if self._ended:  # every frame was queued before the playback stopped
                    raise DeviceError(
                        f"{self.name}: the recording ended (asked for frame {i + 1} of {frames}); "
                        "everything in it has been played"
                    ) from None
                if time.monotonic() < deadline:
                    continue
                raise DeviceError(
                    f"{self.name}: no depth frame within {self._timeout:g} s (frame {i + 1} of {frames}): check "
                    "that the camera is connected (USB 3) and streaming, e.g. in realsense-viewer"
                ) from None
            # over units per metre (1000, 10000, 4000: exact), so mm give as_metres' metres
            metres: Depth = raw.astype(np.float64) / (1.0 / self.depth_units)
            metres[raw == 0] = np.nan
            return metres

    def _close(self) -> None:
        self.sensor.stop()
        self.sensor.close()


# ----------------------------------------------------------------------------- Azure Kinect


def _pyk4a() -> Any:
    try:
        import pyk4a  # type: ignore[import-not-found, import-untyped, unused-ignore]
    except (ImportError, OSError) as e:  # not installed, or libk4a not found
        raise MissingExtraError(f"the k4a camera needs pyk4a ({e}): {K4A_INSTALL}") from None
    return pyk4a


class K4ACamera(Camera):
    """An Azure Kinect depth camera through pyk4a, live (:meth:`live`) or a recording
    (:meth:`playback`). Depth images are the SDK's uint16 millimetres (0 invalid); the
    model is the depth camera's raw calibration in the depth mode it streams, as the
    Sensor SDK computes it (Brown–Conrady or Rational 6KT about the centre of
    distortion, with its metric radius)."""

    def __init__(self, device: Any, model: CameraModel, name: str, *, timeout: float = FRAME_TIMEOUT) -> None:
        self._k4a = _pyk4a()
        self._device = device
        self._recording = isinstance(device, self._k4a.PyK4APlayback)
        try:
            self._timeout = _args.real(timeout, "timeout", positive=True)
        except BaseException:
            self._close()
            raise
        super().__init__(name, model)

    @staticmethod
    def _mode(mode: Any, name: str) -> str:
        mode = getattr(mode, "name", str(mode))
        if mode in ("OFF", "PASSIVE_IR"):
            raise SensingError(f"{name}: depth mode {mode} has no depth images")
        return str(mode)

    @classmethod
    def live(cls, depth_mode: str = "NFOV_UNBINNED", *, timeout: float = FRAME_TIMEOUT) -> "K4ACamera":
        """The first Azure Kinect connected, streaming depth in ``depth_mode`` (colour off)."""
        k4a = _pyk4a()
        if depth_mode not in k4a.DepthMode.__members__:
            raise InvalidValueError(f"unknown depth mode {depth_mode!r}; known: {', '.join(k4a.DepthMode.__members__)}")
        config = k4a.Config(
            color_resolution=k4a.ColorResolution.OFF,
            depth_mode=k4a.DepthMode[depth_mode],
            synchronized_images_only=False,
        )
        device = k4a.PyK4A(config)
        try:
            device.start()
        except k4a.K4AException as e:
            raise DeviceError(
                f"no Azure Kinect to stream depth from ({e or type(e).__name__}): check that it is powered and "
                "on a USB 3 port, and that k4aviewer sees it"
            ) from None
        try:
            name = f"k4a {device.serial}"
            model = CameraModel.from_k4a_raw(device.calibration_raw, cls._mode(config.depth_mode, name), source=name)
        except BaseException:
            device.stop()
            raise
        return cls(device, model, name, timeout=timeout)

    @classmethod
    def playback(cls, path: PathLike, *, timeout: float = FRAME_TIMEOUT) -> "K4ACamera":
        """A recording (``.mkv``, as k4arecorder writes it) played once, in order."""
        k4a = _pyk4a()
        p = Path(_args.path(path, "path"))
        if not p.is_file():
            raise FileNotFoundError(f"no Azure Kinect recording at {p}")
        device = k4a.PyK4APlayback(p)
        try:
            device.open()
        except k4a.K4AException as e:
            raise SensingError(f"{p}: not an Azure Kinect recording ({e or type(e).__name__})") from None
        try:
            name = f"k4a:{p}"
            mode = cls._mode(device.configuration["depth_mode"], name)
            model = CameraModel.from_k4a_raw(device.calibration_raw, mode, source=name)
        except BaseException:
            device.close()
            raise
        return cls(device, model, name, timeout=timeout)

    def _capture(self, frames: int) -> List[Depth]:
        if not self._recording:
            try:  # captures queued before this call are stale
                while True:
                    self._device.get_capture(timeout=0)
            except self._k4a.K4ATimeoutException:
                pass
        return [self._frame(i, frames) for i in range(frames)]

    def _frame(self, i: int, frames: int) -> Depth:
        deadline = time.monotonic() + self._timeout
        while True:
            try:
                if self._recording:
                    capture = self._device.get_next_capture()
                else:
                    capture = self._device.get_capture(timeout=max(1, int(1000 * (deadline - time.monotonic()))))
            except EOFError:
                raise DeviceError(
                    f"{self.name}: the recording ended (asked for frame {i + 1} of {frames}); "
                    "everything in it has been played"
                ) from None
            except self._k4a.K4ATimeoutException:
                capture = None
            depth = None if capture is None else capture.depth
            if depth is not None:  # a capture may lack its depth image
                return np.array(depth, dtype=np.uint16)
            if not self._recording and time.monotonic() > deadline:
                raise DeviceError(
                    f"{self.name}: no depth image within {self._timeout:g} s (frame {i + 1} of {frames}): check "
                    "that the camera is connected (USB 3, its own power supply) and streaming, e.g. in k4aviewer"
                )

    def _close(self) -> None:
        if self._recording:
            self._device.close()
        else:
            self._device.stop()


# ----------------------------------------------------------------------------- folder


def _model(model: Any) -> CameraModel:
    if not isinstance(model, _core.CameraModel):
        raise InvalidTypeError(f"model must be a plastr.sensing.CameraModel, got {type(model).__name__}")
    return model if isinstance(model, CameraModel) else CameraModel.from_json(CameraModel.to_json(model))


def _read_camera(folder: Path) -> CameraModel:
    path = folder / _CAMERA_FILE
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise FileNotFoundError(f"{folder} has no {_CAMERA_FILE}: not a folder of captures (record_frames)") from None
    try:
        return CameraModel.from_json(json.loads(text))
    except (ValueError, TypeError) as e:  # not JSON, or not a camera model (plastr's errors derive from these)
        raise SensingError(f"{path}: not a camera model as record_frames writes it ({e})") from None


def record_frames(folder: PathLike, index: int, frames: Sequence[npt.ArrayLike], model: _core.CameraModel) -> Path:
    """Writes one capture, ``frames`` (depth images of ``model``'s size: uint16 mm or
    float32/float64 metres), as capture ``index`` (an int ≥ 0) of ``folder`` (made if
    needed), with the camera in ``folder/camera.json``; returns the capture's file.
    A folder holds one camera: a different ``model`` is refused. The module's
    docstring gives the format; ``open_camera("folder:" + folder)`` replays it."""
    camera = _model(model)
    if isinstance(index, bool) or not isinstance(index, (int, np.integer)):
        raise InvalidTypeError(f"index must be an int, got {type(index).__name__}")
    if index < 0:
        raise InvalidValueError(f"index must be >= 0, got {index}")
    if isinstance(frames, (str, bytes, np.ndarray)) or not hasattr(frames, "__len__"):
        raise InvalidTypeError(f"frames must be a list of depth images, got {type(frames).__name__}")
    _args.frames(len(frames), "the number of frames")
    images = [np.asarray(f) for f in frames]
    for i, im in enumerate(images):
        if im.dtype not in _DEPTH_TYPES:
            raise InvalidTypeError(
                f"frame {i} has dtype {im.dtype}: depth is uint16 millimetres or float32/float64 metres"
            )
        if im.shape != (camera.height, camera.width):
            raise InvalidValueError(
                f"frame {i} has shape {im.shape} but the camera is {camera.width} x {camera.height} "
                f"(it needs shape ({camera.height}, {camera.width}))"
            )
    if len({im.dtype for im in images}) != 1:
        raise InvalidValueError(
            f"the frames of one capture share one dtype, got {sorted({str(im.dtype) for im in images})}"
        )
    dir_ = Path(_args.path(folder, "folder"))
    dir_.mkdir(parents=True, exist_ok=True)
    if (dir_ / _CAMERA_FILE).exists():
        held = _read_camera(dir_)
        if held != camera:
            raise InvalidValueError(f"{dir_} holds captures of another camera ({held!r}), not of {camera!r}")
    else:
        atomic_write(dir_ / _CAMERA_FILE, (json.dumps(camera.to_json(), indent=1) + "\n").encode())
    # np.savez_compressed's format, at zlib's fastest level: a Kinect frame in 7 ms
    # instead of 44 ms (level 6), 24 % larger; the arm waits on every capture
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED, compresslevel=1) as z:
        with z.open("depth.npy", "w", force_zip64=True) as f:
            np.lib.format.write_array(f, np.stack(images), allow_pickle=False)
    path = dir_ / f"frames-{int(index):05d}.npz"
    atomic_write(path, buffer.getvalue())
    return path


class FolderCamera(Camera):
    """Captures :func:`record_frames` wrote to ``folder``, replayed in the order of
    their indices, one per :meth:`capture`."""

    def __init__(self, folder: PathLike) -> None:
        self.folder = Path(_args.path(folder, "folder"))
        if not self.folder.is_dir():
            raise FileNotFoundError(f"no folder of captures at {self.folder}")
        self._last = -1
        self._played = 0
        super().__init__(f"folder:{self.folder}", _read_camera(self.folder))

    def _next(self) -> Optional[Tuple[int, Path]]:
        found = [
            (int(m.group(1)), self.folder / m.group(0)) for m in map(_FRAMES_FILE.match, os.listdir(self.folder)) if m
        ]
        later = [f for f in found if f[0] > self._last]
        return min(later) if later else None

    def _capture(self, frames: int) -> List[Depth]:
        found = self._next()
        if found is None:
            raise DeviceError(
                f"{self.name}: the recording ended after {self._played} capture(s); no frames-*.npz "
                f"after index {self._last}"
            )
        index, path = found
        try:
            with np.load(path, allow_pickle=False) as z:
                stack = np.asarray(z["depth"])
        except (OSError, ValueError, KeyError) as e:
            raise SensingError(f"{path}: not a capture as record_frames writes it ({e})") from None
        m = self.model
        if stack.ndim != 3 or stack.shape[1:] != (m.height, m.width) or stack.dtype not in _DEPTH_TYPES:
            raise SensingError(
                f"{path}: depth must be (frames, {m.height}, {m.width}) uint16 or float, "
                f"got {stack.shape} {stack.dtype}"
            )
        if len(stack) < frames:
            raise DeviceError(
                f"{path} holds {len(stack)} frame(s), {frames} asked for: replay with at most the frame count "
                "it was recorded with"
            )
        self._last, self._played = index, self._played + 1
        return list(stack[:frames])


# ----------------------------------------------------------------------------- world


class WorldCamera(Camera):
    """The simulated world's camera: what :meth:`plastr.World.sense` renders (uint16
    millimetres, 0 invalid), its model the world's ``camera``. Its pose on the wall is
    the world's ``camera_pose``."""

    def __init__(self, world: Any) -> None:
        from ..real.world import World

        if not isinstance(world, World):
            raise InvalidTypeError(f"world must be a plastr.World, got {type(world).__name__}")
        self.world = world
        super().__init__("world", _model(world.camera))

    def _capture(self, frames: int) -> List[Depth]:
        return list(self.world.sense(frames))


# ----------------------------------------------------------------------------- specs


def open_camera(spec: str, *, world: Any = None) -> Camera:
    """The camera of ``spec`` (see :data:`SPECS` and the module's docstring);
    ``world``: the simulated :class:`plastr.World` that ``"world"`` looks at."""
    if not isinstance(spec, str):
        raise InvalidTypeError(f"the camera spec must be text, got {type(spec).__name__}")
    kind, colon, arg = spec.partition(":")
    if kind == "world" and not colon:
        if world is None:
            raise InvalidValueError(
                "camera 'world' needs the simulated world: open_camera('world', world=plastr.World(...))"
            )
        return WorldCamera(world)
    if world is not None:
        raise InvalidValueError(f"world= is for the camera 'world', not {spec!r}")
    if colon and not arg and kind in ("realsense", "k4a", "folder"):
        raise InvalidValueError(f"camera {spec!r} names no {'folder' if kind == 'folder' else 'file'} after the colon")
    if kind == "realsense":
        return RealSenseCamera.playback(arg) if colon else RealSenseCamera.live()
    if kind == "k4a":
        return K4ACamera.playback(arg) if colon else K4ACamera.live()
    if kind == "folder" and colon:
        return FolderCamera(arg)
    raise InvalidValueError(f"unknown camera {spec!r}; known: {', '.join(SPECS)}")
