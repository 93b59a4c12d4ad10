"""Hardening: every public entry point against malformed input, threads, long runs.

Every bad value must raise a plastr exception (PlastrError) that is also a ValueError,
TypeError or OSError, and names what was wrong; never a PanicException, a crash or a
hang. Values that happen to be valid may succeed.
"""

import math
import os
import threading
import time

import numpy as np
import pytest

import plastr
from plastr import sensing as S
from plastr.robot import Robot, contact_pose, plan_motion, reachability, safety, trowel_tool, wall_pose
from plastr.robot.cameras import open_camera

SCENE = plastr.scenarios.builtin(0, "margin")
ROBOT = Robot.ur10()
CAMERA = S.CameraModel(100.0, 100.0, 31.5, 23.5, 64, 48)
BODIES = plastr._core.CollisionBodies([("tcp", 7, [[0.0, 0.0, 0.0]], 0.0)])
READONLY = np.zeros((3, 3))
READONLY.setflags(write=False)

REALS = [math.nan, math.inf, -math.inf, -1.0, 0.0, 1e308, -1e308, "1.0", None, [1.0], True, object()]
INTS = [-1, 0, 2**70, -(2**70), 1.5, "3", None, True, [1]]
POINTS = [
    (math.nan, 0.5),
    (0.5, math.inf),
    (1e308, 0.5),
    (0.5,),
    (0.5, 0.5, 0.5),
    "ab",
    None,
    3.0,
    [[0.5, 0.5]],
    np.array([0.5, 0.5], dtype=complex),
    (True, False),
]
ARRAYS = [
    np.zeros(0),
    np.zeros((0, 3)),
    np.zeros(5),
    np.zeros((2, 2, 2)),
    np.array([["a", "b"]]),
    np.zeros((2, 2), complex),
    np.array([[object()]]),
    np.full((2, 2), np.nan),
    np.full((2, 2), 1e308),
    np.zeros((2, 2), bool),
    "text",
    None,
    3.0,
    [[1.0, 2.0], [3.0]],
]
POSES = [
    np.full((4, 4), np.nan),
    np.eye(3),
    np.zeros((4, 4)),
    np.diag([1.0, 1.0, 2.0, 1.0]),
    "pose",
    None,
    np.eye(4)[::-1],
]


def fresh_sim():
    return plastr.Simulator(SCENE)


