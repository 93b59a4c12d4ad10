"""Stations: the base, the station's reach, the station plan, bases that land off, and
re-registration at every station."""

import json
import math
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import plastr
from plastr.errors import InvalidTypeError, InvalidValueError
from plastr.robot import Robot, contact_pose, reachability, wall_pose
from plastr.robot.safety import Envelope
from plastr.wall.stations import (
    MARKS,
    STATIONS_FORMAT,
    Base,
    BaseDriver,
    ManualBase,
    Placement,
    Reach,
    Registration,
    SimulatedBase,
    Station,
    StationPlan,
    plan_stations,
    reach,
    register_station,
)

#: the tests sharing this module's fixtures run on one worker (scripts/test.sh: --dist loadgroup)
pytestmark = pytest.mark.xdist_group("stations")

ROBOT = Robot.ur10()
TYPICAL = [(3.0, 2.5), (5.0, 2.7), (10.0, 3.0)]


@pytest.fixture(scope="module")
def ur10_reach():
    return reach(ROBOT, Base())


@pytest.fixture(scope="module")
def enveloped_reach():
    return reach(ROBOT, Base(), envelope=Envelope())


def _reach_of(rects, distance=0.85):
    """A Reach with the given candidate rectangles (a stand-in for the arm's)."""
    rects = tuple(tuple(float(v) for v in r) for r in rects)
    big = max(rects, key=lambda r: (r[2] - r[0]) * (r[3] - r[1]))
    return Reach(
        rect=big,
        candidates=rects,
        xs=np.array([-1.0, 0.0, 1.0]),
        ys=np.array([-1.0, 0.0, 1.0]),
        reachable=np.ones((3, 3), dtype=bool),
        distance=distance,
        ahead_height=0.2,
        spacing=0.05,
        directions=8,
        pitches=(0.1,),
        placement_error=(0.0, 0.0),
        shrink=0.0,
        overhang=(0.14, 0.12),
        enveloped=False,
    )


# -- the base --------------------------------------------------------------------------
def test_the_base_checks_every_field_and_round_trips():
    b = Base(along=(0, 12), lift=[0.6, 2.0])
    assert b.along == (0.0, 12.0) and b.lift == (0.6, 2.0) and b.distance == plastr.robot.cell.SIMULATED_WALL_DISTANCE
    assert Base.from_json(json.loads(json.dumps(b.to_json()))) == b
    assert Base().along_bounds == (-math.inf, math.inf) and Base.from_json(Base().to_json()) == Base()
    bad = {
        "distance": (0.0, "distance must be > 0"),
        "along": ((2.0, 1.0), "along must be .lo, hi. with lo <= hi"),
        "lift": ((1.0,), "lift must be 2 real numbers"),
        "speed": (-1.0, "speed must be > 0"),
        "lift_speed": (float("nan"), "lift_speed must be finite"),
        "settle": (-1.0, "settle must be >= 0"),
        "register": ("60", "register must be a real number"),
        "placement_error": ((0.03, 1.0), "angle must be below"),
    }
    for name, (value, message) in bad.items():
        with pytest.raises((InvalidValueError, InvalidTypeError), match=message):
            Base(**{name: value})
    with pytest.raises(InvalidValueError, match="placement_error must be >= 0"):
        Base(placement_error=(-0.01, 0.0))
    with pytest.raises(InvalidValueError, match="unknown base fields"):
        Base.from_json({"distanse": 1.0})


