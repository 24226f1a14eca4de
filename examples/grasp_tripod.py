"""A tripod grasp through the exoskeleton: quality, forces to the motors, the capacity.

The grasp is the one whose contacts sit at the finger pads of a tripod-like posture (its frame
at the pads' centroid, normals towards it), held palm up. Its forces keep a stated margin from
every cone and torque range, per disturbance; its capacity is the heaviest object held under
gravity and a 10 m/s² push along each world axis, from one conic program per disturbance.
It ends with the planner on a shipped object, an egg (a mesh), and a 50 mm ball checked in
MuJoCo (its own contact physics): closed onto, then disturbed along six world directions, at
0.9x, 1.5x and 2x its claimed capacity, and dropped without the planned finger torques.

Run: python examples/grasp_tripod.py
"""

import numpy as np

import exohand as eh
from exohand import grasp

hand = eh.Hand.default()
hx = eh.HandExo.maestro(hand)
q = {"index": np.radians([0.0, 40.0, 45.0, 25.0]),          # [rad]
     "middle": np.radians([0.0, 35.0, 50.0, 25.0]),
     "thumb": np.radians([30.0, 15.0, 0.0, 25.0, 20.0])}
pads = hand.fingertips_in_hand(q, point="pad")             # [m], hand frame
centre = np.mean(list(pads.values()), axis=0)
T_hand_object = np.eye(4)
T_hand_object[:3, 3] = centre
contacts = [grasp.Contact(p - centre, centre - p, mu=0.8, finger=f) for f, p in pads.items()]

print(f"force closure: {grasp.force_closure(contacts)}, "
      f"ε_L1 = {grasp.ferrari_canny(contacts):.4f}, ε_L∞ = "
      f"{grasp.ferrari_canny(contacts, norm='Linf'):.4f}, "
      f"isotropy = {grasp.grasp_isotropy(contacts):.3f}")

gravity = [0.0, -9.81, 0.0]  # palm up: gravity in the hand frame [m/s²]
options = {"hand_exo": hx, "q": q, "T_hand_object": T_hand_object, "gravity": gravity}
forces = grasp.distribute_forces(contacts, mass=0.05, **options)
res = forces["gravity"]
print(f"50 g object: held under every disturbance {forces.feasible}; under gravity alone "
      f"|G f + w| = {res.residual:.1e}, margins kept {res.margin}")
for c, f in zip(contacts, res.forces, strict=True):
    print(f"  {c.finger}: force {np.round(f, 3)} N, friction margin "
          f"{grasp.friction_margin(c, f):.3f} N, motors "
          f"{np.round(np.degrees([m.motor for m in res.commands[c.finger]]), 2)} deg")
cap = grasp.capacity(contacts, **options)
print(f"capacity: {1e3 * cap.mass:.0f} g, bound under {cap.direction} by {', '.join(cap.binding)}")
alone = grasp.capacity(contacts, disturbances=False, **options)
print(f"under gravity alone: {1e3 * alone.mass:.0f} g; without the exo (the human's "
      f"{grasp.HUMAN_BUDGET} N·m a joint): "
      f"{1e3 * grasp.capacity(contacts, **(options | {'hand_exo': hand})).mass:.0f} g")

T = np.eye(4)
T[:3, 3] = [0.09, 0.06, 0.01]                               # [m], hand frame
T_egg = T.copy()
T_egg[:3, :3] = [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]  # lying: its axis on x
egg = grasp.objects.load("egg")                             # a mesh, 57 g
plans = grasp.plan_grasps(hand, egg, T_hand_object=T_egg, hand_exo=hx, mu=0.8, samples=6,
                          seed=0, keep=1)  # (the pose is kept: its search is the next issue)
print(f"plan_grasps on the egg: {plans.why}")
if plans:
    c = plans[0].capacity
    print(f"  best: ε_L1 = {plans[0].quality['epsilon_l1']:.3f}, capacity {1e3 * c.mass:.0f} g"
          f" ({c.direction})")
ball = grasp.Sphere(radius=0.025, mass=0.05)
plans = grasp.plan_grasps(hand, ball, T_hand_object=T, hand_exo=hx, mu=0.8, samples=6, seed=1,
                          keep=1)  # (seed 1: its best plan holds the ball under gravity)
best = plans[0]
print(f"plan_grasps on a 50 mm ball: {plans.why}; best capacity "
      f"{1e3 * best.capacity.mass:.0f} g ({best.capacity.direction})")
agreement = grasp.capacity_agreement(best, ball, hand=hand, hand_exo=hx)  # six 2 s trials
print(f"  MuJoCo at 0.9x the capacity: {'held' if agreement.holds_below else 'dropped'}; at "
      f"1.5x fails {', '.join(agreement.checks[1.5].failed) or 'none'}; at 2x "
      f"{'held' if agreement.holds_at_double else 'dropped'}")
check = grasp.check_grasp(best, ball, hand=hand, hand_exo=hx, mass=0.9 * best.capacity.mass,
                          disturbances=False, feedforward=False)
print(f"  without the planned torques, under gravity alone: the "
      f"{1e3 * check.mass:.0f} g ball drifts {1e3 * check.drift:.0f} mm "
      f"({'held' if check.held else 'dropped'})")
