"""The robot side: UR10 kinematics against an independent DH model, IK round trips,
Jacobian, shipped URDF, sweeps to motion, URScript, reachability, bad input."""

import json
import math
import re
import xml.etree.ElementTree as ET
from importlib import resources

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import plastr
from plastr.robot import (
    UR10_HOME,
    Executable,
    MotionError,
    Robot,
    contact_pose,
    execute,
    plan_motion,
    reachability,
    table_pose,
    trowel_tool,
    urscript,
    wall_pose,
)

# Universal Robots' published DH parameters of the UR10 (CB3)
D = [0.1273, 0, 0, 0.163941, 0.1157, 0.0922]
A = [0, -0.612, -0.5723, 0, 0, 0]
ALPHA = [math.pi / 2, 0, 0, math.pi / 2, -math.pi / 2, 0]
WORK_AREA = (0.15, 0.15, 1.15, 0.75)


def dh_fk(q):
    """Written here from the DH table, independently of the URDF and the Rust chain."""
    t = np.eye(4)
    for th, d, a, al in zip(q, D, A, ALPHA):
        ct, st_, ca, sa = math.cos(th), math.sin(th), math.cos(al), math.sin(al)
        t = t @ np.array(
            [[ct, -st_ * ca, st_ * sa, a * ct], [st_, ct * ca, -ct * sa, a * st_], [0, sa, ca, d], [0, 0, 0, 1]]
        )
    return t


@pytest.fixture(scope="module")
def flange():
    return Robot.ur10(tool=np.eye(4))


@pytest.fixture(scope="module")
def ur10():
    return Robot.ur10()


joints = st.lists(st.floats(-math.pi, math.pi), min_size=6, max_size=6)


@settings(max_examples=200, deadline=None)
@given(joints)
def test_fk_matches_the_dh_table(flange, q):
    assert np.allclose(flange.fk(q), dh_fk(q), atol=1e-12)


def near_singular(q, kind):
    q = list(q)
    if kind == "wrist":
        q[4] = 1e-7  # θ5 ≈ 0: axes 4 and 6 almost parallel
    elif kind == "elbow":
        q[2] = 1e-7  # arm almost straight
    elif kind == "shoulder":
        q[1], q[2], q[3] = -math.pi / 2, 1e-7, -math.pi / 2  # wrist centre near the shoulder axis
    return q


@settings(max_examples=150, deadline=None)
@given(joints, st.sampled_from(["none", "wrist", "elbow", "shoulder"]))
def test_ik_round_trips_on_every_branch(ur10, q, kind):
    q = near_singular(q, kind)
    target = ur10.fk(q)
    sols = ur10.ik(target, q_near=q)
    assert sols, "the pose of a joint vector is reachable"
    for s in sols:
        assert np.allclose(ur10.fk(s), target, atol=1e-6)
        assert np.all(s >= ur10.limits[:, 0]) and np.all(s <= ur10.limits[:, 1])
    dist = [np.linalg.norm(s - q) for s in sols]
    assert all(a <= b + 1e-9 for a, b in zip(dist, dist[1:])), "nearest first"
    if kind == "none" and abs(math.sin(q[4])) > 0.01 and abs(math.sin(q[2])) > 0.01:
        # away from the wrist and elbow singularities (where solutions form a continuum
        # and any one reproducing the pose is right) the joint vector is found again
        assert np.allclose(sols[0], q, atol=1e-6), "the joint vector itself is the nearest solution"
    assert len(sols) <= 8


def test_a_generic_pose_has_all_eight_branches(ur10):
    q = [0.3, -1.2, 1.4, -0.8, 1.1, 0.4]
    sols = ur10.ik(ur10.fk(q), q_near=q)
    assert len(sols) == 8
    # shoulder left/right, elbow up/down, wrist flip: all different
    assert len({tuple(np.round(s, 6)) for s in sols}) == 8


def test_unreachable_poses_have_no_solution(ur10):
    far = np.eye(4)
    far[0, 3] = 3.0
    assert ur10.ik(far) == []


@settings(max_examples=50, deadline=None)
@given(joints)
def test_jacobian_matches_finite_differences(ur10, q):
    jac = ur10.jacobian(q)
    h = 1e-6
    t0 = ur10.fk(q)
    for i in range(6):
        dq = np.array(q, dtype=float)
        dq[i] += h
        t1 = ur10.fk(dq)
        v = (t1[:3, 3] - t0[:3, 3]) / h
        w_hat = (t1[:3, :3] - t0[:3, :3]) / h @ t0[:3, :3].T
        w = np.array([w_hat[2, 1], w_hat[0, 2], w_hat[1, 0]])
        assert np.allclose(jac[:3, i], v, atol=1e-5)
        assert np.allclose(jac[3:, i], w, atol=1e-5)


