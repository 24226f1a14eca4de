import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import exohand as eh
from exohand.cli import main

ROOT = Path(__file__).resolve().parents[1]


def test_help(capsys):
    with pytest.raises(SystemExit) as info:
        main(["--help"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    for command in ("demo", "urdf", "view"):
        assert command in out


def test_demo_prints_tables_and_writes_json(tmp_path, capsys, index):
    assert main(["demo", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "Fingertip position" in out and "[m/rad]" in out and "force [N]" in out
    data = json.loads((tmp_path / "demo.json").read_text())
    q = np.radians([5.0, 30.0, 40.0, 20.0])
    np.testing.assert_allclose(data["fingertip_m"], index.fingertip(q), atol=0)
    np.testing.assert_allclose(data["jacobian_m_per_rad"], index.jacobian(q), atol=0)
    np.testing.assert_allclose(data["fingertip_force_N"],
                               index.fingertip_force(q, [0.0, 0.10, 0.05, 0.02]), atol=0)
    assert str(tmp_path.resolve()) in out


def test_demo_error_exit_code(capsys, tmp_path):
    assert main(["demo", "--q-deg", "0", "0", "0", "0", "--out", str(tmp_path)]) == 2
    assert "exohand: error: fingertip_force" in capsys.readouterr().err


def test_urdf_command_regenerates(tmp_path, capsys):
    assert main(["urdf", "--out", str(tmp_path)]) == 0
    for name in ("index", "middle", "thumb", "hand"):
        assert (tmp_path / f"{name}.urdf").read_text() == eh.assets.urdf_path(name).read_text()


def test_console_script_runs():
    exe = Path(sys.executable).parent / "exohand"
    run = subprocess.run([str(exe), "--version"], capture_output=True, text=True, check=True)
    assert run.stdout.strip() == f"exohand {eh.__version__}"


@pytest.mark.parametrize("script", sorted((ROOT / "examples").glob("*.py")), ids=lambda p: p.name)
def test_example_runs(script, tmp_path):
    # The examples import exohand from the checkout under test, not whichever one is
    # installed (they run in tmp_path, where the current folder does not put it on the path).
    path = os.pathsep.join([str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONPATH=path)
    run = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                         cwd=tmp_path, env=env, timeout=120, check=False)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip()


def test_exo_rom_command_writes_report_and_figure(tmp_path, capsys):
    assert main(["exo", "rom", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "fitted (default): coverage 98.6 %" in out and "start of the fit: coverage" in out
    data = json.loads((tmp_path / "rom.json").read_text())
    for name, coverage in (("index", 0.986), ("middle", 0.963), ("thumb", 1.0)):
        assert round(data["results"][name]["fitted (default)"]["coverage"], 3) == coverage
        assert (tmp_path / f"rom_{name}.png").stat().st_size > 1000


def test_exo_rom_command_thumb_grid(tmp_path, capsys):
    assert main(["exo", "rom", "--finger", "thumb", "--grid", "3", "3", "1", "3", "3",
                 "--out", str(tmp_path)]) == 0
    assert "over 81 finger configurations" in capsys.readouterr().out


def test_exo_fit_command(tmp_path, capsys):
    args = ["exo", "fit", "--finger", "middle", "--candidates", "4", "--rounds", "2",
            "--seed", "1", "--hand-length", "0.2", "--out", str(tmp_path)]
    assert main(args) == 0
    captured = capsys.readouterr()
    assert "ExoGeometry(" in captured.out and "fit [" in captured.err
    data = json.loads((tmp_path / "geometry_middle.json").read_text())
    assert data["coverage_after"] >= data["coverage_before"]


def test_run_command_writes_results(tmp_path, capsys):
    assert main(["run", "touchscreen_circle", "--samples", "12", "--out", str(tmp_path)]) == 0
    captured = capsys.readouterr()
    assert "max fingertip error" in captured.out and str(tmp_path.resolve()) in captured.out
    assert "samples [" in captured.err  # the progress bar
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["samples"] == 12 and metrics["max_position_error_m"] < 1e-9
    assert (tmp_path / "fig4_fingertip.png").stat().st_size > 1000


def test_run_command_reports_bad_task(capsys):
    assert main(["run", "juggling"]) == 2
    assert "unknown task 'juggling'" in capsys.readouterr().err


def test_grasp_sweep_markdown_formats_a_results_file(capsys):
    """`exohand grasp-sweep --markdown --results F` prints the committed run's block, its
    agreement tables with it; options that would rerun the sweep are refused."""
    from exohand.grasp import sweep as sw

    path = ROOT / "docs" / "grasp_sweep.json"
    assert main(["grasp-sweep", "--markdown", "--results", str(path)]) == 0
    rows, settings = sw.from_json(json.loads(path.read_text(encoding="utf-8")))
    out = capsys.readouterr().out
    assert out == sw.markdown(rows, settings) and "MuJoCo's check of each cell's best plan" in out
    assert main(["grasp-sweep", "--markdown", "--results", str(path), "--no-agreement"]) == 2
    assert "--no-agreement would be ignored" in capsys.readouterr().err


def test_grasp_an_object_with_mujocos_check(capsys):
    """`exohand grasp OBJECT --check` prints each plan's MuJoCo verdict, the one check_plan
    gives for the plan the planner returns; a grasp task refuses --check."""
    from exohand import grasp
    from exohand.grasp.sweep import check_plan

    assert main(["grasp", "golf_ball", "--grasp", "lateral", "--exo", "none", "--samples",
                 "2", "--check"]) == 0
    out = capsys.readouterr().out
    hand, ball = eh.Hand.default(), grasp.objects.load("golf_ball")
    plans = grasp.plan_grasps(hand, ball, grasp="lateral", mu=0.8, samples=2, seed=0)
    assert "MuJoCo at 0.9x / 1.5x / 2x the capacity" in out and len(plans) >= 1
    table = out.split("----", 1)[1].splitlines()[1:]  # the rows below the header's rule
    assert len(table) == len(plans)
    for rank, (plan, line) in enumerate(zip(plans, table, strict=True), start=1):
        verdict = check_plan(plan, ball, hand=hand).verdict
        assert line.split()[0] == str(rank)
        assert f"{1e3 * plan.capacity.mass:.0f}" in line and line.rstrip().endswith(verdict)
    assert main(["grasp", "grasp_tripod", "--check"]) == 2
    assert "--check checks an object's plans" in capsys.readouterr().err


def test_reproduce_markdown_formats_a_results_file(tmp_path, capsys):
    from exohand.testbed.experiments import RESULT_METRICS, markdown

    results = {m: {"exohand": 1.0 + i, "sd": 0.5, "seeds": [0.5 + i, 1.5 + i], "paper": None,
                   "unit": "%"} for i, m in enumerate(RESULT_METRICS)}
    path = tmp_path / "results.json"
    path.write_text(json.dumps(results))
    assert main(["reproduce", "--markdown", "--results", str(path)]) == 0
    assert capsys.readouterr().out == markdown(results)
    assert main(["reproduce", "--results", str(path)]) == 2
    assert "--results needs --markdown" in capsys.readouterr().err
