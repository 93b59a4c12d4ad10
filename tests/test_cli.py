import subprocess
import sys

import pytest

from plastr.cli import main


def rows(out):
    return [line.split("|") for line in out.splitlines() if line.strip()[:1].isdigit() and "|" in line]


def test_demo_compares_strips_and_plastr(capsys):
    assert main(["demo", "--actions", "4"]) == 0
    out = capsys.readouterr().out
    assert "strips" in out and "plastr-random" in out and "volume ledger" in out
    table = rows(out)
    assert [int(r[0]) for r in table] == [0, 1, 2, 3, 4]
    first, last = table[0], table[-1]
    for col in (1, 2):  # each planner: completed area up, RMSE down
        c0, c1 = float(first[col].split()[0]), float(last[col].split()[0])
        e0, e1 = float(first[col].split()[2]), float(last[col].split()[2])
        assert c1 > c0 and e1 < e0


def test_demo_bad_arguments(capsys):
    assert main(["demo", "--scenario", "99", "--actions", "1"]) == 2
    assert "index 99 is outside" in capsys.readouterr().err
    for bad in (["demo", "--actions", "0"], ["demo", "--planners", "strips,fast"], ["demo", "--planners", ","]):
        with pytest.raises(SystemExit) as e:
            main(bad)
        assert e.value.code == 2


def test_console_script_runs():
    r = subprocess.run([sys.executable, "-m", "plastr.cli", "demo", "--actions", "2", "--planners", "random,strips"],
                       capture_output=True, text=True)
    assert r.returncode == 0 and "random" in r.stdout and "strips" in r.stdout
