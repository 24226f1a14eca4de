"""Grasp analysis: contacts, the grasp map, quality and the force QP through the exoskeleton."""

import math

import numpy as np
import pinocchio as pin
import pytest

import exohand as eh
from exohand import assets, grasp
from exohand.grasp import contacts as gc
from exohand.grasp import quality

R = 0.03  # [m] sphere radius


def ring(mu, k=3, *, model="point", torsion=0.0, phase=0.0):
    """k contacts equally spaced on a sphere's equator, normals into the centre."""
    out = []
    for j in range(k):
        a = phase + 2.0 * math.pi * j / k
        p = R * np.array([math.cos(a), math.sin(a), 0.0])
        out.append(grasp.Contact(p, -p, mu=mu, model=model, torsion=torsion))
    return out


def random_rotation(rng):
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    return pin.Quaternion(q[0], q[1], q[2], q[3]).toRotationMatrix()


# ---------------------------------------------------------------- textbook cases
def test_antipodal_point_contacts_are_not_force_closure_soft_fingers_are():
    """Two point contacts cannot resist a torque about the line through them."""
    assert not grasp.force_closure(ring(0.5, 2))
    assert grasp.ferrari_canny(ring(0.5, 2)) == 0.0
    assert grasp.force_closure(ring(0.5, 2, model="soft", torsion=0.005))
    assert grasp.ferrari_canny(ring(0.5, 2, model="soft", torsion=0.005)) > 0.0


def test_three_contacts_on_the_equator_need_friction():
    assert grasp.force_closure(ring(0.3))
    assert not grasp.force_closure(ring(0.0))
    assert grasp.ferrari_canny(ring(0.0)) == 0.0


def test_epsilon_grows_with_friction_and_with_facets_towards_the_exact_cone():
    eps_mu = [grasp.ferrari_canny(ring(mu)) for mu in (0.2, 0.4, 0.8)]
    assert eps_mu[0] < eps_mu[1] < eps_mu[2]
    # Nested inscribed pyramids (4 ⊂ 8 ⊂ 16 ⊂ 32 edges) approach the exact cone from below:
    # REFERENCE §9 measured ε_L1 = 0.2875 for this grasp at m = 64.
    eps_m = [grasp.ferrari_canny(ring(0.5), facets=m) for m in (4, 8, 16, 32)]
    assert all(a < b for a, b in zip(eps_m, eps_m[1:], strict=False))
    assert eps_m[-1] < 0.2875 < eps_m[-1] + 0.002
    # ±2e-4: at m = 64 the cone's tangent frame alone moves ε by up to 0.06 % (REFERENCE §9
    # measured 0.02 % on its frames; the default tangent of issue 20 gives 0.28734), from
    # below: the exact cone's ε is 0.28766-0.28770.
    assert grasp.ferrari_canny(ring(0.5), facets=64) == pytest.approx(0.2875, abs=2e-4)
    assert grasp.ferrari_canny(ring(0.5), facets=64) < 0.28766


def test_linf_epsilon_is_at_least_l1():
    for mu in (0.3, 0.6):
        assert (grasp.ferrari_canny(ring(mu), norm="Linf")
                >= grasp.ferrari_canny(ring(mu), norm="L1") > 0.0)


def test_epsilon_is_invariant_to_rotating_the_whole_grasp(rng):
    base = ring(0.5, 4)
    three = ring(0.5, 3, phase=0.3)
    for _ in range(5):
        Rm = random_rotation(rng)
        moved = [c.moved(Rm) for c in base]
        assert grasp.ferrari_canny(moved) == pytest.approx(grasp.ferrari_canny(base), rel=1e-9)
        assert grasp.ferrari_canny([c.moved(Rm) for c in three], norm="Linf") == pytest.approx(
            grasp.ferrari_canny(three, norm="Linf"), rel=1e-9)
        assert quality.min_singular_value(moved) == pytest.approx(
            quality.min_singular_value(base), rel=1e-12)


def test_grasp_matrix_columns():
    c = grasp.Contact([0.01, 0.02, 0.03], [0, 0, -1], mu=0.5, model="soft", torsion=0.004)
    G = grasp.grasp_matrix([c])
    assert G.shape == (6, 4)
    f = np.array([0.3, -0.2, 1.0, 0.01])
    np.testing.assert_allclose(G @ f, np.concatenate(
        [f[:3], np.cross(c.point, f[:3]) + f[3] * c.normal]), atol=1e-15)
    assert grasp.grasp_matrix(ring(0.5)).shape == (6, 9)
    # Isotropy and singular values of the equator grasp: torques scaled by the radius.
    assert quality.grasp_isotropy(ring(0.5)) == pytest.approx(1 / math.sqrt(2), rel=1e-12)


