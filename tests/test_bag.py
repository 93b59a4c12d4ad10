"""A trowelling run as a ROS 2 bag (plastr.robot.bag, plastr export RUN --bag), read back
with rosbags: the topics and types, the message counts, a map's layer and a joint state
equal to the run's own files, the grid map's definitions equal to the .msg texts kept."""

from __future__ import annotations

import functools
import json
import subprocess
import sys

import numpy as np
import pytest

from plastr.cli import main
from plastr.errors import MissingExtraError
from plastr.real.world import KINECT_NFOV, LEGACY_DEFAULT, World
from plastr.robot import bag
from plastr.robot.cell import Cell
from plastr.robot.trowel import STATE_FILE, LoggedWorld, open_devices, trowel
from plastr.scenarios import builtin
from plastr.scene import Scene
from plastr.sensing import CameraModel

rosbags = pytest.importorskip("rosbags")
SCENE = builtin(1, "margin")
#: the worlds' camera in the Azure Kinect's binned narrow mode (NFOV_2X2BINNED, 320 x 288:
#: the default KINECT_NFOV at half the pixels each way, a third of the time to render and
#: ingest): what is tested here does not hang on the camera's resolution
K = KINECT_NFOV
BINNED = CameraModel(
    K.fx / 2, K.fy / 2, (K.cx + 0.5) / 2 - 0.5, (K.cy + 0.5) / 2 - 0.5, K.width // 2, K.height // 2, K.distortion
)
#: the tests that read the module's one run (its fixture built once, on one worker)
RUN = pytest.mark.xdist_group("bag-run")


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("bag") / "run"
    w = LoggedWorld(World(SCENE, seed=5, surface=LEGACY_DEFAULT, camera=BINNED))
    cell = Cell.simulated(SCENE, w.camera_pose)
    arm, cam = open_devices("sim", "world", cell, world=w)
    trowel(cell, arm, cam, out, planner="strips", actions=2, seed=1, world=w, say=lambda s: None, pictures=False)
    return out


@functools.lru_cache(maxsize=None)
def _store():
    return bag.typestore()  # building one takes 0.2 s: the module's reads share it


def _read(path):
    from rosbags.highlevel import AnyReader

    with AnyReader([path], default_typestore=_store()) as r:
        types = {c.topic: c.msgtype for c in r.connections}
        msgs = {}
        for c, t, raw in r.messages():
            msgs.setdefault(c.topic, []).append((t, r.deserialize(raw, c.msgtype)))
    return types, msgs


@RUN
def test_every_run_has_a_bag_of_its_maps_sweeps_joints_frames_and_forces(run):
    path = run / bag.BAG
    assert (path / "metadata.yaml").exists() and (path / "bag.mcap").exists()
    types, msgs = _read(path)
    assert types == bag.TOPICS
    state = json.loads((run / STATE_FILE).read_text())
    done = sum(a["status"] == "done" for a in state["actions"])
    assert len(msgs["/plastr/map"]) == len(msgs["/plastr/metrics"]) == done + 1
    assert len(msgs["/plastr/sweep/planned"]) == len(msgs["/plastr/sweep/executed"]) == len(state["actions"]) == 2
    motions = [json.loads((run / "motions" / f"motion-{i:05d}.json").read_text()) for i in range(2)]
    assert len(msgs["/joint_states"]) == len(msgs["/tf"]) == sum(len(m["trajectory"]) for m in motions)
    strokes = [json.loads((run / "strokes" / f"stroke-{i:05d}.json").read_text()) for i in range(2)]
    assert len(msgs["/plastr/wrench"]) == sum(len(s["stroke"]["force"]) for s in strokes)
    assert len(msgs["/camera/depth/image_raw"]) == len(msgs["/camera/depth/camera_info"]) == state["captures"]
    assert len(msgs["/tf_static"]) == 1
    # time runs forward, and the bag's clock starts at the first measurement
    stamps = [t for topic in msgs.values() for t, _ in topic]
    assert min(stamps) == 0
    # the last map's elevation layer is the run's last map, to the bit (grid_map holds float32)
    last = msgs["/plastr/map"][-1][1]
    em = Scene.load(run / "maps" / f"map-{done:05d}.npz").elevation_map
    assert last.layers == ["elevation", "belief", "deviation", "completed"]
    layer = bag.layer_of(last.data[0].data, *em.shape)
    assert np.array_equal(layer, em.data.astype(np.float32))
    assert last.info.resolution == em.resolution and last.header.frame_id == "wall"
    # the first joint state is the first joint move sent to the arm
    moves = [a for n, a in strokes[0]["commands"] if n == "moveJ"]
    first = msgs["/joint_states"][0][1]
    assert np.array_equal(first.position, np.asarray(moves[0][0])) and list(first.name) == motions[0]["joint_names"]
    # the planned sweep as the state has it
    arrow = msgs["/plastr/sweep/planned"][0][1].markers[0]
    s = state["actions"][0]["sweep"]
    assert [arrow.points[0].x, arrow.points[0].y, arrow.points[1].x, arrow.points[1].y] == s
    # a depth capture as the camera gave it
    with np.load(run / "frames" / "frames-00000.npz") as f:
        depth = f["depth"][0]
    image = msgs["/camera/depth/image_raw"][0][1]
    assert image.encoding == "16UC1" and np.array_equal(np.frombuffer(image.data, "<u2").reshape(depth.shape), depth)
    values = {kv.key: float(kv.value) for kv in msgs["/plastr/metrics"][-1][1].status[0].values}
    assert values["measured_completed_area"] == state["measured_metrics"][done]["completed_area"]


