"""The hand plant (issue 22): the whole hand wearing the exo in MuJoCo, holding an object."""

from typing import NamedTuple

import numpy as np
import pytest

import exohand as eh
from exohand import grasp
from exohand.errors import ExohandError, InvalidInputError
from exohand.grasp import physics

mujoco = pytest.importorskip("mujoco")
from exohand.testbed import hand_plant as hp  # noqa: E402

NO_GRAVITY = (0.0, 0.0, 0.0)
# Loop tolerances. Testbed: the attachments are the mechanism's own pins, rigid within MuJoCo's
# constraint softness (0.5 ms time constant): under the ~1 N loop forces of a grasp the pins
# open by ~10 µm (measured 1.5e-5 m): 0.1 mm bounds that with margin and is below a machined
# pin's play. Human: a strap yields F/K (≤ 1 mm at 2 N on 2.1 N/mm): checked against that law.
RIGID_TOL = 1e-4  # [m]
STRAP_TOL = 2e-3  # [m]
# The thumb's brace is a joint equality of 2 ms time constant: under the brace torque (a few
# mN·m) it yields ≤ 0.3 mrad (measured); 1 mrad is well inside the thumb's ±20° ab/ad range.
BRACE_TOL = 1e-3  # [rad]


class Obj(NamedTuple):
    """A local stand-in for exohand.types.ObjectSpec (the plant takes any such plain data)."""

    shape: str
    size: tuple
    mesh_path: str | None
    mass: float
    com: tuple
    inertia: np.ndarray
    friction: float


def ball(radius: float, mass: float = 0.02, friction: float = 0.8) -> Obj:
    return Obj("sphere", (radius,), None, mass, (0.0, 0.0, 0.0),
               np.eye(3) * 0.4 * mass * radius**2, friction)


@pytest.fixture(scope="module")
def tripod(hand):
    """A planned tripod on a 50 mm sphere (test_grasp_physics's): posture, pose, exo torques.

    The plant's ball is 1.7 mm smaller in radius: the URDF's collision capsules are fatter than
    the planner's pad points (up to 1.6 mm deep at the planned posture), and the motors close
    the gap when they squeeze.
    """
    hx = eh.HandExo.maestro(hand)
    T = np.eye(4)
    T[:3, 3] = [0.09, 0.06, 0.01]
    plan = grasp.plan_grasps(hand, grasp.Sphere(radius=0.025, mass=0.02), T_hand_object=T,
                             hand_exo=hx, mu=0.8, samples=2, seed=1, keep=1)[0]
    exo = {f: hx.modules[f].exo_angles(plan.q[f]) for f in hp.FINGERS}
    return exo, T, plan.forces["gravity"].tau_exo, np.asarray(plan.gravity), ball(0.0233)


def squeeze(plant, tau: dict) -> dict:
    """Motor set-points that load each SEA with the torque ``tau`` [N·m] at today's exo angles
    (the plant's own springs, pulleys and dead bands: this is the test's feed-forward)."""
    v, out = plant.values, {}
    for f, names in plant.actuated.items():
        cmd = []
        for name, t in zip(names, tau[f], strict=True):
            j = name.replace("_exo_", "_")
            lo, hi = plant.model.tendon_lengthspring[plant.model.tendon(f"sea_{j}").id]
            rj, k2 = v[f"pulley_{j}"], 2.0 * v[f"spring_{j}"]
            length = (hi if t > 0 else lo) + t / (k2 * rj)
            cmd.append((length + rj * plant.joint_positions((name,))[0]) / v["pulley_motor"])
        out[f] = np.array(cmd)
    return out