def test_linearised_cone_is_inscribed_in_the_exact_cone(rng):
    c = grasp.Contact([0, 0, 0.02], [0, 0, -1], mu=0.6)
    edges = grasp.friction_cone_edges(c, 8)
    for e in edges:  # every edge on the exact cone's surface
        assert grasp.friction_margin(c, e) == pytest.approx(0.0, abs=1e-12)
    A = gc.cone_inequalities(c, 8)
    # Every edge lies on exactly two faces of the pyramid (tight there, strictly inside the
    # others): the faces are the pyramid's, not a looser or a tighter cone.
    for e in edges:
        values = A @ e
        assert np.sum(np.abs(values) < 1e-12) == 2 and np.all(values <= 1e-12)
    for _ in range(500):
        f = rng.normal(size=3)
        if np.all(A @ f <= 0.0):
            assert grasp.in_cone(c, f)
    assert not grasp.in_cone(c, [1.0, 0.0, -0.5])  # mostly tangential
    assert not grasp.in_cone(c, [0.0, 0.0, 1.0])  # pulling, not pushing


def test_bad_contacts():
    with pytest.raises(eh.InvalidInputError, match="mu must be a finite number >= 0"):
        grasp.Contact([0, 0, 0], [0, 0, 1], mu=-0.1)
    with pytest.raises(eh.InvalidInputError, match="normal must be a non-zero vector"):
        grasp.Contact([0, 0, 0], [0, 0, 0], mu=0.1)
    with pytest.raises(eh.InvalidInputError, match="unknown contact model 'sticky'"):
        grasp.Contact([0, 0, 0], [0, 0, 1], mu=0.1, model="sticky")
    with pytest.raises(eh.InvalidInputError, match="facets must be an integer >= 3"):
        grasp.ferrari_canny(ring(0.5), facets=2)
    with pytest.raises(eh.InvalidInputError, match="unknown norm 'L2'"):
        grasp.ferrari_canny(ring(0.5), norm="L2")
    with pytest.raises(eh.InvalidInputError, match="contacts must be a non-empty sequence"):
        grasp.grasp_matrix([])


# ---------------------------------------------------------------- the force QP
def test_force_qp_balances_the_wrench_inside_every_cone():
    cs = ring(0.5, 4)
    com = np.array([0.0, 0.0, 0.005])
    for g in ([0, 0, -9.81], [9.81, 0, 0], [3.0, -5.0, 8.0]):
        out = grasp.distribute_forces(cs, mass=0.2, gravity=g, com=com, min_normal=0.2,
                                      disturbances=False)
        res = out["gravity"]
        assert res.feasible, res.binding
        w = grasp.gravity_wrench(0.2, g, com=com)  # the same load about the origin
        G = grasp.grasp_matrix(cs)
        assert np.max(np.abs(G @ res.forces.ravel() + w)) < 1e-9
        for c, f in zip(cs, res.forces, strict=True):
            assert grasp.in_cone(c, f)  # the exact cone
            assert f @ c.normal >= 0.2 - 1e-9
        # the stated margin: 0.05 N of friction in reserve at every contact, and the load's
        # force (0.2 kg × 9.81 m/s²) on top (FRICTION_RESERVE = 1)
        assert np.all(res.friction_margins >= 0.05 + 0.2 * 9.81 - 1e-9)
        assert res.margin == (1.0, 1.0)
    # every disturbance of the set: its own forces, each balancing its own load
    out = grasp.distribute_forces(cs, mass=0.05, gravity=[0, 0, -9.81])
    assert list(out) == list(grasp.forces.DISTURBANCES)
    for name, a in grasp.disturbance_set([0, 0, -9.81]).items():
        np.testing.assert_allclose(grasp.grasp_matrix(cs) @ out[name].forces.ravel(),
                                   -np.concatenate([0.05 * a, np.zeros(3)]), atol=1e-9)


