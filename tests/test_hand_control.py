"""The grasp controller through the exo (issue 22 point 3) and the hand_pinch_force run."""

import math
from types import SimpleNamespace

import numpy as np
import pinocchio as pin
import pytest

import exohand as eh
from exohand.control.grasp import GraspContact, HandGraspController
from exohand.errors import InvalidInputError

pytest.importorskip("mujoco")
from exohand.testbed import hand_experiments as he  # noqa: E402

HX = eh.HandExo.maestro(eh.Hand.default())
Q = {"thumb": np.radians(he.PLAN_Q["thumb"]), "index": np.radians(he.PLAN_Q["index"])}
PP = he.pinch_posture(HX)


def contacts(force=(0.0, 0.0, 0.0)):
    return {f: GraspContact(np.array([0.1, 0.06, 0.02]), np.array([1.0, 0.0, 0.0]),
                            np.array(force)) for f in ("thumb", "index")}


def reading(motor, qe=None):
    qe = {f: HX.modules[f].exo_angles(Q[f]) for f in Q} if qe is None else qe
    return SimpleNamespace(motor=motor, exo=qe)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"model": "calibrated"}, "unknown model"),
    ({"interaction": 1}, "interaction"),
    ({"anti_windup": 1}, "anti_windup"),
    ({"anti_windup": True}, "needs force_sensor=True"),
    ({"dt": 0.0}, "dt"),
    ({"joint_stiffness": -1.0}, "joint_stiffness"),
    ({"posture": {"middle": np.zeros(4)}}, "unknown finger"),
    ({"contacts": {"ring": None}}, "unknown finger"),
    ({"contacts": {"index": (1, 2, 3)}}, "GraspContact"),
    ({"contacts": {"index": GraspContact(np.zeros(3), np.array([2.0, 0, 0]), np.zeros(3))}},
     "unit vector"),
])
def test_bad_options_raise_typed_errors(kwargs, match):
    args = {"contacts": contacts(), **kwargs}
    with pytest.raises(InvalidInputError, match=match):
        HandGraspController(HX, args.pop("contacts"), **args)


def test_bad_readings_raise_and_leave_the_state_unchanged():
    ctrl = HandGraspController(HX, contacts())
    zero = {f: np.zeros(4) for f in Q}
    for meas, match in ((SimpleNamespace(motor=zero), "'exo'"),
                        (reading({"thumb": np.zeros(4)}), "finger 'index'"),
                        (reading({"thumb": np.zeros(4), "index": [0, 0, np.nan, 0]}), "finite"),
                        (reading({"thumb": np.zeros(3), "index": np.zeros(4)}), "thumb"),
                        # float64 arrays (the fast path) with an inf, and past the range
                        (reading({"thumb": np.zeros(4), "index": np.array([0, np.inf, 0, 0])}),
                         "finite"),
                        (reading({"thumb": np.zeros(4), "index": np.array([0, 2e3, 0, 0])}),
                         r"meas.motor\['index'\] must lie within ±1000, got")):
        with pytest.raises(InvalidInputError, match=match):
            ctrl.step(meas)
    assert ctrl.time == 0.0 and ctrl._zero is None
    for args, match in ((("index", [np.nan] * 4, np.zeros(4)), "finite"),
                        (("index", np.zeros(3), np.zeros(4)), "shape"),
                        (("ring", np.zeros(4), np.zeros(4)), "unknown finger")):
        with pytest.raises(InvalidInputError, match=match):
            ctrl.sea_torques(*args)
    with pytest.raises(InvalidInputError, match="object_force"):
        HandGraspController(HX, contacts(), force_sensor=True).step(reading(zero))
    with pytest.raises(InvalidInputError, match="within"):
        ctrl.step(reading(zero), forces={"index": [100.0, 0.0, 0.0]})
    with pytest.raises(InvalidInputError, match=r"forces\['index'\] must be within ±50 N"):
        ctrl.step(reading(zero), forces={"index": np.array([0.0, -60.0, 0.0])})
    # lists and arrays are the same readings
    a = HandGraspController(HX, contacts()).step(reading({f: np.full(4, 0.01) for f in Q}),
                                                 forces={"index": [0.1, 0.0, 0.0]})
    b = HandGraspController(HX, contacts()).step(reading({f: [0.01] * 4 for f in Q}),
                                                 forces={"index": np.array([0.1, 0.0, 0.0])})
    assert all(np.array_equal(a[f], b[f]) for f in a)