@pytest.fixture(scope="module")
def held(tripod):
    """The testbed hand closed on the ball by the plan's torques, then the ball released."""
    exo, T, tau, gravity, obj = tripod
    plant = hp.HandPlant(seed=1, subject="testbed", obj=obj, obj_pose=T, exo=exo,
                         gravity_hand=gravity)
    cmd = squeeze(plant, tau)
    gaps = []
    for _ in range(300):
        plant.step(cmd)
        gaps.append(max(plant.closure_residuals().values()))
    plant.release_object()
    # 0.25 s: held by the weld the ball stays put; released, it rolls into the grasp (~12 mm)
    for _ in range(1000):
        m = plant.step(cmd)
        gaps.append(max(plant.closure_residuals().values()))
    return plant, cmd, m, gaps


def test_every_parameter_is_sourced_or_estimated_and_sampled_within_its_range():
    for subject in hp.SUBJECTS:
        table = hp.hand_parameter_table(subject)
        for name, p in table.items():
            assert p.source.startswith(("[R]", "[E]")), name
            assert p.low <= p.high, name
        v = hp.sample_hand_parameters(3, subject=subject)
        assert all(table[n].low <= x <= table[n].high for n, x in v.items())
        # per-finger numbers for every drive of every module
        for f in hp.FINGERS:
            for kind in hp.EXO_KINDS[f]:
                assert f"spring_{f}_{kind}" in table and f"backlash_{f}_{kind}" in table
    assert hp.sample_hand_parameters(3) == hp.sample_hand_parameters(3)
    assert hp.sample_hand_parameters(3) != hp.sample_hand_parameters(4)


def test_the_springs_are_mounted_as_the_exos_design_says():
    """Each SEA's rest angle is sampled about the design's (the model of hand_exo.urdf:
    maestro_drives centres each zero-torque motor angle in the motor range over the ROM), to
    the table's 0.01°, with a ±3° mounting spread each seed samples within. Before,
    estimates 0-25° up to 26.7° off it left the pinch's index DIP motor at its limit."""
    hx = eh.HandExo.maestro(eh.Hand.default())
    table = hp.hand_parameter_table("testbed")
    samples = [hp.sample_hand_parameters(s) for s in (1, 2, 3)]
    for drives in hx.drives.values():
        for d in drives:
            name = f"sea_rest_{d.joint.replace('_exo_', '_')}"
            p = table[name]
            assert np.degrees(0.5 * (p.low + p.high)) == pytest.approx(
                np.degrees(d.sea.theta_j0), abs=0.005), name
            assert np.degrees(p.high - p.low) == pytest.approx(6.0), name
            assert all(p.low <= v[name] <= p.high for v in samples), name


@pytest.mark.parametrize("subject", hp.SUBJECTS)
@pytest.mark.parametrize("mode", hp.MODES)
def test_builds_and_the_loops_stay_closed_while_the_motors_hold(subject, mode):
    plant = hp.HandPlant(seed=2, subject=subject, mode=mode)
    loops = {f"{f}_{lp}" for f in hp.FINGERS for lp in hp.LOOPS[mode][f]}
    assert set(plant.closure_residuals()) == loops
    assert len(loops) == (9 if mode == "full" else 7)
    n_motors = sum(len(a) for a in plant.actuated.values())
    assert n_motors == (12 if mode == "full" else 8)
    assert max(plant.closure_residuals().values()) < 1e-12  # assembled exactly
    hold = plant.motor_centers()
    for _ in range(300):
        m = plant.step(hold)
    tol = RIGID_TOL if subject == "testbed" else STRAP_TOL
    assert max(plant.closure_residuals().values()) < tol
    assert_braced(plant)
    for f in hp.FINGERS:
        assert m.motor[f].shape == (len(plant.actuated[f]),)
        assert m.exo[f].shape == m.true_exo[f].shape == (len(plant.joint_names["exo"][f]),)
        assert np.all(np.abs(m.exo[f] - m.true_exo[f]) < 0.02)  # offsets, noise, steps
        assert m.pads[f].shape == (3,)
    assert m.object_pose is None and m.time == pytest.approx(0.3)
    if mode == "built":  # ab/ad held, DIP coupled: θ_dip = k θ_pip
        for f in ("index", "middle"):
            assert f"{f}_mcp_abad" not in plant.joint_names["finger"][f]
            dip, pip = plant.joint_positions((f"{f}_dip", f"{f}_pip"))
            assert dip == pytest.approx(plant.values["dip_coupling"] * pip, abs=2e-3)
    assert repr(plant).startswith(f"HandPlant(seed=2, subject={subject!r}, mode={mode!r}")


