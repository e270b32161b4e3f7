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
from collections.abc import Callable, Collection
from dataclasses import dataclass, field
from itertools import pairwise
from pathlib import Path
from typing import Any

import numpy as np

import advplan
from advplan import discriminator as D
from advplan import plots
from advplan.adversarial import (
    LOOP_NEIGHBOURS,
    AdversarialLoop,
    LoopSettings,
    Query,
    heldout_auc,
    with_loop,
    with_training,
)
from advplan.runs import (
    RunClock,
    ablation_study,
    aggregate,
    complete_iterations,
    finished_run,
    load_paths,
    pooled,
    read_json,
    save_paths,
    write_json,
    write_text,
)

#: Virga et al., Table I: success rate at iterations 0 (naive), 1, 2, 3.
PAPER_SUCCESS = [0.1270, 0.2216, 0.2593, 0.3625]


@dataclass
class SphereSettings:
    sphere_centre: tuple[float, float, float] = (0.25, -0.28, 0.10)
    sphere_radius: float = 0.12
    #: Goal hand positions: evenly spaced on the segment line_start → line_end (torso frame, m).
    line_start: tuple[float, float, float] = (0.50, -0.45, 0.12)
    line_end: tuple[float, float, float] = (0.50, -0.05, 0.40)
    starts: int = 6
    goals: int = 11
    heldout_starts: int = 3
    #: Held-out goal positions: drawn uniformly in the box around the goal line widened by
    #: heldout_spread (m) on every side, so most lie off the line the training goals are on.
    heldout_goals: int = 8
    heldout_spread: float = 0.06
    goal_set_size: int = 8
    check_resolution: float = 0.01
    #: The demonstrator keeps this clearance (m) from the sphere: demonstrations (and the starts and
    #: goal sets, so that they can) are planned around a sphere this much larger. Success is judged
    #: on the sphere itself. With none, the demonstrations are RRT*-optimal and graze the sphere
    #: (a fifth of them pass within 1 cm), so a planner that matches them to the centimetre still
    #: touches it half the time.
    clearance: float = 0.03
    #: r draws every edge at this joint-space step (rad) before encoding (MotionEncoder.edge_step).
    edge_step: float = 0.15
    loop: LoopSettings = field(default_factory=lambda: LoopSettings(
        iterations=10, discriminator_weight=5.0,
        # Chosen on the default placement's training queries (docs/sphere.md: the ablation):
        # D trains on every drawn state's prefix, half the fakes' weight stays on the naive
        # motions, D gets at least 300 gradient steps however few the prefixes, and the planner's
        # term is the mean φ of the last 3 networks (the ablation: lowest success after the peak
        # 96.5 % against 93.9 % with the newest alone, at ≈ 1.3× the planning time).
        # (The suite's later choices, keep_first_network and restarts, are pinned off: the study's
        # committed figures were made without them.)
        every_state=True, naive_fake_share=0.5, ensemble=3, keep_first_network=False, restarts=1,
        training=D.TrainingSettings(progress=False, min_steps=300),
        # A connection radius beyond the step lets choose-parent and rewiring pick among many
        # prefixes, which is how the discriminator shapes the tree; with neighbours only within
        # `range` a 7-D tree offers about one parent per node and D has little to choose from.
        planner={"max_iterations": 1200, "range": 0.5, "resolution": 0.02, **LOOP_NEIGHBOURS}))
    seed: int = 0

    @classmethod
    def quick(cls) -> SphereSettings:
        """A few queries and small budgets: for tests and CI."""
        loop = LoopSettings(iterations=1, discriminator_weight=5.0, every_state=True, naive_fake_share=0.5, ensemble=1,
                            keep_first_network=False, restarts=1, planner={"max_iterations": 400, "range": 0.5, "resolution": 0.05, **LOOP_NEIGHBOURS},
                            training=D.TrainingSettings(epochs=2, min_steps=100, progress=False))
        return cls(starts=3, goals=4, heldout_starts=1, heldout_goals=4, goal_set_size=4, check_resolution=0.02,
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
        if settings.clearance < 0:
            raise ValueError(f"SphereSettings.clearance must be ≥ 0 m, got {settings.clearance}")
        # What the demonstrator plans in: the sphere grown by the clearance it keeps.
        self.demonstrator = advplan.CollisionWorld(self.arm)
        self.demonstrator.add_obstacle("sphere", advplan.Shape.sphere(settings.sphere_radius + settings.clearance),
                                       np.array(settings.sphere_centre))
        # Success is judged against the sphere alone (limits and self-collision hold by planning).
        self.sphere_only = advplan.CollisionWorld(self.arm, self_collision=False)
        self.sphere_only.add_obstacle("sphere", advplan.Shape.sphere(settings.sphere_radius), np.array(settings.sphere_centre))

    # ---- the scene ----
    def starts(self, count: int, seed: int) -> list[np.ndarray]:
        """Arm down at the side, varied: seeded, valid for the demonstrator."""
        rng = np.random.default_rng(seed)
        base = np.array([1.2, 0.2, 0.0, 0.3, 0.0, 0.0, 0.0])
        found: list[np.ndarray] = []
        while len(found) < count:
            q = np.clip(base + rng.normal(0, [0.2, 0.25, 0.3, 0.2, 0.2, 0.3, 0.3]), self.arm.lower_limits, self.arm.upper_limits)
            if self.demonstrator.is_valid(q):
                found.append(q)
        return found

    def goal_positions(self, count: int) -> np.ndarray:
        a, b = np.array(self.settings.line_start), np.array(self.settings.line_end)
        t = np.linspace(0, 1, count)[:, None] if count > 1 else np.array([[0.5]])
        return a + t * (b - a)

    def heldout_positions(self, count: int, seed: int) -> np.ndarray:
        """Uniform in the goal line's bounding box widened by heldout_spread: off the line."""
        a, b = np.array(self.settings.line_start), np.array(self.settings.line_end)
        low, high = np.minimum(a, b) - self.settings.heldout_spread, np.maximum(a, b) + self.settings.heldout_spread
        return np.random.default_rng(seed).uniform(low, high, (count, 3))

    def goal_set(self, position: np.ndarray, seed: int) -> np.ndarray:
        """Hand at `position` (any orientation): shoulder_2 spread over its range, IK for the rest,
        valid for the demonstrator (clear of the sphere), so that success is possible."""
        target = np.eye(4)
        target[:3, 3] = position
        ik = advplan.IkSettings(orientation=False, seed=seed)
        return advplan.sample_goal_set(self.demonstrator, "hand", target, "shoulder_2", self.settings.goal_set_size, ik)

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
        clock = RunClock(self.run_dir)  # the time spent on the folder, before a resume too
        stages: dict[str, float] = {}
        t = time.perf_counter()
        # One run seed derives every other: the scene's, the planner's and the training's.
        scene_seed = advplan.derive_seed(s.seed, 0) % 2**31
        train_queries = self.queries(self.starts(s.starts, scene_seed), self.goal_positions(s.goals), scene_seed)
        heldout = self.queries(self.starts(s.heldout_starts, scene_seed + 1000),
                               self.heldout_positions(s.heldout_goals, scene_seed + 3000), scene_seed + 2000)
        loop_settings = s.loop.for_run(s.seed)
        stages["scene_s"] = time.perf_counter() - t

        t = time.perf_counter()
        if not resume and complete_iterations(self.run_dir):  # before writing anything into a finished run
            raise FileExistsError(f"{self.run_dir} already holds iterations; resume, or choose another folder")
        demonstrations = self.demonstrations("demonstrations.npz", train_queries, advplan.derive_seed(s.seed, 3), resume)
        # Unseen real motions for the held-out queries: what D's held-out AUC compares planner motions with.
        heldout_demonstrations = self.demonstrations("heldout_demonstrations.npz", heldout, advplan.derive_seed(s.seed, 4),
                                                     resume)
        stages["demonstrations_s"] = time.perf_counter() - t

        encoder = advplan.MotionEncoder(self.arm, edge_step=s.edge_step)

        def evaluate(iteration: int, results: list[advplan.PlanResult], plan, folder: Path) -> dict[str, Any]:
            held = plan(heldout)
            shown, held_shown = [self.succeeded(r) for r in results], [self.succeeded(r) for r in held]
            record = {"success_rate": float(np.mean(shown)), "successes": int(sum(shown)), "queries": len(shown),
                      "heldout_success_rate": float(np.mean(held_shown)) if held else float("nan"),
                      "heldout_successes": int(sum(held_shown)), "heldout_queries": len(held_shown),
                      "heldout_solved": float(np.mean([r.status == advplan.PlanStatus.exact for r in held])) if held else float("nan")}
            weights = folder / "weights.safetensors"
            if weights.is_file():  # this iteration's D: unseen demonstrations vs. the planner's held-out motions
                planned = [r.path for r in held if len(r.path) >= 2]
                record["d_heldout_auc"] = heldout_auc(advplan.DiscriminatorNetwork.load(str(weights)),
                                                      [encoder.encode(p) for p in heldout_demonstrations],
                                                      [encoder.encode(p) for p in planned])
            return record

        loop = AdversarialLoop(self.free, encoder, demonstrations, train_queries, loop_settings, self.run_dir, evaluate,
                               progress=progress, ray_address=ray_address, world_factory=free_world,
                               experiment=dataclasses.asdict(s), clock=clock)
        iterations = loop.run(resume=resume)
        summary = {
            "settings": dataclasses.asdict(s), "version": advplan.__version__,
            "training_queries": len(train_queries), "heldout_queries": len(heldout),
            "demonstrations": len(demonstrations), "stages": stages,
            "wall_time_s": clock.record(), "iterations": iterations,
        }
        write_json(self.run_dir / "results.json", summary)
        write_text(self.run_dir / "results.md", table(summary))
        plot_success(summary, self.run_dir / "success.png")
        self.plot_end_configurations(train_queries, self.run_dir / "end_configurations.png")
        return summary

    def demonstrations(self, name: str, queries: list[Query], seed: int, resume: bool) -> list[np.ndarray]:
        """Paths planned around the sphere, keeping the clearance (kept in the run folder: a resumed run loads them)."""
        s = self.settings
        file = self.run_dir / name
        if resume and file.is_file():
            return load_paths(file)
        planner = advplan.RrtStarSettings(**s.loop.planner)
        planner.seed = seed
        results = advplan.plan_many([advplan.PlanningProblem(self.demonstrator, q.start, q.goals, goal_tolerance=s.loop.goal_tolerance)
                                     for q in queries], planner, threads=s.loop.threads)
        paths = [r.path for r in results if r.status == advplan.PlanStatus.exact]
        save_paths(file, paths)
        return paths

    def plot_end_configurations(self, queries: list[Query], out: Path) -> None:
        """Top view like the paper's Figure 3: the sphere, and the arm at the middle of each plan,
        naive (iteration 0) and learned (the last iteration); arms that meet the sphere in red."""
        plt = plots.pyplot()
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
        plots.save(figure, out, dpi=110)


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
    plt = plots.pyplot()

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
    plots.save(figure, out, dpi=120)


# ---- several seeds and placements ----

@dataclass(frozen=True)
class Placement:
    """Where the sphere and the goal line are (torso frame, metres)."""

    sphere_centre: tuple[float, float, float]
    sphere_radius: float
    line_start: tuple[float, float, float]
    line_end: tuple[float, float, float]

    @classmethod
    def of(cls, settings: SphereSettings) -> Placement:
        return cls(settings.sphere_centre, settings.sphere_radius, settings.line_start, settings.line_end)


#: The committed placements. "default" is the one settings are chosen on; "lower" (a smaller
#: sphere, lower and further to the right, the goal line moved with it) was fixed before any
#: learning ran on it, from naive planning alone (it had to stand in the naive paths' way), and
#: is only reported.
PLACEMENTS = {
    "default": Placement.of(SphereSettings()),
    "lower": Placement((0.22, -0.32, 0.02), 0.10, (0.45, -0.55, 0.0), (0.45, -0.15, 0.25)),
}
#: What run_study aggregates per iteration: mean and sd over the seeds.
STUDY_FIGURES = ("success_rate", "heldout_success_rate", "d_heldout_auc", "val_auc", "mean_path_length")


def run_study(settings: SphereSettings, out: str | Path, placements: dict[str, Placement], seeds: list[int], *,
              resume: bool = False, progress: bool = True, ray_address: str | None = None) -> dict[str, Any]:
    """The experiment for every placement and seed, each in out/<placement>/seed_<seed>/ (resumable
    on its own); out/results.json holds each placement's iterations as mean and sd over the seeds
    (the top-level `iterations` are the first placement's), results.md and success.png show them."""
    out = Path(out)
    if not placements or not seeds:
        raise ValueError("run_study: needs at least one placement and one seed")
    runs: dict[str, list[dict[str, Any]]] = {}
    for name, placement in placements.items():
        for seed in seeds:
            one = dataclasses.replace(settings, seed=seed, **dataclasses.asdict(placement))
            run_dir = out / name / f"seed_{seed}"
            if resume and (run_dir / "results.json").is_file() and finished_run(run_dir, one.loop.iterations, dataclasses.asdict(one)):
                summary = read_json(run_dir / "results.json")
            else:
                summary = SphereExperiment(one, run_dir).run(resume=resume, progress=progress, ray_address=ray_address)
            runs.setdefault(name, []).append(summary)
    return write_study(settings, placements, seeds, runs, out)


def counted(record: dict[str, Any], summary: dict[str, Any]) -> dict[str, Any]:
    """An iteration's record with its success counts: recorded since they were; for runs written
    before, the rate times the run's query count (each rate is successes over every query, so the
    product is a whole number; anything else is refused)."""
    if "successes" in record:
        return record
    out = dict(record)
    for rate, successes, queries, total in (("success_rate", "successes", "queries", "training_queries"),
                                            ("heldout_success_rate", "heldout_successes", "heldout_queries", "heldout_queries")):
        n = summary[total]
        hits = record[rate] * n if n else 0.0
        if abs(hits - round(hits)) > 1e-6:
            raise ValueError(f"{rate} {record[rate]} is not a count over {n} queries (iteration {record['iteration']})")
        out[successes], out[queries] = round(hits), n
    return out


def write_study(settings: SphereSettings, placements: dict[str, Placement], seeds: list[int],
                runs: dict[str, list[dict[str, Any]]], out: Path) -> dict[str, Any]:
    """run_study's summary of its runs' results (one per placement and seed): per placement the
    query counts of every seed, and per iteration the success rates pooled over the seeds' queries
    (`success_pooled`, `heldout_success_pooled`: what the targets are judged on) beside the mean ±
    sd of the seeds' own rates; out/results.json, results.md, success.png."""
    study = {"settings": dataclasses.asdict(settings), "version": advplan.__version__, "seeds": list(seeds),
             # The runs' own times, summed: a study resumed from finished runs costs what they cost.
             "kernels": D.kernel_report(), "wall_time_s": float(sum(s["wall_time_s"] for r in runs.values() for s in r)),
             "placements": []}
    for name, summaries in runs.items():
        iterations = aggregate([s["iterations"] for s in summaries], STUDY_FIGURES)
        for row, records in zip(iterations, zip(*[[counted(r, s) for r in s["iterations"]] for s in summaries]), strict=True):
            row["success_pooled"] = pooled(list(records), "successes", "queries")
            row["heldout_success_pooled"] = pooled(list(records), "heldout_successes", "heldout_queries")
        study["placements"].append({"name": name, **dataclasses.asdict(placements[name]),
                                    "training_queries": [s["training_queries"] for s in summaries],
                                    "heldout_queries": [s["heldout_queries"] for s in summaries],
                                    "iterations": iterations})
    study["iterations"] = study["placements"][0]["iterations"]
    write_json(out / "results.json", study)
    write_text(out / "results.md", study_table(study))
    plot_study(study, out / "success.png")
    return study


def study_table(study: dict[str, Any]) -> str:
    def cell(row: dict[str, Any], figure: str, percent: bool = True) -> str:
        if figure not in row:
            return "–"
        if percent:  # pooled over the seeds' queries, then the seeds' own rates' mean ± sd
            shown = row[figure.replace("_rate", "_pooled")]
            return (f"{100 * shown['rate']:.1f} % ({shown['successes']}/{shown['queries']}; "
                    f"{100 * row[figure]:.1f} ± {100 * row[figure + '_sd']:.1f})")
        return f"{row[figure]:.2f} ± {row[figure + '_sd']:.2f}"

    def counts(values: list[int]) -> str:
        return str(values[0]) if len(set(values)) == 1 else " / ".join(map(str, values))

    lines = [(f"Seeds {study['seeds']}; success: pooled over the seeds' queries (successes / plans; the mean ± sd "
              f"of the seeds' own rates); other figures mean ± sd over the seeds; wall time {study['wall_time_s']:.0f} s."), ""]
    for placement in study["placements"]:
        heading = (f"### {placement['name']}: sphere r {placement['sphere_radius']} m at {tuple(placement['sphere_centre'])}, "
                   f"goal line {tuple(placement['line_start'])} → {tuple(placement['line_end'])}; "
                   f"{counts(placement['training_queries'])} training queries, {counts(placement['heldout_queries'])} "
                   f"held-out (per seed)")
        lines += [heading, "",
                  "| iteration | success | held-out success | paper (Table I) | D held-out AUC | D val. AUC | path length (rad) |",
                  "|---:|---:|---:|---:|---:|---:|---:|"]
        for row in placement["iterations"]:
            i = row["iteration"]
            paper = f"{PAPER_SUCCESS[i]:.2%}" if i < len(PAPER_SUCCESS) else "–"
            lines.append(f"| {i}{' (naive)' if i == 0 else ''} | {cell(row, 'success_rate')} | "
                         f"{cell(row, 'heldout_success_rate')} | {paper} | {cell(row, 'd_heldout_auc', False)} | "
                         f"{cell(row, 'val_auc', False)} | {cell(row, 'mean_path_length', False)} |")
        lines.append("")
    return "\n".join(lines)


def plot_study(study: dict[str, Any], out: Path) -> None:
    plt = plots.pyplot()

    placements = study["placements"]
    figure, axes = plt.subplots(1, len(placements), figsize=(5 * len(placements), 3.6), sharey=True, squeeze=False)
    for axis, placement in zip(axes[0], placements):
        rows = placement["iterations"]
        its = np.array([r["iteration"] for r in rows])
        for figure_name, style, label in (("success_rate", "o-", "training queries"), ("heldout_success_rate", "s--", "held-out")):
            mean = np.array([r[figure_name] for r in rows])
            sd = np.array([r[figure_name + "_sd"] for r in rows])
            axis.plot(its, mean, style, label=f"advplan, {label}")
            axis.fill_between(its, mean - sd, mean + sd, alpha=0.2)
        axis.plot(range(len(PAPER_SUCCESS)), PAPER_SUCCESS, "k^:", label="Virga et al., Table I")
        axis.set_xticks(its)
        axis.set_xlabel("iteration (0 = naive)")
        axis.set_title(f"{placement['name']} placement, {len(study['seeds'])} seeds (mean ± sd)", fontsize=9)
        axis.set_ylim(0, 1.05)
    axes[0][0].set_ylabel("success rate (sphere avoided)")
    axes[0][0].legend(fontsize=8, loc="lower right")
    plots.save(figure, out, dpi=120)


# ---- what each part of the method is worth ----

#: The ablation (docs/sphere.md, "Iterations that hold"): the defaults, then each without one part, then each
#: with one more remedy (those the human ablation adds), on the default placement and the same
#: seeds. Each entry edits the default settings.
ABLATIONS: dict[str, Callable[[SphereSettings], SphereSettings]] = {
    "defaults": lambda s: s,
    "one network (the newest D alone)": lambda s: with_loop(s, ensemble=1),
    "no clearance (demonstrations graze the sphere)": lambda s: dataclasses.replace(s, clearance=0.0),
    "no naive anchor (all fakes weigh alike)": lambda s: with_loop(s, naive_fake_share=None),
    "node prefixes (edges not drawn, prefixes end at nodes)": lambda s: with_loop(dataclasses.replace(s, edge_step=0.0),
                                                                                  every_state=False),
    "the paper's loop (+ clearance)": lambda s: with_training(with_loop(dataclasses.replace(s, edge_step=0.0),
                                                                        every_state=False, naive_fake_share=None,
                                                                        ensemble=1),
                                                              min_steps=0),
    "+ weight decay 1e-3 on D": lambda s: with_training(s, weight_decay=1e-3),
}


def run_ablation(settings: SphereSettings, out: str | Path, seeds: list[int], *, variants: Collection[str] | None = None,
                 resume: bool = False, progress: bool = True, ray_address: str | None = None) -> dict[str, Any]:
    """Every ABLATIONS variant of `settings` (or only `variants`, names of it; the others' rows are
    kept from an earlier out/results.json) on the default placement, as a study in out/<n>/ (n its
    position, resumable); out/results.json and results.md put them side by side."""
    out = Path(out)

    def run(index: int, name: str) -> dict[str, Any]:
        study = run_study(ABLATIONS[name](settings), out / f"{index}", {"default": PLACEMENTS["default"]}, seeds,
                          resume=resume, progress=progress, ray_address=ray_address)
        return {"variant": name, "folder": f"{index}", "wall_time_s": study["wall_time_s"], "iterations": study["iterations"]}

    return ablation_study(out, list(ABLATIONS), seeds, variants, run, ablation_table, placement="default")


def ablation_table(summary: dict[str, Any]) -> str:
    def cells(row: dict[str, Any], figure: str) -> str:
        return " / ".join(f"{100 * r[figure]:.0f}" for r in row["iterations"])

    last_iteration = len(summary["variants"][0]["iterations"]) - 1
    lines = [(f"Default placement, seeds {summary['seeds']}: mean success (%) over the seeds at iterations 0 … "
              f"{last_iteration}; 'worst' is the lowest mean from iteration 1 on, 'last' the last iteration's mean ± sd."), "",
             "| variant | success (training queries) | worst | last | held-out | held-out last |", "|---|---|---:|---:|---|---:|"]
    for row in summary["variants"]:
        last, later = row["iterations"][-1], row["iterations"][1:]
        lines.append(f"| {row['variant']} | {cells(row, 'success_rate')} | {100 * min(r['success_rate'] for r in later):.1f} | "
                     f"{100 * last['success_rate']:.1f} ± {100 * last['success_rate_sd']:.1f} | {cells(row, 'heldout_success_rate')} | "
                     f"{100 * last['heldout_success_rate']:.1f} ± {100 * last['heldout_success_rate_sd']:.1f} |")
    lines.append("")
    lines.append(f"Wall time {summary['wall_time_s']:.0f} s.")
    return "\n".join(lines) + "\n"
