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
@given(data=maps, resolution=st.floats(0.002, 0.02), trowel=trowels, nu=st.floats(-1e-5, 1e-4),
       sweeps=st.lists(st.tuples(points, points), min_size=1, max_size=10))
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
