"""Closed-form exo kinematics against the numerical loop closure of the URDFs."""

import numpy as np
import pinocchio as pin
import pytest

import exohand as eh
from exohand import assets
from exohand.exo.loops import ClosedLoopModel, PlacoClosure

FINGERS = ("index", "middle", "thumb")


@pytest.fixture(scope="module", params=FINGERS)
def setup(request):
    name = request.param
    exo = eh.exo.maestro_module(eh.Hand.default().finger(name))
    clm = ClosedLoopModel.from_urdf(assets.urdf_path(f"{name}_exo"))
    return name, exo, clm


def _random_exo_configurations(exo, clm, rng, n):
    """Exo angles drawn uniformly inside the URDF's exo joint limits, kept where the module
    works: every loop closes, the finger is inside its limits and every transmission angle is
    in [30°, 150°]. (At a toggle — μ near 0° or 180° — the two assemblies of a loop meet, and any
    numerical closure started off the solution may legitimately land on the other one.)
    """
    model = clm.model
    idx = [model.idx_qs[model.getJointId(j)] for j in exo.joint_names]
    lo, hi = model.lowerPositionLimit[idx], model.upperPositionLimit[idx]
    kept = []
    while len(kept) < n:
        qe = rng.uniform(lo, hi)
        try:
            state = exo.state(qe)
        except eh.AssemblyError:
            continue
        mu = np.degrees(state.transmission)
        if exo.finger.within_limits(state.qf) and np.all((mu >= 30.0) & (mu <= 150.0)):
            kept.append(qe)
    return np.array(kept)


def _perturbed_start(exo, clm, values, rng):
    """The closed-form solution with every passive joint moved (±0.05 rad, ±2 mm)."""
    q0 = clm.configuration(values)
    for name in clm.joint_names:
        if name in exo.joint_names:
            continue
        scale = 0.002 if name.endswith("_slide") else 0.05
        q0[clm.joint_names.index(name)] += rng.uniform(-scale, scale)
    return q0


def test_loops_are_found_and_classified(setup):
    name, exo, clm = setup
    assert [lp.name for lp in clm.loops] == sorted(f"{name}_{loop}" for loop in exo.loops)
    planar = {lp.name: lp.planar for lp in clm.loops}
    rail, *quads = exo.loops  # the rail loop is spatial, the four-bars planar
    assert planar == {f"{name}_{rail}": False, **{f"{name}_{q}": True for q in quads}}
    assert all(cm.type == pin.ContactType.CONTACT_3D for cm in clm.constraint_models)


def test_closing_residual_at_closed_form_solution(setup, rng):
    _, exo, clm = setup
    qe = _random_exo_configurations(exo, clm, rng, 1000)
    values = exo.urdf_configuration(qe)
    worst = 0.0
    for i in range(qe.shape[0]):
        q = clm.configuration({k: v[i] for k, v in values.items()})
        worst = max(worst, float(np.max(np.abs(clm.residual(q)))))
    assert worst < 1e-9


def test_pinocchio_closure_equals_closed_form(setup, rng):
    """With the exo joints held, Gauss–Newton on the URDF's constraints lands on the closed form."""
    _, exo, clm = setup
    qe = _random_exo_configurations(exo, clm, rng, 1000)
    values = exo.urdf_configuration(qe)
    worst, iterations = 0.0, []
    for i in range(qe.shape[0]):
        vi = {k: v[i] for k, v in values.items()}
        q0 = _perturbed_start(exo, clm, vi, rng)
        res = clm.close(q0, fixed=exo.joint_names)  # the brace is a fixed joint of the URDF
        assert res.converged, (i, res)
        back = exo.finger_angles_from_urdf(clm.values(res.q))
        worst = max(worst, float(np.max(np.abs(back - exo.finger_angles(qe[i])))))
        iterations.append(res.iterations)
    assert worst < 1e-9
    assert max(iterations) <= 10


def test_placo_closure_equals_closed_form(setup, rng):
    _, exo, clm = setup
    closure = PlacoClosure(assets.urdf_path(f"{setup[0]}_exo"), fixed=exo.joint_names)
    qe = _random_exo_configurations(exo, clm, rng, 1000)
    values = exo.urdf_configuration(qe)
    worst = 0.0
    for i in range(qe.shape[0]):
        vi = {k: v[i] for k, v in values.items()}
        res = closure.close(clm.values(_perturbed_start(exo, clm, vi, rng)))
        assert res.converged, (i, res)
        closed = clm.values(res.q)
        for j in exo.joint_names:
            assert closed[j] == vi[j]  # the actuated joints were held exactly
        back = exo.finger_angles_from_urdf(closed)
        worst = max(worst, float(np.max(np.abs(back - exo.finger_angles(qe[i])))))
    assert worst < 1e-8


def test_constraint_jacobian_matches_finite_differences(setup, rng):
    _, exo, clm = setup
    qe = _random_exo_configurations(exo, clm, rng, 20)
    values = exo.urdf_configuration(qe)
    h = 1e-6
    for i in range(20):
        q = _perturbed_start(exo, clm, {k: v[i] for k, v in values.items()}, rng)  # off manifold
        J = clm.jacobian(q)
        fd = np.stack([(clm.residual(q + h * e) - clm.residual(q - h * e)) / (2 * h)
                       for e in np.eye(q.size)], axis=1)
        assert np.max(np.abs(J - fd)) <= 1e-6 * np.max(np.abs(J))


def test_pinocchio_constraint_jacobian_is_ours_with_opposite_sign_on_the_manifold(setup):
    """REFERENCE §2's trap, pinned down: on the manifold Pinocchio's CONTACT_3D Jacobian is −J."""
    _, exo, clm = setup
    qf = np.radians([5, 30, 0, 40, 20] if exo.finger.nq == 5 else [5, 30, 40, 20])
    q = clm.configuration(exo.urdf_configuration(exo.exo_angles(qf)))
    model = clm.model
    data = model.createData()
    pin.computeJointJacobians(model, data, q)
    pin.framesForwardKinematics(model, data, q)
    ours = clm.jacobian(q)
    row = 0
    for loop, cm in zip(clm.loops, clm.constraint_models, strict=True):
        theirs = pin.getConstraintJacobian(model, data, cm, cm.createData())[list(loop.rows)]
        np.testing.assert_allclose(theirs, -ours[row:row + len(loop.rows)], atol=1e-12)
        row += len(loop.rows)


def test_bad_inputs(setup, tmp_path):
    _, exo, clm = setup
    with pytest.raises(eh.InvalidInputError, match="unknown joint 'nope'"):
        clm.configuration({"nope": 0.0})
    with pytest.raises(eh.InvalidInputError, match=rf"q must have shape \({clm.model.nq},\)"):
        clm.residual(np.zeros(3))
    with pytest.raises(eh.InvalidInputError, match="every joint is fixed"):
        clm.close(pin.neutral(clm.model), fixed=clm.joint_names)
    with pytest.raises(eh.ModelError, match="no closing_<loop>_1"):
        ClosedLoopModel.from_urdf(assets.urdf_path("index"))