def test_a_reading_outside_the_rom_leaves_the_state_as_it_was():
    """A reading the loops cannot close at raises before anything moves: the next good
    step equals a fresh controller's, bit for bit (and a reading refilled in place is a
    new reading: the velocity filter keeps its own copy)."""
    qe = {f: HX.modules[f].exo_angles(Q[f]) for f in Q}
    motor = {f: np.full(4, 0.01) for f in Q}
    bad = dict(qe, index=np.full(4, 5.0))
    ctrl = HandGraspController(HX, contacts())
    with pytest.raises(eh.errors.ExohandError):
        ctrl.step(reading(motor, bad))
    assert ctrl._zero is None and ctrl.time == 0.0
    fresh = HandGraspController(HX, contacts())
    buffers = {f: v.copy() for f, v in qe.items()}
    for k in range(3):
        now = {f: v + 1e-3 * k for f, v in qe.items()}
        for f in buffers:  # one buffer per finger, refilled in place as a hardware loop does
            buffers[f][:] = now[f]
        a, b = ctrl.step(reading(motor, buffers)), fresh.step(reading(motor, now))
        assert all(np.array_equal(a[f], b[f]) for f in a)
    assert np.all(ctrl._vel["index"] != 0.0)


@pytest.mark.parametrize("measured", [0.0, 40.0])
def test_anti_windup_stops_the_load_cells_integral_at_a_motor_limit(measured):
    """Asked 20 N a pad (beyond the motors' reach: a command clips at its upper limit), the
    load cells reading ``measured``: without the guard the integral grows every step; with
    it, once a motor sits at its limit, only an increment that takes the motors back off it
    (a reading above the demand) is integrated."""
    qe = {k: HX.modules[k].exo_angles(PP.q[k]) for k in PP.q}
    rest = {k: np.array([float(d.sea.motor_angle(0.0, e)) for d, e in
                         zip(HX.drives[k], qe[k], strict=True)]) for k in PP.q}
    normal = {"thumb": PP.normal, "index": -PP.normal}
    cs = {k: GraspContact(PP.points[k], normal[k], 20.0 * normal[k]) for k in PP.q}
    meas = SimpleNamespace(motor=rest, exo=qe,
                           object_force={k: measured * normal[k] for k in PP.q})
    integral = {}
    for guard in (False, True):
        ctrl = HandGraspController(HX, cs, force_sensor=True, anti_windup=guard, posture=PP.q,
                                   close_time=0.0, blend_time=0.0)
        for _ in range(3):
            out = ctrl.step(meas)
        assert any(np.any(out[k] >= np.pi / 5) for k in out)  # a motor at its upper limit
        integral[guard] = dict(ctrl._force_integral)
    step = ctrl.force_ki * (20.0 - measured) * ctrl.dt  # one step's increment [N]
    for k in PP.q:
        assert integral[False][k] == pytest.approx(3 * step, rel=1e-12)
        # growing: only the first step's (no motor at a limit yet); shrinking: every step's
        want = step if measured < 20.0 else 3 * step
        assert integral[True][k] == pytest.approx(want, rel=1e-12)


def test_urdf_values_are_urdf_configuration_bit_for_bit():
    """The plain-float URDF values (ExoLinksWeight's central differences) equal the general
    single path's, joint by joint, on random postures of two hands' modules."""
    rng = np.random.default_rng(4)
    for hx in (HX, eh.HandExo.maestro(eh.Hand.from_dimensions(hand_length=0.17, side="left"))):
        for module in hx.modules.values():
            done = 0
            for qf in module.finger.random_configurations(40, rng=rng):
                qf[list(module._held)] = list(module._held.values())
                try:
                    qe = module.exo_angles(qf)
                except eh.errors.ExohandError:  # outside the module's ROM
                    continue
                want = module.urdf_configuration(qe)
                got = module.urdf_values(qe)
                assert set(module.urdf_joint_names) == set(want)
                assert [want[n] for n in module.urdf_joint_names] == got
                done += 1
            assert done >= 10


