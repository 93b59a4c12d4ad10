import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import plastr
from plastr import InvalidTypeError, InvalidValueError


@pytest.fixture(scope="module")
def sim():
    return plastr.Simulator(plastr.scenarios.builtin(3, "margin"))


def inside(sweep, work_area):
    x0, y0, x1, y1 = work_area
    return all(x0 <= x <= x1 and y0 <= y <= y1 for x, y in (sweep.start, sweep.goal))


FAST = dict(max_iterations=3)
#: a short elite search ('plastr')
QUICK = dict(samples=16, children=8, iterations=2)


def fast(name):
    """Short settings for a planner by name: the elite search's or PI²'s."""
    if name == "plastr" or name.startswith("plastr-no-"):
        return QUICK
    return FAST if name.startswith("plastr-") else {}


@pytest.mark.parametrize("name", list(plastr.PLANNERS) + ["plastr-no-suggested-no-refine"])
def test_every_planner_plans_inside_without_touching_the_simulator(sim, name):
    p = plastr.planner(name, **fast(name))
    assert p.name == name
    before, buf, count = sim.elevation, sim.buffer, sim.sweep_count
    s = p.plan(sim)
    assert isinstance(s, plastr.Sweep)
    assert inside(s, sim.work_area) and s.length >= 0.003
    np.testing.assert_array_equal(sim.elevation, before)
    np.testing.assert_array_equal(sim.buffer, buf)
    assert sim.sweep_count == count


def test_table_ii_presets():
    g, s, r = (plastr.planner(n) for n in ("plastr-greedy", "plastr-strips", "plastr-random"))
    assert (g.init, g.horizon, s.init, s.horizon, r.init, r.horizon) == ("strips", 1, "strips", 5, "random", 5)
    for p in (g, s, r):
        assert (p.samples, p.sigma, p.beta_v, p.beta_d) == (25, 0.1, 2.0, 2.0)
    assert plastr.Pi2().name == "plastr-random"


def test_same_seed_same_plan_for_any_thread_count(sim):
    plans = []
    for threads in (1, 2, 3):
        p = plastr.Pi2(seed=5, threads=threads, **FAST)
        plans.append((p.plan(sim), p.last_plan.costs, [h.as_tuple() for h in p.last_plan.horizon]))
    assert plans[0] == plans[1] == plans[2]
    other = plastr.Pi2(seed=6, threads=2, **FAST).plan(sim)
    assert other != plans[0][0]


def test_threads_from_the_environment(sim):
    code = (
        "import plastr; p = plastr.Pi2(max_iterations=2);"
        "print(p.threads, p.plan(plastr.Simulator(plastr.scenarios.builtin(3, 'margin'))).as_tuple())"
    )
    env = dict(os.environ)
    outs = []
    for n in ("1", "2"):
        env["PLASTR_THREADS"] = n
        r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
        assert r.returncode == 0, r.stderr
        threads, plan = r.stdout.split(" ", 1)
        assert threads == n
        outs.append(plan)
    assert outs[0] == outs[1]
    env["PLASTR_THREADS"] = "many"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert r.returncode != 0 and "PLASTR_THREADS must be a positive integer" in r.stderr


def test_last_plan_reports_horizon_iterations_and_costs(sim):
    p = plastr.Pi2(max_iterations=6)
    assert p.last_plan is None
    p.plan(sim)
    r = p.last_plan
    assert len(r.horizon) == 5 and r.iterations == len(r.costs) <= 6
    assert r.best_cost <= min(r.costs)
    assert all(inside(h, sim.work_area) for h in r.horizon)


def test_the_same_state_gets_the_same_horizon_and_reset_forgets_it(sim):
    # (the shift after an executed sweep is tested in the Rust core)
    s = sim.copy()
    p = plastr.Pi2(init="strips", max_iterations=1)  # one iteration: no update
    p.plan(s)
    first = p.last_plan.horizon
    p2 = plastr.Pi2(init="strips", max_iterations=1)
    p2.plan(s)
    assert [h.as_tuple() for h in p2.last_plan.horizon] == [h.as_tuple() for h in first]
    assert p.last_plan.iterations == 1
    p.reset()
    assert p.last_plan is None


