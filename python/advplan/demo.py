"""A first look: the human arm, forward kinematics, and collision checks against a sphere."""

from __future__ import annotations

import time

import numpy as np

import advplan

KEY_LINKS = ["shoulder", "elbow", "hand"]


def _fmt(v: np.ndarray) -> str:
    return "(" + ", ".join(f"{x:+.3f}" for x in v) + ")"


def run() -> None:
    arm = advplan.human_arm()
    print(arm)
    print("joints:", ", ".join(f"{n} [{lo:+.2f}, {hi:+.2f}]" for n, lo, hi in
                               zip(arm.joint_names, arm.lower_limits, arm.upper_limits)))

    poses = {
        "T-pose (all zero)": np.zeros(arm.dof),
        "arm forward (shoulder_1 = 90°)": np.array([0, np.pi / 2, 0, 0, 0, 0, 0]),
        "elbow bent 90°, arm forward": np.array([0, np.pi / 2, 0, np.pi / 2, 0, 0, 0]),
    }
    print("\nforward kinematics, key points in the torso frame (m; x forward, y left, z up):")
    for label, q in poses.items():
        points = arm.link_positions(q, KEY_LINKS)
        print(f"  {label:32s} " + "  ".join(f"{k} {_fmt(p)}" for k, p in zip(KEY_LINKS, points)))

    world = advplan.CollisionWorld(arm)
    hand_forward = arm.link_positions(poses["arm forward (shoulder_1 = 90°)"], ["hand"])[0]
    centre = np.array([hand_forward[0] * 0.6, hand_forward[1], hand_forward[2]])  # in front of the shoulder
    world.add_obstacle("sphere", advplan.Shape.sphere(0.1), centre)
    print(f"\na sphere of radius 0.1 m at {_fmt(centre)}; {world}")
    for label, q in poses.items():
        report = world.report(q)
        contacts = ", ".join(f"{a}–{b}" for a, b in report.robot_obstacle + report.self) or "none"
        print(f"  {label:32s} valid={world.is_valid(q)!s:5s} clearance={world.clearance(q).distance:.3f} m"
              f"  contacts: {contacts}")

    rng = np.random.default_rng(0)
    samples = rng.uniform(arm.lower_limits, arm.upper_limits, size=(20000, arm.dof))
    start = time.perf_counter()
    valid = world.is_valid(samples)
    elapsed = time.perf_counter() - start
    print(f"\n{len(samples)} random configurations: {valid.mean():.1%} valid, "
          f"{len(samples) / elapsed:,.0f} checks/s (one thread)")
