"""The human hand model: anthropometry, fingers (FK, Jacobian, Eq. 3 force), hand, and IK.

Pinocchio owns the kinematics; :mod:`.ik` solves one finger's redundant IK with its distal
flexion held (seed Eq. 10), :mod:`.hand_ik` several fingers at once with placo; :mod:`.urdf`
writes the finger and hand URDFs from :mod:`.anthropometry`; :mod:`.sites` names where a finger
touches (pad, tip, or the radial side).
"""

from . import anthropometry, hand_ik, ik, sites, urdf
from .finger import DEFAULT_MAX_CONDITION, Finger
from .hand import Hand
from .hand_ik import HandIK, HandIKResult
from .ik import IKResult

__all__ = ["DEFAULT_MAX_CONDITION", "Finger", "Hand", "HandIK", "HandIKResult", "IKResult",
           "anthropometry", "hand_ik", "ik", "sites", "urdf"]
