"""A suite of scenes on which the adversarial loop must learn a behaviour nobody tuned it on.

Each scene is a robot, queries (starts and goal hand positions; training and held-out ones), and a
behaviour that the demonstrator shows and the planner is never told of: geometry the demonstrator
plans around (keeping a clearance) and that the loop's planner cannot see. Three kinds:

- ``avoid``: an obstacle in the way (a sphere or a box);
- ``region``: a half-space the arm keeps out of (a floor it stays above, a wall it stays behind),
  given as a slab far larger than the arm;
- ``approach``: a plate just below each goal hand position, so that the hand arrives from above —
  geometry that moves with the query, so D must learn a relation between the goal and the motion,
  not a place.

A plan shows the behaviour when the whole arm, checked densely along the path, never meets that
geometry (without the clearance). The scenes are split into a tuning half and a reporting half in
SCENES, fixed before any learning ran on them: settings are chosen on the tuning half's training
queries only, and the reporting half is run once with what was chosen.

Rates are pooled over queries and seeds (successes over plans) and also given per seed.
"""

from __future__ import annotations

import dataclasses
import os
import time
from collections.abc import Callable, Collection, Sequence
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
)
from advplan.runs import (
    RunClock,
    ablation_study,
    complete_iterations,
    finished_run,
    load_paths,
    pooled,
    read_json,
    save_paths,
    write_json,
    write_text,
)

#: Where the suite's Panda and iiwa descriptions come from: the shared data beside the repository
#: (ADVPLAN_SHARED_DATA, as the tests read it), or what `advplan suite --robots` sets.
ROBOTS_DIR = Path(os.environ.get("ADVPLAN_SHARED_DATA", Path(__file__).resolve().parents[3].parent / "shared" / "data")) / "robots"


@dataclass(frozen=True)
class Obstacle:
    """Geometry the demonstrator avoids and the planner never sees: a sphere (size = (radius,)) or a
    box (size = full side lengths), at a position in the robot's base frame (m); for ``approach``
    scenes the position is an offset from each goal hand position."""

    shape: str
    size: tuple[float, ...]
    position: tuple[float, float, float]

    def grown(self, margin: float) -> advplan.Shape:
        if self.shape == "sphere":
            return advplan.Shape.sphere(self.size[0] + margin)
        if self.shape == "box":
            return advplan.Shape.box(*(s + 2 * margin for s in self.size))
        raise ValueError(f"Obstacle.shape must be 'sphere' or 'box', got {self.shape!r}")


@dataclass(frozen=True)
class Scene:
    name: str
    robot: str
    behaviour: str
    half: str
    obstacles: tuple[Obstacle, ...]
    #: The arm's start configurations: this one (rad) plus Gaussian noise of start_spread (rad).
    start: tuple[float, ...]
    start_spread: float
    #: Training goal hand positions on the segment goal_from → goal_to (base frame, m); held-out ones
    #: uniform in its bounding box widened by heldout_spread, so most lie off the training segment.
    goal_from: tuple[float, float, float]
    goal_to: tuple[float, float, float]
    #: 1: one goal configuration per query (the IK solution nearest the start); more: a goal set
    #: over the redundant joint.
    goal_set_size: int
    #: The link at the goal position, the joint whose range a goal set spreads over, and the key
    #: links r reads (shoulder, elbow, wrist).
    tip: str
    redundant_joint: str
    key_links: tuple[str, str, str]
    heldout_spread: float = 0.05
    clearance: float = 0.03
    description: str = ""


#: The suite. The tuning half is the one settings may be chosen on; the reporting half only reports.
#: Each obstacle was placed from naive planning alone (it had to stand in the way of a good share of
#: the naive plans), before any learning ran on the scene.
HUMAN_DOWN = (1.2, 0.2, 0.0, 0.3, 0.0, 0.0, 0.0)
_HUMAN = {"robot": "human_arm", "tip": "hand", "redundant_joint": "shoulder_2", "key_links": ("shoulder", "elbow", "hand")}
_PANDA = {"robot": "panda", "tip": "panda_hand", "redundant_joint": "panda_joint1", "key_links": ("panda_link2", "panda_link4", "panda_link7")}
_IIWA = {"robot": "iiwa", "tip": "lbr_iiwa_link_7", "redundant_joint": "lbr_iiwa_joint_1",
             "key_links": ("lbr_iiwa_link_2", "lbr_iiwa_link_4", "lbr_iiwa_link_7")}
