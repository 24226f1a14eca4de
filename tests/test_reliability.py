"""Issue 19: nothing fails silently, part 2 — every example of the issue, pinned.

Each test is one example the fuzzing of the newer modules found on main: an interpreter crash,
corrupted state, unbounded work, a silent wrong answer, a raw third-party error, a CLI
traceback, a non-deterministic answer. Calls that crashed the interpreter run in a subprocess
(a regression must fail the test, not kill the worker).
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import exohand as eh
from exohand import control, grasp, tasks
from exohand.cli import main
from exohand.control.calibration import calibrate_fingertip, identifiability
from exohand.exo import drives
from exohand.exo.modules import maestro_module
from exohand.testbed.ideal import IdealPlant

ROOT = Path(__file__).resolve().parents[1]
R = 0.03  # [m]


def _ring(mu: float = 0.5, k: int = 3) -> list[grasp.Contact]:
    out = []
    for j in range(k):
        a = 2.0 * math.pi * j / k
        p = R * np.array([math.cos(a), math.sin(a), 0.2 * (-1) ** j])
        out.append(grasp.Contact(p, -p, mu=mu))
    return out


C3 = _ring()
G = [0.0, -9.81, 0.0]  # [m/s²] gravity in the hand frame (palm up)
W = grasp.gravity_wrench(0.05, G)
BALL_T = np.eye(4)
BALL_T[:3, 3] = [0.09, 0.06, 0.01]  # the tripod's ball in the hand


def _message(call, error=eh.InvalidInputError) -> str:
    with pytest.raises(error) as info:
        call()
    return str(info.value)


def _python(code: str, *, env: dict | None = None, timeout: float = 120.0):
    """Run ``code`` in a fresh interpreter on this checkout (a crash there is a return code)."""
    environ = dict(os.environ, PYTHONPATH=str(ROOT), **(env or {}))
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout, env=environ,
                          check=False)


def _cli(argv, capsys) -> tuple[int, str]:
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's own errors (parse time)
        code = exc.code
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err  # one line, never a traceback
    return code, err[0]


@pytest.fixture(scope="module")
def hand():
    return eh.Hand.default()


@pytest.fixture(scope="module")
def bench():
    return IdealPlant(seed=0)


# ---------------------------------------------------------------------- the error hierarchy
def test_invalid_input_is_also_a_type_error():
    assert issubclass(eh.InvalidInputError, TypeError)
    assert issubclass(eh.InvalidInputError, ValueError)
    with pytest.raises(TypeError, match="contact must be an exohand.grasp.Contact, got None"):
        grasp.friction_margin(None, [0.0, 0.0, 1.0])


# ---------------------------------------------------------------------- crash
def test_huge_facets_no_longer_abort_the_interpreter():
    # facets=10**5 made proxsuite allocate past memory inside C++ ("terminate called without
    # an active exception"): the interpreter died. The force programs now take the exact
    # cones (no facets at all); what still linearises a cone (closure, ε, the primitive
    # wrenches) refuses the size before any allocation, and so does a force program asked for
    # more contacts than it holds — in a fresh interpreter, where an abort is a return code.
    import inspect

    assert "facets" not in inspect.signature(grasp.distribute_forces).parameters
    assert "facets" not in inspect.signature(grasp.capacity).parameters
    run = _python("""
        from exohand import grasp
        from exohand.errors import InvalidInputError
        import math, numpy as np
        cs = [grasp.Contact(0.03 * np.array([math.cos(a), math.sin(a), 0.0]),
                            -np.array([math.cos(a), math.sin(a), 0.0]), mu=0.5)
              for a in (0.0, 2.1, 4.2)]
        calls = [lambda: grasp.force_closure(cs, facets=10**5),
                 lambda: grasp.ferrari_canny(cs, facets=10**5),
                 lambda: grasp.quality.primitive_wrenches(cs, facets=10**5),
                 lambda: grasp.distribute_forces(cs * 10**4, mass=0.05, gravity=[0, -9.81, 0]),
                 lambda: grasp.capacity(cs * 10**4, gravity=[0, -9.81, 0])]
        for call in calls:
            try:
                call()
            except InvalidInputError as exc:
                print("refused:", exc)
    """)
    assert run.returncode == 0, run.stderr
    assert run.stdout.count("refused: facets must be an integer <= 256") == 3, run.stdout
    assert run.stdout.count("refused: contacts must hold at most 32 Contacts") == 2, run.stdout


@pytest.mark.parametrize("call", [
    lambda: grasp.friction_cone_edges(C3[0], 10**9),
    lambda: grasp.force_closure(C3, facets=10**9),
    lambda: grasp.ferrari_canny(C3, facets=10**9),
], ids=["friction_cone_edges", "force_closure", "ferrari_canny"])
def test_huge_facets_are_refused_not_a_memory_error(call):
    assert _message(call).startswith("facets must be an integer <= 256")


# ---------------------------------------------------------------------- state
HOLDING_GRID = np.meshgrid(np.linspace(0.0, 0.6, 4), np.linspace(0.1, 0.7, 4))


@pytest.mark.parametrize("options", ["plain", "holding", "force_feedback"])
def test_fingertip_force_rejected_reading_leaves_no_zero(options, bench):
    from exohand.control.holding import fit_holding

    kwargs = {"plain": {}, "force_feedback": {"force_feedback": 10.0}}.get(options)
    if kwargs is None:
        a, b = HOLDING_GRID
        exo = np.column_stack([a.ravel(), b.ravel()])
        kwargs = {"holding": fit_holding(bench.model, exo, 0.5 * exo + 0.01 * exo ** 2)}
    ctrl = control.FingertipForce(bench.model, 1e-3, **kwargs)
    meas = bench.measure()
    bad = meas._replace(exo=np.array([3.0, 3.0]))  # (3, 3) rad: the exo cannot assemble
    with pytest.raises(eh.AssemblyError):
        ctrl.step(np.zeros(2), None, bad)
    assert ctrl._zero is None and ctrl._guess is None and ctrl._integral == [0.0, 0.0]
    # ... and the next good step is the one a fresh controller makes.
    fresh = control.FingertipForce(bench.model, 1e-3, **kwargs)
    np.testing.assert_array_equal(ctrl.step(np.array([0.1, 0.2]), None, meas),
                                  fresh.step(np.array([0.1, 0.2]), None, meas))


# ---------------------------------------------------------------------- unbounded work
@pytest.mark.parametrize("facets", [16, 32])
def test_linf_epsilon_refuses_a_hull_it_cannot_finish(facets):
    start = time.monotonic()
    message = _message(lambda: grasp.ferrari_canny(C3, norm="Linf", facets=facets))
    assert time.monotonic() - start < 1.0  # refused before qhull starts (it took 10 s / ∞)
    assert f"would hull {(facets + 1) ** 3} points in 6-D" in message
    assert "at most 2500 points (≈ 3 s)" in message and "expect ≈ " in message


@pytest.mark.parametrize("argv, message", [
    (["run", "touchscreen_circle", "--samples", "100000000"],
     "argument --samples: must be an integer <= 100000"),
    (["reproduce", "--workers", "0"], "argument --workers: must be an integer >= 1, got '0'"),
    (["reproduce", "--quick", "--seeds", "1000000000"],
     "argument --seeds: must be an integer <= 100 (≈ 4 min of computing a seed)"),
    (["reproduce", "--quick", "--seeds", "4"], "--quick runs seeds 1-2; give --seeds without"),
    (["reproduce", "--hand", "--markdown", "--headline"],
     "--headline is the README's seed table: not with --hand"),
])
def test_cli_sizes_are_bounded_at_parse_time(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, err = _cli(argv, capsys)
    assert code == 2 and err.startswith(f"exohand: error: {message}")
    assert not list(tmp_path.iterdir())  # nothing made


# ---------------------------------------------------------------------- silent wrong answers
def test_contact_normal_does_not_overflow_to_zero():
    c = grasp.Contact([0.0, 0.0, 0.01], [1e300] * 3, mu=0.5)
    np.testing.assert_allclose(c.normal, np.ones(3) / math.sqrt(3.0), rtol=1e-15)
    assert np.isfinite(c.tangents).all()


@pytest.mark.parametrize("density", [float("nan"), -1.0, 0.0, float("inf")])
def test_object_mass_needs_a_positive_density(density):
    # .mass(density) is gone: an object takes exactly one of mass= or density= when made.
    assert "density must be" in _message(lambda: grasp.Sphere(0.02, density=density))
    assert "mass must be" in _message(lambda: grasp.Sphere(0.02, mass=density))


@pytest.mark.parametrize("make", [lambda: grasp.Sphere(1e-300, mass=1.2),
                                  lambda: grasp.Box((1e-200, 1e-200, 0.1), density=1000.0)],
                         ids=["sphere", "box"])
def test_a_vanishing_object_is_refused_not_a_division_by_zero(make):
    # The fuzz campaign on issue 20's objects: mass / volume with a volume of 0.0 m³.
    assert "has no volume (0.0 m³)" in _message(make)


def test_gravity_is_an_acceleration_and_a_unit_direction_is_refused():
    # The old convention (a unit direction) would silently be a 9.81× lighter load.
    assert "looks like a unit direction" in _message(
        lambda: grasp.gravity_wrench(0.05, [0, -1, 0]))
    np.testing.assert_allclose(W, [0.0, -0.05 * 9.81, 0.0, 0.0, 0.0, 0.0])


def test_motor_limits_must_be_ordered():
    assert _message(lambda: control.MotorLimits((0.6, -0.5))) == (
        "limits must be ordered, lower < upper [rad], got (0.6, -0.5)")


def test_too_short_a_testbed_run_is_refused(capsys, tmp_path):
    code, err = _cli(["run", "fingertip_surface", "--duration", "1e-9", "--out",
                      str(tmp_path / "out")], capsys)
    assert code == 2
    assert err.startswith("exohand: error: --duration: duration must be in [0.457, 120] s "
                          "for 'fingertip_surface' (shorter runs cannot be scored")
    assert not (tmp_path / "out").exists()  # no metrics.json, no NaN
    with pytest.raises(eh.InvalidInputError, match="shorter runs cannot be scored"):
        tasks.run("motor_tracking", duration=1e-3)


def test_identifiability_noise_must_be_a_number(bench):
    qe = np.column_stack([np.linspace(0.1, 0.5, 30), np.linspace(0.2, 0.7, 30)])
    qf = bench.model.exo.finger_angles(qe)
    assert _message(lambda: identifiability(bench.model, qe, qf, noise=float("nan"))) == (
        "noise must be a finite number >= 0 [rad], got nan")


def test_an_unidentifiable_direction_has_no_standard_error(bench):
    # φ (the motion-capture frame's turn) and the MCP sensor zero trade off exactly.
    from exohand.control.calibration import _tip_model

    qf = np.column_stack([np.linspace(0.1, 0.9, 40), np.linspace(0.2, 1.2, 40)])
    L = bench.model.finger.segment_lengths
    tips = _tip_model(np.array([L[0], L[1], 0.0, 0.0, 0.0, 0.0, 0.0]), qf)
    fit = calibrate_fingertip(bench.model, qf, tips + 1e-5 * np.sin(np.arange(80)).reshape(40, 2))
    ident = fit.identifiability
    assert ident.standard_errors[-1] is None and not ident.identifiable[-1]
    assert all(se is None or math.isfinite(se) for se in ident.standard_errors)
    assert ident.condition is None or math.isfinite(ident.condition)


def test_from_model_refuses_a_tip_at_the_last_joint():
    model = pin.buildModelFromUrdf(str(eh.assets.urdf_path("index")))
    joints = ["index_mcp_abad", "index_mcp", "index_pip", "index_dip"]
    # index_distal sits on the DIP axis: the distal direction was NaN.
    assert _message(lambda: eh.Finger.from_model(model, joints=joints, base_frame="index_base",
                                                 tip_frame="index_distal", name="f"),
                    eh.ModelError).startswith(
        "the tip frame 'index_distal' lies at the last joint 'index_dip'")
    ok = eh.Finger.from_model(model, joints=joints, base_frame="index_base",
                              tip_frame="index_tip", name="f")
    assert np.isfinite(ok.distal_direction(np.zeros(4))).all()


def test_hand_exo_module_must_be_its_fingers(hand):
    middle = maestro_module(hand.finger("middle"))
    assert _message(lambda: eh.HandExo(hand, {"index": middle})) == (
        "modules['index'] is the module of finger 'middle', not 'index'")


@pytest.mark.parametrize("option, message", [
    ({"seed": None}, "seed must be an integer >= 0, got None: plans are seeded"),
    ({"samples": 0}, "samples must be an integer >= 1, got 0"),
    ({"keep": 0}, "keep must be an integer >= 1, got 0"),
    ({"cone": float("nan")}, "cone must be an angle in (0, π/2] [rad], got nan"),
    ({"preshape": "x"}, "preshape must be a dict of finger name to joint angles [rad], got 'x'"),
])
def test_plan_grasps_refuses_what_it_used_to_accept(option, message, hand):
    obj = grasp.Sphere(radius=0.02, mass=0.05)
    assert _message(lambda: grasp.plan_grasps(hand, obj, T_hand_object=BALL_T,
                                              **option)).startswith(message)


def test_plan_grasps_seed_defaults_to_zero():
    import inspect

    assert inspect.signature(grasp.plan_grasps).parameters["seed"].default == 0


# ---------------------------------------------------------------------- third-party errors
def test_huge_friction_is_refused_before_linprog():
    assert _message(lambda: grasp.Contact([0, 0, 0.01], [0, 0, -1], mu=1e300)) == (
        "mu must be in [0, 10], got 1e+300")
    assert grasp.force_closure(_ring(10.0))  # the bound itself is usable


def test_from_model_name_must_be_a_string():
    model = pin.buildModelFromUrdf(str(eh.assets.urdf_path("index")))
    assert _message(lambda: eh.Finger.from_model(
        model, joints=["index_mcp"], base_frame="index_base", tip_frame="index_tip",
        name=3)) == "name must be a non-empty string, got 3"


@pytest.mark.parametrize("call, expected", [
    (lambda h, b: grasp.check_grasp(None, grasp.Sphere(0.02, mass=0.05), hand=h),
     "plan must be a GraspPlan (exohand.grasp.plan_grasps), got None"),
    (lambda h, b: drives.maestro_drives(None),
     "module must be an exo module (ExoModule, BuiltFingerExo or ReducedFingerExo), got None"),
    (lambda h, b: drives.reach("index"), "module must be an exo module"),
    (lambda h, b: control.ExoFeedback(None, 1e-3),
     "models must be a ModelSet (exohand.control.nominal_models), got None"),
    (lambda h, b: control.FingertipForce(h, 1e-3), "models must be a ModelSet"),
    (lambda h, b: control.FingertipImpedance(None, 1e-3), "models must be a ModelSet"),
    (lambda h, b: grasp.friction_margin(None, [0, 0, 1]),
     "contact must be an exohand.grasp.Contact, got None"),
    (lambda h, b: grasp.in_cone(object(), [0, 0, 1]), "contact must be an exohand.grasp.Contact"),
    (lambda h, b: grasp.plan_grasps(None, grasp.Sphere(0.02, mass=0.05), T_hand_object=BALL_T),
     "hand must be an exohand.Hand"),
    (lambda h, b: grasp.hand_manipulability(None, {}), "hand must be an exohand.Hand"),
    (lambda h, b: eh.HandExo.maestro(None), "hand must be an exohand.Hand, got None"),
], ids=["check_grasp", "maestro_drives", "reach", "ExoFeedback", "FingertipForce",
        "FingertipImpedance", "friction_margin", "in_cone", "plan_grasps",
        "hand_manipulability", "HandExo.maestro"])
def test_a_wrong_object_names_the_expected_type(call, expected, hand, bench):
    with pytest.raises(TypeError) as info:  # an InvalidInputError, never AttributeError
        call(hand, bench)
    assert isinstance(info.value, eh.InvalidInputError)
    assert str(info.value).startswith(expected)


def test_forces_to_motors_error_path_with_a_non_string_key(hand):
    hx = eh.HandExo.maestro(hand)
    q = {"index": np.radians([0.0, 30.0, 40.0, 20.0])}
    assert _message(lambda: hx.forces_to_motors(q, {3: [0.0, 0.0, 1.0]})) == (
        "forces must be keyed by finger name (a string), got the key 3")


# ---------------------------------------------------------------------- CLI
@pytest.mark.parametrize("content, message", [
    (b"{not json", "not valid JSON"),
    (b'{"caf\xe9": 1}', "not UTF-8 text (invalid byte at offset 5)"),
    (b"[1, 2]", "not a results file of exohand reproduce"),
    (b'{"exo_rmse_pct_fb": {"exohand": 1}}', "metric 'exo_rmse_pct_fb' is missing or malformed"),
])
def test_reproduce_results_file_errors_are_one_line(content, message, capsys, tmp_path):
    path = tmp_path / "results.json"
    path.write_bytes(content)
    code, err = _cli(["reproduce", "--markdown", "--results", str(path)], capsys)
    assert code == 2 and err.startswith(f"exohand: error: --results {path}: {message}")


def test_reproduce_negative_workers(capsys):
    assert _cli(["reproduce", "--quick", "--workers", "-3"], capsys) == (
        2, "exohand: error: argument --workers: must be an integer >= 1, got '-3'")


def test_exo_rom_huge_grid_is_refused_before_any_array(capsys, tmp_path):
    start = time.monotonic()
    code, err = _cli(["exo", "rom", "--grid", "1000", "1000", "1000", "1000", "--out",
                      str(tmp_path / "rom")], capsys)
    assert code == 2 and time.monotonic() - start < 1.0
    assert err == ("exohand: error: --grid 1000 1000 1000 1000: 1000000000000 configurations "
                   "per finger; at most 200000 (≈ 1.5 s and 160 MB for the coverage at the bound)")
    assert not (tmp_path / "rom").exists()


def test_run_motor_tracking_huge_duration(capsys):
    code, err = _cli(["run", "motor_tracking", "--duration", "1e9"], capsys)
    assert code == 2 and err.startswith("exohand: error: argument --duration: must be <= 1e+06")
    code, err = _cli(["run", "motor_tracking", "--duration", "1000"], capsys)
    assert code == 2 and "duration must be in [0.1, 120] s for 'motor_tracking'" in err


def test_grasp_empty_out_is_not_the_current_folder(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert _cli(["grasp", "grasp_pinch", "--out", ""], capsys) == (
        2, "exohand: error: argument --out: must be a folder path, got ''")
    assert not list(tmp_path.iterdir())


def test_one_seed_is_allowed_and_reported_honestly(capsys, tmp_path, monkeypatch):
    from exohand.testbed import experiments

    def fake(*, seeds, quick, executor, progress, blocks, hand=False):  # one seed, without the runs
        assert list(seeds) == [1] and not quick and blocks == ("testbed", "human")
        return ({**{m: {"exohand": 1.5, "sd": 0.0, "seeds": [1.5], "paper": None, "unit": "%"}
                    for m in experiments.RESULT_METRICS}, "timing_s": {"testbed": 1.0}}, [])

    monkeypatch.setattr(experiments, "reproduce_blocks", fake)
    assert main(["reproduce", "--seeds", "1", "--no-figures", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "1 plant seed," in out
    row = next(line for line in out.splitlines() if "exo_rmse_pct_fb " in line)
    assert row.split()[2] == "—"  # no spread: no "sd 0"
    results = json.loads((tmp_path / "results.json").read_text(encoding="utf-8"))
    assert results["exo_rmse_pct_fb"]["seeds"] == [1.5]
    # The results blocks read "mean ± sd over seeds": one seed is refused, not printed ± 0.
    code, err = _cli(["reproduce", "--markdown", "--results", str(tmp_path / "results.json")],
                     capsys)
    assert code == 2 and "one seed has no spread" in err


def test_results_json_never_holds_nan(capsys, tmp_path, monkeypatch):
    from exohand.testbed import experiments

    def fake(*, seeds, quick, executor, progress, blocks, hand=False):
        return ({m: {"exohand": float("nan"), "sd": 0.0, "seeds": [1.0, float("nan")],
                     "paper": None, "unit": "%"} for m in experiments.RESULT_METRICS}, [])

    monkeypatch.setattr(experiments, "reproduce_blocks", fake)
    code, err = _cli(["reproduce", "--seeds", "2", "--no-figures", "--out", str(tmp_path)],
                     capsys)
    assert code == 2 and "results.json: the value at 'exo_rmse_pct_fb.exohand' is not finite" in err
    assert not (tmp_path / "results.json").exists()


def test_zero_surface_normal_is_found_at_load(tmp_path):
    text = eh.assets.task_path("fingertip_surface").read_text(encoding="utf-8")
    path = tmp_path / "surface.toml"
    path.write_text(text.replace("surface_normal = [0.0, -1.0]", "surface_normal = [0.0, 0.0]"),
                    encoding="utf-8")
    assert _message(lambda: tasks.load(path)) == (
        f"{path}: key 'reference.surface_normal' must be a list of 2 numbers, not both zero, "
        "got [0.0, 0.0]")
    path.write_text(text.replace("slide_direction = [-1.0, 0.0]", "slide_direction = [0.0, 2.0]"),
                    encoding="utf-8")
    assert "must not be along 'reference.surface_normal'" in _message(lambda: tasks.load(path))


# ---------------------------------------------------------------------- determinism
PLAN = """
    import hashlib, numpy as np, exohand as eh
    from exohand.grasp import Sphere, plan_grasps
    hand = eh.Hand.default()
    T = np.eye(4); T[:3, 3] = [0.09, 0.06, 0.01]
    plans = plan_grasps(hand, Sphere(radius=0.025, mass=0.05), T_hand_object=T,
                        hand_exo=eh.HandExo.maestro(hand), mu=0.8, seed=3, samples=4, keep=1)
    h = hashlib.sha256()
    for p in plans:
        for f in sorted(p.q):
            h.update(p.q[f].tobytes())
        for name, d in p.forces.items():  # every disturbance's forces and motor commands
            h.update(name.encode())
            h.update(np.ascontiguousarray(d.forces).tobytes())
            for cmds in d.commands.values():
                h.update(np.array([c.motor for c in cmds]).tobytes())
        cap = p.capacity
        h.update(np.array([p.score, *p.quality.values(), *((cap.mass, *(cap.range or ()))
                                                           if cap else ())]).tobytes())
        if cap:
            h.update(repr((cap.binding, cap.direction)).encode())
    print(len(plans), h.hexdigest())
"""


def test_plan_grasps_is_byte_identical_across_processes_and_hash_seeds():
    # Two fresh interpreters with different hash seeds (and environments) at once: proxsuite's
    # last bits used to follow its buffers' addresses (1–2 ULP apart); now Clarabel's, every
    # disturbance's forces and the capacity.
    procs = [subprocess.Popen([sys.executable, "-c", textwrap.dedent(PLAN)], cwd=ROOT,
                              env=dict(os.environ, PYTHONPATH=str(ROOT), PYTHONHASHSEED=seed,
                                       **extra),
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for seed, extra in (("1", {}), ("12345", {"EXOHAND_PAD": "x" * 13}))]
    outs = [p.communicate(timeout=180) for p in procs]
    for (_, err), p in zip(outs, procs, strict=True):
        assert p.returncode == 0, err
    assert outs[0][0] == outs[1][0]
    assert int(outs[0][0].split()[0]) >= 1