# -- the reach -------------------------------------------------------------------------
def test_the_reach_is_computed_once_and_its_rectangle_holds_the_point_ahead(ur10_reach):
    r = ur10_reach
    dx0, dy0, dx1, dy1 = r.rect
    assert dx0 < 0 < dx1 and dy0 < 0 < dy1
    assert r.width > 1.0 and r.height > 1.0  # the UR10 reaches over a metre square at 0.85 m
    e, a = r.placement_error
    assert r.shrink == pytest.approx(e + a * max(math.hypot(x, y) for x in r.rect[::2] for y in r.rect[1::2]), 0.05)
    assert r.rect in r.candidates and all(c[2] - c[0] > 0 and c[3] - c[1] > 0 for c in r.candidates)
    # the candidates trade height for width: no one both taller and wider than another
    for c in r.candidates:
        for d in r.candidates:
            assert c == d or (c[2] - c[0] > d[2] - d[0]) != (c[3] - c[1] > d[3] - d[1])
    assert not (r.reachable[0].any() or r.reachable[-1].any() or r.reachable[:, 0].any())  # the grid holds it all
    assert not r.reachable.flags.writeable  # the cache's own
    t0 = time.perf_counter()
    again = reach(ROBOT, Base(lift=(0.0, 3.0), along=(0.0, 5.0)))  # the base's bounds change nothing
    assert time.perf_counter() - t0 < 0.5 and again.rect == r.rect and again.seconds == r.seconds
    smaller = reach(ROBOT, Base(placement_error=(0.0, 0.0)))
    assert smaller.shrink == 0 and smaller.width > r.width  # a base placed exactly loses nothing
    back = Reach.from_json(json.loads(json.dumps(r.to_json())))
    assert back.rect == r.rect and back.candidates == r.candidates and (back.reachable == r.reachable).all()


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    u=st.floats(0, 1),
    v=st.floats(0, 1),
    radius=st.floats(0, 1),
    turn=st.floats(0, 2 * math.pi),
    rot=st.floats(-1, 1),
)
def test_every_point_of_the_reach_is_reached_from_a_base_placed_off(ur10_reach, u, v, radius, turn, rot):
    """The rectangle holds from any base within the placement error: every stroke
    direction at the trowel's least and greatest pitch has an IK solution."""
    r = ur10_reach
    x0, y0, x1, y1 = r.rect
    p = (x0 + u * (x1 - x0), y0 + v * (y1 - y0))
    e, a = r.placement_error
    off = Placement(e * radius * math.cos(turn), e * radius * math.sin(turn), a * rot)
    nominal = wall_pose(distance=r.distance, height=r.ahead_height, centre=(0.0, 0.0))
    surface = nominal @ np.linalg.inv(off.matrix((0, 0)))  # the work stays, the base moved
    for k in range(r.directions):
        d = (math.cos(2 * math.pi * k / r.directions), math.sin(2 * math.pi * k / r.directions))
        for pitch in r.pitches:
            assert ROBOT.ik(contact_pose(surface, (*p, 0.0), d, pitch), ROBOT.start()), (p, off, d, pitch)


def test_the_envelope_keeps_the_reach_in_its_tcp_box(ur10_reach, enveloped_reach):
    env = Envelope()
    surface = wall_pose(distance=enveloped_reach.distance, height=enveloped_reach.ahead_height, centre=(0.0, 0.0))
    for x in enveloped_reach.rect[::2]:
        for y in enveloped_reach.rect[1::2]:
            tcp = (surface @ [x, y, 0.0, 1.0])[:3]
            assert all(lo <= t <= hi for lo, t, hi in zip(env.box_min, tcp, env.box_max))
    # the box's floor (0.3 m below the base) cuts the reach below; nothing else changes above
    assert enveloped_reach.rect[1] > ur10_reach.rect[1] + 0.2
    assert enveloped_reach.rect[1] + enveloped_reach.ahead_height - enveloped_reach.shrink >= env.box_min[2] - 1e-9
    floor = Envelope(halfspaces=[(0, 0, 1, -0.1)])  # a floor 0.1 m below the base
    low = reach(ROBOT, Base(), envelope=floor, spacing=0.1)
    assert low.rect[1] + low.ahead_height >= -0.1 + floor.margin - 1e-9


def test_reachability_takes_several_pitches():
    s = wall_pose(distance=0.85, centre=(0.0, 0.0))
    area = (0.6, -0.9, 1.0, -0.5)  # the reach's lower right edge, where pitches differ
    a, b = (reachability(ROBOT, s, area, spacing=0.1, pitch=p) for p in (0.05, 0.7))
    both = reachability(ROBOT, s, area, spacing=0.1, pitch=(0.7, 0.05))
    assert (both.reachable == (a.reachable & b.reachable)).all()
    assert (both.fraction <= np.minimum(a.fraction, b.fraction)).all() and a.reachable.sum() != b.reachable.sum()
    with pytest.raises(InvalidValueError, match="non-empty"):
        reachability(ROBOT, s, area, pitch=())