def test_the_force_chain_commands_equal_forces_to_motors_in_a_static_case():
    # Forces the chain carries with positive (flexing) torques: the dead band's c_r side.
    f = {"thumb": np.array([0.5, 0.6, -1.2]), "index": np.array([-1.5, -0.3, 0.1])}
    ref = HX.forces_to_motors(Q, f, point="pad")
    qe = {k: c.qe for k, c in ref.items()}
    # unloaded start: motors at the model's zero-torque angles (so the zeros are the model's)
    rest = {k: np.array([float(d.sea.motor_angle(0.0, e)) for d, e in
                         zip(HX.drives[k], qe[k], strict=True)]) for k in Q}
    ctrl = HandGraspController(HX, {k: GraspContact(np.zeros(3), np.array([1.0, 0, 0]), f[k])
                                    for k in Q}, close_time=0.0, blend_time=0.0,
                               branch_width=1e-9, ki=0.0)  # no integral left from step 1
    first = ctrl.step(reading(rest, qe))
    # the springs now carry what the chain asked: no torque error, no correction
    loaded = {k: ref[k].motor for k in Q}
    second = ctrl.step(reading(loaded, qe))
    for k in Q:
        big = ref[k].tau_exo > 1e-6  # forces_to_motors(branch="up"): the c_r side
        np.testing.assert_allclose(ctrl.tau_d[k], ref[k].tau_exo, atol=1e-12)
        np.testing.assert_allclose(ctrl.tau_measured[k][big], ref[k].tau_exo[big], rtol=1e-9)
        np.testing.assert_allclose(np.clip(ref[k].motor, -np.pi / 6, np.pi / 5)[big],
                                   second[k][big], atol=1e-9)
        assert not np.allclose(first[k], second[k])  # the first step's PI saw the full error


def test_without_the_interaction_model_exo_torques_are_the_driven_finger_torques():
    f = np.array([-1.5, -0.3, 0.1])
    ctrl = HandGraspController(HX, contacts(), interaction=False)
    fi = HX.modules["index"].finger
    tau_f = fi.jacobian(Q["index"], point="pad").T @ (fi.T_hand_base[:3, :3].T @ f)
    np.testing.assert_allclose(ctrl.exo_torques("index", Q["index"], f), tau_f)
    with_model = HandGraspController(HX, contacts()).exo_torques("index", Q["index"], f)
    assert not np.allclose(with_model, tau_f)


def test_the_contact_jacobian_matches_finite_differences_and_is_the_pads_at_the_pad():
    pad = {f: GraspContact(HX.modules[f].finger.T_hand_base[:3, :3]
                           @ HX.modules[f].finger.fingertip(Q[f], point="pad")
                           + HX.modules[f].finger.T_hand_base[:3, 3], np.array([1.0, 0, 0]),
                           np.zeros(3)) for f in Q}
    ctrl = HandGraspController(HX, pad, posture=Q)
    for f in Q:
        fi = HX.modules[f].finger
        np.testing.assert_allclose(ctrl.contact_jacobian(f, Q[f]), fi.jacobian(Q[f], point="pad"),
                                   atol=1e-12)
    # a contact off the pad: central differences of the point carried by the distal segment
    ctrl = HandGraspController(HX, {f: GraspContact(PP.points[f], np.array([1.0, 0, 0]),
                                                    np.zeros(3)) for f in Q}, posture=PP.q)
    for f in Q:
        fi = HX.modules[f].finger
        T0 = fi.pose(PP.q[f], f"{f}_distal")
        local = T0[:3, :3].T @ (fi.T_hand_base[:3, :3].T @ (PP.points[f] - fi.T_hand_base[:3, 3])
                                - T0[:3, 3])

        def point(q, fi=fi, f=f, local=local):
            T = fi.pose(q, f"{f}_distal")
            return T[:3, :3] @ local + T[:3, 3]

        h = 1e-6
        fd = np.column_stack([(point(PP.q[f] + h * e) - point(PP.q[f] - h * e)) / (2 * h)
                              for e in np.eye(fi.nq)])
        np.testing.assert_allclose(ctrl.contact_jacobian(f, PP.q[f]), fd, atol=1e-7)


