"""The simulated real world described whole (plastr.real.world.WorldSpec): its presets,
checks and JSON, the world it builds, and experiments that hold it and replay under it."""

import json
from pathlib import Path

import numpy as np
import pytest

import plastr
from plastr.cli import main
from plastr.experiments.records import Record, Settings, load_records, replay
from plastr.real import families as worlds
from plastr.real.world import CAMERA_KEYS, EFFECTS, LEGACY_DEFAULT, NONE, PROCESSES, SURFACES, World, WorldSpec

SCENE = plastr.scenarios.builtin(0, "margin")


def test_a_spec_resolves_its_surfaces_preset_and_round_trips():
    v, h = WorldSpec(), WorldSpec("horizontal")
    assert v == World(SCENE).spec and v.effects == World(SCENE).effects
    assert h.effects == World(SCENE, surface="horizontal").effects != v.effects
    old = WorldSpec("horizontal-table-i")
    assert (old.fill_failure, old.residue, old.smear, old.burr) == (0.45, 0.15, 0.0, 0.0)
    given = WorldSpec("horizontal", residue=0.2, noise=0.001)
    assert given.residue == 0.2 and given.smear == h.smear and given.noise == 0.001
    for s in (v, h, given):
        assert WorldSpec.from_json(json.loads(json.dumps(s.to_json()))) == s
    # a spec names its model and its camera
    doc = v.to_json()
    assert list(doc) == ["surface", "model", "camera"] and doc["model"]["trowel_b_factor"] == 1.5
    assert list(doc["model"]) == [*PROCESSES, "trowel_b_factor"] and tuple(doc["camera"]) == CAMERA_KEYS
    assert set(EFFECTS) == {*PROCESSES, "camera_tilt"}
    assert set(SURFACES) == {"vertical", "horizontal"}
    # a new surface brings its preset; the camera and the trowel factor stay
    assert given.replace(surface="vertical") == WorldSpec(noise=0.001)
    assert hash(v) == hash(WorldSpec())


def test_flat_specs_of_0_3_and_before_read_as_the_worlds_they_named():
    # 0.2.0's spec: its five effects, under their names then; none of the later ones
    flat = {"edge_spill": 0.25, "adhesion_failure": 0.35, "residue": 0.35, "smear": 0.25, "roughness": 0.0009}
    spec = WorldSpec.from_json({"surface": "vertical", **flat, "trowel_b_factor": 1.5})
    assert spec.effects == WorldSpec(LEGACY_DEFAULT).effects
    assert (spec.fill_failure, spec.finish_spread, spec.capacity, spec.burr) == (0.35, 0.0009, 1.0, 0.0)
    # the first fit's (nine effects, before lift_off_lost) and 0.3.0's (ten)
    first = {**flat, "edge_failure": 0.3, "lift_off": 0.5, "burr": 0.001, "camera_tilt": 0.007}
    assert WorldSpec.from_json(first).lift_off_lost == NONE["lift_off_lost"] == 0.0
    assert WorldSpec.from_json({**first, "lift_off_lost": 0.4}).lift_off_lost == 0.4
    # a flat spec with today's names, or a partial nested one, takes the preset's values
    assert WorldSpec.from_json({"surface": "horizontal"}) == WorldSpec("horizontal")
    assert WorldSpec.from_json({"surface": "horizontal", "burr": 0.002}) == WorldSpec("horizontal", burr=0.002)
    assert WorldSpec.from_json({"model": {"burr": 0.002}, "camera": {"noise": 0.001}}) == WorldSpec(
        burr=0.002, noise=0.001
    )
    assert WorldSpec().lift_off_lost > 0.0, "the default loses some of what falls at lift-off"


@pytest.mark.parametrize(
    "bad, error, says",
    [
        (dict(surface="diagonal"), plastr.InvalidValueError, "diagonal"),
        (dict(edge_spill=1.5), plastr.InvalidValueError, "edge_spill"),
        (dict(finish_spread=-0.001), plastr.InvalidValueError, "finish_spread"),
        (dict(capacity=0.0), plastr.InvalidValueError, "capacity"),
        (dict(residue="much"), plastr.InvalidTypeError, "residue"),
        (dict(trowel_b_factor=0.0), plastr.InvalidValueError, "trowel_b_factor"),
        (dict(trowel_b_factor=float("nan")), plastr.InvalidValueError, "trowel_b_factor"),
        (dict(noise=-1e-3), plastr.InvalidValueError, "noise"),
        (dict(dropout=1.5), plastr.InvalidValueError, "dropout"),
        (dict(quantum=float("inf")), plastr.InvalidValueError, "quantum must be finite"),
        (dict(noise="x"), plastr.InvalidTypeError, "noise must be a number"),
        (dict(edge_failure=1.5), plastr.InvalidValueError, "edge_failure"),
        (dict(lift_off=-0.1), plastr.InvalidValueError, "lift_off"),
        (dict(lift_off_lost=1.1), plastr.InvalidValueError, "lift_off_lost"),
        (dict(burr=0.2), plastr.InvalidValueError, "burr"),
        (dict(camera_tilt=1.0), plastr.InvalidValueError, "camera_tilt"),
    ],
)
def test_bad_specs_are_refused_by_name(bad, error, says):
    with pytest.raises(error, match=says):
        WorldSpec(**bad)