def test_the_loops_stay_closed_and_the_brace_held_while_the_fingers_close_on_the_ball(held):
    plant, _, m, gaps = held
    assert max(gaps) < RIGID_TOL
    assert_braced(plant)
    # the ball is held by the three pads, near its planned place: it rolls ~12 mm towards the
    # thumb and rests on the thumb's proximal phalanx too (the URDF's collision capsules are not
    # the planner's pad points; the plant reports it in other_force)
    touching = [f for f, F in m.pad_forces.items() if np.linalg.norm(F) > 0.05]
    assert touching == ["index", "middle", "thumb"]
    assert np.linalg.norm(m.true_object_pose[:3, 3] - plant.obj_pose[:3, 3]) < 0.02


def test_a_push_on_the_ball_is_measured_by_the_pads_contact_forces(held, tripod):
    plant, cmd, before, _ = held
    gravity, mass = tripod[3], tripod[4].mass
    # at rest, MuJoCo's contact forces carry the ball's weight
    rest = sum(before.pad_forces.values()) + before.other_force
    np.testing.assert_allclose(rest + mass * gravity, 0.0, atol=2e-3)
    push = np.array([0.0, 0.05, 0.0])  # [N] palmar, into the grasp
    plant.push_object(push)
    try:
        for _ in range(300):
            m = plant.step(cmd)
    finally:
        plant.push_object(None)
    # Newton on the ball: contacts + weight + push = m a (a: MuJoCo's, of the same step)
    dof = plant.model.jnt_dofadr[plant.model.joint("object").id]
    ma = mass * plant.data.qacc[dof:dof + 3]
    assert np.linalg.norm(ma) < 0.2 * np.linalg.norm(push)  # held: it barely moves

    total = sum(m.pad_forces.values()) + m.other_force
    np.testing.assert_allclose(total + mass * gravity + push - ma, 0.0, atol=1e-4)
    # and the push is what the contact forces changed by (to the ball's small m a: 10 mN)
    np.testing.assert_allclose(total - rest, -push, atol=1e-2)
    pads = sum(m.pad_forces.values()) - sum(before.pad_forces.values())
    assert np.linalg.norm(pads) > 0.5 * np.linalg.norm(push)  # the pads take most of it


def test_no_slip_friction_stops_the_held_ball_creeping_where_soft_friction_lets_it(tripod):
    """MuJoCo's default (soft) friction lets a ball held inside its friction cones slide slowly;
    ``friction="no_slip"`` (the grasp check's impratio and no-slip pass) holds it still."""
    exo, T, tau, gravity, obj = tripod
    drift = {}
    for friction in hp.FRICTIONS:
        plant = hp.HandPlant(seed=1, subject="testbed", obj=obj, obj_pose=T, exo=exo,
                             gravity_hand=gravity, friction=friction)
        assert f"friction={friction!r}" in repr(plant)
        cmd = squeeze(plant, tau)
        for _ in range(300):
            plant.step(cmd)
        plant.release_object()
        for _ in range(500):  # the ball rolls into the grasp (13-15 mm from its planned place
            # after these 0.5 s; ~12 mm in `held`, 1 s after a shorter squeeze), then ...
            m = plant.step(cmd)
        settled = m.true_object_pose[:3, 3].copy()
        for _ in range(500):  # ... 0.5 s at rest in the grasp
            m = plant.step(cmd)
        drift[friction] = float(np.linalg.norm(m.true_object_pose[:3, 3] - settled))
        assert all(np.linalg.norm(F) > 0.05 for F in m.pad_forces.values())  # still held
    # measured with the planned forces' load-proportional friction reserve (FRICTION_RESERVE):
    # soft 2.65 mm in that 0.5 s, no-slip 28 µm (still settling: 12, 8, 6 µm in the next three
    # half-seconds); with the fixed 0.05 N reserve before, 1.95 mm and 1.2 µm
    assert drift["soft"] > 0.5e-3
    assert drift["no_slip"] < 0.05e-3 and drift["no_slip"] < 0.02 * drift["soft"]


