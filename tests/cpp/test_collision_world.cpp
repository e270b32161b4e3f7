#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <regex>
#include <sstream>

#include "advplan/collision/collision_world.hpp"
#include "test_support.hpp"

using namespace advplan;

namespace {

constexpr double kPi = std::numbers::pi;

Eigen::Isometry3d at(double x, double y, double z) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(x, y, z);
  return T;
}

Eigen::VectorXd arm_config(double s0, double s1, double s2, double e, double w0 = 0, double w1 = 0, double w2 = 0) {
  Eigen::VectorXd q(7);
  q << s0, s1, s2, e, w0, w1, w2;
  return q;
}

Eigen::MatrixXd random_configs(const RobotModel& robot, int n, unsigned seed) {
  std::mt19937 rng(seed);
  Eigen::MatrixXd Q(n, robot.dof());
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < robot.dof(); ++j) {
      Q(i, j) = std::uniform_real_distribution<double>(robot.lower_limits()[j], robot.upper_limits()[j])(rng);
    }
  }
  return Q;
}

void expect_batch_equals_single(const CollisionWorld& world, int n) {
  const Eigen::MatrixXd Q = random_configs(world.robot(), n, 3);
  std::vector<char> batch(n);
  world.is_valid_batch(Q, reinterpret_cast<bool*>(batch.data()));
  int valid = 0;
  for (int i = 0; i < n; ++i) {
    const Eigen::VectorXd q = Q.row(i).transpose();
    ASSERT_EQ(static_cast<bool>(batch[i]), world.is_valid(q)) << "row " << i;
    ASSERT_EQ(world.is_valid(q), world.report(q).valid()) << "row " << i;
    valid += batch[i];
  }
  // Both outcomes occur, or the comparison proves little.
  EXPECT_GT(valid, 0);
  EXPECT_LT(valid, n);
}

class HumanArmWorld : public ::testing::Test {
 protected:
  std::shared_ptr<const RobotModel> arm = std::make_shared<RobotModel>(advplan::test::load_human_arm());
  CollisionWorld world{arm};
  // Arm straight ahead: the hand tip is 0.668 m in front of the shoulder.
  Eigen::VectorXd forward = arm_config(0, 1.5707, 0, 0);
  Eigen::Vector3d hand_forward = arm->link_pose(forward, arm->link_index("hand")).translation();
};

}  // namespace

TEST_F(HumanArmWorld, ArmThroughSphereVersusClearOfIt) {
  EXPECT_TRUE(world.is_valid(forward));
  world.add_obstacle("sphere", Shape::sphere(0.1), at(hand_forward.x() - 0.2, hand_forward.y(), hand_forward.z()));
  EXPECT_FALSE(world.is_valid(forward));
  const CollisionReport report = world.report(forward);
  ASSERT_FALSE(report.robot_obstacle.empty());
  EXPECT_EQ(report.robot_obstacle.front().second, "sphere");
  EXPECT_TRUE(world.is_valid(arm_config(0, 0, 0, 0)));          // T-pose: the arm is to the side
  EXPECT_TRUE(world.is_valid(arm_config(1.57, 0, 0, 0)));  // hanging down (the limit is 1.57079632679)
  EXPECT_DOUBLE_EQ(world.clearance(forward).distance, 0.0);

  // Moved 0.3 m beyond the hand tip, the sphere is 0.2 m away from the palm's end face.
  world.move_obstacle("sphere", at(hand_forward.x() + 0.3, hand_forward.y(), hand_forward.z()));
  EXPECT_TRUE(world.is_valid(forward));
  const ClearanceResult clearance = world.clearance(forward);
  EXPECT_NEAR(clearance.distance, 0.2, 1e-4);
  EXPECT_EQ(clearance.link, "wrist");
  EXPECT_EQ(clearance.obstacle, "sphere");
  world.remove_obstacle("sphere");
  EXPECT_TRUE(world.obstacle_names().empty());
  EXPECT_TRUE(std::isinf(world.clearance(forward).distance));
}

