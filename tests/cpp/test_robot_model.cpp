#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "advplan/error.hpp"
#include "advplan/model/robot_model.hpp"
#include "test_support.hpp"

using namespace advplan;
using advplan::test::load_human_arm;
using advplan::test::load_iiwa;
using advplan::test::load_panda;

namespace {

constexpr double kUpperArm = 0.294151609476;
constexpr double kForearm = 0.274149473988;
constexpr double kHand = 0.1;
constexpr double kShoulderY = -0.181172520845;
constexpr double kShoulderZ = 0.3485129574913 - 0.00609526854636;

Eigen::Vector3d position(const RobotModel& robot, const Eigen::VectorXd& q, const std::string& link) {
  return robot.link_pose(q, robot.link_index(link)).translation();
}

Eigen::VectorXd random_within_limits(const RobotModel& robot, std::mt19937& rng) {
  Eigen::VectorXd q(robot.dof());
  for (int i = 0; i < robot.dof(); ++i) {
    q[i] = std::uniform_real_distribution<double>(robot.lower_limits()[i], robot.upper_limits()[i])(rng);
  }
  return q;
}

// Checks the Jacobian of `point` on `link` against central differences of FK, linear and angular.
void expect_jacobian_matches_finite_differences(const RobotModel& robot, const std::string& link,
                                                const Eigen::Vector3d& point, int trials) {
  std::mt19937 rng(7);
  const int index = robot.link_index(link);
  const double h = 1e-6;
  for (int trial = 0; trial < trials; ++trial) {
    const Eigen::VectorXd q = random_within_limits(robot, rng);
    const auto J = robot.jacobian(q, index, point);
    for (int j = 0; j < robot.dof(); ++j) {
      Eigen::VectorXd plus = q, minus = q;
      plus[j] += h;
      minus[j] -= h;
      const Eigen::Isometry3d Tp = robot.link_pose(plus, index), Tm = robot.link_pose(minus, index);
      const Eigen::Vector3d linear = (Tp * point - Tm * point) / (2 * h);
      const Eigen::Matrix3d W = (Tp.linear() - Tm.linear()) / (2 * h) * robot.link_pose(q, index).linear().transpose();
      const Eigen::Vector3d angular(W(2, 1), W(0, 2), W(1, 0));
      EXPECT_LT((J.block<3, 1>(0, j) - linear).norm(), 1e-6) << link << " joint " << j;
      EXPECT_LT((J.block<3, 1>(3, j) - angular).norm(), 1e-6) << link << " joint " << j;
    }
  }
}

const char* kSmallUrdf = R"(<?xml version="1.0"?>
<robot name="small">
  <link name="base"/>
  <link name="slider"/>
  <link name="spinner"/>
  <link name="tip"/>
  <joint name="slide" type="prismatic">
    <parent link="base"/><child link="slider"/>
    <origin xyz="0 0 1" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.5" upper="0.5" effort="1" velocity="1"/>
  </joint>
  <joint name="spin" type="continuous">
    <parent link="slider"/><child link="spinner"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
  </joint>
  <joint name="fixed_tip" type="fixed">
    <parent link="spinner"/><child link="tip"/>
    <origin xyz="0.2 0 0" rpy="0 0 0"/>
  </joint>
</robot>)";

}  // namespace

TEST(HumanArm, LoadsAsSevenJointChain) {
  const RobotModel arm = load_human_arm();
  EXPECT_EQ(arm.dof(), 7);
  EXPECT_EQ(arm.joint_names(), (std::vector<std::string>{"shoulder_0", "shoulder_1", "shoulder_2", "elbow_0", "wrist_0",
                                                         "wrist_1", "wrist_2"}));
  EXPECT_NEAR(arm.lower_limits()[1], -std::numbers::pi / 2, 1e-9);
  EXPECT_NEAR(arm.upper_limits()[1], 3 * std::numbers::pi / 4, 1e-9);
  EXPECT_DOUBLE_EQ(arm.lower_limits()[3], 0.0);
  EXPECT_NEAR(arm.upper_limits()[4], std::numbers::pi / 4, 1e-9);
}

