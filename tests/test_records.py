"""Typed experiment settings and episode records: JSON round trips, files of older
versions, and what a resume compares."""

import csv
import dataclasses
import io
import json
from pathlib import Path

import pytest

import plastr
from plastr.experiments import records, report
from plastr.experiments.driver import SETTINGS, Job, run_experiment
from plastr.experiments.records import EPISODES, Record, Settings, StateMetrics, load_records

ONE = dict(scenarios="margin", count=1, planners="strips", actions=2, workers=1, progress=False, pictures=False)
#: the keys the first experiment driver wrote (the true metrics as "metrics"); world,
#: model, loop and actions_used came later
FIRST_KEYS = (
    "scenario",
    "source",
    "planner",
    "seed",
    "planner_seed",
    "actions",
    "metrics",
    "sweeps",
    "trowel_distance",
    "plan_seconds",
    "threads",
    "plastr",
)


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    out = tmp_path_factory.mktemp("one")
    run_experiment(out, **ONE)
    return out


def lines(out):
    return [json.loads(x) for x in (out / EPISODES).read_text().splitlines()]


def test_settings_check_once_and_round_trip():
    s = Settings(actions=3, world="real", model=plastr.Model(capacity=0.5), loop="stop+fusion")
    assert s.loop == "fusion+stop", "the loop is kept in its one spelling"
    assert Settings.from_json(json.loads(json.dumps(s.to_json()))) == s
    assert Settings(world="real").loop == "fusion+calibrate+stop+finish+camera"
    assert Settings(loop="fusion").loop == "plain"
    assert Settings().to_json() == {
        "actions": 20,
        "world": "sim",
        "model": None,
        "loop": "plain",
        "plastr": plastr.__version__,
    }
    with pytest.raises(plastr.ExperimentError, match="actions must lie in"):
        Settings(actions=0)
    with pytest.raises(plastr.InvalidTypeError, match="actions must be an int"):
        Settings(actions=True)
    with pytest.raises(plastr.ExperimentError, match="world must be one of"):
        Settings(world="moon")
    with pytest.raises(plastr.InvalidTypeError, match="model must be a plastr.Model"):
        Settings(model={"b": None})
    with pytest.raises(plastr.InvalidValueError, match="loop parts must be"):
        Settings(world="real", loop="nope")
    with pytest.raises(plastr.ExperimentError, match="not a plastr experiment's settings"):
        Settings.from_json({"world": "sim"})
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.actions = 4  # type: ignore[misc]


def test_the_version_does_not_decide_equality_but_every_setting_does():
    base = Settings(actions=2)
    assert Settings(actions=2, plastr="0.0.1") == base
    for changed in (Settings(actions=3), Settings(actions=2, world="real"), Settings(2, model=plastr.Model(b=0.01))):
        assert changed != base
        assert len(base.differences(changed)) >= 1
    assert base.differences(Settings(actions=3)) == ["2 actions per episode, not 3"]


def test_a_record_round_trips_its_json_line_exactly(folder):
    for raw in (folder / EPISODES).read_text().splitlines():
        rec = Record.from_json(json.loads(raw))
        assert json.dumps(rec.to_json()) == raw, "the line plastr writes, byte for byte"
        assert rec.key == (rec.scenario, rec.planner, rec.seed)
        assert rec.settings == Settings(actions=2) and rec.final == rec.metrics[-1]
        assert isinstance(rec.metrics[0], StateMetrics) and isinstance(rec.sweeps[0], plastr.Sweep)
    assert load_records(folder) == [Record.from_json(d) for d in lines(folder)]


def test_state_metrics_are_the_metrics_of_the_simulator():
    sim = plastr.Simulator(plastr.scenarios.builtin(0, "margin"))
    m = sim.metrics()
    assert StateMetrics.of(m).as_dict() == m.as_dict() == StateMetrics.of(m.as_dict()).as_dict()
    assert list(StateMetrics.of(m).as_dict()) == list(m.as_dict())


def test_each_metric_is_named_by_where_it_comes_from():
    m = StateMetrics(0.5, 0.9, 0.002, 1.5)
    assert records.named("true", m) == {
        "true_completed_area": 0.5,
        "true_v_norm": 0.9,
        "true_rmse": 0.002,
        "true_trowel_distance": 1.5,
    }
    both = records.named_all({"measured": m, "true": m})
    assert list(both)[:4] == list(records.named("true", m)) and list(both)[4:] == list(records.named("measured", m))
    assert records.named_all({"true": None, "measured": m}) == records.named("measured", m)
    assert {records.metric_of(k) for k in both} == set(m.as_dict()) and records.metric_of("station") == "station"
    assert [records.series_key(s) for s in records.SOURCES] == ["true_metrics", "measured_metrics", "raw_metrics"]
    with pytest.raises(plastr.InvalidValueError, match="source"):
        records.named("seen", m)