def test_bad_spec_json_is_refused():
    with pytest.raises(plastr.InvalidValueError, match="unknown world setting 'wetness'"):
        WorldSpec.from_json({"wetness": 1.0})
    with pytest.raises(plastr.InvalidValueError, match="unknown model setting 'wetness'"):
        WorldSpec.from_json({"model": {"wetness": 1.0}})
    with pytest.raises(plastr.InvalidValueError, match="unknown camera setting 'residue'"):
        WorldSpec.from_json({"camera": {"residue": 1.0}})
    with pytest.raises(plastr.InvalidTypeError, match="'camera' is a JSON object"):
        WorldSpec.from_json({"camera": 0.001})
    with pytest.raises(plastr.InvalidTypeError, match="JSON object"):
        WorldSpec.from_json([1, 2])


def test_the_spec_builds_the_world_it_describes():
    spec = WorldSpec("horizontal", trowel_b_factor=2.0, noise=0.0005)
    a = spec.world(SCENE, seed=4)
    b = World(SCENE, surface="horizontal", trowel=SCENE.trowel.replace(b=SCENE.trowel.b * 2.0), noise=0.0005, seed=4)
    assert a.spec == b.spec == spec and a.surface == "horizontal" and a.noise == 0.0005
    for w in (a, b):
        w.sweep((0.4, 0.2), (0.4, 0.7))
    assert a.metrics().as_dict() == b.metrics().as_dict()
    assert np.array_equal(a.measure().data, b.measure().data)
    # a trowel no factor describes, or another camera: the world has no spec
    assert World(SCENE, trowel=SCENE.trowel.replace(width=0.2)).spec is None
    assert World(SCENE, camera_pose=np.eye(4) @ plastr.sensing.looking_at((0.6, 0.4), 1.0)).spec is None
    with pytest.raises(plastr.InvalidValueError, match="not both"):
        World(SCENE, spec=spec, residue=0.1)
    with pytest.raises(plastr.InvalidTypeError, match="spec must be"):
        World(SCENE, spec={"surface": "vertical"})


def test_the_worlds_model_is_the_world():
    spec = WorldSpec("horizontal", trowel_b_factor=1.25)
    m = spec.model(SCENE)
    assert m.b == pytest.approx(SCENE.trowel.b * 1.25) and m.is_random
    assert {k: getattr(m, k) for k in PROCESSES} == {k: getattr(spec, k) for k in PROCESSES}
    # the world is the simulator under that model, with the world seed's draws
    world = spec.world(SCENE, seed=3)
    sim = plastr.Simulator(SCENE, model=m)
    sim.draws = 3
    for start, goal in [((0.2, 0.3), (0.9, 0.35)), ((0.9, 0.5), (0.3, 0.45)), ((0.5, 0.1), (0.5, 0.8))]:
        world.sweep(start, goal)
        sim.sweep(start, goal)
    assert np.array_equal(world.elevation, sim.elevation) and world.lost > 0


def test_settings_hold_the_real_world_and_old_files_get_the_default():
    spec = WorldSpec("horizontal")
    s = Settings(actions=2, world="real", world_spec=spec)
    assert Settings.from_json(json.loads(json.dumps(s.to_json()))) == s
    assert Settings(world="real").world_spec == WorldSpec()
    old = Settings(world="real").to_json()
    del old["world_spec"]
    assert Settings.from_json(old) == Settings(world="real", world_spec=WorldSpec(LEGACY_DEFAULT)), (
        "an old real-world folder is the default world of its time"
    )
    assert s != Settings(actions=2, world="real") and "the world" in s.differences(Settings(2, "real"))[0]
    assert "world_spec" not in Settings().to_json() and Settings().world_spec is None
    with pytest.raises(plastr.ExperimentError, match="world spec is for the 'real' world"):
        Settings(world="sim", world_spec=spec)
    with pytest.raises(plastr.InvalidTypeError, match="world_spec must be"):
        Settings(world="real", world_spec="horizontal")  # type: ignore[arg-type]


def _replays(rec):
    state = replay(rec)
    out = [state.metrics().as_dict()]
    for s in rec.sweeps:
        state.sweep(s.start, s.goal)
        out.append(state.metrics().as_dict())
    return out[: rec.actions_used + 1]