def test_the_no_slip_settings_are_the_grasp_physics_checks():
    plant = hp.HandPlant(seed=1, subject="testbed", friction="no_slip")
    assert (plant.model.opt.impratio, plant.model.opt.noslip_iterations) == (
        physics.IMPRATIO, physics.NOSLIP_ITERATIONS)
    soft = hp.HandPlant(seed=1, subject="testbed")
    assert (soft.model.opt.impratio, soft.model.opt.noslip_iterations) == (1.0, 0)


def test_the_testbed_has_no_passive_stiffness_or_strap_compliance_and_the_human_has_both():
    # palm down: gravity loads the loops (the links' weight; the human's stiffness too)
    bed = hp.HandPlant(seed=3, subject="testbed")
    human = hp.HandPlant(seed=3, subject="human")
    fingers = [n for per in bed.joint_names["finger"].values() for n in per]
    stiff = {p: np.array([p.model.jnt_stiffness[p.model.joint(n).id] for n in fingers])
             for p in (bed, human)}
    assert np.all(stiff[bed] == 0.0) and np.all(stiff[human] >= 0.03)
    for plant in (bed, human):
        for _ in range(300):
            plant.step()
    # Human: each strap yields by its force over its stiffness (F/K, K from the table).
    forces, gaps = human.loop_forces(), human.closure_residuals()
    name = max(forces, key=forces.get)
    assert forces[name] > 0.05
    K = human.values[f"strap_stiffness_{name}"]
    assert gaps[name] == pytest.approx(forces[name] / K, rel=0.3)
    # Testbed: the same load leaves the pins closed to ~µm. The pins are MuJoCo's stiff
    # constraints (0.5 ms time constant): 165-440 kN/m on this plant's loops (F / gap,
    # measured), 45-151× their strap; each loop carrying load must be ≥ 20× its strap.
    bed_forces, bed_gaps = bed.loop_forces(), bed.closure_residuals()
    loaded = [n for n in bed_forces if bed_forces[n] > 0.05]
    assert len(loaded) >= 3
    for n in loaded:
        assert bed_gaps[n] < bed_forces[n] / (20.0 * human.values[f"strap_stiffness_{n}"]), n


def test_gravity_and_object_pose_arrive_in_the_hand_frame():
    T = np.eye(4)
    T[:3, 3] = [0.12, 0.09, -0.03]
    plant = hp.HandPlant(seed=1, subject="testbed", obj=ball(0.01), obj_pose=T,
                         gravity_hand=(0.0, 0.0, -9.81))
    m = plant.measure()
    np.testing.assert_allclose(m.true_object_pose, T, atol=1e-12)
    assert np.linalg.norm(m.object_pose[:3, 3] - T[:3, 3]) < 2e-3  # mocap noise
    plant.release_object()
    for _ in range(100):
        m = plant.step()
    drop = m.true_object_pose[:3, 3] - T[:3, 3]  # free fall along the hand's −z: g t²/2
    np.testing.assert_allclose(drop, [0.0, 0.0, -0.5 * 9.81 * 0.1**2], atol=2e-4)
    plant.reset()
    np.testing.assert_allclose(plant.measure().true_object_pose, T, atol=1e-12)


def assert_braced(plant):
    """The thumb's MCP ab/ad at the brace: fixed in the shipped URDF (nothing moves), or held
    by the plant's equality where a URDF has it revolute."""
    if plant.braced:
        assert abs(plant.joint_positions((hp.BRACED,))[0] - plant.values["thumb_brace"]) < BRACE_TOL
    else:
        assert hp.BRACED not in plant.joint_names["finger"]["thumb"]


