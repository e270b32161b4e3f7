"""The arms advplan knows by name (advplan.robot), read from the description packages pip installs
(the development environment has them: the Makefile's requirements; a user gets them with
`pip install 'advplan[robots]'`)."""

from __future__ import annotations

import warnings
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest

import advplan
from advplan import robots


def _same_arm(a: advplan.RobotModel, b: advplan.RobotModel) -> None:
    assert a.joint_names == b.joint_names
    np.testing.assert_array_equal(a.lower_limits, b.lower_limits)
    np.testing.assert_array_equal(a.upper_limits, b.upper_limits)
    assert sorted(map(tuple, a.disabled_collision_pairs)) == sorted(map(tuple, b.disabled_collision_pairs))
    q = 0.5 * (a.lower_limits + a.upper_limits)
    np.testing.assert_allclose(a.link_pose(q, a.tip_link), b.link_pose(q, b.tip_link), atol=1e-12)
    assert [g[0] for g in a.collision_geometry] == [g[0] for g in b.collision_geometry]


def test_the_panda_and_the_iiwa_by_name_are_the_described_arms(panda: advplan.RobotModel, iiwa: advplan.RobotModel,
                                                                shared_data: Path) -> None:
    """advplan.panda() and advplan.kuka_iiwa() without a folder load what the folders in
    ../shared/data hold (copies of the same descriptions)."""
    _same_arm(advplan.panda(), panda)
    _same_arm(advplan.panda(collision="primitives"), advplan.panda(shared_data / "robots" / "panda", "primitives"))
    _same_arm(advplan.kuka_iiwa(), iiwa)


@pytest.mark.parametrize("name", sorted(robots.KNOWN_ROBOTS))
def test_every_known_arm_loads_and_plans_a_random_query(name: str, tmp_path: Path,
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))  # a sampled SRDF computed (and said) here
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        robot = advplan.robot(name)
    # Only the arm that comes without an SRDF gets one by sampling, and says so.
    sampled = robots.KNOWN_ROBOTS[name].sampled_srdf
    assert any("found by sampling" in str(w.message) for w in caught) == sampled
    assert robot.dof in (6, 7)
    world = advplan.CollisionWorld(robot)
    rng = np.random.default_rng(1)
    samples = rng.uniform(robot.lower_limits, robot.upper_limits, (400, robot.dof))
    valid = samples[world.is_valid(samples)]
    # TALOS's arm without the sampled SRDF is in collision everywhere (two links overlap where they join).
    assert len(valid) >= 0.5 * len(samples), f"{name}: only {len(valid)} of {len(samples)} random states are valid"
    # A query between nearby valid states (a short budget: the wide-limit UR arms plan slowly, issue 37).
    start = valid[0]
    goal = valid[1 + int(np.argmin(np.linalg.norm(valid[1:] - start, axis=1)))]
    settings = advplan.RrtStarSettings(max_iterations=300, seed=0, connect_first=True, neighbour_rule="fixed_radius",
                                       neighbour_radius=0.5)
    result = advplan.RrtStar(settings).solve(advplan.PlanningProblem(world, start, goal[None]))
    assert result.status == advplan.PlanStatus.exact, name
    dense = np.concatenate([np.linspace(a, b, 2 + int(np.abs(b - a).max() / 0.005))
                            for a, b in zip(result.path[:-1], result.path[1:])])
    assert world.is_valid(dense).all(), f"{name}: the path collides between its waypoints"


def test_unknown_names_and_missing_packages_are_said(monkeypatch: pytest.MonkeyPatch) -> None:
    with pytest.raises(ValueError, match=r"unknown robot 'ur7'; advplan knows \[.*'ur5'.*\]"):
        advplan.robot("ur7")
    real = metadata.distribution

    def without_erd(name: str):
        if name == "example-robot-data":
            raise metadata.PackageNotFoundError(name)
        return real(name)

    monkeypatch.setattr(robots.metadata, "distribution", without_erd)
    with pytest.raises(ModuleNotFoundError, match=r"pip install 'advplan\[robots\]'"):
        advplan.panda()
    monkeypatch.setattr(robots.importlib.util, "find_spec", lambda name: None)
    with pytest.raises(ModuleNotFoundError, match=r"comes with pybullet: pip install 'advplan\[robots\]'"):
        advplan.kuka_iiwa()


def test_a_folder_without_the_description_is_named(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match=r"robot 'ur5': no urdf/ur5_robot.urdf in .*"):
        advplan.robot("ur5", tmp_path)
