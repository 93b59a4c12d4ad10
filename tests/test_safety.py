"""plastr.robot.safety: the collision model against the wall, the envelope, and the check
every motion passes before it is sent; the agreement with coal through pinocchio."""

import importlib.util
import json
import math
import os
import pathlib

import numpy as np
import pytest

import plastr
from plastr import robot as R
from plastr.errors import InvalidTypeError, InvalidValueError, MotionError
from plastr.robot import safety

ROOT = pathlib.Path(__file__).resolve().parent.parent
ROBOT = plastr.Robot.ur10()
MODEL = safety.CollisionModel.ur10()
SURFACE = R.wall_pose()
ENVELOPE = safety.Envelope()


def pin_or_skip():
    """pinocchio (PyPI ``pin``, in the test extra): CI must run these tests, not skip them."""
    if os.environ.get("PLASTR_REQUIRE_PIN") == "1":
        import pinocchio
    else:
        pinocchio = pytest.importorskip("pinocchio")
    return pinocchio


@pytest.fixture(scope="module")
def sim():
    return plastr.Simulator(plastr.scenarios.builtin(0, "margin"))


def motion(sim, start=(0.4, 0.3), goal=(0.9, 0.6), **kw):
    sweep = plastr.Sweep(start, goal)
    pitch = kw.pop("pitch", sim.pitch_for(sweep.start, sweep.goal))
    return R.plan_motion(ROBOT, SURFACE, sweep, pitch, sim.target_height, **kw)


def highest(sim):
    return float(np.max(sim.elevation_map().data))


def test_the_envelope_round_trips_through_json_and_refuses_bad_fields():
    env = safety.Envelope(box_max=(1.0, 1.0, 1.0), halfspaces=[(0, 0, 1, -0.8)], max_force=30)
    d = env.to_json()
    assert json.loads(json.dumps(d)) == d and d["halfspaces"] == [[0.0, 0.0, 1.0, -0.8]]
    assert safety.Envelope.from_json(d) == env and safety.Envelope.from_json({}) == safety.Envelope()
    assert ENVELOPE.margin == safety.MARGIN == 0.01
    with pytest.raises(InvalidValueError, match=r"unknown envelope fields \['margn'\]"):
        safety.Envelope.from_json({"margn": 0.02})
    with pytest.raises(InvalidValueError, match="box_min .* must lie below box_max"):
        safety.Envelope(box_min=(0, 0, 2))
    with pytest.raises(InvalidValueError, match="max_force must be > 0"):
        safety.Envelope(max_force=0)
    with pytest.raises(InvalidValueError, match="margin must be >= 0"):
        safety.Envelope(margin=-0.01)
    with pytest.raises(InvalidValueError, match=r"halfspaces\[0\] must be 4 real numbers"):
        safety.Envelope(halfspaces=[(0, 0, 1)])
    with pytest.raises(InvalidTypeError, match="an envelope must be a dict"):
        safety.Envelope.from_json([1])


def test_the_wall_is_the_surface_plane_moved_out_by_the_plaster():
    n, d = safety.wall(SURFACE, 0.02)[:3], safety.wall(SURFACE, 0.02)[3]
    # the default wall stands 0.75 m in front of the base, its normal back towards it
    assert np.allclose(n, [-1, 0, 0]) and math.isclose(d, -0.75 + 0.02)
    assert math.isclose(safety.wall(SURFACE, 0.0)[3] - safety.wall(SURFACE, 0.05)[3], -0.05)


