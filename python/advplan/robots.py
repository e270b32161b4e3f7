"""The robots advplan knows by name: the paper's human arm (shipped in the wheel) and the arms of
the community's description packages — example-robot-data (Panda, UR3/5/10, xArm 7, Z1, TALOS's
arm, …) and pybullet's data (the KUKA iiwa) — found where ``pip install 'advplan[robots]'`` put
them, or in a folder laid out like them.

Why not ship the descriptions in the wheel: they are other projects' files under their own licences
and release cycles (example-robot-data alone is 131 MB of meshes); the packages that maintain them
are on PyPI, and reading them where pip installs them keeps advplan's wheel small and the robots
up to date."""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass
from importlib import metadata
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


@dataclass(frozen=True)
class KnownRobot:
    """An arm of a description package: where its files are in the package, and which chain plans."""

    package: str  #: "example-robot-data" or "pybullet" (the distribution pip installs)
    description: str  #: the description's folder inside the package's robot data
    urdf: str  #: relative to `description`
    srdf: str = ""  #: relative to `description`, or "" for none
    group: str = ""  #: the SRDF group that plans, or "" for base_link → tip_link
    base_link: str = ""
    tip_link: str = ""
    #: Without an SRDF, find the pairs to skip by sampling (`load_with_sampled_srdf`): for arms whose
    #: links overlap where they join. False: every pair of non-adjacent links is checked.
    sampled_srdf: bool = False


#: The arms `robot(name)` loads. Chains end at the last moving joint's link (the flange, no gripper),
#: so that every joint of the chain is one the planner moves.
KNOWN_ROBOTS: dict[str, KnownRobot] = {
    "panda": KnownRobot("example-robot-data", "panda_description", "urdf/panda.urdf", "srdf/panda.srdf", group="arm"),
    "panda_primitives": KnownRobot("example-robot-data", "panda_description", "urdf/panda_collision.urdf",
                                   "srdf/panda.srdf", group="arm"),
    "ur3": KnownRobot("example-robot-data", "ur_description", "urdf/ur3_robot.urdf", base_link="base_link",
                      tip_link="wrist_3_link"),
    "ur5": KnownRobot("example-robot-data", "ur_description", "urdf/ur5_robot.urdf", "srdf/ur5.srdf",
                      base_link="base_link", tip_link="wrist_3_link"),
    "ur10": KnownRobot("example-robot-data", "ur_description", "urdf/ur10_robot.urdf", base_link="base_link",
                       tip_link="wrist_3_link"),
    "xarm7": KnownRobot("example-robot-data", "xarm_description", "urdf/xarm7.urdf", "srdf/xarm7.srdf",
                        base_link="link_base", tip_link="link7"),
    "z1": KnownRobot("example-robot-data", "z1_description", "urdf/z1.urdf", "srdf/z1.srdf", base_link="link00",
                     tip_link="link06"),
    "talos_left_arm": KnownRobot("example-robot-data", "talos_data", "robots/talos_left_arm.urdf",
                                 base_link="arm_left_1_link", tip_link="arm_left_7_link", sampled_srdf=True),
    "kuka_iiwa": KnownRobot("pybullet", "kuka_iiwa", "model.urdf", tip_link="lbr_iiwa_link_7"),
}


def description_root(package: str) -> Path:
    """The folder holding a description package's robots, where pip installed it."""
    if package == "pybullet":
        spec = importlib.util.find_spec("pybullet_data")
        if spec is None or spec.origin is None:
            raise ModuleNotFoundError("the KUKA iiwa's description comes with pybullet: pip install 'advplan[robots]' "
                                      "(or give the folder of a kuka_iiwa description)")
        return Path(spec.origin).parent
    try:
        root = Path(metadata.distribution(package).locate_file("cmeel.prefix/share/example-robot-data/robots"))
    except metadata.PackageNotFoundError:
        raise ModuleNotFoundError(f"the robot descriptions come with {package}: pip install 'advplan[robots]' "
                                  "(or give the folder of the robot's description)") from None
    if not root.is_dir():
        raise FileNotFoundError(f"{package} is installed but its robots are not in {root}")
    return root


def robot(name: str, folder: str | Path | None = None) -> RobotModel:
    """An arm by name (`KNOWN_ROBOTS`: panda, panda_primitives, ur3, ur5, ur10, xarm7, z1,
    talos_left_arm, kuka_iiwa) from its description package, or from `folder` laid out like the
    package's description folder (TALOS's arm, whose links overlap where they join and which comes
    without an SRDF, gets one by sampling, with a warning)."""
    if name not in KNOWN_ROBOTS:
        raise ValueError(f"unknown robot {name!r}; advplan knows {sorted(KNOWN_ROBOTS)} (any other: "
                         "RobotModel.from_urdf_file)")
    known = KNOWN_ROBOTS[name]
    if folder is None:
        root = description_root(known.package)
        folder = root / known.description
        package_map = {"example-robot-data/robots": str(root)}
    else:
        folder = Path(folder)
        package_map = {f"example-robot-data/robots/{known.description}": str(folder)}
    urdf = folder / known.urdf
    if not urdf.is_file():
        raise FileNotFoundError(f"robot {name!r}: no {known.urdf} in {folder}")
    options = {"base_link": known.base_link, "tip_link": known.tip_link, "package_map": package_map}
    if known.sampled_srdf:
        return load_with_sampled_srdf(urdf, **options)
    srdf = str(folder / known.srdf) if known.srdf else ""
    return RobotModel.from_urdf_file(str(urdf), srdf=srdf, group=known.group, **options)


