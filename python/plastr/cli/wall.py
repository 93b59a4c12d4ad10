"""``plastr wall plan``, ``plastr wall run``, ``plastr wall study`` and ``plastr demo
--wall``: a whole wall, station by station (:mod:`plastr.wall`)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any, List, Optional

from .. import scenarios
from .._core import Simulator
from ..errors import ExperimentError
from ..experiments.driver import planner_names
from ..experiments.report import needs_figure
from ..real.material import asked, needs
from ..real.material import table as material_table
from ..scene import Scene
from ..wall import stations as plastr_stations
from ..wall.by_station import (
    ACTIONS_PER_M2,
    WallRun,
    station_plan,
    station_regions,
    table,
    trowel_wall,
    write_report,
)
from ..wall.stations import OVERLAP
from . import cell
from .options import LIVE, view_option, view_target

__all__ = ["add_parser", "run", "demo", "DEMO_WIDTH", "DEMO_HEIGHT", "DEMO_PLANNERS"]

#: The planners the demos run by default (``plastr demo``, ``plastr demo --wall``).
DEMO_PLANNERS = "strips,plastr"
#: ``plastr demo --wall``'s wall, m.
DEMO_WIDTH, DEMO_HEIGHT = 3.0, 2.5


def material_options(p: argparse.ArgumentParser) -> None:
    """The operator's plaster and the bucket (plastr.real.material), for a run in simulation."""
    p.add_argument(
        "--top-ups",
        action="store_true",
        help="pause for the (simulated) operator to add plaster where a station lacks what no sweep can bring",
    )
    p.add_argument(
        "--recover",
        action="store_true",
        help="empty the blade into the bucket where a station holds more than it needs (recovered, not lost)",
    )


def _view(target: Optional[str], scene: Scene, runs: List[WallRun]) -> None:
    if target is None:
        return
    from ..robot.view import View
    from ..wall.by_station import wall_events

    v = View(view_target(target))
    for r in runs:
        v.replay(wall_events(r, scene), prefix=r.planner)
    v.close()
    viewed(target)


def viewed(target: str) -> None:
    print(f"the runs in Rerun: {'the viewer' if target == LIVE else f'{target} (open with: rerun {target})'}")


def view_folder(target: Optional[str], out: Path) -> None:
    """The experiment folder ``out``'s episodes in Rerun (``--view``; plastr.robot.view.view_run)."""
    if target is None:
        return
    from ..robot.view import view_run

    view_run(out, view_target(target))
    viewed(target)


def _wall_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scenario", default=None, metavar="FILE.npz", help="the wall as a scenario file (its map)")
    p.add_argument(
        "--seed", type=int, default=0, help="else a hand-applied wall of this seed; the run's seed (default 0)"
    )
    p.add_argument("--width", type=float, default=DEMO_WIDTH, help=f"its width, m (default {DEMO_WIDTH})")
    p.add_argument("--height", type=float, default=DEMO_HEIGHT, help=f"its height, m (default {DEMO_HEIGHT})")
    p.add_argument("--base", default=None, metavar="FILE.json", help="how the base moves (plastr.wall.Base JSON)")
    p.add_argument("--overlap", type=float, default=OVERLAP, help="the seam band between stations, m")


def add_parser(sub: Any) -> argparse.ArgumentParser:
    w: argparse.ArgumentParser = sub.add_parser(
        "wall", help="a whole wall, station by station: plan the stations, trowel it, study many"
    )
    ws = w.add_subparsers(dest="wall_command", required=True, parser_class=type(w))
    p = ws.add_parser(
        "plan", help="the stations and their order (stations.json, stations.png), and the plaster each lacks (needs.*)"
    )
    _wall_options(p)
    p.add_argument("--out", type=Path, required=True, help="folder to write into")
    r = ws.add_parser("run", help="trowel the wall station by station in simulation; write the report")
    _wall_options(r)
    r.add_argument("--stations", default=None, metavar="FILE.json", help="a plan from plastr wall plan (else planned)")
    r.add_argument("--planners", default=DEMO_PLANNERS, help=f"comma-separated (default {DEMO_PLANNERS})")
    r.add_argument("--actions-per-m2", type=float, default=ACTIONS_PER_M2, help="budget per m² of station area")
    r.add_argument(
        "--world",
        choices=("sim", "real"),
        default="sim",
        help="the simulator, or the simulated real world (with --robot sim always the latter)",
    )
    r.add_argument(
        "--out", type=Path, required=True, help="report folder (on a robot: the wall run's, rerun to resume)"
    )
    r.add_argument("--no-pictures", action="store_true", help="skip the PNG pictures")
    r.add_argument(
        "--robot",
        default=None,
        help="trowel through the robot loop, station by station: sim (the simulated robot) or ur://HOST",
    )
    r.add_argument("--camera", default=None, help="with --robot ur://HOST: realsense, k4a (as plastr trowel)")
    material_options(r)
    view_option(r, "the runs, one entity tree per planner,")
    s = ws.add_parser("study", help="every wall of a folder of scenario files, resumable, local or on Ray")
    s.add_argument("--walls", required=True, help="folder of scenario .npz files (one wall each)")
    s.add_argument("--out", type=Path, required=True, help="study folder (rerun to resume)")
    s.add_argument("--planners", default=DEMO_PLANNERS, help=f"comma-separated (default {DEMO_PLANNERS})")
    s.add_argument("--base", default=None, metavar="FILE.json", help="how the base moves")
    s.add_argument("--overlap", type=float, default=OVERLAP, help="the seam band, m")
    s.add_argument("--actions-per-m2", type=float, default=ACTIONS_PER_M2, help="budget per m² of station area")
    s.add_argument("--workers", type=int, default=None, help="local processes (default: one per core)")
    s.add_argument("--executor", choices=("local", "ray"), default="local")
    s.add_argument("--address", default=None, help="the Ray cluster's address")
    s.add_argument("--world", choices=("sim", "real"), default="sim", help="the simulator, or the simulated real world")
    material_options(s)
    return w


