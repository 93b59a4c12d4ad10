"""A whole wall on the robot: the robot loop (:mod:`plastr.robot.trowel`) run station by
station, ``plastr wall run --robot ...``.

A wall run lives in one folder: ``wall-run.json`` (the plan, the planner, the budget,
the devices) and one folder per station in the plan's order, ``station-NN/``, holding
that station's cell (``cell.json``) and its trowelling run (``run/``, as ``plastr
trowel`` writes it). At each station:

1. the base is moved there: :class:`plastr.wall.stations.ManualBase` tells the operator
   where to (along the wall, up the lift, from the last station) and waits;
2. the station's cell is set up again (``plastr cell``: the touched wall points, the
   marks, the camera's scan), so that a base placed a few centimetres and a degree
   off still trowels within tolerance; the work area is what the operator touches at
   the station, the plan's area for that station being what it should be;
3. the robot loop trowels it with the station's share of the budget
   (:data:`plastr.wall.ACTIONS_PER_M2` per m² of its area).

A run stopped anywhere goes on from where it stopped when the same command is given
again: finished stations are skipped, an interrupted one is resumed (``plastr trowel
--resume``), a station whose cell is not yet set up starts at step 1.

With ``--robot sim`` the same runs on the simulated robot and camera: the wall is one
simulator of the whole wall (:class:`plastr.wall`'s), each station's simulated real
world is the window of the wall it can touch with the whole wall's target, its cell
the simulated cell of that window (no placement error: the simulated cell is the
truth), and its truth is written back into the whole wall (``wall.npz``, with the stations it holds)
after the station, so a resumed run meets the wall as it was left. Each station's cell
plans for the whole wall's target on the simulated robot; on a real arm each cell fixes
its target from its own first measurement (the cell's ν), there being no survey of the
whole wall, so the seams meet as closely as the stations' measurements agree.
"""

from __future__ import annotations

import hashlib
import io
import json
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional

import numpy as np

from .._core import ElevationMap, Simulator
from .._files import atomic_write
from ..errors import ExperimentError
from ..experiments.records import named_all
from ..real.world import World, WorldSpec
from ..robot import trowel as tr
from ..robot.bag import run_metrics
from ..robot.cell import Cell
from ..robot.trowel import LoggedWorld
from ..scene import Scene
from .by_station import ACTIONS_PER_M2, _area, _budget, _camera, _mix, _scene, _window, _write_back
from .stations import ManualBase, SimulatedBase, StationPlan

__all__ = ["WALL_RUN", "trowel_wall_on_robot", "summary"]

WALL_RUN = "wall-run.json"
WALL_STATE = "wall.npz"
#: A station run's statuses that end it (plastr.robot.trowel): the rest are resumed.
DONE = ("finished", "stopped")


def _digest(scene: Scene) -> str:
    """A fingerprint of a simulated wall: its map, work area, trowel and ν."""
    h = hashlib.blake2b(digest_size=16)
    em = scene.elevation_map
    h.update(np.ascontiguousarray(em.data).tobytes())
    h.update(
        json.dumps([em.resolution, list(em.origin), list(scene.work_area), scene.trowel.as_dict(), scene.nu]).encode()
    )
    return h.hexdigest()


def _save_wall(out: Path, truth: Simulator, stations: List[int]) -> None:
    """The whole wall as the listed finished stations left it, written whole or not at all."""
    buf = io.BytesIO()
    np.savez(buf, elevation=truth.elevation, stations=np.asarray(stations, dtype=np.int64))
    atomic_write(out / WALL_STATE, buf.getvalue())


def _station_dir(out: Path, i: int) -> Path:
    return out / f"station-{i + 1:02d}"


def _status(run: Path) -> Optional[str]:
    """The status of a station's trowelling run (None: not begun)."""
    state = run / tr.STATE_FILE
    if not state.exists():
        return None
    return str(json.loads(state.read_text()).get("status"))