def test_the_pinch_posture_opposes_the_capsules_inside_the_exo_rom():
    from exohand.exo.rom import exo_range

    n = PP.normal
    assert PP.residual < 3e-3
    for f in ("thumb", "index"):
        fi = HX.modules[f].finger
        axis = (fi.T_hand_base @ fi.pose(PP.q[f], f"{f}_distal"))[:3, 0]
        assert abs(float(axis @ n)) < 1e-3  # each capsule lies flat on its face
        assert PP.roll[f] <= he.PINCH_CONE + 3e-3
        qe = HX.modules[f].exo_angles(PP.q[f])
        lo, hi = np.array(list(exo_range(HX.modules[f]).values())).T
        assert np.all(qe >= lo + he.ROM_MARGIN - 3e-3) and np.all(qe <= hi - he.ROM_MARGIN + 3e-3)
    gap = PP.points["index"] - PP.points["thumb"]
    np.testing.assert_allclose(gap, he.PINCH_GAP * n, atol=1e-4)  # opposed, the block between
    links = he._links(HX)
    assert len(links["thumb"]) >= 4 and len(links["index"]) >= 4  # two phalanges each
    clear = he._clearances(HX, PP.q, links, n, PP.points, he._plate_shift(HX, links))
    assert np.all(clear >= he.CLEARANCE - 3e-4)  # every other phalanx off the block


def test_the_pinch_object_sits_between_the_plants_distal_capsules():
    import mujoco

    plant, contacts, _ = he.pinch_setup(HX, seed=101, posture=PP)
    m = plant.model
    np.testing.assert_allclose(contacts["thumb"].normal, -contacts["index"].normal)
    for f in ("thumb", "index"):  # the model's radius (the pad's height) is the plant's capsule
        body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"{f}_distal")
        radii = {float(m.geom_size[g][0]) for g in range(m.ngeom) if m.geom_bodyid[g] == body}
        assert len(radii) == 1
        assert abs(radii.pop() - he._radius(HX.modules[f].finger)[0]) < 1e-6
    assert plant.measure().object_force is not None


def _finger_distances(plant):
    """Each colliding thumb/index geom's least MuJoCo distance to the block: (body, mm)."""
    import mujoco

    m, d = plant.model, plant.data
    mujoco.mj_forward(m, d)
    name = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, int(b)) or "" for b in m.geom_bodyid]
    block = [g for g in range(m.ngeom) if name[g] == "object" or name[g].startswith("plate_")]
    return [(name[g], 1e3 * min(mujoco.mj_geomDistance(m, d, g, o, 0.05, None) for o in block))
            for g in range(m.ngeom)
            if name[g].startswith(("thumb_", "index_")) and m.geom_contype[g]]


def test_at_the_pinch_posture_only_the_distal_segments_touch_the_block():
    # the seeded plant (its lengths and mounts) with the exo at the closed posture
    exo = {f: HX.modules[f].exo_angles(PP.q[f]) for f in ("thumb", "index")}
    dist = _finger_distances(he.pinch_plant(HX, PP, exo, seed=101))
    distal = [x for b, x in dist if b.endswith("_distal")]
    others = [x for b, x in dist if not b.endswith("_distal")]
    print(dist)
    assert len(distal) >= 4 and len(others) >= 4
    assert min(others) >= 2.0  # every other phalanx 2 mm off the block [mm]
    for f in ("thumb", "index"):  # each pad touches its plate (within 0.5 mm)
        assert min(x for b, x in dist if b == f"{f}_distal") <= 0.5


