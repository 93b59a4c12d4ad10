import subprocess
import sys

import pytest

from plastr.cli import main


def rows(out):
    return [line.split("|") for line in out.splitlines() if line.strip()[:1].isdigit() and "|" in line]


def test_demo_compares_strips_and_plastr_and_writes_a_report(capsys, tmp_path):
    report = tmp_path / "report"
    assert main(["demo", "--actions", "2", "--out", str(report)]) == 0
    out = capsys.readouterr().out
    assert "strips" in out and "| plastr |" in out and "| Method |" in out
    assert sorted(p.name for p in report.iterdir()) == [
        "convergence.png",
        "episodes.jsonl",
        "experiment.json",
        "progress-plastr.png",
        "progress-strips.png",
        "results.csv",
        "table.md",
    ]
    # a second demo in the same folder starts afresh, with other settings too
    assert main(["demo", "--actions", "2", "--planners", "random", "--out", str(report), "--no-pictures"]) == 0
    assert not list(report.glob("*.png"))
    assert (report / "episodes.jsonl").read_text().count("\n") == 1
    table = rows(out)
    assert [int(r[0]) for r in table] == [0, 1, 2]
    first, last = table[0], table[-1]
    for col in (1, 2):  # each planner: completed area up, RMSE down
        c0, c1 = float(first[col].split()[0]), float(last[col].split()[0])
        e0, e1 = float(first[col].split()[2]), float(last[col].split()[2])
        assert c1 > c0 and e1 < e0


def test_demo_runs_on_either_suite(capsys, tmp_path):
    for suite, wall in (("margin", "margin-00"), ("paper", "paper-00")):
        out = tmp_path / suite
        assert (
            main(
                ["demo", "--suite", suite, "--actions", "1", "--planners", "strips", "--out", str(out), "--no-pictures"]
            )
            == 0
        )
        assert f"{suite} wall 0" in capsys.readouterr().out
        assert f'"scenario": "{wall}"' in (out / "episodes.jsonl").read_text()
    with pytest.raises(SystemExit) as e:
        main(["demo", "--suite", "builtin", "--out", str(tmp_path / "x")])
    assert e.value.code == 2 and "invalid choice: 'builtin'" in capsys.readouterr().err


def test_demo_bad_arguments(capsys, tmp_path):
    out = ["--out", str(tmp_path / "x")]
    assert main(["demo", "--planners", "strips,fast", *out]) == 2
    assert main(["demo", "--planners", ",", *out]) == 2
    for bad in (["demo", "--actions", "0"], ["demo", "--scenario", "99"]):
        with pytest.raises(SystemExit) as e:
            main(bad + out)
        assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 4 and "unknown planner 'fast'" in err[0] and "outside 0..51" in err[3], err
    assert not (tmp_path / "x").exists()


def test_console_script_runs(tmp_path):
    # the entry point, in a process of its own (the report's pictures: the demo's test above)
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "plastr.cli",
            "demo",
            "--actions",
            "1",
            "--planners",
            "random,strips",
            "--no-pictures",
            "--out",
            str(tmp_path / "demo"),
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0 and "random" in r.stdout and "strips" in r.stdout


def test_demo_help_names_the_planners_it_runs(capsys):
    with pytest.raises(SystemExit):
        main(["demo", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert "with the planners strips and plastr" in out and "PLASTR" not in out


@pytest.mark.parametrize("flag", ["--version", "-V"])
def test_version_prints_the_version(flag, capsys):
    import plastr

    with pytest.raises(SystemExit) as e:
        main([flag])
    assert e.value.code == 0
    assert capsys.readouterr().out == f"plastr {plastr.__version__}\n"


def test_demo_checks_its_arguments_before_printing_anything(capsys, tmp_path):
    afile = tmp_path / "afile"
    afile.write_text("not a folder")
    out = ["--out", str(tmp_path / "x")]
    for bad in (["--planners", "strips,fast", *out], ["--planners", ",", *out], ["--out", str(afile)]):
        assert main(["demo", *bad]) == 2
        got = capsys.readouterr()
        assert got.out == "" and "plastr demo: error:" in got.err, (bad, got)
    for bad in (["--actions", "0", *out], ["--scenario", "99", *out], ["--suite", "builtin", *out]):
        with pytest.raises(SystemExit) as e:
            main(["demo", *bad])
        got = capsys.readouterr()
        assert e.value.code == 2 and got.out == "" and "error:" in got.err, (bad, got)
    assert afile.read_text() == "not a folder" and not (tmp_path / "x").exists()
