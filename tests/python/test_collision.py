from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import advplan

FORWARD = np.array([0, 1.5707, 0, 0, 0, 0, 0])  # the arm straight ahead (+x)
T_POSE = np.zeros(7)


@pytest.fixture()
def world(arm: advplan.RobotModel) -> advplan.CollisionWorld:
    return advplan.CollisionWorld(arm)


def hand_forward(arm: advplan.RobotModel) -> np.ndarray:
    return arm.link_positions(FORWARD, ["hand"])[0]


def test_arm_through_sphere_versus_clear(arm: advplan.RobotModel, world: advplan.CollisionWorld) -> None:
    tip = hand_forward(arm)
    world.add_obstacle("sphere", advplan.Shape.sphere(0.1), tip - [0.2, 0, 0])
    assert "sphere" in world and world.obstacle_names == ["sphere"]
    assert not world.is_valid(FORWARD)
    assert world.is_valid(T_POSE)
    report = world.report(FORWARD)
    assert not report.valid and ("elbow", "sphere") in report.robot_obstacle
    world.move_obstacle("sphere", tip + [0.3, 0, 0])
    assert world.is_valid(FORWARD)
    clearance = world.clearance(FORWARD)
    assert clearance.distance == pytest.approx(0.2, abs=1e-4)
    assert (clearance.link, clearance.obstacle) == ("wrist", "sphere")
    np.testing.assert_allclose(world.obstacle_pose("sphere")[:3, 3], tip + [0.3, 0, 0])
    world.remove_obstacle("sphere")
    assert world.is_valid(FORWARD) and world.clearance(FORWARD).distance == np.inf


def test_batch_equals_single_for_all_robots(arm, panda, iiwa) -> None:
    scenes = {
        arm: [("sphere", advplan.Shape.sphere(0.15), [0.45, -0.18, 0.34])],
        panda: [("box1", advplan.Shape.box(0.3, 0.3, 0.3), [0.5, 0.0, 0.4]),
                ("box2", advplan.Shape.box(0.2, 0.6, 0.2), [0.0, 0.5, 0.6])],
        iiwa: [("box", advplan.Shape.box(0.3, 0.3, 0.3), [0.5, 0.0, 0.8])],
    }
    for robot, obstacles in scenes.items():
        world = advplan.CollisionWorld(robot)
        for name, shape, position in obstacles:
            world.add_obstacle(name, shape, np.array(position, dtype=float))
        q = np.random.default_rng(5).uniform(robot.lower_limits, robot.upper_limits, (300, robot.dof))
        batch = world.is_valid(q)
        assert batch.dtype == bool and batch.shape == (300,)
        single = np.array([world.is_valid(row) for row in q])
        np.testing.assert_array_equal(batch, single)
        assert 0 < batch.sum() < len(q), f"{robot.name}: both outcomes should occur"


def test_proven_free_and_proven_colliding_agree_with_is_valid(panda, cpu_levels: set[str], record_property) -> None:
    """What the batch culls prove free is free and what they prove in collision collides, with
    every variant this CPU runs (from /proc/cpuinfo: v3 and v2 are compiled), each forced in turn;
    they settle most states; bad rows are refused by index."""
    world = advplan.CollisionWorld(panda)
    world.add_obstacle("box", advplan.Shape.box(0.3, 0.3, 0.3), np.array([0.5, 0.0, 0.4]))
    q = np.random.default_rng(7).uniform(panda.lower_limits, panda.upper_limits, (400, panda.dof))
    valid = world.is_valid(q)
    kernels = advplan.CollisionWorld.available_batch_kernels()
    assert kernels == [level for level in ("v3", "v2") if level in cpu_levels], kernels
    record_property("kernels_run", ",".join(kernels))
    for kernel in kernels:
        world.use_batch_kernel(kernel)
        proven = world.proven_free(q)
        assert proven.dtype == bool and proven.shape == (400,)
        assert not np.any(proven & ~valid), kernel
        assert proven.sum() > 0.5 * valid.sum(), kernel
        colliding = world.proven_colliding(q)
        assert colliding.dtype == bool and colliding.shape == (400,)
        assert not np.any(colliding & valid), kernel
        assert colliding.sum() > 0, kernel
    with pytest.raises(ValueError, match="no batch kernel 'v9'"):
        world.use_batch_kernel("v9")
    with pytest.raises(ValueError, match=r"expected shape \(N, 7\), got \(7,\)"):
        world.proven_free(q[0])
    outside = q[:3].copy()
    outside[2, 0] = 100.0
    for verdict in (world.proven_free, world.proven_colliding):
        with pytest.raises(ValueError, match="row 2"):
            verdict(outside)


def test_self_collision(arm: advplan.RobotModel, world: advplan.CollisionWorld) -> None:
    folded = np.array([0, 1.5707, 0, 3.14159, 0, 0, 0])
    assert not world.is_valid(folded)
    assert world.report(folded).self == [("shoulder", "wrist")]
    assert advplan.CollisionWorld(arm, self_collision=False).is_valid(folded)
    assert ("torso", "shoulder") not in world.self_collision_pairs


