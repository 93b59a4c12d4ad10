import hashlib

import numpy as np
import pytest

import plastr
from conftest import work_mask
from plastr import InvalidTypeError, InvalidValueError, ScenarioFileError
from plastr.episode import run_episode
from plastr.experiments.driver import planner_seed

# blake2b-64 of every wall's float64 array, in order: a change to either generator
# (or to the paper family's calibrated ranges) cannot slip in unnoticed. The margin
# digests are those of the walls before the suites were split (checked against the
# previous release's build).
DIGESTS = {
    "paper": """
        77bc3ee5b0a88249 be7743b75d67b734 5da0f128c96b68aa 0be9bcb12cccd4a9 28fecb84e14e3599 b76c051640876e6f
        d7c8f2b4e84a5f47 99aa57adba101102 70b504cb3d01ba8c bc836440b80b2ae4 535fc066383f931b 93aed11016a2eeaa
        a131a1fc62504b5e 00e6c7050f4ea564 2b24f954009a4cf6 d14cd18e737d5bf1 2bdb6d58d471acbe 1f1cf16a01fc151d
        5150dd0887ad8e91 972f286d88c38891 97ef431d5b858f87 d97b0a224635c128 533b50fbdf37385a 3754f28ea9dfa7bd
        2af7af47474d2a45 a31f82cf9a701e44 699f941183c5aef4 9302f6aa15114aeb 5e7d56bae0c7ba92 40f30c6863df0136
        13e20bf753b7b129 21281f8d1709ea33 0c6ada7bb0baf7e5 0aa086a9ebbaf7f7 0819a6509c349ab3 3239affe0932df0a
        c8c41224c2812d35 9ed8b71e1b879010 fa8d82f0ff258e56 ec05619253d17763 57a8989ba02ce3d7 2544a390c3cbe74c
        75f544d7c953a5bb a820c63c4c3ec32e 8e7a187b4358cbf1 8afcc91c6e327eaf 5243921456835282 269105199bbadd07
        eb2304762fcaf0b3 4cdc2b78d8199215 702747d36968b736 aec0dca865ca266a
    """,
    "margin": """
        10fb4e07c881b573 4d0d430c6bead75f 7f2738012587c83d e22b81e3578a7a18 2f20e523985c8a73 0e706308d1890a58
        1dfdaa54390d493d 64d3c8c93f27dcbf 6586bb8bee64f2ec 6012186c8627cdfc 67465fdda5750c40 376b0162a74884c0
        b45af6f620a7ec1e 64af2c5b99442f00 1524497e8c0d8465 4d79aa979f12e009 3715a7760a404a4c 02cc7e905c36df70
        a5c8c38298510a32 0eeab91b6be4a1aa 1c81f512efbd3f9e 1c75cb7cfd33aa0a 071760706a501c66 76706a3bfebb1d69
        3dadc4fe80d837eb 664bf9e5ae6697df 042de60a6809b229 edac9b01c8b2b778 626e609a3a85373a ac9df47db4876c7b
        d06e7a0cce27e778 28732a646d4a08dc 01d1b2c66d2950f9 bede6af4b2eb325b 3ed6f86a63610928 5032ddc538ba7117
        b559d9e92102d935 a9196398323a3950 935dc6c4baba205c 13825513ff6166ca 381fa6294ff2f6f6 07478d1fa1bd8229
        d9d23cb6228ac15c 65d550b57b6fbb8f 9f00324bcbe21eb6 a57d761d5c19861c c53024494f853eff c7e339ad1ff69f9a
        85e9a76504d5e990 2d7b9d413d40d5ce 17a031cda0f3f0d3 f422083dd5bdd5c6
    """,
}


def digest(scene: plastr.Scene) -> str:
    return hashlib.blake2b(np.ascontiguousarray(scene.elevation_map.data).tobytes(), digest_size=8).hexdigest()


@pytest.mark.parametrize("suite", ["paper", "margin"])
def test_suites_are_pinned(suite):
    assert [digest(s) for s in plastr.scenarios.suite(suite)] == DIGESTS[suite].split()


def test_suites_and_their_geometry():
    assert plastr.scenarios.SUITES == ("paper", "margin")
    assert plastr.scenarios.COUNT == 52
    for scene in list(plastr.scenarios.suite())[::13]:  # the default suite is the paper's
        emap = scene.elevation_map
        assert emap.shape == (229, 292) and emap.resolution == 0.003 and emap.origin == (0.0, 0.0)
        assert scene.work_area == (0.0, 0.0, 0.875, 0.686)
        x0, y0, x1, y1 = scene.work_area
        assert (x1 - x0) * (y1 - y0) == pytest.approx(0.600, abs=5e-4)  # the paper's 0.6 m²
        assert work_mask(emap, scene.work_area).all()  # the map is the work area: no cell outside
        data = emap.data
        assert 0.0 < scene.target_height < 0.006 and data.max() < 0.046
        assert 0.0 < np.mean(np.abs(data - scene.target_height) <= 0.002) < 0.8  # work to do
    a, b = plastr.scenarios.builtin(7), plastr.scenarios.builtin(7, "paper")
    np.testing.assert_array_equal(a.elevation_map.data, b.elevation_map.data)
    assert not np.array_equal(a.elevation_map.data, plastr.scenarios.builtin(8).elevation_map.data)
    # builtin(i) is hand_applied from the suite's seed, with the shipped family
    c = plastr.scenarios.hand_applied(plastr.scenarios.seed(7))
    np.testing.assert_array_equal(a.elevation_map.data, c.elevation_map.data)
    d = plastr.scenarios.generate(plastr.scenarios.seed(7, "margin"))
    np.testing.assert_array_equal(plastr.scenarios.builtin(7, "margin").elevation_map.data, d.elevation_map.data)


