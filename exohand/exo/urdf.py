"""Write the exo URDFs: a finger (or the hand) wearing its exo modules, each loop cut open.

The finger bodies come from :mod:`exohand.hand.urdf`; this module adds the exo links and
joints of :class:`exohand.exo.modules.ExoModule` and the closing frames
``closing_<finger>_<loop>_1`` / ``_2`` of each cut loop. A finger joint the module holds (its
``held``: the thumb's braced MCP ab/ad) is a ``fixed`` joint at the held angle, its origin
rotated by that angle about the joint's axis: no loop constrains that joint, so as a revolute
joint it would leave the closure with the exo joints held one DOF short of unique.
"""

from __future__ import annotations

import math
import re
from types import SimpleNamespace

from ..errors import ModelError
from ..hand.anthropometry import FingerGeometry
from ..hand.urdf import (  # the URDF writing helpers the finger and exo files share
    _EFFORT,
    _VELOCITY,
    _document,
    _f,
    _finger_body,
    _fixed_joint,
    _hand_body,
    _inertial,
    _inertial_box,
    _provenance,
    _v,
    _visual,
)
from .rom import exo_range

__all__ = ["exo_joint_limits", "exo_urdf", "hand_exo_urdf", "worn_hand_urdf"]

_EXO_DENSITY = 0.045  # [kg/m], a 4 mm x 4 mm aluminium bar


_EXO_MARGIN = math.radians(10.0)  # exo joint limits: the range over the covered ROM ± this


def exo_urdf(geometry: FingerGeometry, exo) -> str:
    """Return the URDF text of a finger (or the thumb) wearing its exo module, loops cut open.

    Each closed loop is cut into a tree; its two cut ends are the frames
    ``closing_<finger>_<loop>_1`` (on the exo side) and ``closing_<finger>_<loop>_2`` (on the
    finger side), which must coincide: in 3D for the spherical cut of the rail loop, in the
    plane of the loop (the closing frame's xy) for the four-bars. Exo joint zeros and signs are
    those of :class:`exohand.exo.ExoModule`, so URDF positions are exo angles, and the zero
    configuration is assembled. The joints the module holds (``exo.held``: the thumb's brace)
    are ``fixed`` at their held angles.

    Parameters
    ----------
    geometry : FingerGeometry
        The finger (index, middle or thumb).
    exo : ExoModule
        The module on that finger (same dimensions).
    """
    lines = _finger_body(geometry, fixed=exo.held) + _module_body(geometry, exo)
    return _document(f"{geometry.name}_exo", _provenance([geometry]) + " Exo module: exohand.exo.",
                     "\n".join(lines))


def hand_exo_urdf(geometries: dict[str, FingerGeometry], exos: dict) -> str:
    """Return the URDF text of the hand with a module on each finger of ``exos``, as one tree.

    Every loop is cut at ``closing_<finger>_<loop>_1/_2``; finger joints keep their
    ``hand.urdf`` names, and the ones a module holds (the thumb's brace) are ``fixed``.
    """
    geos = list(geometries.values())
    lines = _hand_body(geometries, fixed={k: v for e in exos.values() for k, v in e.held.items()})
    for name, exo in exos.items():
        lines += _module_body(geometries[name], exo)
    return _document(f"hand_exo_{geos[0].side}", _provenance(geos) + " Exo modules: exohand.exo.",
                     "\n".join(lines))


def worn_hand_urdf(hand_exo) -> str:
    """Return the URDF text of ``hand_exo``'s own hand wearing its modules, as one tree.

    The hand's URDF (``hand.urdf_text``: any size, either side) with each module's links,
    joints and closing frames hung from that hand's finger links, as :func:`hand_exo_urdf`
    hangs them: for the default hand the two agree. As-built modules contribute the full
    module they reduce (its exo joints all present, the passive ones following the loops).
    A joint a module holds (the thumb's brace, at ``hand_exo``'s brace) becomes ``fixed`` at
    its held angle; the as-built finger ab/ad, held by the wearer, stays revolute.

    Parameters
    ----------
    hand_exo : HandExo
        The exoskeleton and the hand it is worn on (an exohand hand, with a URDF).

    Raises
    ------
    ModelError
        If the hand has no URDF of its own (``Hand.from_model``).
    """
    hand = hand_exo.hand
    text = hand.urdf_text
    if text is None:
        raise ModelError("the hand has no URDF of its own (Hand.from_model): an exo URDF is "
                         "written only for exohand's hands")
    lines = []
    for name, module in hand_exo.modules.items():
        full = getattr(module, "reduced", None)
        module = module if full is None else full.full
        links = []
        for joint in hand.finger(name).joint_names:
            m = re.search(rf'<joint name="{re.escape(joint)}" type="revolute">.*?'
                          r'<child link="([^"]+)"/>', text, re.S)
            if m is None:
                raise ModelError(f"hand URDF: no revolute joint '{joint}' of '{name}'")
            links.append(SimpleNamespace(name=m.group(1)))
        geometry = SimpleNamespace(name=name, side=hand.side, links=tuple(links))
        lines += _module_body(geometry, module)
        for joint, angle in module.held.items():
            text = _freeze(text, joint, angle)
    return text.replace("</robot>", "\n".join(lines) + "\n</robot>")


