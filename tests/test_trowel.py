"""plastr trowel: the robot's sense-plan-execute loop, on the simulated robot and world,
the dry run's recorded calls, and faults injected at every step."""

import json

import numpy as np
import pytest

import plastr
from plastr import Loop
from plastr.errors import DeviceError, InvalidValueError, MissingExtraError
from plastr.real.closed_loop import margin
from plastr.real.world import KINECT_NFOV, LEGACY_DEFAULT, World
from plastr.robot import Robot, plan_motion
from plastr.robot.arms import COMMANDS, Fault, Recorder, SimController, StrokeSettings, UrArm, open_robot
from plastr.robot.cell import Cell
from plastr.robot.trowel import STATE_FILE, LoggedWorld, open_devices, read_run, resume, trowel

SCENE = plastr.scenarios.builtin(1, "margin")
#: the worlds' camera in the Azure Kinect's binned narrow mode (NFOV_2X2BINNED, 320 x 288:
#: the default KINECT_NFOV at half the pixels each way, a third of the time to render and
#: ingest) where the test is the loop's faults, resumes, pauses and envelope, which do not
#: hang on the camera's resolution; the closed loop's episode and the command line's run
#: are in the default camera's world
K = KINECT_NFOV
BINNED = plastr.sensing.CameraModel(
    K.fx / 2, K.fy / 2, (K.cx + 0.5) / 2 - 0.5, (K.cy + 0.5) / 2 - 0.5, K.width // 2, K.height // 2, K.distortion
)
#: The commands that move the arm (a fault must stop them).
MOTION = {"moveJ", "moveL", "moveUntilContact", "forceMode"}


def _devices(seed=5, faults=(), world=None, camera=BINNED):
    # 0.2.0's world (its camera where it is told): the faults' geometry (which sweeps a hand in
    # the picture covers) and the runs compared here were laid out in it; the default world is
    # the command line's (tests/test_cli.py)
    w = world or LoggedWorld(World(SCENE, seed=seed, surface=LEGACY_DEFAULT, camera=camera))
    cell = Cell.simulated(SCENE, w.camera_pose)
    arm, cam = open_devices("sim", "world", cell, world=w, faults=faults)
    return cell, arm, cam, w


def _sweeps(ep):
    return [s.as_tuple() for s in ep.sweeps]


@pytest.mark.slow
def test_the_simulated_robot_gives_the_closed_loops_episode(tmp_path):
    ref = plastr.run_closed_loop(
        SCENE,
        plastr.planner("plastr", seed=3),
        actions=2,
        world=World(SCENE, seed=5, surface=LEGACY_DEFAULT),
        loop=Loop(),
        bare=margin(SCENE),  # the robot's cell holds the margin bare
    )
    cell, arm, cam, w = _devices(camera=None)
    ep = trowel(
        cell, arm, cam, tmp_path / "run", planner="plastr", actions=2, seed=3, world=w, say=lambda s: None, bag=False
    )  # its bag: tests/test_bag.py
    assert _sweeps(ep) == _sweeps(ref)
    assert [m.rmse for m in ep.metrics] == [m.rmse for m in ref.metrics]
    assert [m.completed_area for m in ep.measured_metrics] == [m.completed_area for m in ref.measured_metrics]
    # what the world was trowelled with is what was planned, stroke by stroke
    trowelled = arm.c.inner.trowelled
    assert len(trowelled) == 2
    for (a, b), s in zip(trowelled, ep.sweeps):
        assert np.allclose(a, s.start, atol=1e-9) and np.allclose(b, s.goal, atol=1e-9)
    out = tmp_path / "run"
    state = json.loads((out / STATE_FILE).read_text())
    assert state["status"] == "finished" and [a["status"] for a in state["actions"]] == ["done"] * 2
    assert len(list((out / "maps").glob("map-*.npz"))) == 3 and len(list((out / "pairs").glob("pair-*.npz"))) == 2
    assert len(list((out / "strokes").glob("*.json"))) == 2 and len(list((out / "motions").glob("*.json"))) == 2
    for f in ("episodes.jsonl", "table.md", "results.csv", "progress.png", "convergence.png", "progress-plastr.png"):
        assert (out / f).stat().st_size > 0, f
    # the pairs are a recording plastr calibrate reads
    pairs, scenes = plastr.real.calibration.load_recordings([out / "pairs"])
    assert len(pairs) == 2 and scenes[0].work_area == SCENE.work_area
    stroke = json.loads((out / "strokes" / "stroke-00000.json").read_text())
    assert stroke["stroke"]["status"] == "done" and stroke["stroke"]["fraction"] == 1.0
    f = np.array(stroke["stroke"]["force"])
    assert len(f) > 100 and abs(f.mean() - cell.stroke.contact_force) < 1.0
    assert max(abs(d) for d in stroke["stroke"]["deviation"]) < cell.stroke.deviation_limit
    assert [c[0] for c in stroke["commands"]][:7] == [
        "moveJ",
        "moveL",  # in from the standoff to the approach
        "zeroFtSensor",
        "moveL",
        "moveUntilContact",
        "forceModeSetDamping",
        "forceMode",
    ]