ENTRY_POINTS = {
    # (values, call) pairs: call(value) must succeed or raise properly
    "ElevationMap data": (ARRAYS, lambda v: plastr.ElevationMap(v)),
    "ElevationMap resolution": (REALS, lambda v: plastr.ElevationMap(np.zeros((3, 3)), resolution=v)),
    "ElevationMap origin": (POINTS, lambda v: plastr.ElevationMap(np.zeros((3, 3)), origin=v)),
    "Trowel width": (REALS, lambda v: plastr.Trowel(width=v)),
    "Trowel bins": (INTS, lambda v: plastr.Trowel(bins=v)),
    "Trowel pitch_for": (REALS, lambda v: plastr.Trowel().pitch_for(v)),
    "Scene work_area": (
        [(0, 0, 1), (0.5, 0.5, 0.2, 0.2), (math.nan,) * 4, "abcd", 5.0, (0, 0, 1e308, 1e308)],
        lambda v: plastr.Scene(SCENE.elevation_map, work_area=v),
    ),
    "Scene nu": (REALS, lambda v: plastr.Scene(SCENE.elevation_map, nu=v)),
    "Simulator step": (REALS, lambda v: plastr.Simulator(SCENE, step=v)),
    "Simulator.sweep start": (POINTS, lambda v: fresh_sim().sweep(v, (0.5, 0.5))),
    "Simulator.sweep goal": (POINTS, lambda v: fresh_sim().sweep((0.5, 0.5), v)),
    "Simulator.sweeps": (ARRAYS + [np.array([[0.2, 0.2, 1e300, 0.2]])], lambda v: fresh_sim().sweeps(v)),
    "Simulator.observe": ([plastr.ElevationMap(np.zeros((3, 3))), "map", None], lambda v: fresh_sim().observe(v)),
    "Sweep": (POINTS, lambda v: plastr.Sweep(v, (0.5, 0.5))),
    "Random seed": (INTS, lambda v: plastr.Random(seed=v)),
    "HighToLow extension": (REALS, lambda v: plastr.HighToLow(extension=v)),
    "Strips sections": (INTS, lambda v: plastr.Strips(sections=v)),
    "Pi2 samples": (INTS, lambda v: plastr.Pi2(samples=v)),
    "Pi2 horizon": (INTS, lambda v: plastr.Pi2(horizon=v)),
    "Pi2 sigma": (REALS, lambda v: plastr.Pi2(sigma=v)),
    "Pi2 threads": (INTS + [10**6], lambda v: plastr.Pi2(threads=v)),
    "Pi2 init": ([None, 3, "greedy", ""], lambda v: plastr.Pi2(init=v)),
    "Pi2.plan": ([SCENE, None, "sim", 3], lambda v: plastr.Pi2(max_iterations=1).plan(v)),
    "planner name": ([None, 3, "fast", ""], lambda v: plastr.planner(v)),
    "run_episode actions": (INTS, lambda v: plastr.run_episode(SCENE, plastr.Strips(), actions=v)),
    "run_episode planner": ([None, 3, "strips"], lambda v: plastr.run_episode(SCENE, v, actions=1)),
    "run_episode scene": ([None, 3, "scene"], lambda v: plastr.run_episode(v, plastr.Strips(), actions=1)),
    "Robot urdf": (["<robot", "", None, 3], lambda v: Robot(v)),
    "Robot links": (["", "nope", None], lambda v: Robot(ROBOT_URDF, v, "tool0")),
    "Robot.fk": (ARRAYS + [np.zeros(12)[::2], READONLY[0]], lambda v: ROBOT.fk(v)),
    "Robot.jacobian": (ARRAYS, lambda v: ROBOT.jacobian(v)),
    "Robot.ik pose": (POSES, lambda v: ROBOT.ik(v)),
    "Robot.ik q_near": (ARRAYS, lambda v: ROBOT.ik(ROBOT.fk(np.zeros(6)), q_near=v)),
    "Robot.frames": (ARRAYS, lambda v: ROBOT.frames(v)),
    "Robot.clearances q": (ARRAYS + [np.full((2, 6), np.nan)], lambda v: ROBOT.clearances(v, BODIES, [[1, 0, 0, 0]])),
    "Robot.clearances planes": (ARRAYS, lambda v: ROBOT.clearances(np.zeros((2, 6)), BODIES, v)),
    "CollisionBodies points": (ARRAYS, lambda v: plastr._core.CollisionBodies([("b", 0, v, 0.0)])),
    "CollisionBodies radius": (REALS, lambda v: plastr._core.CollisionBodies([("b", 0, [[0, 0, 0]], v)])),
    "CollisionBodies": (
        ["bodies", None, 3, [None], [("b",)], [(1, 0, [[0, 0, 0]], 0.0)]],
        plastr._core.CollisionBodies,
    ),
    "safety.Envelope margin": (REALS, lambda v: safety.Envelope(margin=v)),
    "safety.Envelope box_min": (POINTS, lambda v: safety.Envelope(box_min=v)),
    "safety.Envelope.from_json": ([None, [], {"x": 1}, {"halfspaces": 3}], lambda v: safety.Envelope.from_json(v)),
    "safety.wall plaster_height": (REALS, lambda v: safety.wall(wall_pose(), v)),
    "trowel_tool": (REALS, lambda v: trowel_tool(handle=v)),
    "contact_pose direction": (POINTS + [(0.0, 0.0)], lambda v: contact_pose(np.eye(4), (0, 0, 0), v, 0.1)),
    "contact_pose pitch": (REALS, lambda v: contact_pose(np.eye(4), (0, 0, 0), (1, 0), v)),
    "plan_motion sweep": ([None, (0, 0, 1, 1), "s"], lambda v: plan_motion(ROBOT, wall_pose(), v, 0.1, 0.0)),
    "plan_motion speed": (
        REALS,
        lambda v: plan_motion(ROBOT, wall_pose(), plastr.Sweep((0.3, 0.3), (0.4, 0.3)), 0.1, 0.0, stroke_speed=v),
    ),
    "reachability spacing": (
        REALS + [1e-9],
        lambda v: reachability(ROBOT, wall_pose(), (0.2, 0.2, 0.3, 0.3), spacing=v),
    ),
    "CameraModel fx": (REALS, lambda v: S.CameraModel(v, 100, 32, 24, 64, 48)),
    "CameraModel width": (INTS + [10**9], lambda v: S.CameraModel(100, 100, 32, 24, v, 48)),
    "CameraModel distortion": (
        [[0.1] * 3, [math.nan] * 5, "k1", None, [[0.1] * 5]],
        lambda v: S.CameraModel(100, 100, 32, 24, 64, 48, v),
    ),
    "depth_to_elevation depth": (
        ARRAYS + [np.zeros((48, 64), np.int32), np.zeros((48, 64), np.uint16)],
        lambda v: S.depth_to_elevation(v, CAMERA, np.eye(4), 0.01, (0, 0), (10, 10)),
    ),
    "depth_to_elevation pose": (
        POSES,
        lambda v: S.depth_to_elevation(np.ones((48, 64), np.float32), CAMERA, v, 0.01, (0, 0), (10, 10)),
    ),
    "depth_to_elevation shape": (
        [(0, 10), (-1, 5), (10**7, 10**7), "ab", None, (1.5, 2)],
        lambda v: S.depth_to_elevation(np.ones((48, 64), np.float32), CAMERA, np.eye(4), 0.01, (0, 0), v),
    ),
    "depth_to_elevation resolution": (
        REALS,
        lambda v: S.depth_to_elevation(np.ones((48, 64), np.float32), CAMERA, np.eye(4), v, (0, 0), (10, 10)),
    ),
    "points_to_elevation": (ARRAYS + [np.zeros((5, 2))], lambda v: S.points_to_elevation(v, 0.01, (0, 0), (5, 5))),
    "merge_scans points": (
        ARRAYS + [np.zeros((5, 2)), np.full((4, 3), np.nan)],
        lambda v: S.merge_scans([S.Scan(np.eye(4), points=v)], 0.01, (0, 0), (5, 5)),
    ),
    "merge_scans pose": (POSES, lambda v: S.merge_scans([S.Scan(v, points=np.ones((4, 3)))], 0.01, (0, 0), (5, 5))),
    "merge_scans k": (
        REALS,
        lambda v: S.merge_scans([S.Scan(np.eye(4), points=np.ones((4, 3)))], 1.0, (0, 0), (5, 5), k=v),
    ),
    "merge_scans reference": (
        INTS,
        lambda v: S.merge_scans([S.Scan(np.eye(4), points=np.ones((4, 3)))], 1.0, (0, 0), (5, 5), reference=v),
    ),
    "merge_scans iterations": (
        INTS + [10**6],
        lambda v: S.merge_scans([S.Scan(np.eye(4), points=np.ones((4, 3)))], 1.0, (0, 0), (5, 5), iterations=v),
    ),
    "merge_scans sigma": (
        REALS,
        lambda v: S.merge_scans([S.Scan(np.eye(4), points=np.ones((4, 3)))], 1.0, (0, 0), (5, 5), sigma=v),
    ),
    "merge_scans scans": (
        [None, 3, "scans", [], [None], [np.eye(4)]],
        lambda v: S.merge_scans(v, 1.0, (0, 0), (5, 5)),
    ),
    "median_depth": ([[], [np.zeros((2, 2)), np.zeros((3, 3))], "x", None], lambda v: S.median_depth(v)),
    "render_depth max_incidence": (
        REALS,
        lambda v: plastr._core.render_depth(
            CAMERA, S.looking_at((0.6, 0.4), 0.9), SCENE.elevation_map, max_incidence=v
        ),
    ),
    "fit_surface_pose trim": (REALS, lambda v: S.fit_surface_pose(np.full((48, 64), 0.9, np.float32), CAMERA, trim=v)),
    "fit_surface_pose points": (
        [np.zeros((48, 64), np.float32), np.pad(np.full((1, 64), 0.9, np.float32), ((0, 47), (0, 0)))],
        lambda v: S.fit_surface_pose(v, CAMERA),
    ),
    "parse_seeds": (["0-99999999999", "0-2000000", 2**70, "x"], lambda v: plastr.experiments.driver.parse_seeds(v)),
    "Executable step": (REALS, lambda v: plastr.robot.Executable(plastr.Strips(), ROBOT, wall_pose(), step=v)),
    "render_depth sigma": (
        REALS,
        lambda v: plastr._core.render_depth(CAMERA, S.looking_at((0.6, 0.4), 0.9), SCENE.elevation_map, sigma=v),
    ),
    "World edge_spill": (REALS, lambda v: plastr.World(SCENE, edge_spill=v)),
    "World seed": (INTS, lambda v: plastr.World(SCENE, seed=v)),
    "World.sense frames": (INTS, lambda v: plastr.World(SCENE).sense(v)),
    "open_camera": (["", "kinect", "folder:", "folder:/nonexistent", os.devnull, "world", None, 3], open_camera),
    "Camera.capture frames": (INTS, lambda v: open_camera("world", world=plastr.World(SCENE)).capture(v)),
    "CameraModel.from_json": (
        [{}, [], None, "x", {"fx": "a"}, {**CAMERA.to_json(), "width": -1}, {**CAMERA.to_json(), "lens": 3}],
        lambda v: S.CameraModel.from_json(v),
    ),
    "Scene.load": (["/nonexistent.npz", "/tmp", os.devnull, None, 3], lambda v: plastr.Scene.load(v)),
    "read_depth": (["/nonexistent.npy", os.devnull, "x.tiff"], lambda v: S.read_depth(v)),
    "read_ply": (["/nonexistent.ply", os.devnull], lambda v: S.read_ply(v)),
    "CameraModel.from_k4a_json": (["/nonexistent.json", os.devnull], lambda v: S.CameraModel.from_k4a_json(v)),
    "Robot.from_urdf": (["/nonexistent.urdf", os.devnull], lambda v: Robot.from_urdf(v)),
}