TEST_F(HumanArmWorld, EveryObstacleShapeCollides) {
  const Eigen::Vector3d c(hand_forward.x() - 0.2, hand_forward.y(), hand_forward.z());
  auto mesh = std::make_shared<TriangleMesh>();  // a tetrahedron around c
  mesh->vertices.resize(4, 3);
  mesh->vertices << c.x() + 0.1, c.y(), c.z() - 0.1, c.x() - 0.1, c.y() + 0.1, c.z() - 0.1, c.x() - 0.1, c.y() - 0.1,
      c.z() - 0.1, c.x(), c.y(), c.z() + 0.1;
  mesh->triangles.resize(4, 3);
  mesh->triangles << 0, 1, 2, 0, 1, 3, 1, 2, 3, 0, 2, 3;
  const std::vector<std::pair<Shape, Eigen::Isometry3d>> shapes = {
      {Shape::sphere(0.08), at(c.x(), c.y(), c.z())},
      {Shape::box(0.1, 0.1, 0.1), at(c.x(), c.y(), c.z())},
      {Shape::cylinder(0.05, 0.3), at(c.x(), c.y(), c.z())},
      {Shape::capsule(0.05, 0.3), at(c.x(), c.y(), c.z())},
      {Shape::from_mesh(mesh), Eigen::Isometry3d::Identity()},
  };
  for (const auto& [shape, pose] : shapes) {
    world.add_obstacle("obstacle", shape, pose);
    EXPECT_FALSE(world.is_valid(forward)) << to_string(shape.type);
    EXPECT_TRUE(world.is_valid(arm_config(0, 0, 0, 0))) << to_string(shape.type);
    world.remove_obstacle("obstacle");
  }
}

TEST_F(HumanArmWorld, SelfCollisionWhenTheElbowFoldsFully) {
  const Eigen::VectorXd folded = arm_config(0, 1.5707, 0, 3.14159);
  EXPECT_FALSE(world.is_valid(folded));
  const CollisionReport report = world.report(folded);
  EXPECT_TRUE(report.robot_obstacle.empty());
  ASSERT_FALSE(report.self.empty());
  EXPECT_EQ(report.self.front(), std::make_pair(std::string("shoulder"), std::string("wrist")));
  EXPECT_TRUE(world.is_valid(arm_config(0, 1.5707, 0, kPi / 2)));
  // Pairs that touch by construction are not checked: upper arm–torso, upper arm–forearm.
  for (const auto& [a, b] : world.self_collision_link_pairs()) {
    const auto names = std::make_pair(arm->links()[a].name, arm->links()[b].name);
    EXPECT_NE(names, std::make_pair(std::string("torso"), std::string("shoulder")));
    EXPECT_NE(names, std::make_pair(std::string("shoulder"), std::string("elbow")));
  }
  CollisionWorld no_self(arm, CollisionSettings{.self_collision = false});
  EXPECT_TRUE(no_self.is_valid(folded));
}

TEST_F(HumanArmWorld, OutsideTheLimitsIsInvalid) {
  EXPECT_FALSE(world.is_valid(arm_config(0, 0, 0, -0.1)));
  EXPECT_FALSE(world.report(arm_config(0, 0, 0, -0.1)).within_limits);
}

TEST_F(HumanArmWorld, MotionThroughTheSphereIsCaughtBetweenValidEnds) {
  world.add_obstacle("sphere", Shape::sphere(0.1), at(hand_forward.x() - 0.2, hand_forward.y(), hand_forward.z()));
  const Eigen::VectorXd a = arm_config(0, kPi / 4, 0, 0), b = arm_config(0, 0.7 * kPi, 0, 0);
  ASSERT_TRUE(world.is_valid(a));
  ASSERT_TRUE(world.is_valid(b));
  EXPECT_FALSE(world.is_motion_valid(a, b, 0.01));
  // A resolution longer than the motion checks only its ends.
  EXPECT_TRUE(world.is_motion_valid(a, b, 10.0));
  EXPECT_TRUE(world.is_motion_valid(arm_config(0, 0, 0, 0), arm_config(1.57, 0, 0, 0), 0.01));
  EXPECT_THROW(world.is_motion_valid(a, b, 0.0), std::invalid_argument);
  EXPECT_THROW(world.is_motion_valid(a, Eigen::VectorXd::Zero(3), 0.01), std::invalid_argument);
}

TEST_F(HumanArmWorld, BatchEqualsSingle) {
  world.add_obstacle("sphere", Shape::sphere(0.15), at(0.45, -0.18, 0.34));
  expect_batch_equals_single(world, 500);
}

