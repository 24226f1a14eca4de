"""The pose search's candidates on flat faces and through the exo (issue 21's measurements).

A box between two pads: the candidate's axis is laid along the drawn posture's own push, a fit
the links enter is moved out of them, and an IK that fails from its start is reported as such.
"""

import math

import numpy as np
import pytest

import exohand as eh
from exohand import grasp
from exohand.grasp import planner as P
from exohand.grasp import search as S
from exohand.grasp.collisions import HandCollisions
from exohand.grasp.types import GRASP_TYPES
from exohand.hand import hand_ik as H

PINCH = GRASP_TYPES["palmar_pinch"]


@pytest.fixture(scope="module")
def hand():
    return eh.Hand.default()


@pytest.fixture(scope="module")
def box():
    return grasp.Box((0.05, 0.05, 0.05), mass=0.05)


@pytest.fixture(scope="module")
def setup(hand, box):
    checker = HandCollisions(hand, box, np.eye(4), PINCH.fingers, None,
                             soft_tissue=P.SOFT_TISSUE)
    held = P._held(hand, PINCH.fingers, None)
    pre = S._Preshapes(hand, PINCH, held, None, np.random.default_rng(0), checker,
                       lambda q: True)
    return checker, pre


def _noise(hand):
    return {f: np.zeros(hand.finger(f).nq) for f in PINCH.fingers}


def test_an_aligned_candidate_lays_a_face_across_the_drawn_postures_push(hand, box, setup):
    checker, pre = setup
    rng = np.random.default_rng(3)
    axes = S._principal_axes(box)
    for k in range(4):
        R0 = S._orientation(rng, 2 * k, axes, PINCH, pre.direction)
        pose, q0 = S._fit(hand, box, PINCH, pre, _noise(hand), R0, None, None, rng, checker,
                          None, aligned=True)
        inward = np.array([S._palmar(hand, f, q0[f]) for f in PINCH.fingers])
        local = pose[:3, :3].T @ S._push(inward, PINCH)  # in the box's frame
        # along one of the box's face normals (the mean direction of the library is not)
        assert float(np.max(np.abs(local))) == pytest.approx(1.0, abs=1e-9)


def test_a_fit_the_links_enter_is_moved_out_of_them(hand, box, setup):
    checker, pre = setup
    rng = np.random.default_rng(0)
    before, after = [], []
    for _ in range(10):
        q0 = pre.draw(rng, 0.025)
        pads = np.array([hand.fingertip_in_hand(f, q0[f], point="pad") for f in PINCH.fingers])
        inward = np.array([S._palmar(hand, f, q0[f]) for f in PINCH.fingers])
        R = S._rotation_between(np.array([1.0, 0.0, 0.0]), S._push(inward, PINCH))
        pose, _ = S._fit_position(box, R, pads, inward, None, pre.palm)
        checker.move_object(pose)
        assert checker.clearance(q0)[1] == "a hand link penetrates the object"  # 20-35 mm in
        checker.pose_links(q0)
        before.append(float(checker.object_gaps(pose)[0].min()))
        out, _ = S._fit_clear(box, pose, pads, inward, None, checker)
        after.append(float(checker.object_gaps(out)[0].min()))
    # measured: 259 mm of depth summed before, 123 mm after (9 of 10 shallower)
    assert sum(after) > 0.6 * sum(before)
    assert sum(a > b for a, b in zip(after, before, strict=True)) >= 8


def test_object_gaps_move_with_the_object_along_their_normals(hand, box):
    T = np.eye(4)
    T[:3, 3] = [0.09, 0.02, 0.0]
    checker = HandCollisions(hand, box, T, PINCH.fingers, None, soft_tissue=P.SOFT_TISSUE)
    q = {f: np.zeros(hand.finger(f).nq) for f in hand.finger_names}
    checker.pose_links(q)
    gaps, normals = checker.object_gaps(T)
    k = int(np.argmin(gaps))
    assert gaps[k] < 0.0  # the box is in the straight fingers
    T2 = T.copy()
    T2[:3, 3] += 1e-4 * normals[k]
    assert checker.object_gaps(T2)[0][k] - gaps[k] == pytest.approx(1e-4, rel=0.05)


def test_a_failed_ik_is_reported_as_such(hand, box, monkeypatch):
    # (the palmar pinch at 4 candidates had one before the retake of a crossing step, below;
    # the tripod's was recorded before the closing stage, which does not fail there)
    _before_the_closing_stage(monkeypatch)
    plans = grasp.plan_grasps(hand, box, grasp="tripod", mass=0.03, mu=0.8, samples=4, seed=0)
    failed = [k for k in plans.rejected if k.startswith("the IK failed")]
    assert failed and sum(plans.rejected[k] for k in failed) >= 1


