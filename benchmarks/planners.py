"""advplan's RRT* against OMPL's RRTstar on the same problems, side by side in one run.

The human arm with a sphere in front of it and the Panda (collision meshes) among boxes; for each
scene a few start/goal queries whose straight joint-space line collides, several seeds each.
Both planners get the same validity checker, checking resolution, range, goal bias, goal tolerance
and a 1 s budget; the figures are iterations per second and the best path length after 0.1, 0.5
and 1 s (medians over queries × seeds; a run without a solution by then counts as infinite).
advplan runs twice: with its defaults (neighbours within `range`, OMPL's rule) and with a larger
connection radius (1.2 rad), which trades iterations for faster convergence.

    python benchmarks/planners.py [--shared-data PATH] [--seeds N] [--budget S]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import advplan
from _results import RESULTS, write

REPO = Path(__file__).resolve().parents[1]
CHECKPOINTS = (0.1, 0.5, 1.0)


def arm_scene() -> advplan.CollisionWorld:
    world = advplan.CollisionWorld(advplan.human_arm())
    world.add_obstacle("sphere", advplan.Shape.sphere(0.1), np.array([0.35, -0.45, 0.2]))
    return world


def panda_scene(shared: Path) -> advplan.CollisionWorld:
    world = advplan.CollisionWorld(advplan.panda(shared / "robots" / "panda"))
    for name, size, position in [("table", (1.2, 1.2, 0.05), (0.4, 0, -0.03)), ("shelf", (0.3, 0.6, 0.3), (0.55, 0, 0.5)),
                                 ("wall", (0.05, 1.2, 1.0), (-0.45, 0, 0.5))]:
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


PLANNERS = ("advplan", "advplan_r1.2", "ompl")
WIDE_RADIUS = 1.2


def run(planner: str, problem: advplan.PlanningProblem, settings: advplan.RrtStarSettings) -> dict:
    if planner == "ompl":
        result = advplan.ompl_rrtstar(problem, settings)
    else:
        settings.neighbour_radius = WIDE_RADIUS if planner == "advplan_r1.2" else 0.0
        result = advplan.RrtStar(settings).solve(problem)
    s = result.stats
    row = {"planner": planner, "iterations": s.iterations, "time_s": s.time_s,
           "iterations_per_s": s.iterations / s.time_s, "states_checked": s.states_checked,
           "time_collision_s": s.time_collision_s, "time_nearest_s": s.time_nearest_s, "time_cost_s": s.time_cost_s,
           "history": result.cost_history.tolist()}
    for t in CHECKPOINTS:
        row[f"cost_at_{t}s"] = best_cost_at(result.cost_history, t)
    return row


def median(values: list[float]) -> float:
    return float(np.median(values)) if values else float("nan")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--shared-data", type=Path, default=REPO.parent / "shared" / "data")
    parser.add_argument("--queries", type=int, default=3)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--budget", type=float, default=1.0, help="seconds per run")
    args = parser.parse_args()

    scenes = {"human_arm": arm_scene(), "panda": panda_scene(args.shared_data)}
    rows, summary, curves = [], {}, {}
    for scene, world in scenes.items():
        resolution = 0.02
        for q, problem in enumerate(queries(world, args.queries, resolution, seed=7)):
            for seed in range(args.seeds):
                settings = advplan.RrtStarSettings(max_iterations=10**9, max_time_s=args.budget, range=0.5,
                                                   goal_bias=0.05, resolution=resolution, seed=seed + 1)
                for planner in PLANNERS:
                    row = run(planner, problem, settings)
                    rows.append({"scene": scene, "query": q, "seed": seed + 1, **row})
                    print(f"{scene:10s} q{q} seed {seed + 1} {planner:8s} {row['iterations_per_s']:10,.0f} it/s  "
                          + "  ".join(f"{t}s: {row[f'cost_at_{t}s']:.3f}" for t in CHECKPOINTS), flush=True)


        def of(planner: str, key: str, scene: str = scene) -> list[float]:
            return [r[key] for r in rows if r["scene"] == scene and r["planner"] == planner]

        ips = {p: median(of(p, "iterations_per_s")) for p in PLANNERS}
        for p in PLANNERS:
            summary[f"{scene}_iterations_per_s_{p}"] = round(ips[p])
            summary[f"{scene}_solved_at_1s_{p}"] = round(float(np.mean(np.isfinite(of(p, "cost_at_1.0s")))), 3)
        for p, suffix in (("advplan", ""), ("advplan_r1.2", "_r1.2")):
            summary[f"{scene}_iterations_per_s_ratio_vs_ompl{suffix}"] = round(ips[p] / ips["ompl"], 2)
            for t in CHECKPOINTS:
                ours, theirs = median(of(p, f"cost_at_{t}s")), median(of("ompl", f"cost_at_{t}s"))
                summary[f"{scene}_cost_at_{t}s_{p}"] = round(ours, 4)
                summary[f"{scene}_cost_ratio_vs_ompl_at_{t}s{suffix}"] = round(ours / theirs, 4) if np.isfinite(theirs) else None
        for t in CHECKPOINTS:
            summary[f"{scene}_cost_at_{t}s_ompl"] = round(median(of("ompl", f"cost_at_{t}s")), 4)
        ours_time = [r for r in rows if r["scene"] == scene and r["planner"] == "advplan"]
        total = sum(r["time_s"] for r in ours_time)
        for part in ("collision", "nearest", "cost"):
            summary[f"{scene}_advplan_time_share_{part}"] = round(sum(r[f"time_{part}_s"] for r in ours_time) / total, 3)
        curves[scene] = {p: [r["history"] for r in rows if r["scene"] == scene and r["planner"] == p] for p in PLANNERS}

    # The headline figures are the human arm's.
    summary["iterations_per_s_ratio_vs_ompl"] = summary["human_arm_iterations_per_s_ratio_vs_ompl"]
    summary["cost_ratio_vs_ompl_at_1s"] = summary["human_arm_cost_ratio_vs_ompl_at_1.0s"]
    summary["iterations_per_s_ratio_vs_ompl_r1.2"] = summary["human_arm_iterations_per_s_ratio_vs_ompl_r1.2"]
    summary["cost_ratio_vs_ompl_at_1s_r1.2"] = summary["human_arm_cost_ratio_vs_ompl_at_1.0s_r1.2"]
    print("\nsummary")
    for key, value in summary.items():
        print(f"  {key:48s} {value}")
    for row in rows:
        del row["history"]
    print("wrote", write("planners", rows, summary))
    plot(curves, args.budget)


def plot(curves: dict, budget: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(1, len(curves), figsize=(6 * len(curves), 4))
    times = np.linspace(0.01, budget, 200)
    for axis, (scene, by_planner) in zip(np.atleast_1d(axes), curves.items()):
        axis_solved = axis.twinx()
        axis_solved.set_ylim(0, 1.05)
        axis_solved.set_ylabel("fraction of runs solved (dotted)")
        for planner, colour in (("advplan", "tab:blue"), ("advplan_r1.2", "tab:green"), ("ompl", "tab:orange")):
            runs = [np.array(h).reshape(-1, 3) for h in by_planner[planner]]
            values = np.array([[best_cost_at(h, t) for t in times] for h in runs])
            # The median over all runs (unsolved ones count as infinite) never increases.
            med = np.median(values, axis=0)
            axis.plot(times, np.where(np.isfinite(med), med, np.nan), color=colour, label=f"{planner} median best cost")
            axis_solved.plot(times, np.isfinite(values).mean(axis=0), color=colour, linestyle=":",
                             label=f"{planner} fraction solved")
        axis.set_title(scene)
        axis.set_xlabel("time (s)")
        axis.set_ylabel("median best path length over runs (rad)")
        axis.legend(fontsize=8, loc="lower left")
    figure.tight_layout()
    figure.savefig(RESULTS / "planners.png", dpi=120)
    print("wrote", RESULTS / "planners.png")


if __name__ == "__main__":
    main()