with open(os.path.join(os.path.dirname(plastr.__file__), "data", "ur10.urdf")) as _f:
    ROBOT_URDF = _f.read()

CASES = [(name, i) for name, (values, _) in ENTRY_POINTS.items() for i in range(len(values))]


@pytest.mark.parametrize("name, i", CASES, ids=[f"{n}-{i}" for n, i in CASES])
def test_bad_input_raises_a_plastr_error_naming_it(name, i):
    values, call = ENTRY_POINTS[name]
    value = values[i]
    start = time.monotonic()
    try:
        call(value)
    except BaseException as e:  # noqa: B036 - a PanicException is a BaseException
        assert type(e).__name__ != "PanicException", f"{name}({value!r}) panicked: {e}"
        assert isinstance(e, (ValueError, TypeError, OSError)), f"{name}({value!r}): {type(e).__name__}: {e}"
        assert isinstance(e, plastr.PlastrError) or isinstance(e, OSError), (
            f"{name}({value!r}) raised a bare {type(e).__name__}: {e}"
        )
        assert str(e), f"{name}({value!r}) raised {type(e).__name__} without a message"
    assert time.monotonic() - start < 30, f"{name}({value!r}) took too long"


def test_threads_each_with_their_own_objects_agree_with_one_thread():
    # two threads, two walls, two actions each: the planner's rollouts run in both at once
    def episode(i, out):
        out[i] = plastr.run_episode(
            plastr.scenarios.builtin(i, "margin"), plastr.planner("plastr-greedy", threads=1), actions=2
        )

    seq = {}
    for i in range(2):
        episode(i, seq)
    par = {}
    threads = [threading.Thread(target=episode, args=(i, par)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=120)
    for i in range(2):
        assert [m.as_dict() for m in par[i].metrics] == [m.as_dict() for m in seq[i].metrics]


def test_one_simulator_shared_between_threads_is_safe():
    sim = fresh_sim()
    sweeps = [((0.2 + 0.01 * k, 0.2), (0.2 + 0.01 * k, 0.7)) for k in range(40)]
    errors = []

    def work(part):
        try:
            for s in part:
                sim.sweep(*s)
        except BaseException as e:  # noqa: B036
            errors.append(e)

    ts = [threading.Thread(target=work, args=(sweeps[k::2],)) for k in range(2)]
    for t in ts:
        t.start()
    for t in ts:
        t.join(timeout=60)
    # either every sweep ran (serialised) or the extra caller was refused clearly
    for e in errors:
        assert isinstance(e, RuntimeError) and "borrow" in str(e).lower(), repr(e)
    ledger = sim.ledger()
    start = fresh_sim().ledger().total
    assert ledger.total == pytest.approx(start, rel=1e-9), "volume conserved whatever the interleaving"


def rss_bytes():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


@pytest.mark.skipif(not os.path.exists("/proc/self/statm"), reason="needs /proc")
def test_memory_stays_flat_over_100_000_sweeps():
    sim = fresh_sim()
    rng = np.random.default_rng(0)
    batch = np.column_stack(
        [
            rng.uniform(0.15, 1.15, 10_000),
            rng.uniform(0.15, 0.75, 10_000),
            rng.uniform(0.15, 1.15, 10_000),
            rng.uniform(0.15, 0.75, 10_000),
        ]
    )
    batch[:, 2:] = batch[:, :2] + (batch[:, 2:] - batch[:, :2]) * 0.2  # short sweeps: 100 000 in seconds
    sim.sweeps(batch)
    before = rss_bytes()
    for _ in range(9):
        sim.sweeps(batch)
    grown = rss_bytes() - before
    assert sim.sweep_count == 100_000
    assert grown < 20 * 2**20, f"resident memory grew by {grown / 2**20:.1f} MiB over 90 000 sweeps"


def test_ctrl_c_stops_a_long_experiment_quickly_and_keeps_what_is_done(tmp_path):
    import signal
    import subprocess
    import sys

    out = tmp_path / "exp"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "plastr.cli",
            "experiment",
            "--count",
            "52",
            "--planners",
            "strips,plastr-random",  # strips' episode is done at once, then plastr-random's
            "--actions",
            "3",  # about 3 s an episode: the signal lands mid-episode
            "--workers",
            "1",
            "--quiet",
            "--no-pictures",
            "--out",
            str(out),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    log = out / "episodes.jsonl"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (log.exists() and log.read_text().count("\n") >= 1):
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    sent = time.monotonic()
    _, err = proc.communicate(timeout=30)
    assert time.monotonic() - sent < 2.0, "Ctrl-C took more than 2 s"
    assert proc.returncode == 130 and "interrupted" in err and "resume" in err
    assert log.read_text().count("\n") >= 1 and not (out / "results.csv").exists()


@pytest.mark.skipif(not os.path.exists("/proc/self/statm"), reason="needs /proc")
def test_memory_stays_flat_over_an_experiment(tmp_path):
    # 200 episodes; benches/memory.py runs the 1000 of docs/results.md under the same bound
    plastr.run_experiment(
        tmp_path / "warm", count=2, planners="strips", actions=2, workers=1, progress=False, pictures=False
    )
    before = rss_bytes()
    exp = plastr.run_experiment(
        tmp_path / "big",
        count=10,
        planners="strips",
        actions=2,
        seeds="0-19",
        workers=1,
        progress=False,
        pictures=False,
    )
    grown = rss_bytes() - before
    assert len(exp.records) == 200
    # what is kept is the records themselves (a few kB each, for the reports)
    assert grown < 64 * 2**20, f"resident memory grew by {grown / 2**20:.1f} MiB over 200 episodes"
