"""A run in Rerun's 3-D view (plastr.robot.view, plastr trowel --view, plastr view RUN),
read back with Rerun's own reader: the entities and the values logged."""

from __future__ import annotations

import contextlib
import io
import json
import subprocess
import sys
from collections.abc import Mapping

import numpy as np
import pytest

from plastr.cli import main
from plastr.errors import InvalidValueError, MissingExtraError
from plastr.real.world import KINECT_NFOV, LEGACY_DEFAULT, World
from plastr.robot import view
from plastr.robot.cell import Cell
from plastr.robot.trowel import STATE_FILE, LoggedWorld, open_devices, trowel
from plastr.scenarios import builtin
from plastr.sensing import CameraModel

rr = pytest.importorskip("rerun")
SCENE = builtin(1, "margin")
#: the worlds' camera in the Azure Kinect's binned narrow mode (NFOV_2X2BINNED, 320 x 288:
#: the default KINECT_NFOV at half the pixels each way, a third of the time to render and
#: ingest): what is tested here does not hang on the camera's resolution
K = KINECT_NFOV
BINNED = CameraModel(
    K.fx / 2, K.fy / 2, (K.cx + 0.5) / 2 - 0.5, (K.cy + 0.5) / 2 - 0.5, K.width // 2, K.height // 2, K.distortion
)
# where no UR10 meshes are installed the arm is its skeleton and the view says so: the
# tests of the rest of the view go on (the notice's own test is below)
pytestmark = pytest.mark.filterwarnings("ignore:the 3-D view draws the UR10:UserWarning")
#: the tests that read the module's one live run (its fixture built once, on one worker)
LIVE = pytest.mark.xdist_group("view-live")


class _Batch(Mapping):
    """A record batch's columns by name, each made a list when read: most are never read,
    and the meshes' and the maps' blobs cost seconds as lists."""

    def __init__(self, rb, names):
        self.rb, self.names, self.lists = rb, names, {}

    def __getitem__(self, name):
        if name not in self.names:
            raise KeyError(name)
        if name not in self.lists:
            self.lists[name] = self.rb.column(name).to_pylist()
        return self.lists[name]

    def __contains__(self, name):
        return name in self.names

    def __iter__(self):
        return iter(self.names)

    def __len__(self):
        return len(self.names)


def _columns(path):
    """Each entity's rows: {entity: [record batch as a mapping of columns, ...]}."""
    import pyarrow as pa
    from rerun.chunk import RrdReader

    out = {}
    for chunk in RrdReader(str(path)).store().stream():
        rb = chunk.to_record_batch()
        keep = [f.name for f in rb.schema if not (pa.types.is_timestamp(f.type) or pa.types.is_duration(f.type))]
        out.setdefault(chunk.entity_path, []).append(_Batch(rb, keep))
    return out


def _values(cols, entity, column):
    rows = []
    for batch in cols[entity]:
        if column in batch:
            order = batch.get("action") or [0] * len(batch[column])
            rows += list(zip(order, batch[column]))
    return [v for _, v in sorted(rows, key=lambda r: r[0])]


