"""Issues 12 and 19: fuzz the public API. Only exohand errors, never a NaN or inf in an output.

Seeded (``derandomize=True``), bounded (``max_examples`` per test). Inputs mix plausible values
(finite floats near the models' range, arrays of the right shape, batches) with everything a
caller might pass by mistake: NaN, ±inf, 1e308, complex numbers, numeric strings, booleans,
None, object arrays, wrong shapes, wrong objects, huge sizes.

Issue 19 adds the newer modules (grasp, exo.hand_exo, exo.drives, hand.hand_ik,
Finger.from_model, control, the task runners) through :mod:`tests.fuzz_targets`, shared with
``benchmarks/fuzz_campaign.py``: after every raised error the stateful object (a controller, a
ForceQP, a HandIK) must be as it was, and the calls that reach C++ solvers with caller-sized
problems run in a subprocess, where an interpreter abort is a return code, not a lost worker.
"""

from __future__ import annotations

import copy
import functools
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import exohand as eh
from exohand import control, tasks
from exohand.exo import linkage, loops, statics
from exohand.testbed import experiments
from exohand.testbed.ideal import IdealPlant as Testbed
from tests import fuzz_targets as FT

CALLS = {"n": 0}

HAND = eh.Hand.default()
INDEX = HAND.finger("index")
THUMB = HAND.finger("thumb")
EXO = eh.FingerExo.maestro(INDEX)
REDUCED = eh.FingerExo.maestro(INDEX, actuated=("mcp", "pip"))
BENCH = Testbed(seed=0)
LOOPS = loops.ClosedLoopModel.from_urdf(eh.assets.urdf_path("index_exo"))


def fuzz(max_examples: int):
    return settings(max_examples=max_examples, derandomize=True, deadline=None, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                           HealthCheck.filter_too_much])


def _finite(value) -> bool:
    if value is None or isinstance(value, (str, bool)):
        return True
    if isinstance(value, dict):
        return all(_finite(v) for v in value.values())
    if isinstance(value, (tuple, list)):
        return all(_finite(v) for v in value)
    if isinstance(value, (int, float, np.number)):
        return math.isfinite(float(value))
    if isinstance(value, np.ndarray):
        return value.dtype.kind not in "fc" or bool(np.isfinite(value).all())
    if hasattr(value, "_asdict"):
        return _finite(tuple(value))
    return True  # models and other objects


def check(call, *args, **kwargs):
    """Call; an exohand error is fine, any other exception fails, outputs must be finite."""
    CALLS["n"] += 1
    try:
        out = call(*args, **kwargs)
    except eh.ExohandError:
        return None
    assert _finite(out), (call, args, kwargs, out)
    return out


# ---------------------------------------------------------------------- strategies
JUNK = st.sampled_from([float("nan"), float("inf"), -float("inf"), 1e308, -1e308, "1.0", "abc",
                        b"1", None, True, 1 + 2j, [], [[0.1]], {"a": 1}, object()])
NUM = st.floats(-4.0, 4.0, allow_nan=False)
BIG = st.floats(-1e6, 1e6, allow_nan=False)


def vector(n: int, elements=NUM):
    good = hnp.arrays(np.float64, n, elements=elements)
    batch = hnp.arrays(np.float64, st.tuples(st.integers(2, 4), st.just(n)), elements=elements)
    return st.one_of(
        good, good, batch, st.lists(elements, min_size=n, max_size=n),
        hnp.arrays(np.float64, st.integers(0, n + 2), elements=elements),  # wrong length
        hnp.arrays(np.float64, n, elements=st.floats(allow_nan=True, allow_infinity=True)),
        hnp.arrays(np.complex128, n, elements=st.complex_numbers(max_magnitude=4)),
        hnp.arrays(np.int64, n, elements=st.integers(-3, 3)),
        hnp.arrays(np.bool_, n), st.just(np.array(["0.1"] * n)),
        st.just(np.array([0.1] * n, dtype=object)), JUNK)