def test_friction_reserve_grows_with_the_load_and_gives_way_where_it_does_not_fit(hand, tripod):
    """The friction each contact keeps is 0.05 N + ρ‖m a‖: least force within it (the tightest
    contact exactly on it), ρ = 0 the fixed 0.05 N alone; where the limits do not leave it
    (a bare hand's torque budget under a heavy load), the largest fraction that fits, still
    more than the fixed part; bad values are refused by name."""
    cs = ring(0.5, 4)
    g = np.array([0.0, 0.0, -9.81])
    for mass, rho in ((0.05, 1.0), (0.5, 1.0), (0.5, 0.25), (0.5, 0.0)):
        res = grasp.distribute_forces(cs, mass=mass, gravity=g, disturbances=False,
                                      friction_reserve=rho)["gravity"]
        want = 0.05 + rho * mass * 9.81
        assert res.feasible and res.margin == (1.0, 1.0)
        assert res.friction_margins.min() == pytest.approx(want, abs=1e-7)  # least force: on it
    assert grasp.forces.FRICTION_RESERVE == 1.0  # the default these numbers are for
    # a bare hand's budget: the heavy tripod keeps what fits of the reserve, and no more force
    q, T, tri = tripod
    options = {"hand_exo": hand, "q": q, "T_hand_object": T, "gravity": g,
               "disturbances": False}
    cap = grasp.capacity(tri, **options)
    res = grasp.distribute_forces(tri, mass=0.9 * cap.mass, **options)["gravity"]
    assert res.feasible and res.margin[1] == 0.0 and 0.0 < res.margin[0] < 1.0
    kept = res.margin[0] * (0.05 + 0.9 * cap.mass * 9.81)
    assert kept > 0.05 and res.friction_margins.min() == pytest.approx(kept, rel=1e-5)
    for bad in (-0.1, float("nan"), 101.0, "1"):
        with pytest.raises(eh.InvalidInputError, match="friction_reserve"):
            grasp.ForceQP(cs, friction_reserve=bad)
    for bad in (-1.0, float("nan"), 1e9):
        with pytest.raises(eh.InvalidInputError, match="reserve_load"):
            grasp.ForceQP(cs).solve(grasp.gravity_wrench(0.1, g), reserve_load=bad)


def test_every_disturbance_of_a_set_keeps_the_reserve_of_its_largest_load():
    """Under the six disturbances the reserve is sized by the set's largest load, ‖g − 10 ẑ‖
    m (here −z), for every entry: +z, whose load g + 10 ẑ nearly vanishes, keeps it too."""
    cs = ring(0.5, 4)
    g = np.array([0.0, 0.0, -9.81])
    mass = 0.2
    out = grasp.distribute_forces(cs, mass=mass, gravity=g)
    loads = grasp.disturbance_set(g)
    largest = mass * max(np.linalg.norm(a) for a in loads.values())
    assert largest == pytest.approx(mass * 19.81)
    assert np.linalg.norm(loads["+z"]) < 0.2  # the nearly weightless entry
    for name, res in out.items():
        assert res.feasible and res.margin == (1.0, 1.0), name
        assert res.friction_margins.min() == pytest.approx(0.05 + largest, abs=1e-7), name
    # one wrench alone sizes the reserve by itself, or by the load it is given
    qp = grasp.ForceQP(cs)
    w = np.concatenate([mass * loads["+z"], np.zeros(3)])
    assert qp.solve(w).friction_margins.min() == pytest.approx(
        0.05 + mass * np.linalg.norm(loads["+z"]), abs=1e-7)
    assert qp.solve(w, reserve_load=largest).friction_margins.min() == pytest.approx(
        0.05 + largest, abs=1e-7)


def test_force_qp_infeasible_is_detected_and_named():
    res = grasp.distribute_forces(ring(0.0), mass=0.1, gravity=[0, 0, -9.81],
                                  disturbances=False)["gravity"]
    assert not res.feasible and np.all(np.isfinite(res.forces))
    assert res.binding and all(b.startswith("no friction at contact") for b in res.binding)
    two = ring(0.5, 2)  # no torque about the contact axis at all
    res = grasp.ForceQP(two).solve([0, 0, 0, 0.01, 0, 0])
    assert not res.feasible
    assert res.binding == ("wrench balance (G f = −w has no solution with these contacts)",)


# ---------------------------------------------------------------- through the exoskeleton
@pytest.fixture(scope="module")
def tripod(hand):
    """A hand posture and the object whose contacts sit at its three finger pads."""
    q = {"index": np.radians([0.0, 40.0, 45.0, 25.0]),
         "middle": np.radians([0.0, 35.0, 50.0, 25.0]),
         "thumb": np.radians([30.0, 15.0, 0.0, 25.0, 20.0])}
    pads = hand.fingertips_in_hand(q, point="pad")
    centre = np.mean(list(pads.values()), axis=0)
    T = np.eye(4)
    T[:3, 3] = centre
    cs = [grasp.Contact(p - centre, centre - p, mu=0.8, finger=n) for n, p in pads.items()]
    return q, T, cs