@RUN
def test_a_state_written_before_the_names_said_which_replays_and_resumes_alike(run, tmp_path):
    import shutil

    from plastr.robot.trowel import resume

    state = json.loads((run / STATE_FILE).read_text())
    assert "metrics" not in state and len(state["true_metrics"]) == len(state["measured_metrics"])
    old = tmp_path / "old"
    shutil.copytree(run, old, ignore=shutil.ignore_patterns("bag"))
    was = {("metrics" if k == "true_metrics" else k): v for k, v in state.items()}  # as plastr wrote it before
    (old / STATE_FILE).write_text(json.dumps(was))
    metrics = lambda out: [p for kind, _, p in bag._events(out) if kind == "metrics"]  # noqa: E731
    assert metrics(old) == metrics(run) and {"true_rmse", "measured_rmse"} <= set(metrics(run)[-1])
    # without a simulated world's log an old state's "metrics" were the measured, repeated: no
    # truth (the camera's raw metrics beside the corrected ones)
    assert list(bag.run_metrics({k: v for k, v in was.items() if k != "world_log"})) == ["measured", "raw"]
    # and a finished run of then resumes to its end, its state written under the new names
    w = LoggedWorld.replayed(World(SCENE, seed=5, surface=LEGACY_DEFAULT, camera=BINNED), was["world_log"])
    arm, cam = open_devices("sim", "world", Cell.simulated(SCENE, w.camera_pose), world=w)
    ep = resume(old, arm, cam, world=w, say=lambda s: None)
    again = json.loads((old / STATE_FILE).read_text())
    assert "metrics" not in again and again["true_metrics"][0] == was["metrics"][0]
    assert ep.metrics[0].as_dict() == was["metrics"][0]


def test_the_grid_map_definitions_are_the_msg_texts_kept_and_upstreams_fields():
    from rosbags.typesys import get_types_from_msg

    store = bag.typestore()
    for name in bag.GRID_MAP_TYPES:
        pkg, _, msg = name.split("/")
        text = (bag.MSG_DIR / pkg / "msg" / f"{msg}.msg").read_text()
        assert get_types_from_msg(text, name)[name] == store.fielddefs[name]
    # grid_map_msgs 2.0.0 (ANYbotics/grid_map, ROS 2): the fields, in order
    fields = [f[0] for f in store.fielddefs["grid_map_msgs/msg/GridMap"][1]]
    assert fields == ["header", "info", "layers", "basic_layers", "data", "outer_start_index", "inner_start_index"]
    info = [f[0] for f in store.fielddefs["grid_map_msgs/msg/GridMapInfo"][1]]
    assert info == ["resolution", "length_x", "length_y", "pose"]


