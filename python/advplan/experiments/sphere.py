"""The invisible-sphere experiment (Virga et al. 2018, Section IV-A).

The human arm, a solid sphere in front of it, starts with the arm down at the side and goal poses on
a line behind the sphere. Demonstrations are the paths planned *with* the sphere as an obstacle; the
loop then plans the same queries with the sphere removed, naive at iteration 0 and with the learned
discriminator after. A plan succeeds when the whole arm, checked densely along the path, never meets
the sphere. Held-out queries (other starts and goals on and near the line) are planned with the same
cost at every iteration and never trained on.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from itertools import pairwise
from pathlib import Path
from typing import Any

import numpy as np

import advplan
from advplan import discriminator as D
from advplan.adversarial import AdversarialLoop, LoopSettings, Query
from advplan.runs import complete_iterations, load_paths, save_paths, write_json, write_text

#: Virga et al., Table I: success rate at iterations 0 (naive), 1, 2, 3.
PAPER_SUCCESS = [0.1270, 0.2216, 0.2593, 0.3625]


@dataclass
class SphereSettings:
    sphere_centre: tuple[float, float, float] = (0.25, -0.28, 0.10)
    sphere_radius: float = 0.12
    #: Goal hand positions: evenly spaced on the segment line_start → line_end (torso frame, m).
    line_start: tuple[float, float, float] = (0.50, -0.45, 0.12)
    line_end: tuple[float, float, float] = (0.50, -0.05, 0.40)
    starts: int = 10
    goals: int = 21
    heldout_starts: int = 3
    heldout_goals: int = 5
    goal_set_size: int = 8
    check_resolution: float = 0.01
    loop: LoopSettings = field(default_factory=lambda: LoopSettings(
        iterations=3, discriminator_weight=5.0,
        # A connection radius beyond the step lets choose-parent and rewiring pick among many
        # prefixes, which is how the discriminator shapes the tree; with neighbours only within
        # `range` a 7-D tree offers about one parent per node and D has little to choose from.
        planner={"max_iterations": 2000, "range": 0.5, "resolution": 0.02, "neighbour_radius": 1.5}))
    seed: int = 0

    @classmethod
    def quick(cls) -> SphereSettings:
        """A few queries and small budgets: for tests and CI."""
        loop = LoopSettings(iterations=1, discriminator_weight=5.0,
                            planner={"max_iterations": 400, "range": 0.5, "resolution": 0.05, "neighbour_radius": 1.5},
                            training=D.TrainingSettings(epochs=2, progress=False))
        return cls(starts=3, goals=4, heldout_starts=1, heldout_goals=2, goal_set_size=4, check_resolution=0.02,
                   loop=loop)


def free_world() -> advplan.CollisionWorld:
    """The arm without the sphere: what the loop plans in (also rebuilt by Ray workers)."""
    return advplan.CollisionWorld(advplan.human_arm())


class SphereExperiment:
    def __init__(self, settings: SphereSettings, run: str | Path) -> None:
        self.settings = settings
        self.run_dir = Path(run)
        self.arm = advplan.human_arm()
        self.free = free_world()
        self.with_sphere = advplan.CollisionWorld(self.arm)
        self.with_sphere.add_obstacle("sphere", advplan.Shape.sphere(settings.sphere_radius), np.array(settings.sphere_centre))
        # Success is judged against the sphere alone (limits and self-collision hold by planning).
        self.sphere_only = advplan.CollisionWorld(self.arm, self_collision=False)
        self.sphere_only.add_obstacle("sphere", advplan.Shape.sphere(settings.sphere_radius), np.array(settings.sphere_centre))

    # ---- the scene ----
    def starts(self, count: int, seed: int) -> list[np.ndarray]:
        """Arm down at the side, varied: seeded, valid with the sphere."""
        rng = np.random.default_rng(seed)
        base = np.array([1.2, 0.2, 0.0, 0.3, 0.0, 0.0, 0.0])
        found: list[np.ndarray] = []
        while len(found) < count:
            q = np.clip(base + rng.normal(0, [0.2, 0.25, 0.3, 0.2, 0.2, 0.3, 0.3]), self.arm.lower_limits, self.arm.upper_limits)
            if self.with_sphere.is_valid(q):
                found.append(q)
        return found

    def goal_positions(self, count: int, offset: float = 0.0) -> np.ndarray:
        a, b = np.array(self.settings.line_start), np.array(self.settings.line_end)
        t = np.linspace(0, 1, count)[:, None] if count > 1 else np.array([[0.5]])
        return a + t * (b - a) + np.array([offset, 0.0, 0.0])

    def goal_set(self, position: np.ndarray, seed: int) -> np.ndarray:
        """Hand at `position` (any orientation): shoulder_2 spread over its range, IK for the rest,
        valid *with* the sphere, so that success is possible."""
        target = np.eye(4)
        target[:3, 3] = position
        ik = advplan.IkSettings(orientation=False, seed=seed)
        return advplan.sample_goal_set(self.with_sphere, "hand", target, "shoulder_2", self.settings.goal_set_size, ik)

    def queries(self, starts: list[np.ndarray], positions: np.ndarray, seed: int) -> list[Query]:
        sets = [self.goal_set(p, seed + i) for i, p in enumerate(positions)]
        return [Query(s, g) for s in starts for g in sets if len(g)]

    # ---- judging ----
    def avoids_sphere(self, path: np.ndarray) -> bool:
        """The whole arm, checked every check_resolution along the path, never meets the sphere."""
        return all(self.sphere_only.is_motion_valid(a, b, self.settings.check_resolution) for a, b in pairwise(path))

    def succeeded(self, result: advplan.PlanResult) -> bool:
        return result.status == advplan.PlanStatus.exact and len(result.path) >= 2 and self.avoids_sphere(result.path)

    def run(self, resume: bool = False, progress: bool = True, ray_address: str | None = None) -> dict[str, Any]:
        s = self.settings
        wall = time.perf_counter()
        stages: dict[str, float] = {}
        t = time.perf_counter()
        train_queries = self.queries(self.starts(s.starts, s.seed), self.goal_positions(s.goals), s.seed)
        heldout = self.queries(self.starts(s.heldout_starts, s.seed + 1000),
                               self.goal_positions(s.heldout_goals, offset=0.03), s.seed + 2000)
        stages["scene_s"] = time.perf_counter() - t

        t = time.perf_counter()
        if not resume and complete_iterations(self.run_dir):  # before writing anything into a finished run
            raise FileExistsError(f"{self.run_dir} already holds iterations; resume, or choose another folder")
        demonstrations_file = self.run_dir / "demonstrations.npz"
        if resume and demonstrations_file.is_file():  # planned before the interruption
            demonstrations = load_paths(demonstrations_file)
        else:
            planner = advplan.RrtStarSettings(**s.loop.planner)
            planner.seed = advplan.derive_seed(s.seed, 999)
            demos = advplan.plan_many([advplan.PlanningProblem(self.with_sphere, q.start, q.goals,
                                                               goal_tolerance=s.loop.goal_tolerance)
                                       for q in train_queries], planner, threads=s.loop.threads)
            demonstrations = [r.path for r in demos if r.status == advplan.PlanStatus.exact]
            save_paths(demonstrations_file, demonstrations)
        stages["demonstrations_s"] = time.perf_counter() - t

        encoder = advplan.MotionEncoder(self.arm)

        def evaluate(iteration: int, results: list[advplan.PlanResult], plan, folder: Path) -> dict[str, Any]:
            held = plan(heldout)
            return {"success_rate": float(np.mean([self.succeeded(r) for r in results])),
                    "heldout_success_rate": float(np.mean([self.succeeded(r) for r in held])) if held else float("nan"),
                    "heldout_solved": float(np.mean([r.status == advplan.PlanStatus.exact for r in held])) if held else float("nan")}

        loop = AdversarialLoop(self.free, encoder, demonstrations, train_queries, s.loop, self.run_dir, evaluate,
                               progress=progress, ray_address=ray_address, world_factory=free_world,
                               experiment=dataclasses.asdict(s))
        iterations = loop.run(resume=resume)
        summary = {
            "settings": dataclasses.asdict(s), "version": advplan.__version__,
            "training_queries": len(train_queries), "heldout_queries": len(heldout),
            "demonstrations": len(demonstrations), "stages": stages,
            "wall_time_s": time.perf_counter() - wall, "iterations": iterations,
        }
        write_json(self.run_dir / "results.json", summary)
        write_text(self.run_dir / "results.md", table(summary))
        plot_success(summary, self.run_dir / "success.png")
        self.plot_end_configurations(train_queries, self.run_dir / "end_configurations.png")
        return summary

    def plot_end_configurations(self, queries: list[Query], out: Path) -> None:
        """Top view like the paper's Figure 3: the sphere, and the arm at the middle of each plan,
        naive (iteration 0) and learned (the last iteration); arms that meet the sphere in red."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from matplotlib.patches import Circle

        done = complete_iterations(self.run_dir)
        panels = [(0, "naive (iteration 0)"), (done[-1], f"learned (iteration {done[-1]})")] if done else []
        figure, axes = plt.subplots(1, len(panels) + 1, figsize=(4.2 * (len(panels) + 1), 4.6), sharex=True, sharey=True)
        targets = np.array([self.arm.link_positions(q.goals[0], ["hand"])[0] for q in queries])
        keys = ["shoulder", "elbow", "hand"]

        def scene(axis, title):
            c = self.settings.sphere_centre
            axis.add_patch(Circle((c[0], c[1]), self.settings.sphere_radius, color="0.7", zorder=0))
            axis.plot(targets[:, 0], targets[:, 1], "k.", markersize=4)
            axis.set_title(title, fontsize=9)
            axis.set_aspect("equal")
            axis.set_xlabel("x forward (m)")

        scene(axes[0], "targets (hand goal positions)")
        axes[0].set_ylabel("y left (m)")
        for axis, (iteration, title) in zip(axes[1:], panels):
            scene(axis, title)
            for path in load_paths(self.run_dir / f"iteration_{iteration:03d}" / "paths.npz"):
                if len(path) < 2:
                    continue
                hit = not self.avoids_sphere(path)
                middle = path[len(path) // 2] if len(path) > 2 else (path[0] + path[1]) / 2
                points = self.arm.link_positions(middle, keys)
                axis.plot(points[:, 0], points[:, 1], "-", color="tab:red" if hit else "tab:blue", alpha=0.35, lw=1)
        figure.tight_layout()
        figure.savefig(out, dpi=110)
        plt.close(figure)


def table(summary: dict[str, Any]) -> str:
    lines = ["| iteration | success (ours) | held-out success | success (paper) | mean path length | D val. accuracy | plan s | train s |",
             "|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for record in summary["iterations"]:
        i = record["iteration"]
        paper = f"{PAPER_SUCCESS[i]:.2%}" if i < len(PAPER_SUCCESS) else "–"
        accuracy = f"{record['val_accuracy']:.2%}" if "val_accuracy" in record else "–"
        train = f"{record['train_seconds']:.1f}" if "train_seconds" in record else "–"
        lines.append(f"| {i}{' (naive)' if i == 0 else ''} | {record['success_rate']:.2%} | {record['heldout_success_rate']:.2%} | "
                     f"{paper} | {record['mean_path_length']:.3f} | {accuracy} | {record['plan_seconds']:.1f} | {train} |")
    lines.append("")
    lines.append(f"{summary['training_queries']} training queries, {summary['heldout_queries']} held-out, "
                 f"{summary['demonstrations']} demonstrations; wall time {summary['wall_time_s']:.1f} s.")
    return "\n".join(lines) + "\n"


def plot_success(summary: dict[str, Any], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    its = [r["iteration"] for r in summary["iterations"]]
    figure, axis = plt.subplots(figsize=(5, 3.5))
    axis.plot(its, [r["success_rate"] for r in summary["iterations"]], "o-", label="advplan, training queries")
    axis.plot(its, [r["heldout_success_rate"] for r in summary["iterations"]], "s--", label="advplan, held-out")
    axis.plot(range(len(PAPER_SUCCESS)), PAPER_SUCCESS, "k^:", label="Virga et al., Table I")
    axis.set_xticks(range(max(len(its), len(PAPER_SUCCESS))))
    axis.set_xlabel("iteration (0 = naive)")
    axis.set_ylabel("success rate (sphere avoided)")
    axis.set_ylim(0, 1.05)
    axis.legend(fontsize=8)
    figure.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(out, dpi=120)
    plt.close(figure)