def test_through_the_exo_the_preshapes_keep_the_postures_with_flexion_torque_left(hand):
    hx = eh.HandExo.maestro(hand, mode="full")
    obj = grasp.Sphere(0.02, mass=0.05)
    checker = HandCollisions(hand, obj, np.eye(4), PINCH.fingers, hx, soft_tissue=P.SOFT_TISSUE)
    held = P._held(hand, PINCH.fingers, hx)

    def rom(q):
        return P._exo_margin(hx, q) is not None

    kept = S._Preshapes(hand, PINCH, held, hx, np.random.default_rng(0), checker, rom)
    reserve = [S._flexion_reserve(hx, q) for q in kept.postures]
    assert S.EXO_KEPT < 1.0 and len(kept.postures) > 20
    assert min(reserve) > 0.08  # [N·m] (measured 0.09-0.16; unfiltered, 0.04 up)
    assert math.isfinite(max(reserve))


def test_the_fit_puts_the_centre_between_the_pads_not_where_tilted_pads_face(box):
    """Two pads on a box's ±x faces, each tilted 30° off its face normal, 10 mm apart
    sideways: with the push the box's centre lies on the line through the pads' centroid
    along it (the pads mid-face); on the pads' normal lines (the fit before) it slid towards
    an edge, where the IK's nearest-point targets flip to the adjacent faces."""
    t = math.radians(30.0)
    pads = np.array([[-0.025, -0.005, 0.0], [0.025, 0.005, 0.0]])
    inward = np.array([[math.cos(t), math.sin(t), 0.0], [-math.cos(t), math.sin(t), 0.0]])
    push = np.array([1.0, 0.0, 0.0])
    pose, _ = S._fit_position(box, np.eye(3), pads, inward, None, None, push)
    assert [box.signed_distance(p - pose[:3, 3]) for p in pads] == pytest.approx([0, 0],
                                                                                abs=1e-6)
    off = pose[:3, 3] - pads.mean(axis=0)
    assert float(np.linalg.norm(off - (off @ push) * push)) < 1e-5
    before, _ = S._fit_position(box, np.eye(3), pads, inward, None, None)
    assert abs(before[1, 3]) > 0.01  # the centre 10+ mm off to the side the pads face


def test_phase_one_of_the_grasp_ik_ends_when_it_stalls(hand, monkeypatch):
    """Before the stall rule a third of GraspIK's phase ones ran to the 200-step cap (32-34 %
    over the shipped set, ``benchmarks/grasp_ik_iterations.py``); with it none does."""
    steps = []
    solve = S.GraspIK.solve

    def counted(self, *args, **kwargs):
        out = solve(self, *args, **kwargs)
        steps.append(out.iterations[0])
        return out

    monkeypatch.setattr(S.GraspIK, "solve", counted)
    egg = grasp.objects.load("egg")  # (the golf ball's four no longer reach the cap: the
    # phalanges' cores changed its solves' paths)
    for stall in (False, True):
        monkeypatch.setattr(S, "STALL_ONE", stall)
        steps.clear()
        grasp.plan_grasps(hand, egg, grasp="tripod", mass=0.03, mu=0.8, samples=2, seed=0)
        capped = sum(s >= 200 for s in steps)
        if stall:
            assert capped == 0 and max(steps) < 200
        else:
            assert capped >= 1  # the rule is what ends them


# A tip pinch's start on the 50 mm box (the planner's candidate 2 at seed 0, recorded): the
# IK's first step carries the index's intermediate phalanx from 22 mm off the held middle
# finger to 8 mm inside it, and the next step's QP is infeasible.
_CROSSING_START = {
    "T": [[0.8984883098598867, 0.3258477857471641, -0.29418017874900143, 0.0801589391834623],
          [0.4154902452903573, -0.41485276269235677, 0.8094844293469011, 0.062328796197714295],
          [0.1417272490161401, -0.8495412914097759, -0.5081269340195692, 0.0578362167521034],
          [0.0, 0.0, 0.0, 1.0]],
    "q": {"thumb": [-0.161052404242661, -0.4205697779184895, 0.03214472083135087,
                    0.21411202884587888, 0.5330861153545565],
          "index": [-0.1966729858341526, 0.823970356267216, 1.0247936653002716,
                    0.5863696289198201]},
}


_SHIPPED = (S._AIM_STEP, S.OPPOSE, S._CLOSE_WEIGHT, S._OBJECT_STEP)


def _before_the_closing_stage(monkeypatch):
    """The search as it was before phase one's closing stage and the object's trust region."""
    monkeypatch.setattr(S, "_CLOSE_WEIGHT", None)
    monkeypatch.setattr(S, "_OBJECT_STEP", None)


