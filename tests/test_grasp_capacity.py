"""Grasp capacity and forces on exact cones (issue 20), each checked independently here.

The independent check is scipy's HiGHS on a linear program in the mass, the friction cones as
inscribed and circumscribed pyramids of 256 facets (so the exact cone's answer lies between
them, ≈ 0.008 % apart), with every torque row rebuilt here from Pinocchio's frame Jacobians,
its generalized gravity, the exo module's interaction Jacobian and the drives' torque ranges —
none of exohand.grasp.forces.
"""

import itertools
import math
import time

import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import linprog

import exohand as eh
from exohand import assets, grasp
from exohand.grasp import forces as F
from exohand.grasp.forces import PASSIVE_STIFFNESS, REST_POSTURE

G0 = 9.81
FACETS = 256


@pytest.fixture(scope="module")
def tripod(hand):
    q = {"index": np.radians([0.0, 40.0, 45.0, 25.0]),
         "middle": np.radians([0.0, 35.0, 50.0, 25.0]),
         "thumb": np.radians([30.0, 15.0, 0.0, 25.0, 20.0])}
    pads = hand.fingertips_in_hand(q, point="pad")
    centre = np.mean(list(pads.values()), axis=0)
    T = np.eye(4)
    T[:3, 3] = centre
    cs = [grasp.Contact(p - centre, centre - p, mu=0.8, finger=n) for n, p in pads.items()]
    return q, T, cs, eh.HandExo.maestro(hand)


def torque_rows(hand, hx, cs, q, T, gravity):
    """τ_exo = M f + c within [lo, hi], rebuilt independently (Pinocchio on hand.urdf)."""
    model = pin.buildModelFromUrdf(str(assets.urdf_path("hand")))
    data = model.createData()
    q_all = pin.neutral(model)
    for f, qf in q.items():
        for j, v in zip(hand.finger(f).joint_names, qf, strict=True):
            q_all[model.idx_qs[model.getJointId(j)]] = v
    pin.computeJointJacobians(model, data, q_all)
    pin.framesForwardKinematics(model, data, q_all)
    model.gravity = pin.Motion(np.asarray(gravity, dtype=float), np.zeros(3))
    tau_g = pin.computeGeneralizedGravity(model, data, q_all)
    n = 3 * len(cs)
    Ms, cs_, los, his = [], [], [], []
    for i, c in enumerate(cs):
        names = hand.finger(c.finger).joint_names
        cols = [model.idx_vs[model.getJointId(j)] for j in names]
        J = pin.getFrameJacobian(model, data, model.getFrameId(f"{c.finger}_pad"),
                                 pin.LOCAL_WORLD_ALIGNED)[:3][:, cols]
        rest = np.array([0.0 if j.endswith("_abad") else REST_POSTURE for j in names])
        bias = PASSIVE_STIFFNESS * (q[c.finger] - rest) + tau_g[cols]
        Mf = np.zeros((len(names), n))
        Mf[:, 3 * i:3 * i + 3] = J.T @ T[:3, :3]
        qe, Jfe = hx.modules[c.finger].exo_angles_and_jacobian(q[c.finger])
        Ms.append(Jfe.T @ Mf)
        cs_.append(Jfe.T @ bias)
        for d, e in zip(hx.drives[c.finger], qe, strict=True):
            lo, hi = d.torque_range(float(e))
            los.append(lo)
            his.append(hi)
    return np.vstack(Ms), np.concatenate(cs_), np.array(los), np.array(his)


