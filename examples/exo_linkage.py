"""The exoskeleton linkage: exo ↔ finger angles, the coupling, torques, and the URDF check.

Run: python examples/exo_linkage.py
"""

import numpy as np

import exohand as eh
from exohand import assets
from exohand.exo.loops import ClosedLoopModel


def main() -> None:
    index = eh.Hand.default().finger("index")
    exo = eh.FingerExo.maestro(index)  # all four exo joints actuated (seed §II.B)
    qf = np.radians([5.0, 30.0, 40.0, 20.0])  # finger ab/ad, MCP, PIP, DIP [rad]

    qe = exo.exo_angles(qf)  # closed-form inverse [rad]
    print("exo angles [deg]:", np.degrees(qe).round(3))
    print("slide [mm]:", round(1e3 * exo.slide(qe), 3))
    print("transmission angles [deg]:", np.degrees(exo.transmission_angles(qf)).round(1))

    J = exo.jacobian(qe)  # ∂θ_f/∂θ_exo (seed Eq. 5)
    print("interaction Jacobian:\n", J.round(4))
    moved = qe + np.radians([0.0, 5.0, 0.0, 0.0])  # move only the exo MCP by 5°
    print("finger PIP moves by [deg]:",
          round(float(np.degrees(exo.finger_angles(moved)[2] - qf[2])), 3))

    tau_exo = np.array([0.0, 0.05, 0.03, 0.01])  # [N·m]
    print("finger torques [N·m]:", exo.finger_torques(qe, tau_exo).round(5))  # seed Eq. 6

    # The same loops closed numerically on the URDF, with the exo joints held.
    loops = ClosedLoopModel.from_urdf(assets.urdf_path("index_exo"))
    start = loops.configuration({name: qe[i] for i, name in enumerate(exo.joint_names)})
    closed = loops.close(start, fixed=exo.joint_names)
    values = loops.values(closed.q)
    err = max(abs(values[j] - q) for j, q in zip(index.joint_names, qf, strict=True))
    print(f"Pinocchio closure: {closed.iterations} iterations, residual {closed.residual:.1e} m, "
          f"|finger angles − closed form| = {err:.1e} rad")

    maestro = eh.FingerExo.maestro(index, actuated=("mcp", "pip"))  # the Maestro as built
    print("2x2 map of the Maestro as built:\n", maestro.jacobian(qe[1:3]).round(4))


if __name__ == "__main__":
    main()