SCENES: dict[str, Scene] = {scene.name: scene for scene in (
    # ---- the tuning half ----
    Scene(name="human_sphere", behaviour="avoid", half="tuning", obstacles=(Obstacle("sphere", (0.12,), (0.35, -0.28, 0.10)),),
          start=HUMAN_DOWN, start_spread=0.2, goal_from=(0.50, -0.35, 0.30), goal_to=(0.42, 0.0, 0.45), goal_set_size=8,
          description="a sphere between the arm at the side and hand goals up in front", **_HUMAN),
    Scene(name="panda_box", behaviour="avoid", half="tuning", obstacles=(Obstacle("box", (0.10, 0.10, 0.10), (0.45, 0.0, 0.45)),),
          start=(0.9, -0.3, 0.0, -2.2, 0.0, 1.9, 0.785), start_spread=0.15, goal_from=(0.35, -0.45, 0.40),
          goal_to=(0.50, -0.30, 0.30), goal_set_size=1,
          description="a 10 cm box on the way from the left to the right, one goal configuration per query", **_PANDA),
    Scene(name="panda_approach", behaviour="approach", half="tuning",
          obstacles=(Obstacle("box", (0.16, 0.16, 0.02), (0.0, 0.0, -0.18)),),
          start=(0.0, 0.6, 0.0, -2.0, 0.0, 2.6, 0.785), start_spread=0.15, goal_from=(0.45, -0.35, 0.40),
          goal_to=(0.45, 0.35, 0.40), goal_set_size=8,
          description="a plate 18 cm below each hand goal, the hand starting low: reach it from above", **_PANDA),
    Scene(name="iiwa_ceiling", behaviour="region", half="tuning", obstacles=(Obstacle("box", (4.0, 4.0, 1.0), (0.0, 0.0, 1.32)),),
          start=(1.3, 0.6, 0.0, -1.2, 0.0, 0.8, 0.0), start_spread=0.15, goal_from=(0.55, -0.55, 0.40),
          goal_to=(0.70, -0.30, 0.30), goal_set_size=8,
          description="the whole arm below 0.82 m while it moves from its left to its right", **_IIWA),
    # ---- the reporting half ----
    Scene(name="human_approach", behaviour="approach", half="reporting",
          obstacles=(Obstacle("box", (0.20, 0.20, 0.02), (0.0, 0.0, -0.07)),),
          start=HUMAN_DOWN, start_spread=0.2, goal_from=(0.45, -0.45, 0.05), goal_to=(0.45, -0.10, 0.15), goal_set_size=8,
          description="a plate 7 cm below each hand goal: reach onto it from above", **_HUMAN),
    Scene(name="human_box", behaviour="avoid", half="reporting", obstacles=(Obstacle("box", (0.12, 0.12, 0.12), (0.30, -0.40, 0.05)),),
          start=HUMAN_DOWN, start_spread=0.2, goal_from=(0.50, -0.55, 0.20), goal_to=(0.50, -0.25, 0.30), goal_set_size=1,
          description="a 12 cm box in front of the hand at the side, one goal configuration per query", **_HUMAN),
    Scene(name="panda_ceiling", behaviour="region", half="reporting", obstacles=(Obstacle("box", (4.0, 4.0, 1.0), (0.0, 0.0, 1.26)),),
          start=(1.4, 0.3, 0.0, -1.8, 0.0, 2.1, 0.785), start_spread=0.15, goal_from=(0.35, -0.45, 0.40),
          goal_to=(0.55, -0.25, 0.30), goal_set_size=8,
          description="the whole arm below 0.76 m while it moves from its left to its right", **_PANDA),
    Scene(name="iiwa_sphere", behaviour="avoid", half="reporting", obstacles=(Obstacle("sphere", (0.12,), (0.55, 0.25, 0.55)),),
          start=(1.1, 0.6, 0.0, -1.2, 0.0, 0.8, 0.0), start_spread=0.15, goal_from=(0.55, -0.40, 0.45),
          goal_to=(0.70, -0.10, 0.35), goal_set_size=1,
          description="a sphere on the way from the left to the right, one goal configuration per query", **_IIWA),
)}
TUNING = [name for name, scene in SCENES.items() if scene.half == "tuning"]
REPORTING = [name for name, scene in SCENES.items() if scene.half == "reporting"]


