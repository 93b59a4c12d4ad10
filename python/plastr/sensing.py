"""Sensing: depth cameras to elevation maps.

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
- :func:`merge_scans`: the scans of several stations (a :class:`Scan` each: depth or
  points, and the camera's pose on the wall, :func:`camera_in_wall`) merged into one
  map of the whole wall (:class:`Merged`): per-scan offset and tilt removed by least
  squares over the overlaps, then per cell a noise-weighted mean with outliers
  rejected (``rust/merge.rs``).
- Readers: :func:`read_depth` (.npy, .npz, 16-bit PNG), :func:`read_ply`,
  :func:`read_bag` (ROS 1 / ROS 2 bags through ``rosbags``: depth images with their
  CameraInfo, or PointCloud2).

Frames: the surface frame is the map frame of plastr (x, y on the surface, z the
height above it, pointing out towards the camera); ``surface_from_camera`` is the 4×4
pose of the camera (OpenCV axes: x right, y down, z along the optical axis) in it.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

from . import _args, _core
from ._core import ElevationMap
from .errors import InvalidTypeError, InvalidValueError, PlastrError, SensingError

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
    "read_depth",
    "read_ply",
    "read_bag",
    "BagData",
    "looking_at",
    "KINECT_DEPTH_NOISE",
    "KINECT_DEPTH_QUANTUM",
    "Scan",
    "Merged",
    "camera_in_wall",
    "merge_scans",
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
    stack = np.stack(images)
    if stack.ndim != 3:
        raise SensingError(f"depth frames must be 2-D images of one shape, got {stack.shape[1:]}")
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
        _, sv, vt = np.linalg.svd(pts[keep] - c, full_matrices=False)
        if len(sv) < 2 or sv[1] <= 1e-9 * max(sv[0], 1e-300):
            raise SensingError("the bare-surface points lie on a line (or a point): no plane to fit")
        n = vt[2]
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


def camera_in_wall(surface: npt.ArrayLike, base_from_camera: npt.ArrayLike) -> Array:
    """The camera's pose on the wall (wall_from_camera, the pose :class:`Scan` takes):
    ``inv(surface) @ base_from_camera``, where ``surface`` is the wall's map frame in the
    base at this station (the station's registered surface pose, base-from-surface as
    :attr:`plastr.cell.Cell.surface`) and ``base_from_camera`` the camera on the base
    (:attr:`plastr.cell.Cell.base_from_camera`; fixed on the base, so the same at every
    station)."""
    s = _args.pose(surface, "surface")
    c = _args.pose(base_from_camera, "base_from_camera")
    out: Array = np.linalg.solve(s, c).astype(np.float64)
    return out


@dataclass(frozen=True, eq=False)
class Scan:
    """One station's measurement of the wall: a depth image (uint16 mm or float metres,
    see :func:`as_metres`) with its ``camera``, or ``points`` (n, 3) in the camera's
    frame (OpenCV axes); and ``pose``, the camera's pose on the wall (4×4
    wall_from_camera: :func:`camera_in_wall`)."""

    pose: npt.ArrayLike
    depth: Optional[npt.ArrayLike] = None
    camera: Optional[_core.CameraModel] = None
    points: Optional[npt.ArrayLike] = None

    def __post_init__(self) -> None:
        if (self.depth is None) == (self.points is None):
            raise InvalidValueError("a Scan holds a depth image (with its camera) or points, one of the two")
        if self.depth is not None and not isinstance(self.camera, _core.CameraModel):
            raise InvalidTypeError(
                f"a depth scan needs its camera, a plastr.sensing.CameraModel; got {type(self.camera).__name__}"
            )
        object.__setattr__(self, "pose", _args.pose(self.pose, "pose"))

    def camera_points(self) -> Array:
        """The scan's points in its camera's frame, (n, 3)."""
        if self.points is not None:
            return _args.array(self.points, "points")
        out: Array = _core.depth_to_points(as_metres(self.depth), self.camera, np.eye(4))  # type: ignore[arg-type]
        return out


@dataclass(frozen=True, eq=False)
class Merged:
    """Several scans merged on one grid (:func:`merge_scans`). ``elevation_map``: the
    merged map, cells no scan saw filled from their neighbours (as
    :func:`depth_to_elevation` fills its holes); ``heights``: the same with NaN where no
    scan saw the cell; ``count``: the scans used per cell (after rejection; 0 unseen);
    ``planes``: per scan (a, b, c), the plane a + b·x + c·y (map frame, m) removed from
    its heights; ``spread``: per cell the weighted RMS of the used observations about
    the merged height (0 with one, NaN unseen); ``sigma``: the merged height's expected
    standard deviation (NaN unseen)."""

    elevation_map: ElevationMap
    heights: Array
    count: npt.NDArray[np.uint32]
    planes: Array
    spread: Array
    sigma: Array

    @property
    def covered(self) -> npt.NDArray[np.bool_]:
        """Cells at least one scan saw."""
        out: npt.NDArray[np.bool_] = self.count > 0
        return out


def merge_scans(
    scans: Sequence[Scan],
    resolution: float,
    origin: Sequence[float],
    shape: Sequence[int],
    *,
    sigma: float = KINECT_DEPTH_NOISE,
    quantum: float = KINECT_DEPTH_QUANTUM,
    k: Optional[float] = None,
    reference: Optional[int] = None,
    iterations: Optional[int] = None,
    align: Optional[bool] = None,
) -> Merged:
    """The stations' ``scans`` of one wall merged into one map of ``shape`` cells of
    ``resolution`` m from ``origin`` (the wall's map frame; every scan is ingested onto
    this one grid: per cell the mean of its pixels near their median, the rim of its
    image left out, NaN where it saw nothing). Not an average: (1) each scan's registration leaves it a small
    offset and tilt, a plane estimated by weighted least squares over the overlaps and
    removed (``align``, default True); overlaps fix the planes only relative to each
    other, so their mean is fixed at zero, or scan ``reference``'s plane; (2) per cell
    the observations are weighted by their expected noise (the camera's depth noise
    ``sigma`` and ``quantum``, carried to each cell by the ray's slant and by how many
    pixels fell in it, which falls with range² and with the incidence), those beyond
    ``k``·σ of the weighted median rejected (default 3; ``math.inf``: none), and
    averaged; ``iterations`` rounds of plane fit and rejection (default 3). Defaults
    left None are the core's (``rust/merge.rs``, which says more). Scans must see the
    same wall: plaster trowelled between two scans is a difference the merge takes for
    an error."""
    if isinstance(scans, (str, bytes)) or not isinstance(scans, Sequence):
        raise InvalidTypeError(f"scans must be a sequence of plastr.sensing.Scan, got {type(scans).__name__}")
    for i, s in enumerate(scans):
        if not isinstance(s, Scan):
            raise InvalidTypeError(f"scans[{i}] must be a plastr.sensing.Scan, got {type(s).__name__}")
    given_scans = []
    for i, s in enumerate(scans):
        try:
            data = as_metres(s.depth) if s.depth is not None else _args.array(s.points, "points")
        except PlastrError as e:
            raise type(e)(f"scans[{i}]: {e}") from None
        given_scans.append((data, s.camera if s.depth is not None else None, s.pose))
    given: Dict[str, Any] = {"k": k, "reference": reference, "iterations": iterations, "align": align}
    out = _core.merge_scans(
        given_scans,
        resolution,
        origin,  # type: ignore[arg-type]
        shape,  # type: ignore[arg-type]
        sigma,
        quantum,
        **{name: v for name, v in given.items() if v is not None},
    )
    return Merged(*out)


def read_depth(path: PathLike, key: Optional[str] = None) -> npt.NDArray[Any]:
    """A depth image from ``.npy``, ``.npz`` (``key``, else ``depth``, else its only
    array) or a 16-bit PNG (millimetres, as a Kinect records them)."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix == ".npy":
        return np.asarray(np.load(p, allow_pickle=False))
    if suffix == ".npz":
        with np.load(p, allow_pickle=False) as z:
            names = list(z.keys())
            name = key or ("depth" if "depth" in names else names[0] if len(names) == 1 else None)
            if name is None or name not in names:
                raise SensingError(f"{p}: say which array is the depth (key=...); it holds {names}")
            return np.asarray(z[name])
    if suffix == ".png":
        from PIL import Image

        with Image.open(p) as im:
            if im.mode not in ("I;16", "I;16B", "I;16L", "I"):
                raise SensingError(f"{p}: a depth PNG must be 16-bit greyscale, got mode {im.mode}")
            return np.asarray(im, dtype=np.uint16) if im.mode != "I" else np.asarray(im).astype(np.uint16)
    raise SensingError(f"{p}: unknown depth format {suffix!r} (.npy, .npz, .png)")


