"""Hashes of fixed-iteration plans, to show that a speed change keeps the plans to the bit.

advplan's RRT* on `planners.py`'s scenes and queries (seed 7), a fixed number of iterations and no
time limit, seed 1: the paths, costs and cost histories (without their times) of every query go
into one SHA-256, printed with the rate. Run it before and after a change: the same hash, the same
plans (and so the same learning results); a different one means the change altered what the
planner does, not only how fast.

    python benchmarks/plan_hashes.py [--scenes human_arm panda_primitives panda] [--iterations N]
"""

from __future__ import annotations

import argparse
import hashlib
import time
from pathlib import Path

import numpy as np
from planners import arm_scene, panda_scene, queries

import advplan

REPO = Path(__file__).resolve().parents[1]
#: iterations per query by default: enough for thousands of rewires, a few seconds a scene
DEFAULT_ITERATIONS = {"human_arm": 6000, "panda_primitives": 20000, "panda": 1500}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--shared-data", type=Path, default=REPO.parent / "shared" / "data")
    parser.add_argument("--scenes", nargs="*", default=list(DEFAULT_ITERATIONS))
    parser.add_argument("--iterations", type=int, help="per query (default: per scene, see DEFAULT_ITERATIONS)")
    parser.add_argument("--queries", type=int, default=3)
    args = parser.parse_args()
    for scene in args.scenes:
        world = {"human_arm": arm_scene, "panda": lambda: panda_scene(args.shared_data, "meshes"),
                 "panda_primitives": lambda: panda_scene(args.shared_data, "primitives")}[scene]()
        iterations = args.iterations or DEFAULT_ITERATIONS[scene]
        digest, done, elapsed = hashlib.sha256(), 0, 0.0
        for problem in queries(world, args.queries, 0.02, seed=7):
            settings = advplan.RrtStarSettings(max_iterations=iterations, max_time_s=1e9, range=0.5, goal_bias=0.05,
                                               resolution=0.02, seed=1)
            start = time.perf_counter()
            result = advplan.RrtStar(settings).solve(problem)
            elapsed += time.perf_counter() - start
            done += result.stats.iterations
            digest.update(np.ascontiguousarray(result.path).tobytes())
            digest.update(np.float64(result.cost).tobytes())
            digest.update(np.ascontiguousarray(result.cost_history.reshape(-1, 3)[:, [0, 2]]).tobytes())
        print(f"{scene:17s} {iterations:6d} iterations x {args.queries}: {digest.hexdigest()[:16]}  "
              f"({done / elapsed:,.0f} iterations/s)", flush=True)


if __name__ == "__main__":
    main()