def test_reach_refuses_bad_input():
    with pytest.raises(InvalidTypeError, match="robot must be"):
        reach("ur10", Base())
    with pytest.raises(InvalidTypeError, match="base must be"):
        reach(ROBOT, {"distance": 0.85})
    with pytest.raises(InvalidValueError, match="spacing must be"):
        reach(ROBOT, Base(), spacing=0.0)
    with pytest.raises(InvalidValueError, match="directions must be"):
        reach(ROBOT, Base(), directions=0)
    with pytest.raises(InvalidTypeError, match="envelope must be"):
        reach(ROBOT, Base(), envelope={})
    with pytest.raises(InvalidValueError, match="no point of the wall"):
        reach(ROBOT, Base(distance=2.5), spacing=0.25)
    with pytest.raises(InvalidValueError, match="not a plastr reach"):
        Reach.from_json({"format": "plastr-cell"})


# -- the plan --------------------------------------------------------------------------
@pytest.mark.parametrize("width,height", TYPICAL)
@pytest.mark.parametrize("enveloped", [False, True])
def test_typical_walls_take_about_the_fewest_stations(ur10_reach, enveloped_reach, width, height, enveloped):
    r = enveloped_reach if enveloped else ur10_reach
    t0 = time.perf_counter()
    plan = plan_stations((0.0, 0.0, width, height), r, Base())
    assert time.perf_counter() - t0 < 0.1
    assert plan.unreachable_area == pytest.approx(0.0, abs=1e-9) and plan.reachable == (0.0, 0.0, width, height)
    assert plan.area_bound <= plan.fewest <= plan.fewest_with_overlap and plan.count <= plan.fewest_with_overlap
    assert plan.count >= plan.area_bound
    # within one of the fewest any rectangles could do with the band (its area bound) ...
    assert plan.area_bound_with_overlap <= plan.count <= plan.area_bound_with_overlap + 1
    # ... and of the fewest without it, but on the 10 m walls, just under a whole number
    # of areas long: 10 m over a 1.003 m area is 10 columns, 9.9 m over its 0.903 m core
    # 11, one more per row (22 for 20; with the envelope 28 for 24)
    if width < 10:
        assert plan.count <= plan.fewest + 1, (plan.count, plan.fewest)
    else:
        assert (plan.count, plan.fewest) == ((28, 24) if enveloped else (22, 20))


