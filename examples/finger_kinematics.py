"""Finger kinematics in five steps: load the hand, FK, Jacobian, torque → force, force → torque.

Run: python examples/finger_kinematics.py
"""

import numpy as np

import exohand as eh


def main() -> None:
    hand = eh.Hand.default()  # HL 0.19 m, HB 0.085 m, right hand
    index = hand.finger("index")
    q = np.radians([5.0, 30.0, 40.0, 20.0])  # MCP ab/ad, MCP f/e, PIP, DIP [rad]

    p = index.fingertip(q)  # [m] in index_base (x distal, y palmar, z radial)
    J = index.jacobian(q)  # [m/rad], 3x4
    print("fingertip [mm]:", np.round(p * 1e3, 3))
    print("distal flexion [deg]:", round(float(np.degrees(index.distal_flexion(q))), 2))
    print("Jacobian [m/rad]:\n", np.round(J, 5))

    tau = np.array([0.0, 0.10, 0.05, 0.02])  # [N·m]
    f = index.fingertip_force(q, tau)  # seed Eq. 3: (Jᵀ)† τ  [N]
    print("fingertip force from tau [N]:", np.round(f, 4))

    f_press = np.array([0.0, 0.5, 0.0])  # press 0.5 N palmar (a touchscreen tap) [N]
    print("torques for a 0.5 N press [N·m]:", np.round(index.joint_torques(q, f_press), 5))

    # A batch of 10^4 postures goes through the vectorised closed form in one call.
    qs = index.random_configurations(10_000, rng=np.random.default_rng(0))
    reach = np.linalg.norm(index.fingertip(qs), axis=1)
    print(f"reach over 10^4 postures: {reach.min() * 1e3:.1f} … {reach.max() * 1e3:.1f} mm")


if __name__ == "__main__":
    main()
