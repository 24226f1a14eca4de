"""The pose search's shortcuts change nothing: a kept preshape library, the links' broad phase.

Each shortcut is checked against the path it skips: the same plans bit for bit, the same gaps
where they are wanted exactly.
"""

import numpy as np
import pytest

import exohand as eh
from exohand import grasp
from exohand.grasp import planner as P
from exohand.grasp import search as S
from exohand.grasp.collisions import HandCollisions
from exohand.grasp.types import GRASP_TYPES


@pytest.fixture(scope="module")
def hand():
    return eh.Hand.default()


def _plans(hand, obj, **options):
    plans = grasp.plan_grasps(hand, obj, grasp="palmar_pinch", samples=3, seed=4, mass=0.03,
                              mu=0.8, **options)
    return [(p.T_hand_object.tobytes(), p.capacity, {f: v.tobytes() for f, v in p.q.items()})
            for p in plans], dict(plans.rejected)


def test_a_kept_preshape_library_gives_the_plans_of_a_fresh_one(hand, monkeypatch):
    built = []
    original = S._Preshapes.__init__

    def counting(self, *args, **kwargs):
        built.append(1)
        original(self, *args, **kwargs)

    monkeypatch.setattr(S._Preshapes, "__init__", counting)
    S._PRESHAPE_CACHE.__dict__.pop("entries", None)  # a fresh process's cache
    golf, egg = grasp.objects.load("golf_ball"), grasp.objects.load("egg")
    first = _plans(hand, golf)
    assert len(built) == 1
    again = _plans(hand, golf)  # from the kept library: the search's rng set as a build left it
    other = _plans(hand, egg)  # the library holds no object: kept for another one too
    assert len(built) == 1 and again == first
    S._PRESHAPE_CACHE.__dict__.pop("entries", None)
    assert _plans(hand, egg) == other and len(built) == 2  # built anew: the same plans
    assert first[0]  # (plans to compare: the pinch holds the golf ball)
    # another seed is another library
    grasp.plan_grasps(hand, golf, grasp="palmar_pinch", samples=1, seed=5, mass=0.03)
    assert len(built) == 3


def test_the_broad_phase_skips_only_links_beyond_the_gap_asked_for(hand):
    gtype = GRASP_TYPES["tripod"]
    hx = eh.HandExo.maestro(hand)
    rng = np.random.default_rng(2)
    for obj in (grasp.objects.load("egg"), grasp.Box((0.03, 0.05, 0.02), mass=0.03)):
        checker = HandCollisions(hand, obj, np.eye(4), gtype.fingers, hx,
                                 soft_tissue=P.SOFT_TISSUE)
        q = {f: 0.5 * (hand.finger(f).lower + hand.finger(f).upper) for f in gtype.fingers}
        q["thumb"][2] = 0.0  # the thumb module's brace
        checker.pose_links(q, hx)
        skipped = queried = 0
        for _ in range(40):
            T = np.eye(4)
            T[:3, :3] = S._axis_angle(_unit(rng), rng.uniform(0, np.pi))
            T[:3, 3] = [0.09, 0.03, 0.0] + rng.uniform(-0.05, 0.05, 3)
            exact, normals = checker.object_gaps(T)
            fast, fast_normals = checker.object_gaps(T, below=S._CLEAR_GAP)
            near = exact < S._CLEAR_GAP
            np.testing.assert_array_equal(fast < S._CLEAR_GAP, near)
            np.testing.assert_array_equal(fast[near], exact[near])
            np.testing.assert_array_equal(fast_normals[near], normals[near])
            # where it skipped, a lower bound of the exact gap
            far = fast != exact
            assert np.all(fast[far] <= exact[far]) and np.all(fast[far] >= S._CLEAR_GAP)
            skipped += int(far.sum())
            queried += int(near.sum())
        assert skipped > 0 and queried > 0  # both kinds met (else this checks nothing)


def _unit(rng) -> np.ndarray:
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)