def trowel_wall_on_robot(
    plan: StationPlan,
    out: Path,
    robot: str,
    camera: Optional[str] = None,
    planner: str = "plastr",
    actions_per_m2: float = ACTIONS_PER_M2,
    seed: int = 0,
    scene: Optional[Scene] = None,
    world: Optional[WorldSpec] = None,
    setup: Optional[Callable[[int, Path], Cell]] = None,
    base: Optional[Any] = None,
    say: Callable[[str], None] = print,
    pictures: bool = True,
    top_ups: bool = False,
    recover: bool = False,
) -> List[Any]:
    """Trowels ``plan``'s stations in order with the robot loop into ``out`` (see the
    module) and returns each station's episode. ``robot``/``camera``: as ``plastr
    trowel`` takes them (``sim``/``world``: the simulated robot on ``scene``, the whole
    wall, in ``world``, default ``WorldSpec()``). ``setup(i, path)`` sets station
    ``i``'s cell up at the station and saves it at ``path`` (on a real arm the caller's
    ``plastr cell``); ``base`` places the base (default :class:`ManualBase`);
    ``top_ups``: each station's run pauses for the operator's plaster where its area
    lacks what no sweep can bring (``plastr trowel --top-ups``); ``recover``: for the
    operator to empty the blade where it holds more than it needs (``--recover``). Returns the episodes
    of the stations this call trowelled (not those done before)."""
    out = Path(out)
    sim_robot = robot == "sim"
    if sim_robot and scene is None:
        raise ExperimentError("the simulated robot trowels a simulated wall: give its scene")
    if not sim_robot and (setup is None or camera is None):
        raise ExperimentError("a real robot needs a camera and each station's cell set up (plastr cell)")
    doc = {
        "format": "plastr-wall-run",
        "plan": plan.to_json(),
        "planner": planner,
        "actions_per_m2": float(actions_per_m2),
        "robot": robot,
        "camera": camera or "world",
        "seed": seed,
        **({"top_ups": True} if top_ups else {}),
        **({"recover": True} if recover else {}),
        # the wall itself: a resume must meet the same one
        "wall": None if scene is None else _digest(scene),
        "world": None if not sim_robot else (world or WorldSpec()).to_json(),
    }
    out.mkdir(parents=True, exist_ok=True)
    held = out / WALL_RUN
    if held.exists():
        if json.loads(held.read_text()) != doc:
            raise ExperimentError(f"{out} holds another wall run ({held}); give the same command or another folder")
    else:
        atomic_write(held, (json.dumps(doc, indent=1) + "\n").encode())
    truth: Optional[Simulator] = None
    written: List[int] = []  # the stations whose result the saved wall holds
    if sim_robot:
        assert scene is not None
        truth = Simulator(scene)
        if (out / WALL_STATE).exists():  # the wall as the last finished station left it
            em = scene.elevation_map
            with np.load(out / WALL_STATE) as saved:
                truth.observe(ElevationMap(saved["elevation"], em.resolution, em.origin))
                written = [int(v) for v in saved["stations"]]
    base = base if base is not None else (SimulatedBase(seed) if sim_robot else ManualBase())
    episodes = []
    for n, k in enumerate(plan.order):
        station = plan.stations[k]
        folder = _station_dir(out, n)
        run = folder / "run"
        status = _status(run)
        if status in DONE and (truth is None or n in written):
            say(f"station {n + 1}/{plan.count}: done before")
            continue
        share = _budget(_area(station.area), actions_per_m2)
        folder.mkdir(parents=True, exist_ok=True)
        say(f"station {n + 1}/{plan.count}: area {tuple(round(v, 3) for v in station.area)} m, {share} actions")
        if status is None and not (folder / "cell.json").exists():
            base.move_to(station)
        window = None
        w: Any = None
        if truth is not None:
            window = _window(truth, station.area, truth.scene.trowel)
            sub = _scene(truth, window, station.area)
            spec = world or WorldSpec()
            w = LoggedWorld(World(sub, spec=spec, seed=_mix(seed, k), camera_pose=_camera(station.area)))
            if status is not None:  # its world as the run left it (a finished one: its result)
                w = LoggedWorld.replayed(w.world, json.loads((run / tr.STATE_FILE).read_text()).get("world_log"))
            # the station's cell plans its area for the wall's target plane
            nu = Scene.with_target(sub.elevation_map, station.area, sub.trowel, truth.target_height).nu
            cell = Cell.simulated(sub, w.camera_pose, work_area=station.area, nu=nu)
        elif (folder / "cell.json").exists():
            cell = Cell.load(folder / "cell.json")
        else:
            assert setup is not None
            cell = setup(k, folder / "cell.json")
        if status in DONE:  # finished, but stopped before the wall was saved: its result only
            assert truth is not None and window is not None
            _write_back(truth, window, w.elevation)
            written.append(n)
            _save_wall(out, truth, written)
            continue
        arm, cam = tr.open_devices(robot, camera or "world", cell, world=w)
        try:
            if status is not None:
                ep = tr.resume(run, arm, cam, world=w, say=say)
            else:
                ep = tr.trowel(
                    cell,
                    arm,
                    cam,
                    run,
                    planner,
                    actions=share,
                    seed=_mix(seed, k),
                    world=w,
                    say=say,
                    pictures=pictures,
                    top_ups=top_ups,
                    recover=recover,
                    bare_margin=False,  # its margin is its neighbours' plaster
                )
        finally:
            cam.close()
            arm.close()
        episodes.append(ep)
        if truth is not None and window is not None:
            _write_back(truth, window, w.elevation)
            written.append(n)
            _save_wall(out, truth, written)
    return episodes


def summary(out: Path) -> Dict[str, Any]:
    """Each station's run, as its state says: status, actions and its last metrics,
    named as everywhere (:func:`plastr.experiments.records.named`): the measured, and
    the true with a simulated world."""
    plan = StationPlan.from_json(json.loads((Path(out) / WALL_RUN).read_text())["plan"])
    rows = []
    for n in range(plan.count):
        state = _station_dir(Path(out), n) / "run" / tr.STATE_FILE
        if not state.exists():
            rows.append({"station": n + 1, "status": "not begun"})
            continue
        s = json.loads(state.read_text())
        last = named_all({k: v[-1] for k, v in run_metrics(s).items() if v})
        rows.append({"station": n + 1, "status": s.get("status"), "actions": len(s.get("actions", [])), **last})
    return {"stations": rows}