def test_each_plate_is_square_to_its_finger_and_the_contact_on_its_centre_line():
    """Square to the index's axis (as before) the thumb's plate met its segment at an angle:
    the planned thumb contact sat 5.0 mm off the plate's centre line and the thumb slid off
    the rim on 5 of 10 testbed seeds."""
    exo = {f: HX.modules[f].exo_angles(PP.q[f]) for f in ("thumb", "index")}
    plant = he.pinch_plant(HX, PP, exo, seed=101)
    d = plant.data
    for f in ("thumb", "index"):
        fi = HX.modules[f].finger
        axis = (fi.T_hand_base @ fi.pose(PP.q[f], f"{f}_distal"))[:3, 0]
        axis = axis - (axis @ PP.normal) * PP.normal
        site = plant._layout.plates[f][1]
        R, p = d.site_xmat[site].reshape(3, 3), d.site_xpos[site]
        np.testing.assert_allclose(abs(R[:, 0] @ PP.normal), 1.0, atol=1e-12)  # faces n
        np.testing.assert_allclose(R[:, 2], axis / np.linalg.norm(axis), atol=1e-12)
        local = R.T @ (PP.points[f] - p)  # the planned contact in the plate's frame
        assert abs(local[1]) < 1e-9  # on its centre line (the old thumb plate: 5.0 mm off)
        assert abs(local[0] - 0.5 * he.PLATE_THICKNESS) < 1e-9  # on its face
        assert abs(local[2]) < he.PLATE_HALF_WIDTH  # and within it


def test_the_tangential_stiffness_holds_the_planned_contact_point_across_its_normal():
    plant, contacts, pp = he.pinch_setup(HX, seed=1, posture=PP)
    ctrl = HandGraspController(HX, contacts, posture=pp.q, tangential_stiffness=100.0)
    for f, c in contacts.items():
        fi = HX.modules[f].finger
        np.testing.assert_allclose(ctrl._tangential(f, fi, pp.q[f], c), 0.0, atol=1e-12)
        q = pp.q[f] + np.radians([1.0, -1.0, 0.5, 0.5] if f == "index"
                                 else [1.0, -1.0, 0.0, 0.5, 0.5])
        F = ctrl._tangential(f, fi, q, c)
        # the contact point moved with the distal frame (Pinocchio's frame placement here)
        data = pin.Data(fi.model)
        pin.framesForwardKinematics(fi.model, data, q)
        M = data.oMf[fi.model.getFrameId(f"{f}_distal")]
        T0 = fi.T_hand_base
        p = T0[:3, :3] @ (M.rotation @ ctrl._offset[f] + M.translation) + T0[:3, 3]
        d = c.point - p
        assert float(np.linalg.norm(d)) > 1e-4  # the perturbation moved it
        np.testing.assert_allclose(F, 100.0 * (d - (c.normal @ d) * c.normal), atol=1e-12)
        assert abs(float(c.normal @ F)) < 1e-12  # across the normal only
    with pytest.raises(InvalidInputError, match="tangential_stiffness"):
        HandGraspController(HX, contacts, tangential_stiffness=-1.0)
    with pytest.raises(InvalidInputError, match="needs a posture for every contact"):
        HandGraspController(HX, contacts, posture={"index": pp.q["index"]},
                            tangential_stiffness=100.0)


def test_the_tangential_term_reaches_the_step_blended_in_with_the_force():
    """A step's force (``F``) with K_t against one without, from readings at a perturbed
    posture: nothing in the close phase, half mid-blend, all of it after."""
    plant, contacts, pp = he.pinch_setup(HX, seed=1, posture=PP)
    m = plant.measure()
    exo = {f: HX.modules[f].exo_angles(pp.q[f] + np.radians(
        [1.0, -1.0, 0.5, 0.5] if f == "index" else [1.0, -1.0, 0.0, 0.5, 0.5])) for f in contacts}
    reading = SimpleNamespace(motor=m.motor, exo=exo)
    ctrls = [HandGraspController(HX, contacts, posture=pp.q, tangential_stiffness=k, dt=0.05)
             for k in (100.0, 0.0)]
    for t in (0.0, 0.6, 1.0):  # close (0.5 s), mid-blend (0.2 s), force
        for c in ctrls:
            c.time = t
            c.step(reading)
        blend = min(1.0, max(0.0, (t - 0.5) / 0.2))
        for f, c in contacts.items():
            fi = HX.modules[f].finger
            qf = fi.clip(HX.modules[f].finger_angles(exo[f]))
            expected = blend * ctrls[0]._tangential(f, fi, qf, c)
            assert blend == 0.0 or float(np.linalg.norm(expected)) > 0.01  # not vacuous [N]
            np.testing.assert_allclose(ctrls[0].F[f] - ctrls[1].F[f], expected, atol=1e-12)