def lp_interval(cs, a_obj, *, rows=None, min_normal=0.1, circumscribed=False):
    """(min m, max m) [kg] with the load m·a (object frame), by HiGHS on pyramids (or None)."""
    k = len(cs)
    P = []
    for c in cs:  # edges of the pyramid, unit normal component
        th = 2 * np.pi * np.arange(FACETS) / FACETS
        mu = c.mu / math.cos(math.pi / FACETS) if circumscribed else c.mu
        t1, t2 = c.tangents
        P.append(c.normal[None] + mu * (np.cos(th)[:, None] * t1 + np.sin(th)[:, None] * t2))
    E = np.zeros((3 * k, k * FACETS))  # f = E α
    for i in range(k):
        E[3 * i:3 * i + 3, i * FACETS:(i + 1) * FACETS] = P[i].T
    if all(c.mu == 0.0 for c in cs):  # exact already: one edge, the normal
        E = np.zeros((3 * k, k))
        for i, c in enumerate(cs):
            E[3 * i:3 * i + 3, i] = c.normal
    nv = E.shape[1]
    G = grasp.grasp_matrix(cs)
    w = np.concatenate([a_obj, np.zeros(3)])
    A_eq = np.hstack([G @ E, w[:, None]])
    # normal forces: for each contact, Σ α ≥ f_min (edges have unit normal components)
    N = np.zeros((k, nv + 1))
    for i, c in enumerate(cs):
        N[i, :nv] = -(np.array([c.normal @ E[3 * i:3 * i + 3, j] for j in range(nv)]))
    A_ub, b_ub = [N], [-min_normal * np.ones(k)]
    if rows is not None:
        M, cvec, lo, hi = rows
        A_ub += [np.hstack([M @ E, np.zeros((len(lo), 1))]),
                 np.hstack([-M @ E, np.zeros((len(lo), 1))])]
        b_ub += [hi - cvec, cvec - lo]
    out = []
    for sign in (1.0, -1.0):  # min m, then max m
        cost = np.zeros(nv + 1)
        cost[-1] = sign
        res = linprog(cost, A_ub=np.vstack(A_ub), b_ub=np.concatenate(b_ub), A_eq=A_eq,
                      b_eq=np.zeros(6), bounds=[(0, None)] * nv + [(0, 1e4)], method="highs")
        if res.status != 0:
            return None
        out.append(float(res.x[-1]))
    return tuple(out)


def check_between(value, inscribed, circumscribed, rel=1e-3):
    """The exact cones' answer lies between the two pyramids' (to 0.1 %)."""
    lo, hi = sorted([inscribed, circumscribed])
    assert lo * (1 - rel) - 1e-12 <= value <= hi * (1 + rel) + 1e-12, (value, lo, hi)


# ---------------------------------------------------------------- the three hand-built grasps
def tray(mu):
    """Three contacts under an object, pressing up (normals +z, into it), equilateral."""
    return [grasp.Contact([0.02 * math.cos(a), 0.02 * math.sin(a), -0.01], [0, 0, 1], mu=mu)
            for a in (0.0, 2 * math.pi / 3, 4 * math.pi / 3)]


def test_a_tray_holds_no_light_object_and_its_capacity_matches_an_lp():
    """m = 0 is infeasible (every contact presses 0.1 N: only a weight balances them): the
    held masses are an interval starting at 0.3 N / g, found by the programs on the mass."""
    cs = tray(0.5)
    cap = grasp.capacity(cs, gravity=[0, 0, -G0], disturbances=False)
    assert cap.range[0] == pytest.approx(0.3 / G0, rel=1e-6)
    assert cap.mass == math.inf and cap.range[1] == math.inf  # no exo: nothing bounds it
    lp = lp_interval(cs, np.array([0, 0, -G0]))
    assert cap.range[0] == pytest.approx(lp[0], rel=1e-3)
    # Sideways disturbances need μ > 10/9.81 on a tray: no mass is held under all of them.
    full = grasp.capacity(cs, gravity=[0, 0, -G0])
    assert full.mass == 0.0 and full.range is None and full.direction in ("+x", "-x", "+y",
                                                                          "-y")
    assert any(b.startswith("friction cone") for b in full.binding)


def test_capacity_of_the_tripod_matches_an_independent_lp_under_every_disturbance(
        hand, tripod):
    q, T, cs, hx = tripod
    g = np.array([0.0, -G0, 0.0])  # palm up
    cap = grasp.capacity(cs, gravity=g, hand_exo=hx, q=q, T_hand_object=T)
    rows = torque_rows(hand, hx, cs, q, T, g)
    R = T[:3, :3]
    his = {}
    for name, a in grasp.disturbance_set(g).items():
        ins = lp_interval(cs, R.T @ a, rows=rows)
        circ = lp_interval(cs, R.T @ a, rows=rows, circumscribed=True)
        his[name] = (ins[1], circ[1])
    name = min(his, key=lambda k: his[k][0])
    assert cap.direction == name
    check_between(cap.mass, *his[name])
    assert cap.range == (0.0, cap.mass)
    # what lets capacity() skip programs, checked on the LP: gravity alone holds at least
    # what ±x both hold (its load is their mean), and a massless object is held under each
    assert his["gravity"][1] >= min(his["+x"][0], his["-x"][0])
    assert all(lp_interval(cs, R.T @ a, rows=rows)[0] < 1e-9
               for a in grasp.disturbance_set(g).values())
    assert 0.01 < cap.mass < 1.0
    # the binding constraints: an exo torque limit and friction, as named by the duals
    assert any(b.startswith("torque limit of ") for b in cap.binding)
    # below the capacity the forces exist under every disturbance, above they do not
    below = grasp.distribute_forces(cs, mass=0.99 * cap.mass, gravity=g, hand_exo=hx, q=q,
                                    T_hand_object=T)
    above = grasp.distribute_forces(cs, mass=1.01 * cap.mass, gravity=g, hand_exo=hx, q=q,
                                    T_hand_object=T)
    assert below.feasible and not above[cap.direction].feasible
    assert above[cap.direction].binding[0] in cap.binding