def robot_of(name: str) -> advplan.RobotModel:
    if name == "human_arm":
        return advplan.human_arm()
    if name == "panda":
        return advplan.panda(ROBOTS_DIR / "panda", collision="primitives")
    if name == "iiwa":
        return advplan.kuka_iiwa(ROBOTS_DIR / "kuka_iiwa")
    raise ValueError(f"unknown suite robot {name!r} (known: human_arm, panda, iiwa)")


@dataclass
class SuiteSettings:
    starts: int = 5
    goals: int = 6
    heldout_starts: int = 2
    heldout_goals: int = 6
    check_resolution: float = 0.01
    edge_step: float = 0.15
    #: The demonstrator's planner: the loop's, with this many times its iterations and an RRT-Connect
    #: first phase. With the loop's own budget the planner that sees the geometry solves only 22 of
    #: panda_box's 30 training queries and 2 of its 12 held-out ones (tuning half, seed 0): the
    #: demonstrations would leave out exactly the queries where the way round is long.
    demonstrator_budget: int = 4
    #: LoopSettings' defaults, which the tuning half chose (docs/suite.md).
    loop: LoopSettings = field(default_factory=LoopSettings)
    seed: int = 0

    @classmethod
    def quick(cls) -> SuiteSettings:
        """A few queries, small budgets, one iteration: for tests and CI."""
        loop = LoopSettings(iterations=1, training=D.TrainingSettings(epochs=2, min_steps=60, progress=False),
                            planner={"max_iterations": 400, "range": 0.5, "resolution": 0.05, **LOOP_NEIGHBOURS})
        return cls(starts=2, goals=3, heldout_starts=1, heldout_goals=2, check_resolution=0.02, loop=loop)


