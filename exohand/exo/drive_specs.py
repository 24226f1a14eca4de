"""The Maestro's drive data per exo joint, and each motor's reach.

Spring stiffness, joint pulley radius and backlash per joint kind, the motor pulley and the
motor range: the numbers :mod:`exohand.exo.drives` builds its drives from and
:mod:`exohand.exo.rom` scores a geometry fit with (a motor's reach at zero torque).

Sources: [R] REFERENCE §3 (the Maestro group's code: index MCP and PIP springs and pulleys,
motor range, backlash offsets), [E] our estimates for the joints it gives no numbers for.
"""

from __future__ import annotations

import math

from ..errors import InvalidInputError

__all__ = ["MOTOR_LIMITS", "R_M", "SPECS", "reach"]

MOTOR_LIMITS = (-math.pi / 6, math.pi / 5)  # [R] gearbox output [rad]


R_M = 0.01383  # [R] motor pulley radius [m]


# (spring stiffness k [N/m], joint pulley r_j [m], backlash c_r = −c_l [rad], source) per
# joint kind. The index MCP and PIP are the Maestro's [R]; the rest are [E]: ab/ad and the
# thumb's CMC joints take the MCP drive, DIP and IP the PIP drive with a smaller pulley.
SPECS = {
    ("index", "mcp_abad"): (1689.0, 0.0125, 0.005, "E: the index MCP drive"),
    ("index", "mcp"): (1689.0, 0.0125, 0.005, "R: Maestro index MCP"),
    ("index", "pip"): (1407.5, 0.0117, 0.035, "R: Maestro index PIP"),
    ("index", "dip"): (1407.5, 0.0100, 0.035, "E: the PIP drive, 10 mm pulley"),
    ("middle", "mcp_abad"): (1689.0, 0.0125, 0.010, "E: the index MCP drive"),
    ("middle", "mcp"): (1689.0, 0.0125, 0.010, "R springs, R backlash (middle MCP 0.010)"),
    ("middle", "pip"): (1407.5, 0.0117, 0.020, "R springs, R backlash (middle PIP 0.020)"),
    ("middle", "dip"): (1407.5, 0.0100, 0.020, "E: the PIP drive, 10 mm pulley"),
    ("thumb", "cmc_abad"): (1689.0, 0.0125, 0.015, "E springs; R backlash (thumb 0.015-0.045)"),
    ("thumb", "cmc"): (1689.0, 0.0125, 0.015, "E springs; R backlash (thumb 0.015-0.045)"),
    ("thumb", "mcp"): (1689.0, 0.0125, 0.030, "E springs; R backlash (thumb 0.015-0.045)"),
    ("thumb", "ip"): (1407.5, 0.0100, 0.045, "E springs; R backlash (thumb 0.015-0.045)"),
}


def reach(module) -> dict[str, float]:
    """Joint travel [rad] each exo joint's motor covers at zero torque: α·(motor range).

    A module whose exo joint must travel farther than this over its ROM cannot be driven
    through all of it without the springs carrying torque (see
    :func:`exohand.exo.rom.fit_geometry`).
    """
    finger = module.finger.name
    span = MOTOR_LIMITS[1] - MOTOR_LIMITS[0]
    out = {}
    for joint in module.joint_names:
        key = (finger, joint.removeprefix(f"{finger}_exo_"))
        if key not in SPECS:
            raise InvalidInputError(f"no drive data for exo joint {joint!r}")
        out[joint] = R_M / SPECS[key][1] * span
    return out
