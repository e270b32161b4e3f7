"""Forward kinematics and collision checks per second: the human arm against a sphere, the Panda
among boxes. "single" is one call per configuration from Python (what a script sees, binding
overhead included); "batch" is one call for N configurations (the C++ rate). One thread.

    python benchmarks/core.py [--shared-data PATH] [--n N]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

import advplan
from _results import write

REPO = Path(__file__).resolve().parents[1]


def rate(fn, items, repeats: int = 3) -> float:
    """Best items-per-second over a few repeats (the least disturbed run on a noisy machine)."""
    best = 0.0
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = max(best, items / (time.perf_counter() - start))
    return best


def scenes(shared: Path) -> dict[str, advplan.CollisionWorld]:
    arm = advplan.human_arm()
    arm_world = advplan.CollisionWorld(arm)
    arm_world.add_obstacle("sphere", advplan.Shape.sphere(0.15), np.array([0.45, -0.18, 0.34]))
    panda = advplan.panda(shared / "robots" / "panda")
    panda_world = advplan.CollisionWorld(panda)
    for name, size, position in [("table", (1.2, 1.2, 0.05), (0.4, 0, -0.03)), ("shelf", (0.3, 0.6, 0.3), (0.55, 0, 0.5)),
                                 ("wall", (0.05, 1.2, 1.0), (-0.45, 0, 0.5))]:
        panda_world.add_obstacle(name, advplan.Shape.box(*size), np.array(position))
    return {"human_arm+sphere": arm_world, "panda+3 boxes (meshes)": panda_world}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--shared-data", type=Path, default=REPO.parent / "shared" / "data")
    parser.add_argument("--n", type=int, default=20000, help="configurations per measurement")
    args = parser.parse_args()

    rows = []
    for scene, world in scenes(args.shared_data).items():
        robot = world.robot
        q = np.random.default_rng(0).uniform(robot.lower_limits, robot.upper_limits, (args.n, robot.dof))
        few = q[: args.n // 10]
        measured = {
            "fk_single_per_s": rate(lambda r=robot, f=few: [r.forward_kinematics(x) for x in f], len(few)),
            "fk_batch_per_s": rate(lambda r=robot, q=q: r.forward_kinematics(q), len(q)),
            "check_single_per_s": rate(lambda w=world, f=few: [w.is_valid(x) for x in f], len(few)),
            "check_batch_per_s": rate(lambda w=world, q=q: w.is_valid(q), len(q)),
        }
        rows.append({"scene": scene, "links": len(robot.link_names), "valid_fraction": float(world.is_valid(q).mean()),
                     **{k: round(v) for k, v in measured.items()}})

    header = f"{'scene':26s} {'FK single/s':>12s} {'FK batch/s':>12s} {'check single/s':>15s} {'check batch/s':>14s} {'valid':>6s}"
    print(header)
    for r in rows:
        print(f"{r['scene']:26s} {r['fk_single_per_s']:12,d} {r['fk_batch_per_s']:12,d} {r['check_single_per_s']:15,d} "
              f"{r['check_batch_per_s']:14,d} {r['valid_fraction']:6.1%}")
    summary = {f"{key}_{r['scene'].split('+')[0]}": r[key] for r in rows
               for key in ("fk_batch_per_s", "check_batch_per_s", "check_single_per_s")}
    print("wrote", write("core", rows, summary))


if __name__ == "__main__":
    main()
