"""Sensing: a depth camera's model and its images to elevation maps.

- :class:`CameraModel`: pinhole + OpenCV distortion (k1, k2, p1, p2[, k3[, k4, k5, k6]]),
  or the Azure Kinect SDK's Brown–Conrady and Rational 6KT about a centre of
  distortion, from explicit values, an Azure Kinect raw calibration JSON
  (:meth:`from_k4a_json`, :meth:`from_k4a_raw`) or a ROS CameraInfo
  (:meth:`from_camera_info`); to and from JSON exactly (:meth:`to_json`,
  :meth:`from_json`).
- :func:`depth_to_elevation`: a depth image (uint16 mm with 0 invalid, or float32/64
  metres with NaN invalid) and the camera's pose in the surface frame to an
  :class:`~plastr.ElevationMap` (per cell the median height of its points, holes filled
  from their neighbours) and the mask of measured cells. The per-pixel work is Rust.
- :func:`median_depth` (several frames against sensor noise), :func:`fit_surface_pose`
  (the camera's pose from a scan of the bare surface), :func:`points_to_elevation`.

Frames: the surface frame is the map frame of plastr (x, y on the surface, z the
height above it, pointing out towards the camera); ``surface_from_camera`` is the 4×4
pose of the camera (OpenCV axes: x right, y down, z along the optical axis) in it.
"""

from __future__ import annotations

import json
import os
from typing import Any, Dict, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

from .. import _args, _core
from .._core import ElevationMap
from ..errors import InvalidTypeError, InvalidValueError, SensingError

__all__ = [
    "CameraModel",
    "K4A_DEPTH_MODES",
    "K4A_LENS_MODELS",
    "SensingError",
    "as_metres",
    "median_depth",
    "depth_to_elevation",
    "points_to_elevation",
    "fit_surface_pose",
    "looking_at",
    "KINECT_DEPTH_NOISE",
    "KINECT_DEPTH_QUANTUM",
]

PathLike = Union[str, "os.PathLike[str]"]
Array = npt.NDArray[np.float64]

#: Azure Kinect depth modes: (calibration image resolution, crop offset, output
#: resolution) in pixels, as the Sensor SDK derives a mode's intrinsics from the raw
#: 1024 × 1024 calibration.
K4A_DEPTH_MODES: Dict[str, Tuple[Tuple[int, int], Tuple[int, int], Tuple[int, int]]] = {
    "NFOV_2X2BINNED": ((512, 512), (96, 90), (320, 288)),
    "NFOV_UNBINNED": ((1024, 1024), (192, 180), (640, 576)),
    "WFOV_2X2BINNED": ((512, 512), (0, 0), (512, 512)),
    "WFOV_UNBINNED": ((1024, 1024), (0, 0), (1024, 1024)),
    "PASSIVE_IR": ((1024, 1024), (0, 0), (1024, 1024)),
}

#: The simulated Azure Kinect's depth noise (standard deviation, m) and depth quantum
#: (m): what :class:`plastr.WorldSpec` renders by default and :func:`merge_scans`
#: weighs scans by.
KINECT_DEPTH_NOISE = 0.00065
KINECT_DEPTH_QUANTUM = 0.001

#: The Sensor SDK's lens models it projects with, by the calibration's ``ModelType``
#: (Theta and Polynomial3K it does not project either).
K4A_LENS_MODELS: Dict[str, str] = {
    "CALIBRATION_LensDistortionModelBrownConrady": "brown_conrady",
    "CALIBRATION_LensDistortionModelRational6KT": "rational_6kt",
}


