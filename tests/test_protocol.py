"""The paper's real-world protocol (plastr.experiments.protocol): the convergence rule
and the table of records cut where it ends them."""

import dataclasses

import pytest

import plastr
from plastr.experiments import protocol
from plastr.experiments.records import Record, StateMetrics


def metrics(done):
    """Metrics whose completed area after action i is ``done[i]`` (RMSE falling with it)."""
    return tuple(StateMetrics(d, 0.8, 0.004 * (1 - d), 0.5 * i) for i, d in enumerate(done))


def record(planner, done, measured):
    return Record(
        scenario="paper-00",
        source="paper:0",
        planner=planner,
        seed=0,
        planner_seed=0,
        actions=len(done) - 1,
        world="real",
        model=None,
        metrics=metrics(done),
        sweeps=(),
        trowel_distance=0.5 * (len(done) - 1),
        plan_seconds=0.0,
        threads=1,
        plastr=plastr.__version__,
        measured_metrics=None if measured is None else metrics(measured),
    )


def test_a_run_ends_at_the_first_plateau_after_the_minimum():
    # gains 0.03 an action up to action 20, then nothing
    rising = [min(0.03 * i, 0.6) for i in range(41)]
    assert protocol.converged_at(metrics(rising)) == 20 + protocol.WINDOW
    # flat from the start: the minimum, not before
    assert protocol.converged_at(metrics([0.5] * 41)) == protocol.MIN_ACTIONS
    # the plateau is PLATEAU over WINDOW actions, measured: just under it ends the run
    step = (protocol.PLATEAU - 1e-6) / protocol.WINDOW
    assert protocol.converged_at(metrics([0.1 + step * i for i in range(41)])) == protocol.MIN_ACTIONS
    step = (protocol.PLATEAU + 1e-6) / protocol.WINDOW
    assert protocol.converged_at(metrics([0.1 + step * i for i in range(41)])) == protocol.MAX_ACTIONS
    # never converging: the cap, or the run's last action where it is shorter
    assert protocol.converged_at(metrics([0.02 * i for i in range(51)])) == protocol.MAX_ACTIONS
    assert protocol.converged_at(metrics([0.02 * i for i in range(31)])) == 30
    with pytest.raises(plastr.ExperimentError, match="at least 15 actions, the run holds 14"):
        protocol.converged_at(metrics([0.1] * 15))


def test_the_table_cuts_each_record_on_its_measurements_and_stands_beside_the_paper():
    true = [min(0.04 * i, 0.8) for i in range(41)]
    seen = [min(0.03 * i, 0.6) for i in range(41)]  # the camera sees less done, and its plateau decides
    a, b = record("strips", true, seen), record("strips", true, [min(0.03 * i, 0.5) for i in range(41)])
    c = protocol.cut(a)
    assert (c.actions, c.measured, c.true) == (25, a.measured_metrics[25], a.metrics[25])
    assert protocol.cut(b).actions == 17 + protocol.WINDOW
    table = protocol.protocol_table([a, b, dataclasses.replace(a, planner="plastr")])
    rows = {line.split("|")[1].strip(): [x.strip() for x in line.split("|")[2:-1]] for line in table.splitlines()[2:]}
    assert rows["strips"][:3] == ["2", "23.500 ± 2.121", "0.550 ± 0.071"]
    assert rows["strips"][-4:] == ["0.693 ± 0.038", "0.734 ± 0.066", "2.148 ± 0.113", "10.049 ± 0.650"]
    assert rows["plastr"][-4:] == ["—"] * 4  # the paper has no row of the project's planner
    with pytest.raises(plastr.ExperimentError, match="no camera measurements"):
        protocol.cut(record("strips", true, None))


def test_an_experiment_ended_by_the_rule_is_the_full_run_cut_where_the_rule_ends_it(tmp_path, monkeypatch):
    # a short protocol, so that a small case shows it: 3 actions at the least, 8 at most
    monkeypatch.setattr(protocol, "MIN_ACTIONS", 3)
    monkeypatch.setattr(protocol, "MAX_ACTIONS", 8)
    monkeypatch.setattr(protocol, "WINDOW", 1)
    runs = {
        end: plastr.run_experiment(
            tmp_path / end,
            "paper",
            count=1,
            planners="strips",
            actions=8,
            workers=1,
            world="real",
            progress=False,
            pictures=False,
            end=end,
        ).records[0]
        for end in ("actions", "converged")
    }
    full, ended = runs["actions"], runs["converged"]
    k = protocol.converged_at(full.measured_metrics)
    assert 3 <= k < 8, "the case ends before the cap"
    assert protocol.converged(full.measured_metrics[: k + 1]) and not protocol.converged(full.measured_metrics[:k])
    assert ended.end == "converged" and ended.actions_used == k and ended.sweeps == full.sweeps[:k]
    assert ended.measured_metrics[: k + 1] == full.measured_metrics[: k + 1]
    assert set(ended.measured_metrics[k:]) == {full.measured_metrics[k]}  # padded after the end
    assert protocol.cut(ended) == dataclasses.replace(protocol.cut(full), record=ended)
    assert Record.from_json(ended.to_json()) == ended and "end" not in full.to_json()
    with pytest.raises(plastr.ExperimentError, match="end must be one of"):
        plastr.run_experiment(tmp_path / "x", "paper", count=1, planners="strips", world="real", end="never")
    with pytest.raises(plastr.ExperimentError, match="needs the 'real' world"):
        plastr.run_experiment(tmp_path / "x", "paper", count=1, planners="strips", end="converged")


def test_the_misfit_is_each_rows_distance_from_the_papers_in_its_sds():
    # random and strips as the paper's means, to the third digit, and one the paper has no row of
    at = {"random": 0.573, "strips": 0.693}
    records = [record(name, [d] * 16, [d] * 16) for name, d in at.items()] + [record("plastr", [0.9] * 16, [0.9] * 16)]
    got = protocol.misfit(records)
    assert set(got) == {f"{n} {m}" for n in at for m in protocol.MATCHED}
    assert got["random completed area"] == pytest.approx(0.0, abs=1e-9)
    assert got["strips completed area"] == pytest.approx(0.0, abs=1e-9)
    # V_norm 0.8 in every record; RMSE 0.004·(1 − done) m
    assert got["strips V_norm"] == pytest.approx((0.8 - 0.734) / 0.066)
    assert got["random RMSE"] == pytest.approx((4 * (1 - 0.573) - 2.626) / 0.577)
    assert protocol.row_means(records)["plastr"][:3] == pytest.approx((0.9, 0.8, 0.4))