def _crossing_solve(hand, box, retake: bool, monkeypatch, trust: bool = False):
    monkeypatch.setattr(H, "RETAKE", retake)
    # the case was recorded before phase one's trust regions, the pinch's chord (tenth pass)
    # and the closing stage (twelfth), with full-length steps: the retake is tested on those
    monkeypatch.setattr(S, "_AIM_STEP", _SHIPPED[0] if trust else None)
    monkeypatch.setattr(S, "OPPOSE", _SHIPPED[1] if trust else False)
    monkeypatch.setattr(S, "_CLOSE_WEIGHT", _SHIPPED[2] if trust else None)
    monkeypatch.setattr(S, "_OBJECT_STEP", _SHIPPED[3] if trust else None)
    ik = S.GraspIK(hand, box, point="pad", soft_tissue=P.SOFT_TISSUE)
    held = P._held(hand, ("thumb", "index"), None)
    q0 = {f: np.array(v) for f, v in _CROSSING_START["q"].items()}
    sol = ik.solve(np.array(_CROSSING_START["T"]), q0, held, ("thumb", "index"),
                   cone=math.radians(35.0), facing=P.FACING)
    return ik, sol


def test_a_step_through_a_link_it_did_not_see_is_taken_again(hand, box, monkeypatch):
    ik, sol = _crossing_solve(hand, box, False, monkeypatch)
    assert sol.failed and ik.retaken_steps == 0  # the case: without the retake, it is lost
    ik, sol = _crossing_solve(hand, box, True, monkeypatch)
    assert not sol.failed and ik.retaken_steps >= 1
    # where it ends, no two fingers' links overlap (the checker's own rule, unused fingers held)
    checker = HandCollisions(hand, box, sol.T_hand_object, ("thumb", "index"), None,
                             soft_tissue=P.SOFT_TISSUE)
    q = {**sol.q, "middle": np.zeros(4)}
    assert checker.links_clear(q)
    # with the shipped search's shorter steps the same start does not jump through the link
    ik, sol = _crossing_solve(hand, box, False, monkeypatch, trust=True)
    assert not sol.failed


def test_a_step_whose_qp_is_feasible_is_not_changed_by_the_retake(hand, box, setup,
                                                                   monkeypatch):
    checker, pre = setup
    rng = np.random.default_rng(3)
    held = P._held(hand, PINCH.fingers, None)
    axes = S._principal_axes(box)

    def solve(pose, q0, retake: bool):
        monkeypatch.setattr(H, "RETAKE", retake)
        ik = S.GraspIK(hand, box, point="pad", soft_tissue=P.SOFT_TISSUE)
        sol = ik.solve(pose, q0, held, PINCH.fingers, cone=math.radians(35.0), facing=P.FACING)
        return sol, ik.retaken_steps

    for k in range(6):  # the first start whose solve never needs a retake
        R0 = S._orientation(rng, k, axes, PINCH, pre.direction)
        pose, q0 = S._fit(hand, box, PINCH, pre, _noise(hand), R0, None, None, rng, checker,
                          None)
        q0 = S._opened(hand, q0, held)
        a, ka = solve(pose, q0, True)
        if ka == 0 and not a.failed:
            break
    assert ka == 0 and not a.failed
    b, kb = solve(pose, q0, False)
    assert kb == 0 and not b.failed
    assert np.array_equal(a.T_hand_object, b.T_hand_object)
    assert all(np.array_equal(a.q[f], b.q[f]) for f in PINCH.fingers)
    assert a.iterations == b.iterations


def test_the_collision_checks_do_not_depend_on_the_query_before(hand, box):
    # coal's requests started each GJK from the last query's answer: the same posture and pose
    # gave distances up to 1e-6 m apart after another query in between
    egg = grasp.objects.load("egg_ellipsoid")
    hx = eh.HandExo.maestro(hand, mode="full")
    T = np.eye(4)
    T[:3, 3] = [0.09, -0.03, 0.05]
    checker = HandCollisions(hand, egg, T, ("thumb", "index"), hx, soft_tissue=P.SOFT_TISSUE)
    q = {"thumb": np.array([0.1, 0.2, 0.0, 0.3, 0.5]), "index": np.array([0.0, 0.9, 1.0, 0.5])}
    q2 = {"thumb": np.array([0.3, 0.1, 0.0, 0.1, 0.9]), "index": np.array([0.2, 1.2, 1.4, 0.7])}
    T2 = T.copy()
    T2[:3, 3] += [0.01, 0.02, -0.01]
    first = checker.clearance(q, hx)
    checker.pose_links(q, hx)
    gaps = checker.object_gaps(T)[0]
    checker.move_object(T2)
    checker.clearance(q2, hx)
    checker.pose_links(q2, hx)
    checker.object_gaps(T2)
    checker.move_object(T)
    assert checker.clearance(q, hx) == first
    checker.pose_links(q, hx)
    assert np.array_equal(checker.object_gaps(T)[0], gaps)