@RUN
def test_the_command_line_writes_a_bag_after_the_fact(run, capsys):
    assert main(["export", str(run), "--bag"]) == 2
    assert "exists" in capsys.readouterr().err
    assert main(["export", str(run), "--bag", "--overwrite"]) == 0
    assert "ros2 bag play" in capsys.readouterr().out
    assert main(["export", str(run)]) == 2
    assert main(["export", str(run.parent), "--bag"]) == 2
    assert "holds no trowelling run" in capsys.readouterr().err


@RUN
def test_without_rosbags_the_extra_is_named(run, monkeypatch):
    monkeypatch.setitem(sys.modules, "rosbags", None)
    with pytest.raises(MissingExtraError, match=r"plastr\[ros\]"):
        bag.write_bag(run, overwrite=True)


def test_importing_plastr_imports_no_ros():
    code = "import sys, plastr, plastr.robot.bag; print('rosbags' in sys.modules)"
    assert (
        subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
        == "False"
    )


def test_a_wall_runs_report_holds_a_bag_of_each_planners_run(tmp_path):
    from plastr import scenarios
    from plastr.wall import by_station as wall

    scene = scenarios.hand_applied(4, work_width=1.6, work_height=1.0, resolution=0.006)
    plan = wall.station_plan(scene.work_area)
    r = wall.trowel_wall(scene, plan, "strips", seed=3, actions_per_m2=4.0, snapshots=True)
    names = wall.write_report(tmp_path, scene, plan, [r], pictures=False)
    assert "bag-strips/" in names
    types, msgs = _read(tmp_path / "bag-strips")
    assert set(types) == {"/plastr/map", "/plastr/metrics", "/plastr/sweep/planned", "/plastr/sweep/executed"}
    assert len(msgs["/plastr/map"]) == len(msgs["/plastr/metrics"]) == len(r.visits) + 1
    sweeps = [s for v in r.visits for s in v.sweeps]
    assert len(msgs["/plastr/sweep/planned"]) == len(msgs["/plastr/sweep/executed"]) == len(sweeps) == r.actions
    # the wall after the last visit, to the bit; the first sweep where the registration landed it
    em = r.states[-1]
    layer = bag.layer_of(msgs["/plastr/map"][-1][1].data[0].data, *em.shape)
    assert np.array_equal(layer, em.data.astype(np.float32))
    v = r.visits[0]
    a, b = v.registration.executed(v.sweeps[0][:2], v.sweeps[0][2:])
    p = msgs["/plastr/sweep/executed"][0][1].markers[0].points
    assert (p[0].x, p[0].y, p[1].x, p[1].y) == (*a, *b)
    # export after the fact points at the bags the report holds, or says why it has none
    assert main(["export", str(tmp_path), "--bag"]) == 0
    import shutil

    shutil.rmtree(tmp_path / "bag-strips")
    assert main(["export", str(tmp_path), "--bag"]) == 2


@pytest.mark.parametrize("world", ["sim", "real"])
def test_an_experiments_episodes_are_bags_of_their_replayed_states(tmp_path, world, capsys):
    import plastr

    exp = plastr.run_experiment(
        tmp_path / "exp", "margin", count=1, planners="strips", actions=2, world=world, pictures=False, progress=False
    )
    assert main(["export", str(tmp_path / "exp"), "--bag"]) == 0
    assert "wrote 1 bags" in capsys.readouterr().out
    (rec,) = exp.records
    path = next((tmp_path / "exp" / "bags").iterdir())
    types, msgs = _read(path)
    assert set(types) == {"/plastr/map", "/plastr/metrics", "/plastr/sweep/planned", "/plastr/sweep/executed"}
    assert len(msgs["/plastr/map"]) == len(msgs["/plastr/metrics"]) == rec.actions_used + 1
    # the replayed states are the recorded ones: the completed layer's share is the recorded area
    for (_, m), recorded in zip(msgs["/plastr/map"], rec.metrics):
        completed = m.data[m.layers.index("completed")].data
        assert float(np.nanmean(np.asarray(completed, dtype=float))) == pytest.approx(
            recorded.completed_area, abs=1e-12
        )
    values = {kv.key: float(kv.value) for kv in msgs["/plastr/metrics"][-1][1].status[0].values}
    assert values["true_rmse"] == rec.metrics[rec.actions_used].rmse
    assert ("measured_rmse" in values) == (world == "real")
