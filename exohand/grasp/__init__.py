"""Multi-finger grasp analysis through the exoskeleton.

Contacts and the grasp map (:mod:`.contacts`), grasp quality (:mod:`.quality`), and the
contact-force distribution that a hand wearing the exoskeleton can realise within its actuator
limits (:mod:`.forces`). Conventions (Prattichizzo & Trinkle, *Springer Handbook of Robotics*,
"Grasping"): a contact's force is the force the finger applies **to the object**, written in the
object frame as (f_x, f_y, f_z), followed for a soft finger by its moment about the contact
normal; the normal points into the object; the grasp matrix G maps contact forces to the
object wrench (force, torque about the object frame's origin).
"""

from .contacts import Contact, friction_cone_edges, friction_margin, grasp_matrix, in_cone
from .forces import ForceDistribution, ForceQP, distribute_forces, gravity_wrench, heaviest_object
from .objects import Box, Cylinder, Sphere
from .physics import GraspCheck, check_grasp
from .planner import GraspPlan, GraspPlans, plan_grasps
from .quality import (
    ferrari_canny,
    force_closure,
    grasp_isotropy,
    hand_manipulability,
    min_singular_value,
)

__all__ = [
    "Box",
    "Contact",
    "Cylinder",
    "GraspCheck",
    "GraspPlan",
    "GraspPlans",
    "Sphere",
    "ForceDistribution",
    "ForceQP",
    "check_grasp",
    "distribute_forces",
    "ferrari_canny",
    "force_closure",
    "friction_cone_edges",
    "friction_margin",
    "gravity_wrench",
    "grasp_isotropy",
    "grasp_matrix",
    "hand_manipulability",
    "heaviest_object",
    "in_cone",
    "min_singular_value",
    "plan_grasps",
]