def test_a_frictionless_grasp_is_exact(hand, tripod):
    """μ = 0: no tangential force at all (f_t = 0 to 1e-12), no margin to keep, and the
    capacity under gravity in the normals' cone matches the LP (exact: one edge each)."""
    q, T, cs, hx = tripod
    smooth = [grasp.Contact(c.point, c.normal, mu=0.0, finger=c.finger) for c in cs]
    u = smooth[0].normal + smooth[1].normal
    g = -G0 * u / np.linalg.norm(u)  # object frame = hand frame (T translates only)
    cap = grasp.capacity(smooth, gravity=g, hand_exo=hx, q=q, T_hand_object=T,
                         disturbances=False)
    rows = torque_rows(hand, hx, smooth, q, T, g)
    lp = lp_interval(smooth, g, rows=rows)
    assert cap.mass == pytest.approx(lp[1], rel=1e-3)
    assert cap.range[0] == pytest.approx(lp[0], rel=1e-3, abs=1e-9)
    res = grasp.distribute_forces(smooth, mass=0.5 * cap.mass, gravity=g, hand_exo=hx, q=q,
                                  T_hand_object=T, disturbances=False)["gravity"]
    assert res.feasible
    for c, f in zip(smooth, res.forces, strict=True):
        ft = f[:3] - (f[:3] @ c.normal) * c.normal
        assert np.linalg.norm(ft) < 1e-12
    assert res.margin[0] == 1.0  # the friction margin is none where μ = 0: nothing to lose


# ---------------------------------------------------------------- no exo, the budget, binding
def test_without_an_exo_the_capacity_is_inf_or_the_budget_s_never_an_error(hand, tripod):
    q, T, cs, _ = tripod
    g = [0.0, -G0, 0.0]
    assert grasp.capacity(cs, gravity=g).mass == math.inf
    human = grasp.capacity(cs, gravity=g, hand_exo=hand, q=q, T_hand_object=T)
    assert 0.0 < human.mass < math.inf
    assert any(b.startswith("human torque budget at ") for b in human.binding)
    assert grasp.capacity(cs, gravity=g, hand_exo=hand, q=q, T_hand_object=T,
                          human_budget=None).mass == math.inf
    twice = grasp.capacity(cs, gravity=g, hand_exo=hand, q=q, T_hand_object=T,
                           human_budget=2 * grasp.HUMAN_BUDGET)
    assert twice.mass > human.mass
    assert grasp.HUMAN_BUDGET == pytest.approx(0.634, abs=1e-3)


def test_binding_does_not_change_with_the_units_of_the_torque_rows(tripod):
    q, T, cs, hx = tripod
    g = [0.0, -G0, 0.0]
    answers = []
    for scale in (1.0, 1000.0):
        prog = F._CapacityProgram(cs, com=(0, 0, 0), hand_exo=hx,
                                  human_budget=F.DEFAULT_BUDGET, min_normal=0.1, point="pad",
                                  branch="up")
        prog.row_scale = scale  # τ in N·mm: rows and bounds × 1000
        answers.append(prog.capacity(gravity=g, q=q, T_hand_object=T, disturbances=True))
    assert answers[0].binding == answers[1].binding and answers[0].binding
    assert answers[0].mass == pytest.approx(answers[1].mass, rel=1e-6)


@pytest.mark.parametrize("joint", [True, False])
def test_the_programs_capacity_skips_are_implied(hand, tripod, joint):
    """One by one, six programs under Earth's gravity (gravity alone implied by ±x, a massless
    object held because +z and −z are opposite); under 12 m/s² ±z both point down, so one
    min-m program decides the lower ends. The joint program: one, then that min-m one. Every
    answer matches the independent LP."""
    q, T, cs, hx = tripod
    for g0, programs in ((G0, 1 if joint else 6), (12.0, 2 if joint else 7)):
        g = np.array([0.0, -g0, 0.0])
        prog = F._CapacityProgram(cs, com=(0, 0, 0), hand_exo=hx,
                                  human_budget=F.DEFAULT_BUDGET, min_normal=0.1, point="pad",
                                  branch="up")
        prog.joint = joint
        cap = prog.capacity(gravity=g, q=q, T_hand_object=T, disturbances=True)
        assert prog.solved == programs
        rows = torque_rows(hand, hx, cs, q, T, g)
        his = {name: lp_interval(cs, a, rows=rows)[1]
               for name, a in grasp.disturbance_set(g).items()}
        assert cap.direction == min(his, key=his.get)
        assert cap.mass == pytest.approx(his[cap.direction], rel=1e-3)
        assert cap.range == (0.0, cap.mass)