_PLY_TYPES = {
    "char": "i1",
    "int8": "i1",
    "uchar": "u1",
    "uint8": "u1",
    "short": "i2",
    "int16": "i2",
    "ushort": "u2",
    "uint16": "u2",
    "int": "i4",
    "int32": "i4",
    "uint": "u4",
    "uint32": "u4",
    "float": "f4",
    "float32": "f4",
    "double": "f8",
    "float64": "f8",
}


def read_ply(path: PathLike) -> Array:
    """The vertices' (x, y, z) of a PLY point cloud (ascii or binary, either byte
    order), as an (n, 3) float64 array."""
    p = Path(path)
    with open(p, "rb") as f:
        if f.readline().strip() != b"ply":
            raise SensingError(f"{p}: not a PLY file")
        fmt, count, props, in_vertex, other_before = None, 0, [], False, []
        while True:
            line = f.readline()
            if not line:
                raise SensingError(f"{p}: the PLY header has no end_header")
            words = line.decode("ascii", "replace").split()
            if not words or words[0] in ("comment", "obj_info"):
                continue
            if words[0] == "format":
                fmt = words[1]
            elif words[0] == "element":
                in_vertex = words[1] == "vertex"
                if in_vertex:
                    count = int(words[2])
                elif count == 0:
                    other_before.append(words[1])
            elif words[0] == "property" and in_vertex:
                if words[1] == "list":
                    raise SensingError(f"{p}: list properties on vertices are not supported")
                if words[1] not in _PLY_TYPES:
                    raise SensingError(f"{p}: unknown PLY type {words[1]!r}")
                props.append((words[2], _PLY_TYPES[words[1]]))
            elif words[0] == "end_header":
                break
        if other_before:
            raise SensingError(f"{p}: elements before the vertices ({other_before}) are not supported")
        names = [n for n, _ in props]
        if not {"x", "y", "z"} <= set(names):
            raise SensingError(f"{p}: the vertices have no x, y, z properties (they have {names})")
        if fmt == "ascii":
            rows = [f.readline().split() for _ in range(count)]
            if any(len(r) < len(props) for r in rows):
                raise SensingError(f"{p}: truncated ascii vertex data")
            data = np.array([[float(r[names.index(k)]) for k in "xyz"] for r in rows], dtype=float).reshape(count, 3)
            return data
        if fmt not in ("binary_little_endian", "binary_big_endian"):
            raise SensingError(f"{p}: unknown PLY format {fmt!r}")
        order = "<" if fmt == "binary_little_endian" else ">"
        dtype = np.dtype([(n, order + t) for n, t in props])
        raw = f.read(dtype.itemsize * count)
        if len(raw) < dtype.itemsize * count:
            raise SensingError(f"{p}: truncated binary vertex data ({len(raw)} of {dtype.itemsize * count} bytes)")
        v = np.frombuffer(raw, dtype=dtype, count=count)
        return np.stack([v["x"], v["y"], v["z"]], axis=1).astype(np.float64)


