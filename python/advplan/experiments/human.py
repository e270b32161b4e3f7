"""Learning to move like a human from the CMU motion capture database (Virga et al. 2018, Section IV-B).

Arm motions (advplan.human_motion) are split by trial into training and unseen test motions. Each
motion becomes a planning query for the human arm: start and goal configurations by inverse
kinematics on the motion's first and last elbow and wrist positions, scaled to the arm's segment
lengths (directions kept). The training motions are the demonstrations and their start/goal pairs the
loop's queries. At the evaluated iterations every test motion is planned with that iteration's cost and
compared with the human motion: RMSE of the elbow and of the hand (the wrist, where our key-point
chain ends) positions, both paths resampled to 30 points by their key-point arc length. Baselines:
straight-line joint interpolation and naive RRT* (iteration 0).
"""

from __future__ import annotations

import dataclasses
import json
import time
from dataclasses import dataclass, field
from itertools import pairwise
from pathlib import Path
from typing import Any

import numpy as np

import advplan
from advplan import discriminator as D
from advplan import human_motion as H
from advplan.adversarial import AdversarialLoop, LoopSettings, Query
from advplan.runs import complete_iterations, load_paths, save_paths, write_json, write_text

#: Virga et al., Table II: RMSE (m) of the naive planner and of the learned one.
PAPER_RMSE = {"elbow": {"naive": 0.333, "learned": 0.272}, "hand": {"naive": 0.005, "learned": 0.001}}
KEY_LINKS = ["shoulder", "elbow", "wrist"]


@dataclass
class HumanSettings:
    motion: H.MotionSettings = field(default_factory=H.MotionSettings)
    #: Only these subjects ("01", …); None: every subject in the database.
    subjects: tuple[str, ...] | None = None
    #: Share of each subject's trials held out as unseen test motions (whole trials, seeded).
    test_fraction: float = 1 / 3
    max_test_motions: int = 600
    #: At most this many training queries (a seeded subset); None: all. Demonstrations are all training motions.
    max_training_queries: int | None = None
    #: Start/goal configurations whose elbow or wrist misses the retargeted position by more are dropped (m).
    retarget_tolerance: float = 0.01
    evaluate_iterations: tuple[int, ...] = (0, 1, 2, 5, 10)
    rmse_points: int = 30
    #: Joint-space step for drawing plans densely before the RMSE (rad).
    rmse_resolution: float = 0.02
    normalisation: str = "mean_direction"
    #: Perturbed paths per training query that join the fakes (see HumanExperiment.perturbed_paths).
    perturbed_fakes: int = 0
    #: Standard deviation of the perturbation of their waypoints (rad).
    perturbation: float = 0.3
    #: Demonstrations are redrawn with states this far apart (summed elbow and wrist travel, m) before
    #: encoding, so that D compares them with planner paths at the planner's resolution (a path's
    #: states are its tree nodes); None keeps the motion capture's state rate.
    demonstration_step_m: float | None = 0.15
    #: r draws every planner edge at this joint-space step (rad; MotionEncoder.edge_step): with it,
    #: demonstrations should keep a fine state rate too (a small demonstration_step_m, or None).
    edge_step: float = 0.0
    #: Weight 1, not the sphere's 5: with 5 the planner chases a weak early D into detours and the
    #: RMSE doubles at iteration 1 (README, "Learning to be human").
    loop: LoopSettings = field(default_factory=lambda: LoopSettings(
        iterations=10, discriminator_weight=1.0,
        planner={"max_iterations": 2000, "range": 0.5, "resolution": 0.02, "neighbour_radius": 1.5}))
    seed: int = 0

    @classmethod
    def quick(cls) -> HumanSettings:
        """One subject, a few queries, small budgets: for tests and CI."""
        loop = LoopSettings(iterations=1, discriminator_weight=5.0,
                            planner={"max_iterations": 300, "range": 0.5, "resolution": 0.05, "neighbour_radius": 1.5},
                            training=D.TrainingSettings(epochs=2, progress=False))
        return cls(subjects=("06",), max_test_motions=6, max_training_queries=12, evaluate_iterations=(0, 1), loop=loop)


def world() -> advplan.CollisionWorld:
    """The human arm with self-collision (also rebuilt by Ray workers)."""
    return advplan.CollisionWorld(advplan.human_arm())