def test_baselines_follow_their_definitions():
    emap = plastr.ElevationMap(np.full((100, 200), 0.004), 0.005)
    data = emap.data
    data[40, 60] = 0.03  # peak at (0.3025, 0.2025)
    data[40, 120] = 0.0  # pit at (0.6025, 0.2025)
    sim = plastr.Simulator(plastr.Scene(plastr.ElevationMap(data, 0.005), (0.1, 0.1, 0.9, 0.4), nu=0.0))
    s = plastr.HighToLow().plan(sim)
    assert s.start == pytest.approx((0.2025, 0.2025)) and s.goal == pytest.approx((0.7025, 0.2025))
    s = plastr.HighToLow(extension=5.0).plan(sim)
    assert s.start == pytest.approx((0.1, 0.2025)) and s.goal == pytest.approx((0.9, 0.2025))
    # collect: the 4 cm section holding the peak (x in [0.30, 0.34)), upwards
    st = plastr.Strips().plan(sim)
    assert st.start == pytest.approx((0.32, 0.1)) and st.goal == pytest.approx((0.32, 0.4))
    r = plastr.Random(seed=3)
    assert r.plan(sim) == r.plan(sim) != plastr.Random(seed=4).plan(sim)


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: plastr.Pi2(samples=0), "samples must be at least 1, got 0"),
        (lambda: plastr.Pi2(horizon=0), "horizon must be at least 1, got 0"),
        (lambda: plastr.Pi2(sigma=-0.1), "sigma must lie in"),
        (lambda: plastr.Pi2(beta_v=float("nan")), "beta_v must be finite"),
        (lambda: plastr.Pi2(init="greedy"), "init must be 'random' or 'strips'"),
        (lambda: plastr.Pi2(threads=0), "threads must lie in 1..=1024, got 0"),
        (lambda: plastr.Pi2(seed=-1), r"seed must be an integer in \[0, 2\*\*64\)"),
        (lambda: plastr.planner("plastr-fast"), "unknown planner 'plastr-fast'"),
        (lambda: plastr.Strips(sections=0), "sections must be at least 1, got 0"),
        (lambda: plastr.HighToLow(extension=-1), "extension must be a finite length >= 0"),
        (lambda: plastr.Random(seed=-2), "seed must be an integer"),
    ],
)
def test_bad_planner_parameters(make, match):
    with pytest.raises(InvalidValueError, match=match):
        make()


def test_bad_planner_types():
    with pytest.raises(InvalidTypeError):
        plastr.Random(seed=1.5)
    with pytest.raises(InvalidTypeError):
        plastr.Strips(sections="20")


def test_run_episode(sim):
    scene = plastr.scenarios.builtin(3, "margin")
    seen = []
    ep = plastr.run_episode(scene, plastr.Strips(), actions=6, progress=lambda i, m: seen.append(i))
    assert seen == [1, 2, 3, 4, 5, 6]
    assert len(ep.sweeps) == 6 and len(ep.metrics) == 7 and len(ep.results) == 6
    assert ep.metrics[0].trowel_distance == 0 and ep.trowel_distance == pytest.approx(6 * 0.6)
    assert ep.final.completed_area > ep.metrics[0].completed_area
    assert ep.planner == "strips" and ep.plan_seconds >= 0
    again = plastr.run_episode(scene, plastr.Strips(), actions=6)
    assert [s.as_tuple() for s in again.sweeps] == [s.as_tuple() for s in ep.sweeps]
    with pytest.raises(InvalidValueError):
        plastr.run_episode(scene, plastr.Strips(), actions=-1)
    with pytest.raises(InvalidTypeError):
        plastr.run_episode(scene, object())


def test_episodes_are_reproducible_with_plastr():
    scene = plastr.scenarios.builtin(8, "margin")
    a = plastr.run_episode(scene, plastr.Pi2(seed=1, threads=1, max_iterations=3), actions=3)
    b = plastr.run_episode(scene, plastr.Pi2(seed=1, threads=2, max_iterations=3), actions=3)
    assert [s.as_tuple() for s in a.sweeps] == [s.as_tuple() for s in b.sweeps]
    assert a.final.rmse == b.final.rmse