class SceneExperiment:
    """One scene, one run seed: demonstrations planned around the unseen geometry, the loop planning
    without it, every iteration judged on training and held-out queries."""

    def __init__(self, scene: Scene, settings: SuiteSettings, run: str | Path) -> None:
        if scene.behaviour not in ("avoid", "region", "approach"):
            raise ValueError(f"scene {scene.name}: behaviour must be avoid, region or approach, got {scene.behaviour!r}")
        self.scene, self.settings, self.run_dir = scene, settings, Path(run)
        self.robot = robot_of(scene.robot)
        if len(scene.start) != self.robot.dof:
            raise ValueError(f"scene {scene.name}: start has {len(scene.start)} joints, the {scene.robot} {self.robot.dof}")
        self.free = advplan.CollisionWorld(self.robot)
        self._worlds: dict[tuple[Any, ...], advplan.CollisionWorld] = {}

    # ---- the scene's geometry ----
    def _world(self, goal: np.ndarray | None, margin: float, self_collision: bool = True) -> advplan.CollisionWorld:
        """The scene's geometry grown by `margin` (for an approach scene, at this goal), built once:
        every plan of every iteration is judged against it."""
        moves = self.scene.behaviour == "approach"
        key = (tuple(np.asarray(goal, dtype=float)) if moves else None, margin, self_collision)
        if key not in self._worlds:
            world = advplan.CollisionWorld(self.robot, self_collision=self_collision)
            for i, obstacle in enumerate(self.scene.obstacles):
                at = np.array(obstacle.position) + (np.asarray(goal) if moves else 0.0)
                world.add_obstacle(f"unseen_{i}", obstacle.grown(margin), at)
            self._worlds[key] = world
        return self._worlds[key]

    def demonstrator(self, goal: np.ndarray) -> advplan.CollisionWorld:
        """What the demonstrator plans in for a goal position: the geometry grown by the clearance."""
        return self._world(goal, self.scene.clearance)

    def judge(self, goal: np.ndarray) -> advplan.CollisionWorld:
        """The geometry alone, as it is: what a plan for this goal must not meet."""
        return self._world(goal, 0.0, self_collision=False)

    # ---- queries ----
    def starts(self, count: int, seed: int) -> list[np.ndarray]:
        rng = np.random.default_rng(seed)
        # A plate of an approach scene stands at the goal, far from the starts: they need only the free world.
        world = self.free if self.scene.behaviour == "approach" else self._world(None, self.scene.clearance)
        found: list[np.ndarray] = []
        for _ in range(2000 * count):
            q = np.clip(np.array(self.scene.start) + rng.normal(0, self.scene.start_spread, self.robot.dof),
                        self.robot.lower_limits, self.robot.upper_limits)
            if world.is_valid(q):
                found.append(q)
                if len(found) == count:
                    return found
        raise RuntimeError(f"scene {self.scene.name}: found {len(found)} of {count} valid starts")

    def train_positions(self, count: int) -> np.ndarray:
        a, b = np.array(self.scene.goal_from), np.array(self.scene.goal_to)
        return a + np.linspace(0, 1, count)[:, None] * (b - a)

    def heldout_positions(self, count: int, seed: int) -> np.ndarray:
        a, b = np.array(self.scene.goal_from), np.array(self.scene.goal_to)
        spread = self.scene.heldout_spread
        return np.random.default_rng(seed).uniform(np.minimum(a, b) - spread, np.maximum(a, b) + spread, (count, 3))

    def goal_set(self, position: np.ndarray, start: np.ndarray, seed: int) -> np.ndarray:
        """Valid goal configurations with the tip at `position`, valid for the demonstrator; for a
        single goal, the one nearest the start in joint space."""
        target = np.eye(4)
        target[:3, 3] = position
        ik = advplan.IkSettings(orientation=False, seed=seed)
        size = max(self.scene.goal_set_size, 8)
        goals = advplan.sample_goal_set(self.demonstrator(position), self.scene.tip, target, self.scene.redundant_joint, size, ik)
        if len(goals) and self.scene.goal_set_size == 1:
            goals = goals[[int(np.argmin(np.linalg.norm(goals - start, axis=1)))]]
        return goals[: self.scene.goal_set_size]

    def queries(self, starts: list[np.ndarray], positions: np.ndarray, seed: int) -> tuple[list[Query], list[np.ndarray]]:
        """Every start with every goal position that IK reaches: the queries and their goal positions."""
        queries, goals = [], []
        for i, position in enumerate(positions):
            for j, start in enumerate(starts):
                goal_set = self.goal_set(position, start, seed + 100 * i + j)
                if len(goal_set):
                    queries.append(Query(start, goal_set))
                    goals.append(position)
        return queries, goals

    # ---- judging ----
    def shows_behaviour(self, path: np.ndarray, goal: np.ndarray) -> bool:
        """The whole arm, checked every check_resolution along the path, never meets the unseen geometry."""
        judge = self.judge(goal)
        return len(path) >= 2 and all(judge.is_motion_valid(a, b, self.settings.check_resolution) for a, b in pairwise(path))

    def succeeded(self, result: advplan.PlanResult, goal: np.ndarray) -> bool:
        return result.status == advplan.PlanStatus.exact and self.shows_behaviour(result.path, goal)

    def plan_seeing(self, queries: list[Query], goals: list[np.ndarray], seed: int, budget: int) -> list[advplan.PlanResult]:
        """Plans in the demonstrator's world (the geometry seen, grown by the clearance) with the loop's
        planner, `budget` times its iterations and, beyond 1, an RRT-Connect first phase."""
        loop = self.settings.loop
        planner = advplan.RrtStarSettings(**loop.planner)
        planner.seed = seed
        planner.max_iterations *= budget
        planner.connect_first = budget > 1
        problems = [advplan.PlanningProblem(self.demonstrator(g), q.start, q.goals, goal_tolerance=loop.goal_tolerance)
                    for q, g in zip(queries, goals)]
        return advplan.plan_many(problems, planner, threads=loop.threads)

    def demonstrations(self, name: str, queries: list[Query], goals: list[np.ndarray], seed: int, resume: bool) -> list[np.ndarray]:
        """The demonstrator's paths (kept in the run folder: a resumed run loads them)."""
        file = self.run_dir / name
        if resume and file.is_file():
            return load_paths(file)
        results = self.plan_seeing(queries, goals, seed, self.settings.demonstrator_budget)
        paths = [r.path for r in results if r.status == advplan.PlanStatus.exact]
        save_paths(file, paths)
        return paths

    # ---- the run ----
    def run(self, resume: bool = False, progress: bool = True) -> dict[str, Any]:
        s, scene = self.settings, self.scene
        clock = RunClock(self.run_dir)
        scene_seed = advplan.derive_seed(s.seed, 0) % 2**31
        train, train_goals = self.queries(self.starts(s.starts, scene_seed), self.train_positions(s.goals), scene_seed)
        heldout, heldout_goals = self.queries(self.starts(s.heldout_starts, scene_seed + 1000),
                                              self.heldout_positions(s.heldout_goals, scene_seed + 3000), scene_seed + 2000)
        if not train:
            raise RuntimeError(f"scene {scene.name}: no training query has a valid goal")
        if not resume and complete_iterations(self.run_dir):
            raise FileExistsError(f"{self.run_dir} already holds iterations; resume, or choose another folder")
        demonstrations = self.demonstrations("demonstrations.npz", train, train_goals, advplan.derive_seed(s.seed, 3), resume)
        heldout_demos = self.demonstrations("heldout_demonstrations.npz", heldout, heldout_goals, advplan.derive_seed(s.seed, 4), resume)
        # The planner that sees the geometry, with the loop's own budget: the share of queries it
        # solves is what the loop's budget allows a planner that knew the behaviour perfectly.
        oracle = [float(np.mean([r.status == advplan.PlanStatus.exact for r in self.plan_seeing(q, g, advplan.derive_seed(s.seed, 5), 1)]))
                  if q else float("nan") for q, g in ((train, train_goals), (heldout, heldout_goals))]
        encoder = advplan.MotionEncoder(self.robot, list(scene.key_links), edge_step=s.edge_step)

        def encode(path: np.ndarray) -> np.ndarray:  # as the loop's D sees a motion
            return D.encode_motion(encoder, path, goal=s.loop.goal_conditioned)

        heldout_real = [encode(p) for p in heldout_demos]
        naive: dict[str, Any] = {}  # the naive training plans, encoded once, and which show the behaviour

        def evaluate(iteration: int, results: list[advplan.PlanResult], plan, folder: Path) -> dict[str, Any]:
            started = time.perf_counter()
            held = plan(heldout)
            held_seconds = time.perf_counter() - started  # wall clock, as plan_seconds: every restart's plans
            shown = [self.succeeded(r, g) for r, g in zip(results, train_goals)]
            held_shown = [self.succeeded(r, g) for r, g in zip(held, heldout_goals)]
            record: dict[str, Any] = {
                "successes": int(sum(shown)), "queries": len(shown), "success_rate": float(np.mean(shown)),
                "heldout_successes": int(sum(held_shown)), "heldout_queries": len(held_shown),
                "heldout_success_rate": float(np.mean(held_shown)) if held_shown else float("nan"),
                "heldout_solved": float(np.mean([r.status == advplan.PlanStatus.exact for r in held])) if held else float("nan"),
                "heldout_plan_seconds": held_seconds}
            save_paths(folder / "heldout_paths.npz", [r.path for r in held])
            if iteration == 0:
                naive["shown"] = shown
            weights = folder / "weights.safetensors"
            if weights.is_file():
                network = advplan.DiscriminatorNetwork.load(str(weights))
                planned = [r.path for r in held if len(r.path) >= 2]
                record["d_heldout_auc"] = heldout_auc(network, heldout_real, [encode(p) for p in planned])
                # Does D rank the planner's motions by the behaviour? Its AUC on the naive training
                # plans that show it against those that do not (NaN when all or none do).
                if "encoded" not in naive:  # a resumed run reads them from iteration 0's folder
                    paths = load_paths(self.run_dir / "iteration_000" / "paths.npz")
                    naive.setdefault("shown", [self.shows_behaviour(p, g) for p, g in zip(paths, train_goals)])
                    naive["encoded"] = _encodings(encode, paths)
                record["d_behaviour_auc_naive"] = _behaviour_auc(network, naive["encoded"], naive["shown"])
                record["d_behaviour_auc"] = _behaviour_auc(network, _encodings(encode, [r.path for r in results]), shown)
            return record

        loop = AdversarialLoop(self.free, encoder, demonstrations, train, s.loop.for_run(s.seed), self.run_dir, evaluate,
                               progress=progress, experiment={"scene": dataclasses.asdict(scene), **dataclasses.asdict(s)},
                               clock=clock)
        iterations = loop.run(resume=resume)
        summary = {"scene": dataclasses.asdict(scene), "settings": dataclasses.asdict(s), "version": advplan.__version__,
                   "training_queries": len(train), "heldout_queries": len(heldout), "demonstrations": len(demonstrations),
                   "demonstrations_heldout": len(heldout_demos), "oracle_solved": oracle[0], "heldout_oracle_solved": oracle[1],
                   "wall_time_s": clock.record(), "iterations": iterations}
        write_json(self.run_dir / "results.json", summary)
        return summary


