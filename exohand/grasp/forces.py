"""Grasp force optimisation through the exoskeleton: a QP on the contact forces (proxsuite).

Variables: the contact forces f (object frame; 3 per point contact, 4 per soft finger). The QP

    minimise  ½ fᵀ H f + gᵀ f
    subject to  G f = −w                           (the contacts balance the external wrench)
                A_i f_i ≤ 0                       (inscribed friction pyramids, :mod:`.contacts`)
                n_i · f_i ≥ f_min                 (a minimum normal force)
                τ_lo ≤ τ_exo(f) ≤ τ_hi            (every actuated exo joint's SEA torque range)
                |τ_human(f)| ≤ budget              (finger joints the exo does not drive)

with τ_exo(f) affine in f: for the contact on finger F, the force the pad exerts on the object
(f_i, object frame) is rotated into F's base frame, τ_f = J_padᵀ f + τ_passive(q) + τ_g(q) —
the torque that presses with f, holds the finger's passive stiffness at the grasp posture
(:func:`passive_torques`) and the weight of its links in the given hand orientation — and
τ_exo = J_feᵀ τ_f. Held joints take the human's torque beyond what the exo applies there.
Objectives: ``"force"`` (least Σ‖f‖²) or ``"effort"`` (least Σ (τ_exo / range)²). Whether the
problem is feasible is decided by an LP with a slack on every inequality (proxsuite's own
infeasibility test can flag a feasible problem near its edge); an infeasible one returns a
result that says so and names the constraints whose slacks stay positive; never NaN.

Left out (and said so in the README's limitations): the weight of the exo links (carried by the exo
structure and its cuff straps, not by the fingers' joints), the soft finger's torsional moment
at the joints (taken by the pad's deformation), and friction inside the exo joints.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .._validate import (
    MAX_EFFORT,
    as_batch,
    as_float,
    as_vector,
    check_name,
    instance,
    nonnegative,
    rigid_transform,
    unit_vector,
)
from ..errors import InvalidInputError
from ..exo.drives import MotorCommand
from ..exo.hand_exo import HandExo
from ..exo.modules import ThumbExo
from .contacts import MAX_POINT, _contacts, _facets, cone_inequalities, grasp_matrix

__all__ = ["MAX_MASS", "MAX_QP_ROWS", "OBJECTIVES", "PASSIVE_STIFFNESS", "REST_POSTURE",
           "ForceDistribution", "ForceQP", "distribute_forces", "gravity_wrench",
           "heaviest_object", "passive_torques"]

OBJECTIVES = ("force", "effort")
# Passive joint stiffness of a healthy finger [N·m/rad]: MCP 0.03-0.05 (PMC7775510, Table 2;
# REFERENCE §8) — 0.04 [R] for every joint of the fingers and the thumb [E beyond the MCP].
PASSIVE_STIFFNESS = 0.04
# The relaxed posture the passive torques pull towards [E]: a light flexion of every flexion
# joint, ab/ad at 0.
REST_POSTURE = math.radians(15.0)
_BIG = 1e20
# [N] The linearised cones' faces are moved this far inwards: an answer accepted within the
# solvers' tolerance (1e-7, `_satisfied`) then still lies in the inscribed pyramid, hence in the
# exact cone. A feasible force's margin shrinks by 1e-6 N, 1e-5 of the least normal force.
CONE_MARGIN = 1e-6
# proxsuite iterations allowed any solve. Measured on the tripod task's 94 solves: every
# solved problem took <= 19 iterations, cold or warm; the ones that ran on (to 36 000
# iterations, 1.3 s each) never converged, and the slack LP then judges them in ~3 ms.
_MAX_ITER = 200
_STANDARD_GRAVITY = 9.81  # [m/s²]
# Bounds checked before any work (issue 19). The QP's inequality rows (cones, minimum normal
# forces, torque limits): a solve at the bound takes ≈ 0.05 s, and an infeasible problem's
# slack LP (dense, rows × rows) ≈ 2 s; 8000 rows took 0.5 GB and was killed.
MAX_QP_ROWS = 1024
MAX_MASS = 1e4  # [kg] an object's mass (heaviest_object's max_mass too)
_MAX_GRAVITY = 1e3  # [m/s²] gravity_hand: 100 g


class ForceDistribution(NamedTuple):
    """Result of :func:`distribute_forces`.

    Attributes
    ----------
    feasible : bool
        Whether every constraint holds.
    binding : tuple of str
        Infeasible: the constraints that cannot be met (most violated first); feasible:
        the inequality constraints active at the optimum (within 1e-7).
    forces : ndarray, shape (k, 3 or 4)
        Contact forces on the object, object frame [N] (a soft finger's moment [N·m] last);
        for an infeasible problem the least-violating forces.
    residual : float
        ‖G f + w‖ [N, N·m].
    friction_margins : ndarray, shape (k,)
        Distance from each exact friction cone [N] (:func:`~exohand.grasp.friction_margin`).
    tau_finger : dict of str to ndarray
        Finger joint torques the actuators must supply [N·m] (with exo: pressing, passive
        stiffness and link weight).
    tau_exo : dict of str to ndarray
        Exo joint torques [N·m].
    torque_margins : dict of str to float
        Per exo joint, the distance of its torque from the nearer end of its SEA range [N·m].
    commands : dict of str to FingerCommand-like tuples
        Per finger, the :class:`~exohand.exo.drives.MotorCommand` of each exo joint.
    status : str
        The QP solver's status.
    """

    feasible: bool
    binding: tuple[str, ...]
    forces: np.ndarray
    residual: float
    friction_margins: np.ndarray
    tau_finger: dict
    tau_exo: dict
    torque_margins: dict
    commands: dict
    status: str


def gravity_wrench(mass: float, gravity: np.ndarray, *, com=(0.0, 0.0, 0.0)) -> np.ndarray:
    """The weight of an object as a wrench about the object frame's origin [N, N·m].

    Parameters
    ----------
    mass : float
        [kg], ≥ 0.
    gravity : array_like, shape (3,)
        Gravity's direction in the object frame (normalised; magnitude 9.81 m/s²).
    com : array_like, shape (3,)
        Centre of mass in the object frame [m].
    """
    mass = nonnegative(mass, "mass", "kg")
    if mass > MAX_MASS:
        raise InvalidInputError(f"mass must be in [0, {MAX_MASS:g}] [kg], got {mass!r}")
    g = as_vector(gravity, 3, "gravity")
    if float(np.max(np.abs(g))) > 1e150:  # |g|² would overflow: the direction, rescaled
        g = unit_vector(g, 3, "gravity")
    norm = float(np.linalg.norm(g))
    if not norm >= 1e-12:
        raise InvalidInputError("gravity must be a non-zero direction")
    force = mass * _STANDARD_GRAVITY * g / norm
    c = as_vector(com, 3, "com", "m")
    if float(np.max(np.abs(c))) > MAX_POINT:
        raise InvalidInputError(f"com must lie within ±{MAX_POINT:g} m of the object frame, got "
                                f"{c.tolist()}")
    return np.concatenate([force, np.cross(c, force)])


def distribute_forces(contacts, wrench, *, hand_exo=None, q: dict | None = None,
                      T_hand_object: np.ndarray | None = None, min_normal: float = 0.1,
                      facets: int = 8, objective: str = "force", human_budget: float = 0.0,
                      gravity_hand: np.ndarray | None = None, point: str = "pad",
                      branch: str = "up") -> ForceDistribution:
    """Contact forces that hold the object against ``wrench``, within every limit.

    Parameters
    ----------
    contacts : sequence of Contact
        The grasp, in the object frame (with ``finger`` names when ``hand_exo`` is given).
    wrench : array_like, shape (6,)
        External wrench on the object about the object frame's origin [N, N·m] (its weight,
        :func:`gravity_wrench`, plus any disturbance).
    hand_exo : HandExo, optional
        The hand wearing the exoskeleton; with it the exo torque limits enter the problem.
    q : dict of str to ndarray, optional
        Finger angles at the grasp [rad] (needed with ``hand_exo``).
    T_hand_object : ndarray, shape (4, 4), optional
        Pose of the object frame in the hand frame (needed with ``hand_exo``).
    min_normal : float
        Smallest normal force at every contact [N].
    facets : int
        Edges of each linearised cone.
    objective : str
        ``"force"`` (least Σ‖f‖²) or ``"effort"`` (least Σ (τ_exo/range)², with ``hand_exo``).
    human_budget : float
        Largest torque the human supplies at each finger joint the exo does not drive
        [N·m] (0: a passive hand; the thumb's brace is structural and unbounded).
    gravity_hand : array_like, shape (3,), optional
        Gravity in the hand frame [m/s²] (direction × 9.81) for the finger links' weight
        (default: none).
    point : str
        ``"pad"`` or ``"tip"``: where each finger touches.
    branch : str
        Backlash branch of the motor commands (``"up"``: tension rising).

    Returns
    -------
    ForceDistribution
    """
    return ForceQP(contacts, hand_exo=hand_exo, min_normal=min_normal, facets=facets,
                   objective=objective, human_budget=human_budget, point=point,
                   branch=branch).solve(wrench, q=q, T_hand_object=T_hand_object,
                                        gravity_hand=gravity_hand)


class ForceQP:
    """The force distribution of one grasp, built once and re-solved (what the bench times).

    :func:`distribute_forces` in reusable form: the contact set, the exo's structure and the
    options are checked and the constant blocks (grasp matrix and its pseudo-inverse,
    friction pyramids, minimum normal forces, the drives' constants) built once; each
    :meth:`solve` fills in what the wrench and the posture change (the exo torque rows), then
    updates one proxsuite ``dense.QP`` and solves it warm-started from the previous answer.
    The answers equal :func:`distribute_forces`' (to the QP tolerance, 1e-10).

    Parameters
    ----------
    contacts : sequence of Contact
        The grasp (with ``finger`` names when ``hand_exo`` is given).
    hand_exo, min_normal, facets, objective, human_budget, point, branch
        As for :func:`distribute_forces`.

    Notes
    -----
    Owns a proxsuite solver and Pinocchio data: use one object per thread.
    """

    def __init__(self, contacts, *, hand_exo=None, min_normal: float = 0.1, facets: int = 8,
                 objective: str = "force", human_budget: float = 0.0, point: str = "pad",
                 branch: str = "up"):
        cs = _contacts(contacts)
        check_name(objective, OBJECTIVES, "objective")
        check_name(point, ("pad", "tip"), "point")
        check_name(branch, ("up", "down"), "backlash branch")
        _check_nonnegative(min_normal, "min_normal", "N")
        _check_nonnegative(human_budget, "human_budget", "N·m")
        if hand_exo is not None:
            instance(hand_exo, HandExo, "hand_exo", "an exohand.HandExo or None")
        if objective == "effort" and hand_exo is None:
            raise InvalidInputError("objective='effort' needs hand_exo (the actuators' limits)")
        facets = _facets(facets)
        # Every row counted before any is built: the solver's and the slack LP's cost.
        modules = {} if hand_exo is None else hand_exo.modules
        rows = sum(facets + (3 if c.model == "soft" else 1) for c in cs) + sum(
            len(m.joint_names) + (0 if isinstance(m, ThumbExo) else len(m.held))
            for m in (modules.get(c.finger) for c in cs) if m is not None)
        if rows > MAX_QP_ROWS:
            raise InvalidInputError(
                f"the force QP would have {rows} inequality rows ({len(cs)} contacts × "
                f"{facets} facets + the limits); at most {MAX_QP_ROWS} (≈ 0.05 s a solve, ≈ 2 s "
                "for the slack LP that judges an infeasible one): use fewer facets or contacts")
        self._cs, self._objective, self._point, self._branch = cs, objective, point, branch
        self._hand_exo = hand_exo
        G = self._G = grasp_matrix(cs)
        n = self._n = G.shape[1]
        self._G_pinv = np.linalg.pinv(G)
        self._sizes = [c.size for c in cs]
        offsets = self._offsets = np.cumsum([0] + self._sizes)
        rows, lower, upper, names, spans = [], [], [], [], []

        def block(name, C, lo, hi):
            spans.append((len(names), sum(len(r) for r in rows), C.shape[0]))
            names.append(name)
            rows.append(C)
            lower.append(lo)
            upper.append(hi)

        for i, c in enumerate(cs):
            A_i = cone_inequalities(c, facets)
            A = np.zeros((A_i.shape[0], n))
            A[:, offsets[i]:offsets[i + 1]] = A_i
            block(f"friction cone of contact {i}{_on(c)}", A, np.full(A.shape[0], -_BIG),
                  np.full(A.shape[0], -CONE_MARGIN * np.linalg.norm(A_i[0, :3])))
            N = np.zeros((1, n))
            N[0, offsets[i]:offsets[i] + 3] = c.normal
            block(f"minimum normal force of contact {i}{_on(c)}", N, np.array([min_normal]),
                  np.array([_BIG]))
        self._fingers = []
        if hand_exo is not None:
            seen = set()
            for i, c in enumerate(cs):
                self._fingers.append(self._finger_setup(i, c, seen))
                f = self._fingers[-1]
                for joint in f["joints"]:
                    f["rows"].append(sum(len(r) for r in rows))
                    block(f"torque limit of {joint}", np.zeros((1, n)), np.zeros(1),
                          np.zeros(1))
                for joint in f["human_joints"]:
                    f["human_rows"].append(sum(len(r) for r in rows))
                    block(f"human torque budget at {joint}", np.zeros((1, n)),
                          np.array([-human_budget]), np.array([human_budget]))
        for f in self._fingers:  # row indices as arrays: filled in one step per solve
            f["rows"], f["human_rows"] = np.array(f["rows"]), np.array(f["human_rows"], int)
        self._C = np.vstack(rows)
        self._lo = np.concatenate(lower)
        self._hi = np.concatenate(upper)
        self._budget = float(human_budget)
        self._names = names
        self._spans = spans  # (block index, first row, row count)
        self._block_of_row = np.repeat(np.arange(len(names)), [sp[2] for sp in spans])
        self._qp = None
        self._pose_key, self._R_ho = None, None

    def __repr__(self) -> str:
        return (f"ForceQP(contacts={len(self._cs)}, variables={self._n}, "
                f"inequalities={self._C.shape[0]}, exo={self._hand_exo is not None}, "
                f"objective={self._objective!r})")

    def _finger_setup(self, i, c, seen) -> dict:
        hand_exo = self._hand_exo
        if c.finger is None:
            raise InvalidInputError(f"contact {i} names no finger; with hand_exo each must")
        if c.finger in seen:
            raise InvalidInputError(f"two contacts on finger '{c.finger}'")
        seen.add(c.finger)
        module = hand_exo.modules.get(c.finger)
        if module is None:
            raise InvalidInputError(
                f"contact {i} is on '{c.finger}', which wears no module; modules: "
                f"{', '.join(hand_exo.modules)}")
        finger = hand_exo.hand.finger(c.finger)
        drives = hand_exo.drives[c.finger]
        # Held joints take the human's torque (what they need beyond what the exo applies
        # there), except the thumb's brace (structural).
        human = [] if isinstance(module, ThumbExo) else list(module.held)
        model = finger.model  # our own copy: its gravity is set per solve
        offset = np.array([d.backlash[0] if self._branch == "up" else d.backlash[1]
                           for d in drives])
        return {
            "name": c.finger, "finger": finger, "module": module, "drives": drives,
            "joints": module.joint_names, "human_joints": human,
            "human_idx": [finger.joint_names.index(j) for j in human],
            "R_bh": finger.T_hand_base[:3, :3].copy(), "col": int(self._offsets[i]),
            "model": model, "data": model.createData(), "rows": [], "human_rows": [],
            # The SEA law per drive, vectorised: τ = kk (r_m θ_m − r_j (θ_j − θ_j0)).
            "kk": np.array([2.0 * d.sea.k * d.sea.r_j for d in drives]),
            "r_m": np.array([d.sea.r_m for d in drives]),
            "r_j": np.array([d.sea.r_j for d in drives]),
            "theta0": np.array([d.sea.theta_j0 for d in drives]),
            "offset": offset,
            "m_lo": np.array([d.motor_limits[0] for d in drives]),
            "m_hi": np.array([d.motor_limits[1] for d in drives]),
            "rest": np.array([0.0 if j.endswith("_abad") else REST_POSTURE
                              for j in finger.joint_names]),
        }

    def solve(self, wrench, *, q: dict | None = None, T_hand_object: np.ndarray | None = None,
              gravity_hand: np.ndarray | None = None) -> ForceDistribution:
        """Contact forces that hold the object against ``wrench`` (see :func:`distribute_forces`).

        Parameters
        ----------
        wrench : array_like, shape (6,)
            External wrench on the object [N, N·m].
        q, T_hand_object, gravity_hand
            As for :func:`distribute_forces` (``q`` and ``T_hand_object`` with ``hand_exo``).

        Returns
        -------
        ForceDistribution
        """
        w = as_vector(wrench, 6, "wrench", "N, N·m")
        if float(np.max(np.abs(w))) > MAX_EFFORT:
            raise InvalidInputError(f"wrench must lie within ±{MAX_EFFORT:g} [N, N·m], got "
                                    f"{w.tolist()}")
        G, n, C, lo, hi = self._G, self._n, self._C, self._lo, self._hi
        # Every input is checked (and every map computed) before the kept rows change.
        maps = self._maps(q, T_hand_object, gravity_hand) if self._fingers else []
        for f, m in zip(self._fingers, maps, strict=True):
            col, rows = f["col"], f["rows"]
            C[rows, col:col + 3] = m["M"]
            lo[rows], hi[rows] = m["lo"] - m["c"], m["hi"] - m["c"]
            if f["human_idx"]:
                rows = f["human_rows"]
                C[rows, col:col + 3] = m["Mh"]
                lo[rows], hi[rows] = -self._budget - m["ch"], self._budget - m["ch"]
        if self._objective == "effort":
            H, g = 1e-6 * np.eye(n), np.zeros(n)
            for f, m in zip(self._fingers, maps, strict=True):
                scale = 1.0 / (m["hi"] - m["lo"])
                Ms = np.zeros((len(scale), n))
                Ms[:, f["col"]:f["col"] + 3] = m["M"] * scale[:, None]
                H += Ms.T @ Ms
                g += Ms.T @ (m["c"] * scale)
        else:
            H, g = np.eye(n), np.zeros(n)
        x, status = self._solve_qp(H, g, -w)
        feasible = x is not None and _satisfied(G, w, C, lo, hi, x)
        if not feasible:
            # proxsuite's infeasibility test is a heuristic and can flag feasible problems
            # near the edge: an LP with a slack on every inequality is the judge. If every
            # slack is zero the problem is feasible: re-solve the QP from the LP's point,
            # else keep that point.
            f_lp, binding, slack = _least_violation(G, w, C, lo, hi, self._names,
                                                    self._spans)
            if slack <= 1e-9:
                x2, status2 = _solve_qp(H, g, G, -w, C, lo, hi, x0=f_lp)
                if x2 is not None and _satisfied(G, w, C, lo, hi, x2):
                    x, status = x2, status2 + " (warm-started from the slack LP)"
                else:
                    x, status = f_lp, "feasible point of the slack LP (the QP did not converge)"
                feasible = True
            else:
                x = f_lp
                status = status if status != "solved" else "solved but constraints violated"
        if feasible:
            x = x - self._G_pinv @ (G @ x + w)  # polish the balance to machine precision
            r = C @ x
            active = np.minimum(r - lo, hi - r) <= 1e-7
            binding = tuple(self._names[b] for b in np.unique(self._block_of_row[active]))
        F = np.zeros((len(self._cs), max(self._sizes)))
        for i, size in enumerate(self._sizes):
            F[i, :size] = x[self._offsets[i]:self._offsets[i + 1]]
        tau_f, tau_e, margins, commands = {}, {}, {}, {}
        for f, m in zip(self._fingers, maps, strict=True):
            fi = x[f["col"]:f["col"] + 3]
            te = m["M"] @ fi + m["c"]
            tau_e[f["name"]] = te
            tau_f[f["name"]] = m["Mf"] @ fi + m["cf"]
            # Each drive's MotorCommand (drives.JointDrive.command, vectorised).
            motor = (te / f["kk"] + f["r_j"] * (m["qe"] - f["theta0"])) / f["r_m"] + f["offset"]
            margin = np.minimum(te - m["lo"], m["hi"] - te).tolist()
            saturated = ((motor < f["m_lo"]) | (motor > f["m_hi"])).tolist()
            commands[f["name"]] = tuple(map(MotorCommand, te.tolist(), (te / f["kk"]).tolist(),
                                            motor.tolist(), saturated, margin))
            margins.update(zip(f["joints"], margin, strict=True))
        return ForceDistribution(
            bool(feasible), binding, F, float(np.linalg.norm(G @ x + w)),
            _friction_margins(self._cs, F), tau_f, tau_e, margins, commands, status)

    def _maps(self, q, T_hand_object, gravity_hand) -> list[dict]:
        """Per finger: the affine maps f_i ↦ τ_f = M_f f_i + c_f, τ_exo = M f_i + c, ranges."""
        if q is None or T_hand_object is None:
            raise InvalidInputError("with hand_exo, give q (finger angles) and T_hand_object")
        if not isinstance(q, dict):
            raise InvalidInputError(
                f"q must be a dict of finger name to joint angles, got {type(q).__name__}")
        key = (T_hand_object.tobytes() if isinstance(T_hand_object, np.ndarray)
               and T_hand_object.dtype == np.float64 and T_hand_object.shape == (4, 4)
               else None)
        if key is None or key != self._pose_key:  # a pose seen last time is valid already
            try:
                T = rigid_transform(T_hand_object, "T_hand_object")
            except InvalidInputError as exc:
                raise InvalidInputError(
                    f"T_hand_object must be a finite 4x4 rigid transform: {exc}") from exc
            R_ho = T[:3, :3].copy()
        else:
            R_ho = self._R_ho
        g_hand = None if gravity_hand is None else as_vector(gravity_hand, 3, "gravity_hand",
                                                             "m/s²")
        if g_hand is not None and float(np.max(np.abs(g_hand))) > _MAX_GRAVITY:
            raise InvalidInputError(f"gravity_hand must lie within ±{_MAX_GRAVITY:g} [m/s²], got "
                                    f"{g_hand.tolist()}")
        out = []
        for f in self._fingers:
            name, finger = f["name"], f["finger"]
            if name not in q:
                raise InvalidInputError(f"q has no angles for finger '{name}'")
            qf = as_vector(q[name], finger.nq, f"q[{name!r}]", "rad")
            J = finger.jacobian(qf, point=self._point)  # (3, n) in the base frame
            Mf = J.T @ (f["R_bh"].T @ R_ho)  # τ_f = Jᵀ R_bhᵀ R_ho f_i + bias
            bias = PASSIVE_STIFFNESS * (qf - f["rest"])  # passive_torques
            if g_hand is not None:
                bias = bias + _link_gravity_into(f["model"], f["data"], qf, f["R_bh"].T @ g_hand)
            qe, Jfe = f["module"].exo_angles_and_jacobian(qf)
            M, cvec = Jfe.T @ Mf, Jfe.T @ bias
            # The drives' torque range at qe (drives.JointDrive.torque_range, vectorised).
            spring = f["r_j"] * (qe - f["theta0"])
            t_lo = f["kk"] * (f["r_m"] * (f["m_lo"] - f["offset"]) - spring)
            t_hi = f["kk"] * (f["r_m"] * (f["m_hi"] - f["offset"]) - spring)
            idx = f["human_idx"]
            Mh, ch = Mf[idx], bias[idx]
            if idx:
                A = f["module"].applied_map(qe)[idx]
                Mh, ch = Mh - A @ M, ch - A @ cvec
            out.append({"M": M, "c": cvec, "Mf": Mf, "cf": bias, "qe": qe, "lo": t_lo,
                        "hi": t_hi, "Mh": Mh, "ch": ch})
        self._pose_key, self._R_ho = key, R_ho  # remembered once every finger's map is made
        return out

    def _solve_qp(self, H, g, b):
        """Update the kept proxsuite QP and solve it from the previous answer."""
        import proxsuite

        if self._qp is None:
            qp = self._qp = proxsuite.proxqp.dense.QP(self._n, 6, self._C.shape[0])
            qp.settings.eps_abs = 1e-10
            qp.settings.eps_rel = 0.0
            qp.settings.max_iter = _MAX_ITER
            qp.init(H, g, self._G, b, self._C, self._lo, self._hi)
            qp.solve()
            # Later solves start from this answer (set only once there is one: proxsuite
            # crashes warm-starting from a result it does not have yet).
            qp.settings.initial_guess = (
                proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT)
            qp.settings.max_iter = _MAX_ITER
        else:
            qp = self._qp
            if self._objective == "effort":  # H and g follow the exo maps
                qp.update(H=H, g=g, b=b, C=self._C, l=self._lo, u=self._hi)
            else:  # H, g and G stay
                qp.update(b=b, C=self._C, l=self._lo, u=self._hi)
            qp.solve()
            if qp.results.info.status != proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED:
                # Warm-started from a neighbour's answer, proxsuite's infeasibility
                # heuristic fires on a third of feasible problems (measured): solve cold.
                qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.NO_INITIAL_GUESS
                qp.settings.max_iter = _MAX_ITER
                qp.solve()
                qp.settings.initial_guess = (
                    proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT)
                qp.settings.max_iter = _MAX_ITER
        status = str(qp.results.info.status).rsplit(".", 1)[-1]
        x = np.array(qp.results.x)
        if status != "PROXQP_SOLVED" or not np.isfinite(x).all():
            return None, status
        return _refine(H, g, self._G, b, self._C, self._lo, self._hi, x), "solved"


def heaviest_object(contacts, gravity: np.ndarray, *, com=(0.0, 0.0, 0.0),
                    disturbance=None, tol: float = 1e-4, max_mass: float = 100.0,
                    **options) -> tuple[float, ForceDistribution]:
    """The largest object mass [kg] the grasp can hold, by bisection on the weight.

    Parameters
    ----------
    contacts : sequence of Contact
        The grasp.
    gravity : array_like, shape (3,)
        Gravity's direction in the object frame.
    com : array_like, shape (3,)
        Centre of mass in the object frame [m].
    disturbance : array_like, shape (6,), optional
        Extra wrench on the object [N, N·m].
    tol : float
        Relative precision of the mass.
    max_mass : float
        Search bound [kg].
    **options
        Passed to :func:`distribute_forces` (``hand_exo``, ``q``, ``T_hand_object``, ...).

    Returns
    -------
    mass : float
        [kg] (0 when even a massless object cannot be held).
    limit : ForceDistribution
        The infeasible problem just above that mass: its ``binding`` names what limits it.
    """
    extra = np.zeros(6) if disturbance is None else as_vector(disturbance, 6, "disturbance")
    if float(np.max(np.abs(extra))) > MAX_EFFORT:
        raise InvalidInputError(f"disturbance must lie within ±{MAX_EFFORT:g} [N, N·m], got "
                                f"{extra.tolist()}")
    tol = as_float(tol, "tol", expect="a number in (0, 1)")
    if not 0.0 < tol < 1.0:  # any: the bisection stops after 200 halvings
        raise InvalidInputError(f"tol must be a number in (0, 1), got {tol!r}")
    max_mass = as_float(max_mass, "max_mass", "kg", expect="a finite number > 0")
    if not 0.0 < max_mass <= MAX_MASS:
        raise InvalidInputError(f"max_mass must be in (0, {MAX_MASS:g}] [kg], got {max_mass!r}")
    unit_vector(gravity, 3, "gravity")
    as_vector(com, 3, "com", "m")
    unknown = sorted(set(options) - _OPTIONS)
    if unknown:
        raise InvalidInputError(f"unknown options {unknown}; heaviest_object takes the options "
                                f"of distribute_forces: {', '.join(sorted(_OPTIONS))}")

    solve_options = {k: options.pop(k) for k in ("q", "T_hand_object", "gravity_hand")
                     if k in options}
    problem = ForceQP(contacts, **options)  # built once: only the weight changes

    def attempt(mass: float) -> ForceDistribution:
        return problem.solve(gravity_wrench(mass, gravity, com=com) + extra, **solve_options)

    if not attempt(0.0).feasible:
        return 0.0, attempt(0.0)
    lo, hi = 0.0, 0.1
    while attempt(hi).feasible:
        lo, hi = hi, 2.0 * hi
        if hi > max_mass:
            raise InvalidInputError(f"the grasp holds more than max_mass = {max_mass} kg")
    for _ in range(200):  # bisection halves the bracket: 200 steps reach any float tolerance
        if hi - lo <= tol * hi:
            break
        mid = 0.5 * (lo + hi)
        if attempt(mid).feasible:
            lo = mid
        else:
            hi = mid
    return lo, attempt(hi)


_OPTIONS = {"hand_exo", "q", "T_hand_object", "min_normal", "facets", "objective",
            "human_budget", "gravity_hand", "point", "branch"}


# ---------------------------------------------------------------------- internals
def _on(c) -> str:
    return f" ({c.finger})" if c.finger else ""


def _check_nonnegative(v, name: str, unit: str) -> None:
    if (isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.integer, np.floating))
            or not math.isfinite(v) or v < 0):
        raise InvalidInputError(f"{name} must be a finite number >= 0 [{unit}], got {v!r}")
    if v > MAX_EFFORT:
        raise InvalidInputError(f"{name} must be <= {MAX_EFFORT:g} [{unit}], got {v!r}")


def passive_torques(finger, q: np.ndarray) -> np.ndarray:
    """Torques that hold a finger's passive stiffness at posture ``q`` [N·m].

    K (q − q_rest) with K = :data:`PASSIVE_STIFFNESS` and q_rest = :data:`REST_POSTURE` for
    every flexion joint, 0 for the ab/ad joints.
    """
    from ..hand.finger import Finger

    instance(finger, Finger, "finger", "an exohand.Finger")
    qv, single = as_batch(q, finger.nq, "q", "rad", bound=1e6)
    rest = np.array([0.0 if n.endswith("_abad") else REST_POSTURE for n in finger.joint_names])
    out = PASSIVE_STIFFNESS * (qv - rest)
    return out[0] if single else out


def _link_gravity_into(model, data, q, g_base) -> np.ndarray:
    """Joint torques that hold the finger's links against gravity ``g_base`` [N·m].

    ``model`` is the solver's own copy of the finger's model: setting its gravity touches
    nothing shared.
    """
    import pinocchio as pin

    model.gravity = pin.Motion(np.asarray(g_base, dtype=float), np.zeros(3))
    return np.array(pin.computeGeneralizedGravity(model, data, q))


def _friction_margins(cs, F) -> np.ndarray:
    """:func:`~exohand.grasp.friction_margin` of every contact, without re-validating."""
    N = np.array([c.normal for c in cs])
    fn = np.einsum("ij,ij->i", F[:, :3], N)
    ft = F[:, :3] - fn[:, None] * N
    out = np.array([c.mu for c in cs]) * fn - np.sqrt(np.einsum("ij,ij->i", ft, ft))
    out = np.where(fn < 0.0, np.minimum(out, fn), out)
    for i, c in enumerate(cs):
        if c.model == "soft":
            out[i] = min(out[i], fn[i] - abs(float(F[i, 3])) / c.torsion if c.torsion > 0.0
                         else -abs(float(F[i, 3])))
    return out


def _solve_qp(H, g, A, b, C, lo, hi, x0=None):
    import proxsuite

    n = H.shape[0]
    qp = proxsuite.proxqp.dense.QP(n, A.shape[0], C.shape[0])
    qp.settings.eps_abs = 1e-10
    qp.settings.eps_rel = 0.0
    qp.settings.max_iter = _MAX_ITER
    if x0 is not None:
        qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START
    qp.init(H, g, A, b, C, lo, hi)
    if x0 is None:
        qp.solve()
    else:
        qp.solve(np.asarray(x0, dtype=float), np.zeros(A.shape[0]), np.zeros(C.shape[0]))
    status = str(qp.results.info.status).rsplit(".", 1)[-1]
    x = np.array(qp.results.x)
    if status != "PROXQP_SOLVED" or not np.isfinite(x).all():
        return None, status
    return _refine(H, g, A, b, C, lo, hi, x), "solved"


# [N, N·m] a row this close to its bound at proxsuite's answer counts as active: tried in turn
# (proxsuite's 1e-10 is absolute on the scaled problem, so a row's slack lands anywhere below
# about 1e-8 at an active bound; measured on the tripod plans).
_ACTIVE = (1e-9, 1e-8, 1e-7, 1e-6)


def _refine(H, g, A, b, C, lo, hi, x) -> np.ndarray:
    """The QP's answer made reproducible: the exact optimum on proxsuite's active set.

    proxsuite's last bits depend on where its buffers land in memory (measured: the same QP
    gives answers 1–2 ULP apart in two processes, with the environment or ``PYTHONHASHSEED``
    the only difference). The rows active at its answer and the equalities fix the optimum
    through the KKT system ``[[H, Aₐᵀ], [Aₐ, 0]] (x, λ) = (−g, bₐ)``, solved here by an SVD
    least squares (numpy: deterministic, and exact for dependent active rows) — a function of
    the problem's bits and the discrete active set only. Active means within each tolerance of
    :data:`_ACTIVE` in turn; the first refined point that satisfies every constraint within
    1e-9 and lies within 1e-6 of proxsuite's answer (the same optimum) is returned, else
    proxsuite's answer (a degenerate face; not met in the tests).
    """
    r = C @ x
    n = H.shape[0]
    tried = None
    for tol in _ACTIVE:
        at_hi = hi - r <= tol
        at_lo = (r - lo <= tol) & ~at_hi  # an equality row (lo = hi) once
        rows = np.flatnonzero(at_hi | at_lo)
        if tried is not None and np.array_equal(rows, tried):
            continue
        tried = rows
        Aa = np.vstack([A, C[rows]])
        ba = np.concatenate([b, np.where(at_hi[rows], hi[rows], lo[rows])])
        m = Aa.shape[0]
        K = np.zeros((n + m, n + m))
        K[:n, :n], K[:n, n:], K[n:, :n] = H, Aa.T, Aa
        x_star = np.linalg.lstsq(K, np.concatenate([-g, ba]), rcond=None)[0][:n]
        r_star = C @ x_star
        if (np.all(np.isfinite(x_star)) and float(np.max(np.abs(x_star - x))) <= 1e-6
                and float(np.max(np.abs(A @ x_star - b))) <= 1e-9
                and np.all(r_star <= hi + 1e-9) and np.all(r_star >= lo - 1e-9)):
            return x_star
    return x


def _satisfied(G, w, C, lo, hi, x) -> bool:
    return bool(np.linalg.norm(G @ x + w) <= 1e-6 and np.all(C @ x <= hi + 1e-7)
                and np.all(C @ x >= lo - 1e-7))


def _least_violation(G, w, Cx, lo, hi, names, spans):
    """The forces that violate the inequalities least (a slack on each), and what binds.

    An LP (scipy's HiGHS: robust where an infeasible QP is not): minimise Σ s subject to
    G f = −w and l − s ≤ C f ≤ u + s, s ≥ 0; the groups whose slack stays above 1e-9 bind,
    most violated first. If G f = −w itself has no solution, the wrench balance binds.
    Returns the forces, the binding groups and the total slack (0: feasible).
    """
    from scipy.optimize import linprog

    n = G.shape[1]
    rows = Cx.shape[0]
    eye = np.eye(rows)
    fin_hi, fin_lo = hi < _BIG, lo > -_BIG
    A_ub = np.vstack([np.hstack([Cx, -eye])[fin_hi], np.hstack([-Cx, -eye])[fin_lo]])
    b_ub = np.concatenate([hi[fin_hi], -lo[fin_lo]])
    res = linprog(np.concatenate([np.zeros(n), np.ones(rows)]), A_ub=A_ub, b_ub=b_ub,
                  A_eq=np.hstack([G, np.zeros((6, rows))]), b_eq=-w,
                  bounds=[(None, None)] * n + [(0.0, None)] * rows, method="highs")
    if res.status != 0:
        f = np.linalg.lstsq(G, -w, rcond=None)[0]
        return f, ("wrench balance (G f = −w has no solution with these contacts)",), np.inf
    f, slack = res.x[:n], res.x[n:]
    binding = []
    for b, row, k in spans:
        worst = float(np.max(slack[row:row + k]))
        if worst > 1e-9:
            binding.append((worst, names[b]))
    binding.sort(reverse=True)
    return f, tuple(name for _, name in binding), float(np.sum(slack))