def test_a_line_says_which_metrics_are_true_and_lines_from_before_still_load(folder):
    raw = lines(folder)[0]
    assert "true_metrics" in raw and "metrics" not in raw
    old = {("metrics" if k == "true_metrics" else k): v for k, v in raw.items()}
    assert Record.from_json(old) == Record.from_json(raw)
    assert Record.from_json(old).to_json() == raw, "an old line is written again under the new names"
    with pytest.raises(KeyError, match="true_metrics"):
        Record.from_json({k: v for k, v in raw.items() if k != "true_metrics"})


def test_the_csv_and_the_table_of_measured_episodes_say_which_is_which():
    # plastr 0.2.0's own closed-loop records: "metrics" (true) and "measured_metrics"
    old = load_records(Path(__file__).parent / "data" / "experiment-0.2.0-real")
    assert old and all(r.measured_metrics is not None for r in old)
    assert all({"true_metrics", "measured_metrics"} <= set(r.to_json()) - {"metrics"} for r in old)
    assert not any("metrics" in r.to_json() for r in old)
    rows = list(csv.DictReader(io.StringIO(report.results_csv(old))))
    assert tuple(rows[0]) == report.CSV_COLUMNS + report.MEASURED_CSV_COLUMNS
    assert all(c.startswith(("true_", "measured_")) for c in report.CSV_COLUMNS[4:-1] + report.MEASURED_CSV_COLUMNS)
    for row, r in zip(rows, old):
        assert float(row["true_completed_area"]) == r.final.completed_area
        assert float(row["measured_completed_area"]) == r.measured_final.completed_area
        assert float(row["measured_rmse_mm"]) == r.measured_final.rmse * 1e3
        assert row["true_completed_area"] != row["measured_completed_area"]
    head = report.table_markdown(old).splitlines()[0]
    assert (
        "| true completed area | measured completed area | true V_norm | true RMSE [mm] | measured RMSE [mm] |" in head
    )


def test_records_and_settings_of_the_first_format_load_and_resume(folder, tmp_path):
    old = tmp_path / "old"
    old.mkdir()
    (old / SETTINGS).write_text(json.dumps({"actions": 2, "plastr": "0.0.1"}))
    first = [{k: d["true_metrics" if k == "metrics" else k] for k in FIRST_KEYS} for d in lines(folder)]
    (old / EPISODES).write_text("".join(json.dumps(d) + "\n" for d in first))
    (rec,) = load_records(old)
    assert (rec.world, rec.model, rec.loop, rec.actions_used) == ("sim", None, "plain", len(rec.sweeps))
    assert rec.metrics == load_records(folder)[0].metrics
    exp = run_experiment(old, **ONE)
    assert exp.ran == 0 and exp.records == [rec], "the old episode is this very one"
    assert (old / "results.csv").exists()
    with pytest.raises(plastr.ExperimentError, match="line 1 is not an episode record"):
        (tmp_path / "bad").mkdir()
        (tmp_path / "bad" / EPISODES).write_text(json.dumps({k: first[0][k] for k in FIRST_KEYS[:4]}) + "\n")
        load_records(tmp_path / "bad")


def test_a_study_resumes_across_a_version_change_but_not_a_changed_setting(folder, tmp_path):
    out = tmp_path / "study"
    run_experiment(out, **ONE)
    # as if an older plastr had written the folder: every version stamp says 0.0.1
    doc = json.loads((out / SETTINGS).read_text())
    assert doc["plastr"] == plastr.__version__
    (out / SETTINGS).write_text(json.dumps({**doc, "plastr": "0.0.1"}))
    (out / EPISODES).write_text("".join(json.dumps({**d, "plastr": "0.0.1"}) + "\n" for d in lines(out)))
    exp = run_experiment(out, **{**ONE, "planners": "strips,high-to-low"})
    assert exp.ran == 1 and [r.plastr for r in exp.records] == ["0.0.1", plastr.__version__]
    before = (out / EPISODES).read_bytes()
    for changed, says in [
        (dict(actions=3), "2 actions per episode, not 3"),
        (dict(model=plastr.Model(capacity=0.5)), "the model None, not"),
        (dict(world="real"), "the 'sim' world, not 'real'"),
    ]:
        with pytest.raises(plastr.ExperimentError, match=says):
            run_experiment(out, **{**ONE, **changed})
        assert (out / EPISODES).read_bytes() == before
    with pytest.raises(plastr.ExperimentError, match="holds an episode"):
        # a record whose own settings are not the folder's is not taken for this episode
        doc = lines(out)
        doc[0]["actions"] = 5
        (out / EPISODES).write_text("".join(json.dumps(d) + "\n" for d in doc))
        run_experiment(out, **ONE)


def test_run_experiment_takes_the_settings_whole(tmp_path):
    s = Settings(actions=1)
    exp = run_experiment(tmp_path / "a", settings=s, **{k: v for k, v in ONE.items() if k != "actions"})
    assert exp.settings == s and exp.jobs[0].settings == s and exp.jobs[0].actions == 1
    with pytest.raises(plastr.ExperimentError, match="not both"):
        run_experiment(tmp_path / "b", settings=s, **ONE)
    with pytest.raises(plastr.InvalidTypeError, match="settings must be"):
        Job("a", "margin:0", "strips", 0, 3)  # type: ignore[arg-type]
