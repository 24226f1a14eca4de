"""Render the README's picture: the hand wearing the exo, holding the tripod task's sphere.

Run: .venv/bin/python docs/scripts/render_picture.py [OUT.png]
Plans the shipped ``grasp_tripod`` task, draws the best plan in meshcat (hand, exo with every
loop closed, the object, contacts, friction cones and forces) and takes a screenshot with
headless Chromium (Debian's ``chromium``). Writes docs/img/hand_exo_grasp.png by default.
"""

import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import exohand as eh
from exohand.viz import GraspScene, Viewer

OUT = Path(__file__).resolve().parents[1] / "img" / "hand_exo_grasp.png"
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
         "--virtual-time-budget=8000", "--disable-quic", "--no-first-run", "--hide-scrollbars",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--window-size=900,560"]


def main(out: Path = OUT) -> Path:
    """Plan, draw and screenshot; return the PNG written."""
    chromium = shutil.which("chromium")
    if chromium is None:
        sys.exit("headless Chromium not found (apt-get install chromium)")
    result = eh.tasks.run("grasp_tripod")
    if not result.plans:
        sys.exit(f"the tripod task found no plan: {result.plans.why}")
    with Viewer("hand_exo") as viewer, tempfile.TemporaryDirectory() as tmp:
        scene = GraspScene(viewer, result, force_scale=0.01)  # [m/N]
        viewer.frame_camera([scene.q], margin=0.75)
        for node in ("/Axes", "/Grid"):  # the world's 0.5 m axes dwarf a hand
            viewer.scene[node].set_property("visible", False)
        subprocess.run([chromium, *FLAGS, f"--user-data-dir={tmp}/profile",
                        f"--screenshot={out}", viewer.url], capture_output=True, timeout=120,
                       check=True)
    _crop_controls(out)
    print(f"wrote {out}")
    return out


def _crop_controls(png: Path) -> None:
    """Cut meshcat's "Open Controls" bar (the top 20 px) off the screenshot."""
    import matplotlib.image as mpimg

    mpimg.imsave(png, mpimg.imread(png)[20:])


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else OUT)
