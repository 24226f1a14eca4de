"""How much ε_L1 and force closure move when a grasp's contacts are built anew in a rotated frame.

400 random three-contact grasps on a 30 mm sphere (μ 0.3–1, seed 0), each written in the
object frame and, built anew, in a randomly rotated one: the contacts' default tangents
(``grasp.contacts.default_tangent``) then differ, so the inscribed pyramids turn and ε with
them (``Contact.moved`` would carry the tangents: ε the same to 1e-9). Prints the largest
relative change of ε over the grasps in closure in both frames and how many grasps' force
closure flips (`docs/guides/grasp.md`):

    python benchmarks/epsilon_frame.py
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from exohand import grasp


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


if __name__ == "__main__":
    main()
