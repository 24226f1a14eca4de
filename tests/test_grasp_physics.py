"""The physics check (issue 21 item 4): a planned grasp closed and disturbed in MuJoCo."""

import numpy as np
import pytest

import exohand as eh
from exohand import grasp
from exohand.errors import InvalidInputError
from exohand.grasp import physics

mujoco = pytest.importorskip("mujoco")

MIRROR = np.diag([1.0, 1.0, -1.0])  # a left hand is the right one mirrored through z


@pytest.fixture(scope="module")
def planned(hand):
    """The 50 mm sphere tripod of test_grasp (the exo, μ = 0.8), 20 g: its forces are feasible
    under every disturbance (the capacity is 30 g)."""
    hx = eh.HandExo.maestro(hand)
    T = np.eye(4)
    T[:3, 3] = [0.09, 0.06, 0.01]
    ball = grasp.Sphere(radius=0.025, mass=0.02)
    plans = grasp.plan_grasps(hand, ball, T_hand_object=T, hand_exo=hx, mu=0.8, samples=2,
                              seed=1, keep=1)
    best = plans[0]
    assert best.forces.feasible and 0.02 < best.capacity.mass < 0.1, (plans.why, best.capacity)
    return hx, ball, best


@pytest.fixture(scope="module")
def agreement(hand, planned):
    hx, ball, best = planned
    return grasp.capacity_agreement(best, ball, hand=hand, hand_exo=hx)


def test_mujoco_holds_the_plan_in_all_six_directions_with_the_planned_forces(hand, planned):
    hx, ball, best = planned
    check = grasp.check_grasp(best, ball, hand=hand, hand_exo=hx)
    assert list(check.directions) == ["+x", "-x", "+y", "-y", "+z", "-z"]
    assert check.held and check.mass == ball.mass and check.drift < 1e-3
    np.testing.assert_allclose(check.closed_pose, best.T_hand_object)
    for name, d in check.directions.items():
        assert d.success and d.rotation < np.radians(2.0) and d.feedforward == "planned"
        # MuJoCo's load is the disturbance set's: gravity + 10 m/s² along the world axis
        np.testing.assert_allclose(d.acceleration,
                                   grasp.disturbance_set(best.gravity)[name])
        assert d.positions.shape == (201, 3)  # every 10 ms over 2 s
    # MuJoCo's normal forces after closing are the planned ones under gravity within 25 %
    # (its soft contacts and the hold's small yield share the load a little differently).
    planned_n = np.array([f[:3] @ c.normal for f, c in zip(best.forces.gravity.forces,
                                                             best.contacts, strict=True)])
    np.testing.assert_allclose(check.closed_forces, planned_n, rtol=0.25)


def test_the_claimed_capacity_holds_below_and_drops_above(agreement, planned):
    _, _, best = planned
    assert agreement.capacity == best.capacity.mass
    assert agreement.holds_below and agreement.drops_above and agreement.agrees
    assert sorted(agreement.checks) == [0.9, 1.5, 2.0]
    assert not agreement.holds_at_double
    above = agreement.checks[1.5]
    assert above.mass == pytest.approx(1.5 * best.capacity.mass)
    # a disturbance the forces cannot hold at that mass fails, and says so (a feasible one
    # may fail too: MuJoCo's soft friction drops just below the claim, see the guide)
    infeasible = [n for n, d in above.directions.items()
                  if d.feedforward.startswith("infeasible at")]
    assert best.capacity.direction in infeasible
    assert set(infeasible) <= set(above.failed)


def test_a_check_can_fail_without_the_feedforward(hand, planned):
    hx, ball, best = planned
    dropped = grasp.check_grasp(best, ball, hand=hand, hand_exo=hx, mass=0.06,
                                disturbances=False, feedforward=False, duration=0.5)
    assert list(dropped.directions) == ["gravity"] and not dropped.held
    assert dropped.directions["gravity"].displacement > physics.MAX_DISPLACEMENT
    assert dropped.directions["gravity"].feedforward.startswith("none")


def test_a_left_hand_holds_the_mirrored_plan(hand, planned):
    """The collision model is the hand's own URDF: the mirror image of the plan holds on a left
    hand, recomputed there (a right hand is refused)."""
    hx, ball, best = planned
    left = eh.Hand.from_dimensions(side="left")
    left_exo = eh.HandExo.maestro(left)
    S = np.diag([1.0, 1.0, -1.0, 1.0])
    T = S @ best.T_hand_object @ S
    contacts = tuple(grasp.Contact(MIRROR @ c.point, MIRROR @ c.normal, mu=c.mu, model=c.model,
                                   torsion=c.torsion, finger=c.finger) for c in best.contacts)
    forces = grasp.distribute_forces(contacts, mass=ball.mass, gravity=best.gravity,
                                     com=ball.com, hand_exo=left_exo, q=best.q,
                                     T_hand_object=T)
    plan = best._replace(T_hand_object=T, contacts=contacts, forces=forces, capacity=None)
    check = grasp.check_grasp(plan, ball, hand=left, hand_exo=left_exo, disturbances=False,
                              duration=0.5)
    assert check.held and check.drift < 1e-3, check.directions
    with pytest.raises(eh.InvalidInputError, match="hand must be the hand the plan is for"):
        grasp.check_grasp(plan, ball, hand=hand)


