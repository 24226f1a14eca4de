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