def test_the_trowel_is_a_blade_with_its_stem_and_a_handle_up_to_the_flange():
    bodies = MODEL.bodies
    assert MODEL.names[-2:] == ["handle", "blade"] and MODEL.blade == "blade"
    tcp = ROBOT.dof + 1
    assert bodies.frames[-2:] == [tcp, tcp] and bodies.radii[-2:] == [0.02, 0.0]
    flange = np.linalg.inv(ROBOT.tool)[:3, 3]
    handle = bodies.points(len(bodies) - 2)
    assert np.allclose(handle[1], flange) and np.allclose(handle[0], [*flange[:2], 0.003 + 0.08])
    blade = bodies.points(len(bodies) - 1)
    t = plastr.Trowel()
    assert np.allclose(blade.min(axis=0), [-t.width / 2, 0, 0]) and np.allclose(
        blade[:8].max(axis=0), [t.width / 2, t.length, 0.003]
    )
    # the UR10's links from the data file, each fixed in the frame after its joint
    assert MODEL.names[:7] == ["base_link", "shoulder_link", "upper_arm_link", "forearm_link",
                               "wrist_1_link", "wrist_2_link", "wrist_3_link"]  # fmt: skip
    assert bodies.frames[:7] == list(range(7)) and max(len(bodies.points(i)) for i in range(8)) <= 300
    with pytest.raises(InvalidValueError, match="the flange 0.05 m above the blade"):
        safety.CollisionModel.ur10(tool=R.trowel_tool(handle=0.05))


def test_poses_that_hit_the_wall_and_poses_that_do_not():
    def clearance(lift, pitch=0.2):
        q = ROBOT.ik(R.contact_pose(SURFACE, (0.65, 0.45, 0.0), (0, 1), pitch, lift), ROBOT.start())[0]
        c = MODEL.clearance(q, safety.wall(SURFACE, 0.0)[None])
        return dict(zip(MODEL.names, c[:, 0]))

    # the blade 30 cm off the wall: everything clear by far more than the margin (the
    # elbow, the nearest, stands 18 cm off)
    far = clearance(0.3)
    assert math.isclose(far["blade"], 0.3, abs_tol=1e-6) and min(far.values()) > 0.15
    # on the wall: the blade touches (its edge at 0), the handle stands clear
    on = clearance(0.0)
    assert abs(on["blade"]) < 1e-6 and on["handle"] > 0.05 and min(on.values()) == on["blade"]
    # pushed 16 cm through the wall: the handle and the wrist's last link are in it
    through = clearance(-0.16)
    assert through["handle"] < 0 and through["wrist_3_link"] < 0 and through["base_link"] > 0.5
    # the clearance moves with the wall: 1 cm of plaster takes 1 cm off every body
    q = ROBOT.start()
    a, b = MODEL.clearance(q, np.array([safety.wall(SURFACE, 0.0), safety.wall(SURFACE, 0.01)])).T
    assert np.allclose(a - b, 0.01)
    trajectory = MODEL.clearance(np.array([q, q]), safety.wall(SURFACE, 0.0)[None])
    assert trajectory.shape == (2, len(MODEL.names), 1) and np.allclose(trajectory[1, :, 0], a)


def test_a_sweep_of_the_default_cell_passes_the_envelope(sim):
    m = motion(sim)
    assert m.ok and safety.check(m, ROBOT, ENVELOPE, SURFACE, highest(sim), 20.0) == []
    # the blade touches the plaster-high wall (it trowels it) and is not blamed for it
    c = MODEL.clearance(m.q, safety.wall(SURFACE, highest(sim))[None])
    assert c[:, MODEL.names.index("blade"), 0].min() < 0


def test_a_wall_of_deep_plaster_is_too_near_the_handle(sim):
    problems = safety.check(motion(sim), ROBOT, ENVELOPE, SURFACE, 0.1, 20.0)
    assert problems and all(p.split()[0] in MODEL.names for p in problems)
    handle = next(p for p in problems if p.startswith("handle "))
    assert "mm into the wall (its plaster 100.0 mm out) at t = " in handle and "(stroke)" in handle
    assert handle.endswith("it must keep 10 mm") and not any(p.startswith("blade") for p in problems)