def test_ctrl_c_stops_a_long_plan(sim):
    p = plastr.Pi2(max_iterations=100000, patience=100000, samples=50, threads=2)
    timer = threading.Timer(0.3, lambda: signal.raise_signal(signal.SIGINT))
    timer.start()
    t = time.perf_counter()
    with pytest.raises(KeyboardInterrupt):
        p.plan(sim)
    assert time.perf_counter() - t < 5.0
    timer.join()


def test_sweep_class():
    s = plastr.Sweep((0.1, 0.2), (0.4, 0.6))
    assert s.length == pytest.approx(0.5) and s.as_tuple() == (0.1, 0.2, 0.4, 0.6)
    import pickle

    assert pickle.loads(pickle.dumps(s)) == s
    with pytest.raises(InvalidValueError):
        plastr.Sweep((np.nan, 0.0), (0.0, 0.0))


def test_presets_and_defaults_come_from_the_core():
    assert plastr.PLASTR_PRESETS == ["greedy", "strips", "random"]
    for preset in plastr.PLASTR_PRESETS:
        p = plastr.planner(f"plastr-{preset}", threads=1)
        assert p.name == f"plastr-{preset}" == plastr.Pi2(preset=preset, threads=1).name
    default = plastr.Pi2(threads=1)
    assert (default.name, default.init, default.horizon, default.samples) == ("plastr-random", "random", 5, 25)
    # a preset sets init and horizon unless they are given
    p = plastr.Pi2(preset="greedy", horizon=3, threads=1)
    assert (p.init, p.horizon, p.name) == ("strips", 3, "plastr-strips")
    with pytest.raises(InvalidValueError, match="unknown PLASTR preset 'fast'"):
        plastr.Pi2(preset="fast")
    assert (plastr.Strips().sections, plastr.HighToLow().extension, plastr.Random().seed) == (20, 0.1, 0)


def test_baselines_pickle_and_keep_their_parameters(sim):
    import pickle

    for p in (plastr.Random(seed=5), plastr.HighToLow(extension=0.2), plastr.Strips(sections=7)):
        q = pickle.loads(pickle.dumps(p))
        assert type(q) is type(p) and repr(q) == repr(p) and q.name == p.name
        assert q.plan(sim) == p.plan(sim)


def test_plastr_is_the_elite_search_and_names_its_ablations():
    p = plastr.planner("plastr")
    assert isinstance(p, plastr.Elites) and p.name == "plastr" and p.off == [] and p.horizon == 1
    assert plastr.ELITE_MECHANISMS == [
        "suggested",
        "keep_elites",
        "anneal",
        "refine",
        "conserve",
        "free_fill",
        "free_surplus",
    ]
    q = plastr.planner("plastr-no-keep-elites-no-refine", threads=1)
    assert q.off == ["keep_elites", "refine"] and q.name == "plastr-no-keep-elites-no-refine"
    assert plastr.Elites(off=["refine", "keep_elites"]).name == q.name
    assert plastr.is_planner("plastr-no-anneal") and not plastr.is_planner("plastr-no-magic")
    assert not plastr.is_planner(["plastr"]) and not plastr.is_planner(None)
    assert "Elites(horizon=1" in repr(p) and "plastr" in plastr.PLANNERS


def test_plastr_same_seed_same_plan_for_any_thread_count_over_an_episode():
    scene = plastr.scenarios.builtin(5, "margin")
    runs = [plastr.run_episode(scene, plastr.Elites(seed=3, threads=t, **QUICK), actions=4) for t in (1, 2, 3)]
    plans = [[s.as_tuple() for s in r.sweeps] for r in runs]
    assert plans[0] == plans[1] == plans[2]
    other = plastr.run_episode(scene, plastr.Elites(seed=4, threads=2, **QUICK), actions=4)
    assert [s.as_tuple() for s in other.sweeps] != plans[0]


