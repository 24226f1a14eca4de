"""The controllers and what they know: nominal models, the seed's controllers, calibration.

:mod:`.nominal` holds the controllers' nominal models (never the plant); :mod:`.controllers` the
seed's PI, PI + backlash inverse, linear map, model-based position and fingertip force
controllers and the fingertip impedance; :mod:`.calibration` identifies offsets and lengths from
logged runs; :mod:`.drive_calibration` the SEA drives' spring rates and dead-band edges from a
logged grasp; :mod:`.holding` the free-space holding map (motor zeros + passive torque).
"""

from . import calibration, controllers, drive_calibration, holding, nominal
from .controllers import (
    MOTOR_LIMITS,
    ExoFeedback,
    ExoFeedbackBacklash,
    ExoMaps,
    FingertipForce,
    FingertipImpedance,
    FingertipPosition,
    LinearFingerFeedback,
    ModelBased,
    MotorLimits,
    planar_projection,
    project_planar_ik,
)
from .nominal import ModelSet, nominal_models

__all__ = ["MOTOR_LIMITS", "ExoFeedback", "ExoFeedbackBacklash", "ExoMaps", "FingertipForce",
           "FingertipImpedance", "FingertipPosition", "LinearFingerFeedback", "ModelBased",
           "ModelSet", "MotorLimits", "calibration", "controllers", "drive_calibration", "holding",
           "nominal",
           "nominal_models", "planar_projection", "project_planar_ik"]
