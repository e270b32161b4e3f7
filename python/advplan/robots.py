"""The robots advplan knows by name: the paper's human arm (shipped), and loaders for the Panda and
the KUKA iiwa descriptions in a folder the user gives (advplan does not ship those)."""

from __future__ import annotations

from pathlib import Path

from advplan._core.model import RobotModel


def data_dir() -> Path:
    """The folder of the data advplan ships (robot descriptions, scenes)."""
    installed = Path(__file__).resolve().parent / "data"
    if installed.is_dir():
        return installed
    # An editable install imports this file from the source tree, where data/ is at the top.
    source = Path(__file__).resolve().parents[2] / "data"
    if source.is_dir():
        return source
    raise FileNotFoundError(f"advplan's data folder is missing (looked in {installed} and {source})")


def human_arm() -> RobotModel:
    """The 7-DOF human arm of Virga et al. (2018): chain torso → hand (see data/robots/human_arm)."""
    urdf = data_dir() / "robots" / "human_arm" / "human_arm.urdf"
    return RobotModel.from_urdf_file(str(urdf), base_link="torso", tip_link="hand")


def panda(folder: str | Path, collision: str = "meshes") -> RobotModel:
    """The Franka Emika Panda arm (7 joints, SRDF group ``arm``) from a folder laid out like
    example-robot-data's ``panda_description`` (``urdf/panda.urdf``, ``srdf/panda.srdf``, ``meshes/``).

    collision: ``"meshes"`` (``panda.urdf``, the links' collision meshes) or ``"primitives"``
    (``panda_collision.urdf``, spheres and cylinders: coarser, and far faster to check)."""
    files = {"meshes": "panda.urdf", "primitives": "panda_collision.urdf"}
    if collision not in files:
        raise ValueError(f"panda: collision must be 'meshes' or 'primitives', got {collision!r}")
    folder = Path(folder)
    return RobotModel.from_urdf_file(
        str(folder / "urdf" / files[collision]),
        srdf=str(folder / "srdf" / "panda.srdf"),
        group="arm",
        package_map={"example-robot-data/robots/panda_description": str(folder)},
    )


def kuka_iiwa(folder: str | Path) -> RobotModel:
    """The KUKA LBR iiwa (7 joints) from a folder holding ``model.urdf`` and ``meshes/``."""
    folder = Path(folder)
    return RobotModel.from_urdf_file(str(folder / "model.urdf"), tip_link="lbr_iiwa_link_7")
