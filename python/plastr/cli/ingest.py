"""``plastr ingest``: depth images, a bag or point clouds, a camera and its pose ->
a scenario .npz (:mod:`plastr.sensing`)."""

from __future__ import annotations

import argparse
import json
from typing import Any

import numpy as np

from ..errors import ExperimentError
from ..scene import Scene
from ..sensing import depth, readers

__all__ = ["add_parser", "run"]


def add_parser(sub: Any) -> argparse.ArgumentParser:
    g: argparse.ArgumentParser = sub.add_parser("ingest", help="depth images, a bag or point clouds -> a scenario .npz")
    src = g.add_mutually_exclusive_group(required=True)
    src.add_argument("--depth", nargs="+", help="depth images (.npy, .npz, 16-bit PNG); several are median-filtered")
    src.add_argument("--bag", help="a ROS 1 .bag or ROS 2 bag folder (with --topic)")
    src.add_argument("--ply", nargs="+", help="PLY point clouds in the camera frame")
    g.add_argument("--topic", help="the bag's depth Image or PointCloud2 topic")
    g.add_argument("--info-topic", help="the bag's CameraInfo topic (default: <topic namespace>/camera_info)")
    g.add_argument("--camera", help="Azure Kinect raw calibration JSON")
    g.add_argument("--mode", default="NFOV_UNBINNED", help="Azure Kinect depth mode (default NFOV_UNBINNED)")
    g.add_argument("--camera-info", help="a ROS CameraInfo as JSON")
    g.add_argument("--intrinsics", nargs=6, type=float, metavar=("FX", "FY", "CX", "CY", "WIDTH", "HEIGHT"))
    g.add_argument("--distortion", nargs="+", type=float, help="k1 k2 p1 p2 [k3 [k4 k5 k6]] with --intrinsics")
    g.add_argument("--pose", help="surface_from_camera, 4x4 (.npy or text)")
    g.add_argument("--fit-bare", help="a depth image of the bare surface to fit the pose to")
    g.add_argument("--resolution", type=float, default=0.003, help="cell size, m (default 0.003)")
    g.add_argument("--origin", type=float, nargs=2, required=True, metavar=("X0", "Y0"), help="grid corner, m")
    g.add_argument("--shape", type=int, nargs=2, required=True, metavar=("ROWS", "COLS"))
    g.add_argument("--work-area", type=float, nargs=4, metavar=("X0", "Y0", "X1", "Y1"))
    g.add_argument("--nu", type=float, default=100e-6, help="excess volume of eq. 3, m^3 (default 100e-6)")
    g.add_argument("--out", required=True, help="scenario .npz to write")
    return g


def _load_pose(path: str) -> Any:
    pose = np.load(path) if path.endswith(".npy") else np.loadtxt(path)
    if pose.shape != (4, 4):
        raise ExperimentError(f"--pose {path}: expected a 4x4 matrix, got shape {pose.shape}")
    return pose


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Depth (or points) + camera + pose -> a scenario .npz."""
    if args.bag and not args.topic:
        parser.error("--bag needs --topic")
    camera = None
    if args.camera:
        camera = depth.CameraModel.from_k4a_json(args.camera, args.mode)
    elif args.camera_info:
        with open(args.camera_info, encoding="utf-8") as f:
            camera = depth.CameraModel.from_camera_info(json.load(f))
    elif args.intrinsics:
        fx, fy, cx, cy, w, h = args.intrinsics
        camera = depth.CameraModel(fx, fy, cx, cy, int(w), int(h), args.distortion or [])
    frames, clouds = [], []
    if args.bag:
        data = readers.read_bag(args.bag, args.topic, args.info_topic)
        frames, clouds = data.frames, data.clouds
        camera = camera or data.camera
    elif args.ply:
        clouds = [readers.read_ply(p) for p in args.ply]
    else:
        frames = [readers.read_depth(p) for p in args.depth]
    if frames and camera is None:
        raise depth.SensingError("depth images need a camera: --camera K4A.json, --camera-info or --intrinsics")
    if args.pose:
        pose = _load_pose(args.pose)
    elif args.fit_bare:
        if camera is None:
            raise depth.SensingError("--fit-bare needs a camera")
        pose = depth.fit_surface_pose(readers.read_depth(args.fit_bare), camera)
    else:
        raise depth.SensingError("give the camera's pose in the surface frame (--pose) or a bare scan (--fit-bare)")
    grid = dict(resolution=args.resolution, origin=tuple(args.origin), shape=tuple(args.shape))
    if frames:
        assert camera is not None
        emap, mask = depth.depth_to_elevation(depth.median_depth(frames), camera, pose, **grid)
    else:
        pts = np.concatenate(clouds) if clouds else np.zeros((0, 3))
        if len(pts) == 0:
            raise depth.SensingError("no points to ingest")
        emap, mask = depth.points_to_elevation(pts, surface_from_camera=pose, **grid)
    scene = Scene(emap, tuple(args.work_area) if args.work_area else None, None, args.nu)
    scene.save(args.out)
    print(
        f"wrote {args.out}: {emap.shape[0]} x {emap.shape[1]} cells of {emap.resolution * 1e3:g} mm, "
        f"{mask.mean():.1%} measured (the rest filled from neighbours), target height "
        f"{scene.target_height * 1e3:.2f} mm"
    )
    return 0