def test_a_record_replays_under_the_world_it_ran_in(tmp_path):
    spec = WorldSpec("horizontal", trowel_b_factor=1.2)
    common = dict(scenarios="margin", count=1, planners="strips", actions=2, workers=1, progress=False)
    exp = plastr.run_experiment(tmp_path / "h", world="real", world_spec=spec, pictures=False, **common)
    rec = exp.records[0]
    assert rec.world_spec == spec == exp.settings.world_spec
    assert json.loads((tmp_path / "h" / "experiment.json").read_text())["world_spec"] == spec.to_json()
    truth = [m.as_dict() for m in rec.metrics[: rec.actions_used + 1]]
    assert _replays(rec) == truth
    # the same sweeps in the default world end elsewhere: the world matters to the replay
    default = Record.from_json({k: v for k, v in rec.to_json().items() if k != "world_spec"})
    assert default.world_spec == WorldSpec(LEGACY_DEFAULT) and _replays(default) != truth
    # resuming with another world is another experiment
    with pytest.raises(plastr.ExperimentError, match="holds an experiment with the world"):
        plastr.run_experiment(tmp_path / "h", world="real", pictures=False, **common)
    assert load_records(tmp_path / "h")[0] == rec


@pytest.mark.parametrize("version", ["0.2.0", "0.3.0"])
def test_a_record_of_0_3_or_before_replays_under_the_world_it_names(version):
    # each release's own files: `plastr experiment --world real --count 1 --actions 4`
    # (its default world; 0.3.0's with --planners strips,plastr)
    folder = Path(__file__).parent / "data" / f"experiment-{version}-real"
    settings = Settings.from_json(json.loads((folder / "experiment.json").read_text()))
    records = load_records(folder)
    assert {r.plastr for r in records} == {version} and {r.planner for r in records} == {"strips", "plastr"}
    # 0.3.0's default world: its fitted vertical preset
    fitted = dict(fill_failure=0.27299999999999996, residue=0.27299999999999996, smear=0.195, edge_failure=0.359)
    fitted.update(lift_off=0.534, lift_off_lost=0.459, burr=0.00116, camera_tilt=0.0071)
    named = WorldSpec(LEGACY_DEFAULT) if version == "0.2.0" else WorldSpec(LEGACY_DEFAULT, **fitted)
    ideal = WorldSpec(LEGACY_DEFAULT, **{k: v for k, v in NONE.items() if k != "camera_tilt"})
    for rec in records:
        # the processes as its release wrote them (flat, failed fills as adhesion_failure
        # and the finish as roughness), none of the later ones: its default world
        assert rec.world_spec == settings.world_spec and rec.world_spec.effects == named.effects
        # its world's processes are played out by the simulator's update since 0.4.0, its
        # draws keyed by cell: the replay is that world afresh, not to the bit; it ends
        # near what was recorded, far from the same sweeps on Algorithm 1's wall
        recorded = rec.metrics[rec.actions_used]
        again = _replays(rec)[-1]
        plain = _replays(Record.from_json({**rec.to_json(), "world_spec": ideal.to_json()}))[-1]
        off = abs(again["completed_area"] - recorded.completed_area)
        assert off < 0.3 * abs(plain["completed_area"] - recorded.completed_area), (again, recorded, plain)
        assert again["rmse"] == pytest.approx(recorded.rmse, rel=0.05)
        assert again["trowel_distance"] == recorded.trowel_distance


def test_the_cli_takes_the_surface_a_spec_file_and_the_worlds_model(tmp_path, capsys):
    base = ["experiment", "--world", "real", "--scenarios", "margin", "--count", "1", "--planners", "strips"]
    base += ["--actions", "1", "--workers", "1", "--quiet", "--no-pictures"]
    assert main(base + ["--surface", "horizontal", "--out", str(tmp_path / "h")]) == 0
    assert load_records(tmp_path / "h")[0].world_spec == WorldSpec("horizontal")
    spec = WorldSpec(residue=0.1, trowel_b_factor=1.3)
    (tmp_path / "w.json").write_text(json.dumps({"residue": 0.1, "trowel_b_factor": 1.3}))
    assert (
        main(base + ["--world-spec", str(tmp_path / "w.json"), "--model", "world", "--out", str(tmp_path / "c")]) == 0
    )
    rec = load_records(tmp_path / "c")[0]
    assert rec.world_spec == spec and rec.model == spec.model(SCENE)
    capsys.readouterr()
    assert (
        main(base + ["--surface", "vertical", "--world-spec", str(tmp_path / "w.json"), "--out", str(tmp_path / "x")])
        == 2
    )
    assert "not both" in capsys.readouterr().err
    assert main(["experiment", "--surface", "horizontal", "--out", str(tmp_path / "s")]) == 2
    assert "give --world real" in capsys.readouterr().err
    assert main(["experiment", "--model", "world", "--out", str(tmp_path / "s")]) == 2
    assert "--model world" in capsys.readouterr().err