def test_the_pinch_starts_off_the_plates():
    plant, _, _ = he.pinch_setup(HX, seed=101, posture=PP)
    assert min(x for _, x in _finger_distances(plant)) >= 1e3 * he.START_GAP
    m0 = plant.step({})
    assert all(float(np.linalg.norm(v)) < 0.1 for v in m0.object_force.values())


def test_the_held_block_stays_put_with_nothing_touching_it():
    plant, _, _ = he.pinch_setup(HX, seed=101, posture=PP)
    x0 = plant.data.xpos[plant.model.body("object").id].copy()
    for _ in range(int(round(0.25 / plant.timestep))):
        plant.step({})
    # the weld's point at the block (the spec's default, 1 m off, let it move 13 mm in 0.1 s)
    assert float(np.linalg.norm(plant.data.xpos[plant.model.body("object").id] - x0)) < 5e-5


def test_pinch_force_rmse_through_the_chain_on_seeds_1_and_2():
    """Measured: 0.282 / 0.272 N with the finger and exo links' weight fed forward and the
    tangential stiffness (0.299 / 0.298 N without the tangential term — over the task's full
    4 s seed 2 then lost its index at 3.25 s —, 0.276 / 0.278 N with the finger links' weight
    only, 0.253 / 0.254 N with both plates square to the index, before 2026-12-24); 1.24 /
    1.25 N with no weight fed forward (the thumb's CMC ab/ad sagged 14° and it never reached
    its plate), 0.30 / 0.29 N so on a plant with gravity off — the weight was the cause. The
    full 4 s runs: 0.220 / 0.218 N (docs/hand_results.json)."""
    runs = {seed: he.pinch_run(HX, seed=seed, variant="chain", duration=1.5, posture=PP)
            for seed in (1, 2)}
    print({k: round(r["rmse"], 3) for k, r in runs.items()})
    assert all(r["rmse"] <= 0.5 and r["contact"] == 1.0 for r in runs.values())


def _exo_links_gradient(g, f, qe):
    """∂V/∂θ_e by differences, V the worn hand's potential less the finger's own (its model,
    its masses): the exo links' weight on ``f``'s exo joints without a stripped model or Sᵀ."""
    from exohand.exo.urdf import worn_hand_urdf

    worn = pin.buildModelFromXML(worn_hand_urdf(HX))
    worn.gravity = pin.Motion(np.asarray(g, dtype=float), np.zeros(3))
    wdata = worn.createData()
    module = HX.modules[f]
    fi = module.finger
    finger = pin.Model(fi.model)
    finger.gravity = pin.Motion(fi.T_hand_base[:3, :3].T @ g, np.zeros(3))
    fdata = finger.createData()

    def V(x):
        v = pin.neutral(worn)
        for name, value in module.urdf_configuration(x).items():
            v[worn.idx_qs[worn.getJointId(name)]] = value
        return (pin.computePotentialEnergy(worn, wdata, v)
                - pin.computePotentialEnergy(finger, fdata, module.finger_angles(x)))

    h = 1e-5
    return np.array([(V(qe + h * e) - V(qe - h * e)) / (2 * h) for e in np.eye(qe.size)])


def test_the_exo_links_weight_is_the_gradient_of_their_potential_energy():
    from exohand.control.grasp import ExoLinksWeight

    g = np.array([0.3, 9.7, -1.2])
    weight = ExoLinksWeight(HX, g, ("thumb", "index", "middle"))
    q = {"index": np.radians([5.0, 40.0, 45.0, 25.0]),
         "middle": np.radians([-4.0, 35.0, 50.0, 25.0]),
         "thumb": np.radians([30.0, 15.0, 0.0, 25.0, 20.0])}
    for f, qf in q.items():
        qe = HX.modules[f].exo_angles(qf)
        tau = weight.torques(f, qe)
        assert float(np.max(np.abs(tau))) > 1e-3  # a weight of mN·m: not a vacuous zero
        np.testing.assert_allclose(tau, _exo_links_gradient(g, f, qe), atol=1e-8)
        tau[:] = 0.0  # a copy: the kept value is not the caller's
        assert np.all(weight.torques(f, qe) != 0.0)