class CameraModel(_core.CameraModel):
    """``CameraModel(fx, fy, cx, cy, width, height, distortion=(), *, lens="brown_conrady",
    codx=0.0, cody=0.0, metric_radius=None)`` in OpenCV's conventions (pixels; distortion
    k1, k2, p1, p2[, k3[, k4, k5, k6]]); the keywords are the Azure Kinect SDK's: lens
    "brown_conrady" (OpenCV's model) or "rational_6kt", the centre of distortion and the
    radius (normalised) beyond which nothing projects."""

    @property
    def K(self) -> Array:  # noqa: N802 - OpenCV's name
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    #: The keys of :meth:`to_json`, in its order; the first six are required.
    JSON_KEYS = ("fx", "fy", "cx", "cy", "width", "height", "distortion", "lens", "codx", "cody", "metric_radius")

    def to_json(self: _core.CameraModel) -> Dict[str, Any]:
        """Every parameter as a JSON object (:data:`JSON_KEYS`; ``metric_radius`` None
        where there is no bound); :meth:`from_json` gives back an equal camera, bit for
        bit (JSON keeps a float's shortest repr)."""
        radius = self.metric_radius
        return {
            "fx": self.fx,
            "fy": self.fy,
            "cx": self.cx,
            "cy": self.cy,
            "width": self.width,
            "height": self.height,
            "distortion": list(self.distortion),
            "lens": self.lens,
            "codx": self.codx,
            "cody": self.cody,
            "metric_radius": radius if np.isfinite(radius) else None,
        }

    @classmethod
    def from_json(cls, doc: Mapping[str, Any]) -> "CameraModel":
        """The camera of a JSON object as :meth:`to_json` writes it (``distortion``,
        ``lens``, ``codx``, ``cody`` and ``metric_radius`` may be left out); raises
        InvalidValueError naming an unknown or missing key, and the constructor's errors
        for bad values."""
        if not isinstance(doc, Mapping):
            raise InvalidTypeError(f"a camera model is a JSON object, got {type(doc).__name__}")
        unknown = sorted(set(doc) - set(cls.JSON_KEYS))
        if unknown:
            raise InvalidValueError(f"unknown camera model key {unknown[0]!r}; known: {', '.join(cls.JSON_KEYS)}")
        missing = [k for k in cls.JSON_KEYS[:6] if k not in doc]
        if missing:
            raise InvalidValueError(f"the camera model has no {missing[0]!r}")
        fx, fy, cx, cy, width, height = (doc[k] for k in cls.JSON_KEYS[:6])
        keywords = {k: doc[k] for k in ("lens", "codx", "cody", "metric_radius") if k in doc}
        return cls(fx, fy, cx, cy, width, height, doc.get("distortion", ()), **keywords)

    @classmethod
    def from_k4a_json(cls, path: PathLike, mode: str = "NFOV_UNBINNED") -> "CameraModel":
        """The depth camera of an Azure Kinect raw calibration (the JSON of
        ``k4a_device_get_raw_calibration``) in a file, as :meth:`from_k4a_raw` reads it."""
        with open(path, encoding="utf-8") as f:
            return cls.from_k4a_raw(f.read(), mode, source=str(path))

    @classmethod
    def from_k4a_raw(cls, raw: str, mode: str = "NFOV_UNBINNED", *, source: str = "raw calibration") -> "CameraModel":
        """The depth camera of an Azure Kinect raw calibration (the JSON text of
        ``k4a_device_get_raw_calibration``, pyk4a's ``calibration_raw``), for depth
        ``mode`` (see :data:`K4A_DEPTH_MODES`), as the Sensor SDK computes it: lens model
        Brown–Conrady or Rational 6KT (:data:`K4A_LENS_MODELS`), its centre of distortion
        (codx, cody) and its ``MetricRadius``, which bounds valid projections. The
        parameters are stored normalised to the sensor; they are scaled to the mode,
        shifted by its crop and by half a pixel (pixel centres at integers). ``source``
        names the calibration in error messages."""
        if mode not in K4A_DEPTH_MODES:
            raise SensingError(f"unknown Azure Kinect depth mode {mode!r}; known: {', '.join(K4A_DEPTH_MODES)}")
        try:
            data = json.loads(raw)
        except (json.JSONDecodeError, TypeError) as e:
            raise SensingError(f"{source}: not JSON ({e})") from None
        try:
            cameras = data["CalibrationInformation"]["Cameras"]
            depth = next(c for c in cameras if c.get("Location") == "CALIBRATION_CameraLocationD0")
            p = [float(v) for v in depth["Intrinsics"]["ModelParameters"]]
        except (KeyError, TypeError, ValueError, StopIteration, AttributeError):
            raise SensingError(
                f"{source}: no depth camera (CALIBRATION_CameraLocationD0) with ModelParameters in "
                "CalibrationInformation.Cameras"
            ) from None
        if len(p) < 14:
            raise SensingError(f"{source}: the depth camera has {len(p)} model parameters, expected 14")
        model = depth["Intrinsics"].get("ModelType", "CALIBRATION_LensDistortionModelBrownConrady")
        if model not in K4A_LENS_MODELS:
            raise SensingError(
                f"{source}: lens model {model!r} is not supported (the Sensor SDK projects only "
                f"{' and '.join(K4A_LENS_MODELS)})"
            )
        radius = depth.get("MetricRadius")
        if radius is not None:
            try:
                radius = float(radius)
            except (TypeError, ValueError):
                raise SensingError(f"{source}: MetricRadius must be a number, got {radius!r}") from None
            if not radius > 0:
                raise SensingError(f"{source}: MetricRadius must be > 0, got {radius!r}")
        cx, cy, fx, fy, k1, k2, k3, k4, k5, k6, codx, cody, p2, p1 = p[:14]
        (rw, rh), (ox, oy), (w, h) = K4A_DEPTH_MODES[mode]
        return cls(
            fx * rw,
            fy * rh,
            cx * rw - ox - 0.5,
            cy * rh - oy - 0.5,
            w,
            h,
            [k1, k2, p1, p2, k3, k4, k5, k6],
            lens=K4A_LENS_MODELS[model],
            codx=codx,
            cody=cody,
            metric_radius=radius,
        )

    @classmethod
    def from_camera_info(cls, msg: Any) -> "CameraModel":
        """From a ROS ``sensor_msgs/CameraInfo`` (ROS 1 ``K``/``D`` or ROS 2 ``k``/``d``;
        a message object or a dict). Models ``plumb_bob`` and ``rational_polynomial``."""

        def get(*names: str) -> Any:
            for n in names:
                if isinstance(msg, dict) and n in msg:
                    return msg[n]
                if hasattr(msg, n):
                    return getattr(msg, n)
            raise SensingError(f"CameraInfo has no {names[0]!r}")

        k = np.asarray(get("k", "K"), dtype=float).ravel()
        if k.shape != (9,):
            raise SensingError(f"CameraInfo K must hold 9 numbers, got {k.size}")
        model = str(get("distortion_model"))
        d = [float(v) for v in np.asarray(get("d", "D"), dtype=float).ravel()]
        if model not in ("plumb_bob", "rational_polynomial", ""):
            raise SensingError(
                f"CameraInfo distortion model {model!r} is not supported (plumb_bob, rational_polynomial)"
            )
        return cls(k[0], k[4], k[2], k[5], int(get("width")), int(get("height")), d)


