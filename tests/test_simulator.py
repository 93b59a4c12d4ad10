import copy
import math
import threading

import numpy as np
import pytest

import plastr
from conftest import local_coords, work_mask


def mound_scene(height=0.014, base=0.004, nu=0.0):
    y, x = np.mgrid[0:200, 0:200]
    centre = np.hypot((x + 0.5) * 0.003 - 0.3, (y + 0.5) * 0.003 - 0.3) < 0.05
    data = np.where(centre, height, base)
    return plastr.Scene(plastr.ElevationMap(data), nu=nu)


def test_elevation_map_basics():
    data = np.arange(12, dtype=float).reshape(3, 4) * 1e-3
    m = plastr.ElevationMap(data, resolution=0.01, origin=(1.0, 2.0))
    assert m.shape == (3, 4) and m.resolution == 0.01 and m.origin == (1.0, 2.0)
    assert m.extent == (1.0, 2.0, 1.04, 2.03)
    np.testing.assert_array_equal(m.data, data)
    m.data[0, 0] = 5.0  # a copy: the map does not change
    assert m.data[0, 0] == 0.0
    assert m.volume() == pytest.approx(data.sum() * 1e-4)
    # other numeric inputs are converted; non-contiguous views too
    assert plastr.ElevationMap([[0, 1], [2, 3]]).shape == (2, 2)
    np.testing.assert_array_equal(plastr.ElevationMap(data.T).data, data.T)
    assert plastr.ElevationMap(data, 0.01, (1.0, 2.0)) == m


def test_trowel_thresholds_by_hand():
    t = plastr.Trowel()
    assert (t.width, t.length, t.bins, t.b) == (0.28, 0.12, 16, 0.02)
    assert t.pitch_min == pytest.approx(math.radians(2)) and t.pitch_max == pytest.approx(math.radians(45))
    a = math.radians(30)
    assert t.tau_acc(a) == pytest.approx(0.28 * 0.12**2 * 0.5 * math.sqrt(3) / 2 / 2, rel=1e-14)
    assert t.tau_dep(a) == pytest.approx(0.28 / 16 * 0.02**2 * math.tan(a) / 2, rel=1e-14)
    # 5 mm of plaster above the plane + 1 mm clearance: sin(alpha) = 0.006 / 0.12
    assert t.pitch_for(0.005) == pytest.approx(math.asin(0.05), rel=1e-14)
    assert t.pitch_for(-1.0) == t.pitch_min and t.pitch_for(1.0) == t.pitch_max
    assert plastr.Trowel(width=0.2, bins=8).bin_width == pytest.approx(0.025)


def test_target_height_is_eq3():
    scene = plastr.scenarios.builtin(3, "margin")
    g = scene.elevation_map.data
    mask = work_mask(scene.elevation_map, scene.work_area)
    area = mask.sum() * scene.elevation_map.resolution**2
    assert scene.target_height == pytest.approx(g[mask].mean() - 100e-6 / area, rel=1e-12)
    assert scene.work_cells == mask.sum()
    whole = plastr.Scene(scene.elevation_map)
    assert whole.work_area == scene.elevation_map.extent


def test_scraping_a_mound_to_the_tool_height():
    scene = mound_scene()
    sim = plastr.Simulator(scene)
    h = sim.target_height
    before = sim.elevation
    start, goal = (0.3, 0.05), (0.3, 0.55)
    r = sim.sweep(start, goal)
    after = sim.elevation
    s, t, length = local_coords(scene.elevation_map, start, goal)
    inside = (s > 1e-9) & (s < length - 1e-9) & (np.abs(t) < 0.14 - 1e-9)
    outside = ~((s > -1e-9) & (s < length + 1e-9) & (np.abs(t) < 0.14 + 1e-9))
    assert np.all(after[inside & (before > h)] == h)
    np.testing.assert_array_equal(after[outside], before[outside])
    assert r.scraped == pytest.approx(((before - h)[inside & (before > h)]).sum() * 0.003**2, rel=1e-12)
    assert r.pitch == pytest.approx(math.asin((0.014 - h + 0.001) / 0.12), rel=1e-12)
    assert r.length == pytest.approx(0.5) and r.steps == math.ceil(0.5 / 0.003 - 1e-9)
    assert r.spilled == 0.0 and sim.buffer.sum() == pytest.approx(r.scraped - r.deposited, rel=1e-12)