# ---------------------------------------------------------------- point 4: correctness
def test_com_is_the_torque_reference(tripod):
    """ε, force closure and the forces about com equal those of the grasp shifted so that com
    is the origin."""
    _, _, cs, _ = tripod
    com = np.array([0.004, -0.003, 0.006])
    shifted = [c.moved(np.eye(3), -com) for c in cs]
    assert grasp.ferrari_canny(cs, com=com) == pytest.approx(grasp.ferrari_canny(shifted),
                                                            rel=1e-12)
    assert grasp.force_closure(cs, com=com) == grasp.force_closure(shifted)
    a = grasp.distribute_forces(cs, mass=0.05, gravity=[0, -G0, 0], com=com,
                                disturbances=False)["gravity"]
    b = grasp.distribute_forces(shifted, mass=0.05, gravity=[0, -G0, 0],
                                disturbances=False)["gravity"]
    np.testing.assert_allclose(a.forces, b.forces, atol=1e-9)
    # the same load about the origin: m g with torque com × m g
    w = np.concatenate([0.05 * np.array([0, -G0, 0]), np.cross(com, 0.05 * np.array([0, -G0,
                                                                                       0]))])
    np.testing.assert_allclose(grasp.grasp_matrix(cs) @ a.forces.ravel(), -w, atol=1e-12)


def test_epsilon_does_not_depend_on_the_object_frame(tripod, rng):
    """Rotate the object frame and move its origin, the contacts (tangents carried) and com
    with it: ε is the same to 1e-9."""
    _, _, cs, _ = tripod
    com = np.array([0.002, 0.001, -0.003])
    eps = grasp.ferrari_canny(cs, com=com)
    for _ in range(4):
        qv = rng.normal(size=4)
        qv /= np.linalg.norm(qv)
        R = pin.Quaternion(*qv).toRotationMatrix()
        t = rng.uniform(-0.02, 0.02, 3)
        moved = [c.moved(R, t) for c in cs]
        assert grasp.ferrari_canny(moved, com=R @ com + t) == pytest.approx(eps, rel=1e-9)
    # moving the origin alone by 10 mm, contacts along: the same ε (it was 0.2759 → 0.2053)
    moved = [c.moved(np.eye(3), [0.01, 0.0, 0.0]) for c in cs]
    assert grasp.ferrari_canny(moved, com=[0.01, 0.0, 0.0]) == pytest.approx(
        grasp.ferrari_canny(cs), rel=1e-9)


def test_the_default_tangent_is_smooth_but_at_its_one_seam(rng):
    """A 2e-6 rad turn of the normal turns the default tangent by about as much, anywhere
    (the old basis switched at |n_x| = 0.9); only n = −z is a seam."""
    for _ in range(300):
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        if n[2] < -0.999:
            continue
        axis = np.cross(n, rng.normal(size=3))
        axis /= np.linalg.norm(axis)
        R = pin.exp3(2e-6 * axis)
        t1 = grasp.Contact([0, 0, 0], n, mu=0.5).tangents[0]
        t2 = grasp.Contact([0, 0, 0], R @ n, mu=0.5).tangents[0]
        assert np.linalg.norm(t2 - t1) < 2e-6 * 4 / (1 + n[2]) + 1e-12
    # across the old switch at |n_x| = 0.9: ε of a grasp changes by less than 1e-4
    base = np.array([0.9, math.sqrt(1 - 0.81), 0.0])
    ring = [np.array([math.cos(a), math.sin(a), 0.0]) for a in (0.0, 2.1, 4.2)]
    R_to = pin.Quaternion.FromTwoVectors(ring[0], -base).toRotationMatrix()
    eps = []
    for delta in (-1e-6, 1e-6):
        Rd = pin.exp3(np.array([0.0, 0.0, delta])) @ R_to
        cs = [grasp.Contact(0.03 * (Rd @ p), -(Rd @ p), mu=0.5) for p in ring]
        eps.append(grasp.ferrari_canny(cs))
    assert abs(eps[0] - eps[1]) < 1e-4 * eps[0]
    seam = grasp.Contact([0, 0, 0], [0, 0, -1], mu=0.5).tangents[0]
    np.testing.assert_allclose(seam, [1.0, 0.0, 0.0])


