"""plastr study: the real-world table of one suite, world and count, end to end."""

import json

import pytest

import plastr
from plastr.cli import main
from plastr.experiments import report, study
from plastr.experiments.records import load_records
from plastr.real import families as worlds
from plastr.real.world import WorldSpec

#: the tests that share the study fixture run on one worker (scripts/test.sh: --dist loadgroup)
pytestmark = pytest.mark.xdist_group("study")

SMALL = dict(suite="paper", count=2, actions=1, record_actions=2, evaluations=6, workers=1, progress=False)


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """A study of two walls at one action, the ceiling run at one action too (that the
    ceiling runs at ``ceiling_actions``, not ``actions``, its folder's refusal of 2 shows:
    test_a_study_resumes_and_refuses_another_world). The study's own table and figures are
    under test; its four experiments' pictures (a convergence and a progress picture per
    planner, tests/test_experiment.py's) are not drawn: they were a sixth of its time."""
    out = tmp_path_factory.mktemp("study")
    spec = WorldSpec("horizontal")
    write_all = report.write_all
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(report, "write_all", lambda *a, **k: write_all(*a, **{**k, "pictures": False}))
        return out, spec, study.run_study(out, spec=spec, ceiling=True, ceiling_actions=1, **SMALL)


@pytest.mark.slow
def test_a_study_runs_every_row_in_its_loop_and_world(small):
    out, spec, got = small
    assert list(got.rows) == [*study.PAPER_ROWS, "plastr", "plastr [calibrated]", "plastr [world model]"]
    for label, rs in got.rows.items():
        assert [r.scenario for r in rs] == ["paper-00", "paper-01"], label
        own = label.startswith("plastr ") or label == "plastr"
        assert {r.loop for r in rs} == ({"fusion+calibrate+stop+finish+camera"} if own else {"plain"}), label
        assert all(r.world_spec == spec and r.actions == 1 and r.measured_metrics for r in rs), label
    assert {r.model for r in got.rows["plastr"]} == {None}
    # the world model is the world's; the calibrated one was fitted to recordings of
    # the same world on walls no row is evaluated on, and is kept in the study
    assert {r.model for r in got.rows["plastr [world model]"]} == {spec.model(plastr.scenarios.builtin(0, "paper"))}
    assert {r.model for r in got.rows["plastr [calibrated]"]} == {got.calibrated} and not got.calibrated.is_nominal
    assert plastr.real.calibration.load_model(out / "calibrated-model.json") == got.calibrated
    assert sorted(p.name for p in (out / "recordings").iterdir()) == [f"paper-{i}" for i in study.CALIBRATION_WALLS]
    assert set(got.ceiling) == set(study.CEILING_ROWS)
    for label, rs in got.ceiling.items():
        assert [r.scenario for r in rs] == ["paper-00", "paper-01"], label
        assert all(r.actions == 1 and r.world_spec == spec for r in rs), label
    for name in (study.TABLE, study.FIGURE, study.CEILING_FIGURE, study.STUDY):
        assert (out / name).stat().st_size > 0


@pytest.mark.slow
def test_the_study_table_says_what_the_records_say(small):
    out, _, got = small
    text = (out / study.TABLE).read_text()
    assert text == (out / study.TABLE).read_text() and got.table() in text
    rows = {
        c[1].strip(): [x.strip() for x in c[2:-1]]
        for c in (line.split("|") for line in text.splitlines())
        if len(c) > 12 and c[1].strip() in got.rows
    }
    strips, ours = got.rows["strips"], got.rows["plastr [world model]"]
    cells = rows["plastr [world model]"]
    mean = sum(r.final.completed_area for r in ours) / 2
    seen = sum(r.measured_final.completed_area for r in ours) / 2
    assert cells[0] == "fusion+calibrate+stop+finish+camera" and cells[1].startswith(f"{mean:.3f} ±")
    assert cells[2].startswith(f"{seen:.3f} ±")
    ratio = sum(r.trowel_distance for r in ours) / sum(r.trowel_distance for r in strips)
    assert cells[6] == f"{ratio:.0%}" and rows["strips"][6] == "100%"
    used = sum(r.actions_used for r in ours) / 2
    assert cells[7] == f"{used:.1f}"
    # the paired difference against strips, by hand
    d = [a.final.completed_area - b.final.completed_area for a, b in zip(ours, strips)]
    m, se = sum(d) / 2, abs(d[0] - d[1]) / 2  # two pairs: std(ddof=1)/sqrt(2) = |d0 - d1| / 2
    paired = next(
        line
        for line in text.splitlines()
        if line.startswith("| plastr [world model] |") and "±" in line and line.count("|") == len(got.rows) + 2
    )
    assert paired.split("|")[2].strip() == f"{m:+.3f} ± {se:.3f}"
    best = max(sum(r.final.completed_area for r in rs) / 2 for rs in got.ceiling.values())
    assert f"Ceiling: {best:.3f} completed" in text


@pytest.mark.slow
def test_a_study_resumes_and_refuses_another_world(small, capsys):
    out, spec, got = small
    before = {p: (out / p / "episodes.jsonl").read_bytes() for p in ("nominal", "calibrated", "world-model", "ceiling")}
    argv = [
        "study",
        "--out",
        str(out),
        "--suite",
        "paper",
        "--count",
        "2",
        "--actions",
        "1",
        "--surface",
        "horizontal",
        "--record-actions",
        "2",
        "--evaluations",
        "6",
        "--workers",
        "1",
        "--quiet",
        "--no-pictures",
    ]
    assert main(argv) == 0, "a rerun resumes: nothing left to run"
    assert {p: (out / p / "episodes.jsonl").read_bytes() for p in before} == before
    assert "plastr [calibrated]" in capsys.readouterr().out
    assert len(load_records(out / "ceiling")) == 2 * len(study.CEILING_ROWS), "the ceiling run is still reported"
    # the ceiling runs at ceiling_actions: its folder, run at 1, refuses 2 (before anything runs)
    with pytest.raises(plastr.ExperimentError, match=r"ceiling holds an experiment with 1 actions per episode, not 2"):
        study.run_study(out, spec=spec, ceiling=True, ceiling_actions=2, pictures=False, **SMALL)
    assert {p: (out / p / "episodes.jsonl").read_bytes() for p in before} == before
    with pytest.raises(plastr.ExperimentError, match="holds a study with another world_spec"):
        study.run_study(out, spec=worlds.family(1), **SMALL)
    assert json.loads((out / study.STUDY).read_text())["world_spec"] == spec.to_json()


def test_bad_studies_are_refused_before_anything_runs(tmp_path, capsys):
    with pytest.raises(plastr.ExperimentError, match="count must lie in 1..40"):
        study.run_study(tmp_path / "a", count=41)
    with pytest.raises(plastr.ExperimentError, match="built-in suite"):
        study.run_study(tmp_path / "a", suite="walls/")
    with pytest.raises(plastr.InvalidTypeError, match="spec must be"):
        study.run_study(tmp_path / "a", spec="vertical")
    assert not (tmp_path / "a").exists()
    assert main(["study", "--out", str(tmp_path / "b"), "--surface", "vertical", "--world-family", "1"]) == 2
    assert "not both" in capsys.readouterr().err and not (tmp_path / "b").exists()
