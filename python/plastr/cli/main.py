"""The ``plastr`` command line: ``plastr demo``, ``plastr experiment``, ``plastr study``,
``plastr ingest``, ``plastr record``, ``plastr calibrate``, ``plastr wall`` (a whole wall,
station by station), and for a robot ``plastr cell`` and ``plastr trowel``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any, Dict, List, NoReturn, Optional

import numpy as np

from .. import scenarios
from .._core import __version__
from ..errors import ExperimentError, PlastrError
from ..experiments import report
from ..experiments import study as plastr_study
from ..experiments.driver import DEFAULT_PLANNERS, SETTINGS, planner_names, run_experiment
from ..experiments.records import EPISODES, Record, StateMetrics
from ..planners import PLANNERS, is_planner
from ..real.closed_loop import Loop
from .wall import DEMO_PLANNERS

DEMO_OUT = "plastr-demo"


class _Parser(argparse.ArgumentParser):
    """Bad arguments give one line, not the usage block."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _cells(m: StateMetrics) -> str:
    return f"{m.completed_area:>9.3f} {m.v_norm:>7.3f} {m.rmse * 1e3:>8.3f} {m.trowel_distance:>7.2f}"


def _print_side_by_side(records: List[Record]) -> None:
    head = "".join(f" | {r.planner:^34}" for r in records)
    sub = "".join(f" | {'completed':>9} {'V_norm':>7} {'RMSE mm':>8} {'dist m':>7}" for _ in records)
    print(f"\n{'action':>6}{head}\n{'':>6}{sub}")
    for i in range(len(records[0].metrics)):
        print(f"{i:>6}" + "".join(f" | {_cells(r.metrics[i])}" for r in records))


def demo(
    scenario: int, actions: int, names: List[str], out: Path, pictures: bool, suite: str = scenarios.DEFAULT_SUITE
) -> int:
    # every argument is checked before the first line is printed
    names = planner_names(names)
    if out.exists() and not out.is_dir():
        raise ExperimentError(f"--out {out} is a file, not a folder")
    scene = scenarios.builtin(scenario, suite)
    print(
        f"plastr demo: {suite} wall {scenario}, work area {scene.work_area} m, "
        f"target height {scene.target_height * 1e3:.2f} mm, {actions} actions per planner"
    )
    # the demo always starts afresh: drop the files of an earlier demo in this folder
    for name in [EPISODES, SETTINGS, report.RESULTS, report.TABLE, report.CONVERGENCE]:
        (out / name).unlink(missing_ok=True)
    for stale in out.glob("progress-*.png") if out.is_dir() else []:
        stale.unlink()
    exp = run_experiment(
        out, [f"{suite}-{scenario}"], planners=names, actions=actions, workers=1, progress=False, pictures=pictures
    )
    _print_side_by_side(exp.records)
    print()
    for r in exp.records:
        print(f"{r.planner}: planned in {r.plan_seconds:.2f} s")
    print(f"\n{exp.table()}")
    print(f"report written to {out}/: {', '.join(sorted(p.name for p in out.iterdir() if not p.name.startswith('.')))}")
    return 0


#: ``--model closest``: the closest model to the world's effects (WorldSpec.closest_model)
CLOSEST = "closest"


def _load_model(path: Optional[str], spec: Any = None, sources: Any = ()) -> Any:
    if path is None:
        return None
    if path == CLOSEST:
        return _closest_model(spec, sources)
    from ..real.calibration import load_model

    return load_model(path)


def _closest_model(spec: Any, sources: Any) -> Any:
    """The closest model to ``spec``'s world on the scenes of ``sources``: one model
    per experiment, so their trowels must agree (the model's b is the world trowel's)."""
    from ..experiments.records import load_scene

    if spec is None:
        raise ExperimentError("--model closest is the real world's closest model: give --world real")
    models = {spec.closest_model(load_scene(source)) for _, source in sources}
    if len(models) != 1:
        raise ExperimentError("--model closest needs scenarios with one trowel (its b is the world trowel's)")
    return models.pop()


