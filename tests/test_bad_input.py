import math

import numpy as np
import pytest

import plastr
from plastr import InvalidTypeError, InvalidValueError, PlastrError


@pytest.mark.parametrize(
    "data, match",
    [
        (np.array([[0.0, np.nan]]), r"row 0, column 1 is NaN"),
        (np.array([[0.0], [np.inf]]), r"row 1, column 0 is inf"),
        (np.zeros(5), r"2-D array, got shape \(5,\)"),
        (np.zeros((2, 2, 2)), r"2-D array, got shape \(2, 2, 2\)"),
        (np.zeros((0, 3)), r"empty, got shape \(0, 3\)"),
    ],
)
def test_bad_elevations(data, match):
    with pytest.raises(InvalidValueError, match=match):
        plastr.ElevationMap(data)


def test_bad_elevation_types():
    with pytest.raises(InvalidTypeError, match="data must be an array of real numbers, got str"):
        plastr.ElevationMap("flat")
    with pytest.raises(ValueError, match="origin"):
        plastr.ElevationMap([[1.0]], origin=(0.0,))


@pytest.mark.parametrize(
    "resolution, match",
    [
        (0.0, "positive, got 0"),
        (-0.003, "positive, got -0.003"),
        (math.nan, "finite, got NaN"),
        (math.inf, "finite, got inf"),
    ],
)
def test_bad_resolution(resolution, match):
    with pytest.raises(InvalidValueError, match=f"resolution must be {match}"):
        plastr.ElevationMap(np.zeros((3, 3)), resolution=resolution)


@pytest.mark.parametrize("resolution", [1e-300, 1e-7, 1e4])
def test_resolution_outside_the_physical_range(resolution):
    with pytest.raises(InvalidValueError, match=r"resolution must lie in \[1e-6, 1000.0\], got "):
        plastr.ElevationMap(np.zeros((3, 3)), resolution=resolution)


def test_bad_origin():
    with pytest.raises(InvalidValueError, match="origin y must be finite, got NaN"):
        plastr.ElevationMap(np.zeros((3, 3)), origin=(0.0, math.nan))


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"width": 0.0}, "trowel width must be positive, got 0"),
        ({"length": -0.1}, "trowel length must be positive, got -0.1"),
        ({"b": math.nan}, "trowel b must be finite, got NaN"),
        ({"bins": 0}, "trowel bins must be at least 1, got 0"),
        ({"pitch_max": 2.0}, "trowel pitch_max must lie in"),
        ({"pitch_min": 0.9}, "trowel pitch_min must lie in"),
        ({"clearance": -0.001}, "trowel clearance must lie in"),
    ],
)
def test_bad_trowel(kwargs, match):
    with pytest.raises(InvalidValueError, match=match):
        plastr.Trowel(**kwargs)


def test_bad_work_area():
    emap = plastr.ElevationMap(np.zeros((100, 100)), 0.01)
    with pytest.raises(InvalidValueError, match=r"work area \(0.5, 0.5, 1.5, 0.9\) must lie inside the map"):
        plastr.Scene(emap, (0.5, 0.5, 1.5, 0.9))
    with pytest.raises(InvalidValueError, match="x0 < x1"):
        plastr.Scene(emap, (0.5, 0.5, 0.2, 0.9))
    with pytest.raises(InvalidValueError, match="must be finite"):
        plastr.Scene(emap, (0.5, math.nan, 0.6, 0.9))
    with pytest.raises(InvalidValueError, match="nu must be finite"):
        plastr.Scene(emap, nu=math.inf)
    with pytest.raises(TypeError):
        plastr.Scene(np.zeros((3, 3)))


def test_bad_sweeps(scene0):
    sim = plastr.Simulator(scene0)
    with pytest.raises(InvalidValueError, match=r"sweep start \(NaN, 0.2\) must be finite"):
        sim.sweep((math.nan, 0.2), (0.5, 0.5))
    with pytest.raises(InvalidValueError, match=r"sweep goal \(0.5, inf\) must be finite"):
        sim.sweep((0.2, 0.2), (0.5, math.inf))
    with pytest.raises(InvalidValueError, match="sweep length .* exceeds"):
        sim.sweep((0.0, 0.0), (1e7, 0.0))
    with pytest.raises(ValueError, match="start"):
        sim.sweep((0.1, 0.2, 0.3), (0.5, 0.5))
    with pytest.raises(InvalidValueError, match=r"shape \(n, 4\)"):
        sim.sweeps(np.zeros((3, 3)))
    # a bad row anywhere refuses the whole batch before anything runs
    rows = np.array([[0.2, 0.2, 0.8, 0.6], [0.2, np.nan, 0.8, 0.6]])
    with pytest.raises(InvalidValueError, match="sweep 1: sweep start"):
        sim.sweeps(rows)
    assert sim.sweep_count == 0
    with pytest.raises(InvalidValueError, match="step must lie in"):
        plastr.Simulator(scene0, step=1e-6)


def test_bad_scenario_arguments():
    with pytest.raises(InvalidValueError, match="index 52 is outside 0..52"):
        plastr.scenarios.builtin(52)
    with pytest.raises(InvalidValueError, match=r"index must be an integer in \[0, 2\*\*64\), got -1"):
        plastr.scenarios.builtin(-1)
    with pytest.raises(InvalidTypeError, match="index must be an int, got bool"):
        plastr.scenarios.builtin(True)
    with pytest.raises(InvalidTypeError, match="seed must be an int, got float"):
        plastr.scenarios.generate(1.5)
    with pytest.raises(InvalidValueError, match="work_width must be positive"):
        plastr.scenarios.generate(1, work_width=-1.0)
    assert plastr.scenarios.builtin(np.int64(2)).work_area == plastr.scenarios.builtin(2).work_area


def test_errors_are_plastr_errors_and_builtins():
    assert issubclass(InvalidValueError, PlastrError) and issubclass(InvalidValueError, ValueError)
    assert issubclass(InvalidTypeError, PlastrError) and issubclass(InvalidTypeError, TypeError)
    assert issubclass(plastr.ScenarioFileError, ValueError)