def test_mu_zero_is_exact_not_always_infeasible():
    """A frictionless tray under gravity alone is held (faces were moved 1e-6 N inwards: μ = 0
    was never feasible)."""
    cs = tray(0.0)
    res = grasp.distribute_forces(cs, mass=0.1, gravity=[0, 0, -G0],
                                  disturbances=False)["gravity"]
    assert res.feasible
    np.testing.assert_allclose(res.forces[:, :2], 0.0, atol=1e-12)
    np.testing.assert_allclose(res.forces[:, 2], 0.1 * G0 / 3, rtol=1e-9)
    cap = grasp.capacity(cs, gravity=[0, 0, -G0], disturbances=False)
    assert cap.range[0] == pytest.approx(0.3 / G0, rel=1e-6) and cap.mass == math.inf
    slide = grasp.distribute_forces(cs, mass=0.1, gravity=[1.0, 0, -G0],
                                    disturbances=False)["gravity"]
    assert not slide.feasible and any("no friction" in b for b in slide.binding)


def test_linf_epsilon_is_bounded_with_its_expected_time():
    cs = [grasp.Contact(0.03 * np.array([math.cos(a), math.sin(a), 0.2 * math.sin(3 * a)]),
                        -np.array([math.cos(a), math.sin(a), 0.0]), mu=0.5)
          for a in np.linspace(0, 2 * math.pi, 5, endpoint=False)]
    t0 = time.perf_counter()
    with pytest.raises(eh.InvalidInputError,
                       match=r"would hull 59049 points .*expect ≈ 47 s or more; at most 2500"):
        grasp.ferrari_canny(cs, norm="Linf")
    assert time.perf_counter() - t0 < 0.5


def test_one_gravity_convention_in_m_per_s2():
    cs = tray(0.5)
    for bad in ([0.0, 0.0, -1.0], [0.0, 0.0, -0.5], [0.0, 0.0, -31.0]):
        with pytest.raises(eh.InvalidInputError, match="gravity"):
            grasp.capacity(cs, gravity=bad)
        with pytest.raises(eh.InvalidInputError, match="gravity"):
            grasp.gravity_wrench(0.1, bad)
    np.testing.assert_allclose(grasp.gravity_wrench(0.1, [0, 0, -G0])[:3], [0, 0, -0.981])
    # palm up: the world's z is the hand's y (up), its x the next hand axis, z, its y the x
    np.testing.assert_allclose(grasp.world_axes([0, -G0, 0]), [[0, 1, 0], [0, 0, 1],
                                                               [1, 0, 0]], atol=1e-15)
    W = grasp.world_axes([1.0, -9.0, 2.0])  # a general orientation: z against gravity
    np.testing.assert_allclose(W.T @ W, np.eye(3), atol=1e-15)
    np.testing.assert_allclose(W[:, 2], -np.array([1.0, -9.0, 2.0]) / math.sqrt(86),
                               atol=1e-15)


def test_mu_above_ten_is_refused(hand):
    with pytest.raises(eh.InvalidInputError, match=r"mu must be in \[0, 10\]"):
        grasp.Contact([0, 0, 0], [0, 0, 1], mu=10.5)
    T = np.eye(4)
    T[:3, 3] = [0.09, 0.06, 0.01]
    with pytest.raises(eh.InvalidInputError, match="mu must be in"):
        grasp.plan_grasps(hand, grasp.Sphere(radius=0.02, mass=0.05), T_hand_object=T, mu=11.0)


def test_gravity_still_names_the_capacity_it_would_have_named(tripod):
    """Gravity alone is not solved when ±x imply it; the answer names it where it did: the
    first of equals when nothing bounds any disturbance, and the reason when gravity itself
    holds nothing (a tray pulled up, off its contacts)."""
    _, _, cs, _ = tripod
    assert grasp.capacity(cs, gravity=[0.0, -G0, 0.0]).direction == "gravity"  # all inf
    up = [0.0, 0.0, G0]  # the weight pulls the object off the tray's upward normals
    alone = grasp.capacity(tray(0.5), gravity=up, disturbances=False)
    every = grasp.capacity(tray(0.5), gravity=up)
    assert alone.mass == 0.0 and alone.range is None
    assert every.mass == 0.0 and every.direction == "gravity" and every.range is None
    assert set(every.binding) == set(alone.binding) and every.binding  # (a certificate's order)