def _world_spec(args: argparse.Namespace) -> Any:
    """The world of ``--surface``, ``--world-spec`` and ``--world-family`` (None in the
    "sim" world); one of the three at most."""
    from ..real import families as worlds
    from ..real.world import WorldSpec

    options = (("--surface", args.surface), ("--world-spec", args.world_spec), ("--world-family", args.world_family))
    given = [o for o, v in options if v is not None]
    if args.world != "real":
        if given:
            raise ExperimentError(f"{given[0]} sets the simulated real world: give --world real")
        return None
    if len(given) > 1:
        raise ExperimentError(f"give {' or '.join(given)}, not both (a world spec names its surface)")
    if args.world_family is not None:
        return worlds.family(args.world_family)
    if args.world_spec is not None:
        return WorldSpec.load(args.world_spec)
    return WorldSpec(args.surface or "vertical")


def experiment(args: argparse.Namespace) -> int:
    from ..experiments.driver import resolve_scenarios

    source: Any = args.scenarios
    spec = _world_spec(args)
    model = _load_model(args.model, spec, resolve_scenarios(source, args.count) if args.model == CLOSEST else ())
    exp = run_experiment(
        args.out,
        source,
        count=args.count,
        planners=args.planners,
        actions=args.actions,
        seeds=args.seeds,
        workers=args.workers,
        executor=args.executor,
        address=args.address,
        progress=not args.quiet,
        pictures=not args.no_pictures,
        world=args.world,
        model=model,
        loop=args.loop,
        world_spec=spec,
        paper_loop=args.paper_loop,
    )
    print(exp.table())
    print(
        f"{len(exp.records)} episodes ({exp.ran} run now, {len(exp.records) - exp.ran} already done) "
        f"in {exp.seconds:.0f} s; results in {exp.out}/"
    )
    return 0


def record(args: argparse.Namespace) -> int:
    """Pairs from the simulated real world, one recording folder per wall."""
    from ..experiments.driver import resolve_scenarios
    from ..experiments.study import record_walls
    from ..real import calibration

    if not is_planner(args.planner):
        raise ExperimentError(f"unknown planner {args.planner!r}; known: {', '.join(PLANNERS)}")
    walls = resolve_scenarios(args.scenarios, args.count)
    args.world = "real"
    spec = _world_spec(args)
    pairs, scenes = record_walls(args.out, walls, spec, args.planner, args.actions, args.frames, args.seed)
    print(f"Table I of {len(pairs)} pairs from {len(walls)} walls ({spec.surface} world, nominal model):")
    print(calibration.accuracy(pairs, scenes))
    print(f"recordings in {args.out}/")
    return 0


def study(args: argparse.Namespace) -> int:
    """The real-world table of one suite, world and count (plastr.study)."""
    from ..experiments.study import run_study

    args.world = "real"
    spec = _world_spec(args)
    got = run_study(
        args.out,
        suite=args.suite,
        count=args.count,
        spec=spec,
        actions=args.actions,
        ceiling=args.ceiling,
        ceiling_actions=args.ceiling_actions,
        loop=args.loop,
        seeds=args.seeds,
        workers=args.workers,
        record_actions=args.record_actions,
        evaluations=args.evaluations,
        progress=not args.quiet,
        pictures=not args.no_pictures,
    )
    print(got.table())
    print(f"study in {got.out}/ (table: study.md)")
    return 0


def calibrate(args: argparse.Namespace) -> int:
    """Fits a model to recordings and writes it as JSON."""
    from ..real import calibration

    pairs, scenes = calibration.load_recordings(args.pairs)
    f = calibration.fit(pairs, scenes, evaluations=args.evaluations)
    print(f"fitted on {len(pairs)} pairs ({f.evaluations} models scored): {f.model}")
    print(f"Table I, nominal model:\n{f.before}\nTable I, fitted model:\n{f.after}")
    if args.check:
        held, held_scenes = calibration.load_recordings(args.check)
        print(f"Table I of the {len(held)} held-out pairs, nominal model:")
        print(calibration.accuracy(held, held_scenes))
        print("held-out, fitted model:")
        print(calibration.accuracy(held, held_scenes, f.model))
    calibration.save_model(f.model, args.out, report=f)
    print(f"wrote {args.out}")
    return 0


