"""A planar domain on the same planner and costs: a disk robot among circles and polygons.

The robot is a URDF with two prismatic joints (x, y) carrying a short vertical cylinder; circles
are vertical cylinders and polygons are extruded prisms (triangle meshes), all checked by the
same CollisionWorld as the arms. Coordinates in metres; the plane is z = 0.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from advplan._core.collision import CollisionWorld, Shape
from advplan._core.model import RobotModel

HEIGHT = 0.1  # extent along z of the robot and circles; polygon prisms are twice as tall


def disk_robot(radius: float = 0.1, bounds: tuple[float, float, float, float] = (0.0, 10.0, 0.0, 10.0)) -> RobotModel:
    """A disk of `radius` moving in x ∈ [bounds[0], bounds[1]], y ∈ [bounds[2], bounds[3]]."""
    x_lo, x_hi, y_lo, y_hi = bounds
    if not (radius > 0 and x_lo < x_hi and y_lo < y_hi):
        raise ValueError(f"disk_robot: need radius > 0 and ordered bounds, got {radius}, {bounds}")
    urdf = f"""<robot name="disk">
  <link name="plane"/>
  <link name="slider_x"/>
  <link name="disk"><collision><geometry><cylinder radius="{radius}" length="{HEIGHT}"/></geometry></collision></link>
  <joint name="x" type="prismatic"><parent link="plane"/><child link="slider_x"/><axis xyz="1 0 0"/>
    <limit lower="{x_lo}" upper="{x_hi}" effort="1" velocity="1"/></joint>
  <joint name="y" type="prismatic"><parent link="slider_x"/><child link="disk"/><axis xyz="0 1 0"/>
    <limit lower="{y_lo}" upper="{y_hi}" effort="1" velocity="1"/></joint>
</robot>"""
    return RobotModel.from_urdf_string(urdf, tip_link="disk")


def add_circle(world: CollisionWorld, name: str, centre: Sequence[float], radius: float) -> None:
    world.add_obstacle(name, Shape.cylinder(radius, HEIGHT), np.array([centre[0], centre[1], 0.0]))


def prism(polygon: np.ndarray) -> Shape:
    """A convex polygon (V, 2), counter-clockwise, extruded to a closed prism mesh.

    A mesh collides where its triangles meet the robot, not inside: keep the motion checking
    resolution below the disk's radius so that the disk cannot jump into a polygon unseen."""
    polygon = np.asarray(polygon, dtype=float)
    if polygon.ndim != 2 or polygon.shape[1] != 2 or len(polygon) < 3:
        raise ValueError(f"polygon: expected shape (V ≥ 3, 2), got {polygon.shape}")
    n = len(polygon)
    vertices = np.vstack([np.column_stack([polygon, np.full(n, -HEIGHT)]),
                          np.column_stack([polygon, np.full(n, HEIGHT)])])
    triangles = []
    for i in range(1, n - 1):  # caps as fans (exact for convex polygons)
        triangles += [[0, i + 1, i], [n, n + i, n + i + 1]]
    for i in range(n):  # sides
        j = (i + 1) % n
        triangles += [[i, j, n + j], [i, n + j, n + i]]
    return Shape.mesh(vertices, np.array(triangles))


def add_polygon(world: CollisionWorld, name: str, polygon: np.ndarray) -> None:
    world.add_obstacle(name, prism(polygon), np.eye(4))


def example_maze() -> tuple[CollisionWorld, np.ndarray, np.ndarray]:
    """A 10 m × 10 m room with two round pillars and a wall, start bottom left, goal top right."""
    world = CollisionWorld(disk_robot(0.2, (0.0, 10.0, 0.0, 10.0)))
    add_circle(world, "pillar_1", (5.0, 5.0), 1.5)
    add_circle(world, "pillar_2", (2.5, 7.0), 1.0)
    add_polygon(world, "wall", np.array([[6.0, 0.0], [7.0, 0.0], [7.0, 4.0], [6.0, 4.0]]))
    return world, np.array([1.0, 1.0]), np.array([9.0, 9.0])


def two_link_arm(lengths: tuple[float, float] = (1.0, 1.0)) -> RobotModel:
    """A planar arm of two links turning about z, key links ``base``, ``elbow``, ``hand``: the
    smallest robot whose motion representation (two link directions) is worth learning."""
    upper, fore = lengths
    if not (upper > 0 and fore > 0):
        raise ValueError(f"two_link_arm: lengths must be positive, got {lengths}")
    urdf = f"""<robot name="two_link_arm">
  <link name="base"/><link name="upper"/><link name="elbow"/><link name="hand"/>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/><axis xyz="0 0 1"/>
    <limit lower="-3.14159" upper="3.14159" effort="1" velocity="1"/></joint>
  <joint name="elbow_joint" type="revolute"><parent link="upper"/><child link="elbow"/>
    <origin xyz="{upper} 0 0"/><axis xyz="0 0 1"/><limit lower="-3.14159" upper="3.14159" effort="1" velocity="1"/></joint>
  <joint name="hand_joint" type="fixed"><parent link="elbow"/><child link="hand"/><origin xyz="{fore} 0 0"/></joint>
</robot>"""
    return RobotModel.from_urdf_string(urdf, tip_link="hand")
