"""One error hierarchy for exohand.

Every error derives from :class:`ExohandError`. Errors caused by the caller's input also derive
from :class:`ValueError`, so ``except ValueError`` keeps working for code that does not know
exohand; :class:`InvalidInputError` is a :class:`TypeError` too (it also reports ``None`` or an
object of the wrong type where a hand, a model or a contact is expected), so ``except
TypeError`` catches those as Python's own checks would. Messages name the argument, the value
and what was allowed.
"""

from __future__ import annotations

__all__ = [
    "ActuatorLimitError",
    "AssemblyError",
    "ExohandError",
    "InvalidInputError",
    "JointLimitError",
    "ModelError",
    "SingularityError",
    "UnreachableTargetError",
]


class ExohandError(Exception):
    """Base class of every error exohand raises."""


class InvalidInputError(ExohandError, ValueError, TypeError):
    """NaN/inf, a wrong shape, a wrong type or an unknown name (finger, joint, frame, model).

    Also a :class:`TypeError`: ``None`` or a wrong object where a hand, a model, a contact or a
    plan is expected is reported with the type that was expected.
    """


class JointLimitError(ExohandError, ValueError):
    """A joint angle lies outside its range (raised only where strict checking was asked for).

    Parameters
    ----------
    joint : str
        Joint name.
    value : float
        Offending angle [rad].
    lower, upper : float
        Allowed range [rad].
    """

    def __init__(self, joint: str, value: float, lower: float, upper: float):
        self.joint, self.value, self.lower, self.upper = joint, value, lower, upper
        super().__init__(
            f"joint '{joint}' = {value:.6g} rad ({_deg(value)}) is outside its range "
            f"[{lower:.6g}, {upper:.6g}] rad ([{_deg(lower)}, {_deg(upper)}])"
        )


class AssemblyError(ExohandError, ValueError):
    """A closed linkage cannot assemble at the requested angles; the message names the loop."""


class ActuatorLimitError(ExohandError, ValueError):
    """A requested exo torque needs a motor angle past the motor's limits (names the joint)."""


class UnreachableTargetError(ExohandError, ValueError):
    """An IK target lies outside the workspace (raised only with ``strict=True``).

    Parameters
    ----------
    message : str
        What was asked and how far off the best solution is.
    distance : float, optional
        Distance from the target position to the reachable fingertip positions (the
        workspace, joint limits on, orientation ignored) [m]; 0 when the position is reachable
        but not with the requested orientation.
    result : IKResult, optional
        The best weighted solution.
    """

    def __init__(self, message: str, *, distance: float | None = None, result=None):
        super().__init__(message)
        self.distance = distance
        self.result = result


class SingularityError(ExohandError):
    """A map would invert an ill-conditioned Jacobian; names the map and the condition number."""


class ModelError(ExohandError):
    """A URDF or Pinocchio model is malformed or lacks the joints and frames a model needs."""


def _deg(angle: float) -> str:
    return f"{angle * 57.29577951308232:.2f}°"