def _sim_world(sim: Dict[str, Any], log: Optional[List[Any]] = None) -> Any:
    """The simulated world of a trowel run's ``sim`` settings (suite, scenario, world
    spec, seed), brought to where ``log`` left it."""
    from ..real.world import WorldSpec
    from ..robot.trowel import LoggedWorld

    scene = scenarios.builtin(sim["scenario"], sim["suite"])
    world = WorldSpec.from_json(sim["world_spec"]).world(scene, seed=sim["seed"])
    return LoggedWorld.replayed(world, log or [])


def trowel(args: argparse.Namespace) -> int:
    """The robot's sense-plan-execute loop (plastr.trowel)."""
    import json

    from ..robot import trowel as tr
    from ..robot.arms import robot_host
    from ..robot.cell import Cell

    resume = args.resume is not None
    out = Path(args.resume if resume else args.out)
    run: Dict[str, Any] = tr.read_run(out) if resume else {}
    if resume:  # a run goes on with the robot, camera and dry run it began with
        given = {"robot": args.robot, "camera": args.camera, "dry_run": args.dry_run or None}
        for k, v in given.items():
            if v is not None and v != run.get(k, False if k == "dry_run" else None):
                raise ExperimentError(f"{out} ran with {k} {run.get(k)!r}: a resume goes on with it, not {v!r}")
    robot = run.get("robot") or args.robot or "sim"
    dry_run = bool(run.get("dry_run", args.dry_run))
    robot_host(robot)  # a bad spec is the first thing said
    camera = run.get("camera") or args.camera or ("world" if robot == "sim" else None)
    if camera is None:
        raise ExperimentError("a real robot needs a camera: --camera realsense, k4a, folder:DIR (or world)")
    real_arm = robot != "sim" and not dry_run
    if real_arm and camera == "world":
        raise ExperimentError("a real arm cannot trowel the simulated world: give a real camera, or --dry-run")
    sim: Optional[Dict[str, Any]] = run.get("sim")
    world = None
    if robot == "sim" or camera == "world":
        if sim is None:
            args.world = "real"
            spec = _world_spec(args)
            sim = {"suite": args.suite, "scenario": args.scenario, "world_spec": spec.to_json(), "seed": args.seed}
        state = json.loads((out / tr.STATE_FILE).read_text()) if resume else {}
        world = _sim_world(sim, state.get("world_log"))
    if resume:
        cell = Cell.from_json(run["cell"], str(out / tr.RUN_FILE))
    elif args.cell:
        cell = Cell.load(args.cell)
    elif world is not None and not real_arm:
        cell = Cell.simulated(world.scene, world.camera_pose)
    else:
        raise ExperimentError("a real robot needs its cell: --cell cell.json (from 'plastr cell')")
    arm, cam = tr.open_devices(robot, camera, cell, world, dry_run=dry_run)
    try:
        if resume:
            ep = tr.resume(out, arm, cam, world=world)
        else:
            model = _load_model(args.model)
            loop = None if args.loop is None else Loop.of(args.loop)
            spec = {"robot": robot, "camera": camera, "dry_run": dry_run, **({"sim": sim} if sim else {})}
            ep = tr.trowel(
                cell,
                arm,
                cam,
                out,
                planner=args.planner,
                actions=args.actions,
                seed=args.seed,
                loop=loop,
                model=model,
                frames=args.frames,
                threads=args.threads,
                world=world,
                pictures=not args.no_pictures,
                spec=spec,
            )
    finally:  # neither close may hide the error that ended the run
        try:
            cam.close()
        except (PlastrError, OSError, RuntimeError):
            pass
        arm.close()
    m = (ep.measured_metrics or ep.metrics)[-1]
    print(
        f"{ep.actions_used} sweeps, {ep.trowel_distance:.2f} m trowelled; measured {m.completed_area:.1%} done, "
        f"RMSE {m.rmse * 1e3:.2f} mm; the run is in {out}/ (table.md, progress.png)"
    )
    return 0