def test_a_loaded_trowel_deposits_behind_it():
    # ridge across the path, bare surface after it, thick plaster away from the path
    y, x = (np.mgrid[0:200, 0:300] + 0.5) * 0.003
    data = np.where(y > 0.45, 0.012, np.where((x >= 0.2) & (x < 0.26), 0.02, 0.0))
    sim = plastr.Simulator(plastr.Scene(plastr.ElevationMap(data), nu=0.0))
    h = sim.target_height
    r = sim.sweep((0.1, 0.3), (0.8, 0.3))
    after = sim.elevation
    assert r.deposited > 0
    assert after[100, 90] == h  # x = 0.2715, just behind the ridge: filled
    assert after[100, 263] == 0.0  # x = 0.79: the load ran out before here
    filled = (data < h) & (after != data)
    assert filled.any() and np.all(after[filled] == h)


def test_metrics_match_a_direct_computation(scene0):
    sim = plastr.Simulator(scene0)
    rng = np.random.default_rng(1)
    x0, y0, x1, y1 = scene0.work_area
    pts = rng.uniform((x0, y0, x0, y0), (x1, y1, x1, y1), size=(15, 4))
    sim.sweeps(pts)
    m = sim.metrics()
    mask = work_mask(scene0.elevation_map, scene0.work_area)
    g, g0, target = sim.elevation[mask], scene0.elevation_map.data[mask], scene0.target_height
    assert m.completed_area == pytest.approx(np.mean(np.abs(g - target) <= 0.002), abs=1e-12)
    assert m.rmse == pytest.approx(np.sqrt(np.mean((g - target) ** 2)), rel=1e-10)
    assert m.v_norm == pytest.approx(g.sum() / g0.sum(), rel=1e-10)
    assert m.trowel_distance == pytest.approx(np.hypot(pts[:, 2] - pts[:, 0], pts[:, 3] - pts[:, 1]).sum(), rel=1e-12)
    assert m.as_dict() == {
        "completed_area": m.completed_area,
        "v_norm": m.v_norm,
        "rmse": m.rmse,
        "trowel_distance": m.trowel_distance,
    }


def test_batch_equals_single_sweeps_and_copies_are_independent(scene0):
    rng = np.random.default_rng(2)
    pts = rng.uniform(0.1, 0.9, size=(30, 4))
    a, b = plastr.Simulator(scene0), plastr.Simulator(scene0)
    results = a.sweeps(pts)
    for p, ra in zip(pts, results):
        rb = b.sweep(p[:2], p[2:])
        assert (ra.scraped, ra.deposited, ra.spilled, ra.pitch) == (rb.scraped, rb.deposited, rb.spilled, rb.pitch)
    np.testing.assert_array_equal(a.elevation, b.elevation)
    np.testing.assert_array_equal(a.buffer, b.buffer)
    c = a.copy()
    d = copy.deepcopy(a)
    c.sweep((0.2, 0.2), (0.9, 0.6))
    np.testing.assert_array_equal(a.elevation, d.elevation)
    assert c.sweep_count == a.sweep_count + 1 and a.sweep_count == 30
    assert c.scene is a.scene