def test_the_exo_links_weight_refuses_bad_input_and_a_reset_forgets_it():
    from exohand.control.grasp import ExoLinksWeight

    for args, match in (((HX, [0.0, np.nan, 0.0], ("index",)), "gravity"),
                        ((HX, [0.0, 1e308, 0.0], ("index",)), "at most 30"),
                        ((HX, [0.0, 9.81], ("index",)), "gravity"),
                        ((HX, [0.0, 9.81, 0.0], ("ring",)), "unknown finger"),
                        ((HX, [0.0, 9.81, 0.0], "index"), "tuple of finger names")):
        with pytest.raises(InvalidInputError, match=match):
            ExoLinksWeight(*args)
    weight = ExoLinksWeight(HX, [0.0, 9.81, 0.0], ("index",))
    with pytest.raises(InvalidInputError, match="unknown finger"):
        weight.torques("middle", np.zeros(4))
    with pytest.raises(InvalidInputError, match="qe"):
        weight.torques("index", np.zeros(3))
    # reset(): the controller's next step is a fresh controller's (the reuse cache cleared)
    plant, contacts, pp = he.pinch_setup(HX, seed=1, posture=PP)
    m = plant.measure()
    used = HandGraspController(HX, contacts, posture=pp.q, gravity_hand=plant.gravity_hand)
    used.step(m)
    used.reset()
    moved = SimpleNamespace(motor=m.motor, exo={f: v + 0.008 for f, v in m.exo.items()})
    fresh = HandGraspController(HX, contacts, posture=pp.q, gravity_hand=plant.gravity_hand)
    a, b = used.step(moved), fresh.step(moved)
    assert all(np.array_equal(a[f], b[f]) for f in a)


def test_the_exo_links_weight_fed_forward_holds_the_posture_in_free_space():
    """The index MCP, the joint that carries the exo links' weight (7.1 mN·m here, 3.4° under
    the close phase's stiffness). Measured (seed 1, 0.6 s): 2.7° off its set-point with only
    the finger links' weight fed forward, 0.28° with the exo links' too; the PIP's 1.7° is not
    theirs (their 1.05 mN·m there would be 0.5°) and stays."""
    from exohand.control.grasp import GraspContact
    from exohand.testbed.hand_plant import HandPlant

    q = np.radians([0.0, 40.0, 45.0, 25.0])
    exo = {"index": HX.modules["index"].exo_angles(q)}
    g = np.array([0.0, 9.81, 0.0])
    contact = {"index": GraspContact(HX.hand.fingertip_in_hand("index", q, point="pad"),
                                     np.array([0.0, -1.0, 0.0]), np.zeros(3))}
    errors = []
    for exo_weight in (True, False):
        plant = HandPlant(seed=1, subject="testbed", exo=exo, gravity_hand=g)
        ctrl = HandGraspController(HX, contact, dt=plant.timestep, posture={"index": q},
                                   gravity_hand=g, close_time=10.0)
        if not exo_weight:
            ctrl._exo_weight = None
        m = plant.measure()
        for _ in range(int(round(0.6 / plant.timestep))):
            m = plant.step(ctrl.step(m))
        errors.append(abs(math.degrees(m.true_exo["index"][1] - ctrl._posture_qe["index"][1])))
    print(errors)
    assert errors[0] < 1.0 and errors[1] > 2.0


