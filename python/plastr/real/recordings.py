"""Sim-to-real data and its files, apart from the maths over it
(:mod:`plastr.real.calibration`): a :class:`Pair` is one executed sweep between two
measurements of the wall (the measured map before it, the sweep, the measured map after
it, and optionally the trowel buffer the model predicted before it, which no camera
sees); pairs are kept one ``.npz`` each, a recording is a folder of them with the scene
they were planned on, and a fitted :class:`plastr.Model` is kept as JSON.

The model file format (JSON): ``{"format": "plastr-model", "version": 1, "model":
{...}}``, the model's fields by name (``Model.as_dict()``; ``b`` in metres or null; a
field left out is its default), and optionally ``"fit"``: the fit's report (pairs,
Table I before and after), for people.

A recording (what ``plastr record`` writes, one folder per wall) is a pair folder with
``scene.npz``, the scene the sweeps were planned on (:func:`plastr.real.closed_loop.belief_scene`),
beside the pairs: :func:`save_recording`, :func:`load_recordings`.

The pair file format (one ``.npz`` per pair, ``pair-00000.npz``, ... in a folder):
``before`` and ``after`` (2-D float64, metres, rows along y, the same grid),
``resolution`` (m), ``origin`` (x, y, m), ``sweep`` (x_start, y_start, x_goal,
y_goal, m), and optionally ``buffer`` (the predicted bin volumes, m³; absent or
empty: none).
"""

from __future__ import annotations

import io
import json
import os
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Dict, List, Optional, Protocol, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

from .._core import ElevationMap, Model, Sweep
from .._files import atomic_write
from ..errors import InvalidTypeError, InvalidValueError, ScenarioFileError
from ..scene import Scene

__all__ = [
    "Pair",
    "FitReport",
    "MODEL_FORMAT",
    "SCENE_FILE",
    "save_pairs",
    "load_pairs",
    "save_recording",
    "load_recordings",
    "save_model",
    "load_model",
]

PathLike = Union[str, "os.PathLike[str]"]


@dataclass(frozen=True)
class Pair:
    """One executed sweep between two measured maps of the same grid; ``buffer``: the
    model's predicted bins before it (m³), or None (an empty buffer)."""

    before: ElevationMap
    sweep: Sweep
    after: ElevationMap
    buffer: Optional[npt.NDArray[np.float64]] = None

    def __post_init__(self) -> None:
        for name in ("before", "after"):
            value = getattr(self, name)
            if not isinstance(value, ElevationMap):
                raise InvalidTypeError(f"{name} must be a plastr.ElevationMap, got {type(value).__name__}")
        if not isinstance(self.sweep, Sweep):
            raise InvalidTypeError(f"sweep must be a plastr.Sweep, got {type(self.sweep).__name__}")
        b, a = self.before, self.after
        if (b.shape, b.resolution, b.origin) != (a.shape, a.resolution, a.origin):
            raise InvalidValueError(
                f"before and after must share one grid, got {b.shape} at {b.resolution} m from {b.origin} "
                f"and {a.shape} at {a.resolution} m from {a.origin}"
            )


MODEL_FORMAT = "plastr-model"


class FitReport(Protocol):
    """What :func:`save_model` keeps of a fit, for people (:class:`plastr.real.calibration.Fit`)."""

    def report_json(self) -> Dict[str, Any]: ...


def save_model(model: Model, path: PathLike, report: Optional[FitReport] = None) -> Path:
    """Writes ``model`` as JSON (format in the module docs), whole or not at all, with
    ``report``'s Table I before and after for people; returns the path."""
    if not isinstance(model, Model):
        raise InvalidTypeError(f"model must be a plastr.Model, got {type(model).__name__}")
    doc: Dict[str, Any] = {
        "format": MODEL_FORMAT,
        "version": 1,
        "model": model.as_dict(),
    }
    if report is not None:
        doc["fit"] = report.report_json()
    out = Path(path)
    atomic_write(out, (json.dumps(doc, indent=2) + "\n").encode())
    return out