def test_motion_validity(arm: advplan.RobotModel, world: advplan.CollisionWorld) -> None:
    world.add_obstacle("sphere", advplan.Shape.sphere(0.1), hand_forward(arm) - [0.2, 0, 0])
    a = np.array([0, np.pi / 4, 0, 0, 0, 0, 0])
    b = np.array([0, 0.7 * np.pi, 0, 0, 0, 0, 0])
    assert world.is_valid(a) and world.is_valid(b)
    assert not world.is_motion_valid(a, b, resolution=0.01)
    assert world.is_motion_valid(a, b, resolution=10.0)  # only the ends are checked
    with pytest.raises(ValueError, match="resolution must be positive"):
        world.is_motion_valid(a, b, resolution=0.0)
    with pytest.raises(ValueError, match=r"b: expected shape \(7,\), got \(3,\)"):
        world.is_motion_valid(a, np.zeros(3), resolution=0.01)


def test_mesh_obstacles(arm: advplan.RobotModel, world: advplan.CollisionWorld, shared_data: Path) -> None:
    c = hand_forward(arm) - [0.2, 0, 0]
    vertices = c + np.array([[0.1, 0, -0.1], [-0.1, 0.1, -0.1], [-0.1, -0.1, -0.1], [0, 0, 0.1]])
    tetrahedron = advplan.Shape.mesh(vertices, np.array([[0, 1, 2], [0, 1, 3], [1, 2, 3], [0, 2, 3]]))
    world.add_obstacle("tetra", tetrahedron, np.eye(4))
    assert not world.is_valid(FORWARD) and world.is_valid(T_POSE)
    world.remove_obstacle("tetra")
    link = advplan.Shape.mesh_file(str(shared_data / "robots/panda/meshes/collision/link0.stl"))
    assert link.type == "mesh"
    world.add_obstacle("stl", link, c)
    assert not world.is_valid(FORWARD)


def test_bad_obstacles(world: advplan.CollisionWorld) -> None:
    with pytest.raises(ValueError, match="radius must be positive"):
        advplan.Shape.sphere(-0.1)
    with pytest.raises(ValueError, match=r"pose: expected shape \(4, 4\) or \(3,\), got \(3, 3\)"):
        world.add_obstacle("s", advplan.Shape.sphere(0.1), np.eye(3))
    pose = np.eye(4)
    pose[0, 1] = 0.3
    with pytest.raises(ValueError, match="not a rotation"):
        world.add_obstacle("s", advplan.Shape.sphere(0.1), pose)
    world.add_obstacle("s", advplan.Shape.sphere(0.1), np.zeros(3))
    with pytest.raises(ValueError, match="exists"):
        world.add_obstacle("s", advplan.Shape.sphere(0.1), np.zeros(3))
    with pytest.raises(ValueError, match="no obstacle named 'x'"):
        world.remove_obstacle("x")
    with pytest.raises(ValueError, match=r"triangle indices must lie in \[0, 3\)"):
        advplan.Shape.mesh(np.eye(3), np.array([[0, 1, 7]]))
    with pytest.raises(ValueError, match=r"triangles: expected shape \(M, 3\)"):
        advplan.Shape.mesh(np.eye(3), np.array([0, 1, 2]))
    with pytest.raises(advplan.FileNotFound, match="nothing.stl"):
        advplan.Shape.mesh_file("/nothing.stl")
    with pytest.raises(ValueError, match=r"q: expected shape \(7,\) or \(N, 7\), got \(2, 2, 7\)"):
        world.is_valid(np.zeros((2, 2, 7)))
    with pytest.raises(ValueError, match="row 1: configuration entry 0"):
        world.is_valid(np.array([np.zeros(7), [np.nan] + [0.0] * 6]))


def test_bounding_volumes_change_no_answer(arm: advplan.RobotModel) -> None:
    """The filter in front of FCL (the default) against FCL alone, through the binding: the same validity
    for states, and for motions, among a sphere and a turned box (the C++ tests also probe near contact)."""
    worlds = [advplan.CollisionWorld(arm, bounding_volumes=flag) for flag in (True, False)]
    assert [w.bounding_volumes for w in worlds] == [True, False]
    turned = np.eye(4)
    turned[:3, :3] = [[np.cos(0.6), -np.sin(0.6), 0], [np.sin(0.6), np.cos(0.6), 0], [0, 0, 1]]
    turned[:3, 3] = [0.3, 0.3, 0.1]
    for w in worlds:
        w.add_obstacle("sphere", advplan.Shape.sphere(0.1), np.array([0.35, -0.45, 0.2]))
        w.add_obstacle("box", advplan.Shape.box(0.3, 0.1, 0.2), turned)
    q = np.random.default_rng(4).uniform(arm.lower_limits, arm.upper_limits, (4000, arm.dof))
    valid = worlds[0].is_valid(q)
    assert 0.2 < valid.mean() < 0.9
    np.testing.assert_array_equal(valid, worlds[1].is_valid(q))
    starts = q[:-1][valid[:-1]][:200]
    ends = q[1:][valid[:-1]][:200]
    for a, b in zip(starts, ends):
        assert worlds[0].is_motion_valid(a, b, 0.02) == worlds[1].is_motion_valid(a, b, 0.02)
