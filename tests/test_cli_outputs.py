"""Issue 12: the CLI checks every output location first, never loses work, runs every task."""

import json
import subprocess
import sys
import time

import pytest

from exohand import tasks
from exohand.cli import main

EXE = [sys.executable, "-m", "exohand.cli"]


def _err_line(capsys) -> str:
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


def test_reproduce_to_an_existing_file_fails_fast(tmp_path):
    target = tmp_path / "results.txt"
    target.write_text("keep me\n", encoding="utf-8")
    start = time.monotonic()
    proc = subprocess.run([*EXE, "reproduce", "--out", str(target)], capture_output=True,
                          text=True, timeout=60)
    elapsed = time.monotonic() - start
    assert proc.returncode == 2
    assert proc.stderr == f"exohand: error: --out {target}: exists and is not a folder\n"
    assert proc.stdout == ""  # nothing ran
    # Refused before any job: minutes of reproduce would show (no speed claim: loaded CI
    # machines take seconds just to start Python and import).
    assert elapsed < 30.0
    assert target.read_text(encoding="utf-8") == "keep me\n"


@pytest.mark.parametrize("command", [["reproduce"], ["urdf"], ["demo"], ["run", "fingertip_line"],
                                     ["exo", "rom"], ["exo", "fit"]])
def test_unwritable_out_folders(command, tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("", encoding="utf-8")
    assert main([*command, "--out", str(blocker / "sub")]) == 2
    assert _err_line(capsys) == (
        f"exohand: error: --out {blocker / 'sub'}: cannot write results there (Not a directory)")
    assert main([*command, "--out", str(blocker)]) == 2
    assert _err_line(capsys) == f"exohand: error: --out {blocker}: exists and is not a folder"


@pytest.mark.parametrize("argv, message", [
    (["demo", "--q-deg", "0", "95", "0", "0"],
     "--q-deg: joint 'index_mcp' = 95° is outside its range [-30, 90]°"),
    (["demo", "--tau", "nan", "0", "0", "0"], "argument --tau: must be a finite number, got 'nan'"),
    (["run", "fingertip_line", "--duration", "-1"], "argument --duration: must be > 0, got '-1'"),
    (["run", "fingertip_line", "--seconds", "-2"], "argument --seconds: must be >= 0, got '-2'"),
    (["run", "fingertip_line", "--samples", "-5"],
     "argument --samples: must be an integer >= 1, got '-5'"),
    (["run", "touchscreen_circle", "--samples", "1"], "samples must be an integer >= 2, got 1"),
    (["grasp", "grasp_pinch", "--samples", "0"],
     "argument --samples: must be an integer >= 1, got '0'"),
    (["view", "index", "--seconds", "-1"], "argument --seconds: must be >= 0, got '-1'"),
    (["exo", "fit", "--seed", "-1"], "argument --seed: must be an integer >= 0, got '-1'"),
    (["exo", "fit", "--candidates", "0"],
     "argument --candidates: must be an integer >= 1, got '0'"),
    (["exo", "rom", "--grid", "0", "2", "2", "2"],
     "argument --grid: must be an integer >= 1, got '0'"),
    (["urdf", "--out", "x", "--hand-length", "inf"],
     "argument --hand-length: must be a finite number, got 'inf'"),
    (["run", "motor_tracking", "--samples", "10"],
     "--samples applies to fingertip-path tasks; 'motor_tracking' is a testbed task that runs "
     "for its duration_s at 1 kHz (use --duration)"),
    (["run", "nope"], "unknown task 'nope'; expected one of: " + ", ".join(tasks.names())),
    (["run", "motor_tracking", "--view"],
     "--view animates fingertip-path tasks and replays the hand plant's runs "
     "(hand_grasp_hold, hand_pinch_force); 'motor_tracking' is a single-finger testbed task"),
    (["view", "pinky"], "unknown model 'pinky'; expected one of: hand, hand_exo, index, "
                        "index_exo, middle, middle_exo, thumb, thumb_exo"),
])
def test_out_of_range_values_exit_2_with_one_line(argv, message, capsys, tmp_path,
                                                  monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as info:
        code = main(argv)
        raise SystemExit(code)
    assert info.value.code == 2
    assert _err_line(capsys) == f"exohand: error: {message}"
    assert not (tmp_path / "exohand-results").exists()  # rejected before any output


@pytest.mark.parametrize("name", tasks.names())
def test_every_shipped_task_runs(name, tmp_path, capsys, monkeypatch):
    task = tasks.load(name)
    grasp = type(task).__name__ == "GraspTask"
    short = ["--samples", "8"] if isinstance(task, tasks.FingertipPathTask) else (
        ["--samples", "2"] if grasp else [])
    timed = [] if grasp else ["--duration", "1.2"]
    figures = [] if name in ("touchscreen_circle", "exo_joint_tracking") else ["--no-figures"]
    out = tmp_path / name
    replayed = []
    view = []
    if getattr(task, "protocol", None) in ("hand_pinch_force", "hand_grasp_hold"):
        # --view replays the first variant's recorded frames (the viewer stubbed: no server)
        from exohand.viz import viewer

        monkeypatch.setattr(viewer, "view_hand_run",
                            lambda traces, **kw: replayed.append((traces, kw)))
        view = ["--view", "--seconds", "0"]
    assert main(["run", name, *timed, *short, *figures, *view, "--out", str(out)]) == 0
    if view:
        (traces, kw), = replayed
        assert kw["prefix"] == "chain/" and kw["seconds"] == 0.0
        # (≥ the close and the blend, 0.7 s at 30 frames a second: a hold stops once dropped)
        assert traces["chain/frames_q"].shape[0] == len(traces["chain/frames_t_s"]) > 20
    metrics = json.loads((out / ("grasps.json" if grasp else "metrics.json"))
                         .read_text(encoding="utf-8"))
    assert metrics
    assert f"in {out.resolve()}" in capsys.readouterr().out
    if not figures:
        assert list(out.glob("*.png"))
    assert not list(out.glob(".*.tmp"))  # atomic writes leave no temporary files


def test_help_shows_defaults_and_every_command_works(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    top = capsys.readouterr().out
    for argv, default in ((["demo"], "(default: exohand-results/demo)"),
                          (["urdf"], "(default: 0.19)"), (["exo", "rom"], "(default: "),
                          (["exo", "fit"], "(default: the shipped fit's"),
                          (["run"], "(default: the task's"),
                          (["reproduce"], "(default: exohand-results/reproduce)"),
                          (["view"], "(default: run until Ctrl-C or SIGTERM)")):
        assert argv[0] in top
        with pytest.raises(SystemExit) as info:
            main([*argv, "--help"])
        assert info.value.code == 0
        assert default in " ".join(capsys.readouterr().out.split())
    assert main(["exo"]) == 0  # a group without its subcommand prints its own help
    assert "rom" in capsys.readouterr().out
