"""Walls of kinds neither built-in suite holds, to check planners on plaster they were
not developed on: writes scenario .npz files (the format of ``plastr.Scene.load``).

    .venv/bin/python scripts/other_walls.py OUT [--per-kind 2] [--seed 0]

Each kind is drawn with and without a bare margin around the work area (``-margin`` /
``-flush`` in the file name), on work areas of varied size (0.4–1.4 m × 0.4–0.9 m,
3 mm cells), with camera-like noise. Kinds:

- ``pile``: one big pile of all the plaster on a bare wall;
- ``corners``: plaster only in one to three corners;
- ``gradient``: a coat that thickens across the wall, from bare to thick;
- ``hollow``: an even coat with a large bare patch to fill;
- ``spatter``: many small splashes;
- ``ridges``: parallel ridges left by a notched trowel, at a random angle;
- ``border``: plaster along the work area's edges, little in the middle;
- ``heap-and-hole``: a heap beside a hollow in a thin coat;
- ``heavy``: far more plaster than the suites, in big overlapping dollops;
- ``steps``: two plateaus of different thickness meeting along a line;
- ``grooves``: an even coat cut by narrow bare grooves;
- ``outliers``: an even coat with a bump, and 0.5–2 % of cells badly measured.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Callable, Dict

import numpy as np

import plastr

RES = 0.003


def _blob(x: np.ndarray, y: np.ndarray, cx: float, cy: float, rx: float, ry: float, h: float) -> np.ndarray:
    r2 = ((x - cx) / rx) ** 2 + ((y - cy) / ry) ** 2
    return h * np.clip(1.0 - r2, 0.0, None) ** 1.5


def pile(rng, x, y, w, h):
    cx, cy = rng.uniform(0.25, 0.75) * w, rng.uniform(0.3, 0.7) * h
    return _blob(x, y, cx, cy, rng.uniform(0.1, 0.18), rng.uniform(0.08, 0.15), rng.uniform(0.025, 0.04))


def corners(rng, x, y, w, h):
    z = np.zeros_like(x)
    for k in rng.choice(4, size=rng.integers(1, 4), replace=False):
        cx = (0.12 if k % 2 == 0 else 0.88) * w
        cy = (0.15 if k < 2 else 0.85) * h
        z += _blob(x, y, cx, cy, rng.uniform(0.12, 0.2), rng.uniform(0.1, 0.16), rng.uniform(0.01, 0.02))
    return z


def gradient(rng, x, y, w, h):
    a = rng.uniform(0, 2 * np.pi)
    u = (x - w / 2) * np.cos(a) + (y - h / 2) * np.sin(a)
    u = (u - u.min()) / (u.max() - u.min())
    return rng.uniform(0.006, 0.01) * u**1.5


def hollow(rng, x, y, w, h):
    z = np.full_like(x, rng.uniform(0.004, 0.006))
    cx, cy = rng.uniform(0.3, 0.7) * w, rng.uniform(0.3, 0.7) * h
    r = ((x - cx) / rng.uniform(0.15, 0.25)) ** 2 + ((y - cy) / rng.uniform(0.1, 0.2)) ** 2
    return z * np.clip(r, 0.0, 1.0)


def spatter(rng, x, y, w, h):
    z = np.zeros_like(x)
    for _ in range(rng.integers(60, 120)):
        z += _blob(x, y, rng.uniform(0, w), rng.uniform(0, h), *rng.uniform(0.015, 0.04, 2), rng.uniform(0.004, 0.012))
    return z


def ridges(rng, x, y, w, h):
    a = rng.uniform(0, np.pi)
    u = x * np.cos(a) + y * np.sin(a)
    pitch = rng.uniform(0.02, 0.05)
    return rng.uniform(0.003, 0.005) * (1.0 + np.cos(2 * np.pi * u / pitch)) * rng.uniform(0.6, 1.0)


def border(rng, x, y, w, h):
    d = np.minimum(np.minimum(x, w - x), np.minimum(y, h - y))
    return rng.uniform(0.008, 0.014) * np.exp(-d / rng.uniform(0.03, 0.06))


def heap_and_hole(rng, x, y, w, h):
    z = np.full_like(x, rng.uniform(0.002, 0.003))
    cx, cy = rng.uniform(0.2, 0.4) * w, rng.uniform(0.3, 0.7) * h
    z += _blob(x, y, cx, cy, 0.08, 0.08, rng.uniform(0.02, 0.035))
    hx, hy = rng.uniform(0.6, 0.8) * w, rng.uniform(0.3, 0.7) * h
    return z * np.clip(((x - hx) / 0.15) ** 2 + ((y - hy) / 0.12) ** 2, 0.0, 1.0)


def heavy(rng, x, y, w, h):
    z = np.full_like(x, rng.uniform(0.002, 0.004))
    for _ in range(rng.integers(15, 30)):
        z += _blob(x, y, rng.uniform(0, w), rng.uniform(0, h), *rng.uniform(0.04, 0.09, 2), rng.uniform(0.01, 0.03))
    return z


def steps(rng, x, y, w, h):
    a = rng.uniform(0, 2 * np.pi)
    u = (x - w / 2) * np.cos(a) + (y - h / 2) * np.sin(a)
    return np.where(u > rng.uniform(-0.1, 0.1), rng.uniform(0.006, 0.01), rng.uniform(0.0, 0.002))


def grooves(rng, x, y, w, h):
    z = np.full_like(x, rng.uniform(0.004, 0.007))
    for _ in range(rng.integers(3, 7)):
        a = rng.uniform(0, np.pi)
        d = np.abs((x - rng.uniform(0, w)) * np.sin(a) - (y - rng.uniform(0, h)) * np.cos(a))
        z *= np.clip(d / rng.uniform(0.01, 0.03), 0.0, 1.0)
    return z


def outliers(rng, x, y, w, h):
    z = np.full_like(x, rng.uniform(0.003, 0.005)) + _blob(x, y, w / 2, h / 2, 0.2, 0.15, 0.01)
    bad = rng.random(x.shape) < rng.uniform(0.005, 0.02)
    return np.where(bad, z + rng.choice([-1.0, 1.0], x.shape) * rng.uniform(0.005, 0.02, x.shape), z)


KINDS: Dict[str, Callable] = {
    "pile": pile,
    "corners": corners,
    "gradient": gradient,
    "hollow": hollow,
    "spatter": spatter,
    "ridges": ridges,
    "border": border,
    "heap-and-hole": heap_and_hole,
    "heavy": heavy,
    "steps": steps,
    "grooves": grooves,
    "outliers": outliers,
}


def wall(kind: str, seed: int, margin: float) -> plastr.Scene:
    """One wall of ``kind``: its plaster on a work area of random size, inside a bare
    ``margin`` (metres; 0: the map is the work area), with camera-like noise."""
    rng = np.random.default_rng([seed, list(KINDS).index(kind), int(margin * 1000)])
    w, h = (round(rng.uniform(*r) / RES) * RES for r in ((0.4, 1.4), (0.4, 0.9)))
    cols, rows = round((w + 2 * margin) / RES), round((h + 2 * margin) / RES)
    x = (np.arange(cols) + 0.5) * RES - margin
    y = (np.arange(rows) + 0.5) * RES - margin
    x, y = np.meshgrid(x, y)
    z = KINDS[kind](rng, x, y, w, h)
    inside = (x >= 0) & (x <= w) & (y >= 0) & (y <= h)
    z = np.where(inside, z, 0.0) + rng.normal(0.0, 0.0005, z.shape)
    emap = plastr.ElevationMap(np.minimum(z, 0.045), RES)
    work_area = (margin, margin, margin + w, margin + h)
    return plastr.Scene(emap, work_area)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("out", type=Path)
    p.add_argument("--per-kind", type=int, default=2, help="walls per kind and margin setting (default 2)")
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)
    for kind in KINDS:
        for margin, tag in ((0.15, "margin"), (0.0, "flush")):
            for i in range(a.per_kind):
                wall(kind, a.seed * 1000 + i, margin).save(a.out / f"{kind}-{tag}-{i}.npz")
    print(f"wrote {len(KINDS) * 2 * a.per_kind} walls to {a.out}")


if __name__ == "__main__":
    main()