def test_the_controller_holds_the_links_weight_only_when_told_the_orientation():
    """gravity_hand feeds the fingers' weight forward down the force chain (and the exo links'
    own); refused if huge."""
    plant, contacts, pp = he.pinch_setup(HX, seed=1, posture=PP)
    m = plant.measure()
    bare = HandGraspController(HX, contacts, posture=pp.q)
    held = HandGraspController(HX, contacts, posture=pp.q, gravity_hand=plant.gravity_hand)
    a, b = bare.step(m), held.step(m)
    bare.step(m), held.step(m)
    weight = {f: held.tau_d[f] - bare.tau_d[f] for f in contacts}
    for f in contacts:
        module = HX.modules[f]
        qf = module.finger.clip(module.finger_angles(m.exo[f]))
        model = pin.Model(module.finger.model)
        model.gravity = pin.Motion(module.finger.T_hand_base[:3, :3].T @ plant.gravity_hand,
                                   np.zeros(3))
        tau_f = pin.computeGeneralizedGravity(model, model.createData(), qf)
        J = module.exo_angles_and_jacobian(qf)[1]
        # the finger links' weight down J_feᵀ, and the exo links' own: their potential's
        # gradient (the controller's is reused within 0.01 rad of where it was computed: 0.06
        # mN·m at most, measured)
        exo_links = _exo_links_gradient(plant.gravity_hand, f, module.exo_angles(qf))
        np.testing.assert_allclose(weight[f], J.T @ tau_f + exo_links, rtol=0, atol=1e-7)
        assert float(np.max(np.abs(weight[f]))) > 1e-3  # the weight is not negligible [N·m]
    assert any(np.any(a[f] != b[f]) for f in contacts)
    with pytest.raises(InvalidInputError, match="gravity_hand must be at most 30"):
        HandGraspController(HX, contacts, gravity_hand=(0.0, 100.0, 0.0))


def test_the_contact_state_places_the_distal_frame_as_finger_pose():
    """The step's one Pinocchio pass (contact Jacobian and distal frame together) gives the
    distal frame's placement that Finger.pose gives, bit for bit, on random postures."""
    ctrl = HandGraspController(HX, {f: GraspContact(PP.points[f], PP.normal, np.zeros(3))
                                    for f in ("thumb", "index")}, posture=PP.q)
    rng = np.random.default_rng(7)
    for f in ("thumb", "index"):
        fi = HX.modules[f].finger
        model = fi.model
        data, fid = pin.Data(model), model.getFrameId(f"{f}_distal")
        for q in fi.random_configurations(100, rng=rng):
            Jc, T = ctrl._contact_state(f, q)
            assert np.array_equal(T, fi.pose(q, f"{f}_distal"))
            # the contact point's Jacobian from a fresh Pinocchio pass: J_o − [r]ₓ J_ω
            J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
            r = data.oMf[fid].rotation @ ctrl._offset[f]
            np.testing.assert_allclose(Jc, J[:3] + np.cross(J[3:].T, r).T, atol=1e-15)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"mean": 1.0, "amplitude": 1.0}, r"mean ± \|amplitude\| must lie in \(0, 50\] N"),
    ({"mean": 45.0, "amplitude": 10.0}, "must lie in"),
    ({"period": 0.0}, "period"),
    ({"mean": float("nan")}, "mean"),
])
def test_the_pinch_reference_is_checked_before_the_set_up(kwargs, match):
    """mean ± |amplitude| must press and stay within the controller's pad force; the period
    is positive (a zero period divided by zero after the set-up had run)."""
    with pytest.raises(InvalidInputError, match=match):
        he.pinch_run(HX, seed=1, variant="chain", duration=1.0, posture=PP, **kwargs)


def test_a_hand_tasks_calibrated_variant_runs_no_single_finger_calibration(monkeypatch):
    """chain_calibrated on the hand calibrates itself (pinch_calibration): run_job must not
    run the single finger's calibration sweeps for it (it did, and failed on short runs)."""
    from exohand import tasks
    from exohand.testbed import experiments as ex

    def refuse(*args, **kwargs):
        raise AssertionError("the single-finger calibration ran for a hand task")

    monkeypatch.setattr(ex, "_calibration_of", refuse)
    monkeypatch.setattr(ex, "calibrated_models", refuse)
    keys = ("rmse", "bias", "demand_rmse", "loop_rmse", "model_rmse", "contact", "saturation")
    run = dict.fromkeys(keys, 0.0) | {"t": np.zeros(3), "desired": np.zeros(3),
                                         "measured": np.zeros((3, 2)), "frames": {}}
    monkeypatch.setattr(he, "pinch_run", lambda *a, **k: run)
    task = tasks.load("hand_pinch_force")
    out = ex.run_job(ex.Job(task, "chain_calibrated", 1, "mujoco", 0.3))
    assert out.metrics["hand_pinch_force_rmse_n_chain_calibrated"] == 0.0
