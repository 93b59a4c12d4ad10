import numpy as np
import pytest

import plastr
from plastr import ScenarioFileError
from conftest import work_mask


def test_builtin_suite_is_fixed_and_plausible():
    assert plastr.scenarios.COUNT == 52
    a, b = plastr.scenarios.builtin(7), plastr.scenarios.builtin(7)
    np.testing.assert_array_equal(a.elevation_map.data, b.elevation_map.data)
    assert not np.array_equal(a.elevation_map.data, plastr.scenarios.builtin(8).elevation_map.data)
    for scene in list(plastr.scenarios.suite())[::13]:
        emap = scene.elevation_map
        assert emap.shape == (300, 433) and emap.resolution == 0.003
        assert scene.work_area == (0.15, 0.15, 1.15, 0.75)
        data = emap.data
        mask = work_mask(emap, scene.work_area)
        assert np.all(data[~mask] == 0)  # plaster only in the work area
        assert np.all(data >= -0.0006)  # bare wall: sub-millimetre relief, as measured
        assert 0.004 < data.max() < 0.046  # a few mm to a few cm
        assert 0.001 < scene.target_height < 0.006
        assert 0.15 < (data[mask] > 0.001).mean() < 0.95  # dollops, not a sheet


def test_generate_scales_to_other_walls():
    big = plastr.scenarios.generate(3, work_width=2.7, work_height=2.2)
    assert big.elevation_map.shape == (833, 1000)
    assert big.work_area == pytest.approx((0.15, 0.15, 2.85, 2.35))


def test_round_trip(tmp_path, scene0):
    path = tmp_path / "wall.npz"
    scene0.save(path)
    back = plastr.Scene.load(path)
    np.testing.assert_array_equal(back.elevation_map.data, scene0.elevation_map.data)
    assert back.work_area == scene0.work_area and back.nu == scene0.nu
    assert back.target_height == scene0.target_height
    assert isinstance(back, plastr.Scene)


def test_minimal_file_and_defaults(tmp_path):
    path = tmp_path / "min.npz"
    np.savez(path, elevation=np.ones((10, 20)) * 0.004, resolution=0.01)
    s = plastr.Scene.load(path)
    assert s.work_area == (0.0, 0.0, 0.2, 0.1) and s.elevation_map.origin == (0.0, 0.0)
    assert s.nu == 100e-6
    t = plastr.Scene.load(path, trowel=plastr.Trowel(width=0.1))
    assert t.trowel.width == 0.1


@pytest.mark.parametrize(
    "content, match",
    [
        ({"resolution": 0.003}, "missing 'elevation'"),
        ({"elevation": np.zeros(4), "resolution": 0.003}, "must be a 2-D numeric array"),
        ({"elevation": np.zeros((3, 3)), "resolution": np.zeros(2)}, "'resolution' must be a number"),
        ({"elevation": np.zeros((3, 3)), "resolution": 0.003, "work_area": np.zeros(3)}, "'work_area' must hold 4"),
        ({"elevation": np.zeros((3, 3)), "resolution": -1.0}, "resolution must be positive"),
        ({"elevation": np.full((3, 3), np.nan), "resolution": 0.003}, "is NaN"),
        ({"elevation": np.zeros((3, 3)), "resolution": 0.003, "work_area": np.array([0, 0, 5, 5.0])}, "inside the map"),
    ],
)
def test_bad_files(tmp_path, content, match):
    path = tmp_path / "bad.npz"
    np.savez(path, **content)
    with pytest.raises(ScenarioFileError, match=match):
        plastr.Scene.load(path)


def test_unreadable_files(tmp_path):
    with pytest.raises(FileNotFoundError):
        plastr.Scene.load(tmp_path / "nope.npz")
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip file at all")
    with pytest.raises(ScenarioFileError, match="not a scenario"):
        plastr.Scene.load(junk)
    single = tmp_path / "single.npy"
    np.save(single, np.zeros((3, 3)))
    with pytest.raises(ScenarioFileError, match="single array"):
        plastr.Scene.load(single)


def test_pickle_round_trip(scene0):
    import pickle

    s = pickle.loads(pickle.dumps(scene0))
    assert type(s) is plastr.Scene and s.work_area == scene0.work_area
    assert s.elevation_map == scene0.elevation_map and s.trowel == scene0.trowel
