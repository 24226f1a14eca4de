"""Closed kinematic loops of a URDF cut open at ``closing_<loop>_1`` / ``closing_<loop>_2`` frames.

Two numerical routes close the loops, both independent of the hand-written closed forms in
:mod:`exohand.exo.linkage` and :mod:`exohand.exo`, which they exist to check:

* Pinocchio: one ``pin.RigidConstraintModel`` (``CONTACT_3D``) per loop, the residual — the
  position of frame 2 in frame 1, ``c1Mc2.translation`` — and its exact Jacobian, and a
  Gauss–Newton solve with chosen joints held (:meth:`ClosedLoopModel.close`).
* placo: a hard relative-position task per loop on a ``placo.KinematicsSolver``, full 3D or
  masked to the closing frame's own xy plane for planar loops (:class:`PlacoClosure`).

A loop is planar when its residual's z component and that row of its Jacobian vanish at every
configuration (the loop's joint axes are all parallel to the closing frame's z): that row is
dropped, as REFERENCE §2 advises — it would make the Jacobian rank-deficient.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from .._validate import (
    as_float,
    as_int,
    as_vector,
    check_model_limits,
    check_name,
    check_names,
    positive,
    wrap_external,
)
from ..errors import AssemblyError, InvalidInputError, ModelError

__all__ = ["ClosedLoopModel", "ClosureResult", "Loop", "PlacoClosure"]

_CLOSING = re.compile(r"^closing_(?P<loop>.+)_(?P<side>[12])$")


class Loop(NamedTuple):
    """One cut loop: its name, closing frames and the residual rows it keeps.

    Attributes
    ----------
    name : str
        Loop name, e.g. ``"index_pip"`` (from ``closing_index_pip_1``).
    frame1, frame2 : str
        Closing frame names.
    rows : tuple of int
        Components of the residual (in frame 1's axes) that are constrained: (0, 1, 2) for a
        spatial cut, (0, 1) for a planar loop.
    """

    name: str
    frame1: str
    frame2: str
    rows: tuple[int, ...]

    @property
    def planar(self) -> bool:
        """Whether the loop only constrains frame 1's xy plane."""
        return self.rows == (0, 1)


class ClosureResult(NamedTuple):
    """Result of a numerical loop closure.

    Attributes
    ----------
    q : ndarray
        Configuration on the constraint manifold (Pinocchio order).
    residual : float
        Largest remaining closing error [m].
    iterations : int
        Gauss–Newton (or solver) iterations used.
    converged : bool
        Whether ``residual`` reached the tolerance.
    """

    q: np.ndarray
    residual: float
    iterations: int
    converged: bool


class ClosedLoopModel:
    """A Pinocchio model with loops cut open at closing frames.

    Parameters
    ----------
    model : pinocchio.Model
        Tree model holding ``closing_<loop>_1`` / ``closing_<loop>_2`` frame pairs; copied.
    planar : mapping of str to bool, optional
        Override the planar/spatial detection per loop name.

    Notes
    -----
    Owns a ``pinocchio.Data``: one object per thread.
    """

    def __init__(self, model: pin.Model, *, planar: Mapping[str, bool] | None = None):
        if not isinstance(model, pin.Model):
            raise InvalidInputError(f"model must be a pinocchio.Model, got {type(model).__name__}")
        check_model_limits(model, f"the model '{model.name}'")
        self._model = pin.Model(model)
        self._data = self._model.createData()
        pairs: dict[str, dict[str, str]] = {}
        for frame in self._model.frames:
            match = _CLOSING.match(frame.name)
            if match:
                pairs.setdefault(match["loop"], {})[match["side"]] = frame.name
        if not pairs:
            raise ModelError("the model has no closing_<loop>_1 / closing_<loop>_2 frames")
        for loop, sides in pairs.items():
            if set(sides) != {"1", "2"}:
                raise ModelError(f"loop '{loop}' has only closing frame {sorted(sides.values())}")
        self._ids = {loop: (self._model.getFrameId(s["1"]), self._model.getFrameId(s["2"]))
                     for loop, s in sorted(pairs.items())}
        self._constraints = [self._rigid_constraint(loop) for loop in self._ids]
        planar = dict(planar or {})
        for loop in planar:
            check_name(loop, self._ids, "loop")
        self._loops = tuple(
            Loop(loop, pairs[loop]["1"], pairs[loop]["2"],
                 (0, 1) if planar.get(loop, self._detect_planar(loop)) else (0, 1, 2))
            for loop in self._ids)

    @classmethod
    def from_urdf(cls, path: str | Path, **kwargs) -> ClosedLoopModel:
        """Load a cut-open URDF (e.g. ``urdf/index_exo.urdf``)."""
        if not isinstance(path, (str, os.PathLike)):
            raise InvalidInputError(f"path must be a file path, got {path!r}")
        path = Path(path)
        if not path.is_file():
            raise InvalidInputError(f"URDF file not found: {path}")
        model = wrap_external(lambda: pin.buildModelFromUrdf(str(path)),
                              f"building a Pinocchio model from {path}")
        return cls(model, **kwargs)

    # ------------------------------------------------------------------ properties
    @property
    def model(self) -> pin.Model:
        """A copy of the Pinocchio tree model."""
        return pin.Model(self._model)

    @property
    def loops(self) -> tuple[Loop, ...]:
        """The cut loops, sorted by name."""
        return self._loops

    @property
    def constraint_models(self) -> list[pin.RigidConstraintModel]:
        """One ``CONTACT_3D`` rigid constraint per loop (for Pinocchio's constrained dynamics)."""
        return list(self._constraints)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names in Pinocchio order (all 1-DOF here)."""
        return tuple(self._model.names[i] for i in range(1, self._model.njoints))

    def __repr__(self) -> str:
        loops = ", ".join(f"{lp.name} ({'planar' if lp.planar else '3D'})" for lp in self._loops)
        return f"ClosedLoopModel({self._model.name!r}, loops=[{loops}])"

    # ------------------------------------------------------------------ configurations
    def configuration(self, values: Mapping[str, float], *,
                      base: np.ndarray | None = None) -> np.ndarray:
        """A configuration vector from joint values by name (others from ``base`` or zero)."""
        _check_mapping(values, "values")
        q = pin.neutral(self._model) if base is None else self._q(base).copy()
        for name, value in values.items():
            q[self._index(name)] = as_float(value, f"values[{name!r}]", "rad or m")
        return q

    def values(self, q: np.ndarray) -> dict[str, float]:
        """Joint values by name."""
        q = self._q(q)
        return {name: float(q[self._index(name)]) for name in self.joint_names}

    # ------------------------------------------------------------------ residual
    def residual(self, q: np.ndarray) -> np.ndarray:
        """Stacked closing errors: frame 2's position in frame 1, kept rows only [m]."""
        q = self._q(q)
        pin.framesForwardKinematics(self._model, self._data, q)
        out = []
        for loop in self._loops:
            i1, i2 = self._ids[loop.name]
            r = self._data.oMf[i1].actInv(self._data.oMf[i2]).translation
            out.append(r[list(loop.rows)])
        return np.concatenate(out)

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Exact Jacobian of :meth:`residual`, (m, nv) [m/rad or m/m].

        With r = R₁ᵀ(p₂ − p₁): dr = R₁ᵀ(v₂ − v₁) + r × (R₁ᵀω₁), from the frame Jacobians.
        (Pinocchio's constraint Jacobian is the same up to sign where r = 0, and drops the
        second term, so it is not exact off the manifold.)
        """
        q = self._q(q)
        m, d = self._model, self._data
        pin.computeJointJacobians(m, d, q)
        pin.updateFramePlacements(m, d)
        rows = []
        for loop in self._loops:
            i1, i2 = self._ids[loop.name]
            R1 = d.oMf[i1].rotation
            J1 = pin.getFrameJacobian(m, d, i1, pin.LOCAL_WORLD_ALIGNED)
            J2 = pin.getFrameJacobian(m, d, i2, pin.LOCAL_WORLD_ALIGNED)
            r = d.oMf[i1].actInv(d.oMf[i2]).translation
            J = R1.T @ (J2[:3] - J1[:3]) + _skew(r) @ (R1.T @ J1[3:])
            rows.append(J[list(loop.rows)])
        return np.vstack(rows)

    # ------------------------------------------------------------------ closure
    def close(self, q0: np.ndarray, *, fixed: Iterable[str] | Mapping[str, float] = (),
              tol: float = 1e-13, max_iterations: int = 50) -> ClosureResult:
        """Put ``q0`` on the constraint manifold, holding the ``fixed`` joints.

        Gauss–Newton on the residual over the free joints (least-squares steps, halved until
        the residual decreases), Pinocchio kinematics throughout.

        Parameters
        ----------
        q0 : array_like
            Starting configuration (Pinocchio order).
        fixed : iterable of str, or mapping of str to float
            Joints held during the solve (with a mapping, first set to the given values).
        tol : float
            Stop when the largest closing error is below this [m].
        max_iterations : int
            Iteration cap.

        Returns
        -------
        ClosureResult
            ``converged=False`` (never NaN) if the cap was reached.
        """
        q = self._q(q0).copy()
        tol = positive(tol, "tol", "m")
        max_iterations = as_int(max_iterations, "max_iterations", lo=0)
        if isinstance(fixed, str):
            raise InvalidInputError(f"fixed must be joint names (a list), got the string {fixed!r}")
        if isinstance(fixed, Mapping):
            for name, value in fixed.items():
                q[self._index(name)] = as_float(value, f"fixed[{name!r}]", "rad or m")
        held = {self._index(name) for name in fixed}
        free = np.array([i for i in range(self._model.nv) if i not in held])
        if free.size == 0:
            raise InvalidInputError("every joint is fixed: nothing to close")
        r = self.residual(q)
        err = float(np.max(np.abs(r)))
        it = 0
        while err > tol and it < max_iterations:
            it += 1
            J = self.jacobian(q)[:, free]
            step = np.linalg.lstsq(J, -r, rcond=None)[0]
            for _ in range(30):  # backtracking: halve the step until the residual drops
                trial = q.copy()
                trial[free] += step
                r_trial = self.residual(trial)
                err_trial = float(np.max(np.abs(r_trial)))
                if err_trial < err:
                    break
                step *= 0.5
            else:
                break  # no descent: a local minimum off the manifold
            q, r, err = trial, r_trial, err_trial
        return ClosureResult(q, err, it, err <= tol)

    # ------------------------------------------------------------------ internals
    def _rigid_constraint(self, loop: str) -> pin.RigidConstraintModel:
        f1, f2 = (self._model.frames[i] for i in self._ids[loop])
        cm = pin.RigidConstraintModel(pin.ContactType.CONTACT_3D, self._model, f1.parentJoint,
                                      f1.placement, f2.parentJoint, f2.placement,
                                      pin.ReferenceFrame.LOCAL)
        cm.name = loop
        return cm

    def _detect_planar(self, loop: str) -> bool:
        """Planar if the z row of the residual and its Jacobian vanish at random configurations."""
        rng = np.random.default_rng(0)  # deterministic: a model property, not a sample
        i1, i2 = self._ids[loop]
        m, d = self._model, self._data
        lo = np.where(np.isfinite(m.lowerPositionLimit), m.lowerPositionLimit, -np.pi)
        hi = np.where(np.isfinite(m.upperPositionLimit), m.upperPositionLimit, np.pi)
        for _ in range(5):
            q = rng.uniform(lo, hi)
            pin.computeJointJacobians(m, d, q)
            pin.updateFramePlacements(m, d)
            R1 = d.oMf[i1].rotation
            J1 = pin.getFrameJacobian(m, d, i1, pin.LOCAL_WORLD_ALIGNED)
            J2 = pin.getFrameJacobian(m, d, i2, pin.LOCAL_WORLD_ALIGNED)
            r = d.oMf[i1].actInv(d.oMf[i2]).translation
            Jz = (R1.T @ (J2[:3] - J1[:3]) + _skew(r) @ (R1.T @ J1[3:]))[2]
            if abs(r[2]) > 1e-12 or np.max(np.abs(Jz)) > 1e-12:
                return False
        return True

    def _index(self, name: str) -> int:
        if not isinstance(name, str) or not self._model.existJointName(name):
            check_name(name, self.joint_names, "joint")
        jid = self._model.getJointId(name)
        if self._model.joints[jid].nq != 1:
            raise ModelError(f"joint '{name}' is not a 1-DOF joint")
        return self._model.idx_qs[jid]

    def _q(self, q: np.ndarray) -> np.ndarray:
        return as_vector(q, self._model.nq, "q", "rad or m")


class PlacoClosure:
    """Close the loops of a cut-open URDF with placo (the second numerical route).

    One hard relative-position task per ``closing_<loop>_1/_2`` pair — full 3D, or masked to
    frame 1's own xy axes for a planar loop — the ``fixed`` joints masked, joint limits off,
    and ``solve(True)`` repeated until every task error is below ``tol``. The robot and solver
    are built once and reused for every :meth:`close`.

    Parameters
    ----------
    path : str or Path
        The URDF.
    fixed : iterable of str
        Joints the solver may not move (the actuated exo joints).
    """

    def __init__(self, path: str | Path, *, fixed: Iterable[str]):
        import placo  # lazy: only this route needs it

        self._loops = ClosedLoopModel.from_urdf(path)
        self._robot = wrap_external(
            lambda: placo.RobotWrapper(str(path), placo.Flags.ignore_collisions),
            f"loading {path} into placo")
        self._solver = placo.KinematicsSolver(self._robot)
        self._solver.mask_fbase(True)  # placo always adds a floating base (REFERENCE §2)
        self._solver.enable_joint_limits(False)  # a closure, not a motion
        if isinstance(fixed, str):
            raise InvalidInputError(f"fixed must be joint names (a list), got the string {fixed!r}")
        self._fixed = tuple(fixed)
        for name in self._fixed:
            check_name(name, self._loops.joint_names, "joint")
            self._solver.mask_dof(name)
        self._tasks = []
        for loop in self._loops.loops:
            task = self._solver.add_relative_position_task(loop.frame1, loop.frame2, np.zeros(3))
            task.configure(f"closing_{loop.name}", "hard", 1.0)
            if loop.planar:
                task.mask.set_axises("xy", "local")
            self._tasks.append(task)

    @property
    def loops(self) -> ClosedLoopModel:
        """The Pinocchio view of the same URDF (joint order of the returned ``q``)."""
        return self._loops

    def close(self, values: Mapping[str, float], *, tol: float = 1e-12,
              max_iterations: int = 100) -> ClosureResult:
        """Start from joint ``values`` by name (others zero) and close every loop.

        The closing tasks are hard constraints. Where their Jacobian loses rank — at the
        all-zero start, for instance, the MCP point contact's out-of-plane row vanishes and
        placo's QR fails ("QPError: QR decomposition failed") — the remaining steps of this
        call treat them as soft least-squares tasks, which need no full rank, and converge the
        same way.

        Parameters
        ----------
        values : mapping of str to float
            Starting joint values [rad or m] by name (unknown names are an error).
        tol : float
            Largest closing error to reach [m].
        max_iterations : int
            Cap on placo steps.

        Returns
        -------
        ClosureResult
            ``q`` in Pinocchio order; ``residual`` measured by :meth:`ClosedLoopModel.residual`.
        """
        _check_mapping(values, "values")
        check_names(values, self._loops.joint_names, "joint")
        start = {name: as_float(values.get(name, 0.0), f"values[{name!r}]", "rad or m")
                 for name in self._loops.joint_names}
        tol = positive(tol, "tol", "m")
        max_iterations = as_int(max_iterations, "max_iterations", lo=0)
        for name, value in start.items():
            self._robot.set_joint(name, value)
        self._robot.update_kinematics()
        err, it, soft = float("inf"), 0, False
        try:
            while it < max_iterations:
                err = max(float(np.max(np.abs(_masked_error(task)))) for task in self._tasks)
                if not np.isfinite(err) or err <= tol:
                    break
                try:
                    self._solver.solve(True)
                except RuntimeError as exc:
                    if soft:
                        raise AssemblyError(
                            f"placo loop closure failed: {' '.join(str(exc).split())}") from exc
                    soft = True
                    self._set_priority("soft")
                    continue
                self._robot.update_kinematics()
                it += 1
        finally:
            if soft:
                self._set_priority("hard")
        if not np.isfinite(err):
            raise AssemblyError("placo loop closure diverged (non-finite closing error)")
        q = self._loops.configuration(
            {name: self._robot.get_joint(name) for name in self._loops.joint_names})
        return ClosureResult(q, float(np.max(np.abs(self._loops.residual(q)))), it, err <= tol)


    def _set_priority(self, priority: str) -> None:
        for task in self._tasks:
            task.configure(task.name, priority, 1.0)


def _check_mapping(values: object, name: str) -> None:
    if not isinstance(values, Mapping):
        raise InvalidInputError(
            f"{name} must be a mapping of joint name to value, got {type(values).__name__}")


def _masked_error(task) -> np.ndarray:
    task.update()
    return np.asarray(task.error(), dtype=float)


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
