"""Figures people would rather look at than read."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from advplan._core.collision import CollisionWorld


def pyplot():
    """matplotlib.pyplot on the Agg backend: figures are written to files, never shown."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(figure: Any, out: str | Path, dpi: int, **layout: Any) -> Path:
    """Lays a figure out (tight_layout with `layout`), writes it as a PNG (its folder made if
    missing) and closes it."""
    figure.tight_layout(**layout)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(out, dpi=dpi)
    pyplot().close(figure)
    return out


def planar_scene(world: CollisionWorld, paths: Mapping[str, np.ndarray], out: str | Path, title: str = "") -> Path:
    """Draws a planar disk-robot world (see advplan.planar) and paths (N, 2) into a PNG."""
    from matplotlib.patches import Circle, Polygon

    plt = pyplot()
    robot = world.robot
    figure, axis = plt.subplots(figsize=(6, 6))
    for name in world.obstacle_names:
        shape, pose = world.obstacle_shape(name), world.obstacle_pose(name)
        if shape.type == "cylinder":
            axis.add_patch(Circle(pose[:2, 3], shape.size[0], color="0.6"))
        elif shape.type == "mesh":
            # The prism's bottom ring of vertices is the polygon (see planar.prism).
            vertices = shape.vertices
            bottom = vertices[vertices[:, 2] < 0][:, :2]
            axis.add_patch(Polygon(bottom, color="0.6"))
    for (label, path), colour in zip(paths.items(), ["tab:blue", "tab:orange", "tab:green", "tab:red"]):
        path = np.asarray(path)
        length = np.linalg.norm(np.diff(path, axis=0), axis=1).sum()
        axis.plot(path[:, 0], path[:, 1], "-o", color=colour, markersize=3, label=f"{label} ({length:.2f} m)")
    if paths:
        first = np.asarray(next(iter(paths.values())))
        axis.plot(*first[0], "ks", label="start")
        axis.plot(*first[-1], "k*", markersize=12, label="goal")
    axis.set_xlim(robot.lower_limits[0], robot.upper_limits[0])
    axis.set_ylim(robot.lower_limits[1], robot.upper_limits[1])
    axis.set_aspect("equal")
    axis.set_xlabel("x (m)")
    axis.set_ylabel("y (m)")
    axis.legend(loc="lower right", fontsize=8)
    axis.set_title(title)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(out, dpi=110, bbox_inches="tight")
    plt.close(figure)
    return out
