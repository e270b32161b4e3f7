from __future__ import annotations

import numpy as np
import pytest

import advplan

UPPER_ARM, FOREARM, HAND = 0.294151609476, 0.274149473988, 0.1
SHOULDER = np.array([0.0, -0.181172520845, 0.3485129574913 - 0.00609526854636])


def random_configs(robot: advplan.RobotModel, n: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(robot.lower_limits, robot.upper_limits, (n, robot.dof))


def test_human_arm_hand_computed_poses(arm: advplan.RobotModel) -> None:
    assert arm.dof == 7
    assert arm.joint_names == ["shoulder_0", "shoulder_1", "shoulder_2", "elbow_0", "wrist_0", "wrist_1", "wrist_2"]
    keys = ["shoulder", "elbow", "hand"]
    t_pose = arm.link_positions(np.zeros(7), keys)
    np.testing.assert_allclose(t_pose[0], SHOULDER, atol=1e-9)
    np.testing.assert_allclose(t_pose[1], SHOULDER + [0, -UPPER_ARM, 0], atol=1e-9)
    np.testing.assert_allclose(t_pose[2], SHOULDER + [0, -(UPPER_ARM + FOREARM + HAND), 0], atol=1e-9)
    forward = arm.link_positions(np.array([0, np.pi / 2, 0, 0, 0, 0, 0]), ["hand"])[0]
    np.testing.assert_allclose(forward, SHOULDER + [UPPER_ARM + FOREARM + HAND, 0, 0], atol=1e-9)


def test_forward_kinematics_batch_equals_single(arm: advplan.RobotModel) -> None:
    q = random_configs(arm, 50)
    batch = arm.forward_kinematics(q)
    assert batch.shape == (50, len(arm.link_names), 4, 4)
    for i in (0, 17, 49):
        np.testing.assert_array_equal(batch[i], arm.forward_kinematics(q[i]))
    hand = arm.link_names.index("hand")
    np.testing.assert_array_equal(arm.link_positions(q, ["hand"])[:, 0], batch[:, hand, :3, 3])
    np.testing.assert_array_equal(arm.link_pose(q[3], "hand"), batch[3, hand])


def test_non_contiguous_and_integer_input_is_accepted(arm: advplan.RobotModel) -> None:
    q = random_configs(arm, 10)
    wide = np.zeros((10, 14))
    wide[:, ::2] = q
    np.testing.assert_array_equal(arm.forward_kinematics(wide[:, ::2]), arm.forward_kinematics(q))
    np.testing.assert_array_equal(arm.forward_kinematics(np.zeros(7, dtype=int)), arm.forward_kinematics(np.zeros(7)))


@pytest.mark.parametrize("robot_name,link,point", [("arm", "hand", [0, 0, 0]), ("arm", "elbow", [0.1, 0.02, 0]),
                                                    ("panda", "panda_hand_tcp", [0, 0, 0]),
                                                    ("iiwa", "lbr_iiwa_link_7", [0, 0, 0.05])])
def test_jacobian_matches_finite_differences(request: pytest.FixtureRequest, robot_name: str, link: str,
                                             point: list[float]) -> None:
    robot: advplan.RobotModel = request.getfixturevalue(robot_name)
    h = 1e-6
    p = np.array(point, dtype=float)
    for q in random_configs(robot, 5, seed=1):
        J = robot.jacobian(q, link, p)
        assert J.shape == (6, robot.dof)
        for j in range(robot.dof):
            dq = np.zeros(robot.dof)
            dq[j] = h
            Tp, Tm = robot.link_pose(q + dq, link), robot.link_pose(q - dq, link)
            linear = (Tp[:3, :3] @ p + Tp[:3, 3] - Tm[:3, :3] @ p - Tm[:3, 3]) / (2 * h)
            W = (Tp[:3, :3] - Tm[:3, :3]) / (2 * h) @ robot.link_pose(q, link)[:3, :3].T
            angular = np.array([W[2, 1], W[0, 2], W[1, 0]])
            np.testing.assert_allclose(J[:3, j], linear, atol=1e-6)
            np.testing.assert_allclose(J[3:, j], angular, atol=1e-6)


def test_panda_and_iiwa(panda: advplan.RobotModel, iiwa: advplan.RobotModel, shared_data) -> None:
    assert (panda.dof, panda.base_link, panda.tip_link) == (7, "panda_link0", "panda_link7")
    assert panda.group_chains["arm"] == ("panda_link0", "panda_link7")
    assert ("panda_link0", "panda_link1") in panda.disabled_collision_pairs
    np.testing.assert_allclose(panda.link_positions(np.zeros(7), ["panda_link8"])[0], [0.088, 0, 0.926], atol=1e-9)
    # The primitive description: the same kinematics, spheres and cylinders to collide with.
    primitives = advplan.panda(shared_data / "robots" / "panda", "primitives")
    q = np.random.default_rng(1).uniform(panda.lower_limits, panda.upper_limits, 7)
    np.testing.assert_allclose(primitives.link_positions(q, ["panda_link8"]), panda.link_positions(q, ["panda_link8"]))
    assert {shape.type for _, shape, _ in primitives.collision_geometry} <= {"sphere", "cylinder"}
    with pytest.raises(ValueError, match="collision must be 'meshes' or 'primitives'"):
        advplan.panda(shared_data / "robots" / "panda", "capsules")
    assert iiwa.dof == 7
    np.testing.assert_allclose(iiwa.link_positions(np.zeros(7), ["lbr_iiwa_link_7"])[0], [0, 0, 1.261], atol=1e-9)


def test_loading_from_a_string_with_srdf(arm: advplan.RobotModel) -> None:
    xml = (advplan.data_dir() / "robots" / "human_arm" / "human_arm.urdf").read_text()
    srdf = "<robot name='human_arm'><group name='arm'><chain base_link='torso' tip_link='hand'/></group>" \
           "<disable_collisions link1='torso' link2='wrist' reason='Never'/></robot>"
    robot = advplan.RobotModel.from_urdf_string(xml, group="arm", srdf_xml=srdf)
    assert robot.dof == 7 and robot.group_chains == {"arm": ("torso", "hand")}
    assert robot.disabled_collision_pairs == [("torso", "wrist")]


def test_bad_input_gives_clear_errors(arm: advplan.RobotModel, shared_data) -> None:
    with pytest.raises(ValueError, match=r"q: expected shape \(7,\) or \(N, 7\), got \(2, 3, 7\)"):
        arm.forward_kinematics(np.zeros((2, 3, 7)))
    with pytest.raises(ValueError, match=r"expected shape \(7,\), got \(6,\)"):
        arm.link_pose(np.zeros(6), "hand")
    with pytest.raises(ValueError, match=r"q: expected shape \(N, 7\), got \(4, 6\)"):
        arm.forward_kinematics(np.zeros((4, 6)))
    q = np.zeros(7)
    q[3] = np.nan
    with pytest.raises(ValueError, match="entry 3 \\(joint 'elbow_0'\\) is nan"):
        arm.forward_kinematics(q)
    with pytest.raises(ValueError, match="q row 1: .*is inf"):
        arm.forward_kinematics(np.array([np.zeros(7), [np.inf] + [0.0] * 6]))
    with pytest.raises(ValueError, match="unknown link 'palm'"):
        arm.link_pose(np.zeros(7), "palm")
    with pytest.raises(advplan.FileNotFound, match="/no/such.urdf"):
        advplan.RobotModel.from_urdf_file("/no/such.urdf")
    with pytest.raises(FileNotFoundError):  # advplan.FileNotFound is both an advplan.Error and this
        advplan.RobotModel.from_urdf_file("/no/such.urdf")
    with pytest.raises(advplan.Error, match=r"<urdf string>:2:\d+: malformed URDF XML"):
        advplan.RobotModel.from_urdf_string("<robot name='x'>\n<link name='a'></robot>")
    with pytest.raises(ValueError, match="does not connect"):
        advplan.RobotModel.from_urdf_file(str(advplan.data_dir() / "robots/human_arm/human_arm.urdf"),
                                          base_link="elbow", tip_link="shoulder")
    with pytest.raises(advplan.Error, match="package_map"):
        advplan.RobotModel.from_urdf_file(str(shared_data / "robots/panda/urdf/panda.urdf"), tip_link="panda_link7")