@pytest.mark.slow
def test_a_run_the_stop_rule_ends_says_why(tmp_path, monkeypatch):
    from plastr.real.closed_loop import Belief

    calls = []

    def stop(self, sweep):  # the rule says stop at the second plan
        calls.append(sweep)
        return "stop rule: nothing the camera resolves" if len(calls) == 2 else None

    monkeypatch.setattr(Belief, "stop", stop)
    cell, arm, cam, w = _devices(camera=None)
    out = tmp_path / "run"
    ep = trowel(cell, arm, cam, out, planner="strips", actions=3, seed=3, world=w, say=lambda s: None, bag=False,
                pictures=False)  # fmt: skip
    state = json.loads((out / STATE_FILE).read_text())
    assert ep.actions_used == 1 and ep.ended == "stop rule: nothing the camera resolves"
    assert state["status"] == "stopped" and state["fault"] == ep.ended


def test_the_default_simulated_cell_refuses_no_sweep(tmp_path):
    """strips' sweeps run the work area edge to edge: the loop must execute every one as
    planned (the envelope shortens none: a sweep it refuses is cut, or the run stops),
    checked against the plaster as the binned camera measures it."""
    for i in (1, 2):  # wall 1 piles plaster at a strip's end that a plane at its height would fence off
        scene = plastr.scenarios.builtin(i, "margin")
        _, y0, _, y1 = scene.work_area
        w = LoggedWorld(World(scene, seed=i, camera=BINNED))
        cell = Cell.simulated(scene, w.camera_pose)
        arm, cam = open_devices("sim", "world", cell, world=w)
        ep = trowel(
            cell,
            arm,
            cam,
            tmp_path / f"r{i}",
            "strips",
            5,
            seed=i,
            loop=Loop.plain(),
            world=w,
            say=print,
            pictures=False,
            bag=False,
        )
        assert ep.actions_used == 5
        for s in ep.sweeps:  # each up or down a section's centre line, over the work area's height
            assert s.start[0] == s.goal[0] and s.length == pytest.approx(y1 - y0, abs=1e-12), s


def _motion():
    robot = Robot.ur10()
    sim = plastr.Simulator(SCENE)
    cell = Cell.simulated(SCENE, np.eye(4))
    sweep = plastr.Sweep((0.4, 0.3), (0.8, 0.5))
    pitch = sim.pitch_for(sweep.start, sweep.goal)
    m = plan_motion(robot, cell.surface, sweep, pitch, sim.target_height, q_start=cell.sense_q, standoff=cell.standoff)
    return robot, cell, m.check(), sim.target_height


