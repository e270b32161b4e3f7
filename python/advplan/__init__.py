"""advplan: motion planning that learns how to move from examples.

The C++ engine lives in ``advplan._core``; this package re-exports its public parts.
"""

from __future__ import annotations

from advplan._core import LIMITS, Error, FileNotFound, __version__
from advplan._core.collision import Clearance, CollisionReport, CollisionWorld, Shape
from advplan._core.kinematics import IkResult, IkSettings, sample_goal_set, solve_ik
from advplan._core.model import RobotModel
from advplan._core.motion import MotionEncoder
from advplan._core.nn import DiscriminatorNetwork
from advplan._core.planning import (
    CartesianPathLength,
    Cost,
    DiscriminatorCost,
    JointPathLength,
    PlanningProblem,
    PlanResult,
    PlanStats,
    PlanStatus,
    PythonCost,
    RrtStar,
    RrtStarSettings,
    StopToken,
    WeightedSumCost,
    derive_seed,
    ompl_plan,
    plan_many,
)
from advplan.learned import LearnedModel, RobotSpec
from advplan.robots import data_dir, human_arm, kuka_iiwa, panda, robot


def __getattr__(name: str):
    # advplan.learn and the loop's settings come with PyTorch; importing them only when used keeps
    # planning (and LearnedModel) free of it.
    if name == "learn":
        from advplan.learning import learn as value
    elif name == "LoopSettings":
        from advplan.adversarial import LoopSettings as value
    else:
        raise AttributeError(f"module 'advplan' has no attribute {name!r}")
    globals()[name] = value  # once imported, an ordinary attribute
    return value

__all__ = [
    "LIMITS",
    "CartesianPathLength",
    "Clearance",
    "CollisionReport",
    "CollisionWorld",
    "Cost",
    "DiscriminatorCost",
    "DiscriminatorNetwork",
    "Error",
    "FileNotFound",
    "IkResult",
    "IkSettings",
    "JointPathLength",
    "LearnedModel",
    "LoopSettings",
    "MotionEncoder",
    "PlanResult",
    "PlanStats",
    "PlanStatus",
    "PlanningProblem",
    "PythonCost",
    "RobotModel",
    "RobotSpec",
    "RrtStar",
    "RrtStarSettings",
    "Shape",
    "StopToken",
    "WeightedSumCost",
    "__version__",
    "data_dir",
    "derive_seed",
    "human_arm",
    "kuka_iiwa",
    "learn",
    "ompl_plan",
    "panda",
    "plan_many",
    "robot",
    "sample_goal_set",
    "solve_ik",
]