def test_the_plaster_as_a_height_field_counts_only_where_the_arm_is(sim):
    m = motion(sim)  # the stroke from (0.4, 0.3) to (0.9, 0.6)
    em = sim.elevation_map()
    flat = plastr.ElevationMap(np.full(em.shape, 0.02), em.resolution, em.origin)
    # flat plaster: the height field is the plane at its height, value for value
    assert safety.check(m, ROBOT, ENVELOPE, SURFACE, 0.02, 20.0, plaster=flat) == safety.check(
        m, ROBOT, ENVELOPE, SURFACE, 0.02, 20.0
    )
    field = plastr._core.HeightField(SURFACE, flat)
    planes = safety.wall(SURFACE, 0.02)[None]
    assert np.allclose(ROBOT.field_clearances(m.q, MODEL.bodies, field, 0.01), MODEL.clearance(m.q, planes)[:, :, 0])
    # a 10 cm pile in the far corner fences the arm off everywhere as a plane, not as the plaster it is
    data = flat.data.copy()
    r, c = int((0.72 - em.origin[1]) / em.resolution), int((0.2 - em.origin[0]) / em.resolution)
    data[r - 10 : r, c - 10 : c] = 0.1
    pile = plastr.ElevationMap(data, em.resolution, em.origin)
    assert safety.check(m, ROBOT, ENVELOPE, SURFACE, 0.1, 20.0)
    assert safety.check(m, ROBOT, ENVELOPE, SURFACE, 0.1, 20.0, plaster=pile) == []
    # the same pile under the stroke's middle stops it: the handle would run into it
    r, c = int((0.45 - em.origin[1]) / em.resolution), int((0.65 - em.origin[0]) / em.resolution)
    data[r - 5 : r + 5, c - 5 : c + 5] = 0.1
    problems = safety.check(
        m, ROBOT, ENVELOPE, SURFACE, 0.1, 20.0, plaster=plastr.ElevationMap(data, em.resolution, em.origin)
    )
    assert any(p.startswith("handle ") and "the plaster under it" in p for p in problems)
    with pytest.raises(InvalidTypeError, match="plaster must be a plastr.ElevationMap"):
        safety.check(m, ROBOT, ENVELOPE, SURFACE, 0.1, 20.0, plaster=data)
    with pytest.raises(InvalidValueError, match="reach must be"):
        ROBOT.field_clearances(m.q, MODEL.bodies, field, -1.0)


def test_the_blade_may_touch_but_not_dig_in(sim):
    # pitched down, the blade's front would cut below the plane its edge runs on
    problems = safety.check(motion(sim, pitch=-0.1), ROBOT, ENVELOPE, SURFACE, highest(sim), 20.0)
    assert any(p.startswith("blade ") and "below the plane its edge is planned on" in p for p in problems)


def test_force_speed_box_and_other_half_spaces(sim):
    m = motion(sim)
    h = highest(sim)
    assert safety.check(m, ROBOT, ENVELOPE, SURFACE, h, 80.0) == ["contact force 80 N exceeds the envelope's 50 N"]
    fast = motion(sim, stroke_speed=0.3)
    assert safety.check(fast, ROBOT, ENVELOPE, SURFACE, h, 20.0) == [
        "stroke speed 0.3 m/s exceeds the envelope's 0.25 m/s"
    ]
    # the stroke climbs from z = 0.05 to 0.35 m: a box topped at 0.3 m cuts it
    low = safety.Envelope(box_max=(1.3, 1.3, 0.3))
    (p,) = safety.check(m, ROBOT, low, SURFACE, h, 20.0)
    assert p.startswith("TCP 50.0 mm beyond the box's z max (0.3 m) at t = ")  # at the goal, and the retract
    # a ceiling 0.5 m above the base: the elbow stands higher
    ceiling = safety.Envelope(halfspaces=[(0, 0, -1, -0.5)])
    problems = safety.check(m, ROBOT, ceiling, SURFACE, h, 20.0)
    assert any(p.startswith("forearm_link ") and "into half-space 0 (0, 0, -1, -0.5)" in p for p in problems)
    # the problems plan_motion found come first, unchanged
    far = motion(sim, start=(3.0, 0.3), goal=(3.2, 0.3))
    assert not far.ok and safety.check(far, ROBOT, ENVELOPE, SURFACE, h, 20.0)[: len(far.problems)] == far.problems