def test_the_shipped_urdf_is_the_dh_table_with_ur_names_and_limits(flange):
    text = resources.files("plastr").joinpath("data/ur10.urdf").read_text()
    root = ET.fromstring(text)
    names = [j.get("name") for j in root.iter("joint") if j.get("type") == "revolute"]
    assert names == [
        "shoulder_pan_joint",
        "shoulder_lift_joint",
        "elbow_joint",
        "wrist_1_joint",
        "wrist_2_joint",
        "wrist_3_joint",
    ]
    assert flange.joint_names == names
    assert {link.get("name") for link in root.iter("link")} >= {"base_link", "tool0"}
    assert np.allclose(flange.velocity_limits, np.radians([120, 120, 180, 180, 180, 180]))
    assert np.allclose(flange.limits[:, 1], [2 * math.pi, 2 * math.pi, math.pi, 2 * math.pi, 2 * math.pi, 2 * math.pi])
    assert flange.closed_form and flange.dof == 6 and flange.base == "base_link" and flange.tip == "tool0"
    # zero pose: the arm stretched along -x, as in UR's DH convention
    assert np.allclose(flange.fk(np.zeros(6))[:3, 3], [-(0.612 + 0.5723), -(0.163941 + 0.0922), 0.1273 - 0.1157])


def test_the_trowel_tcp_sits_at_the_trailing_edge(ur10, flange):
    tool = trowel_tool(handle=0.2, blade_length=0.1)
    assert np.allclose(tool[:3, 3], [0, -0.05, 0.2]) and np.allclose(tool[:3, :3], np.diag([-1, 1, -1]))
    q = UR10_HOME
    assert np.allclose(ur10.fk(q), flange.fk(q) @ trowel_tool())
    assert np.allclose(ur10.tool, trowel_tool())


def test_a_chain_that_is_not_a_ur_arm_uses_damped_least_squares(tmp_path):
    urdf = tmp_path / "arm.urdf"
    urdf.write_text("""<robot name="arm"><link name="a"/><link name="b"/><link name="c"/><link name="d"/>
      <joint name="j1" type="continuous"><parent link="a"/><child link="b"/><origin xyz="0 0 0.3"/>
        <axis xyz="0 0 1"/></joint>
      <joint name="j2" type="revolute"><parent link="b"/><child link="c"/><origin xyz="0 0 0.2"/><axis xyz="0 1 0"/>
        <limit lower="-2" upper="2" velocity="1"/></joint>
      <joint name="j3" type="prismatic"><parent link="c"/><child link="d"/><origin xyz="0.1 0 0"/><axis xyz="1 0 0"/>
        <limit lower="0" upper="0.5" velocity="0.1"/></joint></robot>""")
    r = Robot.from_urdf(urdf, base="a", tip="d")
    assert not r.closed_form and r.joint_types == ["continuous", "revolute", "prismatic"]
    assert np.isinf(r.limits[0]).all()
    q = [0.5, 0.4, 0.2]
    sols = r.ik(r.fk(q), q_near=[0.4, 0.3, 0.1])
    assert len(sols) == 1 and np.allclose(r.fk(sols[0]), r.fk(q), atol=1e-6)


@pytest.mark.parametrize("surface", [wall_pose(), table_pose()], ids=["wall", "table"])
def test_the_default_placements_reach_the_whole_work_area(ur10, surface):
    m = reachability(ur10, surface, WORK_AREA, target_height=0.003, spacing=0.1)
    assert m.fraction.shape == (len(m.ys), len(m.xs)) == (7, 11)
    assert m.reachable.all(), m.fraction


def test_a_far_placement_is_reported_unreachable(ur10):
    m = reachability(ur10, wall_pose(distance=1.6), WORK_AREA, spacing=0.25)
    assert not m.reachable.any()


@pytest.fixture(scope="module")
def sweep_motion(ur10):
    sim = plastr.Simulator(plastr.scenarios.builtin(0, "margin"))
    sweep = plastr.Sweep((0.4, 0.2), (0.7, 0.6))
    pitch = sim.copy().sweep(sweep.start, sweep.goal).pitch
    return plan_motion(ur10, wall_pose(), sweep, pitch, sim.target_height), sim