def test_plastr_threads_from_the_environment(sim):
    code = (
        "import plastr; p = plastr.planner('plastr', iterations=2);"
        "print(p.threads, p.plan(plastr.Simulator(plastr.scenarios.builtin(3, 'margin'))).as_tuple())"
    )
    env = dict(os.environ)
    outs = []
    for n in ("1", "3"):
        env["PLASTR_THREADS"] = n
        r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
        assert r.returncode == 0, r.stderr
        threads, plan = r.stdout.split(" ", 1)
        assert threads == n
        outs.append(plan)
    assert outs[0] == outs[1]


def test_plastr_reports_its_search_and_beats_greedy_on_the_same_cost(sim):
    p = plastr.planner("plastr", threads=2)
    assert p.last_plan is None
    p.plan(sim)
    r = p.last_plan
    assert len(r.horizon) == 1 and r.iterations == len(r.costs)
    assert all(b <= a for a, b in zip(r.costs, r.costs[1:])) and r.best_cost == r.costs[-1]
    g = plastr.planner("plastr-greedy", threads=2)
    g.plan(sim)
    assert r.best_cost < g.last_plan.best_cost  # one sweep ahead, the same cost
    p.reset()
    assert p.last_plan is None


def test_ctrl_c_stops_a_long_plastr_plan(sim):
    p = plastr.Elites(iterations=10**6, children=64, threads=2)
    timer = threading.Timer(0.3, lambda: signal.raise_signal(signal.SIGINT))
    timer.start()
    t = time.perf_counter()
    with pytest.raises(KeyboardInterrupt):
        p.plan(sim)
    assert time.perf_counter() - t < 5.0
    timer.join()


@pytest.mark.parametrize(
    "make, error, match",
    [
        (lambda: plastr.Elites(samples=0), InvalidValueError, "samples must be at least 1, got 0"),
        (lambda: plastr.Elites(elites=0), InvalidValueError, "elites must be at least 1, got 0"),
        (lambda: plastr.Elites(horizon=0), InvalidValueError, "horizon must be at least 1, got 0"),
        (lambda: plastr.Elites(anneal=1.5), InvalidValueError, "anneal must lie in"),
        (lambda: plastr.Elites(sigma=float("inf")), InvalidValueError, "sigma must be finite"),
        (lambda: plastr.Elites(iterations=-1), InvalidValueError, "iterations must be a non-negative int"),
        (lambda: plastr.Elites(threads=0), InvalidValueError, "threads must lie in 1..=1024, got 0"),
        (lambda: plastr.Elites(off=["magic"]), InvalidValueError, "unknown mechanism 'magic'"),
        (lambda: plastr.planner("plastr-no-magic"), InvalidValueError, "unknown mechanism 'magic'"),
        (lambda: plastr.Elites(off="refine"), InvalidTypeError, "off must be a sequence of names"),
        (lambda: plastr.Elites(samples=2.5), InvalidTypeError, "samples"),
    ],
)
def test_bad_plastr_parameters(make, error, match):
    with pytest.raises(error, match=match):
        make()


def test_pi2_and_elites_show_and_expose_every_setting():
    p = plastr.Pi2(threads=1, tolerance=0.01, patience=4, max_iterations=7, sensitivity=5.0, sections=9)
    assert repr(p) == (
        "Pi2(init='random', horizon=5, samples=25, sigma=0.1, beta_v=2.0, beta_d=2.0, seed=0, "
        "tolerance=0.01, patience=4, max_iterations=7, sensitivity=5.0, sections=9, threads=1)"
    )
    assert (p.tolerance, p.patience, p.max_iterations, p.sensitivity, p.sections) == (0.01, 4, 7, 5.0, 9)
    e = plastr.Elites(threads=1, off=["refine"], children=5)
    assert repr(e) == (
        "Elites(horizon=1, samples=64, children=5, elites=4, iterations=12, sigma=0.05, anneal=0.75, "
        "beta_v=2.0, beta_d=2.0, finish_tolerance=0.0, finish_sigma=0.0, draws=2, seed=0, threads=1, off=['refine'])"
    )
    assert (e.samples, e.children, e.elites, e.iterations, e.sigma, e.anneal) == (64, 5, 4, 12, 0.05, 0.75)
    # the repr is the constructor call that makes the same planner
    assert repr(eval(repr(e), {"Elites": plastr.Elites})) == repr(e)
    assert repr(eval(repr(p), {"Pi2": plastr.Pi2})) == repr(p)
    assert isinstance(p, plastr.planners.SamplingPlanner) and isinstance(e, plastr.planners.SamplingPlanner)


