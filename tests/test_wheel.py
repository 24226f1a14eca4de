"""A wheel built from this checkout carries its URDFs and tasks and loads the hand from them."""

import json
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_wheel_ships_data_and_loads_hand(tmp_path):
    dist = tmp_path / "dist"
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
         "-w", str(dist), str(ROOT)],
        check=True, capture_output=True, text=True)
    (wheel,) = dist.glob("exohand-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    for name in ("index", "middle", "thumb", "hand"):
        assert f"exohand/_data/urdf/{name}.urdf" in names
    assert "exohand/_data/tasks/README.md" in names
    assert "exohand/_data/tasks/touchscreen_circle.toml" in names
    assert "exohand/_data/urdf/index_exo.urdf" in names
    assert "exohand/py.typed" in names

    # A fresh environment with only the wheel installed; the pinned dependencies come from
    # this environment's site-packages, added after the new environment's own.
    env_dir = tmp_path / "env"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(env_dir)], check=True)
    python = env_dir / "bin" / "python"
    subprocess.run(
        [sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps", "-q",
         str(wheel)],
        check=True, capture_output=True, text=True)
    where = "import sysconfig; print(sysconfig.get_path('purelib'))"
    site = subprocess.run([str(python), "-c", where],
                          check=True, capture_output=True, text=True).stdout.strip()
    deps = sysconfig.get_path("purelib")
    (Path(site) / "zz_deps.pth").write_text(f"import site; site.addsitedir({deps!r})\n")

    probe = (
        "import json, exohand as eh, numpy as np\n"
        "h = eh.Hand.default()\n"
        "t = eh.tasks.load('touchscreen_circle')\n"
        "print(json.dumps({'file': eh.__file__, 'urdf': str(eh.assets.urdf_dir()),\n"
        "  'tasks': str(eh.assets.tasks_dir()), 'task': t.source,\n"
        "  'tip': h.finger('index').fingertip(np.zeros(4)).tolist()}))\n"
    )
    run = subprocess.run([str(python), "-c", probe], cwd=tmp_path, check=True,
                         capture_output=True, text=True)
    out = json.loads(run.stdout.strip().splitlines()[-1])
    assert out["file"].startswith(site)
    assert out["urdf"] == str(Path(site) / "exohand" / "_data" / "urdf")
    assert out["tasks"] == str(Path(site) / "exohand" / "_data" / "tasks")
    assert out["task"] == str(Path(out["tasks"]) / "touchscreen_circle.toml")
    assert abs(out["tip"][0] - (0.245 + 0.143 + 0.097) * 0.19) < 1e-15