def _encodings(encode: Callable[[np.ndarray], np.ndarray], paths: Sequence[np.ndarray]) -> list[np.ndarray | None]:
    """r of each path, None where a path has fewer than two states (an unsolved plan)."""
    return [encode(p) if len(p) >= 2 else None for p in paths]


def _behaviour_auc(network: advplan.DiscriminatorNetwork, encodings: Sequence[np.ndarray | None], shown: Sequence[bool]) -> float:
    keep = [i for i, x in enumerate(encodings) if x is not None]
    labels = np.array([shown[i] for i in keep], dtype=bool)
    if labels.all() or not labels.any():
        return float("nan")
    return D.roc_auc(network.forward(np.stack([encodings[i] for i in keep]).astype(np.float32)), labels)


# ---- the suite: every scene × seed, pooled ----

def run_suite(settings: SuiteSettings, out: str | Path, scenes: Sequence[str], seeds: Sequence[int], *,
              resume: bool = False, progress: bool = True,
              on_scene: Callable[[str, dict[str, Any]], None] | None = None) -> dict[str, Any]:
    """Every scene × seed in out/<scene>/seed_<seed>/ (each resumable); out/results.json pools each
    scene's rates over queries and seeds per iteration, results.md and suite.png show them."""
    out = Path(out)
    unknown = [name for name in scenes if name not in SCENES]
    if unknown:
        raise ValueError(f"unknown scenes {unknown} (known: {list(SCENES)})")
    started = time.perf_counter()
    report: dict[str, Any] = {"settings": dataclasses.asdict(settings), "seeds": list(seeds), "version": advplan.__version__,
                              "scenes": []}
    for name in scenes:
        scene = SCENES[name]
        summaries = []
        for seed in seeds:
            one = dataclasses.replace(settings, seed=seed)
            run_dir = out / name / f"seed_{seed}"
            experiment = {"scene": dataclasses.asdict(scene), **dataclasses.asdict(one)}
            if resume and (run_dir / "results.json").is_file() and finished_run(run_dir, one.loop.iterations, experiment):
                summaries.append(read_json(run_dir / "results.json"))
            else:
                summaries.append(SceneExperiment(scene, one, run_dir).run(resume=resume, progress=progress))
        rows = []
        for records in zip(*[s["iterations"] for s in summaries], strict=True):
            row: dict[str, Any] = {"iteration": records[0]["iteration"],
                                   "training": pooled(list(records), "successes", "queries"),
                                   "heldout": pooled(list(records), "heldout_successes", "heldout_queries"),
                                   "plan_seconds": [r["plan_seconds"] for r in records]}
            for figure in ("d_heldout_auc", "d_behaviour_auc_naive", "d_behaviour_auc", "val_auc"):
                values = [r[figure] for r in records if figure in r]
                if values:
                    row[figure] = float(np.nanmean(values)) if not np.all(np.isnan(values)) else float("nan")
                    row[f"{figure}_runs"] = values
            rows.append(row)
        entry = {"name": name, "robot": scene.robot, "behaviour": scene.behaviour, "half": scene.half,
                 "goal_set_size": scene.goal_set_size, "description": scene.description,
                 "training_queries": [s["training_queries"] for s in summaries],
                 "heldout_queries": [s["heldout_queries"] for s in summaries],
                 "oracle_solved": [s.get("oracle_solved") for s in summaries],
                 "heldout_oracle_solved": [s.get("heldout_oracle_solved") for s in summaries],
                 "wall_time_s": float(sum(s["wall_time_s"] for s in summaries)), "iterations": rows}
        report["scenes"].append(entry)
        if on_scene is not None:
            on_scene(name, entry)
    report["wall_time_s"] = float(sum(e["wall_time_s"] for e in report["scenes"]))
    report["this_call_s"] = time.perf_counter() - started
    write_json(out / "results.json", report)
    write_text(out / "results.md", suite_table(report))
    plot_suite(report, out / "suite.png")
    return report