def test_the_dry_run_records_the_exact_calls_of_one_stroke():
    robot, cell, motion, target = _motion()
    controller, rec = open_robot("ur://192.0.2.1", surface=cell.surface, robot=robot, dry_run=True)
    arm = UrArm.of(controller, cell)
    arm.start()
    stroke = arm.execute(motion, target + 0.004)
    assert stroke.status == "done" and stroke.fraction == 1.0
    names = [n for n, _ in rec.calls]
    assert names == [
        "setTcp",
        "setPayload",
        "setSpeedSlider",
        "setWatchdog",
        "moveJ",  # to the standoff above the start, on the planned IK branch
        "moveL",  # in along the normal to the approach
        "zeroFtSensor",
        "moveL",  # to the search start
        "moveUntilContact",
        "forceModeSetDamping",
        "forceMode",
        "moveL",  # the stroke
        "forceModeStop",
        "moveL",  # the retract
        "moveL",  # out to the standoff
    ]
    assert set(names) <= set(COMMANDS) and rec.kicks > 0
    args = dict((n, a) for n, a in rec.calls)
    n = cell.surface[:3, 2]
    xd, direction, _ = args["moveUntilContact"]
    assert np.allclose(direction[:3], -n) and np.allclose(np.asarray(xd[:3]) / cell.stroke.contact_speed, -n)
    frame, selection, wrench, kind, limits = args["forceMode"]
    assert selection == [0, 0, 1, 0, 0, 0] and wrench[2] == -cell.stroke.contact_force and kind == 2
    assert limits[2] == cell.stroke.compliance_speed and limits[0] == cell.stroke.deviation_limit
    # the task frame is the surface frame at the contact point
    assert np.allclose(plastr.robot.arms.pose_matrix(frame)[:3, :3], cell.surface[:3, :3])
    stroke_move = [a for nm, a in rec.calls if nm == "moveL"][2]
    assert stroke_move[3] is True and stroke_move[1] == motion.speeds["stroke"]  # asynchronous, at the planned speed
    assert np.allclose(plastr.robot.arms.pose_matrix(stroke_move[0]), motion.waypoints["goal"])
    # the search starts the search margin above the plaster expected under the edge
    search = plastr.robot.arms.pose_matrix([a for nm, a in rec.calls if nm == "moveL"][1][0])
    height = n @ (search[:3, 3] - cell.surface[:3, 3])
    assert height == pytest.approx(target + 0.004 + cell.stroke.search, abs=1e-9)


def test_a_stroke_whose_force_leaves_its_band_is_stopped():
    robot, cell, motion, target = _motion()
    sim = SimController(None, cell.surface, robot=robot, force_noise=0.0)
    rec = Recorder(sim)
    arm = UrArm.of(rec, cell.replace(stroke=StrokeSettings(contact_force=20.0, force_band=0.5)))
    real_force = sim.getActualTCPForce
    calls = {"n": 0}

    def weak():  # the blade loses the wall after a while: the force falls to 2 N
        calls["n"] += 1
        f = real_force()
        return [v / 10 for v in f] if calls["n"] > 150 else f

    sim.getActualTCPForce = weak
    with pytest.raises(DeviceError, match="normal force .* left its band") as info:
        arm.execute(motion, target)
    stroke = info.value.stroke
    assert stroke.status == "stopped" and 0 < stroke.fraction < 1
    names = [n for n, _ in rec.calls]
    assert names[-3:-1] == ["forceModeStop", "stopL"] and names[-1] == "moveL"  # stopped, then retracted


def _after(calls, k):
    return [n for n, _ in calls[k:]]


FAULTS = [
    Fault("protective_stop", "moveL", nth=3, fraction=0.5),  # mid-stroke of the first sweep
    Fault("exception", "moveUntilContact"),
    Fault("disconnect", "forceMode"),
    Fault("interrupt", "zeroFtSensor"),
    Fault("exception", "moveJ", nth=3),  # moving to the sensing posture after the first sweep
    Fault("exception", "moveJ", nth=4),  # moving to the second sweep's approach
    Fault("protective_stop", "moveL", nth=8, fraction=0.9),  # the second sweep, late
]