def cell_command(args: argparse.Namespace) -> int:
    """Sets a cell up by touching points with the arm in freedrive (plastr.cell.setup)."""
    from ..robot.arms import StrokeSettings, UrArm, open_robot, robot_host
    from ..robot.cameras import open_camera
    from ..robot.cell import Cell, setup
    from ..robot.kinematics import Robot, trowel_tool

    if robot_host(args.robot) is None:
        raise ExperimentError(
            "plastr cell sets up a real arm's cell (--robot ur://HOST); the simulated robot has its own built in "
            "(plastr trowel --robot sim)"
        )
    # what is not given keeps its one default: the trowel's, the stroke's, the cell's, setup's
    tool = trowel_tool() if args.handle is None else trowel_tool(args.handle)
    stroke = StrokeSettings() if args.contact_force is None else StrokeSettings(contact_force=args.contact_force)
    d = Cell.defaults()
    payload = d["payload_mass"] if args.payload is None else args.payload
    given = {k: v for k, v in (("frames", args.frames), ("resolution", args.resolution)) if v is not None}
    controller, _ = open_robot(args.robot, robot=Robot.ur10(tool=tool))
    arm = UrArm(
        controller,
        np.eye(4),
        stroke,
        tool,
        (payload, d["payload_cog"]),
        d["speed_slider"],
        d["watchdog"],
        (d["approach"], d["approach_speed"]),
    )
    arm.set_tool()  # every pose touched is the trowel's TCP, whatever the pendant's is
    cam = open_camera(args.camera)

    def touch(prompt: str) -> Any:
        answer = input(f"{prompt}: ").strip().lower()
        return None if answer in ("d", "done") else arm.tcp_pose()

    try:
        c = setup(
            arm,
            cam,
            touch,
            tool=tool,
            payload_mass=payload,
            stroke=stroke,
            **given,
        )
    finally:
        try:
            cam.close()
        except (PlastrError, OSError, RuntimeError):
            pass
        arm.close()
    c.save(args.out)
    print(f"wrote {args.out}: work area {tuple(round(v, 3) for v in c.work_area)} m")
    return 0


def _load_pose(path: str) -> Any:
    import numpy as np

    pose = np.load(path) if path.endswith(".npy") else np.loadtxt(path)
    if pose.shape != (4, 4):
        raise ExperimentError(f"--pose {path}: expected a 4x4 matrix, got shape {pose.shape}")
    return pose


def ingest(args: argparse.Namespace) -> int:
    """Depth (or points) + camera + pose -> a scenario .npz."""
    import numpy as np

    from ..scene import Scene
    from ..sensing import depth as sensing

    camera = None
    if args.camera:
        camera = sensing.CameraModel.from_k4a_json(args.camera, args.mode)
    elif args.camera_info:
        import json

        with open(args.camera_info, encoding="utf-8") as f:
            camera = sensing.CameraModel.from_camera_info(json.load(f))
    elif args.intrinsics:
        fx, fy, cx, cy, w, h = args.intrinsics
        camera = sensing.CameraModel(fx, fy, cx, cy, int(w), int(h), args.distortion or [])
    frames, clouds = [], []
    if args.bag:
        data = sensing.read_bag(args.bag, args.topic, args.info_topic)
        frames, clouds = data.frames, data.clouds
        camera = camera or data.camera
    elif args.ply:
        clouds = [sensing.read_ply(p) for p in args.ply]
    else:
        frames = [sensing.read_depth(p) for p in args.depth]
    if frames and camera is None:
        raise sensing.SensingError("depth images need a camera: --camera K4A.json, --camera-info or --intrinsics")
    if args.pose:
        pose = _load_pose(args.pose)
    elif args.fit_bare:
        if camera is None:
            raise sensing.SensingError("--fit-bare needs a camera")
        pose = sensing.fit_surface_pose(sensing.read_depth(args.fit_bare), camera)
    else:
        raise sensing.SensingError("give the camera's pose in the surface frame (--pose) or a bare scan (--fit-bare)")
    grid = dict(resolution=args.resolution, origin=tuple(args.origin), shape=tuple(args.shape))
    if frames:
        assert camera is not None
        emap, mask = sensing.depth_to_elevation(sensing.median_depth(frames), camera, pose, **grid)
    else:
        pts = np.concatenate(clouds) if clouds else np.zeros((0, 3))
        if len(pts) == 0:
            raise sensing.SensingError("no points to ingest")
        emap, mask = sensing.points_to_elevation(pts, surface_from_camera=pose, **grid)
    scene = Scene(emap, tuple(args.work_area) if args.work_area else None, None, args.nu)
    scene.save(args.out)
    print(
        f"wrote {args.out}: {emap.shape[0]} x {emap.shape[1]} cells of {emap.resolution * 1e3:g} mm, "
        f"{mask.mean():.1%} measured (the rest filled from neighbours), target height "
        f"{scene.target_height * 1e3:.2f} mm"
    )
    return 0


