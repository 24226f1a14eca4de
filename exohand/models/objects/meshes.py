"""Write the object set's two mesh files from code: an egg (OBJ) and a mug with a handle (STL).

Run: python -m exohand.models.objects.meshes  (rewrites ``egg.obj`` and ``mug.stl`` here).

* The egg is Hügelschäffer's egg curve revolved about z:
  ρ(z) = (B/2) √((L² − 4z²) / (L² − 8wz + 4w²)), z ∈ [−L/2, L/2] (its broadest section
  about w towards +z, the blunt end), with L, B, w from
  :data:`~exohand.models.objects.OBJECTS` ``["egg"]``.
  Rings at z = −(L/2) cos φ (dense at the poles), 32 points each: watertight by construction.
* The mug is a solid of revolution (outer wall, rim, inner wall, inner bottom) united with a
  D-shaped handle — a torus cut where it would enter the wall's inner half — by manifold3d,
  whose booleans return a watertight manifold (a dev-only dependency: the committed file is
  what the package reads).

Both files are small (≈ 50 and ≈ 120 kB) and written byte for byte the same on every run.
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np

from . import FOLDER, OBJECTS

__all__ = ["egg_mesh", "mug_mesh", "write_meshes"]


def egg_mesh(rings: int = 24, segments: int = 32) -> tuple[np.ndarray, np.ndarray]:
    """Vertices [m] (n, 3) and outward faces (k, 3) of the egg."""
    d = OBJECTS["egg"]["dimensions"]
    L, B, w = d["length_m"], d["breadth_m"], d["shift_m"]
    phi = np.pi * np.arange(1, rings) / rings
    z = -0.5 * L * np.cos(phi)
    rho = 0.5 * B * np.sqrt((L ** 2 - 4.0 * z ** 2) / (L ** 2 - 8.0 * w * z + 4.0 * w ** 2))
    theta = 2.0 * np.pi * np.arange(segments) / segments
    ring = np.stack([np.outer(rho, np.cos(theta)), np.outer(rho, np.sin(theta)),
                     np.repeat(z[:, None], segments, axis=1)], axis=-1).reshape(-1, 3)
    V = np.vstack([[0.0, 0.0, -0.5 * L], ring, [0.0, 0.0, 0.5 * L]])
    top = len(V) - 1
    faces = []
    for k in range(segments):  # the bottom fan, wound outwards (normal −z)
        faces.append((0, 1 + (k + 1) % segments, 1 + k))
    for j in range(rings - 2):
        a, b = 1 + j * segments, 1 + (j + 1) * segments
        for k in range(segments):
            k1 = (k + 1) % segments
            faces.append((a + k, a + k1, b + k1))
            faces.append((a + k, b + k1, b + k))
    last = 1 + (rings - 2) * segments
    for k in range(segments):
        faces.append((last + k, last + (k + 1) % segments, top))
    return V, np.array(faces, dtype=np.int64)


def mug_mesh(segments: int = 48) -> tuple[np.ndarray, np.ndarray]:
    """Vertices [m] and outward faces of the mug (manifold3d's union; a dev dependency)."""
    from manifold3d import CrossSection, Manifold

    d = OBJECTS["mug"]["dimensions"]
    R, H, t, b = d["radius_m"], d["height_m"], d["wall_m"], d["bottom_m"]
    rh, th = d["handle_radius_m"], 0.5 * d["handle_thickness_m"]
    profile = CrossSection([[(0.0, 0.0), (R, 0.0), (R, H), (R - t, H), (R - t, b), (0.0, b)]])
    body = Manifold.revolve(profile, circular_segments=segments)
    # The handle: a torus (tube radius th about a circle of radius rh) in the xz-plane, its
    # centre just outside the wall at mid-height; the part inside x < R − t/2 is cut off, so
    # its ends stop in the wall and the union is one solid.
    tube = CrossSection.circle(th, circular_segments=16).translate((rh, 0.0))
    torus = Manifold.revolve(tube, circular_segments=segments).rotate((90.0, 0.0, 0.0))
    torus = torus.translate((R + rh - 2.0 * th, 0.0, 0.5 * H))
    keep = Manifold.cube((R + 2.0 * rh + 4.0 * th, 4.0 * th, H + 4.0 * rh),
                         center=False).translate((R - 0.5 * t, -2.0 * th, -2.0 * rh))
    mug = body + (torus ^ keep)
    mesh = mug.to_mesh()
    V = np.asarray(mesh.vert_properties, dtype=float)[:, :3]
    F = np.asarray(mesh.tri_verts, dtype=np.int64)
    return V, F


def _obj_text(V: np.ndarray, F: np.ndarray) -> str:
    lines = ["# exohand.models.objects.meshes: the egg (Hügelschäffer curve), metres"]
    lines += [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in V]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in F]
    return "\n".join(lines) + "\n"


def _stl_bytes(V: np.ndarray, F: np.ndarray) -> bytes:
    tri = V[F].astype(np.float32)
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]).astype(np.float64)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    record = np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])
    data = np.zeros(len(F), dtype=record)
    data["n"], data["v"] = n.astype(np.float32), tri
    header = b"exohand.models.objects.meshes: the mug, metres".ljust(80, b" ")
    return header + struct.pack("<I", len(F)) + data.tobytes()


def write_meshes(out_dir: str | Path = FOLDER) -> list[Path]:
    """Write ``egg.obj`` and ``mug.stl`` into ``out_dir``; return the files."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    egg, mug = out / "egg.obj", out / "mug.stl"
    egg.write_text(_obj_text(*egg_mesh()), encoding="utf-8")
    mug.write_bytes(_stl_bytes(*mug_mesh()))
    return [egg, mug]


if __name__ == "__main__":  # pragma: no cover - the script entry point
    for path in write_meshes():
        print(f"wrote {path} ({path.stat().st_size} bytes)")