def _plan_checks(plan, wall, base, overlap):
    """What every plan must hold: the work areas cover the reachable part, neighbours
    overlap by the band, positions within the base's bounds, the report adds up."""
    x0, y0, x1, y1 = wall
    assert plan.unreachable_area == pytest.approx(
        (x1 - x0) * (y1 - y0)
        - (
            0
            if plan.reachable is None
            else (plan.reachable[2] - plan.reachable[0]) * (plan.reachable[3] - plan.reachable[1])
        ),
        abs=1e-9,
    )
    assert sum((r[2] - r[0]) * (r[3] - r[1]) for r in plan.unreachable) == pytest.approx(
        plan.unreachable_area, abs=1e-9
    )
    if plan.reachable is None:
        assert plan.count == 0
        return
    assert sorted(plan.order) == list(range(plan.count))
    (alo, ahi), (llo, lhi) = base.along_bounds, base.lift
    qx0, qy0, qx1, qy1 = plan.reachable
    for s in plan.stations:
        px, py = s.position
        assert alo - 1e-9 <= px <= ahi + 1e-9 and llo - 1e-9 <= py <= lhi + 1e-9
        dx0, dy0, dx1, dy1 = s.rect
        assert s.area == pytest.approx((max(x0, px + dx0), max(y0, py + dy0), min(x1, px + dx1), min(y1, py + dy1)))
        a = s.area
        assert qx0 - 1e-9 <= a[0] and a[2] <= qx1 + 1e-9 and qy0 - 1e-9 <= a[1] and a[3] <= qy1 + 1e-9
    rng = np.random.default_rng(0)
    for x, y in zip(rng.uniform(qx0, qx1, 300), rng.uniform(qy0, qy1, 300)):
        assert any(
            a[0] - 1e-9 <= x <= a[2] + 1e-9 and a[1] - 1e-9 <= y <= a[3] + 1e-9 for a in (s.area for s in plan.stations)
        )
    by_rows = plan.serpentine == "rows"
    key = (lambda s: s.row) if by_rows else (lambda s: s.col)
    lines = sorted({key(s) for s in plan.stations})
    spans = []
    for k in lines:
        line = sorted((s for s in plan.stations if key(s) == k), key=lambda s: s.position[0 if by_rows else 1])
        lo_i, hi_i = (0, 2) if by_rows else (1, 3)
        assert (
            line[0].area[lo_i] <= (qx0, qy0)[1 - by_rows] + 1e-9
            and line[-1].area[hi_i] >= (qx1, qy1)[1 - by_rows] - 1e-9
        )
        for a, b in zip(line, line[1:]):
            assert a.area[hi_i] - b.area[lo_i] >= overlap - 1e-9  # the seam band along the line
        spans.append((line[0].area[1 if by_rows else 0], line[0].area[3 if by_rows else 2]))
    for (a0, a1), (b0, _b1) in zip(spans, spans[1:]):
        assert a1 - b0 >= overlap - 1e-9 and b0 >= a0  # between lines, in order
    assert plan.lateral + plan.lift == pytest.approx(plan.path_length)
    assert plan.move_time == pytest.approx(plan.lateral / base.speed + plan.lift / base.lift_speed)
    assert plan.base_time == pytest.approx(plan.move_time + plan.count * (base.settle + base.register))
    assert plan.area_bound <= plan.fewest and plan.area_bound <= plan.count <= plan.fewest_with_overlap
    assert plan.area_bound_with_overlap <= plan.count  # the band's bound holds for mixed rows too


rect_st = st.tuples(st.floats(0.3, 1.6), st.floats(0.3, 1.6), st.floats(0, 1), st.floats(0, 1)).map(
    lambda t: (-t[0] * t[2], -t[1] * t[3], t[0] * (1 - t[2]), t[1] * (1 - t[3]))
)


@settings(max_examples=150, deadline=None)
@given(
    wall=st.tuples(st.floats(-2, 2), st.floats(-1, 1), st.floats(0.2, 12), st.floats(0.2, 4)).map(
        lambda t: (t[0], t[1], t[0] + t[2], t[1] + t[3])
    ),
    rects=st.lists(rect_st, min_size=1, max_size=4),
    along=st.one_of(st.none(), st.tuples(st.floats(-3, 8), st.floats(0, 10)).map(lambda t: (t[0], t[0] + t[1]))),
    lift=st.tuples(st.floats(-1, 3), st.floats(0, 3)).map(lambda t: (t[0], t[0] + t[1])),
    overlap=st.floats(0, 0.25),
    top_down=st.booleans(),
)
def test_every_plan_covers_the_reachable_part_with_the_band(wall, rects, along, lift, overlap, top_down):
    base = Base(along=along, lift=lift)
    r = _reach_of(rects)
    if all(overlap >= min(c[2] - c[0], c[3] - c[1]) for c in rects):
        with pytest.raises(InvalidValueError, match="overlap"):
            plan_stations(wall, r, base, overlap)
        return
    plan = plan_stations(wall, r, base, overlap, top_down=top_down)
    _plan_checks(plan, wall, base, overlap)
    if len(rects) == 1 and plan.count:
        assert plan.count == plan.fewest_with_overlap  # one rectangle: the grid, exactly the fewest
        if overlap == 0:
            assert plan.count == plan.fewest == plan.packing_bound
    assert StationPlan.from_json(json.loads(json.dumps(plan.to_json()))) == plan