def scalar(elements=NUM):
    return st.one_of(elements, elements, st.integers(-5, 5), JUNK,
                     st.floats(allow_nan=True, allow_infinity=True))


# ---------------------------------------------------------------------- models
@fuzz(400)
@given(q=vector(4), other=vector(4), f=vector(3), cap=scalar(st.floats(1.0, 1e9)),
       frame=st.sampled_from([None, "index_tip", "index_distal", "index_pad", "nope", 5, b"x"]))
def test_finger(q, other, f, cap, frame):
    check(INDEX.fingertip, q)
    check(INDEX.jacobian, q)
    check(INDEX.fingertip_force, q, other, max_condition=cap)
    check(INDEX.joint_torques, q, f)
    check(INDEX.distal_flexion, q)
    check(INDEX.distal_direction, q)
    check(INDEX.pose, q, frame)
    check(INDEX.fingertip_and_jacobian, q)
    check(INDEX.clip, q)
    check(THUMB.fingertip, other)


@fuzz(150)
@given(name=st.sampled_from(["index", "middle", "thumb", "ring", 3, None]), q=vector(4),
       q5=vector(5))
def test_hand(name, q, q5):
    check(HAND.fingertip_in_hand, name, q5 if name == "thumb" else q)
    check(HAND.finger, name)


@fuzz(10)
@given(length=scalar(st.floats(0.1, 0.3)), breadth=scalar(st.floats(0.05, 0.12)))
def test_hand_dimensions(length, breadth):
    check(eh.Hand.from_dimensions, hand_length=length, hand_breadth=breadth)


@fuzz(300)
@given(qe=vector(4, st.floats(-0.6, 0.6)), qf=vector(4, st.floats(-0.3, 1.2)), tau=vector(4),
       qe2=vector(2, st.floats(-0.4, 0.6)), tau2=vector(2), cap=scalar(st.floats(1.0, 1e6)))
def test_exo_modules(qe, qf, tau, qe2, tau2, cap):
    check(EXO.finger_angles, qe)
    check(EXO.exo_angles, qf)
    check(EXO.jacobian, qe)
    check(EXO.finger_torques, qe, tau, max_condition=cap)
    check(EXO.exo_torques, qe, tau)
    check(EXO.state, qe)
    if not (isinstance(qe, np.ndarray) and qe.ndim == 2):  # urdf_values takes no batch
        check(EXO.urdf_values, qe)
    check(REDUCED.finger_angles_and_jacobian, qe2)
    check(REDUCED.exo_angles, qe2)
    check(REDUCED.finger_torques, qe2, tau2)


@fuzz(300)
@given(a=scalar(st.floats(0.005, 0.05)), b=scalar(st.floats(0.005, 0.05)),
       c=scalar(st.floats(0.005, 0.05)), theta=st.one_of(scalar(), vector(3)),
       d=scalar(st.floats(0.005, 0.08)), gamma=scalar(),
       pivot=vector(2, st.floats(-0.05, 0.05)), offset=scalar(st.floats(-0.02, 0.02)))
def test_linkage(a, b, c, theta, d, gamma, pivot, offset):
    fb = check(linkage.FourBar, a, b, c)
    if fb is not None:
        check(fb.output, theta, d=d, gamma=gamma)
        check(fb.input, theta, d=d, gamma=gamma)
    sc = check(linkage.SliderCrank, pivot, a, offset)
    if sc is not None:
        check(sc.output, theta)
        check(sc.input, theta)
    check(linkage.wrap_angle, theta)


@fuzz(300)
@given(k=scalar(st.floats(100.0, 5000.0)), r=scalar(st.floats(0.005, 0.02)),
       x=st.one_of(scalar(), vector(3)), y=st.one_of(scalar(), vector(3)),
       cr=scalar(st.floats(0.0, 0.05)), cl=scalar(st.floats(-0.05, 0.0)),
       series=vector(12))
