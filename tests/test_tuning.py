"""Issue 18: every tuned number is the choice of a committed script on held-out seeds."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from exohand.control import controllers
from exohand.testbed import experiments, tuning
from exohand.testbed import task as testbed_task

ROOT = Path(__file__).resolve().parents[1]


def _committed(name):
    return json.loads((ROOT / "docs" / "tuning" / f"{name}.json").read_text(encoding="utf-8"))


@pytest.mark.parametrize("name", list(tuning.TUNINGS))
def test_committed_choice_was_made_on_held_out_seeds_by_the_full_run(name):
    result = _committed(name)
    assert result["name"] == name and not result["quick"]
    assert all(seed >= 101 for seed in result["seeds"])
    eligible = [r for r in result["rows"] if r["eligible"]]
    best = min(eligible, key=lambda r: float(r["score"]))
    assert result["choice"] == {k: best[k] for k in result["choice"]}


def test_shipped_constants_are_the_committed_choices():
    assert (controllers.KP, controllers.KI) == tuple(_committed("pi_gains")["choice"].values())
    assert (controllers.KP_LINEAR, controllers.KI_LINEAR) == tuple(
        _committed("linear_gains")["choice"].values())
    assert controllers.RHO == _committed("rho")["choice"]["rho"]
    assert experiments.FORCE_FEEDBACK == _committed("force_feedback")["choice"]["gain"]
    tasks = {t.name: t for t in testbed_task.testbed_tasks()}
    surface = tasks["fingertip_surface"].reference
    assert surface["stiffness"][0] == _committed("surface_stiffness")["choice"]["k_t"]
    # the hand pinch's tangential stiffness is the surface task's K_t (not tuned apart)
    from exohand.testbed import hand_experiments

    assert hand_experiments.TANGENTIAL_STIFFNESS == _committed("surface_stiffness")["choice"][
        "k_t"]
    assert all(v["tangential_stiffness"] == hand_experiments.TANGENTIAL_STIFFNESS
               for v in hand_experiments.PINCH_VARIANTS.values())
    assert surface["surface_point"][1] == _committed("surface_plate")["choice"]["face_y_m"]
    for name, value in (("physics_step", experiments.PHYSICS_STEP),
                        ("surface_physics_step", experiments.SURFACE_PHYSICS_STEP)):
        assert value == _committed(name)["choice"]["physics_step_s"]


def test_the_experiments_plants_run_at_the_chosen_physics_step(monkeypatch):
    """The step reaches MuJoCo (and a values override still wins, as tests use it)."""
    monkeypatch.setattr(experiments, "PHYSICS_STEP", 5e-4)
    plant = experiments._mujoco("mujoco", 1, settle=0.0)
    assert plant.model.opt.timestep == 5e-4 and plant.substeps == 2
    plant = experiments._mujoco("mujoco", 1, settle=0.0, step=1e-3)
    assert plant.model.opt.timestep == 1e-3 and plant.substeps == 1
    plant = experiments._mujoco("mujoco", 1, settle=0.0, values={"timestep": 2.5e-4})
    assert plant.model.opt.timestep == 2.5e-4 and plant.substeps == 4


def test_every_tuning_runs_in_its_quick_form(tmp_path):
    out = subprocess.run([sys.executable, "-m", "exohand.testbed.tuning", "all", "--quick",
                          "--out", str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    for name in tuning.TUNINGS:
        result = json.loads((tmp_path / f"{name}.json").read_text(encoding="utf-8"))
        assert result["quick"] and result["choice"]