def test_two_rectangles_beat_either_alone():
    """A tall narrow and a short wide area in rows of their own: 2 + 1 stations where
    either alone needs 4."""
    tall, wide = (-0.3, -0.6, 0.3, 0.6), (-0.6, -0.3, 0.6, 0.3)
    wall = (0.0, 0.0, 1.1, 1.65)
    base = Base(lift=(0.0, 3.0))
    mixed = plan_stations(wall, _reach_of([tall, wide]), base, overlap=0.1)
    alone = [plan_stations(wall, _reach_of([c]), base, overlap=0.1).count for c in (tall, wide)]
    assert alone == [4, 4] and mixed.count == 3 and set(mixed.rects) == {tall, wide}
    _plan_checks(mixed, wall, base, 0.1)


def test_the_plan_visits_in_serpentine_order_and_reports_what_it_cannot_reach(tmp_path):
    r = _reach_of([(-0.6, -0.5, 0.6, 0.5)])
    base = Base(along=(1.0, 4.0), lift=(0.8, 1.5), speed=0.2, lift_speed=0.05)
    plan = plan_stations((0.0, 0.0, 6.0, 2.5), r, base, overlap=0.1)
    assert plan.reachable == pytest.approx((0.4, 0.3, 4.6, 2.0))
    assert plan.unreachable_area == pytest.approx(15.0 - 4.2 * 1.7)
    mask = plan.unreachable_mask(0.1)
    assert mask.shape == (25, 60) and mask.sum() * 0.01 == pytest.approx(plan.unreachable_area, abs=0.05)
    assert not mask[10, 20] and mask[0, 0] and mask[24, 59]
    # rows along the wall (lifts are slow), from the top left, every other row reversed
    assert plan.serpentine == "rows"
    visits = plan.visits()
    rows = [s.row for s in visits]
    assert rows == sorted(rows, reverse=True)
    first_row = [s.position[0] for s in visits if s.row == rows[0]]
    second_row = [s.position[0] for s in visits if s.row == rows[0] - 1]
    assert first_row == sorted(first_row) and second_row == sorted(second_row, reverse=True)
    bottom_up = plan_stations((0.0, 0.0, 6.0, 2.5), r, base, overlap=0.1, top_down=False)
    assert bottom_up.visits()[0].row == 0 and bottom_up.path_length == pytest.approx(plan.path_length)
    # a fast lift and a slow drive: columns
    cols = plan_stations((0.0, 0.0, 6.0, 2.5), r, Base(along=(1.0, 4.0), lift=(0.8, 1.5), speed=0.01, lift_speed=1.0))
    assert cols.serpentine == "columns" and cols.count == plan.count and cols.lateral < plan.lateral
    out = plan.picture(tmp_path / "plan.png")
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    from PIL import Image

    image = Image.open(out)
    assert image.width >= 600 and image.height >= 250
    grey = np.asarray(image.convert("RGB"))[image.height - 20 - 5, 20 + 5]  # the wall's bottom left: unreachable
    assert tuple(grey) == (150, 150, 150)
    nowhere = plan_stations((10.0, 0.0, 12.0, 2.5), r, base)
    assert nowhere.count == 0 and nowhere.reachable is None and nowhere.unreachable_area == pytest.approx(5.0)


def test_plans_refuse_bad_input():
    r = _reach_of([(-0.6, -0.5, 0.6, 0.5)])
    with pytest.raises(InvalidValueError, match="wall must be"):
        plan_stations((0, 0, -1, 1), r)
    with pytest.raises(InvalidTypeError, match="reach must be"):
        plan_stations((0, 0, 1, 1), {"rect": (0, 0, 1, 1)})
    with pytest.raises(InvalidValueError, match="overlap 1.0 m is not less"):
        plan_stations((0, 0, 3, 3), r, overlap=1.0)
    with pytest.raises(InvalidValueError, match="overlap must be >= 0"):
        plan_stations((0, 0, 3, 3), r, overlap=-0.1)
    doc = plan_stations((0, 0, 3, 3), r).to_json()
    assert doc["format"] == STATIONS_FORMAT
    for change, message in [
        ({"version": 2}, "version 2"),
        ({"format": "x"}, "not a plastr station plan"),
        ({"order": [0]}, "no order of"),
        ({"extra": 1}, "unknown field 'extra'"),
        ({"wall": [0, 0, 0, 0]}, "wall must be"),
    ]:
        with pytest.raises(InvalidValueError, match=message):
            StationPlan.from_json({**doc, **change})
    bad = dict(doc)
    del bad["lift"]
    with pytest.raises(InvalidValueError, match="lacks"):
        StationPlan.from_json(bad)