def test_finger_torques_are_pinocchio_frame_jacobians_transposed(hand, tripod):
    """τ_i = J_iᵀ f_i with J_i the pad Jacobian of hand.urdf (Pinocchio), not ours."""
    q, T, cs = tripod
    hx = eh.HandExo.maestro(hand)
    res = grasp.ForceQP(cs, hand_exo=hx).solve(grasp.gravity_wrench(0.05, [0, 0, -9.81]), q=q,
                                               T_hand_object=T)  # no link weight: gravity=None
    model = pin.buildModelFromUrdf(str(assets.urdf_path("hand")))
    data = model.createData()
    q_all = np.concatenate([q[n] for n in hand.finger_names])
    pin.computeJointJacobians(model, data, q_all)
    pin.framesForwardKinematics(model, data, q_all)
    from exohand.grasp.forces import PASSIVE_STIFFNESS, REST_POSTURE

    rest = {n: np.array([0.0 if j.endswith("_abad") else REST_POSTURE
                         for j in hand.finger(n).joint_names]) for n in q}

    for c, f in zip(cs, res.forces, strict=True):
        fid = model.getFrameId(f"{c.finger}_pad")
        J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
        cols = [model.idx_vs[model.getJointId(j)] for j in hand.finger(c.finger).joint_names]
        expected = J[:, cols].T @ (T[:3, :3] @ f[:3]) + PASSIVE_STIFFNESS * (
            q[c.finger] - rest[c.finger])
        np.testing.assert_allclose(res.tau_finger[c.finger], expected, atol=1e-12)


def test_capacity_is_where_feasibility_ends_and_names_the_actuator(hand, tripod):
    q, T, cs = tripod
    hx = eh.HandExo.maestro(hand)
    options = {"hand_exo": hx, "q": q, "T_hand_object": T, "gravity": [0, 0, -9.81],
               "disturbances": False}
    cap = grasp.capacity(cs, **options)
    assert 0.05 < cap.mass < 5.0 and cap.direction == "gravity"
    below = grasp.distribute_forces(cs, mass=0.99 * cap.mass, **options)["gravity"]
    above = grasp.distribute_forces(cs, mass=1.01 * cap.mass, **options)["gravity"]
    assert below.feasible and not above.feasible
    assert any(b.startswith("torque limit of ") for b in cap.binding)
    assert above.binding[0] in cap.binding
    # Below the limit every exo torque is inside its SEA range, with the margin reported.
    for finger, taus in below.tau_exo.items():
        for d, tau, e in zip(hx.drives[finger], taus, hx.exo_angles({finger: q[finger]})[finger],
                             strict=True):
            lo, hi = d.torque_range(float(e))
            assert lo - 1e-9 <= tau <= hi + 1e-9
            assert below.torque_margins[d.joint] == pytest.approx(min(tau - lo, hi - tau))


def test_little_friction_capacity_is_where_the_exact_cones_end(hand, tripod):
    """μ = 0.2: 1 % below the capacity the forces are inside every exact cone and torque
    range; 1 % above there are none, and what binds is among the capacity's binding set."""
    q, T, cs = tripod
    slippery = [grasp.Contact(c.point, c.normal, mu=0.2, finger=c.finger) for c in cs]
    hx = eh.HandExo.maestro(hand)
    options = {"hand_exo": hx, "q": q, "T_hand_object": T, "gravity": [0, 0, -9.81],
               "disturbances": False}
    cap = grasp.capacity(slippery, **options)
    below = grasp.distribute_forces(slippery, mass=0.99 * cap.mass, **options)["gravity"]
    above = grasp.distribute_forces(slippery, mass=1.01 * cap.mass, **options)["gravity"]
    assert below.feasible and not above.feasible
    assert min(below.torque_margins.values()) >= -1e-9
    assert np.all(below.friction_margins >= -1e-9)
    assert above.binding[0] in cap.binding


def test_effort_objective_and_as_built_mode(hand, tripod):
    q, T, cs = tripod
    w = grasp.gravity_wrench(0.05, [0, -9.81, 0])
    full = eh.HandExo.maestro(hand)
    force = grasp.ForceQP(cs, hand_exo=full).solve(w, q=q, T_hand_object=T)
    effort = grasp.ForceQP(cs, hand_exo=full, objective="effort").solve(w, q=q,
                                                                         T_hand_object=T)
    assert force.feasible and effort.feasible

    def cost(r):
        return sum(float(np.sum((t / np.array([hi - lo for lo, hi in (
            d.torque_range(float(e)) for d, e in zip(full.drives[n], full.exo_angles(
                {n: q[n]})[n], strict=True))])) ** 2)) for n, t in r.tau_exo.items())

    assert cost(effort) <= cost(force) + 1e-9
    built = eh.HandExo.maestro(hand, mode="built")
    qb = dict(q)
    for n in ("index", "middle"):
        qb[n] = np.array([0.0, q[n][1], q[n][2], 0.67 * q[n][2]])
    # The as built exo cannot push on the held ab/ad at 0: with a passive hand (budget 0)
    # these contact normals, off the fingers' flexion planes, put ab/ad torque there that
    # nothing supplies; with a budget the human supplies it, within the budget.
    passive = grasp.ForceQP(cs, hand_exo=built).solve(w, q=qb, T_hand_object=T)
    assert not passive.feasible
    assert any(b.startswith("human torque budget at ") for b in passive.binding)
    helped = grasp.ForceQP(cs, hand_exo=built, human_budget=0.05).solve(w, q=qb,
                                                                        T_hand_object=T)
    assert helped.feasible
    for n in ("index", "middle"):
        assert abs(helped.tau_finger[n][0]) <= 0.05 + 1e-9
        assert helped.tau_exo[n].shape == (2,)