TEST(HumanArm, ForwardKinematicsMatchesHandComputedPoses) {
  const RobotModel arm = load_human_arm();
  Eigen::VectorXd q = Eigen::VectorXd::Zero(7);
  // T-pose: the arm points along −y.
  EXPECT_LT((position(arm, q, "shoulder") - Eigen::Vector3d(0, kShoulderY, kShoulderZ)).norm(), 1e-9);
  EXPECT_LT((position(arm, q, "elbow") - Eigen::Vector3d(0, kShoulderY - kUpperArm, kShoulderZ)).norm(), 1e-9);
  EXPECT_LT((position(arm, q, "hand") - Eigen::Vector3d(0, kShoulderY - kUpperArm - kForearm - kHand, kShoulderZ)).norm(), 1e-9);
  // shoulder_1 = +90°: straight ahead (+x).
  q[1] = std::numbers::pi / 2;
  EXPECT_LT((position(arm, q, "hand") - Eigen::Vector3d(kUpperArm + kForearm + kHand, kShoulderY, kShoulderZ)).norm(), 1e-9);
  // ... and the elbow bent 90°: the forearm crosses in front of the chest (+y).
  q[3] = std::numbers::pi / 2;
  EXPECT_LT((position(arm, q, "hand") - Eigen::Vector3d(kUpperArm, kShoulderY + kForearm + kHand, kShoulderZ)).norm(), 1e-9);
  // shoulder_0 = +90° lowers the arm: it hangs down.
  q.setZero();
  q[0] = std::numbers::pi / 2;
  EXPECT_LT((position(arm, q, "hand") - Eigen::Vector3d(0, kShoulderY, kShoulderZ - kUpperArm - kForearm - kHand)).norm(), 1e-9);
}

TEST(HumanArm, JacobianMatchesFiniteDifferences) {
  const RobotModel arm = load_human_arm();
  expect_jacobian_matches_finite_differences(arm, "hand", Eigen::Vector3d::Zero(), 20);
  expect_jacobian_matches_finite_differences(arm, "elbow", Eigen::Vector3d(0.1, 0.02, -0.03), 20);
}

TEST(Panda, LoadsWithPackageMapAndSrdf) {
  const RobotModel panda = load_panda();
  EXPECT_EQ(panda.dof(), 7);
  EXPECT_EQ(panda.base_link(), "panda_link0");
  EXPECT_EQ(panda.tip_link(), "panda_link7");
  EXPECT_FALSE(panda.disabled_collision_pairs().empty());
  ASSERT_TRUE(panda.group_chains().count("arm"));
  int meshes = 0;
  for (const auto& link : panda.links()) {
    for (const auto& element : link.collision) meshes += element.shape.type == ShapeType::Mesh;
  }
  EXPECT_EQ(meshes, 9);
  // The flange (link8) at zero angles: 0.088 m forward, 0.333 + 0.316 + 0.384 − 0.107 m up.
  EXPECT_LT((position(panda, Eigen::VectorXd::Zero(7), "panda_link8") - Eigen::Vector3d(0.088, 0, 0.926)).norm(), 1e-9);
  expect_jacobian_matches_finite_differences(panda, "panda_hand_tcp", Eigen::Vector3d::Zero(), 10);
}

TEST(KukaIiwa, LoadsAndStandsStraightAtZero) {
  const RobotModel iiwa = load_iiwa();
  EXPECT_EQ(iiwa.dof(), 7);
  const double height = 0.1575 + 0.2025 + 0.2045 + 0.2155 + 0.1845 + 0.2155 + 0.081;
  EXPECT_LT((position(iiwa, Eigen::VectorXd::Zero(7), "lbr_iiwa_link_7") - Eigen::Vector3d(0, 0, height)).norm(), 1e-9);
  expect_jacobian_matches_finite_differences(iiwa, "lbr_iiwa_link_7", Eigen::Vector3d(0, 0, 0.05), 10);
}

TEST(RobotModel, PrismaticContinuousAndFixedJoints) {
  const RobotModel robot = RobotModel::from_urdf_string(kSmallUrdf);
  EXPECT_EQ(robot.dof(), 2);
  EXPECT_EQ(robot.tip_link(), "tip");  // the single leaf
  EXPECT_DOUBLE_EQ(robot.lower_limits()[1], -std::numbers::pi);
  Eigen::Vector2d q(0.3, std::numbers::pi / 2);
  EXPECT_LT((position(robot, q, "tip") - Eigen::Vector3d(0.3, 0.2, 1.0)).norm(), 1e-12);
  expect_jacobian_matches_finite_differences(robot, "tip", Eigen::Vector3d(0.1, 0, 0), 5);
}

