#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <set>

#include "advplan/collision/collision_world.hpp"
#include "advplan/kinematics/inverse_kinematics.hpp"
#include "test_support.hpp"

using namespace advplan;

namespace {

double rotation_error(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle();
}

}  // namespace

TEST(InverseKinematics, ReachesPosesOfRandomConfigurationsWithinTheLimits) {
  for (const RobotModel& robot : {test::load_human_arm(), test::load_panda("panda_collision.urdf")}) {
    const int tip = robot.link_index(robot.tip_link());
    std::mt19937_64 rng(5);
    IkSettings settings;
    int solved = 0;
    for (int trial = 0; trial < 10; ++trial) {
      Eigen::VectorXd q(robot.dof());
      for (int j = 0; j < robot.dof(); ++j) {
        q[j] = std::uniform_real_distribution<double>(robot.lower_limits()[j], robot.upper_limits()[j])(rng);
      }
      const Eigen::Isometry3d target = robot.link_pose(q, tip);
      settings.seed = trial + 1;
      const IkResult ik = solve_ik(robot, tip, target, 0.5 * (robot.lower_limits() + robot.upper_limits()), settings);
      EXPECT_TRUE(robot.within_limits(ik.q));
      if (!ik.success) continue;
      ++solved;
      const Eigen::Isometry3d reached = robot.link_pose(ik.q, tip);
      EXPECT_LE((reached.translation() - target.translation()).norm(), settings.position_tolerance);
      EXPECT_LE(rotation_error(reached, target), settings.orientation_tolerance);
      EXPECT_NEAR(ik.position_error, (reached.translation() - target.translation()).norm(), 1e-9);
    }
    EXPECT_GE(solved, 9) << robot.name();  // every pose is reachable; 20 attempts find nearly all
  }
}

TEST(InverseKinematics, LockedJointsKeepTheirValueAndUnreachablePosesFail) {
  const RobotModel arm = test::load_human_arm();
  const int hand = arm.link_index("hand");
  Eigen::VectorXd q = Eigen::VectorXd::Zero(7);
  q << 0.4, 0.6, -0.3, 1.0, 0.2, 0.1, 0.0;
  Eigen::VectorXd guess = Eigen::VectorXd::Zero(7);
  guess[2] = -0.3;  // the locked joint at its value in q
  IkSettings settings;
  settings.orientation = false;
  const IkResult locked = solve_ik(arm, hand, arm.link_pose(q, hand), guess, settings, {2});
  ASSERT_TRUE(locked.success);
  EXPECT_EQ(locked.q[2], -0.3);
  EXPECT_LE(locked.position_error, settings.position_tolerance);
  Eigen::Isometry3d far = arm.link_pose(q, hand);
  far.translation() += Eigen::Vector3d(10, 0, 0);  // ten metres beyond the arm's reach
  const IkResult unreachable = solve_ik(arm, hand, far, guess, settings);
  EXPECT_FALSE(unreachable.success);
  EXPECT_TRUE(arm.within_limits(unreachable.q));
  EXPECT_GT(unreachable.position_error, 9.0);
  EXPECT_THROW(solve_ik(arm, hand, far, guess, settings, {7}), std::invalid_argument);
}

TEST(GoalSets, EveryGoalReachesThePoseIsValidAndTheRedundantJointSpreads) {
  const auto arm = std::make_shared<const RobotModel>(test::load_human_arm());
  CollisionWorld world(arm);
  const int hand = arm->link_index("hand");
  const int redundant = 2;  // shoulder_2, the upper arm's rotation: the swivel
  Eigen::VectorXd q(7);
  q << 0.1, 1.8, 0.0, 0.8, 0.0, 0.0, 0.0;
  const Eigen::Isometry3d target = arm->link_pose(q, hand);
  IkSettings settings;
  const int samples = 20;
  const RowMatrixXd goals = sample_goal_set(world, hand, target, redundant, samples, settings);
  ASSERT_GE(goals.rows(), samples / 2);
  std::set<int> strata;
  const double lower = arm->lower_limits()[redundant], upper = arm->upper_limits()[redundant];
  for (Eigen::Index g = 0; g < goals.rows(); ++g) {
    const Eigen::VectorXd goal = goals.row(g).transpose();
    EXPECT_TRUE(world.is_valid(goal));
    const Eigen::Isometry3d reached = arm->link_pose(goal, hand);
    EXPECT_LE((reached.translation() - target.translation()).norm(), settings.position_tolerance);
    EXPECT_LE(rotation_error(reached, target), settings.orientation_tolerance);
    // The redundant joint is locked at its stratum's draw: one goal per stratum at most.
    strata.insert(static_cast<int>((goal[redundant] - lower) / (upper - lower) * samples));
  }
  EXPECT_EQ(strata.size(), static_cast<std::size_t>(goals.rows()));
  EXPECT_EQ(sample_goal_set(world, hand, target, redundant, samples, settings), goals);  // seeded
  EXPECT_THROW(sample_goal_set(world, hand, target, 7, samples, settings), std::invalid_argument);
  EXPECT_THROW(sample_goal_set(world, hand, target, redundant, 0, settings), std::invalid_argument);
}