# -- bases -----------------------------------------------------------------------------
STATION = Station(3, 1, 0, (1.2, 1.0), (-0.6, -0.5, 0.6, 0.5), (0.6, 0.5, 1.8, 1.5))


@settings(max_examples=100, deadline=None)
@given(seed=st.integers(0, 2**32), index=st.integers(0, 1000), e=st.floats(0, 0.1), a=st.floats(0, 0.1))
def test_a_simulated_base_lands_within_its_error_the_same_way_every_time(seed, index, e, a):
    s = Station(index, 0, 0, (0.0, 1.0), (-0.5, -0.5, 0.5, 0.5), (0.0, 0.5, 0.5, 1.5))
    p = SimulatedBase(seed, (e, a)).move_to(s)
    assert p.known and p.offset <= e + 1e-12 and abs(p.rotation) <= a + 1e-12
    assert SimulatedBase(seed, (e, a)).move_to(s) == p


def test_simulated_bases_spread_over_their_error():
    base = SimulatedBase(7)
    assert isinstance(base, BaseDriver) and base.placement_error == Base().placement_error
    ps = [base.move_to(Station(i, 0, i, (i, 1.0), (-0.5, -0.5, 0.5, 0.5), (0, 0, 1, 1))) for i in range(400)]
    offsets = np.array([p.offset for p in ps]) / 0.03
    rotations = np.array([p.rotation for p in ps]) / math.radians(1)
    # uniform over the disc: the offset's square uniform in [0, 1]; the rotation uniform in ±1
    assert abs(np.mean(offsets**2) - 0.5) < 0.05 and abs(np.mean(rotations)) < 0.1 and np.max(np.abs(rotations)) > 0.95
    assert len(base.log) == 400 and base.log[5][1] == ps[5]
    with pytest.raises(InvalidValueError, match="seed must be"):
        SimulatedBase(-1)
    with pytest.raises(InvalidValueError, match="placement_error must be"):
        SimulatedBase(0, (-0.1, 0.0))
    with pytest.raises(InvalidTypeError, match="station must be"):
        base.move_to((1.0, 1.0))


def test_a_manual_base_tells_where_and_waits():
    said, asked = [], []
    base = ManualBase(ask=lambda s: asked.append(s) or "", tell=said.append)
    assert isinstance(base, BaseDriver)
    p = base.move_to(STATION)
    assert p == Placement(known=False) and not p.known
    assert "1.200 m along the wall" in said[0] and "lift at 1.000 m" in said[0] and "from where it stands" in said[0]
    base.move_to(Station(4, 1, 1, (2.3, 1.4), STATION.rect, STATION.area))
    assert "+1.100 m along the wall and +0.400 m up from station 3" in said[1]
    assert len(asked) == 2 and "Enter" in asked[0]
    with pytest.raises(InvalidTypeError, match="callable"):
        ManualBase(ask=None)


# -- re-registration -------------------------------------------------------------------
OFF = Placement(0.02, math.sqrt(0.03**2 - 0.02**2), math.radians(1.0))  # 3 cm and 1 degree off


def _worst_landing(reg, at, rect):
    pts = [(at[0] + x, at[1] + y) for x in (rect[0], 0.0, rect[2]) for y in (rect[1], 0.0, rect[3])]
    return max(math.dist(reg.executed(p, p)[0], p) for p in pts)


