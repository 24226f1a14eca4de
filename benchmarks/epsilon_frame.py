"""How much ε_L1 and force closure move when a grasp's contacts are built anew in a rotated frame.

400 random three-contact grasps on a 30 mm sphere (μ 0.3–1, seed 0), each written in the
object frame and, built anew, in a randomly rotated one: the contacts' default tangents
(``grasp.contacts.default_tangent``) then differ, so the inscribed pyramids turn and ε with
them (``Contact.moved`` would carry the tangents: ε the same to 1e-9). Prints the largest
relative change of ε over the grasps in closure in both frames and how many grasps' force
closure flips (`docs/guides/grasp.md`).

Then the planner (``grasp.plan_grasps``, a bare right hand, a tripod on a 25 mm sphere at a
given pose, 6 candidates, seed 0), whose contacts take their first tangent from the hand
(along the touching distal phalanx, ``exohand.grasp.planner._hand_tangent``), and the same
planner with the default tangent of each contact's object-frame normal instead (the
"before"): the largest relative change of a plan's ε over three random rotations of the
object frame, and between a right hand's plans and a left hand's on the mirrored pose.

    python benchmarks/epsilon_frame.py
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

import exohand as eh
from exohand import grasp
from exohand.grasp import planner


def _eps(hand, obj, T) -> np.ndarray:
    plans = grasp.plan_grasps(hand, obj, T_hand_object=T, samples=6, seed=0, keep=1)
    return np.array([p.quality["epsilon_l1"] for p in plans])


def planner_frames() -> None:
    """The planner's ε in rotated object frames and on the mirrored left hand, both tangents."""
    right, left = eh.Hand.default(), eh.Hand.from_dimensions(side="left")
    ball = grasp.Sphere(radius=0.025, mass=0.02)
    T = np.eye(4)
    T[:3, 3] = (0.09, 0.06, 0.01)
    M = np.diag([1.0, 1.0, -1.0, 1.0])  # a left hand is the right one mirrored through z
    shipped = planner.Contact

    def default(*args, tangent=None, **kwargs):  # the "before": Contact's own default tangent
        return shipped(*args, **kwargs)

    for label, contact in (("hand tangents (shipped)", shipped),
                           ("each normal's default tangent", default)):
        planner.Contact = contact
        try:
            eps = _eps(right, ball, T)
            turned = 0.0
            for s in range(3):
                Tr = T.copy()
                Tr[:3, :3] = Rotation.random(random_state=s).as_matrix()
                turned = max(turned, float(np.max(np.abs(_eps(right, ball, Tr) / eps - 1.0))))
            mirrored = float(np.max(np.abs(_eps(left, ball, M @ T @ M) / eps - 1.0)))
        finally:
            planner.Contact = shipped
        print(f"planner, {label}: {len(eps)} plans; ε's largest relative change in a rotated "
              f"frame {turned:.1e}, on the mirrored left hand {mirrored:.1e}")


def main() -> None:
    rng = np.random.default_rng(0)
    worst, flips, both = 0.0, 0, 0
    for _ in range(400):
        P = rng.normal(size=(3, 3))
        P = 0.03 * P / np.linalg.norm(P, axis=1)[:, None]
        mu = rng.uniform(0.3, 1.0)
        R = Rotation.random(random_state=rng).as_matrix()
        a = [grasp.Contact(p, -p / np.linalg.norm(p), mu=mu) for p in P]
        b = [grasp.Contact(R @ p, -(R @ p) / np.linalg.norm(p), mu=mu) for p in P]
        ea, eb = grasp.ferrari_canny(a), grasp.ferrari_canny(b)
        flips += grasp.force_closure(a) != grasp.force_closure(b)
        if ea > 0.0 and eb > 0.0:
            worst = max(worst, abs(ea - eb) / ea)
            both += 1
    print(f"in closure in both frames: {both} of 400; the largest relative change of ε_L1: "
          f"{100 * worst:.0f} %; force closure flips in {flips} of 400")
    planner_frames()


if __name__ == "__main__":
    main()