def test_transmission(k, r, x, y, cr, cl, series):
    sea = check(eh.SEA, k=k, r_j=r, r_m=0.0138)
    if sea is not None:
        check(sea.torque, x, y)
        check(sea.motor_angle, x, y)
        check(sea.ideal_motor_angle, x)
    bl = check(eh.Backlash, 1.1, cr, cl)
    if bl is not None:
        check(bl.step, x)
        check(bl.run, series)
    inv = check(eh.SmoothBacklashInverse, 1.1, cr, cl, rho=k)
    if inv is not None:
        check(inv.command, x, y)
        check(inv, x, y)


@fuzz(40)
@given(p=vector(3, st.floats(-0.3, 0.3)), flexion=scalar(st.floats(-1.0, 3.0)),
       weights=st.one_of(st.just(eh.hand.ik.DEFAULT_WEIGHTS), vector(4, st.floats(0.0, 1e6))))
def test_ik(p, flexion, weights):
    check(INDEX.ik, p, distal_flexion=flexion, weights=weights)


@fuzz(20)
@given(p=vector(3, st.floats(-0.3, 0.3)), direction=vector(3))
def test_ik_thumb(p, direction):
    check(THUMB.ik, p, distal_direction=direction)


@fuzz(100)
@given(q=vector(LOOPS.model.nq, st.floats(-0.5, 0.5)),
       fixed=st.sampled_from([(), ("index_exo_mcp",), ("nope",), "index_exo_mcp",
                              {"index_exo_mcp": float("nan")}]),
       tol=scalar(st.floats(1e-12, 1e-6)))
def test_loops(q, fixed, tol):
    check(LOOPS.residual, q)
    check(LOOPS.jacobian, q)
    check(LOOPS.close, q, fixed=fixed, tol=tol, max_iterations=10)


@fuzz(120)
@given(qe=vector(4, st.floats(-0.3, 0.6)), tau=vector(4, st.floats(-0.2, 0.2)),
       p=vector(3, st.floats(-0.1, 0.1)), flexion=scalar(st.floats(-1.0, 2.0)),
       force=vector(3, st.floats(-2.0, 2.0)))
def test_statics(qe, tau, p, flexion, force):
    check(statics.exo_to_fingertip, EXO, qe, tau)
    if CALLS["n"] % 5 == 0:  # the IK route is slower: a fifth of the examples
        check(statics.fingertip_to_exo, EXO, p, distal_flexion=flexion, force=force,
              strict=False)


def _holding_map():
    """A holding map fitted to a synthetic grid (the fuzz needs one, not the plant's)."""
    from exohand.control.holding import fit_holding

    a, b = np.meshgrid(np.linspace(0.0, 0.6, 4), np.linspace(0.1, 0.7, 4))
    exo = np.column_stack([a.ravel(), b.ravel()])
    return fit_holding(BENCH.model, exo, 0.5 * exo + 0.01 * exo ** 2)


HOLDING = _holding_map()
CONTROLLERS = [control.ExoFeedback, control.ExoFeedbackBacklash, control.LinearFingerFeedback,
               control.ModelBased, control.FingertipPosition, control.FingertipForce,
               control.FingertipImpedance,
               functools.partial(control.FingertipPosition, feedforward=True),
               functools.partial(control.FingertipForce, force_feedback=10.0),
               functools.partial(control.FingertipForce, holding=HOLDING),
               functools.partial(control.FingertipImpedance, holding=HOLDING,
                                 force_feedback=10.0)]
LOW, HIGH = control.MOTOR_LIMITS


@fuzz(300)
@given(kind=st.sampled_from(CONTROLLERS), dt=scalar(st.floats(1e-4, 1e-2)),
       target=vector(2, st.floats(-0.1, 0.8)), velocity=vector(2),
       exo=vector(2, st.floats(-0.3, 0.6)), motor=vector(2, st.floats(-0.5, 0.6)),
       force=vector(2, st.floats(-2.0, 2.0)))
