"""Write URDFs from the geometry objects of :mod:`exohand.hand.anthropometry`.

The committed files in ``urdf/`` are exactly what :func:`write_urdfs` produces for the default
hand (a test regenerates and compares them), so a number lives in one place only: the geometry.
URDF has no capsule geometry, so segments are cylinders with spheres at the joints; only
``revolute`` (with limits) and ``fixed`` joints are written.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .anthropometry import (
    FingerGeometry,
    LinkSpec,
)

__all__ = ["finger_urdf", "hand_urdf"]


_EFFORT = 5.0  # [N·m], above the largest human MCP flexion torque
_VELOCITY = 20.0  # [rad/s], above human finger speeds
_EXO = "0.35 0.45 0.60 1"
_SKIN = "0.93 0.76 0.65 1"
_NAIL = "0.80 0.55 0.50 1"
_PALM = "0.85 0.68 0.58 1"


def finger_urdf(geometry: FingerGeometry) -> str:
    """Return the URDF text of one finger, rooted at its ``<finger>_base`` link.

    Parameters
    ----------
    geometry : FingerGeometry
        The finger (index, middle or thumb).

    Returns
    -------
    str
        The URDF document.
    """
    body = "\n".join(_finger_body(geometry))
    return _document(geometry.name, _provenance([geometry]), body)


def hand_urdf(geometries: dict[str, FingerGeometry]) -> str:
    """Return the URDF text of a hand holding the given fingers at their anatomical positions.

    The root link is ``hand`` (x distal, y palmar, z radial); each finger hangs from a fixed
    joint ``<finger>_base_joint`` at its MCP (or CMC) centre.
    """
    geos = list(geometries.values())
    return _document(f"hand_{geos[0].side}", _provenance(geos),
                     "\n".join(_hand_body(geometries)))


def _hand_body(geometries: dict[str, FingerGeometry]) -> list[str]:
    """The palm and every finger at its base pose."""
    geos = list(geometries.values())
    length = max(g.base_position[0] for g in geos if g.name != "thumb")
    breadth = 2.0 * max(abs(g.base_position[2]) for g in geos if g.name != "thumb") + 0.02
    thickness = 0.3 * breadth
    lines = [
        '  <link name="hand">',
        _inertial_box(0.4, (length / 2, 0.0, 0.0), (length, thickness, breadth)),
        _visual(
            f'<box size="{_f(length)} {_f(thickness)} {_f(breadth)}"/>',
            (length / 2, 0.0, 0.0), (0.0, 0.0, 0.0), "palm"),
        "  </link>",
    ]
    for g in geos:
        rpy = _rpy(np.array(g.base_rotation))
        lines += [
            f'  <joint name="{g.name}_base_joint" type="fixed">',
            '    <parent link="hand"/>',
            f'    <child link="{g.name}_base"/>',
            f'    <origin xyz="{_v(g.base_position)}" rpy="{_v(rpy)}"/>',
            "  </joint>",
        ]
        lines += _finger_body(g)
    return lines


























def _finger_body(g: FingerGeometry) -> list[str]:
    first = g.links[0]
    lines = [
        f'  <link name="{g.name}_base">',
        _visual(f'<sphere radius="{_f(first.radius * 1.05)}"/>', (0, 0, 0), (0, 0, 0), "skin"),
        "  </link>",
    ]
    parent = f"{g.name}_base"
    for joint, link in zip(g.joints, g.links, strict=True):
        lines += [
            f'  <joint name="{joint.name}" type="revolute">',
            f'    <parent link="{parent}"/>',
            f'    <child link="{link.name}"/>',
            f'    <origin xyz="{_v(joint.origin)}" rpy="0 0 0"/>',
            f'    <axis xyz="{_v(joint.axis)}"/>',
            f'    <limit lower="{_f(joint.lower)}" upper="{_f(joint.upper)}" '
            f'effort="{_f(_EFFORT)}" velocity="{_f(_VELOCITY)}"/>',
            "  </joint>",
        ]
        lines += _segment(link, nail=link is g.links[-1])
        parent = link.name
    lines += [
        f'  <joint name="{g.name}_tip_joint" type="fixed">',
        f'    <parent link="{parent}"/>',
        f'    <child link="{g.name}_tip"/>',
        f'    <origin xyz="{_v((g.tip_length, 0.0, 0.0))}" rpy="0 0 0"/>',
        "  </joint>",
        f'  <link name="{g.name}_tip"/>',
        f'  <joint name="{g.name}_pad_joint" type="fixed">',
        f'    <parent link="{parent}"/>',
        f'    <child link="{g.name}_pad"/>',
        f'    <origin xyz="{_v(g.pad_position)}" rpy="0 0 0"/>',
        "  </joint>",
        f'  <link name="{g.name}_pad"/>',
    ]
    return lines


def _segment(link: LinkSpec, *, nail: bool) -> list[str]:
    """A phalanx: a cylinder along +x with a sphere at its distal end; a knuckle: a sphere."""
    r, length, m = link.radius, link.length, link.mass
    if length == 0.0:
        inertia = 0.4 * m * r**2
        return [
            f'  <link name="{link.name}">',
            _inertial(m, (0, 0, 0), (inertia, inertia, inertia)),
            "  </link>",
        ]
    ixx = 0.5 * m * r**2
    iyy = m * (3 * r**2 + length**2) / 12.0
    return [
        f'  <link name="{link.name}">',
        _inertial(m, (length / 2, 0, 0), (ixx, iyy, iyy)),
        _visual(f'<cylinder radius="{_f(r)}" length="{_f(length)}"/>',
                (length / 2, 0, 0), (0.0, math.pi / 2, 0.0), "nail" if nail else "skin"),
        _visual(f'<sphere radius="{_f(r)}"/>', (length, 0, 0), (0, 0, 0), "skin"),
        "  </link>",
    ]


def _inertial(mass: float, com, diag) -> str:
    return (
        "    <inertial>\n"
        f'      <origin xyz="{_v(com)}" rpy="0 0 0"/>\n'
        f'      <mass value="{_f(mass)}"/>\n'
        f'      <inertia ixx="{_f(diag[0])}" ixy="0" ixz="0" iyy="{_f(diag[1])}" iyz="0" '
        f'izz="{_f(diag[2])}"/>\n'
        "    </inertial>"
    )


def _inertial_box(mass: float, com, size) -> str:
    x, y, z = size
    return _inertial(
        mass, com, (mass * (y * y + z * z) / 12, mass * (x * x + z * z) / 12,
                    mass * (x * x + y * y) / 12))


def _visual(geometry: str, xyz, rpy, material: str) -> str:
    """A ``<visual>`` and a ``<collision>`` of the same shape.

    Every link that is drawn also collides (MuJoCo imports collision geometry only, and the
    grasp planner checks finger–object and module–module contact on it).
    """
    rgba = {"skin": _SKIN, "nail": _NAIL, "palm": _PALM, "exo": _EXO}[material]
    origin = f'      <origin xyz="{_v(xyz)}" rpy="{_v(rpy)}"/>\n'
    return (
        "    <visual>\n"
        f"{origin}"
        f"      <geometry>{geometry}</geometry>\n"
        f'      <material name="{material}"><color rgba="{rgba}"/></material>\n'
        "    </visual>\n"
        "    <collision>\n"
        f"{origin}"
        f"      <geometry>{geometry}</geometry>\n"
        "    </collision>"
    )


def _document(robot: str, comment: str, body: str) -> str:
    return (
        '<?xml version="1.0"?>\n'
        f"<!-- {comment} -->\n"
        f'<robot name="{robot}">\n{body}\n</robot>\n'
    )


def _provenance(geos: list[FingerGeometry]) -> str:
    g = geos[0]
    return (
        f"Generated by exohand.hand.urdf ({g.side} hand; segment lengths "
        + ", ".join(f"{x.name} " + "/".join(f"{v * 1e3:.2f}" for v in x.segment_lengths)
                    for x in geos)
        + " mm). Do not edit: regenerate with the command exohand urdf, out folder urdf/."
    )


def _rpy(rot: np.ndarray) -> tuple[float, float, float]:
    """Roll-pitch-yaw (URDF: R = Rz(yaw) Ry(pitch) Rx(roll)) of a rotation matrix [rad]."""
    pitch = math.asin(max(-1.0, min(1.0, -rot[2, 0])))
    roll = math.atan2(rot[2, 1], rot[2, 2])
    yaw = math.atan2(rot[1, 0], rot[0, 0])
    return (roll, pitch, yaw)


def _f(x: float) -> str:
    """Shortest text that reads back as the same float (so regeneration is exact)."""
    x = float(x)
    if x == 0.0:
        return "0"
    return repr(x)


def _v(xs) -> str:
    return " ".join(_f(x) for x in xs)


def _write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path