def test_a_sweep_becomes_a_checked_trajectory_on_one_branch(ur10, sweep_motion):
    m, sim = sweep_motion
    assert m.ok, m.problems
    assert m.segments[0] == "approach" and m.segments[-1] == "retract" and "stroke" in m.segments
    tcp = np.array([ur10.fk(q) for q in m.q])
    stroke = [i for i, s in enumerate(m.segments) if s == "stroke"]
    # the stroke runs at 0.1 m/s on the target plane, edge perpendicular to the motion
    speed = np.linalg.norm(np.diff(tcp[stroke, :3, 3], axis=0), axis=1) / np.diff(m.times[stroke])
    assert np.allclose(speed, 0.1, rtol=1e-6)
    assert m.duration == pytest.approx(0.5 / 0.1 + 2 * 0.05 / 0.05, rel=1e-9)
    surface = wall_pose()
    local = np.linalg.inv(surface) @ tcp[stroke[-1]]
    assert np.allclose(local[:3, 3], [0.7, 0.6, sim.target_height], atol=1e-6)
    u = np.array([0.3, 0.4, 0]) / 0.5
    assert abs(local[:3, 0] @ u) < 1e-9, "the trailing edge is perpendicular to the stroke"
    assert local[:3, 1] @ np.array([0, 0, 1]) == pytest.approx(math.sin(m.pitch)), "blade pitched by alpha"
    # joint speeds within the limits and no jumps
    qd = np.abs(np.diff(m.q, axis=0)) / np.diff(m.times)[:, None]
    assert (qd <= ur10.velocity_limits).all()


def test_too_fast_a_stroke_is_reported(ur10):
    sweep = plastr.Sweep((0.3, 0.3), (1.0, 0.3))
    m = plan_motion(ur10, wall_pose(), sweep, 0.1, 0.003, stroke_speed=10.0, dt=0.002)
    assert not m.ok and any("exceeds" in p for p in m.problems)
    with pytest.raises(MotionError, match="cannot be executed"):
        m.check()
    far = plan_motion(ur10, wall_pose(distance=2.0), sweep, 0.1, 0.003)
    assert not far.ok and "unreachable" in far.problems[0]


def rodrigues(v):
    angle = np.linalg.norm(v)
    if angle == 0:
        return np.eye(3)
    k = v / angle
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * kx + (1 - math.cos(angle)) * kx @ kx


def test_urscript_sets_the_tcp_and_moves_as_planned(ur10, sweep_motion):
    m, _ = sweep_motion
    script = m.to_urscript()
    lines = [line.strip() for line in script.strip().splitlines()]
    assert lines[0] == "def plastr_sweep():" and lines[-2] == "end" and lines[-1] == "plastr_sweep()"
    assert sum(line.startswith("movej(") for line in lines) == 1
    moves = [line for line in lines if line.startswith("movel(")]
    assert len(moves) == 3 and "v=0.1," in moves[1]
    number = r"-?\d+\.\d+"
    pose_re = re.compile(rf"p\[({number}(?:, {number}){{5}})\]")
    tcp = [float(v) for v in pose_re.search(next(x for x in lines if x.startswith("set_tcp"))).group(1).split(", ")]
    assert np.allclose(tcp[:3], ur10.tool[:3, 3]) and np.allclose(
        rodrigues(np.array(tcp[3:])), ur10.tool[:3, :3], atol=1e-5
    )
    for line, name in zip(moves, ["contact", "goal", "retract"]):
        v = np.array([float(x) for x in pose_re.search(line).group(1).split(", ")])
        want = m.waypoints[name]
        assert np.allclose(v[:3], want[:3, 3], atol=1e-6)
        assert np.allclose(rodrigues(v[3:]), want[:3, :3], atol=1e-5)
    qj = [float(x) for x in re.search(r"movej\(\[(.*?)\]", script).group(1).split(", ")]
    assert np.allclose(ur10.fk(qj), m.waypoints["approach"], atol=1e-5)
    assert script.count("(") == script.count(")") and script.count("[") == script.count("]")
    two = urscript([m, m], blend=0.03)
    assert two.count("movej(") == 2
    retracts = [x for x in two.splitlines() if x.strip().startswith("movel(")][2::3]
    assert retracts[0].endswith("r=0.03)") and retracts[1].endswith("r=0.0)"), "only between sweeps"


@pytest.mark.parametrize(
    "angle", [0.0, 1e-9, 0.3, math.pi / 2, math.pi - 1e-3, math.pi - 1e-5, math.pi - 1.1e-6, math.pi - 1e-9, math.pi]
)
def test_rotation_vectors_are_accurate_at_every_angle(angle):
    from plastr._core import rotation_vector

    for axis in (np.array([0.0, 0.0, 1.0]), np.array([1.0, -2.0, 0.5]) / np.linalg.norm([1.0, -2.0, 0.5])):
        r = rodrigues(axis * angle)
        assert np.allclose(rodrigues(rotation_vector(r)), r, atol=1e-12)