def test_bad_input_is_refused_by_name(sim):
    m = motion(sim)
    with pytest.raises(InvalidTypeError, match="motion must be a plastr.robot.Motion"):
        safety.check("m", ROBOT, ENVELOPE, SURFACE, 0.0, 20.0)
    with pytest.raises(InvalidTypeError, match="envelope must be"):
        safety.check(m, ROBOT, {}, SURFACE, 0.0, 20.0)
    with pytest.raises(InvalidValueError, match="plaster_height must be finite"):
        safety.check(m, ROBOT, ENVELOPE, SURFACE, math.nan, 20.0)
    with pytest.raises(InvalidValueError, match="contact_force must be >= 0"):
        safety.check(m, ROBOT, ENVELOPE, SURFACE, 0.0, -1.0)
    with pytest.raises(InvalidValueError, match="surface must be a 4x4 transform"):
        safety.check(m, ROBOT, ENVELOPE, np.eye(3), 0.0, 20.0)
    bare = plastr.Robot.ur10(tool=np.eye(4))
    with pytest.raises(InvalidValueError, match="the collision model is not of this robot"):
        safety.check(m, bare, ENVELOPE, SURFACE, 0.0, 20.0, model=MODEL)
    with pytest.raises(InvalidValueError, match=r"q must have shape \(samples, 6\), got \[3, 5\]"):
        MODEL.clearance(np.zeros((3, 5)), np.zeros((1, 4)))
    with pytest.raises(InvalidValueError, match='sample 1: joint "elbow_joint" value is NaN'):
        MODEL.clearance(np.array([np.zeros(6), [0, 0, np.nan, 0, 0, 0]]), [[1, 0, 0, 0]])
    with pytest.raises(InvalidValueError, match=r"planes must have shape \(planes, 4\)"):
        MODEL.clearance(np.zeros(6), [[1, 0, 0]])
    with pytest.raises(InvalidValueError, match="finite non-zero normal"):
        MODEL.clearance(np.zeros(6), [[0, 0, 0, 1]])
    with pytest.raises(InvalidTypeError, match="q must be an array of real numbers"):
        MODEL.clearance(["a"] * 6, [[1, 0, 0, 0]])
    with pytest.raises(InvalidTypeError, match="bodies must be a plastr.CollisionBodies"):
        ROBOT.clearances(np.zeros((1, 6)), [("b", 0, [[0, 0, 0]], 0.0)], [[1, 0, 0, 0]])
    bodies = plastr._core.CollisionBodies
    with pytest.raises(InvalidValueError, match='body "b" has no points'):
        bodies([("b", 0, np.zeros((0, 3)), 0.0)])
    with pytest.raises(InvalidValueError, match=r'body "b" points must have shape \(k, 3\)'):
        bodies([("b", 0, np.zeros((2, 2)), 0.0)])
    with pytest.raises(InvalidValueError, match='body "b" radius must be a finite length >= 0, got NaN'):
        bodies([("b", 0, [[0, 0, 0]], math.nan)])
    with pytest.raises(InvalidValueError, match='body "b" frame must be a non-negative int'):
        bodies([("b", -1, [[0, 0, 0]], 0.0)])
    with pytest.raises(InvalidTypeError, match="body 0 must be \\(name, frame, points, radius\\)"):
        bodies([("b", 0)])
    with pytest.raises(InvalidValueError, match='body "far" is fixed in frame 9; the chain\'s frames are 0..=7'):
        ROBOT.clearances(np.zeros((1, 6)), bodies([("far", 9, [[0, 0, 0]], 0.0)]), [[1, 0, 0, 0]])
    with pytest.raises(InvalidValueError, match="blade 'blade' is none of the bodies"):
        safety.CollisionModel(ROBOT, [("b", 0, [[0, 0, 0]], 0.0)])


class Fixed:
    """A planner that always plans the same sweep."""

    def __init__(self, start, goal):
        self.sweep = plastr.Sweep(start, goal)

    def plan(self, sim):
        return self.sweep