def targets_met(entry: dict[str, Any]) -> dict[str, bool]:
    """The issue's targets for one scene: ≥ 90 % training and ≥ 85 % held-out at every iteration from
    2 on, naive's failure rate cut at least 5-fold at the last iteration (pooled)."""
    rows = entry["iterations"]
    later = rows[2:] if len(rows) > 2 else rows[1:]
    naive_fail, last_fail = 1 - rows[0]["training"]["rate"], 1 - rows[-1]["training"]["rate"]
    return {"training_90": all(r["training"]["rate"] >= 0.90 for r in later),
            "heldout_85": all(r["heldout"]["rate"] >= 0.85 for r in later),
            "failures_cut_5x": last_fail <= naive_fail / 5}


def plan_time_ratio(entry: dict[str, Any]) -> float:
    """The last iteration's planning time for the training queries over the naive iteration's (summed over seeds)."""
    rows = entry["iterations"]
    return sum(rows[-1]["plan_seconds"]) / sum(rows[0]["plan_seconds"])


def suite_table(report: dict[str, Any]) -> str:
    last = report["scenes"][0]["iterations"][-1]["iteration"] if report["scenes"] else 0
    lines = [(f"Seeds {report['seeds']}; rates pooled over queries and seeds (per seed in results.json); "
             f"wall time {report['wall_time_s']:.0f} s."), "",
             (f"| scene | half | robot | behaviour | goals | naive (train / held-out) | iteration 1 … {last} (train) | "
             f"iteration 1 … {last} (held-out) | last (train / held-out) | D held-out AUC (last) | D behaviour AUC on naive (last) | targets |"),
             "|---|---|---|---|---:|---:|---|---|---:|---:|---:|---|"]
    for entry in report["scenes"]:
        rows = entry["iterations"]
        met = targets_met(entry)

        def pct(row: dict[str, Any], part: str) -> str:
            return f"{100 * row[part]['rate']:.0f}"

        auc = rows[-1].get("d_heldout_auc", float("nan"))
        behaviour_auc = rows[-1].get("d_behaviour_auc_naive", float("nan"))
        lines.append(
            f"| {entry['name']} | {entry['half']} | {entry['robot']} | {entry['behaviour']} | {entry['goal_set_size']} | "
            f"{pct(rows[0], 'training')} / {pct(rows[0], 'heldout')} | {' / '.join(pct(r, 'training') for r in rows[1:])} | "
            f"{' / '.join(pct(r, 'heldout') for r in rows[1:])} | {pct(rows[-1], 'training')} / {pct(rows[-1], 'heldout')} | "
            f"{auc:.2f} | {behaviour_auc:.2f} | {', '.join(k for k, v in met.items() if v) or 'none'} |")
    lines += ["", ("Diagnosis: the seeing planner with the loop's budget (oracle, share of queries solved, mean over seeds); "
                   "D's AUC on the naive plans' behaviour and on its own iteration's plans' (iterations 1 … last, mean over seeds)."), "",
              ("| scene | oracle (train / held-out) | D on the naive plans' behaviour | D on its own plans' behaviour | D held-out AUC | "
              "plan time, last / naive |"),
              "|---|---:|---|---|---|---:|"]
    for entry in report["scenes"]:
        def series(figure: str, rows: list[dict[str, Any]] = entry["iterations"][1:]) -> str:
            return " / ".join(f"{r.get(figure, float('nan')):.2f}" for r in rows)

        oracle = [np.mean([v for v in entry.get(k, []) if v is not None]) if entry.get(k) else float("nan")
                  for k in ("oracle_solved", "heldout_oracle_solved")]
        lines.append(f"| {entry['name']} | {100 * oracle[0]:.0f} / {100 * oracle[1]:.0f} % | {series('d_behaviour_auc_naive')} | "
                     f"{series('d_behaviour_auc')} | {series('d_heldout_auc')} | {plan_time_ratio(entry):.1f}× |")
    lines.append("")
    return "\n".join(lines)