def test_json_export_round_trips(sweep_motion):
    m, _ = sweep_motion
    data = json.loads(m.to_json())
    assert data["ok"] and len(data["trajectory"]) == len(m.times)
    assert np.allclose(data["trajectory"][-1]["q"], m.q[-1])
    assert data["joint_names"][0] == "shoulder_pan_joint"


def test_execute_dry_run_prints_and_real_run_needs_ur_rtde(sweep_motion, capsys):
    m, _ = sweep_motion
    calls = execute([m], dry_run=True)
    assert calls[0].startswith("setTcp(") and sum(c.startswith("moveL(") for c in calls) == 3
    assert "[dry run] rtde_control.moveJ(" in capsys.readouterr().out
    with pytest.raises(plastr.InvalidValueError, match="host"):
        execute([m], dry_run=False)
    try:
        import rtde_control  # noqa: F401
    except ImportError:
        with pytest.raises(plastr.PlastrError, match="ur_rtde"):
            execute([m], host="192.0.2.1", dry_run=False)


def test_planners_can_be_told_to_plan_only_executable_sweeps(ur10):
    scene = plastr.scenarios.builtin(2, "margin")
    ex = Executable(plastr.planner("strips"), ur10, table_pose(distance=0.85, height=-0.3))
    ep = plastr.run_episode(scene, ex, actions=4)
    assert ep.final.completed_area > ep.metrics[0].completed_area
    assert ex.last_motion is not None and ex.last_motion.ok
    with pytest.raises(MotionError, match="reachable"):
        plastr.run_episode(scene, Executable(plastr.planner("strips"), ur10, wall_pose(distance=2.5)), actions=1)


def test_contact_pose_geometry():
    t = contact_pose(np.eye(4), (0.1, 0.2, 0.003), (1, 0), 0.0)
    assert np.allclose(t[:3, 3], [0.1, 0.2, 0.003])
    assert np.allclose(t[:3, :3], [[0, 1, 0], [-1, 0, 0], [0, 0, 1]])


@pytest.mark.parametrize(
    "call, exc, match",
    [
        (lambda r: r.fk([0.0] * 5), ValueError, "has 5 values; the chain has 6"),
        (lambda r: r.fk([0, 0, 0, 0, 0, float("nan")]), ValueError, "wrist_3_joint.*NaN"),
        (lambda r: r.fk([[0.0] * 6]), ValueError, "1-D"),
        (lambda r: r.fk("abc"), TypeError, "q must be an array of real numbers"),
        (lambda r: r.jacobian([0.0] * 7), ValueError, "has 7 values"),
        (lambda r: r.ik(np.full((4, 4), np.inf)), ValueError, "pose must be finite"),
        (lambda r: r.ik(np.eye(3)), ValueError, "4x4"),
        (lambda r: r.ik(np.diag([1.0, 1.0, 2.0, 1.0])), ValueError, "not a rotation"),
        (lambda r: r.ik(np.eye(4), q_near=[0.0] * 2), ValueError, "has 2 values"),
    ],
)
def test_bad_input_gives_clear_errors(ur10, call, exc, match):
    with pytest.raises(exc, match=match) as e:
        call(ur10)
    assert isinstance(e.value, plastr.PlastrError)


def test_bad_urdfs(tmp_path):
    with pytest.raises(OSError):
        Robot.from_urdf(tmp_path / "missing.urdf")
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'/>")
    with pytest.raises(plastr.InvalidValueError, match="not a valid URDF"):
        Robot.from_urdf(bad)
    text = resources.files("plastr").joinpath("data/ur10.urdf").read_text()
    with pytest.raises(plastr.InvalidValueError, match="tip link 'flange2'|tip link \"flange2\""):
        Robot(text, "base_link", "flange2")
    with pytest.raises(plastr.InvalidValueError, match="is not below"):
        Robot(text, "tool0", "base_link")
    mimic = text.replace(
        '<axis xyz="0 0 1"/>\n    <limit lower="-3.14',
        '<axis xyz="0 0 1"/>\n    <mimic joint="shoulder_lift_joint"/>\n    <limit lower="-3.14',
        1,
    )
    assert mimic != text
    with pytest.raises(plastr.InvalidValueError, match="mimic joints are not supported"):
        Robot(mimic)
    with pytest.raises(plastr.InvalidValueError, match="handle"):
        trowel_tool(handle=-1)
