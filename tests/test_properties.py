"""Invariants over arbitrary maps, trowels and sweeps (hypothesis)."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import plastr

maps = hnp.arrays(
    np.float64,
    st.tuples(st.integers(1, 40), st.integers(1, 40)),
    elements=st.floats(-0.005, 0.05, allow_nan=False, allow_infinity=False),
)
points = st.tuples(st.floats(-0.3, 0.6), st.floats(-0.3, 0.6))
trowels = st.builds(
    plastr.Trowel,
    width=st.floats(0.005, 0.4),
    length=st.floats(0.01, 0.3),
    bins=st.integers(1, 24),
    b=st.floats(0.001, 0.05),
)


@settings(max_examples=150, deadline=None)
@given(
    data=maps,
    resolution=st.floats(0.002, 0.02),
    trowel=trowels,
    nu=st.floats(-1e-5, 1e-4),
    sweeps=st.lists(st.tuples(points, points), min_size=1, max_size=10),
)
def test_volume_is_conserved(data, resolution, trowel, nu, sweeps):
    sim = plastr.Simulator(plastr.Scene(plastr.ElevationMap(data, resolution), trowel=trowel, nu=nu))
    total = sim.ledger().total
    # the volumes in play: the plaster, and what filling or cutting to the plane moves
    scale = (np.abs(data).sum() + abs(sim.target_height) * data.size) * resolution**2
    for a, b in sweeps:
        sim.sweep(a, b)
    ledger = sim.ledger()
    assert abs(ledger.total - total) <= 1e-9 * max(scale, 1e-12)
    assert ledger.spilled >= 0 and np.all(sim.buffer >= -1e-18)


@settings(max_examples=100, deadline=None)
@given(data=maps, sweep=st.tuples(points, points))
def test_changed_cells_end_at_the_tool_height(data, sweep):
    """Algorithm 1 only ever sets a cell to the tool height."""
    sim = plastr.Simulator(plastr.Scene(plastr.ElevationMap(data, 0.01)))
    before = sim.elevation
    sim.sweep(*sweep)
    changed = sim.elevation != before
    assert np.all(sim.elevation[changed] == sim.target_height)


@st.composite
def scenes(draw):
    rows, cols = draw(st.integers(4, 40)), draw(st.integers(4, 40))
    data = draw(hnp.arrays(np.float64, (rows, cols), elements=st.floats(-0.002, 0.04, allow_nan=False)))
    res = draw(st.floats(0.002, 0.01))
    # a work area of at least 2 x 2 cells anywhere on the map
    c0 = draw(st.integers(0, cols - 2))
    c1 = draw(st.integers(c0 + 2, cols))
    r0 = draw(st.integers(0, rows - 2))
    r1 = draw(st.integers(r0 + 2, rows))
    area = (c0 * res, r0 * res, c1 * res, r1 * res)
    return plastr.Scene(plastr.ElevationMap(data, res), area)


@settings(max_examples=60, deadline=None)
@given(
    scene=scenes(),
    name=st.sampled_from(list(plastr.PLANNERS)),
    sweeps=st.integers(0, 3),
    seed=st.integers(0, 2**64 - 1),
)
def test_every_planner_plans_inside_the_work_area_and_at_least_a_cell_long(scene, name, sweeps, seed):
    if name == "plastr":
        small = dict(samples=3, children=3, iterations=2, threads=1, seed=seed)
    else:
        small = dict(samples=3, max_iterations=2, threads=1, seed=seed) if name.startswith("plastr") else {}
    p = plastr.planner(name, **small)
    sim = plastr.Simulator(scene)
    x0, y0, x1, y1 = scene.work_area
    for _ in range(sweeps + 1):
        before = sim.elevation
        s = p.plan(sim)
        np.testing.assert_array_equal(sim.elevation, before)
        for x, y in (s.start, s.goal):
            assert x0 <= x <= x1 and y0 <= y <= y1
        assert s.length >= scene.elevation_map.resolution * (1 - 1e-9)
        sim.sweep(s.start, s.goal)