TEST_F(HumanArmWorld, BadObstaclesAreRefused) {
  EXPECT_THROW(Shape::sphere(-1), std::invalid_argument);
  EXPECT_THROW(Shape::box(0.1, std::nan(""), 0.1), std::invalid_argument);
  world.add_obstacle("a", Shape::sphere(0.1), at(1, 1, 1));
  EXPECT_THROW(world.add_obstacle("a", Shape::sphere(0.1), at(1, 1, 1)), std::invalid_argument);
  EXPECT_THROW(world.move_obstacle("b", at(0, 0, 0)), std::invalid_argument);
  EXPECT_THROW(world.remove_obstacle("b"), std::invalid_argument);
  Eigen::Isometry3d sheared = Eigen::Isometry3d::Identity();
  sheared.linear()(0, 1) = 0.5;
  EXPECT_THROW(world.add_obstacle("c", Shape::sphere(0.1), sheared), std::invalid_argument);
  auto bad_mesh = std::make_shared<TriangleMesh>();
  bad_mesh->vertices = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>::Identity();
  bad_mesh->triangles.resize(1, 3);
  bad_mesh->triangles << 0, 1, 5;
  EXPECT_THROW(Shape::from_mesh(bad_mesh), std::invalid_argument);
  Eigen::VectorXd nan_q = Eigen::VectorXd::Zero(7);
  nan_q[0] = std::nan("");
  EXPECT_THROW(world.is_valid(nan_q), std::invalid_argument);
}

TEST(PandaWorld, BoxesAroundTheArm) {
  auto panda = std::make_shared<RobotModel>(advplan::test::load_panda());
  CollisionWorld world(panda);
  Eigen::VectorXd ready(7);
  ready << 0, -0.785398, 0, -2.35619, 0, 1.5707, 0.785398;  // the SRDF's "default" state
  EXPECT_TRUE(world.is_valid(ready)) << world.report(ready).self.size() << " self contacts";
  // Rigidly attached links (hand and fingers on link7) are never paired.
  const int link7 = panda->link_index("panda_link7"), hand = panda->link_index("panda_hand");
  for (const auto& [a, b] : world.self_collision_link_pairs()) {
    EXPECT_FALSE(a == std::min(link7, hand) && b == std::max(link7, hand));
  }
  const Eigen::Vector3d tcp = panda->link_pose(ready, panda->link_index("panda_hand_tcp")).translation();
  world.add_obstacle("table", Shape::box(1.0, 1.0, 0.05), at(0.5, 0, -0.03));
  world.add_obstacle("shelf", Shape::box(0.2, 0.2, 0.2), at(tcp.x(), tcp.y(), tcp.z()));
  world.add_obstacle("wall", Shape::box(0.05, 1.0, 1.0), at(-0.6, 0, 0.5));
  EXPECT_FALSE(world.is_valid(ready));
  EXPECT_EQ(world.report(ready).robot_obstacle.front().second, "shelf");
  world.move_obstacle("shelf", at(tcp.x() + 0.5, tcp.y(), tcp.z()));
  EXPECT_TRUE(world.is_valid(ready));
  expect_batch_equals_single(world, 300);
}

TEST(IiwaWorld, MeshesAgainstABox) {
  auto iiwa = std::make_shared<RobotModel>(advplan::test::load_iiwa());
  CollisionWorld world(iiwa);
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(7);
  EXPECT_TRUE(world.is_valid(zero)) << world.report(zero).self.size() << " self contacts";
  const Eigen::Vector3d link4 = iiwa->link_pose(zero, iiwa->link_index("lbr_iiwa_link_4")).translation();
  world.add_obstacle("box", Shape::box(0.1, 0.1, 0.1), at(link4.x(), link4.y(), link4.z()));
  EXPECT_FALSE(world.is_valid(zero));
  world.move_obstacle("box", at(0.6, 0, link4.z()));
  EXPECT_TRUE(world.is_valid(zero));
  expect_batch_equals_single(world, 300);
}

// ---- bounding volumes: they may only rule out pairs that are apart, so culled checks equal FCL's ----

#include "collision/bounding_volumes.hpp"

