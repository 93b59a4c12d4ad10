"""One map of a wall from the stations' scans.

:func:`merge_scans`: the scans of several stations (a :class:`Scan` each: depth or
points, and the camera's pose on the wall, :func:`camera_in_wall`) merged into one map
of the whole wall (:class:`Merged`): per-scan offset and tilt removed by least squares
over the overlaps, then per cell a noise-weighted mean with outliers rejected
(``rust/sensing/merge.rs``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Dict, Optional, Sequence

import numpy as np
import numpy.typing as npt

from .. import _args, _core
from .._core import ElevationMap
from ..errors import InvalidTypeError, InvalidValueError, PlastrError
from .depth import KINECT_DEPTH_NOISE, KINECT_DEPTH_QUANTUM, as_metres

__all__ = [
    "Scan",
    "Merged",
    "camera_in_wall",
    "merge_scans",
]

Array = npt.NDArray[np.float64]


def camera_in_wall(surface: npt.ArrayLike, base_from_camera: npt.ArrayLike) -> Array:
    """The camera's pose on the wall (wall_from_camera, the pose :class:`Scan` takes):
    ``inv(surface) @ base_from_camera``, where ``surface`` is the wall's map frame in the
    base at this station (the station's registered surface pose, base-from-surface as
    :attr:`plastr.robot.cell.Cell.surface`) and ``base_from_camera`` the camera on the base
    (:attr:`plastr.robot.cell.Cell.base_from_camera`; fixed on the base, so the same at every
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
    left None are the core's (``rust/sensing/merge.rs``, which says more). Scans must see the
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