@dataclass
class BagData:
    """What :func:`read_bag` found: depth frames (with the camera from their
    CameraInfo) or point clouds (each (n, 3), in the cloud's own frame)."""

    frames: List[npt.NDArray[Any]]
    camera: Optional[CameraModel]
    clouds: List[Array]


def _image(msg: Any) -> npt.NDArray[Any]:
    enc = str(msg.encoding)
    dtypes = {"16UC1": "u2", "mono16": "u2", "32FC1": "f4", "64FC1": "f8"}
    if enc not in dtypes:
        raise SensingError(f"depth image encoding {enc!r} is not supported ({', '.join(dtypes)})")
    dt = np.dtype(dtypes[enc]).newbyteorder(">" if msg.is_bigendian else "<")
    data = np.frombuffer(bytes(msg.data), dtype=dt)
    row = int(msg.step) // dt.itemsize
    img = data.reshape(int(msg.height), row)[:, : int(msg.width)]
    return img.astype(dt.newbyteorder("="))


def _cloud(msg: Any) -> Array:
    fields = {f.name: f for f in msg.fields}
    if not {"x", "y", "z"} <= set(fields):
        raise SensingError(f"PointCloud2 has no x, y, z fields (it has {sorted(fields)})")
    kinds = {7: "f4", 8: "f8"}
    order = ">" if msg.is_bigendian else "<"
    for k in "xyz":
        if fields[k].datatype not in kinds:
            raise SensingError(
                f"PointCloud2 field {k} has datatype {fields[k].datatype}; float32/float64 are supported"
            )
    dtype = np.dtype(
        {
            "names": list("xyz"),
            "formats": [order + kinds[fields[k].datatype] for k in "xyz"],
            "offsets": [fields[k].offset for k in "xyz"],
            "itemsize": int(msg.point_step),
        }
    )
    n = int(msg.width) * int(msg.height)
    v = np.frombuffer(bytes(msg.data), dtype=dtype, count=n)
    pts = np.stack([v["x"], v["y"], v["z"]], axis=1).astype(np.float64)
    return pts[np.isfinite(pts).all(axis=1)]


