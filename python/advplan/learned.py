"""A learned model: what `advplan.learn` leaves in its run folder, loaded to plan with.

    model = advplan.LearnedModel.load("runs/mine")
    result = model.plan(start, goal)            # a PlanResult; result.path is (n, dof)

The model is the robot, its scene, the motion encoder and the networks the loop's last iteration
planned with, under the loop's own cost (path length + weight · mean φ(D_k(r(prefix)))) and
planner settings. Planning needs no PyTorch. This module also holds the parts of that cost the
loop shares with it (make_cost, cheaper, ensemble_members).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import advplan
from advplan.robots import load_with_sampled_srdf
from advplan.runs import RunFolderError, as_json, complete_iterations, read_json
from advplan.scene import Scene, load_scene

#: The file of a learn run that says how to rebuild its robot, scene and encoder.
MODEL_FILE = "model.json"


@dataclass(frozen=True)
class RobotSpec:
    """How to load a robot again: by name (``human_arm``, the one advplan ships) or from a URDF
    file (absolute paths, so a run folder finds it from anywhere), with RobotModel.from_urdf_file's
    options."""

    urdf: str = ""
    name: str = ""
    srdf: str = ""
    base_link: str = ""
    tip_link: str = ""
    group: str = ""
    package_map: Mapping[str, str] = field(default_factory=dict)

    @classmethod
    def of(cls, robot: str | Path | RobotSpec, **options: Any) -> RobotSpec:
        """A spec from a name, a URDF path (with from_urdf_file's options), or a spec."""
        if isinstance(robot, RobotSpec):
            return robot
        if str(robot) == "human_arm":
            if options:
                raise ValueError(f"the human arm takes no URDF options, got {sorted(options)}")
            return cls(name="human_arm")
        urdf = Path(robot)
        if not urdf.is_file():
            raise FileNotFoundError(f"robot {str(robot)!r}: no such URDF file (or give 'human_arm')")
        srdf = options.pop("srdf", "")
        package_map = {k: str(Path(v).resolve()) for k, v in options.pop("package_map", {}).items()}
        return cls(urdf=str(urdf.resolve()), srdf=str(Path(srdf).resolve()) if srdf else "", package_map=package_map,
                   **options)

    def load(self) -> advplan.RobotModel:
        """The robot. A URDF without an SRDF gets the collision pairs found by sampling
        (robots.sampled_collision_matrix; cached, with a warning that says so): without them a
        URDF whose links overlap where they join is in self-collision everywhere."""
        if self.name == "human_arm":
            return advplan.human_arm()
        if self.name:
            raise ValueError(f"unknown robot name {self.name!r} (known: human_arm; or give a URDF file)")
        options = {"base_link": self.base_link, "tip_link": self.tip_link, "package_map": dict(self.package_map)}
        if self.srdf:
            return advplan.RobotModel.from_urdf_file(self.urdf, group=self.group, srdf=self.srdf, **options)
        if self.group:
            raise ValueError(f"robot {self.urdf}: group {self.group!r} needs an SRDF")
        return load_with_sampled_srdf(self.urdf, **options)

    def to_json(self) -> dict[str, Any]:
        return {**asdict(self), "package_map": dict(self.package_map)}


def propose_key_links(robot: advplan.RobotModel) -> list[str]:
    """Three links to read as shoulder, elbow and wrist: the links moved by the 2nd, the middle and
    the last joint of the chain (on a 7-joint arm in the usual shoulder–elbow–wrist layout, the
    child links of joints 2, 4 and 7: panda_link2/4/7, lbr_iiwa_link_2/4/7, and for the human arm
    the shoulder's last link, the elbow and the wrist). A proposal: check it against the arm, and
    give key_links where the arm bends elsewhere."""
    if robot.dof < 3:
        raise ValueError(f"propose_key_links: {robot.name} has {robot.dof} joints; key points need an arm of 3 or more")
    q = np.clip(np.zeros(robot.dof), robot.lower_limits, robot.upper_limits)
    rest = robot.forward_kinematics(q)
    links = []
    for joint in (1, (robot.dof - 1) // 2, robot.dof - 1):
        moved = q.copy()
        step = 0.1 if q[joint] + 0.1 <= robot.upper_limits[joint] else -0.1
        moved[joint] += step
        changed = np.abs(robot.forward_kinematics(moved) - rest).max(axis=(1, 2)) > 1e-9
        # Links come parents first, and only the joint's child link and what hangs below it move,
        # so the first link that moves is the joint's child.
        links.append(robot.link_names[int(np.argmax(changed))])
    if len(set(links)) < 3:
        raise ValueError(f"propose_key_links: joints of {robot.name} move the same link ({links}); give key_links")
    return links


def make_cost(world: advplan.CollisionWorld, encoder: advplan.MotionEncoder, networks: Sequence[advplan.DiscriminatorNetwork],
              weight: float, phi: str) -> advplan.Cost:
    """Path length, plus weight · the mean of φ(D_k(r(prefix))) over the networks, if any (a
    goal-conditioned loop passes each query's goal encoder)."""
    length = advplan.JointPathLength(world.robot.dof)
    if not networks:
        return length
    return advplan.WeightedSumCost([(1.0, length), (weight, advplan.DiscriminatorCost(encoder, list(networks), phi))])


def cheaper(kept: advplan.PlanResult, new: advplan.PlanResult) -> advplan.PlanResult:
    """Of two plans of one query, the one to keep: `new` only if it reaches the goal and `kept` does
    not, or reaches it for less (a tie keeps the earlier plan)."""
    exact = advplan.PlanStatus.exact
    return new if new.status == exact and (kept.status != exact or new.cost < kept.cost) else kept


def ensemble_members(iteration: int, ensemble: int, keep_first_network: bool) -> list[int]:
    """The iterations whose networks the planner's cost at `iteration` averages (LoopSettings'
    ensemble and keep_first_network): the last `ensemble` ones up to and including `iteration`,
    iteration 1's in place of the oldest when it is kept; none for the naive iteration 0."""
    if iteration < 1:
        return []
    first = max(1, iteration - ensemble + 1)
    members = list(range(first, iteration + 1))
    if keep_first_network and ensemble > 1 and first > 1:
        members = [1, *members[1:]]
    return members


def key_point_deviation(robot: advplan.RobotModel, key_links: Sequence[str], a: np.ndarray, b: np.ndarray,
                        samples: int = 30) -> float:
    """How far two joint paths move the arm apart: both resampled at `samples` points equally spaced
    in their joint-space arc length, the mean distance of their key links' positions (m)."""
    # A joint path as a path of one "key point" in joint space: resampled by its joint-space arc length.
    resampled = [resample_by_arc_length(np.asarray(p, dtype=float)[:, None, :], samples)[:, 0] for p in (a, b)]
    points = [robot.link_positions(p, list(key_links)) for p in resampled]
    return float(np.linalg.norm(points[0] - points[1], axis=-1).mean())


def resample_by_arc_length(points: np.ndarray, count: int) -> np.ndarray:
    """Key-point path (n, k, 3) → (count, k, 3) equally spaced in the summed path length of its key points."""
    steps = np.linalg.norm(np.diff(points, axis=0), axis=2).sum(axis=1)
    arc = np.concatenate([[0.0], np.cumsum(steps)])
    if arc[-1] <= 0:
        return np.repeat(points[:1], count, axis=0)
    targets = np.linspace(0.0, arc[-1], count)
    flat = points.reshape(len(points), -1)
    return np.stack([np.interp(targets, arc, flat[:, c]) for c in range(flat.shape[1])], axis=1).reshape(count, *points.shape[1:])


class LearnedModel:
    """A learn run's robot, scene and last networks, to plan with the loop's cost and planner."""

    def __init__(self, run: str | Path, robot: advplan.RobotModel, scene: Scene, encoder: advplan.MotionEncoder,
                 networks: list[advplan.DiscriminatorNetwork], record: dict[str, Any], iteration: int) -> None:
        self.run_dir, self.robot, self.scene, self.encoder = Path(run), robot, scene, encoder
        self.networks, self.iteration = networks, iteration
        self.world = scene.world(robot)
        loop = record["loop"]
        self.weight, self.phi = float(loop["discriminator_weight"]), str(loop["phi"])
        self.goal_tolerance, self.restarts = float(loop["goal_tolerance"]), int(loop["restarts"])
        self.planner: dict[str, Any] = dict(loop["planner"])
        self.goal_conditioned = bool(loop["goal_conditioned"])

    @classmethod
    def load(cls, run: str | Path, iteration: int | None = None) -> LearnedModel:
        """The model of a learn run folder: by default its last complete iteration's (iteration 0 is
        the naive planner, path length alone)."""
        run = Path(run)
        file = run / MODEL_FILE
        if not file.is_file():
            raise FileNotFoundError(f"{run}: no {MODEL_FILE}; not a folder written by advplan learn")
        record = read_json(file)
        done = complete_iterations(run)
        if not done:
            raise RunFolderError(f"{run}: no complete iteration yet; let advplan learn run (or resume it)")
        if iteration is None:
            iteration = done[-1]
        if iteration not in done:
            raise ValueError(f"{run}: iteration {iteration} is not complete (complete: {done})")
        try:
            spec = RobotSpec(**record["robot"])
            encoder_settings = record["encoder"]
            loop = record["loop"]
        except (KeyError, TypeError) as error:
            raise RunFolderError(f"{file}: not a model record ({error})") from None
        robot = spec.load()
        encoder = advplan.MotionEncoder(robot, list(encoder_settings["key_links"]), int(encoder_settings["samples"]),
                                        str(encoder_settings["normalisation"]), float(encoder_settings["edge_step"]))
        members = ensemble_members(iteration, int(loop["ensemble"]), bool(loop["keep_first_network"]))
        networks = [advplan.DiscriminatorNetwork.load(str(run / f"iteration_{i:03d}" / "weights.safetensors")) for i in members]
        return cls(run, robot, load_scene(run / "scene.toml"), encoder, networks, record, iteration)

    def cost(self, goal: np.ndarray | None = None) -> advplan.Cost:
        """The cost the model plans with (for a goal-conditioned model, towards this goal configuration)."""
        encoder = self.encoder
        if self.goal_conditioned and self.networks:
            if goal is None:
                raise ValueError("a goal-conditioned model's cost needs the goal configuration")
            q = np.asarray(goal, dtype=float)[None]
            encoder = encoder.with_goal(encoder.key_points(q)[0, -1])
        return make_cost(self.world, encoder, self.networks, self.weight, self.phi)

    def plan(self, start: np.ndarray, goals: np.ndarray, *, seed: int = 0, max_iterations: int | None = None,
             stop: advplan.StopToken | None = None) -> advplan.PlanResult:
        """Plans from start (dof,) to a goal configuration (dof,) or the nearest-in-cost of a goal set
        (G, dof) as the loop did: its planner settings, the cheaper of its `restarts` plans."""
        goals = np.atleast_2d(np.asarray(goals, dtype=float))
        problem = advplan.PlanningProblem(self.world, np.asarray(start, dtype=float), goals,
                                          goal_tolerance=self.goal_tolerance, cost=self.cost(goals[0]))
        settings = advplan.RrtStarSettings(**self.planner)
        if max_iterations is not None:
            settings.max_iterations = max_iterations
        best = None
        for restart in range(self.restarts if self.networks else 1):
            settings.seed = advplan.derive_seed(seed, restart)
            result = advplan.RrtStar(settings).solve(problem, stop=stop)
            best = result if best is None else cheaper(best, result)
            if result.stopped:
                break
        return best

    def __repr__(self) -> str:
        return (f"LearnedModel({str(self.run_dir)!r}: {self.robot.name}, iteration {self.iteration}, "
                f"{len(self.networks)} network(s), {len(self.scene.obstacles)} obstacle(s))")


def model_record(spec: RobotSpec, encoder: advplan.MotionEncoder, loop: dict[str, Any]) -> dict[str, Any]:
    """What MODEL_FILE holds: the robot, the encoder, the loop's settings (LoopSettings.to_json)."""
    return {"format": "advplan.model", "robot": spec.to_json(),
            "encoder": {"key_links": list(encoder.key_links), "samples": encoder.samples,
                        "normalisation": encoder.normalisation, "edge_step": encoder.edge_step},
            "loop": as_json(loop)}