def test_the_braced_thumb_joint_is_fixed_in_the_shipped_urdf():
    plant = hp.HandPlant(seed=1, subject="testbed")
    assert not plant.braced and hp.BRACED not in plant.joint_names["finger"]["thumb"]


def test_a_revolute_braced_joint_is_held_at_the_brace(monkeypatch):
    # a URDF that leaves the brace to the plant: thumb_mcp_abad revolute (as in hand.urdf)
    text = eh.assets.urdf_path("hand_exo").read_text(encoding="utf-8")
    joint = ('<joint name="thumb_mcp_abad" type="fixed">\n'
             '    <parent link="thumb_metacarpal"/>\n'
             '    <child link="thumb_mcp_link"/>\n'
             '    <origin xyz="0.04769 0 0" rpy="0 0 0"/>\n')
    assert joint in text
    revolute = text.replace(joint, joint.replace('type="fixed"', 'type="revolute"') + (
        '    <axis xyz="0 -1.0 0"/>\n'
        '    <limit lower="-0.349" upper="0.349" effort="5.0" velocity="20.0"/>\n'))

    class Path:
        def read_text(self, encoding="utf-8"):
            return revolute

    monkeypatch.setattr(hp.assets, "urdf_path", lambda name: Path())
    plant = hp.HandPlant(seed=1, subject="testbed")
    assert plant.braced and hp.BRACED in plant.joint_names["finger"]["thumb"]
    for _ in range(100):
        plant.step()
    assert max(plant.closure_residuals().values()) < RIGID_TOL
    assert_braced(plant)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"subject": "robot"}, "unknown subject"),
    ({"mode": "half"}, "unknown mode"),
    ({"gravity_hand": (0.0, np.nan, 0.0)}, "gravity_hand"),
    ({"gravity_hand": (0.0, 200.0, 0.0)}, "at most 100"),
    ({"gravity_hand": (0.0, 9.81)}, "gravity_hand"),
    ({"obj": object()}, "missing: shape"),
    ({"obj": ball(0.01)._replace(shape="torus")}, "unknown object shape"),
    ({"obj": ball(0.01)._replace(size=(0.01, 0.02))}, "size of a sphere"),
    ({"obj": ball(0.01)._replace(mass=-1.0)}, "mass"),
    ({"obj": ball(0.01)._replace(inertia=-np.eye(3))}, "positive definite"),
    ({"obj": ball(0.01)._replace(inertia=np.diag([1e-6, 1e-6, 1e-5]))}, "A \\+ B ≥ C"),
    ({"obj": ball(0.01)._replace(inertia=np.array([[1e-6, 1e-7, 0], [0, 1e-6, 0],
                                                   [0, 0, 1e-6]]))}, "symmetric"),
    ({"obj": ball(0.01)._replace(shape="mesh", size=(), mesh_path="/nonexistent.obj")},
     "not a file"),
    ({"gravity_hand": "abc"}, "gravity_hand"),
    ({"values": {"timestep": 3e-4}}, "must divide the 1 ms control period"),
    ({"obj": ball(0.01), "obj_pose": np.ones((4, 4))}, "rigid transform"),
    ({"obj_pose": np.eye(4)}, "needs an object"),
    ({"exo": {"index": [0.1, 0.2]}}, r"exo\['index'\]"),
    ({"exo": {"ring": [0.1]}}, "unknown finger"),
    ({"values": {"nope": 1.0}}, "unknown hand-plant parameter"),
    ({"seed": -1}, "seed"),
    ({"friction": "pyramidal"}, "friction.*soft.*no_slip"),
    ({"obj": ball(0.01), "force_sensor": {"index": ((0.01, 0, 0), (1.0, 0, 0), (1.0, 0, 0))}},
     "must lie in the plate's face"),
    ({"obj": ball(0.01), "force_sensor": {"index": ((0.01, 0, 0), (1.0, 0, 0), (0, 0, 0))}},
     "non-zero direction"),
    ({"obj": ball(0.01), "force_sensor": {"index": ((0.01, 0, 0), (1.0, 0, 0),
                                                    (0, 1e-200, 1e-200))}}, "non-zero"),
    ({"obj": ball(0.01), "force_sensor": {"index": ((0.01, 0, 0), (1.0, 0, 0), (0, 1e308, 0))}},
     "within ±1e3"),
    ({"obj": ball(0.01), "force_sensor": {"index": ((0.01, 0, 0), (1.0, 0, 0),
                                                    (0, np.nan, 0))}}, "axis"),
    ({"obj": ball(0.01), "force_sensor": {"index": ((0.01, 0, 0), (1.0, 0, 0), (0, 1))}},
     "axis"),
    ({"obj": ball(0.01), "force_sensor": {"index": ((0.01, 0, 0),)}}, r"\(point, normal\)"),
])
def test_bad_inputs_raise_typed_errors(kwargs, match):
    with pytest.raises(InvalidInputError, match=match):
        hp.HandPlant(**kwargs)