def panda(folder: str | Path | None = None, collision: str = "meshes") -> RobotModel:
    """The Franka Emika Panda arm (7 joints, SRDF group ``arm``) from example-robot-data, or from a
    folder laid out like its ``panda_description`` (``urdf/panda.urdf``, ``srdf/panda.srdf``, ``meshes/``).

    collision: ``"meshes"`` (``panda.urdf``, the links' collision meshes) or ``"primitives"``
    (``panda_collision.urdf``, spheres and cylinders: coarser, and far faster to check)."""
    names = {"meshes": "panda", "primitives": "panda_primitives"}
    if collision not in names:
        raise ValueError(f"panda: collision must be 'meshes' or 'primitives', got {collision!r}")
    return robot(names[collision], folder)


def kuka_iiwa(folder: str | Path | None = None) -> RobotModel:
    """The KUKA LBR iiwa (7 joints) from pybullet's data, or from a folder holding ``model.urdf``
    and ``meshes/``."""
    return robot("kuka_iiwa", folder)


#: Configurations sampled (uniformly over the joint ranges) to find the link pairs a robot never or
#: always has in contact: as many as MoveIt's Setup Assistant samples by default. A pair that meets
#: in fewer than 1 in 10,000 random configurations is rare enough that the planner's self-collision
#: check can leave it out — the trade every SRDF makes for a faster check.
COLLISION_SAMPLES = 10_000


def sampled_collision_matrix(robot: RobotModel, samples: int = COLLISION_SAMPLES, seed: int = 0) -> list[tuple[str, str, str]]:
    """The link pairs a self-collision check can skip, found by sampling, as SRDF
    `disable_collisions` entries (link1, link2, reason): ``Adjacent`` (pairs the checker already
    skips: links joined directly or rigidly), ``Default`` (in contact in every sample: overlapping
    geometry the robot can never separate, like two links of a spherical joint), ``Never`` (in
    contact in none). Pairs already disabled by the robot's SRDF are left as they are."""
    import numpy as np

    from advplan._core.collision import CollisionWorld

    if samples < 1:
        raise ValueError(f"sampled_collision_matrix: samples must be ≥ 1, got {samples}")
    world = CollisionWorld(robot)
    checked = [tuple(p) for p in world.self_collision_pairs]
    disabled = {frozenset(p) for p in robot.disabled_collision_pairs}
    links = list(dict.fromkeys(link for link, _, _ in robot.collision_geometry))
    entries = [(a, b, "Adjacent") for i, a in enumerate(links) for b in links[i + 1:]
               if frozenset((a, b)) not in disabled and (a, b) not in checked and (b, a) not in checked]
    contacts = dict.fromkeys(map(frozenset, checked), 0)
    rng = np.random.default_rng(seed)
    for q in rng.uniform(robot.lower_limits, robot.upper_limits, (samples, robot.dof)):
        for pair in world.report(q).self:
            contacts[frozenset(pair)] += 1
    for a, b in checked:
        count = contacts[frozenset((a, b))]
        if count in (0, samples):
            entries.append((a, b, "Never" if count == 0 else "Default"))
    return entries


def srdf_text(robot: RobotModel, entries: list[tuple[str, str, str]], *, group: str = "arm", samples: int | None = None) -> str:
    """An SRDF for `robot`: its chain as `group`, and the disabled collision pairs."""
    from xml.sax.saxutils import quoteattr

    lines = ['<?xml version="1.0"?>']
    if samples is not None:
        lines.append(f"<!-- written by advplan: collision pairs from {samples} random configurations -->")
    lines += [f"<robot name={quoteattr(robot.name)}>",
              (f"  <group name={quoteattr(group)}><chain base_link={quoteattr(robot.base_link)} "
              f"tip_link={quoteattr(robot.tip_link)}/></group>")]
    lines += [f"  <disable_collisions link1={quoteattr(a)} link2={quoteattr(b)} reason={quoteattr(reason)}/>"
              for a, b, reason in entries]
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


def load_with_sampled_srdf(urdf: str | Path, **options) -> RobotModel:
    """A URDF without an SRDF, with the collision pairs to skip found by sampling
    (`sampled_collision_matrix`), cached by the URDF's bytes and the options under
    $XDG_CACHE_HOME/advplan/srdf, with a warning (once per robot and process) that says so: without
    them a URDF whose links overlap where they join is in self-collision everywhere."""
    import hashlib
    import os
    import warnings

    from advplan.runs import write_text

    urdf = str(urdf)
    key = hashlib.sha256(Path(urdf).read_bytes() + repr(sorted(options.items())).encode()).hexdigest()[:20]
    cache = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "advplan" / "srdf" / f"{key}.srdf"
    if not cache.is_file():
        robot = RobotModel.from_urdf_file(urdf, **options)
        write_text(cache, srdf_text(robot, sampled_collision_matrix(robot), samples=COLLISION_SAMPLES))
    if cache not in _SAMPLED_SRDFS_SAID:  # once per robot and process: learn and its model load it again
        _SAMPLED_SRDFS_SAID.add(cache)
        warnings.warn(f"{urdf}: no SRDF given; the self-collision pairs to skip were found by sampling {COLLISION_SAMPLES} "
                      f"configurations ({cache}). Give srdf= (advplan srdf {Path(urdf).name} -o robot.srdf writes this "
                      "one to check and edit)", stacklevel=3)
    return RobotModel.from_urdf_file(urdf, srdf=str(cache), **options)


_SAMPLED_SRDFS_SAID: set[Path] = set()