def test_exo_options_are_checked(hand, tripod):
    q, T, cs = tripod
    hx = eh.HandExo.maestro(hand)
    g = [0, 0, -9.81]
    with pytest.raises(eh.InvalidInputError, match="give q \\(finger angles\\)"):
        grasp.distribute_forces(cs, mass=0.05, gravity=g, hand_exo=hx)
    with pytest.raises(eh.InvalidInputError, match="T_hand_object must be a finite 4x4 rigid"):
        grasp.distribute_forces(cs, mass=0.05, gravity=g, hand_exo=hx, q=q,
                                T_hand_object=2 * np.eye(4))
    with pytest.raises(eh.InvalidInputError, match="objective='effort' needs hand_exo"):
        grasp.ForceQP(cs, objective="effort")
    anonymous = [grasp.Contact(c.point, c.normal, mu=c.mu) for c in cs]
    with pytest.raises(eh.InvalidInputError, match="contact 0 names no finger"):
        grasp.capacity(anonymous, gravity=g, hand_exo=hx, q=q, T_hand_object=T)
    with pytest.raises(eh.InvalidInputError, match="hand_exo must be an exohand.HandExo"):
        grasp.capacity(cs, gravity=g, hand_exo="maestro")


# ---------------------------------------------------------------- objects and the planner
def test_primitives_nearest_points_and_normals(rng):
    from exohand.grasp import Box, Cylinder, Sphere

    for obj in (Sphere(radius=0.02, mass=0.01), Cylinder(radius=0.015, length=0.06, mass=0.01),
                Box(size=(0.04, 0.02, 0.06), mass=0.01)):
        for p in rng.normal(size=(200, 3)) * 0.05:
            point, normal = obj.closest(p)
            assert abs(np.linalg.norm(normal) - 1.0) < 1e-12
            # The point is on the surface: a step along the inward normal enters the object,
            # one against it leaves (checked with the shape's own inequalities).
            for step, inside in ((1e-6, True), (-1e-6, False)):
                q = point + step * normal
                if isinstance(obj, Sphere):
                    assert (np.linalg.norm(q) < obj.radius) == inside
                elif isinstance(obj, Cylinder):
                    assert (math.hypot(q[0], q[1]) < obj.radius + 1e-12
                            and abs(q[2]) < obj.length / 2 + 1e-12) == inside
                else:
                    assert bool(np.all(np.abs(q) < np.array(obj.size) / 2 + 1e-12)) == inside
    T = np.eye(4)
    T[:3, 3] = [0.1, 0.0, 0.0]
    point, normal = Sphere(radius=0.02, mass=0.01).in_hand(T)([0.2, 0.0, 0.0])
    np.testing.assert_allclose(point, [0.12, 0.0, 0.0])
    np.testing.assert_allclose(normal, [-1.0, 0.0, 0.0])
    with pytest.raises(eh.InvalidInputError, match="T_hand_object must be a rigid transform"):
        Sphere(radius=0.02, mass=0.01).in_hand(2 * np.eye(4))
    with pytest.raises(TypeError):  # an object has no pose of its own
        Sphere(radius=0.02, mass=0.01, pose=T)
    with pytest.raises(eh.InvalidInputError, match="radius must be a finite number > 0"):
        Sphere(radius=-1.0, mass=0.01)