# ---------------------------------------------------------------- the kept programs (issue 20)
def _fresh(cs, hx, g, q, T, **options):
    """The capacity by a program built for this call alone (no kept one)."""
    kw = {"com": (0.0, 0.0, 0.0), "human_budget": F.DEFAULT_BUDGET, "min_normal": 0.1,
          "point": "pad", "branch": "up"} | options
    return F._CapacityProgram(cs, hand_exo=hx, **kw).capacity(
        gravity=g, q=q, T_hand_object=T, disturbances=True)


def _variants(hand, tripod):
    """Grasps of the tripod's signature (moved pads, turned normals, other μ) and of others
    (μ = 0 at the middle finger; soft fingers with and without torsion)."""
    q0, _, _, _ = tripod
    rng = np.random.default_rng(20)
    out = []
    for i in range(6):
        q = {f: v + rng.uniform(-0.06, 0.06, v.size) for f, v in q0.items()}
        q["thumb"][2] = 0.0  # the thumb module's brace
        pads = hand.fingertips_in_hand(q, point="pad")
        centre = np.mean(list(pads.values()), axis=0)
        T = np.eye(4)
        T[:3, 3] = centre
        model = "soft" if i >= 4 else "point"  # soft: with torsion (a 4-cone), or none
        cs = [grasp.Contact(pads[n] - centre, centre - pads[n] + rng.normal(0, 0.002, 3),
                            mu=rng.uniform(0.4, 1.0) if i != 3 or n != "middle" else 0.0,
                            finger=n, model=model, torsion=0.004 if i == 4 else 0.0)
              for n in pads]
        out.append((q, T, cs))
    return out


def test_kept_programs_answer_as_a_fresh_one(hand, tripod):
    """capacity() rebinds a kept program of the grasp's signature: the same capacity, range,
    binding and direction, bit for bit, as a program built for the grasp alone — on grasps of the
    tripod's signature, of other signatures (μ = 0 on one finger, soft fingers) and back
    again, under two hand orientations, with the exo, the bare hand and no hand."""
    _, _, _, hx = tripod
    grasps = _variants(hand, tripod)
    for g, h in itertools.product(([0.0, -G0, 0.0], [G0 / math.sqrt(2), 0.0, -G0 / math.sqrt(2)]),
                                  (hx, hand, None)):
        for q, T, cs in grasps + grasps[:2]:
            kept = grasp.capacity(cs, gravity=g, hand_exo=h, q=q, T_hand_object=T)
            assert kept == _fresh(cs, h, g, q, T)  # exactly (a new solver per grasp)
    masses = {round(grasp.capacity(cs, gravity=[0, -G0, 0], hand_exo=hx, q=q,
                                   T_hand_object=T).mass, 6) for q, T, cs in grasps}
    assert len(masses) == len(grasps)  # the grasps differ: a stale program would show
    # another hand object of the same build is its own key (held by identity, not by id)
    other = eh.HandExo.maestro(hand)
    q, T, cs = grasps[0]
    assert grasp.capacity(cs, gravity=[0, -G0, 0], hand_exo=other, q=q,
                          T_hand_object=T) == _fresh(cs, other, [0, -G0, 0], q, T)
    assert len(F._CAPACITY_CACHE.programs) <= F.CAPACITY_CACHE_SIZE


def _one_by_one(cs, h, g, q, T):
    prog = F._CapacityProgram(cs, com=(0.0, 0.0, 0.0), hand_exo=h,
                              human_budget=F.DEFAULT_BUDGET, min_normal=0.1, point="pad",
                              branch="up")
    prog.joint = False
    return prog.capacity(gravity=g, q=q, T_hand_object=T, disturbances=True)


def test_the_joint_program_answers_as_the_programs_one_by_one(hand, tripod):
    """The joint program (every disturbance a block, the mass shared) gives the capacity,
    its range, direction and binding that the disturbances' programs solved one by one give,
    on grasps of several signatures through the exo and on the bare hand, under two hand
    orientations and under 12 m/s² (no opposite loads: the lower ends solved)."""
    _, _, _, hx = tripod
    grasps = _variants(hand, tripod)
    gravities = ([0.0, -G0, 0.0], [G0 / math.sqrt(2), 0.0, -G0 / math.sqrt(2)],
                 [0.0, 0.0, -12.0])
    finite = answered = 0
    for g, h in itertools.product(gravities, (hx, hand)):
        for q, T, cs in grasps:
            prog = F._CapacityProgram(cs, com=(0.0, 0.0, 0.0), hand_exo=h,
                                      human_budget=F.DEFAULT_BUDGET, min_normal=0.1,
                                      point="pad", branch="up")
            joint = prog.capacity(gravity=g, q=q, T_hand_object=T, disturbances=True)
            single = _one_by_one(cs, h, g, q, T)
            answered += prog.solved <= 2  # by the joint program (and one min-m one)
            assert joint.direction == single.direction
            assert joint.binding == single.binding
            assert joint.mass == pytest.approx(single.mass, rel=1e-7, abs=1e-12)
            assert (joint.range is None) == (single.range is None)
            if joint.range is not None:
                assert joint.range == pytest.approx(single.range, rel=1e-7, abs=1e-12)
            finite += 0.0 < joint.mass < math.inf
    assert answered == finite >= 24  # each finite one by the joint program