def test_soft_fingers_are_checked_in_mujocos_coupled_cone(hand, planned):
    """A soft-finger plan's pulps are condim 4 with friction [μ, γ]: MuJoCo's contact then
    carries the coupled cone the force program plans inside."""
    hx, ball, best = planned
    contacts = tuple(grasp.Contact(c.point, c.normal, mu=c.mu, model="soft", torsion=0.004,
                                   finger=c.finger) for c in best.contacts)
    forces = grasp.distribute_forces(contacts, mass=ball.mass, gravity=best.gravity,
                                     com=ball.com, hand_exo=hx, q=best.q,
                                     T_hand_object=best.T_hand_object)
    soft = best._replace(contacts=contacts, forces=forces)
    scene = physics._Scene(soft, ball, hand)
    assert "coupled elliptic cone" in scene.model_name
    mujoco.mj_forward(scene.model, scene.data)
    for finger in ("thumb", "index", "middle"):
        g = scene.model.geom(f"{finger}_pulp")
        assert g.condim[0] == 4 and g.friction.tolist() == [0.8, 0.004, 0.0]
    check = grasp.check_grasp(soft, ball, hand=hand, hand_exo=hx, disturbances=False,
                              duration=0.5)
    assert check.held and "condim 4" in check.contact_model


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"mass": 0.0}, r"mass must be in \(0, 10\] \[kg\], got 0.0"),
    ({"mass": float("nan")}, "mass must be a mass in"),
    ({"mass": 11.0}, r"mass must be in \(0, 10\]"),
    ({"duration": 20.0}, r"duration must be in \[0.01, 10\] \[s\]"),
    ({"disturbances": "yes"}, "disturbances must be True or False"),
    ({"feedforward": None}, "feedforward must be True or False"),
    ({"hand_exo": "exo"}, "hand_exo must be an exohand.HandExo or None"),
], ids=["zero-mass", "nan-mass", "heavy", "duration", "disturbances", "feedforward", "exo"])
def test_bad_inputs_raise_naming_the_range(hand, planned, kwargs, message):
    _, ball, best = planned
    with pytest.raises(eh.InvalidInputError, match=message):
        grasp.check_grasp(best, ball, hand=hand, **kwargs)


def test_wrong_objects_hands_and_claims_are_refused(hand, planned):
    hx, ball, best = planned
    with pytest.raises(eh.InvalidInputError, match="obj must be the object the plan grasps"):
        grasp.check_grasp(best, grasp.Sphere(radius=0.025, mass=0.08), hand=hand)
    with pytest.raises(eh.InvalidInputError, match="plan must be a GraspPlan"):
        grasp.capacity_agreement(None, ball, hand=hand)
    bare = eh.Hand({f: hand.finger(f) for f in hand.finger_names})  # no URDF (as from_model)
    with pytest.raises(eh.InvalidInputError, match="the physics check needs a hand with a URDF"):
        grasp.check_grasp(best, ball, hand=bare)
    for cap in (0.0, float("inf")):
        claim = best._replace(capacity=best.capacity._replace(mass=cap))
        with pytest.raises(eh.InvalidInputError, match="needs a finite capacity > 0"):
            grasp.capacity_agreement(claim, ball, hand=hand, hand_exo=hx)


# Spheres 40-60 mm where the planner's pads reach them (palm up, the exo, μ = 0.8), in the
# hand frame [m]; the 50 mm one is the fixture's (the same plan: a capacity does not depend on
# the object's mass).
SWEEP = {40: [0.10, 0.06, 0.01], 45: [0.095, 0.06, 0.01], 55: [0.0875, 0.0625, 0.01],
         60: [0.085, 0.065, 0.01]}


