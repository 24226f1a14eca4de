"""Where thumb–index opposition lies on exohand's default hand (the grasp types' preshapes).

Draws postures of the index finger and the thumb uniformly over their joint ranges (the thumb's
MCP ab/ad at the exo brace's 0), and for each pad-to-pad distance band of 10 mm prints the
posture whose pads face each other best: the larger of the two angles between a pad's palmar
direction and the line to the other pad. What :mod:`exohand.grasp.types`' pinch and tripod
boxes were read from. With ``--site side`` the index finger touches with its radial side (a
lateral pinch) and the script also prints the box the ``lateral`` type was read from: each
joint's 10th and 90th percentile over the postures facing within 20° at 5-40 mm apart.

    python benchmarks/preshape_search.py [--samples 40000] [--seed 1] [--site pad|side]
"""

from __future__ import annotations

import argparse
import math

import numpy as np

import exohand as eh


def palmar(hand, name: str, q: np.ndarray, site: str = "pad") -> np.ndarray:
    """The way a contact site faces in the hand frame: the pad's +y of the distal frame."""
    finger = hand.finger(name)
    return finger.T_hand_base[:3, :3] @ (finger.pose(q, f"{name}_distal")[:3, :3]
                                         @ finger.facing_axis(site))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=40000)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--site", choices=("pad", "side"), default="pad",
                        help="the index finger's contact site (side: a lateral pinch)")
    args = parser.parse_args()
    hand = eh.Hand.default()
    index, thumb = hand.finger("index"), hand.finger("thumb")
    rng = np.random.default_rng(args.seed)
    best: dict[int, tuple] = {}
    good = []  # postures facing within 20° at 5-40 mm
    for _ in range(args.samples):
        qi = rng.uniform(index.lower, index.upper)
        qt = rng.uniform(thumb.lower, thumb.upper)
        qt[2] = 0.0  # the MCP ab/ad the exo's brace holds
        pi = hand.fingertip_in_hand("index", qi, point=args.site)
        pt = hand.fingertip_in_hand("thumb", qt, point="pad")
        d = pi - pt
        gap = float(np.linalg.norm(d))
        d /= gap
        worst = max(math.acos(float(np.clip(d @ palmar(hand, "thumb", qt), -1.0, 1.0))),
                    math.acos(float(np.clip(-d @ palmar(hand, "index", qi, args.site),
                                            -1.0, 1.0))))
        if worst <= math.radians(20.0) and 0.005 <= gap <= 0.04:
            good.append(np.concatenate([qi, qt]))
        band = int(gap * 100.0)  # 10 mm bands
        if band not in best or worst < best[band][0]:
            best[band] = (worst, qi, qt)
    for band in sorted(best):
        if band < 10:
            worst, qi, qt = best[band]
            print(f"pads {10 * band}-{10 * band + 10} mm apart: worst facing "
                  f"{math.degrees(worst):.1f}°, index {np.round(qi, 2).tolist()}, "
                  f"thumb {np.round(qt, 2).tolist()}")
    if good:
        lo, hi = np.percentile(np.array(good), [10, 90], axis=0)
        print(f"{len(good)} postures face within 20° at 5-40 mm; 10th-90th percentile box:")
        print(f"  index open {np.round(lo[:4], 2).tolist()}, closed {np.round(hi[:4], 2).tolist()}")
        print(f"  thumb open {np.round(lo[4:], 2).tolist()}, closed {np.round(hi[4:], 2).tolist()}")


if __name__ == "__main__":
    main()