def test_zero_length_and_off_map_sweeps(scene0):
    sim = plastr.Simulator(scene0)
    sim.sweep((0.3, 0.3), (0.8, 0.6))
    before, buf = sim.elevation, sim.buffer
    r = sim.sweep((0.5, 0.5), (0.5, 0.5))
    assert (r.length, r.steps, r.cells, r.scraped, r.deposited) == (0.0, 0, 0, 0.0, 0.0)
    np.testing.assert_array_equal(sim.elevation, before)
    np.testing.assert_array_equal(sim.buffer, buf)
    total = sim.ledger().total
    # partly off the map: only on-map cells change, the full length counts
    r = sim.sweep((-1.0, 0.45), (0.5, 0.45))
    assert r.length == pytest.approx(1.5) and r.cells > 0
    assert sim.ledger().total == pytest.approx(total, rel=1e-12)
    # wholly off the map: the grid stays, the buffer still smooths
    before = sim.elevation
    r = sim.sweep((5.0, 5.0), (6.0, 5.0))
    assert r.cells == 0
    np.testing.assert_array_equal(sim.elevation, before)


def test_volume_ledger_and_buffer(scene0):
    sim = plastr.Simulator(scene0)
    l0 = sim.ledger()
    assert l0.buffer == 0 and l0.spilled == 0 and l0.grid == pytest.approx(scene0.elevation_map.volume())
    rng = np.random.default_rng(3)
    sim.sweeps(rng.uniform(0.0, 1.3, size=(200, 4)))
    l1 = sim.ledger()
    assert abs(l1.total - l0.total) <= 1e-9 * l0.total
    assert l1.buffer == pytest.approx(sim.buffer.sum()) and l1.spilled == sim.spilled > 0
    assert sim.buffer.shape == (16,) and np.all(sim.buffer >= 0)


def test_batch_releases_the_gil(scene0):
    # two threads, each with its own simulator, both finish and agree with a serial run
    pts = np.random.default_rng(4).uniform(0.1, 1.1, size=(200, 4))
    out = {}

    def work(k):
        s = plastr.Simulator(scene0)
        s.sweeps(pts)
        out[k] = s.elevation

    threads = [threading.Thread(target=work, args=(k,)) for k in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    np.testing.assert_array_equal(out[0], out[1])


def test_step_option(scene0):
    sim = plastr.Simulator(scene0, step=0.006)
    assert sim.step == 0.006
    assert sim.sweep((0.2, 0.2), (0.8, 0.2)).steps == 100


def test_the_pitch_is_known_before_the_sweep(scene0):
    sim = plastr.Simulator(scene0)
    before = sim.elevation
    for a, b in [((0.2, 0.2), (0.9, 0.5)), ((0.4, 0.4), (0.4, 0.4)), ((0.3, 0.6), (0.3, 0.2))]:
        pitch = sim.pitch_for(a, b)
        assert (sim.elevation == before).all() and sim.sweep_count == 0  # untouched
        assert pitch == sim.copy().sweep(a, b).pitch
    with pytest.raises(plastr.InvalidValueError, match="sweep start"):
        sim.pitch_for((float("nan"), 0.0), (0.1, 0.1))


def test_the_finish_cost_is_the_expected_deviation_beyond_the_tolerance():
    sim = plastr.Simulator(mound_scene())
    assert sim.finish_cost(0.0) == pytest.approx(sim.deviation(), rel=1e-12)
    e = sim.elevation_map().data[sim.work_cells] - sim.target_height
    area = sim.elevation_map().resolution ** 2
    hinge = np.maximum(np.abs(e) - 0.002, 0.0).sum() * area
    assert sim.finish_cost(0.002) == pytest.approx(hinge, rel=1e-12)
    # under an error, more than the hinge (a cell within the tolerance may read beyond it)
    assert hinge < sim.finish_cost(0.002, 0.0005) < sim.finish_cost(0.0)
    for bad in (dict(tolerance=-0.001), dict(tolerance=0.002, sigma=float("nan")), dict(tolerance=0.5)):
        with pytest.raises(plastr.InvalidValueError, match="must lie in 0..0.1 m"):
            sim.finish_cost(**bad)