def _freeze(text: str, joint: str, angle: float) -> str:
    """``text`` with the revolute ``joint`` replaced by a fixed joint at ``angle`` [rad]."""
    block = re.compile(rf'  <joint name="{re.escape(joint)}" type="revolute">\n(.*?)</joint>',
                       re.S)
    m = block.search(text)
    if m is None:
        raise ModelError(f"hand URDF: no revolute joint '{joint}' to brace")
    body = m.group(1)

    def attr(pattern: str) -> str:
        found = re.search(pattern, body)
        if found is None:
            raise ModelError(f"hand URDF: joint '{joint}' lacks {pattern!r}")
        return found.group(1)

    def floats(pattern: str) -> tuple[float, ...]:
        return tuple(float(x) for x in attr(pattern).split())

    lines = _fixed_joint(joint, attr(r'<parent link="([^"]+)"'), attr(r'<child link="([^"]+)"'),
                         floats(r'<origin xyz="([^"]+)"'), floats(r'<origin [^>]*rpy="([^"]+)"'),
                         floats(r'<axis xyz="([^"]+)"'), angle)
    return text[:m.start()] + "\n".join(lines) + text[m.end():]


def _module_body(geometry: FingerGeometry, exo) -> list[str]:
    """The exo links and joints of one module, hung from the finger's links."""
    f, k, layout = geometry.name, exo.loop_constants, exo.layout
    side = 1.0 if geometry.side == "right" else -1.0
    limits = exo_joint_limits(exo)
    names = exo.joint_names
    rail = layout.rail
    e_abad, e_flex = (names[i] for i in rail.exo)
    bx, by = rail.pivot
    lines = _exo_joint(e_flex, "revolute", f"{f}_base", f"{f}_exo_crank_base",
                       (bx, by, 0.0), (0.0, 0.0, k.psi0), (0.0, 0.0, 1.0), limits[e_flex])
    lines += _exo_link(f"{f}_exo_crank_base", 0.0)
    lines += _exo_joint(e_abad, "revolute", f"{f}_exo_crank_base", f"{f}_exo_crank",
                        (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, -side, 0.0), limits[e_abad])
    lines += _exo_link(f"{f}_exo_crank", rail.crank)
    lines += _closing(f"closing_{f}_{rail.loop}_1", f"{f}_exo_crank", (rail.crank, 0.0, 0.0))
    # The slide joint is zero where the slider sits with the finger straight, so that the
    # URDF's zero configuration is assembled (MuJoCo bakes the loops' gap at q = 0 in).
    s0 = k.slide0
    segment = geometry.links[rail.joints[1]].name  # the link that carries the rail
    lines += _exo_joint(f"{f}_exo_{rail.loop}_slide", "prismatic", segment, f"{f}_exo_slider",
                        (s0, -rail.offset, 0.0), (0.0, 0.0, 0.0), (1.0, 0.0, 0.0),
                        (rail.slide_range[0] - s0, rail.slide_range[1] - s0))
    lines += _exo_link(f"{f}_exo_slider", 0.0, box=True)
    lines += _closing(f"closing_{f}_{rail.loop}_2", f"{f}_exo_slider", (0.0, 0.0, 0.0))
    for quad, kq in zip(layout.quads, k.quads, strict=True):
        on_slider = quad.pivot is None
        parent = f"{f}_exo_slider" if on_slider else geometry.links[quad.joint - 1].name
        lines += _fourbar(f, quad.loop, parent, (0.0, 0.0) if on_slider else quad.pivot,
                          kq.zero, kq.sign, kq.coupler_zero, quad.links,
                          geometry.links[quad.joint].name, quad.attachment,
                          limits[names[quad.exo]], exo_joint=names[quad.exo])
    return lines