def _world(name: str) -> Any:
    """The default simulated real world for ``--world real``, None for ``sim``."""
    from ..real.world import WorldSpec

    return WorldSpec() if name == "real" else None


def _scene(args: argparse.Namespace) -> Scene:
    if args.scenario is not None:
        return Scene.load(args.scenario)
    return scenarios.hand_applied(args.seed, work_width=args.width, work_height=args.height)


def _base(path: Optional[str]) -> plastr_stations.Base:
    return (
        plastr_stations.Base() if path is None else plastr_stations.Base.from_json(json.loads(Path(path).read_text()))
    )


def _plan(args: argparse.Namespace, scene: Scene) -> plastr_stations.StationPlan:
    given = getattr(args, "stations", None)
    if given is not None:
        return plastr_stations.StationPlan.from_json(json.loads(Path(given).read_text()))
    return station_plan(scene.work_area, _base(args.base), args.overlap, scene.trowel)


def _say_plan(plan: plastr_stations.StationPlan) -> None:
    print(
        f"{len(plan.stations)} stations (the fewest that cover the wall: {plan.fewest}), "
        f"base path {plan.path_length:.2f} m, cells no station reaches: {plan.unreachable_area:.3f} m²"
    )
    print(f"  the fewest is {plan.fewest_how}")


def _say_needs(scene: Scene, plan: plastr_stations.StationPlan, out: Path) -> None:
    """What each station's region lacks or holds beyond the wall's target (plastr.real.material),
    printed and written as needs.md and needs.png: where an operator adds plaster first."""
    sim = Simulator(scene)
    parts = station_regions(sim, plan)
    named = {f"station {plan.order.index(k) + 1}": parts[k] for k in plan.order if k in parts}
    rows = needs(sim, named)
    text = material_table(rows)
    short = sum(n.missing for n in asked(rows))
    print(f"plaster the stations lack that no sweep can bring: {short * 1e6:.0f} cm³ in all\n{text}")
    (out / "needs.md").write_text(text)
    (out / "needs.png").write_bytes(needs_figure(sim, rows, "plaster to add before trowelling"))


def _run(
    scene: Scene,
    plan: plastr_stations.StationPlan,
    names: List[str],
    world: Any,
    per_m2: float,
    seed: int = 0,
    top_ups: bool = False,
    recover: bool = False,
) -> List[WallRun]:
    runs = []
    for name in names:
        print(f"\n{name}:")

        def show(v: Any, name: str = name) -> None:
            m = v.metrics
            n = plan.order.index(v.station) + 1  # numbered in the plan's order, as its picture numbers them
            print(
                f"  station {n:>2} (visit {v.visit}): {v.actions:>3} sweeps, {v.distance:6.2f} m, "
                f"completed {m.completed_area:.3f}, RMSE {m.rmse * 1e3:.3f} mm, planned in {v.plan_seconds:.1f} s",
                flush=True,
            )

        run = trowel_wall(
            scene,
            plan,
            name,
            seed=seed,
            world=world,
            actions_per_m2=per_m2,
            progress=show,
            snapshots=True,
            top_ups=top_ups,
            recover=recover,
        )
        for pause in run.top_ups:
            got = pause["added_cm3"]
            print(f"  operator ({pause['when']}): added {sum(got.values()):.0f} cm³ to {len(got)} stations")
        runs.append(run)
    return runs


