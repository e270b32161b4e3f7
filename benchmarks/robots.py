"""advplan's RRT* on every arm it knows by name (advplan.robot), against OMPL's planners in one run.

Each arm of `advplan.robots.KNOWN_ROBOTS` (from example-robot-data and pybullet's data: `make setup`
installs them) gets one box in front of it — centred at half the arm's reach ahead of its base, at
half its reach up, a side of 0.2 × the reach — and random valid queries whose straight joint-space line
collides. Every planner has the same checker, checking resolution (0.02 rad), range (0.5), goal bias
and budget (1 s):

- advplan: RrtStar with its defaults; advplan_connect_first: the same with connect_first;
- ompl_rrtstar, ompl_bitstar (OMPL's defaults), ompl_rrtconnect (then OMPL's PathSimplifier).

Figures per arm: iterations per second (median over runs), the share of runs solved at 0.1 and 1 s,
the median best cost at 0.1 and 1 s (over solved runs), and every returned path re-checked densely
(0.002 rad between states). Arms that fail to load (Kinova's: continuous joints) are listed with the
loader's error.

    python benchmarks/robots.py [--queries N] [--seeds N] [--budget S] [--robots NAME ...]
"""

from __future__ import annotations

import argparse
import itertools
import warnings

import numpy as np
from planners import best_cost_at, queries

import advplan
from _results import write
from advplan.robots import KNOWN_ROBOTS, description_root

#: Arm chains of example-robot-data that advplan.robot does not know yet, tried so the table says why.
NOT_YET = {"kinova": ("kinova_description/robots/kinova.urdf", "j2s6s200_link_base", "j2s6s200_link_6")}
PLANNERS = {"advplan": None, "advplan_connect_first": None, "ompl_rrtstar": "rrtstar", "ompl_bitstar": "bitstar",
            "ompl_rrtconnect": "rrtconnect"}
RESOLUTION = 0.02
DENSE = 0.002


def reach(robot: advplan.RobotModel) -> float:
    """How far the tip gets from the base over random configurations."""
    q = np.random.default_rng(0).uniform(robot.lower_limits, robot.upper_limits, (500, robot.dof))
    return float(max(np.linalg.norm(robot.link_pose(x, robot.tip_link)[:3, 3]) for x in q))


def scene(robot: advplan.RobotModel) -> advplan.CollisionWorld:
    world = advplan.CollisionWorld(robot)
    r = reach(robot)
    world.add_obstacle("box", advplan.Shape.box(0.2 * r, 0.2 * r, 0.2 * r), np.array([0.5 * r, 0.0, 0.5 * r]))
    return world


def densely_valid(world: advplan.CollisionWorld, path: np.ndarray) -> bool:
    return all(world.is_motion_valid(a, b, DENSE) for a, b in itertools.pairwise(path))


def load(name: str) -> advplan.RobotModel:
    if name not in NOT_YET:
        return advplan.robot(name)
    root = description_root("example-robot-data")
    urdf, base, tip = NOT_YET[name]
    return advplan.RobotModel.from_urdf_file(str(root / urdf), base_link=base, tip_link=tip,
                                             package_map={"example-robot-data/robots": str(root)})


def run(planner: str, problem: advplan.PlanningProblem, budget: float, seed: int) -> dict:
    settings = advplan.RrtStarSettings(max_iterations=10**9, max_time_s=budget, range=0.5, goal_bias=0.05,
                                       resolution=RESOLUTION, seed=seed, connect_first=planner == "advplan_connect_first")
    ompl = PLANNERS[planner]
    result = advplan.ompl_plan(problem, settings, ompl) if ompl else advplan.RrtStar(settings).solve(problem)
    history = result.cost_history.reshape(-1, 3)
    solved = result.status == advplan.PlanStatus.exact
    return {"planner": planner, "iterations_per_s": result.stats.iterations / result.stats.time_s,
            "cost_at_0.1s": best_cost_at(history, 0.1), "cost_at_1s": best_cost_at(history, 1.0),
            "solved": bool(solved), "densely_valid": bool(densely_valid(problem.world, result.path)) if solved else None}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--queries", type=int, default=4)
    parser.add_argument("--seeds", type=int, default=2)
    parser.add_argument("--budget", type=float, default=1.0, help="seconds per run")
    parser.add_argument("--robots", nargs="*", default=[*KNOWN_ROBOTS, *NOT_YET])
    args = parser.parse_args()
    rows, summary, refused = [], {}, {}
    for name in args.robots:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # TALOS's sampled SRDF says so; said in the docs
                world = scene(load(name))
            problems = queries(world, args.queries, RESOLUTION, seed=7)
            # The planner refuses what it cannot plan (continuous joints) when asked: ask once.
            advplan.RrtStar(advplan.RrtStarSettings(max_iterations=1)).solve(problems[0])
        except (OSError, ValueError, advplan.Error) as error:
            refused[name] = str(error)
            print(f"{name:16s} refused: {error}")
            continue
        for q, problem in enumerate(problems):
            for seed in range(1, args.seeds + 1):
                for planner in PLANNERS:
                    row = {"robot": name, "query": q, "seed": seed, **run(planner, problem, args.budget, seed)}
                    rows.append(row)
                    print(f"{name:16s} q{q} seed {seed} {planner:22s} {row['iterations_per_s']:9,.0f} it/s  "
                          f"0.1 s: {row['cost_at_0.1s']:.3f}  1 s: {row['cost_at_1s']:.3f}  dense "
                          f"{row['densely_valid']}", flush=True)
        for planner in PLANNERS:
            mine = [r for r in rows if r["robot"] == name and r["planner"] == planner]
            key = f"{name}_{planner}"
            summary[f"{key}_iterations_per_s"] = round(float(np.median([r["iterations_per_s"] for r in mine])))
            for t in ("0.1s", "1s"):
                costs = [r[f"cost_at_{t}"] for r in mine]
                summary[f"{key}_solved_at_{t}"] = round(float(np.mean(np.isfinite(costs))), 3)
                finite = [c for c in costs if np.isfinite(c)]
                summary[f"{key}_cost_at_{t}"] = round(float(np.median(finite)), 4) if finite else None
            summary[f"{key}_paths_densely_valid"] = all(r["densely_valid"] for r in mine if r["solved"])
        ips = {p: summary[f"{name}_{p}_iterations_per_s"] for p in PLANNERS}
        summary[f"{name}_iterations_per_s_ratio_vs_rrtstar"] = round(ips["advplan"] / ips["ompl_rrtstar"], 2)
    summary["refused"] = refused
    print("\nsummary")
    for key, value in summary.items():
        print(f"  {key:58s} {value}")
    print("wrote", write("robots", rows, summary))


if __name__ == "__main__":
    main()
