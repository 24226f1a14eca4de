"""The hold and disturbance tasks on the hand plant (issue 22 point 4): scoring, shared close."""

import math

import numpy as np
import pytest

from exohand.errors import InvalidInputError

pytest.importorskip("mujoco")
from exohand.testbed import hand_hold as hh  # noqa: E402

PALM_UP = hh.HOLD_ORIENTATIONS["palm_up"]


@pytest.fixture(scope="module")
def planned():
    return hh.hold_plan()


def test_the_score_tells_a_held_ball_from_a_dropped_one(planned):
    """With the support kept (no release) the ball stays: held for the whole hold, drift in
    µm. Released, the planned tripod drops it (issue 22's measured hold failure): not held,
    stopped when it passed 2 cm or 15° — a score that can fail, and does."""
    hx, plan, T = planned
    kept = hh.hold_run(hx, plan, T, seed=1, gravity=PALM_UP, mass=0.02, hold=0.2,
                       release=False)
    assert kept["planned"] and kept["success"]
    assert kept["held_s"] == pytest.approx(0.2, abs=1e-9)
    assert kept["drift_mm"] < 0.1 and kept["rotation_deg"] < 0.5
    dropped = hh.hold_run(hx, plan, T, seed=1, gravity=PALM_UP, mass=0.02, hold=0.5)
    assert not dropped["success"] and 0.0 < dropped["held_s"] < 0.5
    assert (dropped["drift_mm"] > 20.0 or dropped["rotation_deg"] > 15.0)
    for r in (kept, dropped):
        assert all(math.isfinite(r[k]) for k in ("force_rmse", "contact", "saturation"))
        assert 0.0 <= r["contact"] <= 1.0 and 0.0 <= r["saturation"] <= 1.0


def test_runs_from_one_close_are_the_runs_of_their_own(planned):
    """hold_runs closes once and runs each disturbance from a copy: each equals a separate
    hold_run of that disturbance bit for bit (the close blends in no force)."""
    hx, plan, T = planned
    both = hh.hold_runs(hx, plan, T, seed=2, gravity=PALM_UP, mass=0.02,
                        disturbances=("+x", "-z"), hold=0.1)
    for d in ("+x", "-z"):
        assert hh.hold_run(hx, plan, T, seed=2, gravity=PALM_UP, mass=0.02, disturbance=d,
                           hold=0.1) == both[d]
    assert both["+x"] != both["-z"]  # their forces and pushes differ


def test_metrics_count_an_unplanned_case_as_dropped_and_never_give_nan():
    run = {"planned": True, "success": True, "held_s": 5.0, "force_rmse": 0.1,
           "contact": 0.5, "saturation": 0.0}
    out = hh.hold_metrics("hand_grasp_hold", {"a": run, "b": {"planned": False}}, "chain")
    assert out["hand_grasp_hold_success_pct_chain"] == 50.0
    assert out["hand_grasp_hold_held_s_chain"] == 2.5
    assert out["hand_grasp_hold_contact_pct_chain"] == 25.0  # the unplanned case: no contact
    assert out["hand_grasp_hold_force_rmse_n_chain"] == 0.1  # of the case that ran
    assert out["hand_grasp_hold_saturated_pct_chain"] == 0.0
    assert out["hand_grasp_hold_success_pct_chain_a"] == 100.0
    assert out["hand_grasp_hold_success_pct_chain_b"] == 0.0
    assert (out["hand_grasp_hold_held_s_chain_a"], out["hand_grasp_hold_held_s_chain_b"]) == (
        5.0, 0.0)
    none = hh.hold_metrics("hand_disturbance", {"+x": {"planned": False}}, "chain")
    assert "hand_disturbance_force_rmse_n_chain" not in none
    assert all(math.isfinite(v) for v in none.values())


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"variant": "chain_sensor"}, "unknown hold variant"),
    ({"disturbance": "+w"}, "unknown disturbance"),
    ({"mass": 0.0}, "mass"),
    ({"mass": float("nan")}, "mass"),
    ({"gravity": (0.0, float("nan"), 0.0)}, "gravity"),
    ({"hold": -1.0}, "hold"),
    ({"plant_friction": "dry"}, "plant friction"),
    ({"frames": 0.0}, "frames"),
    ({"seed": -1}, "seed"),
    ({"subject": "robot"}, "subject"),
    ({"T_hand_object": np.eye(3)}, "T_hand_object"),
    ({"mass": 1e3, "seed": "abc"}, "seed"),  # checked before the forces say "not planned"
    ({"release": "no"}, "release"),
])
def test_bad_hold_inputs_are_refused_by_name(planned, kwargs, match):
    hx, plan, T = planned
    args = {"seed": 1, "gravity": PALM_UP, "mass": 0.02, "T_hand_object": T, **kwargs}
    with pytest.raises(InvalidInputError, match=match):
        hh.hold_run(hx, plan, **args)


def test_one_recording_takes_one_disturbance(planned):
    hx, plan, T = planned
    with pytest.raises(InvalidInputError, match="one disturbance"):
        hh.hold_runs(hx, plan, T, seed=1, gravity=PALM_UP, mass=0.02,
                     disturbances=("+x", "-x"), frames=30.0)
    with pytest.raises(InvalidInputError, match="distinct"):
        hh.hold_runs(hx, plan, T, seed=1, gravity=PALM_UP, mass=0.02,
                     disturbances=("+x", "+x"))
    for bad in ("+x", 5):
        with pytest.raises(InvalidInputError, match="tuple of names"):
            hh.hold_runs(hx, plan, T, seed=1, gravity=PALM_UP, mass=0.02, disturbances=bad)


