"""advplan's RRT* against the OMPL planners a user would pick instead, side by side in one run.

The human arm with a sphere in front of it and the Panda among boxes, once with its collision meshes
and once with its primitive description (spheres and cylinders, panda_collision.urdf; without the
table, which its base spheres reach into); for each
scene a few start/goal queries whose straight joint-space line collides, several seeds each. Every
planner gets the same validity checker, checking resolution, goal tolerance and budget (10 s), and
where it has them the same range (0.5) and goal bias (0.05):

- advplan: RrtStar with its defaults (a shrinking connection radius, informed sampling);
- advplan_shortcut: the same, then 200 shortcut attempts on the best path (outside the budget, timed);
- advplan_connect_first: the same with connect_first (RRT-Connect's first solution planted in the
  RRT* tree, which then improves on it);
- advplan_range_rule: the neighbour rule advplan had before (neighbours within `range`, at most 64) and
  uniform sampling, to show what the new rule and informed sampling change (goal_connect stays on);
- ompl_rrtstar (OMPL's k-nearest rule, k_rrt = 2^(d+1)·e·(1 + 1/d)), ompl_bitstar (BIT*, OMPL's
  defaults), ompl_rrtconnect (a first solution, then OMPL's PathSimplifier for the rest of the budget).

Figures: iterations per second, and advplan's again over only as many iterations as OMPL's RRTstar
ran in the budget (at equal tree size: advplan's iterations slow as its tree grows, and in the budget
it grows a larger one); the best path length after 0.1, 0.5, 1 and 10 s (medians over queries
× seeds; a run without a solution by then counts as infinite); time_to_within_5pct_s, the time a run
first comes within 5 % of the best cost any planner found for that query in 10 s (median over runs,
inf when more than half never do). Cost-vs-time curves → benchmarks/results/planners.png.

    python benchmarks/planners.py [--shared-data PATH] [--queries N] [--seeds N] [--budget S]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

import advplan
from _results import RESULTS, write

REPO = Path(__file__).resolve().parents[1]
CHECKPOINTS = (0.1, 0.5, 1.0, 10.0)
#: planner → (OMPL planner or None for advplan's RrtStar, RrtStarSettings fields over the shared ones)
PLANNERS: dict[str, tuple[str | None, dict]] = {
    "advplan": (None, {}),
    "advplan_shortcut": (None, {"shortcut_attempts": 200}),
    "advplan_range_rule": (None, {"neighbour_rule": "fixed_radius", "neighbour_radius": 0.5, "max_neighbours": 64,
                                  "k_rrt": 1.1 * math.e * (1 + 1 / 7), "informed_sampling": False}),
    "advplan_connect_first": (None, {"connect_first": True}),
    "ompl_rrtstar": ("rrtstar", {}),
    "ompl_bitstar": ("bitstar", {}),
    "ompl_rrtconnect": ("rrtconnect", {}),
}
COLOURS = {"advplan": "tab:blue", "advplan_shortcut": "tab:cyan", "advplan_range_rule": "tab:gray",
           "advplan_connect_first": "tab:purple",
           "ompl_rrtstar": "tab:orange", "ompl_bitstar": "tab:red", "ompl_rrtconnect": "tab:green"}


def arm_scene() -> advplan.CollisionWorld:
    world = advplan.CollisionWorld(advplan.human_arm())
    world.add_obstacle("sphere", advplan.Shape.sphere(0.1), np.array([0.35, -0.45, 0.2]))
    return world


def panda_scene(shared: Path, collision: str = "meshes") -> advplan.CollisionWorld:
    world = advplan.CollisionWorld(advplan.panda(shared / "robots" / "panda", collision))
    boxes = [("table", (1.2, 1.2, 0.05), (0.4, 0, -0.03)), ("shelf", (0.3, 0.6, 0.3), (0.55, 0, 0.5)),
             ("wall", (0.05, 1.2, 1.0), (-0.45, 0, 0.5))]
    for name, size, position in boxes:
        # The primitive description's base spheres reach below the mounting plane: the table would
        # touch them in every pose, so that scene goes without it.
        if not (collision == "primitives" and name == "table"):
            world.add_obstacle(name, advplan.Shape.box(*size), np.array(position))
    return world


def queries(world: advplan.CollisionWorld, n: int, resolution: float, seed: int) -> list[advplan.PlanningProblem]:
    """Valid start/goal pairs whose straight line collides, so that the obstacles matter."""
    robot = world.robot
    rng = np.random.default_rng(seed)
    found: list[advplan.PlanningProblem] = []
    while len(found) < n:
        a, b = rng.uniform(robot.lower_limits, robot.upper_limits, (2, robot.dof))
        if world.is_valid(a) and world.is_valid(b) and not world.is_motion_valid(a, b, resolution):
            found.append(advplan.PlanningProblem(world, a, b))
    return found


def best_cost_at(history: np.ndarray, t: float) -> float:
    reached = history[history[:, 1] <= t]
    return float(reached[-1, 2]) if len(reached) else float("inf")


def time_to_reach(history: np.ndarray, cost: float) -> float:
    reached = history[history[:, 2] <= cost]
    return float(reached[0, 1]) if len(reached) else float("inf")


def shared_settings(budget: float, resolution: float, seed: int, iterations: int = 10**9) -> advplan.RrtStarSettings:
    """What every planner gets: the budget, range, goal bias and checking resolution."""
    return advplan.RrtStarSettings(max_iterations=iterations, max_time_s=budget, range=0.5, goal_bias=0.05,
                                   resolution=resolution, seed=seed)


def run(planner: str, problem: advplan.PlanningProblem, settings: advplan.RrtStarSettings) -> dict:
    ompl, overrides = PLANNERS[planner]
    for key, value in overrides.items():
        setattr(settings, key, value)
    result = advplan.ompl_plan(problem, settings, ompl) if ompl else advplan.RrtStar(settings).solve(problem)
    s = result.stats
    row = {"planner": planner, "status": str(result.status).split(".")[-1], "iterations": s.iterations,
           "time_s": s.time_s, "iterations_per_s": s.iterations / s.time_s, "states_checked": s.states_checked,
           "time_collision_s": s.time_collision_s, "time_nearest_s": s.time_nearest_s, "time_shortcut_s": s.time_shortcut_s,
           "history": result.cost_history.reshape(-1, 3).tolist()}
    for t in CHECKPOINTS:
        row[f"cost_at_{t}s"] = best_cost_at(result.cost_history.reshape(-1, 3), t)
    row["final_cost"] = result.cost
    return row


def median(values: list[float]) -> float:
    return float(np.median(values)) if values else float("nan")


def rounded(value: float, digits: int = 4) -> float | None:
    return round(value, digits) if np.isfinite(value) else None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--shared-data", type=Path, default=REPO.parent / "shared" / "data")
    parser.add_argument("--queries", type=int, default=3)
    parser.add_argument("--seeds", type=int, default=2)
    parser.add_argument("--budget", type=float, default=10.0, help="seconds per run")
    parser.add_argument("--scenes", nargs="*", help="only these scenes (human_arm, panda, panda_primitives); written "
                        "to planners_<scenes>.json")
    args = parser.parse_args()

    scenes = {"human_arm": arm_scene(), "panda": panda_scene(args.shared_data),
              "panda_primitives": panda_scene(args.shared_data, "primitives")}
    scenes = {k: v for k, v in scenes.items() if not args.scenes or k in args.scenes}
    rows, summary, curves = [], {}, {}
    checkpoints = [t for t in CHECKPOINTS if t <= args.budget]
    for scene, world in scenes.items():
        resolution = 0.02
        for q, problem in enumerate(queries(world, args.queries, resolution, seed=7)):
            for seed in range(args.seeds):
                of_seed = {}
                for planner in PLANNERS:
                    row = {"scene": scene, "query": q, "seed": seed + 1,
                           **run(planner, problem, shared_settings(args.budget, resolution, seed + 1))}
                    of_seed[planner] = row
                    rows.append(row)
                    print(f"{scene:9s} q{q} seed {seed + 1} {planner:18s} {row['iterations_per_s']:9,.0f} it/s  "
                          + "  ".join(f"{t:g}s: {row[f'cost_at_{t}s']:.3f}" for t in checkpoints)
                          + f"  final {row['final_cost']:.3f}", flush=True)
                # advplan again for only as many iterations as OMPL's RRTstar ran in its budget (or as many
                # as it reaches in the budget): the rate at equal tree size, apart from the larger tree, with
                # slower iterations, advplan grows in the budget. Its plan is the full run's first part.
                iterations = of_seed["ompl_rrtstar"]["iterations"]
                stats = advplan.RrtStar(shared_settings(args.budget, resolution, seed + 1, iterations)).solve(problem).stats
                of_seed["advplan"]["iterations_per_s_at_rrtstar_iterations"] = stats.iterations / stats.time_s
                print(f"{scene:9s} q{q} seed {seed + 1} {'advplan':18s} {stats.iterations / stats.time_s:9,.0f} it/s "
                      f"over RRTstar's {stats.iterations:,} iterations", flush=True)
        # The reference per query: the best cost any planner found.
        best = {q: min(r["final_cost"] for r in rows if r["scene"] == scene and r["query"] == q)
                for q in range(args.queries)}
        for r in rows:
            if r["scene"] == scene:
                r["time_to_within_5pct_s"] = time_to_reach(np.array(r["history"]).reshape(-1, 3), 1.05 * best[r["query"]])
                r["cost_over_best_at_1s"] = r["cost_at_1.0s"] / best[r["query"]]

        def of(planner: str, key: str, scene: str = scene) -> list[float]:
            return [r[key] for r in rows if r["scene"] == scene and r["planner"] == planner]

        ips = {p: median(of(p, "iterations_per_s")) for p in PLANNERS}
        for p in PLANNERS:
            summary[f"{scene}_iterations_per_s_{p}"] = round(ips[p])
            for t in checkpoints:
                summary[f"{scene}_cost_at_{t:g}s_{p}"] = rounded(median(of(p, f"cost_at_{t}s")))
                summary[f"{scene}_solved_at_{t:g}s_{p}"] = round(float(np.mean(np.isfinite(of(p, f"cost_at_{t}s")))), 3)
            summary[f"{scene}_time_to_within_5pct_s_{p}"] = rounded(median(of(p, "time_to_within_5pct_s")), 3)
        ours = {p: median(of(p, "cost_at_1.0s")) for p in PLANNERS}
        for p in ("advplan", "advplan_shortcut", "advplan_connect_first"):
            summary[f"{scene}_iterations_per_s_ratio_vs_ompl_{p}"] = round(ips[p] / ips["ompl_rrtstar"], 2)
            if p == "advplan":
                equal = median(of(p, "iterations_per_s_at_rrtstar_iterations"))
                summary[f"{scene}_iterations_per_s_at_rrtstar_iterations_{p}"] = round(equal)
                summary[f"{scene}_iterations_per_s_ratio_vs_ompl_at_equal_iterations_{p}"] = round(equal / ips["ompl_rrtstar"], 2)
            for other in ("ompl_rrtstar", "ompl_bitstar", "ompl_rrtconnect"):
                ratio = ours[p] / ours[other] if np.isfinite(ours[other]) else float("nan")
                summary[f"{scene}_cost_ratio_vs_{other.removeprefix('ompl_')}_at_1s_{p}"] = rounded(ratio)
        mine = [r for r in rows if r["scene"] == scene and r["planner"] == "advplan"]
        total = sum(r["time_s"] for r in mine)
        for part in ("collision", "nearest"):
            summary[f"{scene}_advplan_time_share_{part}"] = round(sum(r[f"time_{part}_s"] for r in mine) / total, 3)
        curves[scene] = {p: [(np.array(r["history"]).reshape(-1, 3), best[r["query"]]) for r in rows
                             if r["scene"] == scene and r["planner"] == p] for p in PLANNERS}

    # The headline figures are the human arm's (when its scene ran).
    if "human_arm" in scenes:
        for key in ("iterations_per_s_ratio_vs_ompl", "cost_ratio_vs_rrtstar_at_1s", "cost_ratio_vs_bitstar_at_1s",
                    "cost_ratio_vs_rrtconnect_at_1s"):
            summary[key] = summary[f"human_arm_{key}_advplan"]
        summary["iterations_per_s"] = summary["human_arm_iterations_per_s_advplan"]
        summary["time_to_within_5pct_s"] = {p: summary[f"human_arm_time_to_within_5pct_s_{p}"] for p in PLANNERS}
    print("\nsummary")
    for key, value in summary.items():
        print(f"  {key:58s} {value}")
    for row in rows:
        del row["history"]
    # A run of some scenes only is written beside the full one, not over it.
    name = "planners" if set(scenes) == {"human_arm", "panda", "panda_primitives"} else "planners_" + "_".join(scenes)
    print("wrote", write(name, rows, summary))
    plot(curves, args.budget, name)


def plot(curves: dict, budget: float, name: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(1, len(curves), figsize=(6.5 * len(curves), 4.5))
    times = np.geomspace(0.005, budget, 300)
    for axis, (scene, by_planner) in zip(np.atleast_1d(axes), curves.items()):
        for planner, runs in by_planner.items():
            # Each run's best cost over the query's best; unsolved counts as infinite, so the median
            # appears once more than half the runs have a solution, and never increases.
            values = np.array([[best_cost_at(h, t) / best for t in times] for h, best in runs])
            med = np.median(values, axis=0)
            axis.plot(times, np.where(np.isfinite(med), med, np.nan), color=COLOURS[planner], label=planner)
        axis.axhline(1.05, color="black", linewidth=0.6, linestyle=":")
        axis.set_xscale("log")
        axis.set_ylim(0.98, 1.6)
        axis.set_title(f"{scene}: median best cost over runs")
        axis.set_xlabel("time (s)")
        axis.set_ylabel("best path length / best any planner found in 10 s")
        axis.legend(fontsize=8, loc="upper right")
    figure.tight_layout()
    figure.savefig(RESULTS / f"{name}.png", dpi=120)
    print("wrote", RESULTS / f"{name}.png")


if __name__ == "__main__":
    main()
