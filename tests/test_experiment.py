"""plastr experiment: end to end, resume after a kill, executors, reports, bad arguments."""

import csv
import json
import pathlib
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import plastr
from plastr.cli import main
from plastr.experiments.driver import load_records, load_scene, parse_seeds, resolve_scenarios, run_experiment
from plastr.experiments.records import Record

#: the tests sharing the `small` experiment run on one worker (scripts/test.sh: --dist loadgroup).
#: Not the module's mark: a test's groups are joined into one name (pytest-xdist), and the
#: Ray test's must be "ray" alone to share the worker and the cluster of tests/test_wall.py's.
shares_small = pytest.mark.xdist_group("experiment")

SMALL = ["--count", "2", "--planners", "random,strips,plastr-greedy", "--actions", "3", "--quiet"]
PNG = b"\x89PNG\r\n\x1a\n"


def deterministic(records):
    """A record without what depends on the machine (timing, threads)."""
    return [{k: v for k, v in r.items() if k not in ("plan_seconds", "threads")} for r in records]


def jsonl(out):
    return [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    out = tmp_path_factory.mktemp("small")
    assert main(["experiment", *SMALL, "--workers", "1", "--out", str(out)]) == 0
    return out


@shares_small
def test_cli_writes_every_file(small, capsys):
    names = sorted(p.name for p in small.iterdir())
    assert names == [
        "convergence.png",
        "episodes.jsonl",
        "experiment.json",
        "progress-plastr-greedy.png",
        "progress-random.png",
        "progress-strips.png",
        "results.csv",
        "table.md",
    ]
    for png in small.glob("*.png"):
        assert png.read_bytes()[:8] == PNG and png.stat().st_size > 10_000
    recs = jsonl(small)
    assert len(recs) == 6
    assert {(r["scenario"], r["planner"]) for r in recs} == {
        (s, p) for s in ("paper-00", "paper-01") for p in ("random", "strips", "plastr-greedy")
    }
    for r in recs:
        assert len(r["true_metrics"]) == 4 and len(r["sweeps"]) == 3 and r["seed"] == 0
        assert r["true_metrics"][-1]["trowel_distance"] == pytest.approx(r["trowel_distance"])


@shares_small
def test_table_and_csv_agree_with_the_episodes(small):
    recs = jsonl(small)
    with open(small / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    # the sim world's episodes have no measurements: their columns are the true metrics', named so
    assert list(rows[0]) == [
        "scenario",
        "planner",
        "seed",
        "actions",
        "true_completed_area",
        "true_v_norm",
        "true_rmse_mm",
        "true_trowel_distance_m",
        "plan_seconds",
    ]
    by_key = {(r["scenario"], r["planner"], r["seed"]): r for r in recs}
    assert len(rows) == len(by_key) == 6
    for row in rows:
        r = by_key[(row["scenario"], row["planner"], int(row["seed"]))]
        final = r["true_metrics"][-1]
        assert float(row["true_completed_area"]) == final["completed_area"]
        assert float(row["true_v_norm"]) == final["v_norm"]
        assert float(row["true_rmse_mm"]) == pytest.approx(final["rmse"] * 1e3, rel=1e-15)
        assert float(row["true_trowel_distance_m"]) == r["trowel_distance"]
    table = {
        line.split("|")[1].strip(): line.split("|")[2:-1] for line in (small / "table.md").read_text().splitlines()[2:]
    }
    assert list(table) == ["random", "strips", "plastr-greedy"]
    for planner, cells in table.items():
        finals = np.array(
            [
                [
                    r["true_metrics"][-1]["completed_area"],
                    r["true_metrics"][-1]["v_norm"],
                    r["true_metrics"][-1]["rmse"] * 1e3,
                    r["trowel_distance"],
                ]
                for r in recs
                if r["planner"] == planner
            ]
        )
        for j, cell in enumerate(cells[:4]):
            mean, std = (float(v) for v in cell.split("±"))
            assert mean == pytest.approx(finals[:, j].mean(), abs=5e-4)
            assert std == pytest.approx(finals[:, j].std(), abs=5e-4)
        assert int(cells[4]) == 2


@shares_small
def test_a_record_replays_exactly_in_the_simulator(small):
    for r in jsonl(small):
        sim = plastr.Simulator(plastr.scenarios.builtin(int(r["scenario"].split("-")[1]), "paper"))
        assert sim.metrics().as_dict() == r["true_metrics"][0]
        for s, m in zip(r["sweeps"], r["true_metrics"][1:]):
            sim.sweep(s[:2], s[2:])
            assert sim.metrics().as_dict() == m


@shares_small
def test_rerun_skips_finished_episodes_and_extends(small, tmp_path):
    before = jsonl(small)
    exp = run_experiment(
        small, count=2, planners="random,strips,plastr-greedy", actions=3, progress=False, pictures=False
    )
    assert exp.ran == 0 and jsonl(small) == before
    # more seeds: only the new episodes run, appended
    out = tmp_path / "grow"
    run_experiment(out, count=1, planners="random", actions=2, seeds="0", progress=False, pictures=False)
    exp = run_experiment(out, count=1, planners="random", actions=2, seeds="0-2", progress=False, pictures=False)
    assert exp.ran == 2 and sorted(r["seed"] for r in jsonl(out)) == [0, 1, 2]  # completion order
    assert len({tuple(map(tuple, r["sweeps"])) for r in jsonl(out)}) == 3, "seeds give different episodes"


@pytest.mark.slow
def test_resume_after_sigkill_loses_and_duplicates_nothing(tmp_path):
    # PLASTR 'greedy' episodes take about half a second each: time to kill mid-run
    args = [
        "experiment",
        "--count",
        "3",
        "--planners",
        "plastr-greedy,strips",
        "--actions",
        "2",
        "--workers",
        "1",
        "--quiet",
        "--no-pictures",
    ]
    killed = tmp_path / "killed"
    proc = subprocess.Popen(
        [sys.executable, "-m", "plastr.cli", *args, "--out", str(killed)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    log = killed / "episodes.jsonl"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and (not log.exists() or log.read_text().count("\n") < 2):
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    done = log.read_text().count("\n")
    assert 2 <= done < 6, "killed mid-run"
    with open(log, "a") as f:  # as if killed in the middle of writing a line
        f.write('{"scenario": "paper-02", "planner": "str')
    assert not (killed / "results.csv").exists()
    assert main([*args, "--out", str(killed)]) == 0
    resumed = jsonl(killed)
    keys = [(r["scenario"], r["planner"], r["seed"]) for r in resumed]
    assert len(keys) == len(set(keys)) == 6
    clean = tmp_path / "clean"
    assert main([*args, "--out", str(clean)]) == 0
    order = sorted
    assert order(deterministic(resumed), key=str) == order(deterministic(jsonl(clean)), key=str)
    assert (killed / "results.csv").read_text().count("\n") == 7


def _children(pid):
    """The live processes whose parent is ``pid`` (from /proc; zombies are gone)."""
    found = []
    for stat in pathlib.Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid and fields[0] != "Z":
            found.append(int(stat.parent.name))
    return found


def _alive(pid):
    try:
        state = pathlib.Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads the process table from /proc")
def test_a_killed_experiment_leaves_no_process_running(tmp_path):
    # the run: 2 workers, random, strips and PLASTR 'greedy', killed with SIGKILL
    args = ["experiment", "--count", "20", "--planners", "random,strips,plastr-greedy", "--workers", "2"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "plastr.cli", *args, "--quiet", "--no-pictures", "--out", str(tmp_path / "run")],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 60
    children = []
    # both workers and multiprocessing's resource tracker
    while time.monotonic() < deadline and len(children) < 3 and proc.poll() is None:
        children = _children(proc.pid)
        time.sleep(0.05)
    assert len(children) >= 3 and proc.poll() is None, children
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline and any(_alive(c) for c in children):
        time.sleep(0.05)
    assert not [c for c in children if _alive(c)], "workers outlived their killed parent"


#: a record line as the first experiment driver wrote it (no world, model, loop, actions_used)
A_RECORD = json.dumps(
    {
        "scenario": "a",
        "source": "paper:0",
        "planner": "p",
        "seed": 0,
        "planner_seed": 1,
        "actions": 1,
        "metrics": [{"completed_area": 0.0, "v_norm": 1.0, "rmse": 0.001, "trowel_distance": 0.0}],
        "sweeps": [],
        "trowel_distance": 0.0,
        "plan_seconds": 0.0,
        "threads": 1,
        "plastr": "0.1.0",
    }
)


def test_a_torn_last_line_is_dropped(tmp_path):
    (tmp_path / "episodes.jsonl").write_text(A_RECORD + '\n{"sce')
    assert len(load_records(tmp_path)) == 1
    assert (tmp_path / "episodes.jsonl").read_text().endswith("}\n")
    (tmp_path / "episodes.jsonl").write_text("garbage\n" + A_RECORD + "\n")
    with pytest.raises(plastr.ExperimentError, match="line 1"):
        load_records(tmp_path)


@shares_small
def test_results_do_not_depend_on_the_worker_count(small, tmp_path):
    # the first wall's three episodes on two processes, against `small`'s in this one
    out = tmp_path / "two"
    run_experiment(
        out, count=1, planners="random,strips,plastr-greedy", actions=3, workers=2, progress=False, pictures=False
    )
    key = lambda r: (r["scenario"], r["planner"], r["seed"])  # noqa: E731 - completion order differs
    here = [r for r in jsonl(small) if r["scenario"] == "paper-00"]
    assert len(here) == 3
    assert sorted(deterministic(jsonl(out)), key=key) == sorted(deterministic(here), key=key)
    assert (out / "results.csv").read_text().splitlines()[1:] != []


@pytest.mark.xdist_group("ray")
def test_ray_executor_gives_the_same_results(tmp_path, ray_cluster):
    # the first wall's three episodes, here (all cores) and on Ray (one task each, one thread each)
    runs = dict(count=1, planners="random,strips,plastr-greedy", actions=2, progress=False, pictures=False)
    run_experiment(tmp_path / "here", workers=1, **runs)
    run_experiment(tmp_path / "ray", executor="ray", **runs)
    key = lambda r: (r["scenario"], r["planner"], r["seed"])  # noqa: E731
    here, on_ray = jsonl(tmp_path / "here"), jsonl(tmp_path / "ray")
    assert len(here) == 3 and sorted(deterministic(on_ray), key=key) == sorted(deterministic(here), key=key)


def test_scenario_folders(tmp_path):
    folder = tmp_path / "walls"
    folder.mkdir()
    for i in (3, 1):
        plastr.scenarios.builtin(i, "margin").save(folder / f"wall{i}.npz")
    exp = run_experiment(tmp_path / "out", folder, planners="strips", actions=2, progress=False, pictures=True)
    assert [r.scenario for r in exp.records] == ["wall1", "wall3"]
    ref = run_experiment(tmp_path / "ref", ["margin-1"], planners="strips", actions=2, progress=False, pictures=False)
    assert exp.records[0].metrics == ref.records[0].metrics
    assert (tmp_path / "out" / "progress-strips.png").read_bytes()[:8] == PNG


@pytest.mark.parametrize(
    "setup, extra, message",
    [
        (None, ["--planners", "strips,fast"], "unknown planner 'fast'"),
        ("empty", [], "no scenario .npz files"),
        ("corrupt", [], "bad scenario"),
        (None, ["--scenarios", "/no/such/folder"], "is neither"),
        (None, ["--seeds", "1,x"], "seeds must look like"),
        (None, ["--count", "99"], "exceeds the 52 walls of the paper suite"),
        (None, ["--actions", "0"], "must be at least 1"),
        (None, ["--workers", "two"], "expected a whole number"),
    ],
)
def test_bad_arguments_give_one_line_and_write_nothing(tmp_path, capsys, setup, extra, message):
    folder = tmp_path / "walls"
    if setup:
        folder.mkdir()
        if setup == "corrupt":
            plastr.scenarios.builtin(0, "margin").save(folder / "good.npz")
            (folder / "bad.npz").write_bytes(b"not a zip file")
        extra = ["--scenarios", str(folder)]
    out = tmp_path / "out"
    try:
        code = main(["experiment", "--actions", "1", *extra, "--out", str(out), "--quiet"])
    except SystemExit as e:
        code = e.code
    err = capsys.readouterr().err
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and message in err, err
    assert not out.exists()


@shares_small
def test_a_folder_of_another_experiment_is_refused(small, capsys):
    before = (small / "episodes.jsonl").read_bytes()
    assert main(["experiment", *SMALL[:-3], "--actions", "5", "--out", str(small), "--quiet"]) == 2
    assert "3 actions per episode, not 5" in capsys.readouterr().err
    assert (small / "episodes.jsonl").read_bytes() == before


def test_suites_name_their_walls_and_do_not_mix(tmp_path):
    out = tmp_path / "margin"
    exp = run_experiment(out, "margin", count=1, planners="strips", actions=1, progress=False, pictures=False)
    assert [(r.scenario, r.source) for r in exp.records] == [("margin-00", "margin:0")]
    before = (out / "episodes.jsonl").read_bytes()
    with pytest.raises(plastr.ExperimentError, match="would mix the margin and paper suites"):
        run_experiment(out, "paper", count=1, planners="strips", actions=1, progress=False, pictures=False)
    with pytest.raises(plastr.ExperimentError, match="would mix"):
        run_experiment(out, ["margin-1", "paper-1"], planners="strips", actions=1, progress=False, pictures=False)
    assert (out / "episodes.jsonl").read_bytes() == before
    # 'builtin' is the default suite, the paper's; names may say either suite
    assert (
        resolve_scenarios("builtin", count=2)
        == resolve_scenarios(count=2)
        == [("paper-00", "paper:0"), ("paper-01", "paper:1")]
    )
    assert resolve_scenarios(["margin-3", "paper-07", "builtin-2"]) == [
        ("margin-03", "margin:3"),
        ("paper-07", "paper:7"),
        ("paper-02", "paper:2"),
    ]
    with pytest.raises(plastr.ExperimentError, match="the margin suite has 52 walls"):
        resolve_scenarios(["margin-52"])
    # records written before the suites were split name 'builtin:<i>': margin walls
    np.testing.assert_array_equal(
        load_scene("builtin:3").elevation_map.data, plastr.scenarios.builtin(3, "margin").elevation_map.data
    )


def test_parse_seeds():
    assert parse_seeds("0") == [0]
    assert parse_seeds("3,0-2,1") == [3, 0, 1, 2]
    assert parse_seeds(7) == [7]
    assert parse_seeds([2, 5]) == [2, 5]
    for bad in ("", "a", "1-", "-1", "1,,2"):
        with pytest.raises(plastr.ExperimentError):
            parse_seeds(bad)
    with pytest.raises(TypeError):
        parse_seeds([1.5])


def test_a_namesake_scenario_is_not_taken_for_a_finished_one(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    plastr.scenarios.builtin(1, "margin").save(a / "wall.npz")
    plastr.scenarios.builtin(3, "margin").save(b / "wall.npz")
    out = tmp_path / "out"
    run_experiment(out, a, planners="strips", actions=1, progress=False, pictures=False)
    with pytest.raises(plastr.ExperimentError, match="holds an episode"):
        run_experiment(out, b, planners="strips", actions=1, progress=False, pictures=False)


@shares_small
def test_the_convergence_figure_draws_rmse_0_and_each_planners_whole_distance(small):
    import copy

    from plastr.experiments import report

    strips = [r for r in jsonl(small) if r["planner"] == "strips"]
    assert len(strips) == 2 and all(len(r["true_metrics"]) == 4 for r in strips)
    # "done": its first episode finished the wall (RMSE 0) after two actions and stopped
    done = copy.deepcopy(strips)
    for r in done:
        r["planner"] = "done"
    done[0]["true_metrics"] = done[0]["true_metrics"][:3]
    done[0]["trowel_distance"] = done[0]["true_metrics"][-1]["trowel_distance"]
    done[0]["true_metrics"][-1]["rmse"] = 0.0
    done[1]["true_metrics"][-1]["rmse"] = 0.0
    typed = [Record.from_json(r) for r in strips + done]
    fig = report._convergence(typed, ["strips", "done"])
    ax = fig.axes[0]
    assert ax.get_yscale() == "symlog" and ax.get_ylim()[0] <= 0
    lines = {line.get_label().split()[0]: line for line in ax.get_lines()}
    for name, rs in (("strips", strips), ("done", done)):
        x = lines[name].get_xdata()
        # the whole distance: to the mean final distance, the short episode held at its end
        assert len(x) == 4 and x[-1] == pytest.approx(np.mean([r["trowel_distance"] for r in rs]))
        assert ax.get_xlim()[1] >= x[-1]
    assert lines["done"].get_ydata()[-1] == 0
    # 0 is drawn inside the axes, not sent off a log axis
    px = ax.transData.transform((lines["done"].get_xdata()[-1], 0.0))
    box = ax.bbox
    assert np.isfinite(px).all() and box.x0 <= px[0] <= box.x1 and box.y0 - 0.5 <= px[1] <= box.y1
    assert report.convergence_figure(typed)[:8] == PNG
