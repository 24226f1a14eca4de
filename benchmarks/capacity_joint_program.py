"""One joint program for the capacity, against the six it solves now (issue 20's 1 ms lever).

``grasp.capacity`` solves one Clarabel program per disturbance (max m under that load). Its
answer is the least of those upper ends, which one program gives too: every disturbance's
forces as a block of their own, the mass shared, max m. This script captures the six programs
``capacity`` builds for the benchmark's tripod (``compare_grasp.py``'s grasp through the exo),
stacks them into that joint program, checks that it gives the same capacity, and times, on the
same machine in the same run, a Clarabel build and a solve of each:

    python benchmarks/capacity_joint_program.py
"""

from __future__ import annotations

import clarabel
import numpy as np
import scipy.sparse as sp
from _grasps import tripod  # benchmarks/ is on sys.path when run as a script
from _timing import per_call_us

from exohand import grasp
from exohand.grasp import forces as F

CALLS = 50  # timed calls per number (after 5 warm-up calls)


def main() -> None:
    _, hx, q, T, cs = tripod()
    options = {"gravity": [0, -9.81, 0], "hand_exo": hx, "q": q, "T_hand_object": T}

    captured = []  # (program, A's values, b) of every solve capacity() makes
    run = F._Program.run

    def capture(self, data, b, pdata, qv, A=None, *, check=True):
        captured.append((self, data.copy(), b.copy(), qv.copy()))
        return run(self, data, b, pdata, qv, A, check=check)

    F._Program.run = capture
    try:
        cap = grasp.capacity(cs, **options)
    finally:
        F._Program.run = run
    prog = captured[0][0]
    n, (rows, cols) = prog.base.n, prog.shape
    highs = [(d, b) for p, d, b, qv in captured if p is prog and qv[n] < 0.0]  # the max m ones
    others = [j for j in range(cols) if j != n]
    k = len(highs)
    A = np.zeros((k * rows, k * (cols - 1) + 1))
    b = np.zeros(k * rows)
    for i, (data, bi) in enumerate(highs):
        Ai = sp.csc_matrix((data, prog.rows, prog.indptr), shape=prog.shape).toarray()
        A[i * rows:(i + 1) * rows, i * (cols - 1):(i + 1) * (cols - 1)] = Ai[:, others]
        A[i * rows:(i + 1) * rows, -1] = Ai[:, n]  # the shared mass
        b[i * rows:(i + 1) * rows] = bi
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.presolve_enable = False  # as grasp.forces builds its solvers
    settings.iterative_refinement_enable = False
    nj = A.shape[1]
    qj = np.zeros(nj)
    qj[-1] = -1.0
    Pj, Aj = sp.csc_matrix((nj, nj)), sp.csc_matrix(A)
    cones = list(prog.cones) * k
    joint = clarabel.DefaultSolver(Pj, qj, Aj, b, cones, settings)
    sol = joint.solve()
    qs = np.zeros(cols)
    qs[n] = -1.0
    A0 = sp.csc_matrix((highs[0][0], prog.rows, prog.indptr), shape=prog.shape)
    single = clarabel.DefaultSolver(sp.csc_matrix((cols, cols)), qs, A0, highs[0][1],
                                    prog.cones, settings)
    print(f"capacity(): {1e3 * cap.mass:.6f} g ({cap.direction}), {len(captured)} programs "
          f"({k} on the upper ends); the joint program: {1e3 * sol.x[-1]:.6f} g, "
          f"{sol.status}, {sol.iterations} iterations; {k} blocks of {rows} rows × {cols - 1} "
          f"forces, one mass")
    Z = sp.csc_matrix((cols, cols))
    times = {
        "build": (per_call_us(lambda: clarabel.DefaultSolver(Z, qs, A0, highs[0][1], prog.cones,
                                                             settings), CALLS, warmup=5),
                  per_call_us(lambda: clarabel.DefaultSolver(Pj, qj, Aj, b, cones, settings),
                              CALLS, warmup=5)),
        "solve": (per_call_us(single.solve, CALLS, warmup=5),
                  per_call_us(joint.solve, CALLS, warmup=5)),
    }
    print("| Clarabel | one program (of the six) [µs] | the joint program [µs] |")
    print("| --- | ---: | ---: |")
    for what, (one, both) in times.items():
        print(f"| {what} | {one:.0f} | {both:.0f} |")

if __name__ == "__main__":
    main()
