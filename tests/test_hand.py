import numpy as np
import pytest

import exohand as eh


def test_default_hand_equals_generated_from_dimensions(hand, rng):
    generated = eh.Hand.from_dimensions(hand_length=0.19, hand_breadth=0.085)
    assert generated.finger_names == hand.finger_names == ("index", "middle", "thumb")
    for name in hand.finger_names:
        a, b = hand.finger(name), generated.finger(name)
        q = a.random_configurations(50, rng=rng)
        np.testing.assert_array_equal(a.fingertip(q), b.fingertip(q))
        np.testing.assert_array_equal(a.T_hand_base, b.T_hand_base)


def test_dimensions_scale_segments():
    small = eh.Hand.from_dimensions(hand_length=0.16, hand_breadth=0.075)
    np.testing.assert_allclose(small.finger("index").segment_lengths,
                               np.array([0.245, 0.143, 0.097]) * 0.16, atol=1e-15)
    np.testing.assert_allclose(small.finger("thumb").segment_lengths,
                               np.array([0.251, 0.196, 0.158]) * 0.16, atol=1e-15)


def test_a_hand_of_some_fingers_has_the_same_fingers(rng):
    """fingers=: the named fingers as the whole hand builds them, the others absent."""
    whole = eh.Hand.from_dimensions(hand_length=0.175)
    index = eh.Hand.from_dimensions(hand_length=0.175, fingers=("index",))
    assert index.finger_names == ("index",) and index.urdf_text is None
    a, b = whole.finger("index"), index.finger("index")
    q = a.random_configurations(50, rng=rng)
    np.testing.assert_array_equal(a.fingertip(q), b.fingertip(q))
    np.testing.assert_array_equal(a.T_hand_base, b.T_hand_base)
    with pytest.raises(eh.InvalidInputError, match="unknown finger 'ring'"):
        eh.Hand.from_dimensions(fingers=("ring",))
    with pytest.raises(eh.InvalidInputError, match="at least one finger"):
        eh.Hand.from_dimensions(fingers=())


def test_left_hand_places_thumb_on_the_other_side():
    right, left = eh.Hand.default(), eh.Hand.from_dimensions(side="left")
    assert left.side == "left" and right.side == "right"
    zr = right.finger("thumb").T_hand_base[2, 3]
    zl = left.finger("thumb").T_hand_base[2, 3]
    assert zr > 0 and zl == -zr


def test_thumb_flexion_opposes_towards_the_fingers(hand):
    """Flexing the thumb moves its tip palmar and ulnar, towards the index fingertip."""
    thumb = np.zeros(5)
    flexed = np.radians([0.0, 20.0, 0.0, 40.0, 40.0])
    p0 = hand.fingertip_in_hand("thumb", thumb)
    p1 = hand.fingertip_in_hand("thumb", flexed)
    assert p1[1] > p0[1] and p1[2] < p0[2]


def test_unknown_finger_raises(hand):
    with pytest.raises(eh.InvalidInputError,
                       match=r"unknown finger 'ring'; expected one of: index, middle, thumb"):
        hand.finger("ring")


def test_bad_dimensions_raise():
    with pytest.raises(eh.InvalidInputError,
                       match=r"hand_length = 1.9 m is outside the anthropometric range"):
        eh.Hand.from_dimensions(hand_length=1.9)
    with pytest.raises(eh.InvalidInputError, match="hand_breadth = nan m"):
        eh.Hand.from_dimensions(hand_breadth=float("nan"))
    with pytest.raises(eh.InvalidInputError, match="unknown side 'up'"):
        eh.Hand.from_dimensions(side="up")


def test_hand_frame_jacobians_equal_pinocchio_on_hand_urdf(hand, rng):
    """Hand-frame fingertip and pad Jacobians against Pinocchio's frame Jacobians of hand.urdf."""
    import pinocchio as pin

    from exohand import assets

    model = pin.buildModelFromUrdf(str(assets.urdf_path("hand")))
    data = model.createData()
    for _ in range(20):
        q_all = rng.uniform(model.lowerPositionLimit, model.upperPositionLimit)
        q, start = {}, 0
        for name in hand.finger_names:
            q[name] = q_all[start:start + hand.finger(name).nq]
            start += hand.finger(name).nq
        pin.computeJointJacobians(model, data, q_all)
        pin.framesForwardKinematics(model, data, q_all)
        for point in ("tip", "pad"):
            blocks = hand.jacobians(q, point=point)
            stacked = hand.stacked_jacobian(q, point=point)
            tips = hand.fingertips_in_hand(q, point=point)
            for r, name in enumerate(hand.finger_names):
                fid = model.getFrameId(f"{name}_{point}")
                J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
                cols = [model.idx_vs[model.getJointId(j)] for j in hand.finger(name).joint_names]
                np.testing.assert_allclose(blocks[name], J[:, cols], atol=1e-15)
                np.testing.assert_allclose(stacked[3 * r:3 * r + 3, cols], J[:, cols], atol=1e-15)
                np.testing.assert_allclose(tips[name], data.oMf[fid].translation, atol=1e-15)
            assert np.count_nonzero(stacked) == sum(np.count_nonzero(b) for b in blocks.values())


def test_hand_frame_torques_and_forces_round_trip(hand, rng):
    q = {name: hand.finger(name).random_configurations(1, rng=rng)[0]
         for name in hand.finger_names}
    forces = {name: rng.normal(size=3) for name in q}
    tau = hand.joint_torques(q, forces, point="pad")
    for name in q:
        J = hand.jacobians(q, point="pad")[name]
        np.testing.assert_allclose(tau[name], J.T @ forces[name], atol=1e-15)
    back = hand.fingertip_forces(q, tau, point="pad")
    for name in q:
        np.testing.assert_allclose(back[name], forces[name], atol=1e-9)
    with pytest.raises(eh.InvalidInputError, match="forces must have the fingers of q"):
        hand.joint_torques(q, {"index": np.zeros(3)})
    with pytest.raises(eh.InvalidInputError, match="unknown point 'nail'"):
        hand.fingertips_in_hand(q, point="nail")


def test_pad_lies_on_the_palmar_skin_of_the_distal_phalanx(hand):
    from exohand.hand.anthropometry import hand_geometry

    for name, g in hand_geometry().items():
        finger = hand.finger(name)
        q = np.zeros(finger.nq)
        pad, tip = finger.fingertip(q, point="pad"), finger.fingertip(q)
        distal = g.links[-1]
        np.testing.assert_allclose(pad, tip + [-(1 - 0.6) * distal.length, distal.radius, 0.0],
                                   atol=1e-15)
        assert finger.pad_frame == f"{name}_pad"