def test_re_registration_lands_sweeps_within_the_tolerance(enveloped_reach):
    """A base 3 cm and 1 degree off: re-registered, sweeps land within a fraction of
    the ±2 mm tolerance all over the station's area; without, centimetres off."""
    at, rect = (2.0, 1.3), enveloped_reach.rect
    worst, nominal = [], []
    for seed in range(5):
        reg = register_station(OFF, at, seed=seed)
        worst.append(_worst_landing(reg, at, rect))
        nominal.append(_worst_landing(Registration.nominal(OFF, at), at, rect))
        assert reg.registered and reg.wall_residual < 0.001 and reg.mark_error < 0.001
        assert abs(reg.estimate.dx - OFF.dx) < 5e-4 and abs(reg.estimate.dy - OFF.dy) < 5e-4
        assert abs(reg.estimate.rotation - OFF.rotation) < 1e-3
        # the camera fixed on the base, registered to the wall again: its scans' pose to a few mm
        assert reg.camera_error < 0.002
        assert np.linalg.norm(reg.camera_pose[:3, 3] - reg.true_camera_pose[:3, 3]) < 0.003
        start, goal = reg.executed((2.0, 1.0), (2.5, 1.0))
        assert math.dist(start, (2.0, 1.0)) < 0.001 and math.dist(goal, (2.5, 1.0)) < 0.001
    # measured: worst points 0.07-0.77 mm over 20 seeds (median 0.33 mm); unregistered 15-44 mm
    assert max(worst) < 0.001 and np.median(worst) < 0.0005
    assert min(nominal) > 0.03
    unregistered = Registration.nominal(OFF, at)
    start, _ = unregistered.executed(at, at)
    assert math.dist(start, at) == pytest.approx(OFF.offset)  # the point ahead moves with the base


def test_a_station_registers_from_a_station_and_a_simulated_base():
    s = Station(0, 0, 0, (4.0, 2.0), (-0.6, -0.5, 0.6, 0.5), (3.4, 1.5, 4.6, 2.5))
    p = SimulatedBase(3).move_to(s)
    reg = register_station(p, s, seed=1, marks=MARKS[:3])
    assert reg.at == (4.0, 2.0) and reg.placement == p
    assert abs(reg.estimate.dx - p.dx) < 5e-4 and abs(reg.estimate.rotation - p.rotation) < 1e-3
    doc = json.loads(json.dumps(reg.to_json()))
    assert doc["registered"] and len(doc["surface"]) == 4
    still = register_station(Placement(), (0.0, 0.0), noise=0.0)
    assert _worst_landing(still, (0.0, 0.0), (-0.6, -0.5, 0.6, 0.5)) < 1e-9  # exact touches: exact


def test_registration_refuses_bad_input():
    with pytest.raises(InvalidTypeError, match="placement must be"):
        register_station((0.03, 0.0, 0.0))
    with pytest.raises(InvalidValueError, match="noise must be >= 0"):
        register_station(OFF, noise=-1.0)
    with pytest.raises(InvalidValueError, match="at least 2 marks"):
        register_station(OFF, marks=[(0.0, 0.0)])
    with pytest.raises(InvalidValueError, match="marks must be finite"):
        register_station(OFF, marks=[(0.0, 0.0, 0.0)])
    with pytest.raises(plastr.robot.cell.CellError, match="the camera finds"):
        register_station(OFF, marks=[(-0.4, 0.0), (0.4, 0.0), (2.0, 0.0)])  # a mark out of view
    with pytest.raises(InvalidValueError, match="seed must be"):
        register_station(OFF, seed=-1)
    with pytest.raises(InvalidTypeError, match="rotation must be a real number"):
        Placement(rotation="1")


def test_a_sliver_of_reachable_wall_still_counts_one_station():
    # hypothesis found it: the lift's bounds leave a part 2e-16 m tall, which one station covers
    r = _reach_of([(0.0, 0.0, 1.0, 1.0)])
    plan = plan_stations((0.0, 1.0, 1.0, 2.0), r, Base(along=None, lift=(0.0, 2.220446049250313e-16)), 0.0)
    assert plan.count == plan.fewest == plan.packing_bound == plan.area_bound == 1