TEST(BoundingVolumes, SegmentDistanceBoundsTheTrueDistance) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  using advplan::detail::point_segment_distance;
  for (int trial = 0; trial < 2000; ++trial) {
    Eigen::Vector3d p0(u(rng), u(rng), u(rng)), p1(u(rng), u(rng), u(rng)), q0(u(rng), u(rng), u(rng)), q1(u(rng), u(rng), u(rng));
    if (trial % 5 == 1) p1 = p0;                    // a point against a segment
    if (trial % 5 == 2) q1 = q0 + 0.7 * (p1 - p0);  // parallel
    if (trial % 5 == 3) {                           // nearly parallel, at angles from 1e-3 down to 1e-14 rad
      q1 = q0 + (p1 - p0) + std::pow(10.0, -3 - trial % 12) * Eigen::Vector3d(u(rng), u(rng), u(rng));
    }
    // The minimum over a fine grid of p's points of their exact distance to q's segment bounds the
    // true distance from above and approaches it.
    double sampled = INFINITY;
    for (int i = 0; i <= 4000; ++i) sampled = std::min(sampled, point_segment_distance(p0 + (p1 - p0) * (i / 4000.0), q0, q1));
    const double bound = std::sqrt(advplan::detail::segment_distance_lower_bound_squared(p0, p1, q0, q1));
    // Never above the true distance beyond rounding (a millionth of kCullMargin) …
    ASSERT_LE(bound, sampled + 1e-12) << "trial " << trial << ": " << bound - sampled;
    // … and close to it: a grid step, or |p1 − p0| sin θ < 2e-6 for nearly parallel segments.
    ASSERT_GE(bound, sampled - (p1 - p0).norm() / 4000.0 - 2e-6) << "trial " << trial;
    if (trial % 5 != 3) ASSERT_GE(bound, sampled - (p1 - p0).norm() / 4000.0 - 1e-12) << "trial " << trial;
  }
}

namespace {

/// The human arm among every obstacle shape, some turned: once culled by bounding volumes, once not.
std::unique_ptr<CollisionWorld> arm_among_shapes(bool bounding_volumes) {
  CollisionSettings settings;
  settings.bounding_volumes = bounding_volumes;
  auto world = std::make_unique<CollisionWorld>(std::make_shared<RobotModel>(advplan::test::load_human_arm()), settings);
  auto mesh = std::make_shared<TriangleMesh>();  // a tetrahedron
  mesh->vertices.resize(4, 3);
  mesh->vertices << 0.1, 0, -0.1, -0.1, 0.1, -0.1, -0.1, -0.1, -0.1, 0, 0, 0.1;
  mesh->triangles.resize(4, 3);
  mesh->triangles << 0, 1, 2, 0, 1, 3, 1, 2, 3, 0, 2, 3;
  Eigen::Isometry3d turned = at(0.35, 0.35, 0.1);
  turned.rotate(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()));
  Eigen::Isometry3d tilted = at(0.45, -0.1, -0.3);
  tilted.rotate(Eigen::AngleAxisd(-1.1, Eigen::Vector3d(0, 1, 1).normalized()));
  world->add_obstacle("sphere", Shape::sphere(0.1), at(0.35, -0.45, 0.2));
  world->add_obstacle("box", Shape::box(0.3, 0.1, 0.2), turned);
  world->add_obstacle("cylinder", Shape::cylinder(0.04, 0.5), tilted);
  world->add_obstacle("capsule", Shape::capsule(0.05, 0.3), at(0.1, 0.5, 0.4));
  world->add_obstacle("mesh", Shape::from_mesh(mesh), at(0.5, 0.2, -0.1));
  return world;
}