@pytest.mark.parametrize("fault", FAULTS, ids=lambda f: f"{f.kind}-{f.call}-{f.nth}")
def test_a_fault_stops_the_arm_saves_the_state_and_the_run_resumes(tmp_path, fault):
    cell, arm, cam, w = _devices(faults=[fault])
    out = tmp_path / "run"
    expected = KeyboardInterrupt if fault.kind == "interrupt" else DeviceError
    with pytest.raises(expected) as info:  # every fault is in the first two sweeps
        trowel(
            cell,
            arm,
            cam,
            out,
            planner="strips",
            actions=2,
            seed=1,
            world=w,
            say=lambda s: None,
            pictures=False,
            bag=False,
        )
    if expected is DeviceError:
        assert "plastr trowel --resume" in str(info.value)
    calls = arm.c.calls
    fired = [i for i, (n, _) in enumerate(calls) if n == fault.call][fault.nth - 1]
    after = _after(calls, fired + 1)
    # after the fault nothing but the stop: forceModeStop, stopL and one retract along the normal
    assert set(after) <= {"forceModeStop", "stopL", "moveL", "stopScript"} and after.count("moveL") <= 1
    if fault.kind in ("protective_stop", "disconnect"):
        assert "moveL" not in after  # a stopped or lost arm takes no retract
    state = json.loads((out / STATE_FILE).read_text())
    assert state["status"] == "faulted" and state["fault"]
    done_before = [a for a in state["actions"] if a["status"] == "done"]
    interrupted = [a for a in state["actions"] if a["status"] == "interrupted"]
    unmeasured = [a for a in state["actions"] if a["status"] == "unmeasured"]
    assert len(interrupted) + len(unmeasured) <= 1 and len(state["actions"]) == len(done_before) + len(
        interrupted
    ) + len(unmeasured)
    assert bool(unmeasured) == (fault == Fault("exception", "moveJ", nth=3))
    if fault.fraction is not None:
        assert interrupted and interrupted[0]["fraction"] == pytest.approx(fault.fraction, abs=0.02)
        # the world was trowelled up to where the blade stopped, no further
        a, b = [e for e in w.log if e[0] == "sweep"][len(done_before)][1:]
        s = interrupted[0]["sweep"]
        assert np.allclose(a, s[:2]) and np.allclose(b, np.add(s[:2], np.subtract(s[2:], s[:2]) * fault.fraction))
    sweeps_in_world = sum(e[0] == "sweep" for e in w.log)
    recorded = len(state["actions"])
    # resume with the arm unlocked: no sweep repeated, none lost
    _, arm2, cam2, _ = _devices(world=w)
    ep = resume(out, arm2, cam2, world=w, say=lambda s: None)
    state = json.loads((out / STATE_FILE).read_text())
    assert state["status"] == "finished" and len(state["actions"]) == 2 == ep.actions_used
    assert state["actions"][: len(done_before)] == done_before
    assert sum(e[0] == "sweep" for e in w.log) == sweeps_in_world + 2 - recorded
    assert len(list((out / "pairs").glob("pair-*.npz"))) == sum(a["status"] == "done" for a in state["actions"])
    first_move = next(n for n, _ in arm2.c.calls if n in MOTION)
    assert first_move == "moveJ"  # the resumed run senses first (the arm out of view), then plans


