"""Writes python/plastr/data/ur10_collision.json: the UR10's collision geometry in the
frames of plastr's own chain, for :mod:`plastr.robot.safety`.

The source is example-robot-data's UR10 (``robots/ur_description/urdf/ur10_robot.urdf``,
ROS-Industrial's ``ur_description``, BSD), read with pinocchio (PyPI ``pin``, which
brings coal and ``example-robot-data``). For each collision geometry of the URDF:

1. its vertices (a mesh's, scaled; a box's eight corners) in its link's frame;
2. their convex hull (qhull, through coal): the distance of a convex set to a
   half-space is least at one of its vertices, so the hull's vertices give the same
   distance as the whole mesh, and are all that is kept (checked here: over 2 000
   directions, the least extent of the hull equals the mesh's);
3. moved into the frame after the link's joint in ``plastr.Robot.ur10()``: the offset
   T = T_plastr(q)⁻¹ · T_pinocchio(q) is found at random joint vectors and must be the same
   at all of them (to 1e-9 m / rad), with pinocchio's poses taken in the URDF's ``base``
   link, the controller's base frame (ROS's ``base_link`` is turned by π about z from it:
   checked too).

Run it (where ``pin`` is installed) with ``python scripts/ur10_collision.py``; it prints
each link's vertex counts and the largest offset spread, and refuses to write when a
check fails.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import json
import pathlib
import sys

import numpy as np

import plastr

ROOT = pathlib.Path(__file__).resolve().parent.parent
OUT = ROOT / "python" / "plastr" / "data" / "ur10_collision.json"
URDF = "robots/ur_description/urdf/ur10_robot.urdf"
#: The most the offset of a link's frame may vary over the random joint vectors (m, rad).
CONSTANT = 1e-9


def example_robot_data():
    """(version, the URDF's path, the package folder that ``package://`` resolves in)."""
    dist = importlib.metadata.distribution("example-robot-data")
    urdf = next(f for f in dist.files if str(f).endswith(URDF))
    path = pathlib.Path(dist.locate_file(urdf)).resolve()
    share = path.parents[len(pathlib.Path(URDF).parts) - 1]  # .../share/example-robot-data
    return dist.version, path, share.parent


def vertices(obj, coal):
    """The geometry's vertices in its parent joint's frame."""
    geom = obj.geometry
    if isinstance(geom, coal.Box):
        h = np.asarray(geom.halfSide)
        local = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h
    else:
        local = np.asarray(geom.vertices()) * np.asarray(obj.meshScale)
    m = obj.placement.homogeneous
    return local @ m[:3, :3].T + m[:3, 3]


def hull(points, coal):
    v = coal.StdVec_Vec3s()
    for p in points:
        v.append(np.asarray(p, dtype=float))
    out = np.asarray(coal.ConvexBase.convexHull(v, False, "").points())
    # the hull must reach as far as the mesh in every direction (it encloses it)
    dirs = np.random.default_rng(1).normal(size=(2000, 3))
    gap = np.abs((points @ dirs.T).min(axis=0) - (out @ dirs.T).min(axis=0)).max()
    if gap > 1e-12:
        raise SystemExit(f"the hull falls {gap} m short of its mesh")
    return out


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=pathlib.Path, default=OUT)
    parser.add_argument("--samples", type=int, default=200, help="random joint vectors for the frame offsets")
    args = parser.parse_args(argv)
    try:
        import coal
        import pinocchio as pin
    except ImportError:
        raise SystemExit("needs pinocchio: pip install pin example-robot-data") from None
    version, urdf, package = example_robot_data()
    model, collision, _ = pin.buildModelsFromUrdf(str(urdf), package_dirs=[str(package)])
    data = model.createData()
    robot = plastr.Robot.ur10(tool=np.eye(4))
    names = list(robot.joint_names)
    if [model.names[j] for j in range(1, model.njoints)] != names:
        raise SystemExit(f"joint names differ: {list(model.names)} vs {names}")
    base = model.getFrameId("base")
    rng = np.random.default_rng(0)
    offsets = {j: [] for j in range(model.njoints)}
    for _ in range(args.samples):
        q = rng.uniform(robot.limits[:, 0], robot.limits[:, 1])
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        world_from_base = data.oMf[base].homogeneous
        # the controller's base is ROS's base_link turned by π about z
        if not np.allclose(world_from_base, np.diag([-1.0, -1.0, 1.0, 1.0]), atol=1e-9):
            raise SystemExit(f"ROS base_link is not Rz(pi) from base:\n{world_from_base}")
        ours = robot.frames(q)
        for j in range(model.njoints):  # pinocchio's joint j is plastr's frame j (0: the base)
            theirs = np.linalg.solve(world_from_base, data.oMi[j].homogeneous)
            offsets[j].append(np.linalg.solve(ours[j], theirs))
    spread = 0.0
    for ts in offsets.values():
        ts = np.asarray(ts)
        spread = max(spread, float(np.abs(ts - ts[0]).max()))
    if spread > CONSTANT:
        raise SystemExit(f"the frame offsets are not constant: they vary by {spread}")
    bodies = []
    for obj in collision.geometryObjects:
        j = obj.parentJoint
        t = offsets[j][0]
        mesh = vertices(obj, coal)
        h = hull(mesh, coal)
        pts = h @ t[:3, :3].T + t[:3, 3]
        name = model.frames[obj.parentFrame].name
        bodies.append({"name": name, "frame": int(j), "points": np.round(pts, 6).tolist()})
        print(f"{name:16s} frame {j}: {len(mesh):4d} mesh vertices, {len(h):3d} on the hull")
    doc = {
        "about": (
            "The UR10's collision geometry for plastr.robot.safety: per link, the convex-hull vertices "
            "(m) of its collision mesh, in the frame after its joint in plastr.Robot.ur10() "
            "(frame 0: the base, the controller's base frame; i: after joint i)."
        ),
        "source": (
            f"example-robot-data {version} (PyPI example-robot-data; licence BSD-2-Clause, "
            f"robots/ur_description from ROS-Industrial's universal_robot, BSD): {URDF} and its "
            "meshes/ur10/collision/*.stl"
        ),
        "made_by": (
            "scripts/ur10_collision.py: each collision geometry's vertices, their convex hull (qhull "
            "through coal), moved by the constant offset T_plastr(q)^-1 T_pinocchio(q) "
            f"(constant to {spread:.1e} over {args.samples} random q; pinocchio's poses in the URDF's "
            "base link, Rz(pi) from ROS's base_link), rounded to 1e-6 m"
        ),
        "bodies": bodies,
    }
    # one point a line: the file stays small and a diff shows which points moved
    text = json.dumps(doc, indent=1)
    for b in bodies:
        listed = json.dumps(b["points"], indent=1)
        text = text.replace(
            "\n".join("   " + line if i else line for i, line in enumerate(listed.splitlines())),
            "[\n" + ",\n".join("    " + json.dumps(p) for p in b["points"]) + "\n   ]",
            1,
        )
    args.out.write_text(text + "\n")
    print(f"wrote {args.out} ({sum(len(b['points']) for b in bodies)} points; offsets constant to {spread:.1e})")


if __name__ == "__main__":
    sys.exit(main())