def test_the_core_parses_planner_names_once():
    PlannerName = plastr.planners.PlannerName
    assert list(plastr.PLANNERS) == plastr._core.PLANNER_NAMES
    assert list(plastr.PLANNERS)[-1] == "plastr" and len(plastr.PLANNERS) == 7
    kinds = {
        n: (PlannerName(n).is_plastr, PlannerName(n).takes_seed, PlannerName(n).takes_threads) for n in plastr.PLANNERS
    }
    assert kinds["random"] == (False, True, False) and kinds["strips"] == (False, False, False)
    assert kinds["plastr-greedy"] == kinds["plastr"] == (True, True, True)
    assert PlannerName("plastr-no-refine") == PlannerName("plastr-no-refine") != PlannerName("plastr")
    with pytest.raises(InvalidValueError, match="unknown planner 'plastr-fast'; known: random, high-to-low"):
        PlannerName("plastr-fast")
    # seed and threads go where they are taken; the experiment driver makes its planners so
    from plastr.experiments.driver import make_planner

    assert make_planner("strips", 5, 2).name == "strips"
    p = make_planner("plastr-greedy", 5, 2)
    assert (p.seed, p.threads, p.horizon) == (5, 2, 1)
    assert plastr.planner("random", seed=9).seed == 9
    assert plastr.planner("strips", sections=4).sections == 4
    with pytest.raises(InvalidValueError, match="preset is set by the planner name 'plastr-greedy'"):
        plastr.planner("plastr-greedy", preset="random")
    with pytest.raises(InvalidTypeError, match="name must be text"):
        plastr.planner(3)


class _Unaware:
    """A planner that never says the wall is finished (as before item 7)."""

    def __init__(self, inner):
        self.inner, self.name = inner, inner.name

    def plan(self, sim):
        return self.inner.plan(sim)

    def reset(self):
        self.inner.reset()


#: paper wall 0 (the demo's) is finished by plastr in 5 sweeps
FINISHED_ACTIONS = 8


def test_plastr_ends_the_episode_on_a_finished_wall():
    scene = plastr.scenarios.builtin(0, "paper")
    ep = plastr.run_episode(scene, plastr.planner("plastr", threads=2), actions=FINISHED_ACTIONS)
    assert ep.actions_used < FINISHED_ACTIONS and len(ep.sweeps) == ep.actions_used
    assert ep.final.rmse == 0.0 and len(ep.metrics) == FINISHED_ACTIONS + 1
    done = ep.metrics[ep.actions_used].as_dict()
    assert [m.as_dict() for m in ep.metrics[ep.actions_used :]] == [done] * (FINISHED_ACTIONS + 1 - ep.actions_used)
    # the same planner that cannot say so: the same sweeps up to there, then idle ones
    old = plastr.run_episode(scene, _Unaware(plastr.planner("plastr", threads=2)), actions=FINISHED_ACTIONS)
    assert old.actions_used == FINISHED_ACTIONS
    assert old.sweeps[: ep.actions_used] == ep.sweeps
    assert [m.as_dict() for m in old.metrics[: ep.actions_used + 1]] == [
        m.as_dict() for m in ep.metrics[: ep.actions_used + 1]
    ]
    assert old.trowel_distance > ep.trowel_distance
    assert all(s.length < 0.01 for s in old.sweeps[ep.actions_used :])
    # the paper's planner and the baselines keep to the fixed number of actions
    sim = plastr.Simulator(scene)
    for s in ep.sweeps:
        sim.sweep(s.start, s.goal)
    assert plastr.planner("plastr").finished(sim) and not plastr.planner("plastr-greedy").finished(sim)
    assert not plastr.planner("plastr").finished(plastr.Simulator(scene))