def looking_at(point: Sequence[float], distance: float) -> Array:
    """surface_from_camera of a camera ``distance`` m out along the normal from the
    surface point ``point`` (x, y), looking straight at it, image x along the map's x
    (image rows run down the map's y)."""
    t = np.diag([1.0, -1.0, -1.0, 1.0])
    t[:3, 3] = (point[0], point[1], distance)
    return t


def as_metres(depth: npt.ArrayLike) -> Array:
    """A depth image as float64 metres with NaN where invalid: uint16 millimetres (0
    invalid) or float32/float64 metres (NaN, infinite or ≤ 0 invalid)."""
    try:
        a = np.asarray(depth)
    except ValueError as e:
        raise InvalidValueError(f"depth must be a rectangular image: {e}") from None
    a = a.astype(a.dtype.newbyteorder("="), copy=False)  # big-endian files are fine
    if a.dtype == np.uint16:
        out = a.astype(np.float64) / 1000.0
        out[a == 0] = np.nan
        return out
    if a.dtype in (np.float32, np.float64):
        out = a.astype(np.float64)
        out[~np.isfinite(out) | (out <= 0)] = np.nan
        return out
    raise InvalidTypeError(f"depth must be uint16 millimetres or float32/float64 metres, got dtype {a.dtype}")


def median_depth(frames: Sequence[npt.ArrayLike]) -> Array:
    """The per-pixel median of several depth frames, ignoring invalid pixels (NaN
    where no frame is valid)."""
    if isinstance(frames, (str, bytes)) or not hasattr(frames, "__len__"):
        raise InvalidTypeError(f"frames must be a sequence of depth images, got {type(frames).__name__}")
    if len(frames) == 0:
        raise SensingError("median_depth needs at least one frame")
    images = [as_metres(f) for f in frames]
    if len({im.shape for im in images}) != 1:
        raise SensingError(f"depth frames must share one shape, got {sorted({im.shape for im in images})}")
    if images[0].ndim != 2:
        raise SensingError(f"depth frames must be 2-D images of one shape, got {images[0].shape}")
    if len(images) == 1:  # its own median (as_metres made it a new array, NaN where invalid)
        return images[0]
    stack = np.stack(images)
    out = np.full(stack.shape[1:], np.nan)
    valid = np.isfinite(stack).any(axis=0)
    if valid.any():
        out[valid] = np.nanmedian(stack[:, valid], axis=0)
    return out