def test_controllers(kind, dt, target, velocity, exo, motor, force):
    ctrl = check(kind, BENCH.model, dt)
    if ctrl is None:
        return
    meas = BENCH.measure()
    if isinstance(exo, np.ndarray) and exo.shape == (2,) and exo.dtype == np.float64:
        meas = meas._replace(exo=exo, motor=motor, finger=exo, force=force)
    else:
        meas = meas._replace(exo=exo, force=force)
    for _ in range(2):
        before = _state(ctrl)
        cmd = check(ctrl.step, target, velocity, meas)
        if cmd is not None:  # every command a controller returns is inside the motor limits
            assert cmd.shape == (2,) and np.all((cmd >= LOW) & (cmd <= HIGH)), (kind, cmd)
        else:  # a rejected input leaves the controller as it was
            assert _same(before, _state(ctrl)), kind


def _state(obj, depth=0) -> dict:
    """A controller's numeric state (its integrators, filters, memories), nested objects of
    exohand.control included; models and tables (which a step never changes) left out."""
    out = {}
    for key, value in vars(obj).items():
        if isinstance(value, (control.ExoMaps, control.controllers._Table)):
            continue  # shared lookup tables (and ExoMaps' one-entry memo of a pure function)
        if type(value).__module__ == "exohand.control.controllers" and depth < 3:
            out[key] = _state(value, depth + 1)
        elif isinstance(value, (float, int, tuple, list, np.ndarray)) or value is None:
            out[key] = copy.deepcopy(value)
    return out


def _same(a, b) -> bool:
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    try:
        return np.array_equal(np.asarray(a, dtype=float), np.asarray(b, dtype=float),
                              equal_nan=True)
    except (TypeError, ValueError):
        return repr(a) == repr(b)


@fuzz(80)
@given(exo=vector(2), motor=vector(2), n=st.integers(0, 20))
def test_holding_fit(exo, motor, n):
    from exohand.control.holding import fit_holding

    if (isinstance(exo, np.ndarray) and exo.shape == (2,) and exo.dtype == np.float64
            and isinstance(motor, np.ndarray) and motor.dtype == np.float64):
        # Grow a (2,) draw into an (n, 2) log: repeated rows are degenerate, jitter is not.
        jitter = np.linspace(0.0, 0.3, n)[:, None] * np.array([[1.0, -0.7]])
        if motor.shape == exo.shape:
            exo, motor = exo + jitter ** 2 + jitter, motor + jitter
    check(fit_holding, BENCH.model, exo, motor)
    e = exo.ravel()[:2] if isinstance(exo, np.ndarray) and exo.size >= 2 else (exo, motor)
    check(HOLDING.deflection, *e)


HX = eh.HandExo.maestro(HAND)
FITTED = {"n": 0}  # drives fit_drives fitted in the fuzz (checked below: the fits are reached)


# well-formed logs more often than vector()'s mix gives them (to reach the fits), and its junk
_GOOD_X = hnp.arrays(np.float64, 4, elements=st.floats(-1e-3, 1e-3))
_GOOD_TAU = hnp.arrays(np.float64, 4, elements=st.floats(0.02, 0.1))


@fuzz(80)
@given(x=st.one_of(_GOOD_X, _GOOD_X, vector(4, st.floats(-1e-3, 1e-3))),
       tau=st.one_of(_GOOD_TAU, _GOOD_TAU, vector(4, st.floats(-0.1, 0.1))),
       n=st.one_of(st.integers(50, 200), st.integers(0, 49)),  # a fit needs 50 samples
       finger=st.sampled_from(["index", "thumb", "index", "thumb", "ring", 3, None]),
       min_torque=st.one_of(st.floats(0.0, 0.004), scalar(st.floats(0.0, 0.05))))