def test_each_disturbance_pushes_the_ball_with_its_load_beyond_gravity(planned, monkeypatch):
    """At the release the plant pushes the ball with m (a − g): 10 m/s² × m along that axis of
    the world (grasp.world_axes), and gravity's own run pushes nothing."""
    from exohand.grasp.forces import world_axes

    hx, plan, T = planned
    pushes = []
    original = hh.HandPlant.push_object
    monkeypatch.setattr(hh.HandPlant, "push_object",
                        lambda self, f: (pushes.append(np.array(f)), original(self, f))[1])
    m = 0.02
    hh.hold_runs(hx, plan, T, seed=1, gravity=PALM_UP, mass=m, hold=0.01,
                 disturbances=("gravity", "+x", "-z"))
    W = world_axes(PALM_UP)
    assert len(pushes) == 2  # none for gravity alone
    np.testing.assert_allclose(pushes[0], 10.0 * m * W[:, 0], atol=1e-12)
    np.testing.assert_allclose(pushes[1], -10.0 * m * W[:, 2], atol=1e-12)
    # the world's z is up, against gravity (the hand's +y, palm up)
    np.testing.assert_allclose(W[:, 2], -np.asarray(PALM_UP) / 9.81, atol=1e-12)


def test_the_ball_weighs_the_plans_capacity_in_each_orientation(planned):
    """The tasks' mass: grasp.capacity of the plan in that orientation (positive here, and
    different per orientation: the links' weight and the cones turn with gravity)."""
    hx, plan, T = planned
    caps = [hh.hold_capacity(hx, plan, T, g) for g in hh.HOLD_ORIENTATIONS.values()]
    assert all(c > 0.0 for c in caps)
    assert len({round(c, 9) for c in caps}) == 3
    assert np.isclose(caps[0], plan.capacity.mass, rtol=1e-9)  # planned palm up


def test_a_plan_on_another_shape_runs_on_its_own_object(planned):
    """Not only the tasks' ball: a thumb–index pinch planned on the shipped egg (an ellipsoid)
    runs on the plant with that ellipsoid at the given mass (its frames show it), held while
    the support stays; a plan with a palm contact is refused by name."""
    import exohand as eh
    from exohand import grasp

    hx = planned[0]
    egg = grasp.objects.load("egg_ellipsoid")
    # the pose the pinch's pose search finds on the egg (samples=8, seed 0), rounded and made
    # a rotation again; the posture is planned at it here
    T0 = np.array([[-0.1206, -0.9391, -0.3218, 0.102], [0.7577, -0.2965, 0.5814, 0.0516],
                   [-0.6414, -0.1737, 0.7473, 0.0313], [0.0, 0.0, 0.0, 1.0]])
    U, _, Vt = np.linalg.svd(T0[:3, :3])
    T = T0.copy()
    T[:3, :3] = U @ Vt
    plans = grasp.plan_grasps(eh.Hand.default(), egg, grasp="palmar_pinch", hand_exo=hx,
                              mu=0.8, samples=2, seed=0, keep=1, T_hand_object=T)
    assert len(plans) == 1
    mass = 0.5 * plans[0].capacity.mass  # (this posture's capacity is a few grams)
    r = hh.hold_run(hx, plans[0], T, seed=1, gravity=PALM_UP, mass=mass, obj=egg, hold=0.05,
                    release=False, frames=30.0)
    assert r["planned"] and r["success"] and r["drift_mm"] < 0.1
    assert list(r["frames"]["frames_object_kind"]) == ["ellipsoid"]
    np.testing.assert_allclose(r["frames"]["frames_object_size_m"][0], egg.spec(
        friction=0.8).size, rtol=1e-12)
    c = plans[0].contacts[1]
    palm = plans[0]._replace(contacts=(plans[0].contacts[0],
                                       grasp.Contact(c.point, c.normal, mu=0.8, finger="palm")))
    with pytest.raises(InvalidInputError, match="palm"):
        hh.hold_run(hx, palm, T, seed=1, gravity=PALM_UP, mass=0.02, obj=egg)
    with pytest.raises(InvalidInputError, match="obj"):
        hh.hold_run(hx, plans[0], T, seed=1, gravity=PALM_UP, mass=0.02, obj="egg")


def test_a_mesh_built_in_memory_is_held_as_its_sphere_and_a_non_plan_refused(planned):
    """hold_* take a Mesh built from arrays (written to a file of its own, the same file for
    the same mesh): its capacity is the sphere's it approximates; a non-plan is refused."""
    trimesh = pytest.importorskip("trimesh")
    from exohand import grasp

    hx, plan, T = planned
    ico = trimesh.creation.icosphere(subdivisions=3, radius=0.025)
    mesh = grasp.Mesh(ico.vertices, ico.faces, mass=0.02)
    cap = hh.hold_capacity(hx, plan, T, PALM_UP, obj=mesh)
    assert cap == pytest.approx(hh.hold_capacity(hx, plan, T, PALM_UP), rel=1e-6)
    a, b = hh._spec(mesh, 0.01, 0.8), hh._spec(mesh, 0.02, 0.8)
    assert a.mesh_path == b.mesh_path and a.mass == 0.01 and b.mass == 0.02
    assert grasp.Mesh.from_file(a.mesh_path, mass=0.02).volume == pytest.approx(mesh.volume,
                                                                                rel=1e-12)
    for bad, match in ((lambda: hh.hold_runs(hx, None, T, seed=1, gravity=PALM_UP, mass=0.02),
                        "GraspPlan"),
                       (lambda: hh.hold_capacity(hx, plan, T, PALM_UP, obj="ball"),
                        "exohand.grasp object")):
        with pytest.raises(InvalidInputError, match=match):
            bad()