def read_bag(path: PathLike, topic: str, info_topic: Optional[str] = None) -> BagData:
    """Messages of ``topic`` in a ROS 1 (``.bag``) or ROS 2 (folder) bag: depth
    ``sensor_msgs/Image`` (with the camera of the first CameraInfo on ``info_topic``,
    default ``<topic's namespace>/camera_info``) or ``sensor_msgs/PointCloud2``.
    Needs ``rosbags`` (``pip install 'plastr[ros]'``)."""
    try:
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise PlastrError("reading bags needs rosbags: pip install 'plastr[ros]'") from None
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"no bag at {p}")
    info_topic = info_topic or topic.rsplit("/", 1)[0] + "/camera_info"
    frames: List[npt.NDArray[Any]] = []
    clouds: List[Array] = []
    camera: Optional[CameraModel] = None
    with AnyReader([p], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
        topics = sorted({c.topic for c in reader.connections})
        conns = [c for c in reader.connections if c.topic == topic]
        if not conns:
            raise SensingError(f"{p}: no topic {topic!r}; it has {topics}")
        kinds = {c.msgtype.split("/")[-1] for c in conns}
        if not kinds <= {"Image", "PointCloud2"}:
            raise SensingError(f"{p}: topic {topic!r} carries {sorted(kinds)}, not Image or PointCloud2")
        for conn, _, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            if conn.msgtype.endswith("PointCloud2"):
                clouds.append(_cloud(msg))
            else:
                frames.append(_image(msg))
        if frames:
            infos = [c for c in reader.connections if c.topic == info_topic]
            for conn, _, raw in reader.messages(connections=infos):
                camera = CameraModel.from_camera_info(reader.deserialize(raw, conn.msgtype))
                break
    return BagData(frames, camera, clouds)