def test_the_physics_agrees_with_the_claimed_capacity_over_a_sweep(hand, planned, agreement):
    """Issue 21: for >= 80 % of the best plans over the sweep, capacity_agreement holds below
    and drops above; the table (and any plan held at 2x its claim, flagged) is printed.
    ``python benchmarks/capacity_agreement.py`` runs the larger sweep."""
    hx, _, best = planned
    rows = {50: (best.capacity.mass, agreement)}
    for diameter, centre in SWEEP.items():
        ball = grasp.Sphere(radius=diameter / 2000.0, mass=0.03)
        T = np.eye(4)
        T[:3, 3] = centre
        plan = grasp.plan_grasps(hand, ball, T_hand_object=T, hand_exo=hx, mu=0.8, samples=2,
                                 seed=0, keep=1)[0]
        rows[diameter] = (plan.capacity.mass,
                          grasp.capacity_agreement(plan, ball, hand=hand, hand_exo=hx))
    table = "\n".join(
        f"sphere {d} mm: capacity {1e3 * cap:.1f} g, holds at 0.9x {a.holds_below}, drops at "
        f"1.5x {a.drops_above}, holds at 2x {a.holds_at_double}"
        + ("  <- FLAGGED: the physics holds at 2x the claim" if a.holds_at_double else "")
        for d, (cap, a) in sorted(rows.items()))
    print(table)
    share = sum(a.agrees for _, a in rows.values()) / len(rows)
    assert share >= 0.8, table


def test_the_gaps_after_closing_are_the_pulps_distances_from_the_ball(hand, planned):
    """``closed_gaps``: a finger touching after closing (force > 0) overlaps (gap < 0); and the
    function behind it against the closed form on the trial's end state (each pulp a sphere of
    PULP_RADIUS, the object a ball: their distance is the centres' less both radii)."""
    hx, ball, best = planned
    check = grasp.check_grasp(best, ball, hand=hand, hand_exo=hx, disturbances=False)
    scene = physics._Scene(best, ball, hand)  # the same model, closed the same way, to read
    scene.check(check.mass, physics._feedforwards(best, ball, hand, hx, check.mass, ["gravity"],
                                                  physics.DEFAULT_BUDGET, True, True),
                physics.TRIAL_SECONDS)
    model, data = scene.model, scene.data
    assert check.closed_gaps.shape == (len(best.contacts),)
    assert (check.closed_forces > 0.0).all() and (check.closed_gaps < 0.0).all()
    # after the trial (gravity alone) each pulp's gap, by the closed form, against _gaps
    centre = data.xpos[model.body("object").id]
    expect = [float(np.linalg.norm(data.geom_xpos[model.geom(f"{c.finger}_pulp").id] - centre))
              - physics.PULP_RADIUS - ball.radius for c in best.contacts]
    got = physics._gaps(model, data, scene.bodies)
    # the finger's other links are farther than its pulp here: the pulp sets each gap
    np.testing.assert_allclose(got, expect, rtol=0, atol=1e-9)


def test_a_preshape_inside_the_held_object_is_not_where_closing_starts(hand, planned):
    """A preshape that puts the index's links inside the held ball (its planned posture flexed
    30° further at the PIP and DIP) moves that finger's closing start back along the default
    opening, where the whole path to the planned posture clears the ball (sampled, by MuJoCo's
    own collision); the other fingers keep theirs, and the check then closes and holds as it
    does from the plan's own start: the same contacts made, forces within 2 %, every trial held.
    """
    hx, ball, best = planned
    own = physics._Scene(best, ball, hand)  # the plan's own closing start clears the ball
    assert own.moved_starts == ()
    sl = own._finger_slices(hand)
    flexed = np.array(best.q["index"], dtype=float)
    flexed[2:] += np.radians(30.0)
    inside = {f: own.start[sl[f]].copy() for f in best.q}
    inside["index"] = flexed
    q_bad = own.start.copy()
    q_bad[sl["index"]] = flexed
    assert own._penetration(q_bad, ["index"])["index"] > 5e-3  # it starts inside the ball
    scene = physics._Scene(best._replace(preshape=inside), ball, hand)
    assert scene.moved_starts == ("index",)
    for f in hand.finger_names:
        if f != "index":
            np.testing.assert_array_equal(scene.start[sl[f]], own.start[sl[f]])
    # the new start's path is clear: no sample overlaps more than the planned posture does
    at_target = scene._penetration(scene.target, ["index"])["index"]
    for s in np.linspace(0.0, 1.0, 41):
        q = scene.target + s * (scene.start - scene.target)
        assert scene._penetration(q, ["index"])["index"] <= at_target + physics.CLEAR_TOLERANCE
    bad = best._replace(preshape=inside)
    a = grasp.check_grasp(bad, ball, hand=hand, hand_exo=hx)
    b = grasp.check_grasp(best, ball, hand=hand, hand_exo=hx)
    assert a.held and b.held
    np.testing.assert_allclose(a.closed_forces, b.closed_forces, rtol=0.02)
    assert (a.closed_gaps < 0.0).all()