def test_unequilibrated_joint_programs_answer_as_equilibrated_ones_on_random_grasps(hand,
                                                                                   tripod):
    """Random grasps (μ 0.1–1.5, point and soft contacts with and without torsion, minimum
    normal forces 0–1 N, any hand orientation, through the exo and bare): the capacity's
    programs as shipped (the joint program, no equilibration) give the zero or non-zero
    capacity, the direction and (to 1e-6) the mass that the equilibrated programs one by one
    give, the solver's settings of before the joint program."""
    q0, _, _, hx = tripod
    rng = np.random.default_rng(7)
    equilibrate = F._EQUILIBRATE["m"]

    def capacity(cs, h, g, q, T, fmin, *, old):
        F._EQUILIBRATE["m"] = old
        try:
            prog = F._CapacityProgram(cs, com=(0.0, 0.0, 0.0), hand_exo=h,
                                      human_budget=F.DEFAULT_BUDGET, min_normal=fmin,
                                      point="pad", branch="up")
            prog.joint = not old
            return prog.capacity(gravity=g, q=q, T_hand_object=T, disturbances=True)
        finally:
            F._EQUILIBRATE["m"] = equilibrate

    finite = 0
    for i in range(60):
        q = {f: v + rng.uniform(-0.1, 0.1, v.size) for f, v in q0.items()}
        q["thumb"][2] = 0.0  # the brace
        pads = hand.fingertips_in_hand(q, point="pad")
        c = np.mean(list(pads.values()), axis=0)
        T = np.eye(4)
        T[:3, 3] = c
        model = ("point", "soft")[i % 2]
        torsion = (0.0, 0.002, 0.01)[i % 3] if model == "soft" else 0.0
        cs = [grasp.Contact(p - c, c - p + rng.normal(0, 0.004, 3), mu=rng.uniform(0.1, 1.5),
                            finger=n, model=model, torsion=torsion) for n, p in pads.items()]
        fmin = (0.0, 0.1, 1.0)[i % 3]
        g = rng.normal(size=3)
        g *= G0 / np.linalg.norm(g)
        h = hx if i % 4 < 2 else hand
        old = capacity(cs, h, g, q, T, fmin, old=True)
        new = capacity(cs, h, g, q, T, fmin, old=False)
        assert (old.mass == 0.0) == (new.mass == 0.0) and old.direction == new.direction
        assert new.mass == pytest.approx(old.mass, rel=1e-6)
        finite += 0.0 < new.mass < math.inf
    assert finite >= 20


def test_the_answer_checks_refuse_an_answer_that_misses_its_program(tripod):
    """The capacity trusts a solver's answer only where it meets its program: the one-answer
    check (_met) and the stacked one (unmet) accept the six upper ends as solved, and refuse
    each answer moved out of a friction cone, off the wrench balance or past a torque limit,
    each alone in the stack."""
    q, T, cs, hx = tripod
    prog = F._CapacityProgram(cs, com=(0.0, 0.0, 0.0), hand_exo=hx,
                              human_budget=F.DEFAULT_BUDGET, min_normal=0.1, point="pad",
                              branch="up")
    prog.joint = False
    prog.capacity(gravity=[0.0, -G0, 0.0], q=q, T_hand_object=T, disturbances=True)
    p = prog._prog
    base, b = prog._values
    W = np.array([w for name, w in prog._loads[2].items() if name != "gravity"])
    X = np.array([p.run_load(base, b, w, *p.lp_terms("max")).x for w in W])
    assert not p.unmet(X, W, base, b).any()
    n = prog._base.n
    bad = X.copy()
    bad[0, 1] += 5.0  # contact 0's tangential force: out of its cone, off the balance
    bad[2, :n] *= 1.0 + 1e-5  # every force a little larger: off the wrench balance
    bad[4, n] *= 1.5  # half as much mass again: off the balance, past a torque limit
    assert p.unmet(bad, W, base, b).tolist() == [True, False, True, False, True, False]
    for k, x in enumerate(bad):
        data = base.copy()
        data[p.load_pos] = W[k]
        assert p._met(data, b, x) == (k in (1, 3, 5))