def test_executable_shortens_a_sweep_the_envelope_refuses(sim):
    low = safety.Envelope(box_max=(1.3, 1.3, 0.27))  # the TCP below map y = 0.52
    accept = lambda m: safety.check(m, ROBOT, low, SURFACE, highest(sim), 20.0)  # noqa: E731
    # without accept, the sweep runs whole (as before)
    assert R.Executable(Fixed((0.65, 0.3), (0.65, 0.7)), ROBOT, SURFACE).plan(sim).goal == (0.65, 0.7)
    up = R.Executable(Fixed((0.65, 0.3), (0.65, 0.7)), ROBOT, SURFACE, accept=accept)
    s = up.plan(sim)
    assert s.start == (0.65, 0.3) and s.goal[1] <= 0.52 and up.last_motion.ok
    # going down, the start half is refused, the other one kept
    down = R.Executable(Fixed((0.65, 0.7), (0.65, 0.3)), ROBOT, SURFACE, accept=accept)
    s = down.plan(sim)
    assert s.goal == (0.65, 0.3) and s.start[1] <= 0.52 and accept(down.last_motion) == []
    # a sweep the envelope refuses everywhere is never planned
    nowhere = R.Executable(Fixed((0.65, 0.6), (0.65, 0.7)), ROBOT, SURFACE, accept=accept)
    with pytest.raises(MotionError, match="TCP .* beyond the box's z max"):
        nowhere.plan(sim)
    with pytest.raises(InvalidTypeError, match="accept must be callable"):
        R.Executable(Fixed((0.65, 0.6), (0.65, 0.7)), ROBOT, SURFACE, accept=3)