/// Random states, and states within 1e-6 rad of where the validity flips along random motions
/// (where a bounding volume that cuts too close would show), checked one by one, in batches and
/// motion-checked by both (alone, and several motions together), with each of the batch culls'
/// variants; what those prove free is free, what they prove in collision collides.
void expect_culling_agrees(CollisionWorld& culled, const CollisionWorld& reference, int n) {
  const RobotModel& robot = culled.robot();
  const Eigen::MatrixXd Q = random_configs(robot, 2 * n, 11);
  std::vector<Eigen::VectorXd> states;
  std::vector<bool> valid_state;
  std::vector<std::pair<int, bool>> motions;  // (i, valid) for the motions from a valid state
  // Motions between valid states (short ones too: a single step, none), their ends and verdicts.
  std::vector<Eigen::VectorXd> ends;
  std::vector<char> between_valid;
  int boundaries = 0, valid = 0;
  for (int i = 0; i < n; ++i) {
    const Eigen::VectorXd a = Q.row(2 * i).transpose(), b = Q.row(2 * i + 1).transpose();
    const bool va = reference.is_valid(a), vb = reference.is_valid(b);
    states.push_back(a);
    valid_state.push_back(va);
    valid += va;
    if (va) {
      motions.emplace_back(i, reference.is_motion_valid(a, b, 0.02));
      if (!vb) ASSERT_FALSE(motions.back().second) << "motion " << i << " ends in a collision";
    }
    if (va && vb) {
      const Eigen::VectorXd near = a + (b - a) * (0.03 / (b - a).norm());  // two states apart
      for (const Eigen::VectorXd& end : {b, near, a}) {
        if (!reference.is_valid(end)) continue;
        ends.push_back(a);
        ends.push_back(end);
        between_valid.push_back(reference.is_motion_valid(a, end, 0.02));
      }
    }
    if (va == vb) continue;
    double lo = 0, hi = 1;  // lo has a's validity, hi b's
    while ((hi - lo) * (b - a).norm() > 1e-6) {
      const double mid = (lo + hi) / 2;
      (reference.is_valid(a + mid * (b - a)) == va ? lo : hi) = mid;
    }
    for (double t : {lo, hi}) {
      states.push_back(a + t * (b - a));
      valid_state.push_back(reference.is_valid(states.back()));
    }
    ++boundaries;
  }
  EXPECT_GT(valid, n / 10);
  EXPECT_GT(boundaries, n / 10);
  Eigen::MatrixXd S(static_cast<Eigen::Index>(states.size()), robot.dof());
  for (std::size_t k = 0; k < states.size(); ++k) S.row(static_cast<Eigen::Index>(k)) = states[k].transpose();
  for (const std::string& kernel : CollisionWorld::available_batch_kernels()) {
    SCOPED_TRACE("batch kernel " + kernel);
    culled.use_batch_kernel(kernel);
    std::vector<char> batch(states.size()), proven(states.size()), colliding(states.size());
    culled.is_valid_batch(S, reinterpret_cast<bool*>(batch.data()));
    culled.proven_free_batch(S, reinterpret_cast<bool*>(proven.data()));
    culled.proven_colliding_batch(S, reinterpret_cast<bool*>(colliding.data()));
    for (std::size_t k = 0; k < states.size(); ++k) {
      ASSERT_EQ(culled.is_valid(states[k]), valid_state[k]) << "state " << k;
      ASSERT_EQ(static_cast<bool>(batch[k]), valid_state[k]) << "state " << k << " in a batch";
      if (proven[k]) ASSERT_TRUE(valid_state[k]) << "state " << k << " proven free, but it collides";
      if (colliding[k]) ASSERT_FALSE(valid_state[k]) << "state " << k << " proven in collision, but it is free";
    }
    for (const auto& [i, expected] : motions) {
      ASSERT_EQ(culled.is_motion_valid(Q.row(2 * i).transpose(), Q.row(2 * i + 1).transpose(), 0.02), expected) << "motion " << i;
    }
    // Together, their states sharing the batch culls' lanes, in groups of several sizes.
    auto ws = culled.make_workspace();
    const std::size_t count = between_valid.size();
    std::vector<const double*> from, to;
    for (std::size_t m = 0; m < count; ++m) {
      from.push_back(ends[2 * m].data());
      to.push_back(ends[2 * m + 1].data());
    }
    for (const std::size_t group : {std::size_t{1}, std::size_t{3}, std::size_t{7}, count}) {
      std::vector<char> together(count, 2);
      long long states_checked = 0;
      for (std::size_t first = 0; first < count; first += group) {
        const std::size_t size = std::min(group, count - first);
        culled.motions_valid_between_valid(size, from.data() + first, to.data() + first, 0.02, *ws, states_checked,
                                           together.data() + first);
      }
      for (std::size_t m = 0; m < count; ++m) ASSERT_EQ(together[m], between_valid[m]) << "motion " << m << " in groups of " << group;
      EXPECT_GT(states_checked, 0);
    }
  }
  const auto colliding = std::count(between_valid.begin(), between_valid.end(), 0);
  EXPECT_GT(colliding, 0);
  EXPECT_LT(colliding, static_cast<long>(between_valid.size()));
}

}  // namespace