def test_kept_programs_still_check_every_input(tripod):
    """After a good grasp, bad input of the same signature raises what a fresh call raises."""
    q, T, cs, hx = tripod
    g = [0.0, -G0, 0.0]
    good = grasp.capacity(cs, gravity=g, hand_exo=hx, q=q, T_hand_object=T)
    bad_calls = [
        ({"com": (0.0, float("nan"), 0.0)}, "com"),
        ({"min_normal": -1.0}, "min_normal"),
        ({"human_budget": -0.5}, "human_budget"),
        ({"human_budget": "lots"}, "human_budget"),
        ({"point": "nail"}, "point"),
        ({"branch": "sideways"}, "branch"),
        ({"q": {"index": q["index"], "middle": q["middle"]}}, "thumb"),
        ({"q": q | {"thumb": np.full(5, np.nan)}}, "thumb"),
        ({"gravity": [0.0, -1.0, 0.0]}, "unit direction"),
        ({"T_hand_object": np.ones((4, 4))}, "T_hand_object"),
        ({"disturbances": "all"}, "disturbances"),
    ]
    for change, match in bad_calls:
        kw = {"gravity": g, "hand_exo": hx, "q": q, "T_hand_object": T} | change
        with pytest.raises(eh.InvalidInputError, match=match):
            grasp.capacity(cs, **kw)
        with pytest.raises(eh.InvalidInputError, match=match):  # (fresh: the same error)
            F._CapacityProgram(cs, com=kw.get("com", (0, 0, 0)), hand_exo=hx,
                               human_budget=kw.get("human_budget", F.DEFAULT_BUDGET),
                               min_normal=kw.get("min_normal", 0.1),
                               point=kw.get("point", "pad"),
                               branch=kw.get("branch", "up")).capacity(
                gravity=kw["gravity"], q=kw["q"], T_hand_object=kw["T_hand_object"],
                disturbances=kw.get("disturbances", True))
        # and the kept program is unharmed by the failed call
        assert grasp.capacity(cs, gravity=g, hand_exo=hx, q=q, T_hand_object=T) == good
    with pytest.raises(eh.InvalidInputError, match="two contacts on finger"):
        grasp.capacity([cs[0], cs[0], cs[2]], gravity=g, hand_exo=hx, q=q, T_hand_object=T)


def test_kept_programs_are_per_thread(hand, tripod):
    """Threads each keep their own programs (solvers, Pinocchio data): the answers of four
    grasps computed by two threads at once are those computed here, one after the other."""
    from concurrent.futures import ThreadPoolExecutor

    _, _, _, hx = tripod
    grasps = _variants(hand, tripod)[:4]
    g = [0.0, -G0, 0.0]

    def run(order):
        return [grasp.capacity(grasps[i][2], gravity=g, hand_exo=hx, q=grasps[i][0],
                               T_hand_object=grasps[i][1]) for i in order for _ in range(3)]

    serial = run(range(4))
    with ThreadPoolExecutor(2) as pool:
        a, b = pool.map(run, [range(4), range(4)])
    assert a == serial and b == serial


def test_reported_friction_margins_are_those_of_the_forces(tripod):
    """ForceQP reads each friction margin from the program's rows: it must equal
    grasp.friction_margin of the forces it returns — feasible or not (the least-squares
    forces of an infeasible load pull on some contacts), with μ > 1 (where min(room, f_n)
    differs from the room at a pressing contact)."""
    q, T, cs, hx = tripod
    cs = [grasp.Contact(c.point, c.normal, mu=1.5, finger=c.finger) for c in cs]
    problem = grasp.ForceQP(cs, hand_exo=hx)
    rng = np.random.default_rng(7)
    pulled = 0
    for _ in range(30):
        r = problem.solve(np.concatenate([rng.normal(size=3) * 30.0, np.zeros(3)]), q=q,
                          T_hand_object=T, gravity=[0.0, -G0, 0.0])
        ref = [grasp.friction_margin(c, f) for c, f in zip(cs, r.forces, strict=True)]
        np.testing.assert_allclose(r.friction_margins, ref, rtol=0, atol=1e-12)
        fn = [float(f[:3] @ c.normal) for c, f in zip(cs, r.forces, strict=True)]
        pulled += min(fn) < 0.0 < max(fn)
    assert pulled >= 5  # the mixed case is exercised