TEST(RobotModel, BadInputGivesClearErrors) {
  const std::string arm_urdf = advplan::test::source_dir() + "/data/robots/human_arm/human_arm.urdf";
  auto message_of = [](auto&& load) -> std::string {
    try {
      load();
    } catch (const std::exception& error) {
      return error.what();
    }
    return "no error";
  };
  EXPECT_THROW(RobotModel::from_urdf_file("/nonexistent/robot.urdf"), FileNotFound);
  EXPECT_NE(message_of([] { RobotModel::from_urdf_file("/nonexistent/robot.urdf"); }).find("/nonexistent/robot.urdf"),
            std::string::npos);

  const std::string broken = "<robot name='x'>\n<link name='a'>\n</robot>";
  EXPECT_THROW(RobotModel::from_urdf_string(broken), Error);
  EXPECT_NE(message_of([&] { RobotModel::from_urdf_string(broken); }).find("<urdf string>:3:"), std::string::npos);

  RobotLoadOptions unknown_tip;
  unknown_tip.tip_link = "no_such_link";
  EXPECT_THROW(RobotModel::from_urdf_file(arm_urdf, unknown_tip), std::invalid_argument);
  EXPECT_NE(message_of([&] { RobotModel::from_urdf_file(arm_urdf, unknown_tip); }).find("no_such_link"), std::string::npos);

  RobotLoadOptions backwards;  // base below tip: no chain connects them
  backwards.base_link = "hand";
  backwards.tip_link = "torso";
  EXPECT_NE(message_of([&] { RobotModel::from_urdf_file(arm_urdf, backwards); }).find("does not connect"), std::string::npos);

  const std::string panda_urdf = advplan::test::shared_data_dir() + "/robots/panda/urdf/panda.urdf";
  RobotLoadOptions no_package_map;
  no_package_map.tip_link = "panda_link7";
  EXPECT_NE(message_of([&] { RobotModel::from_urdf_file(panda_urdf, no_package_map); }).find("package_map"), std::string::npos);
  RobotLoadOptions wrong_folder = no_package_map;
  wrong_folder.package_map = {{"example-robot-data", "/nonexistent"}};
  EXPECT_THROW(RobotModel::from_urdf_file(panda_urdf, wrong_folder), FileNotFound);
  EXPECT_NE(message_of([&] { RobotModel::from_urdf_file(panda_urdf, wrong_folder); }).find("link 'panda_link0'"),
            std::string::npos);

  RobotLoadOptions bad_srdf;
  bad_srdf.base_link = "torso";
  bad_srdf.tip_link = "hand";
  bad_srdf.srdf_xml = "<robot name='h'>\n<disable_collisions link1='torso' link2='ghost' reason='Never'/>\n</robot>";
  const std::string srdf_message = message_of([&] { RobotModel::from_urdf_file(arm_urdf, bad_srdf); });
  EXPECT_NE(srdf_message.find("<srdf string>:2: unknown link 'ghost'"), std::string::npos) << srdf_message;
  RobotLoadOptions bad_group = bad_srdf;
  bad_group.srdf_xml = "<robot name='h'/>";
  bad_group.group = "arm";
  EXPECT_THROW(RobotModel::from_urdf_file(arm_urdf, bad_group), std::invalid_argument);

  // Semantic URDF errors come with urdfdom's reason.
  const std::string two_roots = "<robot name='x'><link name='a'/><link name='b'/></robot>";
  EXPECT_NE(message_of([&] { RobotModel::from_urdf_string(two_roots); }).find("invalid URDF"), std::string::npos);

  const RobotModel arm = load_human_arm();
  FkWorkspace ws = arm.make_workspace();
  EXPECT_THROW(arm.forward_kinematics(Eigen::VectorXd::Zero(6), ws), std::invalid_argument);
  Eigen::VectorXd nan_q = Eigen::VectorXd::Zero(7);
  nan_q[3] = std::nan("");
  EXPECT_NE(message_of([&] { arm.forward_kinematics(nan_q, ws); }).find("elbow_0"), std::string::npos);
  EXPECT_THROW(arm.link_index("ghost"), std::invalid_argument);
}
