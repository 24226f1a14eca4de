"""Collision checks of a planned grasp on the collision model of the hand it is planned for.

:class:`HandCollisions` builds a Pinocchio geometry model (hpp-fcl / coal shapes) from the hand
passed, never from a shipped file:

* an exohand hand (``Hand.default()``, ``Hand.from_dimensions(...)``, either side, any size):
  its own URDF text (``hand.urdf_text``), and with an exoskeleton that hand wearing the
  modules of the :class:`~exohand.HandExo` passed (:func:`exohand.exo.urdf.worn_hand_urdf`);
* a ``Hand.from_model`` hand: the collision model given to ``Hand.from_model(geometry=...)``,
  on the original robot model; without one, :attr:`HandCollisions.checked` is False, nothing
  is checked (every posture is clear) and a ``UserWarning`` says that no link collision was
  checked.

Which finger owns a geometry is read from the kinematic tree (the geometry's parent joint and
its ancestors against ``hand.finger(f).joint_names``) and, for exo links, from exohand's
``<finger>_exo_`` names; no finger name is hard-coded.
"""

from __future__ import annotations

import math
import re
import warnings

import numpy as np

from ..errors import InvalidInputError

__all__ = ["HandCollisions", "signed_gap", "urdf_configuration"]


class HandCollisions:
    """The hand's (and exo's) collision geometry with the object, checked by distance.

    Parameters
    ----------
    hand : Hand
        The hand planned for.
    obj : GraspObject
        The object (its ``collision_geometry()``).
    T : ndarray, shape (4, 4)
        The object's pose in the hand frame.
    fingers : tuple of str
        The fingers of the grasp (their distal links may press ``soft_tissue`` into the object).
    hand_exo : HandExo, optional
        The exoskeleton worn (its modules' links are checked too).
    soft_tissue : float
        How far a contacting distal link may press into the object [m].
    palm : bool
        The object rests on the palm (a palm-opposed grasp): the palm, too, may press
        ``soft_tissue`` into it.
    """

    def __init__(self, hand, obj, T, fingers, hand_exo=None, *, soft_tissue: float = 1e-3,
                 palm: bool = False):
        import pinocchio as pin

        self._pin, self._hand = pin, hand
        self._model, geom = _collision_model(hand, hand_exo)
        self.checked = geom is not None
        if geom is None:
            warnings.warn("this hand has no collision model (Hand.from_model without geometry=): "
                          "no link was checked against the object or the other fingers",
                          UserWarning, stacklevel=3)
            geom = pin.GeometryModel()
        self._geom = geom
        self._data = self._model.createData()
        # The object's one collision geometry (the IK's obstacle is the same coal object);
        # without a hand geometry there is nothing to check it against.
        index = -1 if not self.checked else geom.addGeometryObject(pin.GeometryObject(
            "object", 0, 0, pin.SE3(np.array(T)), obj.collision_geometry()))
        names = [g.name for g in geom.geometryObjects]
        owners = [_owner(self._model, hand, g) for g in geom.geometryObjects]
        last = {self._model.getJointId(hand.finger(f).joint_names[-1]) for f in fingers}
        root = (re.search(r'<link name="([^"]+)"', hand.urdf_text).group(1)
                if palm and hand.urdf_text is not None else None)
        self._pairs = []  # (kind, label, allowed distance)
        self._spheres = {}  # object pair → (link geometry, its bounding sphere's centre, radius)
        for i, g in enumerate(geom.geometryObjects):
            if i == index:
                continue
            self._spheres[len(self._pairs)] = (i, *_bounding_sphere(g.geometry))
            soft = g.parentJoint in last and (owners[i] is None or owners[i][1] == "finger")
            soft = soft or (root is not None and owners[i] is None and g.parentJoint == 0
                            and names[i].rsplit("_", 1)[0] == root)
            geom.addCollisionPair(pin.CollisionPair(i, index))
            self._pairs.append(("object", names[i], -soft_tissue if soft else 0.0))
        for i in range(len(names)):
            for j in range(i + 1, len(names)):
                a, b = owners[i], owners[j]
                if index in (i, j) or a is None or b is None or a[0] == b[0] or a[1] != b[1]:
                    continue  # the palm, one finger with itself, or a finger with an exo link
                geom.addCollisionPair(pin.CollisionPair(i, j))
                self._pairs.append((a[1], f"{names[i]} / {names[j]}", 0.0))
        self._gdata = _fresh_queries(pin.GeometryData(geom))
        self._index = index
        # a non-convex mesh collides as its triangles, whose distance has no inside: the side
        # of a link that reads as apart is then asked of the object (signed_gap)
        self._obj, self._T = (None if obj.collision_signed else obj), np.array(T, dtype=float)
        self._box = None
        if self._obj is not None:  # its box: a point outside it is outside, with no query
            V = obj.surface_mesh()[0]
            self._box = (V.min(axis=0), V.max(axis=0))
        self._object_sphere = (_bounding_sphere(geom.geometryObjects[index].geometry)
                               if index >= 0 else None)
        # the object pairs (in pair order), their link spheres' radii less what each may press
        # in, and the link spheres' centres (hand frame) where the links last were placed
        self._object_pairs = [k for k, p in enumerate(self._pairs) if p[0] == "object"]
        self._reach = np.array([self._spheres[k][2] + self._pairs[k][2]
                                for k in self._object_pairs])
        self._centres = None
        self._kept_q = None  # (hand_exo, q's bytes, its configuration): _configuration

    def _configuration(self, q: dict, hand_exo) -> np.ndarray:
        """:func:`urdf_configuration` at ``q``, kept for the last ``q`` and ``hand_exo``.

        The pose search asks for the same posture three times in a row (a fit's clearance,
        the links placed to clear it, its clearance after): 2 of 3 calls of the modules'
        closed forms saved. Kept by value (every angle's bytes), so the answer is the one a
        new call gives; read-only.
        """
        key = tuple((f, np.asarray(v, dtype=float).tobytes()) for f, v in q.items())
        kept = self._kept_q
        if kept is not None and kept[0] is hand_exo and kept[1] == key:
            return kept[2]
        qv = urdf_configuration(self._model, self._hand, q, hand_exo)
        qv.flags.writeable = False
        self._kept_q = (hand_exo, key, qv)
        return qv

    def move_object(self, T) -> None:
        """Put the object at ``T`` (hand frame) for the next :meth:`clearance`."""
        if self._index >= 0:
            self._T = np.array(T, dtype=float)
            self._geom.geometryObjects[self._index].placement = self._pin.SE3(self._T)

    def _inside(self, k: int, d: float, result):
        """None, or (gap, way out) when pair ``k``'s link is in a non-convex mesh's solid.

        ``d``: coal's distance of the pair (a BVH's: no inside, see :func:`signed_gap`); the
        way out is the direction in which moving the object frees the link.
        """
        if self._obj is None:
            return None
        i, centre, radius = self._spheres[k]
        if type(self._geom.geometryObjects[i].geometry).__name__ in _CENTRED:
            point = self._gdata.oMg[i].act(centre)  # a primitive's centre: inside it
        elif d > 0.0:  # another shape: a point of it, its nearest (apart: wholly one side)
            point, radius = np.asarray(result.getNearestPoint1()), 0.0
        else:
            return None
        return _inside_gap(self._obj, self._T, self._box, point, radius)

    def links_clear(self, q: dict, hand_exo=None) -> bool:
        """Whether no two links that must not touch (the object aside) overlap at ``q``."""
        pin = self._pin
        qv = self._configuration(q, hand_exo)
        pin.updateGeometryPlacements(self._model, self._data, self._geom, self._gdata, qv)
        self._centres = None
        return not any(kind != "object" and pin.computeCollision(self._geom, self._gdata, k)
                       for k, (kind, _, _) in enumerate(self._pairs))

    def pose_links(self, q: dict, hand_exo=None) -> None:
        """Place the links at ``q`` for the next :meth:`object_gaps` (the object moves alone)."""
        qv = self._configuration(q, hand_exo)
        self._pin.updateGeometryPlacements(self._model, self._data, self._geom, self._gdata, qv)
        self._centres = None

    def object_gaps(self, T, below: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Every link's distance from the object at ``T`` beyond what it is allowed [m].

        The links where :meth:`pose_links` last put them. Returns the gaps (negative: too
        near, or inside) and, per gap, the unit direction (hand frame) in which moving the
        object increases it (coal's normal, link to object), shapes (k,) and (k, 3).

        ``below``: only gaps under it are wanted exactly. A link whose bounding sphere lies that
        far from the object's is not queried (against a mesh a query costs ≈ 10 µs a link):
        its gap is then the spheres' distance, a lower bound that is itself ≥ ``below``, with
        a zero normal — a caller that keeps only the gaps under ``below`` sees what the exact
        queries give.
        """
        pin = self._pin
        if self._index < 0:
            return np.zeros(0), np.zeros((0, 3))
        self.move_object(T)
        self._gdata.oMg[self._index] = self._pin.SE3(np.array(T))
        pairs = self._object_pairs
        gaps, normals = np.empty(len(pairs)), np.zeros((len(pairs), 3))
        wanted = range(len(pairs))
        if below is not None:  # the spheres' distance bounds the shapes' from below
            if self._centres is None:  # (the links stay put while the object moves)
                self._centres = np.array([
                    self._gdata.oMg[self._spheres[k][0]].act(self._spheres[k][1])
                    for k in pairs]).reshape(-1, 3)
            Mo = self._gdata.oMg[self._index]
            centre = Mo.rotation @ self._object_sphere[0] + Mo.translation
            gaps[:] = (np.sqrt(np.square(self._centres - centre).sum(axis=1)) - self._reach
                       - (self._object_sphere[1] + _SPHERE_SLACK))
            wanted = np.flatnonzero(gaps < below).tolist()
        for j in wanted:
            k = pairs[j]
            r = pin.computeDistance(self._geom, self._gdata, k)
            d = float(r.min_distance)
            # Where coal says apart or touching, a link may be wholly in a mesh's solid; where
            # it says crossing, its depth and normal (a triangle's) steer the search as
            # before (the centre's depth here too lost the mug 3 of its 4 searched lateral
            # plans in the sweep: benchmarks/README.md); clearance() asks the centre always.
            inside = self._inside(k, d, r) if d >= 0.0 else None
            if inside is not None:  # in the solid: no soft-tissue allowance, out of it
                gaps[j], normals[j] = inside
            else:
                gaps[j] = d - self._pairs[k][2]
                normals[j] = np.asarray(r.normal, dtype=float)
        return gaps, normals

    def __repr__(self) -> str:
        return (f"HandCollisions(hand={self._hand!r}, pairs={len(self._pairs)}, "
                f"checked={self.checked})")

    def clearance(self, q: dict, hand_exo=None) -> tuple[float, str]:
        """Smallest distance beyond what is allowed [m], and a rejection reason ("" if clear)."""
        pin = self._pin
        qv = self._configuration(q, hand_exo)
        pin.updateGeometryPlacements(self._model, self._data, self._geom, self._gdata, qv)
        self._centres = None
        pin.computeDistances(self._model, self._data, self._geom, self._gdata, qv)
        worst = math.inf
        for k, (kind, _label, allowed) in enumerate(self._pairs):
            d = float(self._gdata.distanceResults[k].min_distance)
            if kind == "object" and self._obj is not None:
                inside = self._inside(k, d, self._gdata.distanceResults[k])
                if inside is not None:  # in a non-convex mesh's solid
                    return inside[0], "a hand link penetrates the object"
            if d < allowed:
                if kind == "object":
                    return d, "a hand link penetrates the object"
                return d, "exo modules collide" if kind == "exo" else "fingers collide"
            worst = min(worst, d - allowed)
        return worst, ""


def signed_gap(obj, T, distance: float, centre, radius: float = 0.0) -> float:
    """The gap of a shape from ``obj`` [m], with the inside that coal's distance lacks.

    Against a non-convex mesh (the BVH of its triangles: no inside) coal's distance is the
    distance from the surface: negative where a shape crosses it (a penetration depth), but
    positive for a shape wholly inside the solid. So the side is asked of the mesh at a point
    inside the shape — ``centre``, a primitive's centre — with :meth:`signed_distance`
    (exact for a watertight mesh): outside, the gap is ``distance``; inside, the shape is in
    the solid (wholly, or crossing the surface with its centre in) and the gap is
    ``−(depth of the centre + radius)`` — negative, and far enough that moving the object
    that far along the way out frees a convex shape of bounding radius ``radius``. An object
    whose collision shape is signed (``obj.collision_signed``) returns ``distance``.

    Parameters
    ----------
    obj : GraspObject
        The object.
    T : ndarray, shape (4, 4)
        The object's pose in the hand frame.
    distance : float
        coal's distance between the shape and ``obj.collision_geometry()`` [m].
    centre : array_like, shape (3,)
        A point inside the shape, hand frame [m].
    radius : float
        The shape's bounding radius about ``centre`` [m] (0: a point, the old lower bound).
    """
    from .._validate import as_float, as_vector, instance, rigid_transform
    from .objects import _MAX_POINT, GraspObject

    instance(obj, GraspObject, "obj", "a grasp object (Sphere, Cylinder, Box, Ellipsoid, "
             "Capsule, Mesh)")
    T = rigid_transform(T, "T")
    distance = as_float(distance, "distance", "m", lo=-_MAX_POINT, hi=_MAX_POINT)
    centre = as_vector(centre, 3, "centre", "m")
    if float(np.abs(centre).max()) > _MAX_POINT:
        raise InvalidInputError(f"centre must lie within ±{_MAX_POINT:g} m, got {centre!r}")
    radius = as_float(radius, "radius", "m", lo=0.0, hi=_MAX_POINT)
    if obj.collision_signed:
        return distance
    inside = _inside_gap(obj, T, None, centre, radius)
    return distance if inside is None else inside[0]


# link shapes whose local box's centre is their own centre (inside them): exohand's hands'
_CENTRED = ("Sphere", "Capsule", "Cylinder", "Box", "Ellipsoid", "Cone")


def _inside_gap(obj, T, box, centre, radius):
    """None if ``centre`` (hand frame) is outside ``obj``, else (gap, the way out) [m].

    The way out: the unit direction (hand frame) in which moving the object takes the centre
    out through the surface point nearest it. ``box``: the object's bounds (object frame),
    outside which a point is outside without a query, or None.
    """
    R, t = T[:3, :3], T[:3, 3]
    p = R.T @ (centre - t)
    if box is not None and ((p < box[0]).any() or (p > box[1]).any()):
        return None
    depth = -obj.signed_distance(p)
    if depth <= 0.0:
        return None
    _, inward = obj.closest(p)  # inside: from the nearest surface point towards p
    return -(depth + radius), R @ inward


_SPHERE_SLACK = 1e-9  # [m] taken off the spheres' distance: its rounding never makes it exceed


def _bounding_sphere(shape) -> tuple[np.ndarray, float]:
    """A sphere round a coal shape in its own frame: its local box's centre and half diagonal."""
    shape.computeLocalAABB()
    return np.array(shape.aabb_center, dtype=float), float(shape.aabb_radius)


def _fresh_queries(gdata):
    """``gdata`` with every pair's GJK started from coal's default guess, not the last answer.

    Pinocchio's ``GeometryData`` turns coal's (deprecated) ``enable_cached_gjk_guess`` on in
    every request, which overrides ``gjk_initial_guess``: each query started from the previous
    query's answer, so the same posture and object pose gave distances up to 1.0e-6 m apart
    after a different query in between (measured on a pinch through the exo). A planner's
    candidate then depended on the candidates checked before it, and the search amplifies
    that (a cell's best plan moved 72.5 → 67.5 g when an earlier candidate's IK completed
    instead of failing). The flag is switched off, the default guess set explicitly.
    """
    import coal

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        for req in list(gdata.distanceRequests) + list(gdata.collisionRequests):
            req.gjk_initial_guess = coal.GJKInitialGuess.DefaultGuess
            req.enable_cached_gjk_guess = False
    return gdata


def _collision_model(hand, hand_exo):
    """(pinocchio.Model, GeometryModel or None) of the hand (wearing ``hand_exo``)."""
    import pinocchio as pin

    if hand_exo is None or hand.urdf_text is None:
        return hand.collision_model  # a from_model hand: the geometry its user gave, if any
    from ..exo.urdf import worn_hand_urdf

    text = worn_hand_urdf(hand_exo)
    model = pin.buildModelFromXML(text)
    return model, pin.buildGeomFromUrdfString(model, text, pin.COLLISION)


def urdf_configuration(model, hand, q: dict, hand_exo=None) -> np.ndarray:
    """Pinocchio configuration of the hand's model (with its exo) at finger angles ``q``.

    With ``hand_exo``, every module's exo joints (as built: the full module's passive joints
    too) take the values that close its loops at ``q``; a finger joint the module braces (the
    thumb's MCP ab/ad) is fixed in the worn model, so ``q`` must carry the brace there (the
    module's ``exo_angles`` checks it). Fingers not in ``q``, and any joint of a
    ``Hand.from_model`` robot outside the fingers, stay at the model's neutral.
    """
    import pinocchio as pin

    values = {}
    for f, qf in q.items():
        module = None if hand_exo is None else hand_exo.modules.get(f)
        if module is None:
            values.update(zip(hand.finger(f).joint_names, qf, strict=True))
            continue
        reduced = getattr(module, "reduced", None)
        if reduced is not None:  # the full module's own urdf_configuration has the finger's
            values.update(reduced.full.urdf_configuration(
                reduced.full_exo_angles(module.exo_angles(qf))))
        else:
            values.update(module.urdf_configuration(module.exo_angles(qf)))
    qv = pin.neutral(model)
    for name, v in values.items():
        qv[model.idx_qs[model.getJointId(name)]] = v
    return qv


def _owner(model, hand, geometry):
    """(finger, "finger" | "exo") owning a collision geometry, or None for the palm.

    Exo links by exohand's ``<finger>_exo_`` names; finger links by the joint they hang from
    (or its nearest ancestor) being one of that finger's joints, or, fixed to the palm, by
    their link being the finger's base (``<finger>_base``, exohand's base links).
    """
    for f in hand.finger_names:
        if geometry.name.startswith(f"{f}_exo_"):
            return f, "exo"
    if geometry.parentJoint == 0 and geometry.parentFrame < len(model.frames):
        frame = model.frames[geometry.parentFrame].name
        for f in hand.finger_names:
            if frame == f"{f}_base":
                return f, "finger"
    joints = {j: f for f in hand.finger_names for j in hand.finger(f).joint_names}
    jid = geometry.parentJoint
    while jid > 0:
        f = joints.get(model.names[jid])
        if f is not None:
            return f, "finger"
        jid = model.parents[jid]
    return None
