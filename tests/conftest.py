import signal

import numpy as np
import pytest

import plastr

# A shell that starts the tests in the background (nohup, `&`, some CI runners) leaves
# SIGINT ignored, and Python then keeps it ignored: the Ctrl-C tests would wait for an
# interrupt that never comes. Take Python's own handler back (children inherit it as
# the default action, so the CLI under test gets its KeyboardInterrupt too).
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


def pytest_collection_modifyitems(items):
    """The slow tests first: on two workers (scripts/test.sh) they start at once on both
    and the many short ones fill in behind them, instead of one slow test ending the run
    alone on one worker while the other waits."""
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)


@pytest.fixture(scope="session")
def ray_cluster():
    """One local Ray cluster of 2 CPUs for the worker's Ray tests (starting one takes
    seconds): the tests that take it are in the xdist_group "ray", so they share it.
    Its workers run at the tests' priority: Ray starts them at nice 15
    (RAY_worker_niceness), and beside the other pytest worker on two cores a task then
    took 30 times as long (0.6 s -> 18.6 s), most of the test command's spread."""
    import os

    if os.environ.get("PLASTR_REQUIRE_RAY") == "1":
        import ray
    else:
        ray = pytest.importorskip("ray")
    before = os.environ.get("RAY_worker_niceness")
    os.environ["RAY_worker_niceness"] = "0"  # read by the raylet ray.init starts
    try:
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    finally:
        if before is None:
            del os.environ["RAY_worker_niceness"]
        else:
            os.environ["RAY_worker_niceness"] = before
    yield ray
    ray.shutdown()


@pytest.fixture(scope="session")
def scene0() -> plastr.Scene:
    return plastr.scenarios.builtin(0, "margin")


def work_mask(emap: plastr.ElevationMap, work_area) -> np.ndarray:
    """Cells whose centres lie in the work area, computed independently of plastr."""
    rows, cols = emap.shape
    ox, oy = emap.origin
    x = ox + (np.arange(cols) + 0.5) * emap.resolution
    y = oy + (np.arange(rows) + 0.5) * emap.resolution
    x0, y0, x1, y1 = work_area
    return ((y >= y0) & (y < y1))[:, None] & ((x >= x0) & (x < x1))[None, :]


def local_coords(emap: plastr.ElevationMap, start, goal):
    """(s, t) of every cell centre in the frame of a sweep: s along it, t across."""
    rows, cols = emap.shape
    ox, oy = emap.origin
    x = ox + (np.arange(cols) + 0.5) * emap.resolution
    y = oy + (np.arange(rows) + 0.5) * emap.resolution
    X, Y = np.meshgrid(x, y)
    d = np.subtract(goal, start)
    length = np.hypot(*d)
    u = d / length
    dx, dy = X - start[0], Y - start[1]
    return dx * u[0] + dy * u[1], -dx * u[1] + dy * u[0], length