def split_trials(motions: H.ArmMotions, fraction: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Indices of training and test motions: per subject, a seeded `fraction` of its trials (at
    least one if it has two or more) is held out whole, so no test motion shares a trial with training."""
    rng = np.random.default_rng(seed)
    test_trials: set[str] = set()
    by_subject: dict[str, list[str]] = {}
    for trial in sorted(set(motions.trials)):
        by_subject.setdefault(trial.split("_")[0], []).append(trial)
    for trials in by_subject.values():
        if len(trials) >= 2:
            count = max(1, round(fraction * len(trials)))
            test_trials.update(rng.choice(trials, size=count, replace=False).tolist())
    is_test = np.array([t in test_trials for t in motions.trials])
    return np.flatnonzero(~is_test), np.flatnonzero(is_test)


class HumanExperiment:
    def __init__(self, settings: HumanSettings, database: str | Path, run: str | Path,
                 cache_dir: str | Path | None = None) -> None:
        self.settings = settings
        self.database = Path(database)
        self.run_dir = Path(run)
        self.cache_dir = cache_dir
        self.arm = advplan.human_arm()
        self.world = world()
        self.encoder = advplan.MotionEncoder(self.arm, KEY_LINKS, 30, settings.normalisation, settings.edge_step)
        points = self.arm.link_positions(np.zeros(self.arm.dof), KEY_LINKS)
        self.shoulder = points[0]
        self.upper_arm, self.forearm = (float(np.linalg.norm(points[1] - points[0])),
                                        float(np.linalg.norm(points[2] - points[1])))

    # ---- retargeting ----
    def scaled(self, points: np.ndarray) -> np.ndarray:
        """Human key points (n, 3, 3), shoulder at the origin → the arm's proportions, directions kept,
        in the arm's model frame (its shoulder where the arm has it)."""
        upper = points[:, 1] - points[:, 0]
        fore = points[:, 2] - points[:, 1]
        elbow = self.upper_arm * upper / np.linalg.norm(upper, axis=1, keepdims=True)
        wrist = elbow + self.forearm * fore / np.linalg.norm(fore, axis=1, keepdims=True)
        return self.shoulder + np.stack([np.zeros_like(elbow), elbow, wrist], axis=1)

    def configuration(self, elbow: np.ndarray, wrist: np.ndarray, seed: int) -> tuple[np.ndarray, float]:
        """IK in two steps that the arm's structure separates: shoulder_0/1 place the elbow; then
        shoulder_2 (upper-arm twist) and the elbow place the wrist. The wrist joints stay at 0.
        Returns the configuration and the larger of the two position errors (m)."""
        names = self.arm.joint_names
        ik = advplan.IkSettings(orientation=False, seed=seed, attempts=10)
        guess = np.zeros(self.arm.dof)
        target = np.eye(4)
        target[:3, 3] = elbow
        first = advplan.solve_ik(self.arm, "elbow", target, guess, ik, locked=names[2:])
        target[:3, 3] = wrist
        second = advplan.solve_ik(self.arm, "wrist", target, first.q, ik,
                                  locked=[names[0], names[1], *names[4:]])
        q = second.q
        reached = self.arm.link_positions(q, ["elbow", "wrist"])
        return q, float(max(np.linalg.norm(reached[0] - elbow), np.linalg.norm(reached[1] - wrist)))

    def queries(self, motions: H.ArmMotions, seed: int) -> tuple[list[Query], list[int]]:
        """A query per motion whose start and goal retarget within the tolerance and are valid; with
        the indices of the motions kept."""
        queries, kept = [], []
        for i, points in enumerate(motions.points):
            ends = self.scaled(points[[0, -1]])
            start, start_error = self.configuration(ends[0, 1], ends[0, 2], seed + 2 * i)
            goal, goal_error = self.configuration(ends[1, 1], ends[1, 2], seed + 2 * i + 1)
            if max(start_error, goal_error) <= self.settings.retarget_tolerance and self.world.is_valid(start) \
                    and self.world.is_valid(goal):
                queries.append(Query(start, goal[None]))
                kept.append(i)
        return queries, kept

    def sparse(self, points: np.ndarray) -> np.ndarray:
        """A demonstration redrawn with states demonstration_step_m apart (see HumanSettings)."""
        step = self.settings.demonstration_step_m
        if step is None:
            return points
        arc = np.linalg.norm(np.diff(points, axis=0), axis=2).sum()
        return resample_by_arc_length(points, max(2, int(np.ceil(arc / step)) + 1))

    def perturbed_paths(self, queries: list[Query], seed: int) -> list[np.ndarray]:
        """perturbed_fakes paths per query: the straight joint line start → goal with 1–3 waypoints
        moved by N(0, perturbation²) per joint, clipped into the limits, edges cut to the planner's
        range. Motions a planner makes and no human does: as fakes from the first training on, D
        learns to reject detours before the planner has to find them."""
        rng = np.random.default_rng(seed)
        step = float(self.settings.loop.planner.get("range", 0.5))
        lower, upper = self.arm.lower_limits, self.arm.upper_limits
        paths = []
        for query in queries:
            start, goal = query.start, query.goals[0]
            for _ in range(self.settings.perturbed_fakes):
                waypoints = int(rng.integers(1, 4))
                t = np.sort(rng.uniform(0.15, 0.85, waypoints))
                middle = start + t[:, None] * (goal - start) + rng.normal(0, self.settings.perturbation, (waypoints, len(start)))
                paths.append(subdivide(np.vstack([start, np.clip(middle, lower, upper), goal]), step))
        return paths

    # ---- evaluation ----
    def plan_key_points(self, path: np.ndarray) -> np.ndarray:
        """Key points of the motion the arm makes along a joint-space path (drawn densely)."""
        return self.encoder.key_points(subdivide(path, self.settings.rmse_resolution))

    def rmse(self, human: np.ndarray, path: np.ndarray) -> tuple[float, float]:
        """RMSE (m) of elbow and wrist between a scaled human motion and a plan, both resampled to
        rmse_points by key-point arc length."""
        a = resample_by_arc_length(human, self.settings.rmse_points)
        b = resample_by_arc_length(self.plan_key_points(path), self.settings.rmse_points)
        error = np.linalg.norm(a - b, axis=2)  # (points, key points)
        rms = np.sqrt((error ** 2).mean(axis=0))
        return float(rms[1]), float(rms[2])

    def rmse_summary(self, humans: list[np.ndarray], paths: list[np.ndarray]) -> dict[str, float]:
        """Mean (and median) over the motions; a motion without a plan counts as its straight line."""
        pairs = np.array([self.rmse(h, p) for h, p in zip(humans, paths)])
        return {"rmse_elbow_m": float(pairs[:, 0].mean()), "rmse_hand_m": float(pairs[:, 1].mean()),
                "rmse_elbow_median_m": float(np.median(pairs[:, 0])), "rmse_hand_median_m": float(np.median(pairs[:, 1]))}

    # ---- the run ----
    def run(self, resume: bool = False, progress: bool = True, ray_address: str | None = None) -> dict[str, Any]:
        s = self.settings
        wall = time.perf_counter()
        stages: dict[str, float] = {}
        if not resume and complete_iterations(self.run_dir):  # before writing anything into a finished run
            raise FileExistsError(f"{self.run_dir} already holds iterations; resume, or choose another folder")

        t = time.perf_counter()
        motions = H.load_arm_motions(self.database, s.motion, cache_dir=self.cache_dir, progress=progress,
                                     subjects=s.subjects)
        stages["motion_capture_s"] = time.perf_counter() - t

        t = time.perf_counter()
        train_index, test_index = split_trials(motions, s.test_fraction, s.seed)
        rng = np.random.default_rng(s.seed + 1)
        if len(test_index) > s.max_test_motions:
            test_index = np.sort(rng.choice(test_index, s.max_test_motions, replace=False))
        train, test = motions.select(train_index), motions.select(test_index)
        query_pool = np.arange(len(train))
        if s.max_training_queries is not None and len(train) > s.max_training_queries:
            query_pool = np.sort(rng.choice(len(train), s.max_training_queries, replace=False))
        train_queries, _ = self.queries(train.select(query_pool), s.seed)
        test_queries, test_kept = self.queries(test, s.seed + 100_000)
        test_humans = [self.scaled(test.points[i]) for i in test_kept]
        self.run_dir.mkdir(parents=True, exist_ok=True)
        save_paths(self.run_dir / "test_motions.npz", test_humans)  # for the figures, redrawn from the folder
        stages["retargeting_s"] = time.perf_counter() - t
        if not train_queries or not test_queries:
            raise ValueError(f"{self.database}: no motion retargets within {s.retarget_tolerance} m "
                             f"({len(train)} training, {len(test)} test motions)")

        straight = self.rmse_summary(test_humans, [np.stack([q.start, q.goals[0]]) for q in test_queries])

        def evaluate(iteration: int, results: list[advplan.PlanResult], plan, folder: Path) -> dict[str, Any]:
            if iteration not in s.evaluate_iterations and iteration != s.loop.iterations:
                return {}
            t = time.perf_counter()
            planned = plan(test_queries)
            paths = [r.path if len(r.path) >= 2 else np.stack([q.start, q.goals[0]]) for r, q in zip(planned, test_queries)]
            save_paths(folder / "test_paths.npz", paths)
            record = self.rmse_summary(test_humans, paths)
            record["test_solved"] = float(np.mean([r.status == advplan.PlanStatus.exact for r in planned]))
            record["evaluate_seconds"] = time.perf_counter() - t
            return record

        demonstrations = [self.sparse(p) for p in train.points]
        extra_fakes = self.perturbed_paths(train_queries, s.seed + 7)
        loop = AdversarialLoop(self.world, self.encoder, demonstrations, train_queries, s.loop, self.run_dir, evaluate,
                               key_point_demonstrations=True, progress=progress, ray_address=ray_address,
                               world_factory=world, experiment=dataclasses.asdict(s),
                               extra_fakes=extra_fakes)
        iterations = loop.run(resume=resume)
        summary = {
            "settings": dataclasses.asdict(s), "version": advplan.__version__, "database": str(self.database),
            "motions": len(motions), "trials": len(set(motions.trials)),
            "training_motions": len(train), "test_motions": len(test), "training_queries": len(train_queries),
            "test_queries": len(test_queries), "demonstration_samples": len(loop.real),
            "baselines": {"straight_line": straight}, "stages": stages,
            "wall_time_s": time.perf_counter() - wall, "iterations": iterations,
        }
        write_json(self.run_dir / "results.json", summary)
        write_text(self.run_dir / "results.md", table(summary))
        self.figures()
        return summary

    def figures(self) -> None:
        """rmse.png and motions.png, from the run folder alone."""
        plot_rmse(json.loads((self.run_dir / "results.json").read_text()), self.run_dir / "rmse.png")
        self.plot_motions(load_paths(self.run_dir / "test_motions.npz"), self.run_dir / "motions.png")

    def plot_motions(self, humans: list[np.ndarray], out: Path, count: int = 3) -> None:
        """The test motions whose wrist travels farthest (count of them), front (y–z) and side (x–z)
        views: elbow and wrist of the human (scaled to the arm), of naive RRT* and of the last iteration."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        done = [i for i in complete_iterations(self.run_dir)
                if (self.run_dir / f"iteration_{i:03d}" / "test_paths.npz").is_file()]
        if not done:
            return
        naive = load_paths(self.run_dir / f"iteration_{done[0]:03d}" / "test_paths.npz")
        learned = load_paths(self.run_dir / f"iteration_{done[-1]:03d}" / "test_paths.npz")
        travel = [np.linalg.norm(np.diff(h[:, 2], axis=0), axis=1).sum() for h in humans]
        pick = np.argsort(travel)[::-1][:count]
        figure, axes = plt.subplots(2, len(pick), figsize=(3.6 * len(pick), 6.6), squeeze=False)
        for column, i in enumerate(pick):
            drawn = {"human": (humans[i], "k"), f"naive (iteration {done[0]})": (self.plan_key_points(naive[i]), "tab:red"),
                     f"learned (iteration {done[-1]})": (self.plan_key_points(learned[i]), "tab:blue")}
            for row, (u, v, plane) in enumerate(((1, 2, "front: y left, z up"), (0, 2, "side: x forward, z up"))):
                axis = axes[row, column]
                for label, (points, colour) in drawn.items():
                    axis.plot(points[:, 1, u], points[:, 1, v], "--", color=colour, lw=1)
                    axis.plot(points[:, 2, u], points[:, 2, v], "-", color=colour, lw=1.5, label=label)
                    axis.plot(points[-1, 2, u], points[-1, 2, v], "o", color=colour, ms=3)
                axis.plot(self.shoulder[u], self.shoulder[v], "ks", ms=4)
                axis.set_aspect("equal", adjustable="datalim")
                axis.set_title(f"test motion {i}, {plane}", fontsize=8)
        axes[0, 0].legend(fontsize=7, title="wrist — / elbow --", title_fontsize=7)
        figure.tight_layout()
        figure.savefig(out, dpi=110)
        plt.close(figure)


def subdivide(path: np.ndarray, step: float) -> np.ndarray:
    """A joint-space path with every edge cut into equal pieces no longer than `step`."""
    parts = [path[:1]]
    for a, b in pairwise(path):
        pieces = max(1, int(np.ceil(np.linalg.norm(b - a) / step)))
        parts.append(a + np.linspace(0, 1, pieces + 1)[1:, None] * (b - a))
    return np.concatenate(parts)


def resample_by_arc_length(points: np.ndarray, count: int) -> np.ndarray:
    """Key-point path (n, k, 3) → (count, k, 3) equally spaced in the summed path length of its key points."""
    steps = np.linalg.norm(np.diff(points, axis=0), axis=2).sum(axis=1)
    arc = np.concatenate([[0.0], np.cumsum(steps)])
    if arc[-1] <= 0:
        return np.repeat(points[:1], count, axis=0)
    targets = np.linspace(0.0, arc[-1], count)
    flat = points.reshape(len(points), -1)
    return np.stack([np.interp(targets, arc, flat[:, c]) for c in range(flat.shape[1])], axis=1).reshape(count, *points.shape[1:])


def table(summary: dict[str, Any]) -> str:
    straight = summary["baselines"]["straight_line"]
    lines = ["| method | elbow RMSE (m) | hand RMSE (m) | elbow, paper | hand, paper | test solved | D val. accuracy |",
             "|---|---:|---:|---:|---:|---:|---:|",
             f"| straight-line joint interpolation | {straight['rmse_elbow_m']:.3f} | {straight['rmse_hand_m']:.3f} | – | – | – | – |"]
    last = summary["iterations"][-1]["iteration"]
    for record in summary["iterations"]:
        if "rmse_elbow_m" not in record:
            continue
        i = record["iteration"]
        name = "naive RRT* (iteration 0)" if i == 0 else f"iteration {i}"
        paper = "naive" if i == 0 else "learned" if i == last else None
        elbow = f"{PAPER_RMSE['elbow'][paper]:.3f}" if paper else "–"
        hand = f"{PAPER_RMSE['hand'][paper]:.3f}" if paper else "–"
        accuracy = f"{record['val_accuracy']:.2%}" if "val_accuracy" in record else "–"
        lines.append(f"| {name} | {record['rmse_elbow_m']:.3f} | {record['rmse_hand_m']:.3f} | {elbow} | {hand} | "
                     f"{record['test_solved']:.0%} | {accuracy} |")
    lines.append("")
    lines.append(f"{summary['motions']} motions from {summary['trials']} trials; {summary['training_motions']} training motions "
                 f"({summary['demonstration_samples']} demonstration samples with prefixes), {summary['training_queries']} "
                 f"training queries, {summary['test_queries']} test queries; wall time {summary['wall_time_s']:.0f} s.")
    stage = ", ".join(f"{k} {v:.1f}" for k, v in summary["stages"].items())
    per_iteration = [f"{r['iteration']}: plan {r['plan_seconds']:.0f} s" + (f", train {r['train_seconds']:.0f} s" if "train_seconds" in r else "")
                     for r in summary["iterations"]]
    lines.append(f"Stages: {stage}; per iteration: " + "; ".join(per_iteration) + ".")
    return "\n".join(lines) + "\n"


def plot_rmse(summary: dict[str, Any], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    records = [r for r in summary["iterations"] if "rmse_elbow_m" in r]
    its = [r["iteration"] for r in records]
    figure, axes = plt.subplots(1, 2, figsize=(9, 3.6))
    for axis, key in zip(axes, ("elbow", "hand")):
        axis.plot(its, [r[f"rmse_{key}_m"] for r in records], "o-", label="advplan (test motions)")
        axis.axhline(summary["baselines"]["straight_line"][f"rmse_{key}_m"], color="0.5", ls=":", label="straight line in joint space")
        last = summary["iterations"][-1]["iteration"]
        axis.plot([0, last], [PAPER_RMSE[key]["naive"], PAPER_RMSE[key]["learned"]], "k^--", label="Virga et al., Table II")
        axis.set_xlabel("iteration (0 = naive RRT*)")
        axis.set_ylabel(f"{key} RMSE (m)")
        axis.set_ylim(bottom=0)
    axes[0].legend(fontsize=7)
    figure.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(out, dpi=120)
    plt.close(figure)