def test_the_family_is_deterministic_within_its_ranges_and_apart_from_the_presets():
    first = [worlds.family(k) for k in range(40)]
    assert first == [worlds.family(k) for k in range(40)], "the same world every time"
    assert len(set(first)) == 40
    assert worlds.family(0) == WorldSpec(
        "vertical",
        edge_spill=0.0537,
        fill_failure=0.211,
        residue=0.469,
        smear=0.307,
        finish_spread=0.00143,
        trowel_b_factor=1.78,
        noise=0.00081,
        quantum=0.001,
        dropout=0.0215,
        # the effects a 0.2.0 world lacked: none in the family, so its worlds stay what they were
        capacity=1.0,
        deposition=1.0,
        edge_failure=0.0,
        lift_off=0.0,
        lift_off_lost=0.0,
        burr=0.0,
        camera_tilt=0.0,
    ), "the family is fixed across releases: results on family-0 stay comparable"
    assert {s.surface for s in first[0::2]} == {"vertical"} and {s.surface for s in first[1::2]} == {"horizontal"}
    for s in first:
        for key, (lo, hi) in worlds.RANGES.items():
            assert lo <= getattr(s, key) <= hi, (s, key)
        assert s.quantum == 0.001
        assert min(worlds.distance(s, p) for p in worlds.presets()) >= worlds.MIN_DISTANCE
        assert WorldSpec.from_json(json.loads(json.dumps(s.to_json()))) == s
    # the bar is about the presets' own distance from each other
    assert worlds.distance(*worlds.presets()) == pytest.approx(0.666, abs=0.01)
    assert worlds.MIN_DISTANCE <= worlds.distance(*worlds.presets())
    assert worlds.name(3) == "family-3"
    with pytest.raises(plastr.InvalidValueError, match="index must lie in"):
        worlds.family(-1)
    with pytest.raises(plastr.InvalidTypeError, match="must be an int"):
        worlds.family(1.0)  # type: ignore[arg-type]


def test_a_family_world_runs_and_its_model_is_a_model():
    spec = worlds.family(3)
    world = spec.world(SCENE, seed=1)
    ep = plastr.run_closed_loop(SCENE, plastr.Strips(), actions=2, world=world, loop=plastr.Loop.plain())
    assert ep.actions_used == 2 and ep.final.completed_area != ep.metrics[0].completed_area
    assert world.effects == spec.effects and world.noise == spec.noise
    m = spec.model(SCENE)
    assert m.fill_failure == spec.fill_failure and m.deposition == 1.0


def test_the_cli_runs_a_family_world(tmp_path, capsys):
    args = ["experiment", "--world", "real", "--scenarios", "margin", "--count", "1", "--planners", "strips"]
    args += ["--actions", "1", "--workers", "1", "--quiet", "--no-pictures", "--world-family", "2"]
    assert main(args + ["--out", str(tmp_path / "f")]) == 0
    assert load_records(tmp_path / "f")[0].world_spec == worlds.family(2)
    capsys.readouterr()
    assert main(args + ["--surface", "vertical", "--out", str(tmp_path / "g")]) == 2
    assert "not both" in capsys.readouterr().err


def test_plastr_record_records_in_the_world_it_is_given(tmp_path, capsys):
    from plastr.real import calibration

    args = ["record", "--scenarios", "margin", "--count", "1", "--actions", "1", "--world-family", "1"]
    assert main(args + ["--out", str(tmp_path / "f")]) == 0
    assert "horizontal world" in capsys.readouterr().out
    pairs, _ = calibration.load_recordings([tmp_path / "f" / "margin-00"])
    # the recording is the family world's: its first measurement is that world's
    world = worlds.family(1).world(SCENE, seed=plastr.experiments.driver.planner_seed("margin-00", 0))
    assert np.array_equal(pairs[0].before.data, world.measure().data)
    assert main(args + ["--surface", "vertical", "--out", str(tmp_path / "g")]) == 2


def test_the_default_worlds_are_the_fitted_ones():
    # scripts/fit_real_world.py's output, kept in docs/fit/ (docs/results.md, "The paper's real wall, fitted")
    fitted = Path(__file__).resolve().parent.parent / "docs" / "fit"
    for surface in SURFACES:
        spec = WorldSpec.load(fitted / f"world-{surface}.json")
        assert spec == WorldSpec(surface) and spec.to_json() == WorldSpec(surface).to_json()
        assert WorldSpec(f"{surface}-table-i").burr == 0.0 < spec.burr
    assert WorldSpec() == WorldSpec("vertical")
