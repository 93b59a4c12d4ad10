"""Readers of depth and point files: :func:`read_depth` (.npy, .npz, 16-bit PNG),
:func:`read_ply`, :func:`read_bag` (ROS 1 / ROS 2 bags through ``rosbags``: depth images
with their CameraInfo, or PointCloud2)."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, List, Optional, Union

import numpy as np
import numpy.typing as npt

from ..errors import PlastrError, SensingError
from .depth import CameraModel

__all__ = [
    "read_depth",
    "read_ply",
    "read_bag",
    "BagData",
]

PathLike = Union[str, "os.PathLike[str]"]
Array = npt.NDArray[np.float64]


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
