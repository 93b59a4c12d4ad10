"""Depth sensing, independent of any camera's SDK: the camera's model and a depth
frame's elevation map (:mod:`.depth`), reading frames from files and bags
(:mod:`.readers`), merging scans from several poses (:mod:`.merge`) and the camera's
systematic error, found from what the blade leaves (:class:`CameraPlane`, the plane of
measured minus true; :class:`CameraError`, its estimator in the closed loop,
``rust/sensing/camera_error.rs``). The cameras as devices are :mod:`plastr.robot.cameras`.

Mirrors the Rust core's ``rust/sensing/``.
"""

from __future__ import annotations

from .._core import CameraError, CameraPlane
from . import depth, merge, readers
from .depth import (
    K4A_DEPTH_MODES,
    K4A_LENS_MODELS,
    KINECT_DEPTH_NOISE,
    KINECT_DEPTH_QUANTUM,
    CameraModel,
    SensingError,
    as_metres,
    depth_to_elevation,
    fit_surface_pose,
    looking_at,
    median_depth,
    points_to_elevation,
)
from .merge import Merged, Scan, camera_in_wall, merge_scans
from .readers import BagData, read_bag, read_depth, read_ply

__all__ = [
    "depth",
    "merge",
    "readers",
    "CameraModel",
    "CameraPlane",
    "CameraError",
    "SensingError",
    "K4A_DEPTH_MODES",
    "K4A_LENS_MODELS",
    "KINECT_DEPTH_NOISE",
    "KINECT_DEPTH_QUANTUM",
    "as_metres",
    "median_depth",
    "depth_to_elevation",
    "points_to_elevation",
    "fit_surface_pose",
    "looking_at",
    "Scan",
    "Merged",
    "camera_in_wall",
    "merge_scans",
    "read_depth",
    "read_ply",
    "read_bag",
    "BagData",
]
