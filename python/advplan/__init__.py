"""advplan: motion planning that learns how to move from examples.

The C++ engine lives in ``advplan._core``; this package re-exports its public parts.
"""

from __future__ import annotations

from advplan._core import Error, FileNotFound, __version__
from advplan._core.collision import Clearance, CollisionReport, CollisionWorld, Shape
from advplan._core.model import RobotModel
from advplan.robots import data_dir, human_arm, kuka_iiwa, panda

__all__ = [
    "Clearance",
    "CollisionReport",
    "CollisionWorld",
    "Error",
    "FileNotFound",
    "RobotModel",
    "Shape",
    "__version__",
    "data_dir",
    "human_arm",
    "kuka_iiwa",
    "panda",
]