def test_the_given_poses_ik_takes_a_crossing_step_again_too(hand, monkeypatch):
    # HandIK.touch (a given pose) swallowed the infeasible QP and reported the pads where they
    # were: 3 of these 12 candidates were "a pad cannot reach the surface" (measured)
    ball = grasp.Sphere(0.02, mass=0.05)
    T = np.eye(4)
    T[:3, 3] = [0.085, 0.055, 0.01]
    rejected, retaken = {}, {}
    original = H.HandIK.touch

    def touch(self, *args, **kwargs):
        out = original(self, *args, **kwargs)
        retaken[H.RETAKE] = self.retaken_steps
        return out

    monkeypatch.setattr(H.HandIK, "touch", touch)
    for retake in (False, True):
        monkeypatch.setattr(H, "RETAKE", retake)
        plans = grasp.plan_grasps(hand, ball, T_hand_object=T, mu=0.8, samples=12, seed=0)
        rejected[retake] = plans.rejected.get("a pad cannot reach the surface", 0)
    assert rejected[False] >= 1 and retaken[False] == 0
    assert rejected[True] == 0 and retaken[True] >= 1


def test_a_step_moves_the_free_object_at_most_its_trust_region(hand, box, monkeypatch):
    """From an opened preshape, single steps carried the 50 mm box up to 52 mm (its anchor
    weak); with the cap no step moves it more than ``_OBJECT_STEP`` from where the step
    started (a retaken step: from the state it was taken again from)."""
    steps = []
    capped = S.GraspIK._object_step_capped

    def recorded(self, start):
        q = capped(self, start)
        i = self._iq
        steps.append(float(np.linalg.norm(q[i:i + 3] - start[i:i + 3])))
        # the robot's state is the step's end (what the next step starts from)
        assert np.array_equal(np.array(self._robot.state.q), q)
        return q

    monkeypatch.setattr(S.GraspIK, "_object_step_capped", recorded)
    longest = {}
    for cap in (None, S._OBJECT_STEP):
        monkeypatch.setattr(S, "_OBJECT_STEP", cap)
        steps.clear()
        grasp.plan_grasps(hand, box, grasp="palmar_pinch", mass=0.03, mu=0.8, samples=2,
                          seed=0)
        longest[cap] = max(steps)
    assert longest[None] > 5 * S._OBJECT_STEP  # the case: without the cap, long jumps
    assert longest[S._OBJECT_STEP] <= S._OBJECT_STEP * (1.0 + 1e-12)


def _face(normal) -> np.ndarray:
    """The box face normal (±e_i, object frame) nearest ``normal``."""
    i = int(np.argmax(np.abs(normal)))
    e = np.zeros(3)
    e[i] = math.copysign(1.0, normal[i])
    return e


@pytest.mark.parametrize("exo", [False, True], ids=["bare", "exo"])
def test_a_cube_is_pinched_on_two_opposite_faces(hand, exo):
    """Before the closing stage and the object's trust region the searched pinches of every
    box ended with the pads on adjacent faces or over edges (0 plans on the 20, 50 and 80 mm
    cubes, either hand, in the committed sweep); now the lateral pinch of a 20 mm cube finds
    force-closure plans with each pad flat on one of two opposite faces."""
    from exohand.exo.hand_exo import HandExo

    cube = grasp.Box((0.02, 0.02, 0.02), mass=0.03)
    hx = HandExo.maestro(hand, mode="full") if exo else None
    plans = grasp.plan_grasps(hand, cube, grasp="lateral", hand_exo=hx, mass=0.03, mu=0.8,
                              samples=8, seed=0)
    assert len(plans) >= 1
    for plan in plans:
        assert plan.capacity.mass >= 0.03
        assert grasp.force_closure(list(plan.contacts), com=cube.com)
        T = plan.T_hand_object
        faces = []
        for c in plan.contacts:
            # the finger's site by forward kinematics, in the cube's frame: on the surface
            site = hand.fingertip_in_hand(c.finger, plan.q[c.finger],
                                          point=plan.sites[c.finger])
            local = T[:3, :3].T @ (site - T[:3, 3])
            assert abs(cube.signed_distance(local)) <= 5e-4  # within 0.5 mm of the surface
            face = _face(c.normal)  # (the inward normal: minus the face's outward one)
            assert S._angle(c.normal, face) <= math.radians(1.0)
            # the site lies on that face (its coordinate along the face's axis at the face's
            # half width), 1 mm or more inside its edges, where the normal is the face's
            i = int(np.argmax(np.abs(face)))
            assert abs(local[i] + 0.01 * face[i]) <= 5e-4
            assert float(np.max(np.abs(np.delete(local, i)))) < 0.01 - 1e-3
            faces.append(face)
        assert faces[0] @ faces[1] == -1.0  # two opposite faces