def test_drive_calibration_fit(x, tau, n, finger, min_torque):
    from exohand.control.drive_calibration import fit_drives

    if (isinstance(x, np.ndarray) and x.shape == (4,) and x.dtype == np.float64
            and isinstance(tau, np.ndarray) and tau.shape == (4,) and tau.dtype == np.float64):
        # Grow the (4,) draws into (n, 4) logs with a spread (a ramp), as a grasp's log has.
        # (slope 1e3·|τ_i| N·m/m, inside the fit's accepted rates for |τ_i| of 0.01-0.17 N·m;
        # edge |x_i| + 0.1 mm > 0: a c_r; the sign flipped on odd draws, a c_l)
        ramp = np.linspace(0.0, 1.0, n)[:, None]
        sign = -1.0 if n % 2 else 1.0
        x = sign * (np.abs(x) + 3e-4 + 1e-3 * ramp)
        tau = sign * np.abs(tau) * (0.2 + ramp)
    out = check(fit_drives, HX, {finger: x}, {finger: tau}, min_torque=min_torque)
    if out is not None:
        assert all(np.isfinite([r.rate, r.edge, r.rms]).all() for r in out[1][finger])
        FITTED["n"] += sum(r.fitted for r in out[1][finger])


@fuzz(150)
@given(cmd=vector(2, st.floats(-1.0, 1.0)), measured=vector(6), desired=vector(6))
def test_testbed_and_metrics(cmd, measured, desired):
    check(BENCH.step, cmd)
    check(experiments.pct_rmse, measured, desired)


PLACO = loops.PlacoClosure(eh.assets.urdf_path("index_exo"),
                           fixed=("index_exo_mcp_abad", "index_exo_mcp", "index_exo_pip",
                                  "index_exo_dip"))


@fuzz(60)
@given(mcp=scalar(st.floats(-0.3, 0.5)), pip=scalar(st.floats(-0.3, 0.5)),
       extra=st.sampled_from([{}, {"nope": 0.0}, {"index_mcp": float("nan")}, {3: 1.0}]))
def test_placo_closure(mcp, pip, extra):
    check(PLACO.close, {"index_exo_mcp": mcp, "index_exo_pip": pip, **extra}, max_iterations=30)
    check(LOOPS.configuration, {"index_exo_mcp": mcp, **extra})


TOML_VALUES = st.one_of(
    st.integers(-10, 10), st.floats(allow_nan=False, allow_infinity=False, width=32),
    st.sampled_from(["nan", "inf", "-inf", '"text"', "true", "[1, 2]", "[0.0, 0.0, 1.0]",
                     "[1, 1, 1, 0]", "[]", "1e400", str(10**400), '"circle"', '"line"',
                     '"index"', '"thumb"', "{}", '"fingertip_path"', '"testbed"']))


@fuzz(250)
@given(base=st.sampled_from(tasks.names()), key=st.integers(0, 40), value=TOML_VALUES,
       garbage=st.sampled_from([b"", b"\xff\xfe", b"[[", b"= 1", b"\x00"]))
def test_tasks_load_generated_files(base, key, value, garbage, tmp_path_factory):
    lines = eh.assets.task_path(base).read_text(encoding="utf-8").splitlines()
    assignments = [i for i, ln in enumerate(lines) if "=" in ln and not ln.startswith("#")]
    i = assignments[key % len(assignments)]
    lines[i] = lines[i].split("=", 1)[0] + "= " + (value if isinstance(value, str)
                                                    else repr(value))
    path = tmp_path_factory.mktemp("toml") / "generated.toml"
    path.write_bytes("\n".join(lines).encode("utf-8") + b"\n" + garbage)
    check(tasks.load, path)


