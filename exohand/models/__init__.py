"""The shipped models: the entry point that writes every URDF of ``urdf/`` (finger, hand, exo)."""

from .urdfs import urdf_readme, write_urdfs

__all__ = ["urdf_readme", "write_urdfs"]
