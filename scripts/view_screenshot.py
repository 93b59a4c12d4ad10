"""The README's picture of the 3-D view: the robot demo on the simulated cell
(``plastr trowel --robot sim --camera world --actions 8``) replayed into a recording
(plastr.robot.view, the layout it opens with), and Rerun's own viewer drawing it into a
PNG (``rerun --screenshot-to``), the recording played to its end. The arm is drawn from
its URDF's meshes where example-robot-data is installed (the ``test`` extra, or
``PLASTR_UR10_URDF``: see plastr.robot.view), else as a line through its joints.

The viewer needs a display and a Vulkan driver; on a machine without either, a virtual
one (Xvfb) and Mesa's software renderer (lavapipe) do:

    apt-get install xvfb mesa-vulkan-drivers
    xvfb-run -s "-screen 0 1600x1000x24" .venv/bin/python scripts/view_screenshot.py OUT \\
        [--png docs/figures/view.png]
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
from pathlib import Path

import rerun.blueprint as rrb
from PIL import Image

from plastr.cli import main as plastr
from plastr.robot.view import View


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("out", type=Path, help="a folder for the run, the recording and the layout")
    p.add_argument("--png", type=Path, default=Path("docs/figures/view.png"))
    p.add_argument("--size", default="1400x900", help="the window, in logical points")
    a = p.parse_args()
    run, rrd, rbl = a.out / "run", a.out / "trowel.rrd", a.out / "screenshot.rbl"
    if run.exists():
        shutil.rmtree(run)
    if plastr(["trowel", "--robot", "sim", "--camera", "world", "--actions", "8", "--out", str(run)]) != 0:
        sys.exit("the run failed")
    view = View.of_run(run, rrd)
    view.close()
    # the recording's own layout, played at once to its end: the last sweep, the arm at
    # the end of its stroke, the wall as it was left and the whole of each plot
    played = rrb.TimePanel(state="collapsed", timeline="time", playback_speed=1e4, loop_mode="off")
    view.blueprint(played, tooltips=False).save("plastr", str(rbl))
    rerun = Path(sys.executable).parent / "rerun"
    # the viewer's warnings on example-robot-data's COLLADA files (duplicate ids) would
    # show as notices over the picture
    env = {**os.environ, "RUST_LOG": "warn,re_renderer::importer::dae=error"}
    cmd = [str(rerun), str(rrd), str(rbl), "--window-size", a.size, "--screenshot-to", str(a.png)]
    subprocess.run(cmd, check=True, env=env)
    # the viewer draws at twice the logical size (its pixels per point); the README's
    # picture is kept at the logical one
    w, h = (int(v) for v in a.size.split("x"))
    Image.open(a.png).resize((w, h), Image.LANCZOS).save(a.png, optimize=True)
    print(f"wrote {a.png}")


if __name__ == "__main__":
    main()