def test_the_golf_balls_bare_tripod_closes_from_outside_the_ball(hand):
    """The sweep's case: the bare hand's searched tripod on the golf ball. Its type's preshape
    puts the index and middle fingers' links inside the ball where the plan holds it (measured
    before: the index jammed 6 mm in at 245 N, the thumb never touched, every trial dropped);
    from starts that clear the ball the closing makes all three contacts with about the planned
    normal forces, and the ball is held at 0.9× the claim under gravity."""
    golf = grasp.objects.load("golf_ball")
    plan = grasp.plan_grasps(hand, golf, grasp="tripod", mass=0.03, mu=0.8, samples=4,
                             seed=0)[0]
    scene = physics._Scene(plan, golf, hand)
    assert set(scene.moved_starts) >= {"index", "middle"}
    mass = 0.9 * plan.capacity.mass
    check = grasp.check_grasp(plan, golf, hand=hand, mass=mass, disturbances=False)
    assert (check.closed_gaps < 0.0).all() and check.held
    planned = grasp.distribute_forces(plan.contacts, mass=mass, gravity=plan.gravity,
                                      com=golf.com, hand_exo=hand, q=plan.q,
                                      T_hand_object=plan.T_hand_object, disturbances=False,
                                      point=plan.sites or "pad")["gravity"]
    normal = [f[:3] @ c.normal for f, c in zip(planned.forces, plan.contacts, strict=True)]
    np.testing.assert_allclose(check.closed_forces, normal, rtol=0.1)


def test_closing_presses_each_pad_along_its_contact_normal(hand, planned, monkeypatch):
    """While the hand closes, its feed-forward presses each pad with the planned normal force
    along the contact normal only (a pad pushed along a leaning force can slide past the
    surface without touching it: benchmarks/README.md, thirteenth pass); the trials keep the
    planned forces. The pad force the closing torques imply — Jᵀ f = τ − (τ_planned −
    Jᵀ f_planned), solved for f by least squares on the finger's own Jacobian — is f_n n."""
    from exohand.hand.sites import point_of

    hx, ball, best = planned
    g = best.forces["gravity"]
    R = best.T_hand_object[:3, :3]
    (closing, settled), trials = physics._feedforwards(
        best, ball, hand, hx, ball.mass, ["gravity"], physics.DEFAULT_BUDGET, True, True)
    assert trials["gravity"][1] == "planned"
    for c, row in zip(best.contacts, g.forces, strict=True):
        finger = hand.finger(c.finger)
        J = finger.T_hand_base[:3, :3] @ finger.jacobian(
            best.q[c.finger], point=point_of(best.sites or "pad", c.finger))
        f = R @ row[:3]
        bias = g.tau_finger[c.finger] - J.T @ f
        implied = np.linalg.lstsq(J.T, closing[c.finger] - bias, rcond=None)[0]
        normal = (row[:3] @ c.normal) * (R @ c.normal)
        np.testing.assert_allclose(implied, normal, atol=1e-12)
        np.testing.assert_allclose(J.T @ implied, closing[c.finger] - bias, atol=1e-12)
        assert np.linalg.norm(f - normal) > 1e-3  # the planned force leans: the test can fail
        np.testing.assert_array_equal(trials["gravity"][0][c.finger], g.tau_finger[c.finger])
        # the settling ends on the planned torques (the contacts then carry the planned forces)
        np.testing.assert_array_equal(settled[c.finger], g.tau_finger[c.finger])
    monkeypatch.setattr(physics, "CLOSE_PRESS", "planned")  # the switch's before
    (before, _), _ = physics._feedforwards(best, ball, hand, hx, ball.mass, ["gravity"],
                                           physics.DEFAULT_BUDGET, True, True)
    assert all(np.array_equal(before[f], g.tau_finger[f]) for f in best.q)
    monkeypatch.setattr(physics, "CLOSE_PRESS", "Normal")  # a typo is not a silent "normal"
    with pytest.raises(InvalidInputError, match="CLOSE_PRESS"):
        physics._feedforwards(best, ball, hand, hx, ball.mass, ["gravity"],
                              physics.DEFAULT_BUDGET, True, True)


def test_a_trial_whose_simulation_diverges_is_lost(hand, planned):
    """MuJoCo resets a diverged state to the model's start, finite again: the check reads the
    clock and reports that trial lost (displacement inf), not the reset state as a pose."""
    hx, ball, best = planned
    closing, trials = physics._feedforwards(best, ball, hand, hx, ball.mass, ["gravity"],
                                            physics.DEFAULT_BUDGET, True, True)
    tau, _, a = trials["gravity"]
    huge = {f: np.full_like(np.asarray(t, dtype=float), 1e12) for f, t in tau.items()}
    scene = physics._Scene(best, ball, hand)
    check = scene.check(ball.mass, (closing, {"gravity": (huge, "huge", a),
                                              "calm": (tau, "planned", a)}), 0.05)
    assert check.directions["gravity"].displacement == np.inf
    assert not check.directions["gravity"].success
    calm = check.directions["calm"]  # the next trial starts from the closed state again
    assert calm.success and calm.displacement < 1e-3