def test_bad_commands_raise_typed_errors():
    plant = hp.HandPlant(seed=1, subject="testbed", mode="built")
    for bad, match in (({"index": [0.1]}, r"commands\['index'\]"),
                       ({"index": [0.1, np.inf]}, "finite"),
                       ({"ring": [0.1, 0.2]}, "unknown finger"),
                       ([0.1] * 8, "dict")):
        with pytest.raises(InvalidInputError, match=match):
            plant.step(bad)
    with pytest.raises(ExohandError, match="push_object needs an object"):
        plant.push_object([0.0, 0.0, 1.0])
    # set-points beyond the motor limits are clamped, as the lab's code does
    plant.step({"thumb": [10.0, -10.0, 0.0, 0.0]})
    assert plant._command[4] == plant.values["motor_upper"]


def _read_one_by_one(plant, rng):
    """The plant's read as it was written first: one noise draw per sensor, each contact read
    by ``data.contact[i]`` in two loops (object, plates). The check of the one-pass read."""
    v, d, lay = plant.values, plant.data, plant._layout
    sd = d.sensordata
    out = {}
    for field in ("motor", "exo", "finger"):
        raw = np.concatenate([sd[lay.sensor[field][f]] for f in hp.FINGERS])
        out[f"true_{field}"] = raw
        if field == "motor":
            out[field] = np.round(raw / v["motor_encoder_step"]) * v["motor_encoder_step"]
        else:
            noisy = (raw + plant._errors[field]
                     + v["joint_sensor_noise"] * rng.normal(size=raw.size))
            out[field] = np.round(noisy / v["joint_sensor_step"]) * v["joint_sensor_step"]
    out["pads"] = [sd[lay.sensor["pad"][f]] + v["mocap_noise"] * rng.normal(size=3)
                   for f in hp.FINGERS]
    out["true_pads"] = [sd[lay.sensor["pad"][f]] for f in hp.FINGERS]
    pads, plates = {f: np.zeros(3) for f in hp.FINGERS}, {f: np.zeros(3) for f in lay.plates}
    other = np.zeros(3)
    owner = {b: f for f, b in lay.pad_bodies.items()}
    plate_owner = {g: f for f, (g, _) in lay.plates.items()}
    f6 = np.zeros(6)
    for i in range(d.ncon):
        con = d.contact[i]
        mujoco.mj_contactForce(plant.model, d, i, f6)
        world = con.frame.reshape(3, 3).T @ f6[:3]
        g1, g2 = con.geom1 in lay.object_geoms, con.geom2 in lay.object_geoms
        if g1 or g2:
            finger = owner.get(int(plant.model.geom_bodyid[con.geom1 if g2 else con.geom2]))
            if finger is not None:
                pads[finger] += world if g2 else -world
            else:
                other += world if g2 else -world
        p = plate_owner.get(con.geom2, plate_owner.get(con.geom1))
        if p is not None:
            plates[p] += world if con.geom2 in plate_owner else -world
    out["plates"] = [x + hp.FORCE_NOISE * rng.normal(size=3) for x in plates.values()]
    out["object"] = sd[lay.sensor["object_pos"]] + v["mocap_noise"] * rng.normal(size=3)
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, sd[lay.sensor["object_quat"]])
    out["object_R"], out["other"] = R.reshape(3, 3), other
    return out, pads, plates