@pytest.fixture(scope="module")
def live(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("view")
    w = LoggedWorld(World(SCENE, seed=5, surface=LEGACY_DEFAULT, camera=BINNED))
    cell = Cell.simulated(SCENE, w.camera_pose)
    arm, cam = open_devices("sim", "world", cell, world=w)
    v = view.View(tmp / "live.rrd", cell, cam.model)
    # one action: the wall before and after it, its sweep planned and executed, the arm's
    # stroke and the metrics (each replay logs every joint state of it, a second of it a stroke)
    trowel(cell, arm, cam, tmp / "run", planner="strips", actions=1, seed=1, world=w, say=lambda s: None,
           pictures=False, view=v)  # fmt: skip
    v.close()
    return tmp


@pytest.fixture(scope="module")
def replayed(live):
    """The live run's folder replayed by ``plastr view RUN --out``: (exit code, what it
    printed, the recording)."""
    out, said = live / "replay.rrd", io.StringIO()
    with contextlib.redirect_stdout(said):
        code = main(["view", str(live / "run"), "--out", str(out)])
    return code, said.getvalue(), out


@LIVE
def test_the_live_view_holds_the_wall_the_sweeps_the_arm_and_the_metrics(live):
    cols = _columns(live / "live.rrd")
    assert {"/" + e for e in view.ENTITIES} <= set(cols)
    state = json.loads((live / "run" / STATE_FILE).read_text())
    done = _values(cols, "/metrics/measured_completed_area", "Scalars:scalars")
    assert done[-1] == [state["measured_metrics"][-1]["completed_area"]]
    vectors = _values(cols, "/world/wall/sweep/planned", "Arrows3D:vectors")
    s = state["actions"][0]["sweep"]
    assert np.allclose(vectors[0][0], [s[2] - s[0], s[3] - s[1], 0.0])
    motion = json.loads((live / "run" / "motions" / "motion-00000.json").read_text())
    poses = sum(len(b["Boxes3D:centers"]) for b in cols["/world/arm/trowel"] if "Boxes3D:centers" in b)
    assert 2 <= poses <= view.ARM_POSES + 1 < len(motion["trajectory"]), "a stroke's path, thinned"


@LIVE
def test_a_run_folder_replays_into_a_recording(live, replayed):
    code, said, out = replayed
    assert code == 0 and "rerun" in said
    cols = _columns(out)
    assert {
        "/world/wall/height",
        "/world/wall/sweep/executed",
        "/world/arm/trowel",
        "/metrics/measured_completed_area",
    } <= set(cols)
    assert main(["view", str(live), "--out", str(live / "not-a-run.rrd")]) == 2


@LIVE
def test_the_live_view_and_the_replay_log_each_metric_under_one_name(live, replayed):
    code, _, out = replayed
    assert code == 0
    logged, replayed = _columns(live / "live.rrd"), _columns(out)
    names = {
        f"/metrics/{s}_{m}"
        for s in ("true", "measured", "raw")
        for m in ("completed_area", "v_norm", "rmse", "trowel_distance")
    }
    # the simulated world: the truth, the corrected and the camera's raw measurements, named so
    assert {e for e in logged if e.startswith("/metrics/")} == names
    assert {e for e in replayed if e.startswith("/metrics/")} == names
    for e in names:  # the same values, the first state's included
        assert _values(logged, e, "Scalars:scalars") == _values(replayed, e, "Scalars:scalars"), e
    state = json.loads((live / "run" / STATE_FILE).read_text())
    assert _values(logged, "/metrics/true_rmse", "Scalars:scalars") == [[m["rmse"]] for m in state["true_metrics"]]


@LIVE
def test_a_view_is_saved_as_rrd_and_needs_its_extra(live, monkeypatch):
    cell = Cell.from_json(json.loads((live / "run" / "run.json").read_text())["cell"], "run.json")
    with pytest.raises(InvalidValueError, match="FILE.rrd"):
        view.View(live / "x.png", cell)
    monkeypatch.setitem(sys.modules, "rerun", None)
    with pytest.raises(MissingExtraError, match=r"plastr\[view\]"):
        view.View(live / "x.rrd", cell)


def test_importing_plastr_imports_no_rerun():
    code = "import sys, plastr, plastr.robot.view; print('rerun' in sys.modules)"
    got = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert got.stdout.strip() == "False"


def test_a_wall_run_in_simulation_is_viewed_one_tree_per_planner(tmp_path, capsys):
    from plastr import scenarios

    scenarios.hand_applied(4, work_width=1.6, work_height=1.0, resolution=0.006).save(tmp_path / "w.npz")
    rrd = tmp_path / "wall.rrd"
    code = main(
        ["wall", "run", "--scenario", str(tmp_path / "w.npz"), "--planners", "strips", "--actions-per-m2", "3"]
        + ["--no-pictures", "--view", str(rrd), "--out", str(tmp_path / "run")]
    )
    assert code == 0 and "open with: rerun" in capsys.readouterr().out
    cols = _columns(rrd)
    assert {
        "/strips/world/wall/deviation",
        "/strips/world/wall/sweep/executed",
        "/strips/metrics/true_completed_area",
    } <= set(cols)
    run = json.loads((tmp_path / "run" / "wall-strips.json").read_text())
    assert len(_values(cols, "/strips/world/wall/sweep/planned", "Arrows3D:vectors")) == run["actions"]


def test_the_demo_is_viewed_one_tab_per_planner(tmp_path, capsys):
    from plastr.experiments.records import load_records

    rrd, out = tmp_path / "demo.rrd", tmp_path / "demo"
    args = ["demo", "--actions", "2", "--planners", "strips,high-to-low", "--no-pictures", "--out", str(out)]
    assert main(args + ["--view", str(rrd)]) == 0
    assert "open with: rerun" in capsys.readouterr().out
    cols = _columns(rrd)
    for r in load_records(out):
        done = _values(cols, f"/{r.planner}/metrics/true_completed_area", "Scalars:scalars")
        assert done == [[m.completed_area] for m in r.metrics]
        got = _values(cols, f"/{r.planner}/world/wall/sweep/executed", "Arrows3D:vectors")
        want = [[s.goal[0] - s.start[0], s.goal[1] - s.start[1]] for s in r.sweeps]
        assert np.allclose([v[0][:2] for v in got], want, atol=1e-6)  # float32 in the recording
    with pytest.raises(SystemExit) as e:
        main(args + ["--view", str(tmp_path / "demo.png")])
    assert e.value.code == 2 and "demo.png" in capsys.readouterr().err and not (out / "demo.png").exists()


def test_the_layout_holds_a_tab_per_prefix_and_a_plot_per_metric(tmp_path):
    from plastr._core import ElevationMap

    v = view.View(tmp_path / "x.rrd")
    em = ElevationMap(np.zeros((4, 5)), 0.01, (0.0, 0.0))
    for prefix in ("strips", "plastr"):
        v.prefix = prefix
        v.wall(0, em, 0.0)
        v.metrics(0, {"measured_rmse": 0.002, "true_rmse": 0.001, "completed_area": 0.5})
    v.close()
    walls, plots = v.blueprint().root_container.contents
    assert [(w.name, w.origin) for w in walls.contents] == [("strips", "/strips/world"), ("plastr", "/plastr/world")]
    assert [(p.name, p.contents) for p in plots.contents] == [
        ("rmse", [f"/{p}/metrics/{m}_rmse" for p in ("strips", "plastr") for m in ("measured", "true")]),
        ("completed_area", ["/strips/metrics/completed_area", "/plastr/metrics/completed_area"]),
    ]


@LIVE
def test_a_bag_and_a_folder_of_bags_replay_into_a_recording(live, tmp_path):
    import shutil

    pytest.importorskip("rosbags")
    bag = live / "run" / "bag"
    state = json.loads((live / "run" / STATE_FILE).read_text())
    assert main(["view", str(bag), "--out", str(tmp_path / "bag.rrd")]) == 0
    cols = _columns(tmp_path / "bag.rrd")
    done = _values(cols, "/metrics/measured_completed_area", "Scalars:scalars")
    assert done == [[m["completed_area"]] for m in state["measured_metrics"]]
    shutil.copytree(bag, tmp_path / "report" / "bag-strips")
    assert main(["view", str(tmp_path / "report"), "--out", str(tmp_path / "report.rrd")]) == 0
    cols = _columns(tmp_path / "report.rrd")
    assert _values(cols, "/strips/metrics/measured_completed_area", "Scalars:scalars") == done
    assert "/strips/world/wall/deviation" in cols
    with pytest.raises(InvalidValueError, match="no trowelling run"):
        view.view_run(tmp_path, tmp_path / "none.rrd")


def test_a_resumed_run_logs_the_rest_of_it(tmp_path):
    from plastr.errors import DeviceError
    from plastr.robot.arms import Fault
    from plastr.robot.trowel import resume

    w = LoggedWorld(World(SCENE, seed=5, surface=LEGACY_DEFAULT, camera=BINNED))
    cell = Cell.simulated(SCENE, w.camera_pose)
    arm, cam = open_devices("sim", "world", cell, world=w, faults=[Fault("protective_stop", "forceMode")])
    with pytest.raises(DeviceError):
        trowel(cell, arm, cam, tmp_path / "run", planner="strips", actions=2, seed=1, world=w, say=lambda s: None,
               pictures=False, bag=False)  # fmt: skip
    arm, cam = open_devices("sim", "world", cell, world=w)  # the fault in action 1: action 2 is left
    v = view.View(tmp_path / "rest.rrd", cell, cam.model)
    resume(tmp_path / "run", arm, cam, world=w, say=lambda s: None, view=v)
    v.close()
    cols = _columns(tmp_path / "rest.rrd")
    assert "/world/wall/height" in cols and "/world/wall/sweep/executed" in cols


# -- the arm: its URDF's meshes, or the skeleton -------------------------------------------

Q = [[0.1, -1.0, 1.5, -2.0, -1.5, 0.3], [0.4, -1.3, 1.9, -2.4, -1.2, -0.6]]
LINKS = ("base_link", "shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link", "wrist_2_link", "wrist_3_link")


def _arm_recording(path, **kw):
    """The arm at the poses Q, at 1 s and 2 s, in a recording of its own."""
    cell = Cell.simulated(SCENE, np.eye(4))
    v = view.View(path, cell, **kw)
    for t, q in enumerate(Q, 1):
        v.arm(q, float(t))
    v.close()
    return _columns(path)


def _matrix(batch, i):
    m = np.eye(4)
    m[:3, 3] = batch["Transform3D:translation"][i][0]
    if "Transform3D:mat3x3" in batch:
        m[:3, :3] = np.reshape(batch["Transform3D:mat3x3"][i][0], (3, 3)).T  # column-major
    else:
        x, y, z, w = np.asarray(batch["Transform3D:quaternion"][i][0], dtype=float)
        m[:3, :3] = [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    return m


def _edges(path, seconds):
    """The recording's frame graph at ``seconds`` on the time line: child frame → (parent
    frame, parent-from-child), from its static transforms and each entity's latest one."""
    import pyarrow as pa
    from rerun.chunk import RrdReader

    edges, at = {}, {}
    for chunk in RrdReader(str(path)).store().stream():
        rb = chunk.to_record_batch()
        if "Transform3D:child_frame" not in rb.schema.names:
            continue
        times = rb.column("time").cast(pa.int64()).to_pylist() if "time" in rb.schema.names else [None] * rb.num_rows
        cols = {n: rb.column(n).to_pylist() for n in rb.schema.names if n.startswith("Transform3D:")}
        for i, t in enumerate(times):
            if t is not None and t > seconds * 1e9:
                continue
            child = cols["Transform3D:child_frame"][i][0]
            if t is None or t >= at.get(child, -1):
                at[child] = -1 if t is None else t
                edges[child] = (cols["Transform3D:parent_frame"][i][0], _matrix(cols, i))
    return edges


def _in_world(edges, frame):
    m = np.eye(4)
    while frame != "tf#/world":
        frame, parent_from_child = edges[frame]
        m = parent_from_child @ m
    return m


def test_the_arm_is_drawn_from_its_urdf_meshes_where_posed_by_its_joints(tmp_path, recwarn):
    from plastr.robot.kinematics import Robot

    if view.ur10_urdf(None)[0] is None:
        pytest.skip("no UR10 URDF with meshes (example-robot-data) here")
    cols = _arm_recording(tmp_path / "arm.rrd")
    for link in LINKS:
        batches = cols[f"/world/arm/ur10/visual_geometries/{link}/visual_0"]
        assert any(b.get("Asset3D:blob") for b in batches), f"{link}'s mesh"
        assert [[f"ur10/{link}"]] in [b["CoordinateFrame:frame"] for b in batches if "CoordinateFrame:frame" in b]
    assert "/world/arm" not in cols and not any("collision" in e for e in cols), "no skeleton, no collision meshes"
    frames = [f for b in cols["/world/arm/trowel"] for f in b.get("CoordinateFrame:frame", [])]
    assert frames == [["tf#/world"]] * len(Q), "the blade in world's frame, by name"
    assert sum(len(b.get("Transform3D:child_frame", [])) for b in cols["/world/arm/ur10/joints/elbow_joint"]) == 2
    flange = Robot.ur10(tool=np.eye(4))
    for seconds, q in ((1, Q[0]), (2, Q[1])):
        tool0 = _in_world(_edges(tmp_path / "arm.rrd", seconds), "ur10/tool0")
        assert np.allclose(tool0, flange.fk(q), atol=1e-6), "the mesh arm's flange is plastr's, in world"
    assert not [w for w in recwarn if "3-D view" in str(w.message)]


def test_a_urdf_that_is_not_plastrs_ur10_is_not_drawn(tmp_path):
    path = view.ur10_urdf(None)[0]
    if path is None:
        pytest.skip("no UR10 URDF with meshes (example-robot-data) here")
    with pytest.warns(UserWarning, match="tool0 is not plastr's UR10's"):
        cols = _arm_recording(tmp_path / "ur5.rrd", urdf=path.parent / "ur5_robot.urdf")
    assert "/world/arm" in cols and not any(e.startswith("/world/arm/ur5") for e in cols)


def test_without_meshes_the_arm_is_its_skeleton_and_the_view_says_so_once(tmp_path, monkeypatch):
    monkeypatch.setenv(view.URDF_ENV, str(tmp_path / "nowhere" / "ur10.urdf"))
    with pytest.warns(UserWarning) as told:
        cols = _arm_recording(tmp_path / "bare.rrd")
    assert [str(w.message) for w in told if "3-D view" in str(w.message)] == [
        f"the 3-D view draws the UR10 as a line through its joints: {tmp_path / 'nowhere' / 'ur10.urdf'} is no "
        f"file; for its meshes, pip install example-robot-data, or set {view.URDF_ENV} to a UR10 URDF with meshes"
    ]
    assert sum(len(b["LineStrips3D:strips"]) for b in cols["/world/arm"]) == len(Q)
    assert not any(e.startswith("/world/arm/ur10") for e in cols)
    monkeypatch.setenv(view.URDF_ENV, "")  # told none: the skeleton, without a word
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        cols = _arm_recording(tmp_path / "none.rrd")
    assert "/world/arm" in cols
