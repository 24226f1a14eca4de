"""Everyday objects to grasp, made by code from documented dimensions (data only).

Each entry of :data:`OBJECTS` gives a shape (a primitive of :mod:`exohand.grasp.objects`, or a
mesh file of this folder), its dimensions in SI, its mass, and where every number comes from:
[R] a standard or a product datasheet, [E] an estimate (measured on one household item or a
typical value). The object frame: centred on the shape (a mesh: on its file's origin), z along
its axis of symmetry. :func:`exohand.grasp.objects.load` builds the object from its entry.

The two mesh files are written by :func:`exohand.models.objects.meshes.write_meshes` (an egg as
a revolved Hügelschäffer profile, a mug with a handle as a watertight union); a regeneration
test rebuilds them and compares. ``pieces/`` holds the non-convex mug's convex pieces for
MuJoCo (CoACD's, by :func:`exohand.grasp.objects.write_shipped_pieces`; a regeneration test
reruns it), named by the mesh's hash.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["FOLDER", "OBJECTS", "mesh_path"]

FOLDER = Path(__file__).resolve().parent

_LB = 0.45359237  # [kg] per pound (exact, by definition)
_OZ = _LB / 16.0  # [kg] per avoirdupois ounce
_IN = 0.0254  # [m] per inch (exact)

OBJECTS: dict[str, dict] = {
    "tennis_ball": {
        "shape": "sphere", "dimensions": {"radius_m": 0.5 * 0.0670}, "mass_kg": 0.0577,
        "sources": {"radius": "[R] ITF Rules of Tennis, Appendix I: diameter 6.54-6.86 cm "
                              "(the middle, 6.70 cm)",
                    "mass": "[R] ITF Rules of Tennis, Appendix I: 56.0-59.4 g (the middle)"}},
    "golf_ball": {
        "shape": "sphere", "dimensions": {"radius_m": 0.5 * 1.680 * _IN},
        "mass_kg": 1.620 * _OZ,
        "sources": {"radius": "[R] Rules of Golf, Equipment Rules: diameter >= 1.680 in",
                    "mass": "[R] Rules of Golf, Equipment Rules: weight <= 1.620 oz"}},
    "table_tennis_ball": {
        "shape": "sphere", "dimensions": {"radius_m": 0.020}, "mass_kg": 0.0027,
        "sources": {"radius": "[R] ITTF Handbook, Laws of Table Tennis 2.3: 40 mm diameter",
                    "mass": "[R] ITTF Handbook, Laws of Table Tennis 2.3: 2.7 g"}},
    "baseball": {
        "shape": "sphere", "dimensions": {"radius_m": 9.125 * _IN / (2.0 * 3.141592653589793)},
        "mass_kg": 5.125 * _OZ,
        "sources": {"radius": "[R] MLB Official Baseball Rules 3.01: circumference 9-9 1/4 "
                              "in (the middle)",
                    "mass": "[R] MLB Official Baseball Rules 3.01: 5-5 1/4 oz (the middle)"}},
    "egg_ellipsoid": {
        "shape": "ellipsoid", "dimensions": {"radii_m": [0.0215, 0.0215, 0.0285]},
        "mass_kg": 2.0 * _OZ,
        "sources": {"radii": "[E] a large hen's egg, 57 mm x 43 mm",
                    "mass": "[R] USDA AMS egg grading (large: 24 oz a dozen, 2 oz each)"}},
    "egg": {
        "mesh": "egg.obj", "mass_kg": 2.0 * _OZ,
        "dimensions": {"length_m": 0.057, "breadth_m": 0.043, "shift_m": 0.002},
        "sources": {"shape": "[E] Hügelschäffer's egg curve, 57 mm long, 43 mm broad, its "
                             "broadest section 2 mm towards the blunt end (+z)",
                    "mass": "[R] USDA AMS egg grading (large: 2 oz each)"}},
    "can": {
        "shape": "cylinder", "dimensions": {"radius_m": 0.5 * (2.0 + 11.0 / 16.0) * _IN,
                                            "length_m": (4.0 + 13.0 / 16.0) * _IN},
        "mass_kg": 0.370,
        "sources": {"size": "[R] US can-size code 211 x 413 of the 12 fl oz (355 mL) "
                            "beverage can: 2 11/16 in x 4 13/16 in",
                    "mass": "[E] 355 mL of soft drink (1.00-1.04 g/mL) and a 13 g can"}},
    "mug_body": {
        "shape": "cylinder", "dimensions": {"radius_m": 0.041, "length_m": 0.095},
        "mass_kg": 0.330,
        "sources": {"size": "[E] an 11 oz ceramic mug, 82 mm across, 95 mm tall",
                    "mass": "[E] the same mug, empty"}},
    "mug": {
        "mesh": "mug.stl", "mass_kg": 0.330,
        "dimensions": {"radius_m": 0.041, "height_m": 0.095, "wall_m": 0.005,
                       "bottom_m": 0.008, "handle_radius_m": 0.024,
                       "handle_thickness_m": 0.010},
        "sources": {"shape": "[E] the 11 oz mug of mug_body, hollow (5 mm wall, 8 mm bottom) "
                             "with a D-shaped handle (24 mm arc, 10 mm thick); its frame at "
                             "the centre of its bottom face, z up, the handle on +x",
                    "mass": "[E] the same mug, empty"}},
    "small_bottle": {
        "shape": "capsule", "dimensions": {"radius_m": 0.0325, "length_m": 0.140},
        "mass_kg": 0.510,
        "sources": {"size": "[E] a 500 mL PET water bottle, 65 mm across, 205 mm tall (as a "
                            "capsule)",
                    "mass": "[E] 500 g of water and a 10 g bottle"}},
    "aa_battery": {
        "shape": "cylinder", "dimensions": {"radius_m": 0.5 * 0.0140, "length_m": 0.0500},
        "mass_kg": 0.023,
        "sources": {"size": "[R] IEC 60086-2 (LR6/R6): diameter 13.5-14.5 mm, height "
                            "49.2-50.5 mm (about the middle)",
                    "mass": "[R] Energizer E91 datasheet: 23 g"}},
    "pen": {
        "shape": "cylinder", "dimensions": {"radius_m": 0.0040, "length_m": 0.149},
        "mass_kg": 0.0058,
        "sources": {"size": "[E] a disposable ballpoint pen with its cap, 8 mm across, "
                            "149 mm long",
                    "mass": "[E] the same pen"}},
    "marker": {
        "shape": "cylinder", "dimensions": {"radius_m": 0.0075, "length_m": 0.137},
        "mass_kg": 0.015,
        "sources": {"size": "[E] a permanent marker with its cap, 15 mm across, 137 mm long",
                    "mass": "[E] the same marker"}},
    "card": {
        "shape": "box", "dimensions": {"size_m": [0.08560, 0.05398, 0.00076]},
        "mass_kg": 0.0050,
        "sources": {"size": "[R] ISO/IEC 7810 ID-1: 85.60 x 53.98 x 0.76 mm",
                    "mass": "[E] PVC (1.38 g/cm³) of that size: 4.8 g, with chip 5 g"}},
    "key": {
        "shape": "box", "dimensions": {"size_m": [0.055, 0.022, 0.0025]},
        "mass_kg": 0.008,
        "sources": {"size": "[E] a house key's blade and bow as one plate, 55 x 22 x 2.5 mm",
                    "mass": "[E] brass (8.5 g/cm³) of about that volume"}},
    "matchbox": {
        "shape": "box", "dimensions": {"size_m": [0.053, 0.036, 0.016]},
        "mass_kg": 0.010,
        "sources": {"size": "[E] a household safety-match box, 53 x 36 x 16 mm",
                    "mass": "[E] the same box, full"}},
    "die": {
        "shape": "box", "dimensions": {"size_m": [0.016, 0.016, 0.016]}, "mass_kg": 0.0035,
        "sources": {"size": "[E] a 16 mm gaming die", "mass": "[E] acrylic, 3.5 g"}},
}


def mesh_path(name: str) -> Path:
    """The file of a mesh object of :data:`OBJECTS` (in this folder)."""
    return FOLDER / OBJECTS[name]["mesh"]