def test_margin_suite_is_the_wall_beyond_the_work_area():
    a, b = plastr.scenarios.builtin(7, "margin"), plastr.scenarios.builtin(7, "margin")
    np.testing.assert_array_equal(a.elevation_map.data, b.elevation_map.data)
    assert not np.array_equal(a.elevation_map.data, plastr.scenarios.builtin(8, "margin").elevation_map.data)
    for scene in list(plastr.scenarios.suite("margin"))[::13]:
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


# The paper's simulated Table III rows for the baselines: completed area mean ± std.
PAPER_COMPLETED = {"random": (0.898, 0.040), "high-to-low": (0.926, 0.067), "strips": (0.994, 0.006)}


@pytest.mark.slow
def test_calibration_holds_on_a_subset_of_the_paper_suite():
    """The reduced check of scripts/calibrate_paper_suite.py: on every other paper wall,
    each baseline's mean completed area lies within the paper's ± std of its row (the
    std of a 26-wall mean is a fifth of that), in the paper's order."""
    means = {}
    for name, (target, std) in PAPER_COMPLETED.items():
        finals = []
        for i in range(0, plastr.scenarios.COUNT, 2):
            kwargs = {"seed": planner_seed(f"paper-{i:02d}", 0)} if name == "random" else {}
            finals.append(
                run_episode(plastr.scenarios.builtin(i), plastr.planner(name, **kwargs), 20).final.completed_area
            )
        means[name] = float(np.mean(finals))
        assert abs(means[name] - target) <= std, (name, means[name])
    assert means["random"] < means["high-to-low"] < means["strips"], means


def test_hand_applied_walls_of_other_kinds():
    dense = plastr.scenarios.hand_applied(3, dollops=(30, 30), bands=(0, 0), strokes=(0, 0))
    assert dense.work_area == (0.0, 0.0, 0.875, 0.686)
    big = plastr.scenarios.hand_applied(3, work_width=2.0, work_height=1.5, resolution=0.005, thickness=(0.004, 0.004))
    assert big.elevation_map.shape == (300, 400) and big.work_area == (0.0, 0.0, 2.0, 1.5)
    mean = big.elevation_map.data.mean()
    assert 0.0036 < mean < 0.0044  # as much plaster as was applied, give or take the roughness
    assert plastr.scenarios.FAMILY["dollops"][0] <= plastr.scenarios.FAMILY["dollops"][1]
    # counts and ν per area: dollops alone (no base coat, grain or noise), 4 per 0.6 m²,
    # cover as much of a 3.0 m x 2.5 m wall as of the paper's (had the count not grown
    # with the wall, 12.5 times less)
    area = 3.0 * 2.5 / plastr.scenarios.FAMILY_AREA
    only = dict(dollops=(4, 4), strokes=(0, 0), bands=(0, 0), coverage=(0, 0), grain=(0, 0), noise=(0, 0))
    only.update(outliers=(0, 0), dollop_radius=(0.06, 0.06), resolution=0.01)
    wall = plastr.scenarios.hand_applied(5, work_width=3.0, work_height=2.5, **only)
    small = plastr.scenarios.hand_applied(5, **only)
    assert small.nu == plastr._core.DEFAULT_NU and wall.nu == pytest.approx(plastr._core.DEFAULT_NU * area)
    covered = [float((s.elevation_map.data > 1e-4).mean()) for s in (small, wall)]
    assert 0.5 < covered[1] / covered[0] < 2.0, covered
    # the paper suite's own walls are unchanged (its size is the reference)
    assert np.array_equal(
        plastr.scenarios.hand_applied(plastr.scenarios.seed(3)).elevation_map.data,
        plastr.scenarios.builtin(3).elevation_map.data,
    )
    assert set(plastr.scenarios.FAMILY) >= {"thickness", "base", "dollops", "strokes", "bands", "noise"}


def test_bad_suites_and_families():
    with pytest.raises(InvalidValueError, match="unknown suite 'papr'; the suites are paper, margin"):
        plastr.scenarios.builtin(0, "papr")
    with pytest.raises(InvalidValueError, match="the suites are paper, margin"):
        plastr.scenarios.suite("builtin")
    with pytest.raises(InvalidTypeError, match="suite must be a str"):
        plastr.scenarios.builtin(0, 1)
    with pytest.raises(InvalidValueError, match="index 52 is outside 0..52"):
        plastr.scenarios.builtin(52, "margin")
    with pytest.raises(InvalidValueError, match="index 99 is outside"):
        plastr.scenarios.seed(99)
    with pytest.raises(
        InvalidValueError, match="unknown plaster family range 'dolops'; the ranges are thickness, base"
    ):
        plastr.scenarios.hand_applied(1, dolops=(1, 2))
    with pytest.raises(InvalidValueError, match=r"dollops must lie in \[0.0, 1000.0\], got -1.0"):
        plastr.scenarios.hand_applied(1, dollops=(-1, 2))
    with pytest.raises(InvalidValueError, match="base must lie in"):
        plastr.scenarios.hand_applied(1, base=(0.002, 0.001))
    with pytest.raises(InvalidValueError, match="noise must be finite"):
        plastr.scenarios.hand_applied(1, noise=(0.0, float("nan")))
    with pytest.raises(InvalidTypeError, match="bands must be a range"):
        plastr.scenarios.hand_applied(1, bands=3)
    with pytest.raises(InvalidValueError, match="work_height must lie in"):
        plastr.scenarios.hand_applied(1, work_height=1e4)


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