TEST(BoundingVolumes, HumanArmAmongEveryShapeAgreesWithFcl) {
  expect_culling_agrees(*arm_among_shapes(true), *arm_among_shapes(false), 1500);
}

TEST(BoundingVolumes, PandaAgreesWithFcl) {
  for (const char* urdf : {"panda_collision.urdf", "panda.urdf"}) {
    std::unique_ptr<CollisionWorld> worlds[2];
    for (bool cull : {true, false}) {
      CollisionSettings settings;
      settings.bounding_volumes = cull;
      auto& world = worlds[cull ? 0 : 1];
      world = std::make_unique<CollisionWorld>(std::make_shared<RobotModel>(advplan::test::load_panda(urdf)), settings);
      world->add_obstacle("shelf", Shape::box(0.3, 0.6, 0.3), at(0.55, 0, 0.5));
      world->add_obstacle("wall", Shape::box(0.05, 1.2, 1.0), at(-0.45, 0, 0.5));
      world->add_obstacle("ball", Shape::sphere(0.12), at(0.3, 0.4, 0.6));
      Eigen::Isometry3d turned = at(0.2, -0.45, 0.35);  // off the axes: the box tests in its own frame
      turned.rotate(Eigen::AngleAxisd(0.6, Eigen::Vector3d(1, -1, 2).normalized()));
      world->add_obstacle("turned box", Shape::box(0.25, 0.1, 0.3), turned);
    }
    SCOPED_TRACE(urdf);
    expect_culling_agrees(*worlds[0], *worlds[1], std::string(urdf) == "panda.urdf" ? 150 : 600);
  }
}

// A robot with every kind of joint the batch culls' kinematics distinguish — about a tilted axis,
// about a coordinate axis with a turned origin, sliding, continuous, one held outside the chain,
// one fixed, one whose origin is a quarter turn (5e-10 off, which the culls store as the
// exact signed permutation, with that in their margin) — and spheres, cylinders and a box, among
// obstacles, its base `base` from the origin.
namespace {
std::unique_ptr<CollisionWorld> every_kind_of_joint(bool bounding_volumes, const Eigen::Vector3d& base) {
  const std::string urdf = R"(<robot name="kinds">
    <link name="world"/>
    <link name="base"/>
    <link name="a"><collision><geometry><cylinder radius="0.05" length="0.4"/></geometry></collision>
                   <collision><origin xyz="0 0 0.25"/><geometry><sphere radius="0.06"/></geometry></collision></link>
    <link name="b"><collision><origin xyz="0.15 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.04" length="0.3"/></geometry></collision></link>
    <link name="c"><collision><geometry><box size="0.1 0.2 0.05"/></geometry></collision></link>
    <link name="d"><collision><origin xyz="0 0.1 0"/><geometry><cylinder radius="0.03" length="0.2"/></geometry></collision>
                   <collision><origin xyz="0 0.2 0"/><geometry><sphere radius="0.04"/></geometry></collision></link>
    <link name="e"><collision><geometry><sphere radius="0.05"/></geometry></collision></link>
    <link name="f"><collision><origin xyz="0.05 0 0"/><geometry><sphere radius="0.03"/></geometry></collision></link>
    <link name="side"><collision><geometry><sphere radius="0.04"/></geometry></collision></link>
    <joint name="mount" type="fixed"><parent link="world"/><child link="base"/><origin xyz="BASE"/></joint>
    <joint name="tilted" type="revolute"><parent link="base"/><child link="a"/><origin xyz="0 0 0.1"/>
      <axis xyz="0.6 0 0.8"/><limit lower="-2.5" upper="2.5" effort="1" velocity="1"/></joint>
    <joint name="turned" type="revolute"><parent link="a"/><child link="b"/><origin xyz="0 0 0.3" rpy="0.3 -0.4 1.1"/>
      <axis xyz="0 -1 0"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
    <joint name="slide" type="prismatic"><parent link="b"/><child link="c"/><origin xyz="0.3 0 0"/>
      <axis xyz="1 0 0"/><limit lower="-0.1" upper="0.2" effort="1" velocity="1"/></joint>
    <joint name="spin" type="continuous"><parent link="c"/><child link="d"/><origin xyz="0.05 0 0" rpy="0 0 0.5"/>
      <axis xyz="0 0 1"/></joint>
    <joint name="wrist" type="revolute"><parent link="d"/><child link="e"/><origin xyz="0 0.3 0" rpy="0 0 1.5707963272948966"/>
      <axis xyz="1 0 0"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
    <joint name="tip" type="fixed"><parent link="e"/><child link="f"/><origin xyz="0.05 0 0" rpy="0.2 0 0"/></joint>
    <joint name="held" type="revolute"><parent link="a"/><child link="side"/><origin xyz="0.1 0 0.1"/>
      <axis xyz="0 0 1"/><limit lower="0.3" upper="0.9" effort="1" velocity="1"/></joint>
  </robot>)";
  std::ostringstream xyz;
  xyz.precision(17);
  xyz << base.x() << ' ' << base.y() << ' ' << base.z();
  RobotLoadOptions options;
  options.tip_link = "f";
  CollisionSettings settings;
  settings.bounding_volumes = bounding_volumes;
  auto world = std::make_unique<CollisionWorld>(
      std::make_shared<RobotModel>(RobotModel::from_urdf_string(std::regex_replace(urdf, std::regex("BASE"), xyz.str()), options)),
      settings);
  Eigen::Isometry3d turned = at(base.x() + 0.35, base.y() + 0.2, base.z() + 0.45);
  turned.rotate(Eigen::AngleAxisd(0.8, Eigen::Vector3d(1, 2, -1).normalized()));
  world->add_obstacle("box", Shape::box(0.2, 0.1, 0.3), turned);
  world->add_obstacle("ball", Shape::sphere(0.08), at(base.x() - 0.3, base.y() + 0.1, base.z() + 0.5));
  world->add_obstacle("post", Shape::cylinder(0.03, 0.6), at(base.x() + 0.1, base.y() - 0.35, base.z() + 0.3));
  return world;
}
}  // namespace