# ---------------------------------------------------------------------- issue 19
# In-process targets and their examples (≈ 15 s in all here); the native ones further down.
IN_PROCESS = {"grasp": {"Contact": 150, "Contact.moved": 80, "grasp_matrix": 80,
                        "friction_margin": 100, "objects": 120, "objects.load": 20,
                        "gravity_wrench": 80,
                        "quality": 80, "hand_manipulability": 80, "plan_grasps": 16,
                        "plan_sweep": 8},
              "exo.hand_exo": {"HandExo": 80, "HandExo.maestro": 8, "maps": 120,
                               "force chain": 120},
              "exo.drives": {"JointDrive": 120, "maestro_drives/reach": 16},
              "hand.hand_ik": {"HandIK.touch": 80, "HandIK": 20},
              "hand.Finger.from_model": {"from_model": 100},
              "control": {"step": 80, "constructors": 120, "MotorLimits": 100, "holding": 100,
                          "calibration": 30, "grasp controller": 80},
              "hand.Hand": {"from_dimensions(fingers=)": 30},
              "tasks": {"run": 8}, "cli": {"main": 30}}
_CASES = [(m, n, k) for m, targets in IN_PROCESS.items() for n, k in targets.items()]


def _check_target(module: str, name: str, seed: int) -> None:
    call = FT.draw(module, name, seed)
    CALLS["n"] += 1
    category, detail = FT.run_call(call)
    assert category in ("ok", "typed"), (module, name, seed, category, detail,
                                         FT.describe(call))


def _fuzz_target(module: str, name: str, examples: int):
    @fuzz(examples)
    @given(seed=st.integers(0, 2 ** 31 - 1))
    def test(seed):
        _check_target(module, name, seed)
    return test


@pytest.mark.parametrize("module, name, examples", _CASES,
                         ids=[f"{m}:{n}" for m, n, _ in _CASES])
def test_issue19_targets(module, name, examples):
    _fuzz_target(module, name, examples)()


NATIVE_SEEDS = {"distribute_forces": 40, "distribute_forces (exo)": 60, "ForceQP.solve": 100,
                "force_closure": 80, "ferrari_canny": 60, "cones": 100, "capacity": 40,
                "Mesh": 60, "HandIK.solve": 80, "check_grasp": 15}
_NATIVE_RUN = """
import json, sys, warnings
warnings.simplefilter("error")
warnings.filterwarnings("ignore", category=DeprecationWarning)
from tests import fuzz_targets as FT
for module, name, seed in json.loads(sys.argv[1]):
    print(json.dumps([module, name, seed]), flush=True)  # what was running if it dies
    category, detail = FT.run_call(FT.draw(module, name, seed))
    print(json.dumps([category, detail]), flush=True)
"""


def test_issue19_native_calls_in_a_subprocess():
    """Clarabel, qhull, HiGHS, coal, placo and MuJoCo with fuzzed problem sizes, in a fresh
    interpreter: an abort there (what facets=10**5 did to proxsuite) fails this test with the
    call that was running, instead of killing the suite's worker."""
    module = {n: m for m, targets in FT.TARGETS.items() for n in targets}
    todo = [(module[n], n, 1000 + i) for n, k in NATIVE_SEEDS.items() for i in range(k)]
    root = Path(__file__).resolve().parents[1]
    proc = subprocess.run([sys.executable, "-c", _NATIVE_RUN, json.dumps(todo)], cwd=root,
                          capture_output=True, text=True, timeout=600, check=False,
                          env=dict(os.environ, PYTHONPATH=str(root)))
    lines = [json.loads(line) for line in proc.stdout.splitlines()]
    assert proc.returncode == 0, (f"the interpreter died (status {proc.returncode}) during "
                                  f"{lines[-1] if lines else '?'}: {proc.stderr[-2000:]}")
    results = lines[1::2]
    assert len(results) == len(todo)
    CALLS["n"] += len(results)
    bad = [(call, r) for call, r in zip(todo, results, strict=True) if r[0] not in ("ok", "typed")]
    assert not bad, bad[:5]


def test_the_drive_fuzz_reached_fitted_drives():
    assert FITTED["n"] > 0


def test_enough_calls_were_made():
    # Runs last in this file (pytest keeps file order): the fuzz tests above made >= 4000 calls
    # (issue 12's ≈ 2700, issue 19's ≈ 2600).
    print(f"fuzz: {CALLS['n']} calls")
    assert CALLS["n"] >= 4000, CALLS["n"]