def _required(origin: Optional[Sequence[float]], shape: Optional[Sequence[int]]) -> None:
    if origin is None or shape is None:
        raise InvalidValueError("origin=(x0, y0) and shape=(rows, cols) of the elevation grid are required")


def depth_to_elevation(
    depth: npt.ArrayLike,
    camera: _core.CameraModel,
    surface_from_camera: npt.ArrayLike,
    resolution: float = 0.003,
    origin: Optional[Sequence[float]] = None,
    shape: Optional[Sequence[int]] = None,
) -> Tuple[ElevationMap, npt.NDArray[np.bool_]]:
    """An elevation map of ``shape`` cells of ``resolution`` m from ``origin`` (the
    grid's corner, surface frame) and the mask of cells that got a depth point."""
    d = as_metres(depth)
    if not np.isfinite(d).any():
        raise SensingError("the depth image has no valid pixel")
    _required(origin, shape)
    return _core.depth_to_elevation(d, camera, surface_from_camera, resolution, origin, shape)  # type: ignore[arg-type]


def points_to_elevation(
    points: npt.ArrayLike,
    resolution: float = 0.003,
    origin: Optional[Sequence[float]] = None,
    shape: Optional[Sequence[int]] = None,
    surface_from_camera: Optional[npt.ArrayLike] = None,
) -> Tuple[ElevationMap, npt.NDArray[np.bool_]]:
    """As :func:`depth_to_elevation` for (n, 3) points: in the surface frame, or in the
    camera frame of ``surface_from_camera`` when it is given."""
    _required(origin, shape)
    return _core.points_to_elevation(points, resolution, origin, shape, surface_from_camera)  # type: ignore[arg-type]


def fit_surface_pose(depth: npt.ArrayLike, camera: _core.CameraModel, trim: float = 3.0) -> Array:
    """surface_from_camera from a scan of the bare surface: a least-squares plane
    through the valid points, refitted twice without points more than ``trim`` standard
    deviations off it. The surface frame's z is the plane's normal towards the camera,
    its origin where the optical axis meets the plane, its x the camera's x laid on the
    plane (a plane fixes neither; give the map's own origin and axes to place it)."""
    trim = _args.real(trim, "trim", positive=True)
    d = as_metres(depth)
    pts = _core.depth_to_points(d, camera, np.eye(4))
    keep = np.ones(len(pts), dtype=bool)
    for _ in range(3):
        if keep.sum() < 3:
            raise SensingError(f"fitting the surface needs at least 3 valid points, got {int(keep.sum())}")
        c = pts[keep].mean(axis=0)
        # the plane's normal: the scatter matrix's least eigenvector (the SVD of the
        # centred points' smallest singular vector, from a 3 x 3 matrix instead of
        # the n x 3 points); eigenvalues ascending, the squared singular values
        q = pts[keep] - c
        ev, vecs = np.linalg.eigh(q.T @ q)
        if ev[1] <= 1e-18 * max(ev[2], 1e-300):
            raise SensingError("the bare-surface points lie on a line (or a point): no plane to fit")
        n = vecs[:, 0]
        dist = (pts - c) @ n
        sd = dist[keep].std()
        keep = np.abs(dist) <= trim * max(sd, 1e-12)
    if n @ -c < 0:  # the normal points towards the camera (at the origin)
        n = -n
    axis = np.array([0.0, 0.0, 1.0])
    origin = axis * ((c @ n) / (axis @ n))  # optical axis ∩ plane
    x = np.array([1.0, 0.0, 0.0]) - n * n[0]
    x /= np.linalg.norm(x)
    camera_from_surface = np.eye(4)
    camera_from_surface[:3, 0], camera_from_surface[:3, 1], camera_from_surface[:3, 2] = x, np.cross(n, x), n
    camera_from_surface[:3, 3] = origin
    out = np.linalg.inv(camera_from_surface).astype(np.float64)
    return out
