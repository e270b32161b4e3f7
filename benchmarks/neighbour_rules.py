"""Which neighbour rule converges: the rules and their constants, then goal_connect on top, to choose
RrtStar's defaults. Tuning queries only (seed 11): benchmarks/planners.py reports on its own (seed 7).

Each setting runs every query × seed for the budget with informed sampling; the rules are compared
without goal_connect. The figures are the median best path length at 0.1, 0.5, 1 s and at the budget,
the fraction solved at 0.1 and 1 s, iterations per second and time_to_within_5pct_s (the time a run
first comes within 5 % of the best cost any setting found for its query; median over runs, inf when
more than half never do). Scenes: the human arm + sphere (results/neighbour_rules.json) and the
primitive Panda among boxes (results/neighbour_rules_panda_primitives.json). --only reruns some
settings and keeps the others' rows from the scene's last run.

    python benchmarks/neighbour_rules.py [--scene S] [--queries N] [--seeds N] [--budget S] [--only NAME …]
"""

from __future__ import annotations

import argparse
import math

import numpy as np
from planners import REPO, arm_scene, best_cost_at, panda_scene, queries, time_to_reach

import advplan
from _results import RESULTS, write
from advplan.runs import read_json

E = math.e * (1 + 1 / 7)  # e · (1 + 1/d) for the 7-DOF arm
#: setting → RrtStarSettings fields
SETTINGS: dict[str, dict] = {
    **{f"k_nearest k_rrt={f:g}·e·(1+1/d)": {"neighbour_rule": "k_nearest", "k_rrt": f * E, "goal_connect": False}
       for f in (1.1, 2, 4, 8, 16, 32)},
    **{f"shrinking_radius rewire_factor={f:g}": {"neighbour_rule": "shrinking_radius", "rewire_factor": f,
                                                 "goal_connect": False} for f in (0.7, 1.1, 1.5)},
    "fixed_radius 0.5 (≤ 64), uniform sampling (the old default)": {
        "neighbour_rule": "fixed_radius", "neighbour_radius": 0.5, "max_neighbours": 64, "k_rrt": 1.1 * E,
        "informed_sampling": False, "goal_connect": False},
    "shrinking_radius rewire_factor=1.1 with goal_connect (the default)": {},
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--queries", type=int, default=6)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--budget", type=float, default=3.0, help="seconds per run")
    parser.add_argument("--scene", choices=("human_arm", "panda_primitives"), default="human_arm")
    parser.add_argument("--only", nargs="*", help="settings whose name starts with one of these")
    args = parser.parse_args()
    world = arm_scene() if args.scene == "human_arm" else panda_scene(REPO.parent / "shared" / "data", "primitives")
    name_of_results = "neighbour_rules" + ("" if args.scene == "human_arm" else f"_{args.scene}")
    problems = queries(world, args.queries, 0.02, seed=11)
    chosen = {k: v for k, v in SETTINGS.items() if not args.only or any(k.startswith(o) for o in args.only)}
    rows = []
    previous = RESULTS / f"{name_of_results}.json"
    if args.only and previous.exists():  # keep the other settings' rows (with their histories) from the last run
        rows = [r for r in read_json(previous)["rows"] if r["setting"] not in chosen]
    for name, fields in chosen.items():
        for q, problem in enumerate(problems):
            for seed in range(1, args.seeds + 1):
                settings = advplan.RrtStarSettings(max_iterations=10**9, max_time_s=args.budget, range=0.5, goal_bias=0.05,
                                                   resolution=0.02, seed=seed, **fields)
                result = advplan.RrtStar(settings).solve(problem)
                rows.append({"setting": name, "query": q, "seed": seed, "iterations_per_s": result.stats.iterations / result.stats.time_s,
                             "final_cost": result.cost, "history": result.cost_history.tolist()})
        print(f"ran {name}", flush=True)
    best = {q: min(r["final_cost"] for r in rows if r["query"] == q) for q in range(args.queries)}
    checkpoints = (0.1, 0.5, 1.0, args.budget)
    summary = {}
    print(f"\n{'setting':68s} {'it/s':>7s} " + " ".join(f"{f'{t:g} s':>7s}" for t in checkpoints)
          + "  solved@0.1s  solved@1s  to 5 %")
    for name in SETTINGS:
        if not any(r["setting"] == name for r in rows):
            continue
        mine = [r for r in rows if r["setting"] == name]
        histories = [np.array(r["history"]).reshape(-1, 3) for r in mine]
        costs = [float(np.median([best_cost_at(h, t) for h in histories])) for t in checkpoints]
        solved = float(np.mean([np.isfinite(best_cost_at(h, 1.0)) for h in histories]))
        solved_early = float(np.mean([np.isfinite(best_cost_at(h, 0.1)) for h in histories]))
        to_5pct = float(np.median([time_to_reach(h, 1.05 * best[r["query"]]) for h, r in zip(histories, mine)]))
        ips = float(np.median([r["iterations_per_s"] for r in mine]))
        summary[name] = {"iterations_per_s": round(ips), **{f"cost_at_{t:g}s": round(c, 4) for t, c in zip(checkpoints, costs)},
                         "solved_at_0.1s": round(solved_early, 3), "solved_at_1s": round(solved, 3), "time_to_within_5pct_s": round(to_5pct, 3) if np.isfinite(to_5pct) else None}
        print(f"{name:68s} {ips:7.0f} " + " ".join(f"{c:7.3f}" for c in costs)
              + f"  {solved_early:11.2f}  {solved:9.2f}  {to_5pct:6.3f}")
    print("wrote", write(name_of_results, rows, summary))


if __name__ == "__main__":
    main()