def test_one_pass_read_equals_the_sensors_read_one_by_one():
    """The plant's read (one noise draw, sensors by one index each, contacts in one pass) gives
    the numbers of the sensors read one at a time, bit for bit, with the plates touched."""
    from exohand.control.grasp import HandGraspController
    from exohand.testbed import hand_experiments as he

    hx = eh.HandExo.maestro(eh.Hand.default())
    plant, contacts, pp = he.pinch_setup(hx, seed=3)
    ctrl = HandGraspController(hx, contacts, dt=plant.timestep, posture=pp.q,
                               gravity_hand=plant.gravity_hand, close_time=0.3)
    m = plant.measure()
    touched = dict.fromkeys(("thumb", "index"), 0)
    for k in range(600):
        m = plant.step(ctrl.step(m, forces={f: 1.0 * contacts[f].normal for f in contacts}))
        if k % 100 == 99:
            state = plant._noise.bit_generator.state
            rng = np.random.Generator(type(plant._noise.bit_generator)())
            rng.bit_generator.state = state
            want, pads, plates = _read_one_by_one(plant, rng)
            got = plant._read()
            for field in ("motor", "exo", "finger"):
                for key in (field, f"true_{field}"):
                    assert np.array_equal(np.concatenate([getattr(got, key)[f]
                                                          for f in hp.FINGERS]), want[key])
            assert all(np.array_equal(got.true_pads[f], p)
                       for f, p in zip(hp.FINGERS, want["true_pads"], strict=True))
            assert np.array_equal(got.other_force, want["other"])
            assert np.array_equal(got.object_pose[:3, :3], want["object_R"])
            assert np.array_equal(got.true_object_pose[:3, :3], want["object_R"])
            assert all(np.array_equal(got.pads[f], p)
                       for f, p in zip(hp.FINGERS, want["pads"], strict=True))
            assert all(np.array_equal(got.pad_forces[f], pads[f]) for f in hp.FINGERS)
            assert all(np.array_equal(got.true_object_force[f], plates[f]) for f in plates)
            assert all(np.array_equal(got.object_force[f], x)
                       for f, x in zip(plates, want["plates"], strict=True))
            assert np.array_equal(got.object_pose[:3, 3], want["object"])
            # the next draw continues where the one-by-one reads stopped
            assert plant._noise.bit_generator.state == rng.bit_generator.state
            for f, x in plates.items():
                touched[f] += float(np.linalg.norm(x)) > 0.05
    assert min(touched.values()) >= 3  # each plate pressed in half of the compared reads


