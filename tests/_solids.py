"""Small solids the tests build by hand."""

import numpy as np


def l_prism(a: float) -> tuple[np.ndarray, np.ndarray]:
    """An L-shaped prism (non-convex): arms 2.5 a long, a wide, a tall; (vertices, outward faces).

    The outline's outer corner at the origin; both caps fanned from it (the L is star-shaped
    from that corner, so every fan triangle lies inside it).
    """
    outline = a * np.array([[0, 0], [2.5, 0], [2.5, 1], [1, 1], [1, 2.5], [0, 2.5]])
    n = len(outline)
    V = np.vstack([np.c_[outline, np.zeros(n)], np.c_[outline, np.full(n, a)]])
    fan = [(0, i, i + 1) for i in range(1, n - 1)]
    F = [(0, k, j) for _, j, k in fan] + [(0 + n, j + n, k + n) for _, j, k in fan]
    for i in range(n):  # the sides, outward
        j = (i + 1) % n
        F += [(i, j, j + n), (i, j + n, i + n)]
    return V, np.array(F)
