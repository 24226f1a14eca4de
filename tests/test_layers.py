"""The import contract (pyproject.toml's [tool.importlinter]): layers, the plant's independence,
no circles; and a check that it can fail."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LINT = Path(sys.executable).with_name("lint-imports")

pytestmark = pytest.mark.skipif(not LINT.exists(), reason="import-linter (the dev extra) absent")


def _lint(cwd: Path) -> subprocess.CompletedProcess:
    # lint-imports finds the package on the path from cwd (the copy under test first).
    return subprocess.run([str(LINT), "--config", str(cwd / "pyproject.toml"), "--no-cache"],
                          cwd=cwd, capture_output=True, text=True, timeout=120,
                          env={"PYTHONPATH": str(cwd), "PATH": ""})


@pytest.fixture(scope="module")
def copy(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("layers")
    shutil.copytree(ROOT / "exohand", out / "exohand",
                    ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", out / "pyproject.toml")
    return out


def test_contracts_hold_on_the_package():
    res = _lint(ROOT)
    assert res.returncode == 0, res.stdout + res.stderr
    assert " 0 broken" in res.stdout and "BROKEN" not in res.stdout


def _with_import(copy: Path, module: str, line: str) -> subprocess.CompletedProcess:
    path = copy / "exohand" / module
    original = path.read_text(encoding="utf-8")
    try:
        # appended at the end of the module, inside a function: a function-level import counts
        path.write_text(original + f"\n\ndef _added():\n    {line}\n", encoding="utf-8")
        return _lint(copy)
    finally:
        path.write_text(original, encoding="utf-8")


@pytest.mark.parametrize(("module", "line", "broken"), [
    # a circle across layers: the finger model reaching up to the experiments
    ("hand/finger.py", "from ..testbed import experiments  # noqa", "Layers"),
    # the plant reaching into the controllers' models
    ("testbed/plant.py", "from ..control import nominal  # noqa", "The plant"),
    # the hand plant reaching into the grasp models (it takes the object as plain data)
    ("testbed/hand_plant.py", "from ..grasp import objects  # noqa", "The plant"),
    # a circle inside a folder: drives <-> rom (dissolved by exo/drive_specs.py)
    ("exo/rom.py", "from . import drives  # noqa", "No circles"),
])
def test_an_added_import_breaks_its_contract(copy, module, line, broken):
    res = _lint(copy)
    assert res.returncode == 0, res.stdout  # the unmodified copy passes
    res = _with_import(copy, module, line)
    assert res.returncode != 0
    broken_lines = [ln for ln in res.stdout.splitlines() if ln.endswith("BROKEN")]
    assert any(ln.startswith(broken) for ln in broken_lines), res.stdout


def test_only_the_plants_and_the_grasp_physics_check_import_mujoco():
    # The grasp physics check must be physics independent of exohand's maps too (it is no plant:
    # no controller runs on it, and it reads only the plan and the hand's URDF).
    root = ROOT / "exohand"
    users = sorted(str(p.relative_to(root)) for p in root.rglob("*.py")
                   if "import mujoco" in p.read_text(encoding="utf-8"))
    assert users == ["grasp/physics.py", "testbed/hand_plant.py", "testbed/plant.py"]