def test_a_recorded_frame_puts_the_urdf_model_where_the_plant_is():
    """The replay's frame (joint positions by name, object geoms) on urdf/hand_exo.urdf: with
    the plant's segment-length errors zeroed, Pinocchio's pads land on MuJoCo's pad sites, and
    the object's core geom is where the object's pose sensor says."""
    import pinocchio as pin

    from exohand import assets
    from exohand.testbed import hand_experiments as he

    exact = {f"{part}_error_{f}": 0.0 for part in ("proximal", "middle") for f in hp.FINGERS}
    T = np.eye(4)
    T[:3, 3] = [0.09, 0.05, 0.01]
    plant = hp.HandPlant(seed=2, subject="testbed", obj=ball(0.012), obj_pose=T, values=exact)
    m = plant.step(plant.motor_centers())
    for _ in range(30):  # the motors move the fingers: not the assembly pose
        m = plant.step({f: c + 0.2 for f, c in plant.motor_centers().items()})
    frame = he.record_frame(plant, m)
    model = pin.buildModelFromUrdf(str(assets.urdf_path("hand_exo")))
    data = model.createData()
    q = pin.neutral(model)
    for name, value in zip(plant.urdf_joints, frame["q"], strict=True):
        q[model.idx_qs[model.getJointId(name)]] = value
    assert len(plant.urdf_joints) == model.njoints - 1  # every URDF joint, no other
    pin.framesForwardKinematics(model, data, q)
    for f, p in zip(hp.FINGERS, frame["pads"], strict=True):
        np.testing.assert_allclose(data.oMf[model.getFrameId(f"{f}_pad")].translation, p,
                                   atol=1e-9)
    assert frame["object"].shape == (1, 4, 4)
    np.testing.assert_allclose(frame["object"][0], m.true_object_pose, atol=1e-12)
    frames = he.stack_frames(plant, [frame, frame])
    assert frames["frames_q"].shape == (2, len(plant.urdf_joints))
    assert list(frames["frames_object_kind"]) == ["sphere"]
    np.testing.assert_allclose(frames["frames_object_size_m"][0, 0], 0.012)


def test_a_mesh_object_is_recorded_with_its_triangles():
    """A mesh object's replay keeps MuJoCo's own triangles (geom frame): placed at the geom's
    recorded pose they are the triangles MuJoCo collides, where MuJoCo has them."""
    from exohand.models.objects import mesh_path
    from exohand.testbed import hand_experiments as he

    spec = grasp.Mesh.from_file(mesh_path("egg"), mass=0.06).spec(friction=0.8)
    T = np.eye(4)
    T[:3, 3] = [0.09, 0.06, 0.01]
    plant = hp.HandPlant(seed=1, subject="testbed", obj=spec, obj_pose=T)
    m = plant.step(plant.motor_centers())
    frames = he.stack_frames(plant, [he.record_frame(plant, m)])
    assert list(frames["frames_object_kind"]) == ["mesh"]
    V = frames["frames_object_vertices_m"][frames["frames_object_vertex_cuts"][0]:
                                          frames["frames_object_vertex_cuts"][1]]
    F = frames["frames_object_faces"]
    assert len(V) > 20 and F.max() < len(V)
    G = frames["frames_object_T"][0, 0]
    # the vertices in the hand frame span the egg where the object sits (its pose sensor)
    world = V @ G[:3, :3].T + G[:3, 3]
    centre = m.true_object_pose[:3, 3]
    assert np.linalg.norm(world.mean(axis=0) - centre) < 5e-3
    extent = np.ptp(world, axis=0)
    assert 0.03 < extent.max() < 0.08  # an egg: tens of millimetres, not metres or microns


def test_a_refused_push_keeps_the_push_and_a_diverged_step_raises():
    """push_object checks its force before it drops the push that is on; a step MuJoCo had to
    reset (its state diverged, then set back to the start) raises instead of reading on."""
    T = np.eye(4)
    T[:3, 3] = [0.12, 0.09, -0.03]  # out of the hand's reach
    plant = hp.HandPlant(seed=1, subject="testbed", obj=ball(0.01), obj_pose=T)
    b = plant._layout.object_body
    plant.push_object([0.0, 0.0, 1.0])
    for bad, match in (([np.nan, 0.0, 0.0], "finite"), ([1e12, 0.0, 0.0], "within ±1000 N")):
        with pytest.raises(InvalidInputError, match=match):
            plant.push_object(bad)
        assert plant.data.xfrc_applied[b, 2] == 1.0
    plant.push_object(None)
    plant.step()
    plant.data.qpos[0] = 1e11  # a state MuJoCo cannot step: it resets to the start
    with pytest.raises(ExohandError, match="diverged"):
        plant.step()
