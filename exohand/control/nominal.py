"""What the controllers know: the nominal models of the testbed.

Controller-side, apart from any plant: the controllers, the calibration and the experiments hold
a :class:`ModelSet` and read a :class:`exohand.types.Measurement` (what every plant returns), and
never import a plant.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import NamedTuple

import numpy as np

from ..errors import InvalidInputError
from ..exo.modules import FingerExo, ReducedFingerExo
from ..exo.transmission import SEA
from ..hand.finger import Finger
from ..hand.hand import Hand

__all__ = ["BACKLASH", "SEA_REST_ANGLE", "ModelSet", "nominal_models", "pen_finger_and_exo"]

# Exo angles at which the SEA springs are relaxed with the motors at zero [rad] (our mounting
# choice): mid-range, so that the motors' −30°…+36° reach every exo angle the finger's ROM needs.
SEA_REST_ANGLE = (math.radians(15.0), math.radians(25.0))

# Backlash offsets (c_r, c_l) the controllers assume [rad], the lab's measured index values
# (REFERENCE §3).
BACKLASH = ((0.005, -0.005), (0.035, -0.035))


class ModelSet(NamedTuple):
    """What a controller knows: the nominal models, not the plant.

    Attributes
    ----------
    finger : Finger
        The reduced 2-DOF pen finger (MCP, PIP; tip at the end of the middle phalanx).
    exo : ReducedFingerExo
        The Maestro as built on the nominal finger.
    sea : tuple of SEA
        MCP and PIP actuators.
    backlash : tuple of tuple
        (c_r, c_l) per joint that the backlash inverse assumes [rad].
    exo_offset : tuple of float
        Known zero offsets of the exo joint sensors (reading − truth) [rad]: zero for the
        nominal models, estimated by :func:`exohand.control.calibration.calibrate`.
    finger_offset : tuple of float
        The same for the finger joint sensors [rad].
    mocap_frame : tuple of float
        Where the finger base frame sits in the frame fingertip targets are given in (motion
        capture): the MCP centre (x, y) [m] and the rotation [rad]; zero for the nominal models,
        estimated by :func:`exohand.control.calibration.calibrate_fingertip`.
    """

    finger: Finger
    exo: ReducedFingerExo
    sea: tuple[SEA, SEA]
    backlash: tuple[tuple[float, float], tuple[float, float]]
    exo_offset: tuple[float, float] = (0.0, 0.0)
    finger_offset: tuple[float, float] = (0.0, 0.0)
    mocap_frame: tuple[float, float, float] = (0.0, 0.0, 0.0)




def pen_finger_and_exo(hand: Hand, geometry=None, *, lengths: tuple[float, float] | None = None
                       ) -> tuple[Finger, ReducedFingerExo]:
    """The pen finger (ab/ad and DIP held, tip at ``index_distal``) and the Maestro as built.

    ``lengths`` replaces the index's proximal and middle phalanx lengths [m] (a calibrated
    finger; the distal one and everything else stay the hand's).
    """
    from .._validate import as_vector, instance

    instance(hand, Hand, "hand", "an exohand.Hand")
    if lengths is not None:
        lv = as_vector(lengths, 2, "lengths", "m")
        if not np.all((lv > 0.005) & (lv < 0.2)):
            raise InvalidInputError(f"lengths must be two phalanx lengths in (0.005, 0.2) [m], "
                                    f"got {lv.tolist()}")
    index = hand.finger("index") if lengths is None else _index_with_lengths(hand, lengths)
    pen = index.reduced(held={"index_mcp_abad": 0.0, "index_dip": 0.0}, tip="index_distal")
    full = FingerExo.maestro(index, geometry=geometry)
    exo = ReducedFingerExo(full, abad=0.0, dip_coupling=0.0, dip_offset=0.0)
    return pen, exo


def _index_with_lengths(hand: Hand, lengths: tuple[float, float]) -> Finger:
    """The hand's index finger with other proximal and middle phalanx lengths [m]."""
    from ..hand.anthropometry import finger_geometry
    from ..hand.urdf import finger_urdf

    index = hand.finger("index")
    l1, l2 = (float(v) for v in lengths)
    g = finger_geometry("index", side=hand.side)
    scale = float(index.segment_lengths[0]) / g.links[1].length  # the hand's own scale
    g = finger_geometry("index", hand_length=0.19 * scale, side=hand.side) if abs(
        scale - 1.0) > 1e-12 else g
    joints = list(g.joints)
    joints[2] = replace(joints[2], origin=(l1, 0.0, 0.0))
    joints[3] = replace(joints[3], origin=(l2, 0.0, 0.0))
    links = list(g.links)
    links[1], links[2] = replace(links[1], length=l1), replace(links[2], length=l2)
    g = replace(g, joints=tuple(joints), links=tuple(links))
    return Finger.from_urdf_string(finger_urdf(g), name="index",
                                   T_hand_base=index.T_hand_base)


def nominal_models(hand: Hand | None = None) -> ModelSet:
    """The controllers' models: default hand, fitted index module, Maestro SEAs."""
    finger, exo = pen_finger_and_exo(Hand.default() if hand is None else hand)
    rest = SEA_REST_ANGLE
    return ModelSet(finger, exo, (replace(SEA.maestro_mcp(), theta_j0=rest[0]),
                                  replace(SEA.maestro_pip(), theta_j0=rest[1])), BACKLASH)