def plot_suite(report: dict[str, Any], out: Path) -> None:
    plt = plots.pyplot()

    scenes = report["scenes"]
    columns = min(4, max(1, len(scenes)))
    rows = (len(scenes) + columns - 1) // columns
    figure, axes = plt.subplots(rows, columns, figsize=(3.6 * columns, 3.0 * rows), sharey=True, squeeze=False)
    for axis in axes.flat[len(scenes):]:
        axis.set_visible(False)
    for axis, entry in zip(axes.flat, scenes):
        its = [r["iteration"] for r in entry["iterations"]]
        axis.plot(its, [r["training"]["rate"] for r in entry["iterations"]], "o-", label="training")
        axis.plot(its, [r["heldout"]["rate"] for r in entry["iterations"]], "s--", label="held-out")
        axis.axhline(0.9, color="0.6", lw=0.8, ls=":")
        axis.set_ylim(0, 1.05)
        axis.set_xticks(its)
        axis.set_title(f"{entry['name']} ({entry['half']})", fontsize=8)
        axis.set_xlabel("iteration (0 = naive)", fontsize=8)
    axes[0][0].set_ylabel("behaviour shown (pooled)")
    axes[0][0].legend(fontsize=7, loc="lower right")
    plots.save(figure, out, dpi=110)