def test_touch_slides_every_pad_onto_the_sphere_facing_it(hand):
    """HandIK.touch from seeded starts: pads on the surface (1e-10 m), facing its normal."""
    from exohand.grasp import Sphere
    from exohand.hand.hand_ik import HandIK

    T = np.eye(4)
    T[:3, 3] = [0.1143, 0.0328, 0.0249]  # a sphere the tripod's pads can all face
    sphere = Sphere(radius=0.021, mass=0.01)
    ik = HandIK(hand)
    rng = np.random.default_rng(0)
    fingers = ("thumb", "index", "middle")
    for _ in range(8):
        q0 = {}
        for f in fingers:
            finger = hand.finger(f)
            mid, half = 0.5 * (finger.lower + finger.upper), 0.5 * (finger.upper - finger.lower)
            q0[f] = mid + 0.6 * half * rng.uniform(-1, 1, finger.nq)
        sol, points, normals = ik.touch(sphere.in_hand(T), fingers, q0=q0,
                                        held={"thumb_mcp_abad": 0.0})
        assert sol.converged, (sol.position_errors, sol.normal_angles)
        for f in fingers:
            pad = hand.fingertip_in_hand(f, sol.q[f], point="pad")
            assert abs(np.linalg.norm(pad - T[:3, 3]) - 0.021) < 1e-10
            assert sol.normal_angles[f] < math.radians(1.0)


def test_plan_grasps_out_of_reach_returns_none_and_says_why(hand):
    from exohand.grasp import Sphere, plan_grasps

    T = np.eye(4)
    T[:3, 3] = [0.3, 0.0, 0.0]
    sphere = Sphere(radius=0.02, mass=0.05)
    plans = plan_grasps(hand, sphere, T_hand_object=T, samples=4, seed=0)
    assert len(plans) == 0
    assert plans.rejected == {"a pad cannot reach the surface": 4}
    assert plans.why == "0 grasps kept; rejected: a pad cannot reach the surface: 4"
    with pytest.raises(eh.InvalidInputError, match="fingers must be two or more distinct"):
        plan_grasps(hand, sphere, T_hand_object=T, fingers=("index",))
    with pytest.raises(TypeError):  # the old unit-direction keyword fails loudly
        plan_grasps(hand, sphere, T_hand_object=T, gravity_hand=(0.0, -1.0, 0.0))


@pytest.fixture(scope="module")
def planned_tripods(hand):
    """A 50 mm sphere in front of the tripod's pads, planned with the exo (μ = 0.8: skin on a
    firm surface [E]); seeded."""
    from exohand.grasp import Sphere, plan_grasps

    hx = eh.HandExo.maestro(hand)
    T = np.eye(4)
    T[:3, 3] = [0.09, 0.06, 0.01]
    sphere = Sphere(radius=0.025, mass=0.05)
    return hx, sphere, T, plan_grasps(hand, sphere, T_hand_object=T, hand_exo=hx, mu=0.8,
                                      samples=6, seed=1, keep=1)


def test_plan_grasps_finds_collision_free_force_closure_tripods(hand, planned_tripods):
    """Collision-free tripods in force closure; the best one's capacity is where the forces'
    feasibility ends under its binding disturbance."""
    from exohand.grasp.planner import SOFT_TISSUE

    hx, sphere, T, plans = planned_tripods
    assert len(plans) >= 3, plans.why
    # Collision-free, checked here on every pair of hand_exo.urdf's collision geometry that
    # belongs to different fingers (or modules) and on every link against the sphere.
    model, geom, _ = pin.buildModelsFromUrdf(str(assets.urdf_path("hand_exo")))
    names = [g.name for g in geom.geometryObjects]
    obj = geom.addGeometryObject(pin.GeometryObject("sphere", 0, 0, pin.SE3(T),
                                                    sphere.collision_geometry()))
    owner = [next((f for f in ("index", "middle", "thumb") if n.startswith(f)), None)
             for n in names]
    for i in range(len(names)):
        if owner[i] is not None:
            geom.addCollisionPair(pin.CollisionPair(i, obj))
        for j in range(i + 1, len(names)):
            if owner[i] and owner[j] and owner[i] != owner[j] and (
                    ("_exo_" in names[i]) == ("_exo_" in names[j])):
                geom.addCollisionPair(pin.CollisionPair(i, j))
    gdata = pin.GeometryData(geom)
    for plan in plans:
        assert grasp.force_closure(plan.contacts) and plan.quality["epsilon_l1"] > 0.0
        values = {}
        for f, qf in plan.q.items():  # finger joints too, but the brace (fixed in the URDF)
            module = hx.modules[f]
            full = getattr(module, "reduced", None)
            values.update(module.urdf_configuration(module.exo_angles(qf)) if full is None
                          else full.full.urdf_configuration(full.full_exo_angles(
                              module.exo_angles(qf))))
        qv = pin.neutral(model)
        for joint, v in values.items():
            qv[model.idx_qs[model.getJointId(joint)]] = v
        pin.computeDistances(model, model.createData(), geom, gdata, qv)
        for k, pair in enumerate(geom.collisionPairs):
            a = names[pair.first]
            d = gdata.distanceResults[k].min_distance
            touching = pair.second == obj and "_distal" in a and "_exo_" not in a
            assert d >= (-SOFT_TISSUE if touching else 0.0), (a, d)
        for f, qf in plan.q.items():  # every pad on the sphere
            pad = hand.fingertip_in_hand(f, qf, point="pad")
            assert abs(np.linalg.norm(pad - T[:3, 3]) - 0.025) < 1e-6
    best = plans[0]
    cap = best.capacity
    assert cap.mass > 0.0 and plans[1].capacity is None  # keep = 1
    options = {"hand_exo": hx, "q": best.q, "T_hand_object": T, "gravity": [0.0, -9.81, 0.0]}
    below = grasp.distribute_forces(best.contacts, mass=0.99 * cap.mass, **options)
    above = grasp.distribute_forces(best.contacts, mass=1.01 * cap.mass, **options)
    assert below.feasible and not above[cap.direction].feasible
    assert above[cap.direction].binding[0] in cap.binding