def _positive(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {v}")
    return v


def main(argv: Optional[List[str]] = None) -> int:
    parser = _Parser(prog="plastr", description="Planning for robotic plaster trowelling.")
    parser.add_argument("-V", "--version", action="version", version=f"plastr {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    demo_help = (
        f"trowel a built-in simulated wall with the planners {DEMO_PLANNERS.replace(',', ' and ')}, "
        "print the metrics and write a small report"
    )
    d = sub.add_parser("demo", help=demo_help, description=demo_help)
    d.add_argument("--scenario", type=int, default=0, help=f"built-in wall, 0..{scenarios.COUNT - 1}")
    d.add_argument(
        "--suite",
        choices=scenarios.SUITES,
        default=scenarios.DEFAULT_SUITE,
        help=f"built-in suite (default {scenarios.DEFAULT_SUITE}: the paper's setting, map = work area; "
        "margin: the work area inside a bare margin, as on the robot)",
    )
    d.add_argument("--actions", type=_positive, default=20, help="sweeps per planner (default 20)")
    d.add_argument(
        "--planners",
        default=DEMO_PLANNERS,
        help=f"comma-separated, from: {', '.join(PLANNERS)} (default {DEMO_PLANNERS})",
    )
    d.add_argument("--out", type=Path, default=Path(DEMO_OUT), help=f"report folder (default {DEMO_OUT})")
    d.add_argument("--no-pictures", action="store_true", help="skip the PNG pictures")
    d.add_argument(
        "--wall",
        action="store_true",
        help="a whole simulated 3.0 m x 2.5 m wall instead, station by station (--scenario is its seed)",
    )

    e = sub.add_parser(
        "experiment",
        help="run scenarios × planners × seeds episodes (resumable) and report them "
        "like the paper's Table III and Fig. 7",
    )
    e.add_argument(
        "--scenarios",
        default=scenarios.DEFAULT_SUITE,
        help=f"a built-in suite ({', '.join(scenarios.SUITES)}; 'builtin' is the default, "
        f"{scenarios.DEFAULT_SUITE}) or a folder of scenario .npz files",
    )
    e.add_argument("--count", type=_positive, default=None, help="use only the first COUNT scenarios")
    e.add_argument("--planners", default=",".join(DEFAULT_PLANNERS), help="comma-separated (default: all seven)")
    e.add_argument("--actions", type=_positive, default=20, help="sweeps per episode (default 20)")
    e.add_argument("--seeds", default="0", help="planner seeds, e.g. '0', '0,1,2' or '0-4' (default 0)")
    e.add_argument("--out", type=Path, required=True, help="output folder; re-running with it resumes")
    e.add_argument("--workers", type=_positive, default=None, help="local worker processes (default: one per core)")
    e.add_argument("--executor", choices=("local", "ray"), default="local", help="where episodes run")
    e.add_argument("--address", default=None, help="Ray cluster address (with --executor ray)")
    e.add_argument(
        "--world",
        choices=("sim", "real"),
        default="sim",
        help="'sim': the planner's simulator; 'real': the closed loop against the simulated real world, "
        "sensed through a simulated depth camera",
    )
    e.add_argument(
        "--loop",
        default=None,
        help="with --world real: the closed loop's parts for the project's planner (plastr, plastr-no-...), "
        "'plain' or some of fusion+calibrate+stop+finish (default all); the baselines and PLASTR's presets run in "
        "the loop they were made for, the paper's (--paper-loop)",
    )
    e.add_argument(
        "--paper-loop",
        default=None,
        help="with --world real: the loop of the planners made for the paper's loop (random, high-to-low, strips, "
        "plastr-greedy, plastr-strips, plastr-random), as --loop (default plain: the paper's loop)",
    )
    e.add_argument(
        "--model",
        default=None,
        help="a model JSON from 'plastr calibrate': the planner's simulator runs under it; "
        f"'{CLOSEST}' (with --world real): the closest model to the world's effects, "
        "Model(b = the world trowel's b, edge_spill, deposition = 1 - adhesion_failure, residue, smear)",
    )
    e.add_argument(
        "--surface",
        choices=("vertical", "horizontal"),
        default=None,
        help="with --world real: the world's surface, whose preset effects it has (default vertical)",
    )
    e.add_argument(
        "--world-spec",
        default=None,
        metavar="FILE.json",
        help="with --world real: the world as a JSON object of plastr.world.WorldSpec's fields "
        "(surface, its effects, trowel_b_factor, noise, quantum, dropout; left out: the surface's preset)",
    )
    e.add_argument(
        "--world-family",
        type=int,
        default=None,
        metavar="K",
        help="with --world real: the K-th world of the project's own family (plastr.worlds.family(K), "
        "well apart from the two presets; even K vertical, odd K horizontal)",
    )
    e.add_argument("--no-pictures", action="store_true", help="skip convergence.png and the progress pictures")
    e.add_argument("--quiet", action="store_true", help="no progress bar")
    g = sub.add_parser("ingest", help="depth images, a bag or point clouds -> a scenario .npz")
    src = g.add_mutually_exclusive_group(required=True)
    src.add_argument("--depth", nargs="+", help="depth images (.npy, .npz, 16-bit PNG); several are median-filtered")
    src.add_argument("--bag", help="a ROS 1 .bag or ROS 2 bag folder (with --topic)")
    src.add_argument("--ply", nargs="+", help="PLY point clouds in the camera frame")
    g.add_argument("--topic", help="the bag's depth Image or PointCloud2 topic")
    g.add_argument("--info-topic", help="the bag's CameraInfo topic (default: <topic namespace>/camera_info)")
    g.add_argument("--camera", help="Azure Kinect raw calibration JSON")
    g.add_argument("--mode", default="NFOV_UNBINNED", help="Azure Kinect depth mode (default NFOV_UNBINNED)")
    g.add_argument("--camera-info", help="a ROS CameraInfo as JSON")
    g.add_argument("--intrinsics", nargs=6, type=float, metavar=("FX", "FY", "CX", "CY", "WIDTH", "HEIGHT"))
    g.add_argument("--distortion", nargs="+", type=float, help="k1 k2 p1 p2 [k3 [k4 k5 k6]] with --intrinsics")
    g.add_argument("--pose", help="surface_from_camera, 4x4 (.npy or text)")
    g.add_argument("--fit-bare", help="a depth image of the bare surface to fit the pose to")
    g.add_argument("--resolution", type=float, default=0.003, help="cell size, m (default 0.003)")
    g.add_argument("--origin", type=float, nargs=2, required=True, metavar=("X0", "Y0"), help="grid corner, m")
    g.add_argument("--shape", type=int, nargs=2, required=True, metavar=("ROWS", "COLS"))
    g.add_argument("--work-area", type=float, nargs=4, metavar=("X0", "Y0", "X1", "Y1"))
    g.add_argument("--nu", type=float, default=100e-6, help="excess volume of eq. 3, m^3 (default 100e-6)")
    g.add_argument("--out", required=True, help="scenario .npz to write")
    r = sub.add_parser("record", help="trowel simulated real walls and keep each sweep's measured pair")
    r.add_argument("--out", type=Path, required=True, help="folder of recordings, one per wall; re-running resumes")
    r.add_argument("--scenarios", default="margin", help="a suite (margin, paper) or a folder of .npz (default margin)")
    r.add_argument("--count", type=_positive, default=6, help="the first COUNT walls (default 6)")
    r.add_argument("--planner", default="strips", help="the planner whose sweeps are recorded (default strips)")
    r.add_argument(
        "--actions",
        type=_positive,
        default=plastr_study.RECORD_ACTIONS,
        help=f"sweeps per wall (default {plastr_study.RECORD_ACTIONS})",
    )
    r.add_argument("--surface", default=None, help="the world's surface: vertical (default) or horizontal")
    r.add_argument("--world-spec", default=None, metavar="FILE.json", help="the world as a WorldSpec's JSON")
    r.add_argument("--world-family", type=int, default=None, metavar="K", help="the K-th world of plastr.worlds")
    r.add_argument("--frames", type=_positive, default=1, help="depth frames per measurement (default 1)")
    r.add_argument("--seed", type=int, default=0, help="seed of the worlds and planners (default 0)")
    st = sub.add_parser(
        "study",
        help="the real-world table of one suite, world and count: the baselines and PLASTR's presets in the "
        "paper's loop, plastr in its own with the nominal, the calibrated and the closest model (resumable)",
    )
    st.add_argument("--out", type=Path, required=True, help="the study's folder; re-running with it resumes")
    st.add_argument(
        "--suite",
        choices=scenarios.SUITES,
        default=scenarios.DEFAULT_SUITE,
        help=f"built-in suite (default {scenarios.DEFAULT_SUITE})",
    )
    st.add_argument(
        "--count",
        type=_positive,
        default=plastr_study.COUNT,
        help=f"the first COUNT walls (default {plastr_study.COUNT}, at most {plastr_study.CALIBRATION_WALLS[0]}: "
        "the calibration records on the walls after them)",
    )
    st.add_argument("--actions", type=_positive, default=20, help="sweeps per episode (default 20)")
    st.add_argument("--seeds", default="0", help="planner and world seeds, as plastr experiment's (default 0)")
    st.add_argument("--surface", choices=("vertical", "horizontal"), default=None, help="the world's surface preset")
    st.add_argument("--world-spec", default=None, metavar="FILE.json", help="the world as a WorldSpec's JSON")
    st.add_argument("--world-family", type=int, default=None, metavar="K", help="the K-th world of plastr.worlds")
    st.add_argument("--loop", default=None, help="plastr's loop parts (default fusion+calibrate+stop+finish)")
    st.add_argument(
        "--ceiling", action="store_true", help="also run strips, the presets and plastr at --ceiling-actions"
    )
    st.add_argument(
        "--ceiling-actions",
        type=_positive,
        default=plastr_study.CEILING_ACTIONS,
        help=f"actions of the ceiling run (default {plastr_study.CEILING_ACTIONS})",
    )
    st.add_argument(
        "--record-actions",
        type=_positive,
        default=plastr_study.RECORD_ACTIONS,
        help=f"sweeps recorded per calibration wall (default {plastr_study.RECORD_ACTIONS})",
    )
    st.add_argument(
        "--evaluations", type=_positive, default=None, help="most models the calibration scores (default: as calibrate)"
    )
    st.add_argument("--workers", type=_positive, default=None, help="local worker processes (default: one per core)")
    st.add_argument("--no-pictures", action="store_true", help="skip the figures")
    st.add_argument("--quiet", action="store_true", help="no progress")
    c = sub.add_parser("calibrate", help="fit the simulator's model to recordings; print Table I before and after")
    c.add_argument("pairs", nargs="+", help="recording folders (from 'plastr record', or a robot's)")
    c.add_argument("--out", required=True, help="model JSON to write")
    c.add_argument("--evaluations", type=_positive, default=200, help="most models to score (default 200)")
    c.add_argument("--check", nargs="+", default=None, help="held-out recordings to report Table I on")
    t = sub.add_parser(
        "trowel",
        help="trowel a wall with a robot and a depth camera: sense, plan, check, execute, record (resumable); "
        "--robot sim --camera world runs it on a simulated wall",
    )
    t.add_argument(
        "--cell", default=None, help="the cell JSON from 'plastr cell' (default with --robot sim: the simulated cell)"
    )
    t.add_argument("--robot", default=None, help="ur://HOST (a UR arm through ur_rtde) or sim (default sim)")
    t.add_argument(
        "--camera",
        default=None,
        help="realsense, realsense:FILE (.db3/.bag playback), k4a, k4a:FILE.mkv, folder:DIR (a run's frames/), "
        "or world (the simulated world's; default with --robot sim)",
    )
    t.add_argument("--dry-run", action="store_true", help="send nothing to the arm; print every call it would get")
    t.add_argument("--out", default=None, help="the run's folder (must not hold a run)")
    t.add_argument("--resume", default=None, metavar="OUT", help="go on with the run in OUT after a crash or fault")
    t.add_argument("--planner", default="plastr", help="the planner (default plastr)")
    t.add_argument("--actions", type=_positive, default=20, help="sweeps at most (default 20)")
    t.add_argument("--seed", type=int, default=0, help="the planner's seed (and the simulated world's)")
    t.add_argument("--loop", default=None, help="the closed loop's parts (default fusion+calibrate+stop+finish)")
    t.add_argument("--model", default=None, help="a model JSON from 'plastr calibrate' to start from")
    t.add_argument("--frames", type=_positive, default=1, help="depth frames per measurement (default 1)")
    t.add_argument("--threads", type=_positive, default=None, help="planner threads (default: all cores)")
    t.add_argument("--suite", choices=scenarios.SUITES, default="margin", help="simulated wall's suite (margin)")
    t.add_argument("--scenario", type=int, default=0, help="simulated wall, 0..99 (default 0)")
    t.add_argument("--surface", choices=("vertical", "horizontal"), default=None, help="simulated world's surface")
    t.add_argument("--world-spec", default=None, metavar="FILE.json", help="the simulated world as a WorldSpec's JSON")
    t.add_argument("--world-family", type=int, default=None, metavar="K", help="the K-th world of plastr.worlds")
    t.add_argument("--no-pictures", action="store_true", help="skip the report's pictures (progress.png stays)")
    ce = sub.add_parser(
        "cell",
        help="set a cell up: touch the bare wall and its marks with the arm in freedrive, scan it; write the cell JSON",
    )
    ce.add_argument("--robot", required=True, help="ur://HOST")
    ce.add_argument("--camera", required=True, help="realsense, k4a (as plastr trowel)")
    ce.add_argument("--out", required=True, help="the cell JSON to write")
    ce.add_argument("--frames", type=_positive, default=None, help="depth frames of the bare-wall scan (default 10)")
    ce.add_argument("--resolution", type=float, default=None, help="the maps' cell size, m (default 0.003)")
    ce.add_argument("--handle", type=float, default=None, help="the trowel's blade from the flange, m (default 0.15)")
    ce.add_argument("--payload", type=float, default=None, help="the trowel's mass with its load, kg (default 1.5)")
    ce.add_argument("--contact-force", type=float, default=None, help="the blade's normal force, N (default 20)")
    from .wall import add_parsers as add_wall_parsers

    add_wall_parsers(sub)  # plastr wall plan / run / study
    args = parser.parse_args(argv)
    try:
        if args.command == "trowel":
            if (args.out is None) == (args.resume is None):
                t.error("give --out OUT for a new run or --resume OUT to go on with one")
            return trowel(args)
        if args.command == "cell":
            return cell_command(args)
        if args.command == "record":
            return record(args)
        if args.command == "calibrate":
            return calibrate(args)
        if args.command == "study":
            return study(args)
        if args.command == "ingest":
            if args.bag and not args.topic:
                g.error("--bag needs --topic")
            return ingest(args)
        if args.command == "wall":
            from . import wall as wall_cli

            return wall_cli.command(args, cell_command)
        if args.command == "demo" and args.wall:
            from . import wall as wall_cli

            return wall_cli.demo(args.out, args.planners, not args.no_pictures, seed=args.scenario)
        if args.command == "demo":
            names = args.planners.split(",")
            if not 0 <= args.scenario < scenarios.COUNT:
                d.error(f"--scenario {args.scenario} is outside 0..{scenarios.COUNT - 1}")
            return demo(args.scenario, args.actions, names, args.out, not args.no_pictures, args.suite)
        return experiment(args)
    except PlastrError as err:
        print(f"plastr {args.command}: error: {err}", file=sys.stderr)
        return 2
    except (OSError, ValueError) as err:  # unreadable or corrupt input files
        print(f"plastr {args.command}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        resumable = args.command in ("experiment", "study")
        saved = "; finished episodes are saved, run the same command to resume" if resumable else ""
        if args.command == "trowel":
            saved = (
                f"; the arm is stopped and the state saved: go on with plastr trowel --resume {args.resume or args.out}"
            )
        print(f"\nplastr {args.command}: interrupted{saved}", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
