"""Resident memory over a long experiment: the full-scale run of the test
``tests/test_hardening.py::test_memory_stays_flat_over_an_experiment`` (which runs 200
episodes), here 1000 episodes (50 paper walls x 20 seeds, strips, 2 actions each, in
this process) after a warm-up of 2. Exits 1 when the growth passes the bound.

    .venv/bin/python benches/memory.py [--walls 50] [--seeds 20] [--bound-mib 64]

What an experiment keeps is its records (a few kB each, for the reports), so the
growth over 1000 episodes stays far below the bound; a leak of a map per episode
(about 0.3 MB for a paper wall) would pass it.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import plastr


def rss_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--walls", type=int, default=50)
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--bound-mib", type=float, default=64.0)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        plastr.run_experiment(
            out / "warm", count=2, planners="strips", actions=2, workers=1, progress=False, pictures=False
        )
        before, t0 = rss_bytes(), time.perf_counter()
        exp = plastr.run_experiment(
            out / "big",
            count=args.walls,
            planners="strips",
            actions=2,
            seeds=f"0-{args.seeds - 1}",
            workers=1,
            progress=False,
            pictures=False,
        )
        grown = rss_bytes() - before
    n = len(exp.records)
    print(
        f"{n} episodes in {time.perf_counter() - t0:.1f} s: resident memory grew by {grown / 2**20:.1f} MiB "
        f"({grown / n / 1024:.1f} kB an episode; bound {args.bound_mib:g} MiB)"
    )
    return 0 if grown < args.bound_mib * 2**20 else 1


if __name__ == "__main__":
    sys.exit(main())