def test_reused_force_qp_equals_distribute_forces(hand, tripod, rng):
    """One ForceQP re-solved (its solver's values updated) across hand orientations,
    postures and an infeasible weight in between answers as distribute_forces does, bit for
    bit (its programs do not equilibrate: a data update is a new solver's data)."""
    q, T, cs = tripod
    hx = eh.HandExo.maestro(hand)
    problem = grasp.ForceQP(cs, hand_exo=hx)
    for k in range(12):
        qk = {f: v + rng.uniform(-0.01, 0.01, v.size) for f, v in q.items()}
        qk["thumb"][2] = 0.0  # the brace
        g = rng.normal(size=3)
        g *= 9.81 / np.linalg.norm(g)
        mass = 3.0 if k == 5 else 0.05
        a = problem.solve(grasp.gravity_wrench(mass, g), q=qk, T_hand_object=T, gravity=g)
        b = grasp.distribute_forces(cs, mass=mass, gravity=g, hand_exo=hx, q=qk,
                                    T_hand_object=T, disturbances=False)["gravity"]
        assert a.feasible == b.feasible and a.binding == b.binding
        assert a.feasible == (k != 5)
        np.testing.assert_array_equal(a.forces, b.forces)
        for f in q:
            np.testing.assert_array_equal(a.tau_exo[f], b.tau_exo[f])
            np.testing.assert_array_equal([c.motor for c in a.commands[f]],
                                          [c.motor for c in b.commands[f]])


def test_infeasible_load_names_what_stops_its_largest_fraction(hand, tripod):
    """Beyond the capacity, binding is read from the duals where the largest fraction s of
    the load is held (G f + s w = 0): the same few constraints at 2× and 5× the capacity,
    not an infeasibility certificate's long list (28 groups on this tripod)."""
    q, T, cs = tripod
    hx = eh.HandExo.maestro(hand)
    g = [0, 0, -9.81]
    cap = grasp.capacity(cs, hand_exo=hx, q=q, T_hand_object=T, gravity=g, disturbances=False)
    problem = grasp.ForceQP(cs, hand_exo=hx)
    two, five = (problem.solve(grasp.gravity_wrench(k * cap.mass, g), q=q, T_hand_object=T)
                 for k in (2.0, 5.0))
    assert not two.feasible and not five.feasible
    assert set(two.binding) == set(five.binding) and len(two.binding) <= len(cap.binding) + 1
    assert len(set(two.binding) & set(cap.binding)) >= len(cap.binding) - 1


def test_reused_force_qp_checks_a_reshaped_pose_gravity_and_posture(hand, tripod):
    """The kept posture is keyed by shape and values: the same numbers in another shape are
    refused as a fresh ForceQP refuses them, not answered from the kept maps."""
    q, T, cs = tripod
    problem = grasp.ForceQP(cs, hand_exo=eh.HandExo.maestro(hand))
    g = np.array([0.0, 0.0, -9.81])
    w = grasp.gravity_wrench(0.05, g)
    assert problem.solve(w, q=q, T_hand_object=T, gravity=g).feasible
    with pytest.raises(eh.InvalidInputError, match="T_hand_object must be a finite 4x4"):
        problem.solve(w, q=q, T_hand_object=T.ravel(), gravity=g)
    with pytest.raises(eh.InvalidInputError, match=r"gravity must have shape \(3,\)"):
        problem.solve(w, q=q, T_hand_object=T, gravity=g.reshape(1, 3))
    with pytest.raises(eh.InvalidInputError, match=r"q\['index'\] must have shape \(4,\)"):
        problem.solve(w, q={**q, "index": q["index"].reshape(2, 2)}, T_hand_object=T, gravity=g)


