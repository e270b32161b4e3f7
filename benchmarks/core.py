"""Forward kinematics and collision checks per second: the human arm against a sphere, the Panda
among boxes (its collision meshes, and its primitive description). "single" is one call per
configuration from Python (what a script sees, binding overhead included); "batch" is one call for N
configurations (the C++ rate). Collision checks with advplan's bounding volumes (the default) and
without (every pair through FCL's broadphase), alternately in one run, and their ratio; the batch
culls alone (`proven_free`: the volumes for four states at once), the share of the free states
they prove free and of the colliding ones they prove colliding (`proven_colliding`). One thread.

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


def scenes(shared: Path, bounding_volumes: bool) -> dict[str, advplan.CollisionWorld]:
    arm_world = advplan.CollisionWorld(advplan.human_arm(), bounding_volumes=bounding_volumes)
    arm_world.add_obstacle("sphere", advplan.Shape.sphere(0.15), np.array([0.45, -0.18, 0.34]))
    worlds = {"human_arm+sphere": arm_world}
    boxes = [("table", (1.2, 1.2, 0.05), (0.4, 0, -0.03)), ("shelf", (0.3, 0.6, 0.3), (0.55, 0, 0.5)),
             ("wall", (0.05, 1.2, 1.0), (-0.45, 0, 0.5))]
    for collision, scene in (("meshes", "panda+3 boxes (meshes)"), ("primitives", "panda_primitives+2 boxes")):
        world = advplan.CollisionWorld(advplan.panda(shared / "robots" / "panda", collision), bounding_volumes=bounding_volumes)
        for name, size, position in boxes:
            # The primitive description's base spheres reach below the mounting plane (benchmarks/planners.py).
            if not (collision == "primitives" and name == "table"):
                world.add_obstacle(name, advplan.Shape.box(*size), np.array(position))
        worlds[scene] = world
    return worlds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--shared-data", type=Path, default=REPO.parent / "shared" / "data")
    parser.add_argument("--n", type=int, default=20000, help="configurations per measurement")
    args = parser.parse_args()

    rows = []
    unculled = scenes(args.shared_data, bounding_volumes=False)
    for scene, world in scenes(args.shared_data, bounding_volumes=True).items():
        robot, reference = world.robot, unculled[scene]
        n = args.n // 10 if "meshes" in scene else args.n  # mesh checks are slow
        q = np.random.default_rng(0).uniform(robot.lower_limits, robot.upper_limits, (n, robot.dof))
        valid = world.is_valid(q)
        if not np.array_equal(valid, reference.is_valid(q)):
            raise SystemExit(f"{scene}: checks with and without bounding volumes disagree")
        few = q[: n // 10]
        measured = {
            "fk_single_per_s": rate(lambda r=robot, f=few: [r.forward_kinematics(x) for x in f], len(few)),
            "fk_batch_per_s": rate(lambda r=robot, q=q: r.forward_kinematics(q), len(q)),
            "check_single_per_s": rate(lambda w=world, f=few: [w.is_valid(x) for x in f], len(few)),
        }
        # Alternately, best of each, so that both see the same machine.
        culled = fcl = 0.0
        for _ in range(3):
            culled = max(culled, rate(lambda w=world, q=q: w.is_valid(q), len(q), repeats=1))
            fcl = max(fcl, rate(lambda w=reference, q=q: w.is_valid(q), len(q), repeats=1))
        measured.update(check_batch_per_s=culled, check_batch_per_s_fcl_only=fcl,
                        proven_free_per_s=rate(lambda w=world, q=q: w.proven_free(q), len(q)))
        proven, colliding = world.proven_free(q), world.proven_colliding(q)
        if np.any(proven & ~valid):
            raise SystemExit(f"{scene}: the batch culls proved a colliding state free")
        if np.any(colliding & valid):
            raise SystemExit(f"{scene}: the batch culls proved a free state colliding")
        rows.append({"scene": scene, "links": len(robot.link_names), "valid_fraction": float(valid.mean()),
                     "proven_share_of_free": round(float(proven.sum() / max(valid.sum(), 1)), 3),
                     "proven_share_of_colliding": round(float(colliding.sum() / max((~valid).sum(), 1)), 3),
                     **{k: round(v) for k, v in measured.items()}, "bounding_volume_speedup": round(culled / fcl, 2)})

    header = (f"{'scene':26s} {'FK single/s':>12s} {'FK batch/s':>12s} {'check single/s':>15s} {'check batch/s':>14s} "
              f"{'FCL only/s':>12s} {'speed-up':>9s} {'valid':>6s} {'culls alone/s':>14s} {'proven':>7s} {'in contact':>10s}")
    print(header)
    for r in rows:
        print(f"{r['scene']:26s} {r['fk_single_per_s']:12,d} {r['fk_batch_per_s']:12,d} {r['check_single_per_s']:15,d} "
              f"{r['check_batch_per_s']:14,d} {r['check_batch_per_s_fcl_only']:12,d} {r['bounding_volume_speedup']:8.2f}× "
              f"{r['valid_fraction']:6.1%} {r['proven_free_per_s']:14,d} {r['proven_share_of_free']:7.1%} "
              f"{r['proven_share_of_colliding']:10.1%}")
    summary = {f"{key}_{r['scene'].split('+')[0]}": r[key] for r in rows
               for key in ("fk_batch_per_s", "check_batch_per_s", "check_batch_per_s_fcl_only", "bounding_volume_speedup",
                           "check_single_per_s", "proven_free_per_s", "proven_share_of_free",
                           "proven_share_of_colliding")}
    print("wrote", write("core", rows, summary))


if __name__ == "__main__":
    main()