def load_model(path: PathLike) -> Model:
    """The model of a JSON file written by :func:`save_model`; a file that is not one
    raises ScenarioFileError naming it and the problem."""
    p = Path(path)
    try:
        doc = json.loads(p.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ScenarioFileError(f"{p}: not a plastr model JSON file ({e})") from e
    if not isinstance(doc, dict) or doc.get("format") != MODEL_FORMAT or not isinstance(doc.get("model"), dict):
        raise ScenarioFileError(f"{p}: not a plastr model file (no format {MODEL_FORMAT!r} with a 'model' object)")
    if doc.get("version") != 1:
        raise ScenarioFileError(f"{p}: model file version {doc.get('version')!r}, this plastr reads version 1")
    fields = doc["model"]
    unknown = sorted(set(fields) - set(Model().as_dict()))
    if unknown:
        raise ScenarioFileError(f"{p}: unknown model parameter(s) {', '.join(map(repr, unknown))}")
    try:
        return Model(**fields)
    except (InvalidValueError, InvalidTypeError) as e:
        raise ScenarioFileError(f"{p}: {e}") from e


SCENE_FILE = "scene.npz"


def save_recording(pairs: Sequence[Pair], scene: Scene, folder: PathLike) -> Path:
    """Writes ``pairs`` (:func:`save_pairs`) and then ``scene`` as ``scene.npz`` in
    ``folder``: a folder with its scene file is a whole recording. Returns the folder."""
    out = Path(folder)
    save_pairs(pairs, out)
    buf = io.BytesIO()
    scene.save(buf)
    atomic_write(out / SCENE_FILE, buf.getvalue())
    return out


def load_recordings(folders: Sequence[PathLike]) -> Tuple[List[Pair], List[Scene]]:
    """The pairs of every recording in ``folders`` (each a recording, or a folder of
    recordings, searched one level down, in name order) and one scene per pair; the
    scenes' trowel is the default :class:`plastr.Trowel` (the scene file does not hold
    it)."""
    pairs: List[Pair] = []
    scenes: List[Scene] = []
    for f in folders:
        f = Path(f)
        found = [f] if (f / SCENE_FILE).exists() else sorted(d for d in f.iterdir() if (d / SCENE_FILE).exists())
        if not found:
            raise ScenarioFileError(f"{str(f)!r} holds no recording (a folder with {SCENE_FILE} and pair files)")
        for d in found:
            scene = Scene.load(d / SCENE_FILE)
            got = load_pairs(d)
            pairs += got
            scenes += [scene] * len(got)
    return pairs, scenes


def save_pairs(pairs: Sequence[Pair], folder: PathLike, start: int = 0) -> List[Path]:
    """Writes each pair as ``folder/pair-NNNNN.npz`` (format in the module docs), each
    file whole or not at all, numbered from ``start`` (a loop adds its pairs one at a
    time); returns the paths."""
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for i, p in enumerate(pairs):
        if not isinstance(p, Pair):
            raise InvalidTypeError(f"pairs[{i}] must be a plastr.real.calibration.Pair, got {type(p).__name__}")
        # no buffer (a robot's pairs): an empty array, which loads as None
        buffer = np.asarray(p.buffer if p.buffer is not None else [], dtype=np.float64)
        path = out / f"pair-{start + i:05d}.npz"
        buf = io.BytesIO()
        np.savez(
            buf,
            before=p.before.data,
            after=p.after.data,
            resolution=np.float64(p.before.resolution),
            origin=np.asarray(p.before.origin, dtype=np.float64),
            sweep=np.asarray(p.sweep.as_tuple(), dtype=np.float64),
            buffer=buffer,
        )
        atomic_write(path, buf.getvalue())
        paths.append(path)
    return paths


def load_pairs(folder: PathLike) -> List[Pair]:
    """The pairs of ``folder``'s ``*.npz`` files but ``scene.npz``, sorted by name
    (format in the module docs); a bad file raises ScenarioFileError naming it."""
    files = sorted(f for f in Path(folder).glob("*.npz") if f.name != SCENE_FILE)
    if not files:
        raise ScenarioFileError(f"no pair .npz files in {str(folder)!r}")
    pairs = []
    for path in files:
        try:
            with np.load(path, allow_pickle=False) as z:
                missing = [k for k in ("before", "after", "resolution", "origin", "sweep") if k not in z.files]
                if missing:
                    raise ScenarioFileError(f"{path}: missing {', '.join(repr(k) for k in missing)}")
                res, origin = float(z["resolution"]), tuple(float(v) for v in z["origin"])
                s = [float(v) for v in z["sweep"]]
                if len(s) != 4 or len(origin) != 2:
                    raise ScenarioFileError(f"{path}: 'sweep' must hold 4 numbers and 'origin' 2")
                pairs.append(
                    Pair(
                        ElevationMap(np.asarray(z["before"], dtype=np.float64), res, origin),
                        Sweep((s[0], s[1]), (s[2], s[3])),
                        ElevationMap(np.asarray(z["after"], dtype=np.float64), res, origin),
                        np.asarray(z["buffer"], dtype=np.float64) if "buffer" in z.files and z["buffer"].size else None,
                    )
                )
        except ScenarioFileError:
            raise
        except (zipfile.BadZipFile, ValueError, EOFError, TypeError) as e:
            raise ScenarioFileError(f"{path}: not a pair .npz file ({e})") from e
    return pairs
