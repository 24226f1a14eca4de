"""Write URDFs from the geometry objects of :mod:`exohand.hand.anthropometry`.

The committed files in ``urdf/`` are exactly what :func:`write_urdfs` produces for the default
hand (a test regenerates and compares them), so a number lives in one place only: the geometry.
URDF has no capsule geometry, so segments are cylinders with spheres at the joints; only
``revolute`` (with limits) and ``fixed`` joints are written; a finger joint an exo module braces
(the thumb's MCP ab/ad) is ``fixed`` at the brace in the exo URDFs and revolute in the bare hand's.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ..errors import InvalidInputError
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


def _hand_body(geometries: dict[str, FingerGeometry], *,
               fixed: Mapping[str, float] | None = None) -> list[str]:
    """The palm and every finger at its base pose (``fixed``: as in :func:`_finger_body`)."""
    geos = list(geometries.values())
    fixed = dict(fixed or {})
    unknown = set(fixed) - {j.name for g in geos for j in g.joints}
    if unknown:
        raise InvalidInputError(f"fixed joints {sorted(unknown)} are not joints of the hand")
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
        names = {j.name for j in g.joints}
        lines += _finger_body(g, fixed={k: v for k, v in fixed.items() if k in names})
    return lines


def _finger_body(g: FingerGeometry, *, fixed: Mapping[str, float] | None = None) -> list[str]:
    """The finger's links and joints; joints named in ``fixed`` become ``fixed`` at that angle.

    ``fixed`` maps a joint name to the angle [rad] an exo module braces it at (the thumb's MCP
    ab/ad): the exo URDFs write that joint as ``_fixed_joint``, the bare-hand URDFs keep it
    revolute.
    """
    fixed = dict(fixed or {})
    unknown = set(fixed) - {j.name for j in g.joints}
    if unknown:
        raise InvalidInputError(f"fixed joints {sorted(unknown)} are not joints of '{g.name}'")
    first = g.links[0]
    lines = [
        f'  <link name="{g.name}_base">',
        _visual(f'<sphere radius="{_f(first.radius * 1.05)}"/>', (0, 0, 0), (0, 0, 0), "skin"),
        "  </link>",
    ]
    parent = f"{g.name}_base"
    for joint, link in zip(g.joints, g.links, strict=True):
        if joint.name in fixed:  # braced by an exo module: frozen at that angle
            lines += _fixed_joint(joint.name, parent, link.name, joint.origin, (0.0, 0.0, 0.0),
                                  joint.axis, fixed[joint.name])
        else:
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
    for site, xyz in g.pulp_positions.items():  # the pulp's other contact sites
        lines += [
            f'  <joint name="{g.name}_{site}_joint" type="fixed">',
            f'    <parent link="{parent}"/>',
            f'    <child link="{g.name}_{site}"/>',
            f'    <origin xyz="{_v(xyz)}" rpy="0 0 0"/>',
            "  </joint>",
            f'  <link name="{g.name}_{site}"/>',
        ]
    if g.side_position is not None:  # the lateral pinch's contact site (the radial side)
        lines += [
            f'  <joint name="{g.name}_side_joint" type="fixed">',
            f'    <parent link="{parent}"/>',
            f'    <child link="{g.name}_side"/>',
            f'    <origin xyz="{_v(g.side_position)}" rpy="0 0 0"/>',
            "  </joint>",
            f'  <link name="{g.name}_side"/>',
        ]
    return lines


def _fixed_joint(name: str, parent: str, child: str, xyz, rpy, axis, angle: float) -> list[str]:
    """A revolute joint frozen at ``angle``: a ``fixed`` joint whose origin carries the rotation.

    The fixed joint's origin is the revolute joint's origin (``xyz``, ``rpy``) followed by the
    rotation of ``angle`` [rad] about its ``axis`` (in the joint frame), so the child link sits
    where the revolute joint put it at that angle. For an origin without rotation and an axis
    along a coordinate axis (every exohand finger joint) the rotation is written exactly
    (roll, pitch or yaw = ±angle); otherwise as the roll-pitch-yaw of the composed rotation.
    """
    angle = float(angle)
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    hits = np.flatnonzero(a != 0.0)
    if not any(rpy) and hits.size == 1:
        out = [0.0, 0.0, 0.0]
        out[int(hits[0])] = angle * float(np.sign(a[hits[0]]))
        out_rpy = tuple(out)
    else:
        k = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
        rot = np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * (k @ k)
        out_rpy = _rpy(_rotation(rpy) @ rot)
    return [
        f"  <!-- {name}: braced at {_f(angle)} rad by the exo module (a revolute joint about "
        f"{_v(axis)} frozen there) -->",
        f'  <joint name="{name}" type="fixed">',
        f'    <parent link="{parent}"/>',
        f'    <child link="{child}"/>',
        f'    <origin xyz="{_v(xyz)}" rpy="{_v(out_rpy)}"/>',
        "  </joint>",
    ]


def _rotation(rpy) -> np.ndarray:
    """URDF's R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = (float(v) for v in rpy)
    cr, sr, cp, sp, cy, sy = (math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y),
                              math.sin(y))
    return (np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
            @ np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
            @ np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]]))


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
