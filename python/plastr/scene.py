"""Scenes and the scenario file format.

A scenario file is an ``.npz`` with ``elevation`` (2-D float64, metres, rows along y),
``resolution`` (metres) and optionally ``origin`` (x, y) and ``work_area``
(x0, y0, x1, y1), both in metres in the map's frame. Without ``work_area`` the work
area is the whole map. ``nu`` (m³) is stored too so a scene round-trips exactly;
files without it get the default 100 cm³.
"""

from __future__ import annotations

import os
import zipfile
from typing import IO, Any, Optional, Tuple, Union, cast

import numpy as np

from . import _core
from .errors import InvalidTypeError, ScenarioFileError

__all__ = ["Scene"]

PathLike = Union[str, "os.PathLike[str]"]


def _scalar(npz: "np.lib.npyio.NpzFile", key: str, path: PathLike) -> float:
    value = np.asarray(npz[key])
    if value.shape != () or not np.issubdtype(value.dtype, np.number):
        raise ScenarioFileError(f"{path}: '{key}' must be a number, got {value.dtype} array of shape {value.shape}")
    return float(value)


def _vector(npz: "np.lib.npyio.NpzFile", key: str, n: int, path: PathLike) -> Tuple[float, ...]:
    value = np.asarray(npz[key])
    if value.shape != (n,) or not np.issubdtype(value.dtype, np.number):
        raise ScenarioFileError(
            f"{path}: '{key}' must hold {n} numbers, got {value.dtype} array of shape {value.shape}"
        )
    return tuple(float(v) for v in value)


class Scene(_core.Scene):
    """A wall to trowel: the initial :class:`ElevationMap`, the work area
    ``(x0, y0, x1, y1)`` in metres (the whole map when ``None``), the :class:`Trowel`
    and ν (m³) of eq. 3, which sets ``target_height``."""

    @classmethod
    def with_target(
        cls, elevation_map: _core.ElevationMap, work_area: Any, trowel: "_core.Trowel", target: float
    ) -> "Scene":
        """The scene of ``elevation_map`` and ``work_area`` whose target height is
        ``target`` (eq. 3 solved for ν): a station, or a window, of a whole wall that
        must meet the wall's target plane."""
        mean = cls(elevation_map, work_area, trowel, 0.0)  # its target: the work area's mean height
        nu = (mean.target_height - float(target)) * mean.work_cells * elevation_map.resolution**2
        return cls(elevation_map, work_area, trowel, nu)

    @classmethod
    def load(cls, path: PathLike, trowel: "_core.Trowel | None" = None) -> "Scene":
        """Reads a scenario ``.npz`` (format in the module docs); ``trowel`` defaults
        to :class:`Trowel` ``()``."""
        if not isinstance(path, (str, os.PathLike)):
            raise InvalidTypeError(f"path must be a path, got {type(path).__name__}")
        try:
            npz = np.load(path, allow_pickle=False)
        except (zipfile.BadZipFile, ValueError, EOFError) as e:
            raise ScenarioFileError(f"{path}: not a scenario .npz file ({e})") from e
        if not isinstance(npz, np.lib.npyio.NpzFile):
            raise ScenarioFileError(f"{path}: not a scenario .npz file (it holds a single array)")
        with npz:
            missing = [k for k in ("elevation", "resolution") if k not in npz.files]
            if missing:
                raise ScenarioFileError(f"{path}: missing {', '.join(repr(k) for k in missing)} (has {npz.files})")
            elevation = np.asarray(npz["elevation"])
            if elevation.ndim != 2 or not np.issubdtype(elevation.dtype, np.number):
                raise ScenarioFileError(
                    f"{path}: 'elevation' must be a 2-D numeric array, got {elevation.dtype} of shape {elevation.shape}"
                )
            resolution = _scalar(npz, "resolution", path)
            origin = cast(Tuple[float, float], _vector(npz, "origin", 2, path)) if "origin" in npz.files else (0.0, 0.0)
            work_area: Optional[Tuple[float, float, float, float]] = None
            if "work_area" in npz.files:
                work_area = cast(Tuple[float, float, float, float], _vector(npz, "work_area", 4, path))
            nu = _scalar(npz, "nu", path) if "nu" in npz.files else _core.DEFAULT_NU
        try:
            emap = _core.ElevationMap(elevation.astype(np.float64), resolution, origin)
            return cls(emap, work_area, trowel, nu)
        except ValueError as e:
            raise ScenarioFileError(f"{path}: {e}") from e

    def save(self, path: Union[PathLike, IO[bytes]]) -> None:
        """Writes the scene as a scenario ``.npz`` (to a path or a binary file). The
        trowel is not part of the format; pass it again when loading if it is not the
        default."""
        emap = self.elevation_map
        np.savez(
            path,
            elevation=emap.data,
            resolution=np.float64(emap.resolution),
            origin=np.asarray(emap.origin, dtype=np.float64),
            work_area=np.asarray(self.work_area, dtype=np.float64),
            nu=np.float64(self.nu),
        )