def _fourbar(f, loop, parent, pivot, zero, sign, coupler_zero, links, output_parent,
             attachment, limits, *, exo_joint: str) -> list[str]:
    """A four-bar cut at the coupler's far pin: exo input joint, coupler joint, closing frames."""
    a, b, c = links
    lines = _exo_joint(exo_joint, "revolute", parent, f"{f}_exo_{loop}_link",
                       (pivot[0], pivot[1], 0.0), (0.0, 0.0, zero), (0.0, 0.0, sign), limits)
    lines += _exo_link(f"{f}_exo_{loop}_link", a)
    lines += _exo_joint(f"{f}_exo_{loop}_coupler", "revolute", f"{f}_exo_{loop}_link",
                        f"{f}_exo_{loop}_coupler", (a, 0.0, 0.0), (0.0, 0.0, coupler_zero),
                        (0.0, 0.0, 1.0), (-math.pi, math.pi))
    lines += _exo_link(f"{f}_exo_{loop}_coupler", b)
    lines += _closing(f"closing_{f}_{loop}_1", f"{f}_exo_{loop}_coupler", (b, 0.0, 0.0))
    lines += _closing(f"closing_{f}_{loop}_2", output_parent,
                      (c * math.cos(attachment), c * math.sin(attachment), 0.0))
    return lines


def exo_joint_limits(exo) -> dict[str, tuple[float, float]]:
    """Exo joint ranges [rad]: what the covered ROM needs, widened by a 10° margin, by name.

    The URDFs and the actuators' rest angles (:mod:`exohand.exo.drives`) use these ranges.
    """
    # Rounded to 1e-12 rad: the range comes from numpy's vectorised sin/cos/arctan2, whose
    # last bit differs between CPUs (AVX2 vs AVX-512 code paths, measured on middle_exo), and
    # the URDFs are compared byte for byte with their regeneration.
    return {name: (round(lo - _EXO_MARGIN, 12), round(hi + _EXO_MARGIN, 12))
            for name, (lo, hi) in exo_range(exo).items()}


def _exo_joint(name, kind, parent, child, xyz, rpy, axis, limits) -> list[str]:
    effort, velocity = (20.0, 0.5) if kind == "prismatic" else (_EFFORT, _VELOCITY)
    return [
        f'  <joint name="{name}" type="{kind}">',
        f'    <parent link="{parent}"/>',
        f'    <child link="{child}"/>',
        f'    <origin xyz="{_v(xyz)}" rpy="{_v(rpy)}"/>',
        f'    <axis xyz="{_v(axis)}"/>',
        f'    <limit lower="{_f(limits[0])}" upper="{_f(limits[1])}" '
        f'effort="{_f(effort)}" velocity="{_f(velocity)}"/>',
        "  </joint>",
    ]


def _exo_link(name: str, length: float, *, box: bool = False) -> list[str]:
    """An exo bar of ``length`` along +x (a pin sphere when 0), or the slider block."""
    if box:
        m, size = 0.005, (0.012, 0.006, 0.010)
        return [f'  <link name="{name}">', _inertial_box(m, (0, 0, 0), size),
                _visual(f'<box size="{_v(size)}"/>', (0, 0, 0), (0, 0, 0), "exo"), "  </link>"]
    if length == 0.0:
        m, r = 0.001, 0.003
        inertia = 0.4 * m * r * r
        return [f'  <link name="{name}">', _inertial(m, (0, 0, 0), (inertia,) * 3),
                _visual(f'<sphere radius="{_f(r)}"/>', (0, 0, 0), (0, 0, 0), "exo"), "  </link>"]
    m = _EXO_DENSITY * length
    return [
        f'  <link name="{name}">',
        _inertial(m, (length / 2, 0, 0), (m * 1e-6, m * length**2 / 12, m * length**2 / 12)),
        _visual(f'<cylinder radius="0.0015" length="{_f(length)}"/>', (length / 2, 0, 0),
                (0.0, math.pi / 2, 0.0), "exo"),
        _visual('<sphere radius="0.0025"/>', (0, 0, 0), (0, 0, 0), "exo"),
        "  </link>",
    ]


def _closing(name: str, parent: str, xyz) -> list[str]:
    return [
        f'  <joint name="{name}_joint" type="fixed">',
        f'    <parent link="{parent}"/>',
        f'    <child link="{name}"/>',
        f'    <origin xyz="{_v(xyz)}" rpy="0 0 0"/>',
        "  </joint>",
        f'  <link name="{name}"/>',
    ]