TEST(BatchCulls, EveryKindOfJointAgreesWithFcl) {
  const auto culled = every_kind_of_joint(true, Eigen::Vector3d::Zero());
  ASSERT_EQ(culled->robot().dof(), 5);
  ASSERT_FALSE(culled->self_collision_link_pairs().empty());
  expect_culling_agrees(*culled, *every_kind_of_joint(false, Eigen::Vector3d::Zero()), 1500);
}

// Far from the origin the float lanes' coordinates round to tenths of a millimetre: the culls'
// margins grow with the scene (batch_cull::float_margin), so they still agree with FCL (with the
// margins of a scene at the origin they do not).
TEST(BatchCulls, FarFromTheOriginAgreesWithFcl) {
  const Eigen::Vector3d far(1500, -800, 300);
  expect_culling_agrees(*every_kind_of_joint(true, far), *every_kind_of_joint(false, far), 1500);
}

// The batch culls earn their place: on the Panda's primitive description among boxes, random
// states are mostly settled by them alone, by every variant: the free ones proven free, the
// colliding ones proven in collision. (A kernel that proved nothing would pass every agreement test
// above; this one would not.)
TEST(BatchCulls, SettleMostStatesOfThePrimitivePanda) {
  CollisionWorld world(std::make_shared<RobotModel>(advplan::test::load_panda("panda_collision.urdf")));
  world.add_obstacle("shelf", Shape::box(0.3, 0.6, 0.3), at(0.55, 0, 0.5));
  world.add_obstacle("wall", Shape::box(0.05, 1.2, 1.0), at(-0.45, 0, 0.5));
  world.add_obstacle("ball", Shape::sphere(0.12), at(0.3, 0.4, 0.6));
  const Eigen::MatrixXd Q = random_configs(world.robot(), 2000, 5);
  std::vector<char> valid(Q.rows());
  world.is_valid_batch(Q, reinterpret_cast<bool*>(valid.data()));
  // Robot–obstacle contacts only: the culls prove no self-collision.
  CollisionSettings no_self;
  no_self.self_collision = false;
  CollisionWorld obstacles_only(world.robot_ptr(), no_self);
  for (const auto& name : world.obstacle_names()) obstacles_only.add_obstacle(name, world.obstacle_shape(name), world.obstacle_pose(name));
  const int free = static_cast<int>(std::count(valid.begin(), valid.end(), 1));
  ASSERT_GT(free, 200);
  for (const std::string& kernel : CollisionWorld::available_batch_kernels()) {
    world.use_batch_kernel(kernel);
    std::vector<char> proven(Q.rows()), colliding(Q.rows());
    world.proven_free_batch(Q, reinterpret_cast<bool*>(proven.data()));
    world.proven_colliding_batch(Q, reinterpret_cast<bool*>(colliding.data()));
    int proven_free = 0, hitting = 0, proven_hitting = 0;
    for (Eigen::Index i = 0; i < Q.rows(); ++i) {
      proven_free += valid[i] && proven[i];
      if (!obstacles_only.is_valid(Q.row(i).transpose())) {
        ++hitting;
        proven_hitting += colliding[i];
      }
    }
    ASSERT_GT(hitting, 200);
    EXPECT_GT(proven_free, 0.95 * free) << kernel;
    EXPECT_GT(proven_hitting, 0.8 * hitting) << kernel;
  }
}