def _finish(out: Path, scene: Scene, plan: Any, runs: List[WallRun], pictures: bool, title: str) -> int:
    written = write_report(out, scene, plan, runs, pictures, title)
    print(f"\n{table(runs)}")
    for r in runs:
        print(f"{r.planner}: {r.minutes_per_m2:.2f} min/m² (time model), ledger {json.dumps(r.ledger.to_json())}")
    top = ", ".join(n for n in written if "/" not in n.rstrip("/"))
    print(f"report written to {out}/: {top} and the per-station pictures")
    return 0


def run(args: argparse.Namespace, parser: Any = None) -> int:
    """Runs ``plastr wall ...``."""
    if args.wall_command == "study":
        from ..wall.building import run_building

        names = planner_names(args.planners)
        b = run_building(
            args.out,
            args.walls,
            names,
            base=_base(args.base),
            overlap=args.overlap,
            actions_per_m2=args.actions_per_m2,
            workers=args.workers,
            executor=args.executor,
            address=args.address,
            world=_world(args.world),
            top_ups=args.top_ups,
            recover=args.recover,
        )
        print(b.table())
        print(f"{b.ran} wall runs ran now; study in {args.out}/")
        return 0
    scene = _scene(args)
    if args.wall_command == "plan":
        plan = _plan(args, scene)
        _say_plan(plan)
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "stations.json").write_text(json.dumps(plan.to_json(), indent=1) + "\n")
        plan.picture(args.out / "stations.png")
        _say_needs(scene, plan, args.out)
        print(f"written: {args.out}/stations.json, {args.out}/stations.png, {args.out}/needs.md, {args.out}/needs.png")
        return 0
    names = planner_names(args.planners)
    world = _world(args.world)
    plan = _plan(args, scene)
    if args.robot is not None:
        return _on_robot(args, scene, plan, names)
    _say_plan(plan)
    runs = _run(scene, plan, names, world, args.actions_per_m2, args.seed, args.top_ups, args.recover)
    code = _finish(args.out, scene, plan, runs, not args.no_pictures, f"wall {scene.work_area}")
    _view(args.view, scene, runs)
    return code


def _on_robot(
    args: argparse.Namespace,
    scene: Scene,
    plan: plastr_stations.StationPlan,
    names: List[str],
) -> int:
    """``plastr wall run --robot``: the robot loop station by station (plastr.wall.on_robot);
    a real arm's station cells are set up as ``plastr cell`` does."""
    from ..robot.cell import Cell
    from ..wall.on_robot import summary, trowel_wall_on_robot

    if len(names) != 1:
        raise ExperimentError("a robot trowels with one planner: give --planners NAME")
    if args.robot != "sim" and args.camera is None:
        raise ExperimentError("a real robot needs a camera: --camera realsense or k4a")
    if args.view:
        raise ExperimentError("--view is for a wall in simulation: on a robot, plastr view STATION/run replays one")

    def setup(k: int, path: Path) -> Cell:
        print(f"set the cell up at station {k + 1} (plastr cell): touch its work area's corners, then the marks")
        ns = argparse.Namespace(
            robot=args.robot, camera=args.camera, out=str(path), frames=None, resolution=None,
            handle=None, payload=None, contact_force=None,
        )  # fmt: skip
        cell.run(ns)
        return Cell.load(path)

    _say_plan(plan)
    trowel_wall_on_robot(
        plan,
        args.out,
        args.robot,
        args.camera,
        names[0],
        args.actions_per_m2,
        args.seed,
        scene=scene if args.robot == "sim" else None,
        world=_world("real") if args.robot == "sim" else None,  # the simulated robot's wall is a real world
        setup=None if args.robot == "sim" else setup,
        pictures=not args.no_pictures,
        top_ups=args.top_ups,
        recover=args.recover,
    )
    for row in summary(args.out)["stations"]:
        print(json.dumps(row))
    return 0


def demo(
    out: Path,
    planners: str,
    pictures: bool,
    seed: int = 0,
    top_ups: bool = False,
    recover: bool = False,
    view: Optional[str] = None,
) -> int:
    """``plastr demo --wall``: a simulated 3.0 m × 2.5 m wall of hand-applied plaster,
    trowelled station by station with strips and ``plastr`` (with the operator's
    top-ups and the bucket, and in Rerun's view, where asked)."""
    names = planner_names(planners)
    scene = scenarios.hand_applied(seed, work_width=DEMO_WIDTH, work_height=DEMO_HEIGHT)
    plan = station_plan(scene.work_area, trowel=scene.trowel)
    print(
        f"plastr demo --wall: a {DEMO_WIDTH} m x {DEMO_HEIGHT} m hand-applied wall (seed {seed}), "
        f"target height {scene.target_height * 1e3:.2f} mm"
    )
    _say_plan(plan)
    runs = _run(scene, plan, names, None, ACTIONS_PER_M2, seed, top_ups, recover)
    code = _finish(out, scene, plan, runs, pictures, f"{DEMO_WIDTH} m x {DEMO_HEIGHT} m wall")
    _view(view, scene, runs)
    return code
