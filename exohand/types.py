"""Import-free data types that the models and the plants both use.

The plant stands in for hardware and imports no model code, and the controllers never import
a plant; what passes between them is plain data defined here: a sensor reading
(:class:`Measurement`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["Measurement"]


class Measurement(NamedTuple):
    """Sensor readings after one step (with the truth, for scoring only).

    Attributes
    ----------
    motor : ndarray, shape (2,)
        Motor encoders at the gearbox output [rad].
    exo, finger : ndarray, shape (2,)
        Exo and finger (MCP, PIP) joint sensors [rad].
    force : ndarray, shape (2,)
        Force sensor, x and y [N] (zero without contact).
    tip : ndarray, shape (2,)
        Motion capture of the pen tip, x and y [m]: in the finger base frame as far as the
        motion-capture plane lines up with the flexion plane (the plants' may not).
    true_motor, true_exo, true_finger : ndarray, shape (2,)
        The plant's angles [rad].
    true_tip : ndarray, shape (2,)
        The plant's pen tip, x and y in the finger base frame [m].
    true_force : ndarray, shape (2,)
        The force the pen tip exerts on the sensor [N].
    """

    motor: np.ndarray
    exo: np.ndarray
    finger: np.ndarray
    force: np.ndarray
    tip: np.ndarray
    true_motor: np.ndarray
    true_exo: np.ndarray
    true_finger: np.ndarray
    true_tip: np.ndarray
    true_force: np.ndarray