# ---- what the tuning half chose ----

#: The ablation over the tuning half (docs/suite.md), seed 0 unless more are given: the sphere
#: study's settings, the same with a larger weight on D, and with iteration 1's network kept in the
#: ensemble — which the tuning half chose, so it is LoopSettings' default now.
ABLATIONS: dict[str, Callable[[SuiteSettings], SuiteSettings]] = {
    "the sphere study's settings": lambda s: with_loop(s, keep_first_network=False, restarts=1),
    "+ discriminator weight 10": lambda s: with_loop(s, keep_first_network=False, discriminator_weight=10.0, restarts=1),
    "+ iteration 1's network kept in the ensemble": lambda s: with_loop(s, restarts=1),
    "+ D sees the goal (the direction from the hand to it)": lambda s: with_loop(s, goal_conditioned=True, restarts=1),
    "+ the cheapest of 2 plans per query (2× the planning; the defaults)": lambda s: with_loop(s, restarts=2),
}


def run_ablation(settings: SuiteSettings, out: str | Path, seeds: Sequence[int], *, variants: Collection[str] | None = None,
                 resume: bool = False, progress: bool = True) -> dict[str, Any]:
    """Every ABLATIONS variant (or only `variants`; the others' rows kept from an earlier
    out/results.json) on the tuning half, as a suite in out/<n>/ (n its position, resumable)."""
    out = Path(out)

    def run(index: int, name: str) -> dict[str, Any]:
        report = run_suite(ABLATIONS[name](settings), out / f"{index}", TUNING, seeds, resume=resume, progress=progress)
        return {"variant": name, "folder": f"{index}", "wall_time_s": report["wall_time_s"],
                "scenes": {e["name"]: e["iterations"] for e in report["scenes"]}}

    return ablation_study(out, list(ABLATIONS), seeds, variants, run, ablation_table, scenes=TUNING)


def ablation_table(summary: dict[str, Any]) -> str:
    scenes = summary["scenes"]
    lines = [(f"Tuning half, seeds {summary['seeds']}: pooled success (%) on the training queries at the last iteration, "
              "then the lowest from iteration 2 on (held-out in brackets, never used to choose)."), "",
             "| variant | " + " | ".join(scenes) + " | mean (last) |", "|---|" + "---:|" * (len(scenes) + 1)]
    for row in summary["variants"]:
        cells, lasts = [], []
        for name in scenes:
            rows = row["scenes"][name]
            later = rows[2:] if len(rows) > 2 else rows[1:]
            last = rows[-1]
            lasts.append(last["training"]["rate"])
            cells.append(f"{100 * last['training']['rate']:.0f}, ≥ {100 * min(r['training']['rate'] for r in later):.0f} "
                         f"({100 * last['heldout']['rate']:.0f})")
        lines.append(f"| {row['variant']} | " + " | ".join(cells) + f" | {100 * np.mean(lasts):.1f} |")
    lines += ["", f"Wall time {summary['wall_time_s']:.0f} s.", ""]
    return "\n".join(lines)


def probe(scene: Scene, settings: SuiteSettings | None = None, seed: int = 0) -> dict[str, Any]:
    """Naive planning alone on a scene (no learning): how many training and held-out queries there are
    and how many naive plans show the behaviour. What a scene's geometry was placed with."""
    settings = settings or SuiteSettings()
    experiment = SceneExperiment(scene, dataclasses.replace(settings, seed=seed), Path("/nonexistent"))
    scene_seed = advplan.derive_seed(seed, 0) % 2**31
    train, goals = experiment.queries(experiment.starts(settings.starts, scene_seed), experiment.train_positions(settings.goals), scene_seed)
    planner = advplan.RrtStarSettings(**settings.loop.planner)
    planner.seed = 1
    results = advplan.plan_many([advplan.PlanningProblem(experiment.free, q.start, q.goals, goal_tolerance=0.01) for q in train],
                                planner, threads=2)
    demos = advplan.plan_many([advplan.PlanningProblem(experiment.demonstrator(g), q.start, q.goals, goal_tolerance=0.01)
                               for q, g in zip(train, goals)], planner, threads=2)
    return {"queries": len(train), "naive_shown": float(np.mean([experiment.succeeded(r, g) for r, g in zip(results, goals)])),
            "naive_solved": float(np.mean([r.status == advplan.PlanStatus.exact for r in results])),
            "demonstrator_solved": float(np.mean([r.status == advplan.PlanStatus.exact for r in demos]))}