class _Camera:
    """A camera that fails or shows a hand at one capture."""

    def __init__(self, inner, fail_at=None, hand_at=None):
        self.inner, self.fail_at, self.hand_at, self.n = inner, fail_at, hand_at, 0
        self.name, self.model = inner.name, inner.model

    def capture(self, frames):
        self.n += 1
        if self.n == self.fail_at:
            raise DeviceError("the camera returned no frame within 1 s: check its cable")
        got = self.inner.capture(frames)
        if self.n == self.hand_at:  # a hand 20 cm in front of the wall over the middle of the picture
            got = [
                np.where(np.arange(f.shape[1])[None, :] > f.shape[1] // 4, np.maximum(f, 200) - 200, f).astype(f.dtype)
                for f in got
            ]
        return got

    def close(self):
        self.inner.close()


@pytest.mark.parametrize("what", ["no-frame", "hand"])
def test_a_camera_fault_or_a_surprising_measurement_stops_the_run(tmp_path, what):
    cell, arm, cam, w = _devices()
    cam = _Camera(cam, fail_at=3 if what == "no-frame" else None, hand_at=3 if what == "hand" else None)
    out = tmp_path / "run"
    message = "no frame" if what == "no-frame" else "far from the prediction"
    with pytest.raises(DeviceError, match=message):
        trowel(
            cell,
            arm,
            cam,
            out,
            planner="strips",
            actions=3,
            seed=1,
            world=w,
            say=lambda s: None,
            pictures=False,
            bag=False,
        )
    state = json.loads((out / STATE_FILE).read_text())
    assert state["status"] == "faulted" and message in state["fault"]
    # the sweep before the failed or rejected measurement was executed: it is kept, unmeasured
    assert [a["status"] for a in state["actions"]] == ["done", "unmeasured"]
    assert len(list((out / "pairs").glob("pair-*.npz"))) == 1  # a hand is no pair for the calibration
    _, arm2, cam2, _ = _devices(world=w)
    resume(out, arm2, cam2, world=w, say=lambda s: None)
    assert len(json.loads((out / STATE_FILE).read_text())["actions"]) == 3


def test_bad_robot_specs_and_runs_are_refused(tmp_path, monkeypatch):
    with pytest.raises(InvalidValueError, match="unknown robot 'kuka'"):
        open_robot("kuka")
    with pytest.raises(InvalidValueError, match="names no host"):
        open_robot("ur://")
    with pytest.raises(InvalidValueError, match="give the world"):
        open_robot("sim")
    import builtins

    real_import = builtins.__import__

    def no_rtde(name, *a, **k):
        if name.startswith("rtde_"):
            raise ImportError(name)
        return real_import(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", no_rtde)
    with pytest.raises(MissingExtraError, match=r"pip install 'plastr\[ur\]'"):
        open_robot("ur://192.0.2.1")
    monkeypatch.undo()
    cell, arm, cam, w = _devices()
    with pytest.raises(InvalidValueError, match="unknown planner|planner"):
        trowel(cell, arm, cam, tmp_path / "r", planner="nope", actions=1, world=w)
    with pytest.raises(InvalidValueError, match="holds no trowelling run"):
        read_run(tmp_path / "nothing")
    with pytest.raises(InvalidValueError, match="fault kind"):
        Fault("fire", "moveL")
    with pytest.raises(InvalidValueError, match="force_band must be"):
        StrokeSettings(force_band=2.0)


def test_the_command_line_runs_the_simulated_robot_and_resumes_its_world(tmp_path, capsys):
    from plastr.cli import main
    from plastr.cli.trowel import _sim_world

    out = tmp_path / "run"
    args = ["trowel", "--robot", "sim", "--camera", "world", "--suite", "margin", "--scenario", "1"]
    quick = ["--planner", "strips", "--actions", "1", "--seed", "4", "--no-pictures", "--no-bag"]
    assert main([*args, *quick, "--out", str(out)]) == 0
    said = capsys.readouterr().out
    assert "action 1/1: sweep" in said and "the run is in" in said
    run = read_run(out)
    assert run["robot"] == "sim" and run["camera"] == "world" and run["sim"]["seed"] == 4
    assert run["bag"] is False and not (out / "bag").exists(), "--no-bag: plastr export OUT --bag writes it later"
    state = json.loads((out / STATE_FILE).read_text())
    # the world of a run is rebuilt from its log, exactly where the run left it
    again = _sim_world(run["sim"], state["world_log"])
    fresh = World(SCENE, seed=4)
    logged = [e[1:] for e in state["world_log"] if e[0] == "sweep"]
    assert len(logged) == len(state["actions"])
    for s, (a, b) in zip(state["actions"], logged):
        # the blade went where the arm's kinematics put it: the planned sweep to rounding
        assert np.allclose([*a, *b], s["sweep"], rtol=0, atol=1e-12)
        fresh.sense(1)
        fresh.sweep(a, b)
    assert np.array_equal(again.elevation, fresh.elevation)
    # a finished run resumes to its end at once (without a bag, as it began); new and resumed runs are told apart
    assert main(["trowel", "--resume", str(out)]) == 0
    assert len(json.loads((out / STATE_FILE).read_text())["actions"]) == 1 and not (out / "bag").exists()
    assert main([*args, "--out", str(out)]) == 2
    assert "holds a trowelling run already" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["trowel", "--robot", "sim"])
    assert "give --out OUT" in capsys.readouterr().err
    assert main(["trowel", "--robot", "ur://192.0.2.1", "--camera", "folder:" + str(tmp_path), "--out", "x"]) == 2
    assert "needs its cell" in capsys.readouterr().err
    assert main(["trowel", "--robot", "kuka", "--out", str(tmp_path / "k")]) == 2
    assert "unknown robot 'kuka'" in capsys.readouterr().err
    assert main(["cell", "--robot", "sim", "--camera", "world", "--out", str(tmp_path / "c.json")]) == 2
    assert "sets up a real arm's cell" in capsys.readouterr().err
    assert main(["trowel", "--robot", "ur://192.0.2.1", "--camera", "world", "--out", str(tmp_path / "w")]) == 2
    assert "cannot trowel the simulated world" in capsys.readouterr().err
    assert main(["trowel", "--resume", str(out), "--robot", "ur://192.0.2.1"]) == 2
    assert "a resume goes on with it" in capsys.readouterr().err


def test_the_controllers_own_safety_limits_shorten_a_sweep(tmp_path):
    cell, arm, cam, w = _devices()
    sim = arm.c.inner
    # the controller's safety planes keep the TCP above base y = -0.1 m (map x < 0.75 here)
    sim.isPoseWithinSafetyLimits = lambda pose: pose[1] > -0.1
    ep = trowel(
        cell, arm, cam, tmp_path / "r", "high-to-low", 3, seed=2, loop=Loop.plain(), world=w, say=lambda s: None,
        pictures=False, bag=False,
    )  # fmt: skip
    assert ep.actions_used == 3
    for start, goal in sim.trowelled:
        assert max(start[0], goal[0]) < 0.75 + 1e-9
    m = plan_motion(Robot.ur10(), cell.surface, plastr.Sweep((0.9, 0.3), (0.9, 0.6)), 0.1, 0.0)
    assert any("controller's safety limits refuse the approach pose" in p for p in arm.within_limits(m))


def test_a_fault_before_the_first_measurement_is_saved_and_resumes(tmp_path):
    cell, arm, cam, w = _devices()
    out = tmp_path / "run"
    with pytest.raises(DeviceError, match="no frame.*plastr trowel --resume"):
        trowel(
            cell,
            arm,
            _Camera(cam, fail_at=1),
            out,
            "strips",
            2,
            seed=1,
            world=w,
            say=lambda s: None,
            pictures=False,
            bag=False,
        )
    state = json.loads((out / STATE_FILE).read_text())
    assert state["status"] == "faulted" and state["actions"] == [] and not (out / "maps" / "map-00000.npz").exists()
    _, arm2, cam2, _ = _devices(world=w)
    ep = resume(out, arm2, cam2, world=w, say=lambda s: None)
    assert ep.actions_used == 2 and (out / "maps" / "map-00000.npz").exists()
    assert sorted(p.name for p in (out / "pairs").glob("pair-*.npz")) == ["pair-00001.npz", "pair-00002.npz"]


def test_a_move_the_controller_never_starts_is_a_fault():
    robot, cell, motion, target = _motion()
    sim = SimController(None, cell.surface, robot=robot)
    sim.moveL = lambda *a: True  # takes the command, never moves
    arm = UrArm.of(Recorder(sim), cell)
    with pytest.raises(DeviceError, match="did not start moveL") as info:
        arm.execute(motion, target)
    assert info.value.stroke.status == "fault"


def test_a_transit_through_the_wall_is_refused():
    from plastr.robot import safety

    robot = Robot.ur10()
    cell = Cell.simulated(SCENE, np.eye(4))
    emap = SCENE.elevation_map
    sim = plastr.Simulator(SCENE)
    sweep = plastr.Sweep((0.4, 0.3), (0.8, 0.5))
    pitch = sim.pitch_for(sweep.start, sweep.goal)
    # on the IK branch nearest the sensing posture, as the loop plans it
    motion = plan_motion(robot, cell.surface, sweep, pitch, sim.target_height, q_start=cell.sense_q).check()
    good = safety.check_transit(cell.sense_q, motion.q[0], robot, cell.safety, cell.surface, emap)
    assert good == []
    # a posture with the blade 2 cm behind the wall's face: the joint move there goes in
    inside = plastr.robot.contact_pose(cell.surface, (0.6, 0.45, 0.0), (0.0, 1.0), 0.0, lift=-0.02)
    q_in = robot.ik(inside, np.asarray(cell.sense_q))[0]
    bad = safety.check_transit(cell.sense_q, q_in, robot, cell.safety, cell.surface, emap, what="in")
    assert bad and all(p.startswith("in: ") for p in bad)
    assert any("blade" in p and "into the bare wall" in p for p in bad)
    with pytest.raises(InvalidValueError, match="must hold 6 joint values"):
        safety.check_transit([0.0] * 5, motion.q[0], robot, cell.safety, cell.surface, emap)


def test_the_run_pauses_for_the_operators_plaster_and_resumes_its_world(tmp_path):
    from plastr.real import material

    # a cell whose target plane lies above the plaster's mean (a station short of plaster on a
    # whole wall): what the work area lacks no sweep can bring
    w = LoggedWorld(World(SCENE, seed=5, surface=LEGACY_DEFAULT, camera=BINNED))
    cell = Cell.simulated(SCENE, w.camera_pose, nu=-2e-4)
    arm, cam = open_devices("sim", "world", cell, world=w)
    held = w.ledger().total
    said = []
    out = tmp_path / "run"
    trowel(cell, arm, cam, out, planner="strips", actions=2, seed=1, world=w, say=said.append, pictures=False,
           bag=False, top_ups=True)  # fmt: skip
    state = json.loads((out / STATE_FILE).read_text())
    first = state["top_ups"][0]
    assert first["after"] == 0 and first["needs"][0]["name"] == "work area"
    added = first["added_cm3"]["work area"]
    assert added >= material.MIN_TOP_UP * 1e6 and added == pytest.approx(first["needs"][0]["missing"])
    assert any("the operator added" in s for s in said)
    assert [e[0] for e in w.log].count("top_up") == len(state["top_ups"])
    assert w.ledger().total > held + added * 1e-6 * 0.999, "the world holds the plaster added"
    assert (out / "top-up.png").exists() and (out / "maps" / "top-up-01.npz").exists()
    assert len(state["actions"]) == 2 and read_run(out)["top_ups"] is True
    # the log rebuilds the world, top-ups and all
    again = LoggedWorld.replayed(World(SCENE, seed=5, surface=LEGACY_DEFAULT, camera=BINNED), w.log)
    assert np.array_equal(again.elevation, w.elevation)
    # a person who says nothing was added: no new measurement, the run goes on
    w2 = LoggedWorld(World(SCENE, seed=5, surface=LEGACY_DEFAULT, camera=BINNED))
    arm2, cam2 = open_devices("sim", "world", cell, world=w2)
    person = material.ManualOperator(ask=lambda q: "skip", tell=lambda s: None)
    trowel(cell, arm2, cam2, tmp_path / "run2", planner="strips", actions=1, seed=1, world=w2, say=lambda s: None,
           pictures=False, bag=False, top_ups=True, operator=person)  # fmt: skip
    state2 = json.loads((tmp_path / "run2" / STATE_FILE).read_text())
    assert state2["top_ups"][0]["added_cm3"] == {"work area": 0.0} and "top_up" not in [e[0] for e in w2.log]
    assert len(state2["actions"]) == 1


def test_the_run_pauses_for_the_blade_to_be_emptied_where_the_area_holds_more_than_it_needs(tmp_path):
    from plastr.real import material

    # a cell whose target plane lies well below the plaster's mean: the area holds more
    # than it needs, so what the blade gathers is for the bucket
    w = LoggedWorld(World(SCENE, seed=5, surface=LEGACY_DEFAULT, camera=BINNED))
    cell = Cell.simulated(SCENE, w.camera_pose, nu=6e-4)
    arm, cam = open_devices("sim", "world", cell, world=w)
    held = w.ledger().total
    said = []
    out = tmp_path / "run"
    trowel(cell, arm, cam, out, planner="strips", actions=2, seed=1, world=w, say=said.append, pictures=False,
           bag=False, recover=True)  # fmt: skip
    state = json.loads((out / STATE_FILE).read_text())
    assert state["emptied"] and read_run(out)["recover"] is True
    assert all(e["recovered_cm3"] > 0 for e in state["emptied"])
    got = sum(e["recovered_cm3"] for e in state["emptied"]) * 1e-6
    assert all(e["load_cm3"] >= material.MIN_RECOVERY * 1e6 for e in state["emptied"])
    assert got > 0 and any("emptied into the bucket" in s for s in said)
    assert [e[0] for e in w.log].count("empty_blade") == len(state["emptied"])
    assert w.ledger().total + got == pytest.approx(held, rel=1e-9), "recovered, not lost"
    again = LoggedWorld.replayed(World(SCENE, seed=5, surface=LEGACY_DEFAULT, camera=BINNED), w.log)
    assert np.array_equal(again.elevation, w.elevation) and again.ledger().buffer == w.ledger().buffer
    # a person who leaves it on: nothing recovered, nothing taken from the world's blade,
    # and not asked again in the run
    w2 = LoggedWorld(World(SCENE, seed=5, surface=LEGACY_DEFAULT, camera=BINNED))
    arm2, cam2 = open_devices("sim", "world", cell, world=w2)
    told = []
    person = material.ManualOperator(ask=lambda q: "skip", tell=told.append)
    trowel(cell, arm2, cam2, tmp_path / "run2", planner="strips", actions=2, seed=1, world=w2, say=lambda s: None,
           pictures=False, bag=False, recover=True, operator=person)  # fmt: skip
    assert sum("the blade holds about" in t for t in told) == 1, told
    left = json.loads((tmp_path / "run2" / STATE_FILE).read_text())["emptied"]
    assert len(left) == 1 and left[0]["recovered_cm3"] == 0 and left[0]["load_cm3"] > 0
    assert "empty_blade" not in [e[0] for e in w2.log]


def test_ctrl_c_at_the_bucket_stops_the_arm_and_the_run_resumes_without_a_sweep_repeated(tmp_path):
    from plastr.real import material

    w = LoggedWorld(World(SCENE, seed=5, surface=LEGACY_DEFAULT, camera=BINNED))
    cell = Cell.simulated(SCENE, w.camera_pose, nu=6e-4)  # more plaster than the area needs, as above
    arm, cam = open_devices("sim", "world", cell, world=w)

    def interrupted(q):
        raise KeyboardInterrupt

    person = material.ManualOperator(ask=interrupted, tell=lambda s: None)
    out = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        trowel(cell, arm, cam, out, planner="strips", actions=2, seed=1, world=w, say=lambda s: None,
               pictures=False, bag=False, recover=True, operator=person)  # fmt: skip
    # the arm was stopped, and nothing moved after the sensing posture it waited at
    calls = [n for n, _ in arm.c.calls]
    assert arm.halted and set(_after(calls, len(calls) - calls[::-1].index("moveJ"))) <= {"stopL", "stopScript"}
    state = json.loads((out / STATE_FILE).read_text())
    assert state["status"] == "faulted" and state["emptied"] == [] and "empty_blade" not in [e[0] for e in w.log]
    done = len(state["actions"])
    sweeps = sum(e[0] == "sweep" for e in w.log)
    # resumed (the simulated world's operator, should the blade be emptied): no sweep repeated, none lost
    arm2, cam2 = open_devices("sim", "world", cell, world=w)
    ep = resume(out, arm2, cam2, world=w, say=lambda s: None)
    state = json.loads((out / STATE_FILE).read_text())
    assert state["status"] == "finished" and ep.actions_used == 2
    assert sum(e[0] == "sweep" for e in w.log) == sweeps + 2 - done
    # the world's blade emptied as often as the run says it was
    assert [e[0] for e in w.log].count("empty_blade") == sum(e["recovered_cm3"] > 0 for e in state["emptied"])