def ur10_collision_script():
    spec = importlib.util.spec_from_file_location("ur10_collision", ROOT / "scripts" / "ur10_collision.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_shipped_geometry_is_what_the_script_makes(tmp_path):
    pin_or_skip()
    ur10_collision_script().main(["--out", str(tmp_path / "g.json"), "--samples", "20"])
    made = json.loads((tmp_path / "g.json").read_text())["bodies"]
    shipped = json.loads((ROOT / "python" / "plastr" / "data" / "ur10_collision.json").read_text())["bodies"]
    assert [(b["name"], b["frame"]) for b in made] == [(b["name"], b["frame"]) for b in shipped]
    for a, b in zip(made, shipped):
        assert np.allclose(a["points"], b["points"], atol=1e-9), a["name"]


def coal_model(pin, coal):
    """The UR10 of example-robot-data in pinocchio, its collision meshes as coal loads
    them, each as its convex hull (coal's, from the mesh), the trowel as coal shapes (a
    capsule, the blade's convex hull) on tool0, and the wall as a coal.Halfspace on the
    universe (parentJoint 0); every body paired with the wall but the blade.

    The wall is a plane: a body's distance to it is its hull's, the nearest point a
    vertex of both, and coal gives the same number to the bit, 200 times as fast (1 200
    configurations: 2.9 s for the meshes, 0.012 s for their hulls). Only inside the wall
    do the two differ (a mesh's depth is its deepest triangle's, a hull's its own), where
    the agreement reads nothing but that the distance is <= 0."""
    _, urdf, package = ur10_collision_script().example_robot_data()
    model, geom, _ = pin.buildModelsFromUrdf(str(urdf), package_dirs=[str(package)])
    for body in geom.geometryObjects:
        if isinstance(body.geometry, coal.BVHModelBase):
            body.geometry.buildConvexHull(False, "")
            body.geometry = body.geometry.convex
    tool0 = model.frames[model.getFrameId("tool0")]
    joint_from_tcp = tool0.placement.homogeneous @ ROBOT.tool
    b = MODEL.bodies
    a, top = b.points(MODEL.names.index("handle"))  # the capsule's ends in the TCP frame
    axis = (top - a) / np.linalg.norm(top - a)
    rot = np.eye(3)
    rot[:, 2] = axis
    rot[:, 0] = np.cross([0, 1, 0], axis) / np.linalg.norm(np.cross([0, 1, 0], axis))
    rot[:, 1] = np.cross(axis, rot[:, 0])
    capsule = np.eye(4)
    capsule[:3, :3], capsule[:3, 3] = rot, (a + top) / 2
    # coal.Capsule(radius, length): its axis z, centred on its origin
    handle = coal.Capsule(MODEL.bodies.radii[MODEL.names.index("handle")], float(np.linalg.norm(top - a)))
    pts = coal.StdVec_Vec3s()
    for p in b.points(MODEL.names.index("blade")):
        pts.append(p)
    blade = coal.ConvexBase.convexHull(pts, False, "")
    for name, shape, place in [("handle", handle, capsule), ("blade", blade, np.eye(4))]:
        se3 = pin.SE3(joint_from_tcp @ place)
        geom.addGeometryObject(pin.GeometryObject(name, tool0.parentJoint, tool0.parentFrame, se3, shape))
    wall = geom.addGeometryObject(
        pin.GeometryObject("wall", 0, 0, pin.SE3.Identity(), coal.Halfspace(np.array([0.0, 0, 1]), 0.0))
    )
    names = [o.name for o in geom.geometryObjects]
    for i, name in enumerate(names):
        if name not in ("wall", "blade"):
            geom.addCollisionPair(pin.CollisionPair(i, wall))
    return model, geom, wall


def test_the_collision_check_agrees_with_coal_near_the_wall():
    """The target of issue 26: on 1 200 configurations near the wall (the IK of contact
    poses over the work area at random lifts, pitches and directions, each joint then
    moved a little, against a wall moved out by random plaster), no configuration our
    check calls clear (every body but the blade at least the margin from the wall) is in
    collision in coal, and at most 5 % of those it calls in collision are clear by more
    than the margin in coal."""
    pin = pin_or_skip()
    import coal

    model, geom, wall = coal_model(pin, coal)
    data, gdata = model.createData(), pin.GeometryData(geom)
    # pinocchio's world is ROS's base_link: the controller's base is its frame "base"
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    world_from_base = data.oMf[model.getFrameId("base")].homogeneous
    pairs = [geom.geometryObjects[p.first].name for p in geom.collisionPairs]
    ours = [MODEL.names.index(n[: -len("_0")] if n.endswith("_0") else n) for n in pairs]
    rng = np.random.default_rng(26)
    x0, y0, x1, y1 = plastr.scenarios.builtin(0, "margin").work_area
    counts = dict.fromkeys(["configs", "within 5 cm", "colliding in coal", "clear", "collision"], 0)
    counts.update({"clear but colliding in coal": 0, "colliding but clear in coal": 0})
    worst = 0.0
    while counts["configs"] < 1200:
        point = (rng.uniform(x0, x1), rng.uniform(y0, y1), 0.0)
        angle = rng.uniform(0, 2 * math.pi)
        pose = R.contact_pose(
            SURFACE, point, (math.cos(angle), math.sin(angle)), rng.uniform(0, 1.2), rng.uniform(-0.05, 0.1)
        )
        sols = ROBOT.ik(pose, ROBOT.start())
        if not sols:
            continue
        q = sols[0] + rng.normal(0, 0.03, 6)
        plaster = rng.uniform(0, 0.1)
        mine = MODEL.clearance(q, safety.wall(SURFACE, plaster)[None])[ours, 0]
        shifted = SURFACE.copy()
        shifted[:3, 3] += plaster * SURFACE[:3, 2]
        geom.geometryObjects[wall].placement = pin.SE3(world_from_base @ shifted)
        pin.computeDistances(model, data, geom, gdata, q)
        theirs = np.array([r.min_distance for r in gdata.distanceResults])
        counts["configs"] += 1
        counts["within 5 cm"] += bool(mine.min() < 0.05)
        counts["colliding in coal"] += bool(theirs.min() <= 0)
        # where coal reports a gap it is the exact distance: the two must agree on it
        gap = theirs > 0
        if gap.any():
            worst = max(worst, float(np.abs(mine[gap] - theirs[gap]).max()))
        if mine.min() >= ENVELOPE.margin:
            counts["clear"] += 1
            counts["clear but colliding in coal"] += bool(theirs.min() <= 0)
        else:
            counts["collision"] += 1
            counts["colliding but clear in coal"] += bool(theirs.min() > ENVELOPE.margin)
    print(f"\nagreement with coal {coal.__version__} (pinocchio {pin.__version__}): {counts}; "
          f"largest difference where coal reports a gap: {worst:.2e} m")  # fmt: skip
    # near the wall: many within a few centimetres, some in it
    assert counts["within 5 cm"] > 400 and counts["colliding in coal"] > 100, counts
    assert counts["clear"] > 200 and counts["collision"] > 200, counts
    assert counts["clear but colliding in coal"] == 0, counts
    assert counts["colliding but clear in coal"] <= 0.05 * counts["collision"], counts
    assert worst < 1e-5