def test_an_exo_fitted_to_another_hand_is_refused():
    """The planner and the physics check refuse a HandExo worn by another hand (a smaller
    one, a left one): its fit says nothing about these fingers (before, the planner ran and
    blamed the object: "a hand link penetrates the object")."""
    hx = eh.HandExo.maestro(eh.Hand.default())
    hx.check_worn_by(eh.Hand.default())  # the same hand, built again: worn
    ball = grasp.Sphere(radius=0.025, mass=0.02)
    T = np.eye(4)
    T[:3, 3] = (0.09, 0.06, 0.01)
    small = eh.Hand.from_dimensions(hand_length=0.16, hand_breadth=0.07)
    left = eh.Hand.from_dimensions(side="left")
    with pytest.raises(eh.InvalidInputError, match="its index finger is not hand's"):
        grasp.plan_grasps(small, ball, T_hand_object=T, hand_exo=hx, samples=1)
    with pytest.raises(eh.InvalidInputError, match="a right hand of .*, hand a left one"):
        grasp.plan_grasps(left, ball, T_hand_object=T, hand_exo=hx, samples=1)


def test_a_given_pose_plans_its_forces_for_the_mass_asked():
    """At a given pose ``mass=`` is the mass the plan's forces hold (it was ignored: the
    forces held obj.mass whatever was asked)."""
    hand = eh.Hand.default()
    ball = grasp.Sphere(radius=0.025, mass=0.02)
    T = np.eye(4)
    T[:3, 3] = (0.09, 0.06, 0.01)
    own, light = (grasp.plan_grasps(hand, ball, T_hand_object=T, samples=1, seed=0, keep=1,
                                    mass=m)[0] for m in (None, 0.002))
    w_own = own.forces["gravity"].forces[:, :3].sum(axis=0)
    w_light = light.forces["gravity"].forces[:, :3].sum(axis=0)
    np.testing.assert_allclose(w_own, -0.02 * np.array([0.0, -9.81, 0.0]), atol=1e-6)
    np.testing.assert_allclose(w_light, -0.002 * np.array([0.0, -9.81, 0.0]), atol=1e-6)


def test_a_plans_epsilon_does_not_depend_on_the_object_frame_or_the_hand_side():
    """The planner's contact tangents come from the hand (along the touching phalanx), so the
    same grasp described in a rotated object frame keeps its ε, and a left hand's plans are the
    mirror of a right hand's, ε and ranking included. With each object-frame normal's default
    tangent (the planner before) ε moved by up to 10 % and 11 % (``python
    benchmarks/epsilon_frame.py``): this test failed on it."""
    from scipy.spatial.transform import Rotation

    right, left = eh.Hand.default(), eh.Hand.from_dimensions(side="left")
    ball = grasp.Sphere(radius=0.025, mass=0.02)
    T = np.eye(4)
    T[:3, 3] = (0.09, 0.06, 0.01)
    plans = grasp.plan_grasps(right, ball, T_hand_object=T, samples=4, seed=0, keep=1)
    eps = np.array([p.quality["epsilon_l1"] for p in plans])
    assert len(plans) == 4 and np.all(eps > 0.0), plans.why
    for s in range(2):  # a sphere: the same surface in the hand whatever its frame's rotation
        Tr = T.copy()
        Tr[:3, :3] = Rotation.random(random_state=s).as_matrix()
        turned = grasp.plan_grasps(right, ball, T_hand_object=Tr, samples=4, seed=0, keep=1)
        # The IK stops within its tolerances, a few µrad apart in the two frames: ε agrees
        # to ~5e-7 of itself (measured), not to round-off.
        np.testing.assert_allclose([p.quality["epsilon_l1"] for p in turned], eps, rtol=1e-5)
        for p, t in zip(plans, turned, strict=True):  # the same pyramids, seen from the hand
            for a, b in zip(p.contacts, t.contacts, strict=True):
                np.testing.assert_allclose(Tr[:3, :3] @ b.tangents[0], a.tangents[0], atol=1e-4)
    M = np.diag([1.0, 1.0, -1.0, 1.0])  # a left hand is the right one mirrored through z
    mirrored = grasp.plan_grasps(left, ball, T_hand_object=M @ T @ M, samples=4, seed=0,
                                 keep=1)
    np.testing.assert_allclose([p.quality["epsilon_l1"] for p in mirrored], eps, rtol=1e-12)
    for p, m in zip(plans, mirrored, strict=True):
        for f in p.q:
            np.testing.assert_allclose(m.q[f], p.q[f], atol=1e-12)