// Joint positions beyond the batch culls' exact sine reduction (a URDF with absurd limits) are left
// to the one-state check: never proven free, still answered.
TEST(BatchCulls, HugeJointPositionsAreLeftToTheOneStateCheck) {
  const std::string urdf = R"(<robot name="wide">
    <link name="base"/>
    <link name="arm"><collision><origin xyz="0.3 0 0"/><geometry><sphere radius="0.05"/></geometry></collision></link>
    <joint name="j" type="revolute"><parent link="base"/><child link="arm"/>
      <axis xyz="0 0 1"/><limit lower="-1e7" upper="1e7" effort="1" velocity="1"/></joint>
  </robot>)";
  CollisionWorld world(std::make_shared<RobotModel>(RobotModel::from_urdf_string(urdf)));
  world.add_obstacle("far", Shape::sphere(0.1), at(5, 0, 0));
  Eigen::MatrixXd Q(2, 1);
  Q << 0.5, 5e6;
  for (const std::string& kernel : CollisionWorld::available_batch_kernels()) {
    world.use_batch_kernel(kernel);
    bool proven[2], valid[2];
    world.proven_free_batch(Q, proven);
    world.is_valid_batch(Q, valid);
    EXPECT_TRUE(proven[0]) << kernel;
    EXPECT_FALSE(proven[1]) << kernel;
    EXPECT_TRUE(valid[0] && valid[1]) << kernel;
  }
}

TEST(BatchCulls, BadInputsAndUnknownKernelsAreRefused) {
  CollisionWorld world(std::make_shared<RobotModel>(advplan::test::load_human_arm()));
  const auto names = CollisionWorld::available_batch_kernels();
  ASSERT_FALSE(names.empty());
  try {
    world.use_batch_kernel("v9");
    FAIL() << "v9 accepted";
  } catch (const std::invalid_argument& error) {
    EXPECT_NE(std::string(error.what()).find("no batch kernel 'v9'"), std::string::npos) << error.what();
    EXPECT_NE(std::string(error.what()).find(names[0]), std::string::npos) << error.what();
  }
  std::vector<char> out(3);
  Eigen::MatrixXd Q = Eigen::MatrixXd::Zero(3, 7);
  EXPECT_THROW(world.proven_free_batch(Eigen::MatrixXd::Zero(3, 6), reinterpret_cast<bool*>(out.data())), std::invalid_argument);
  Q(1, 2) = std::nan("");
  EXPECT_THROW(world.proven_free_batch(Q, reinterpret_cast<bool*>(out.data())), std::invalid_argument);
  Q(1, 2) = 0;
  Q(2, 0) = 100;  // outside the limits
  for (const auto verdict : {&CollisionWorld::proven_free_batch, &CollisionWorld::proven_colliding_batch}) {
    try {
      (world.*verdict)(Q, reinterpret_cast<bool*>(out.data()));
      FAIL() << "a state outside the limits accepted";
    } catch (const std::invalid_argument& error) {
      EXPECT_NE(std::string(error.what()).find("row 2"), std::string::npos) << error.what();
    }
  }
}
