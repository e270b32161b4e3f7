#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <random>

#include "advplan/motion/motion_encoder.hpp"
#include "test_support.hpp"

namespace {

using namespace advplan;

// The planner's r of a prefix (encode_prefix: from cached node key points, with what is drawn inside
// each edge memoised) must be the encoder's r of the same path (what the training data went
// through), to the bit: on first sight of the edges and from the memo, with edges drawn from either
// end, short edges (one piece) among long ones, and float as well as double output.
TEST(MotionEncoder, PrefixEncodingIsTheEncodersToTheBit) {
  const auto arm = std::make_shared<RobotModel>(advplan::test::load_human_arm());
  const MotionEncoder encoder(arm, {"shoulder", "elbow", "hand"}, 30, MotionEncoder::Normalisation::None, 0.15);
  const int dof = arm->dof(), width = encoder.samples() * encoder.width();
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> unit(0, 1);
  PrefixScratch scratch;
  for (int trial = 0; trial < 40; ++trial) {
    const int n = 2 + trial % 7;
    RowMatrixXd path(n, dof);
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < dof; ++j) {
        const double lo = arm->lower_limits()[j], hi = arm->upper_limits()[j];
        // Every third state a small step from the one before (an edge of one piece).
        path(i, j) = (i > 0 && i % 3 == 0) ? std::clamp(path(i - 1, j) + 0.01 * (unit(rng) - 0.5), lo, hi) : lo + unit(rng) * (hi - lo);
      }
    }
    for (const bool reversed : {false, true}) {  // the same edges, drawn the other way round
      const RowMatrixXd states = reversed ? RowMatrixXd(path.colwise().reverse()) : path;
      const RowMatrixXd expected = encoder.encode(states);
      const RowMatrixXd nodes = encoder.key_points(states);
      for (int pass = 0; pass < 2; ++pass) {  // the second from the memo
        std::vector<double> got(width);
        std::vector<float> got_float(width);
        encoder.encode_prefix(states.data(), nodes.data(), n, got.data(), scratch);
        encoder.encode_prefix(states.data(), nodes.data(), n, got_float.data(), scratch);
        for (int k = 0; k < width; ++k) {
          ASSERT_EQ(got[k], expected.data()[k]) << "trial " << trial << (reversed ? ", reversed" : "") << ", pass " << pass << ", value " << k;
          ASSERT_EQ(got_float[k], static_cast<float>(expected.data()[k])) << "trial " << trial << ", float, value " << k;
        }
      }
    }
  }
  EXPECT_GT(scratch.bytes(), 0u);  // the memo holds the drawn edges
}

// Consecutive prefixes share their leading nodes (a planner's candidates: one tree path plus an
// edge, siblings, a parent and its child), and encode_prefix keeps the rows of what they share:
// each must still be the encoder's r of its own path, to the bit — prefixes that grow, shrink,
// repeat, diverge at the root or one node before the end, with two encoders taking turns on the
// same thread (each must use its own rows, never the other's).
TEST(MotionEncoder, PrefixesSharingNodesAreEachTheEncodersToTheBit) {
  const auto arm = std::make_shared<RobotModel>(advplan::test::load_human_arm());
  const MotionEncoder drawn(arm, {"shoulder", "elbow", "hand"}, 30, MotionEncoder::Normalisation::None, 0.15);
  const MotionEncoder other(arm, {"shoulder", "elbow", "hand"}, 20, MotionEncoder::Normalisation::MeanDirection, 0.3);
  // The same as `drawn`, seeing a goal too: the same edges, other directions (its memo entries its own).
  const auto towards = drawn.with_goal(Eigen::Vector3d(0.4, -0.2, 0.3));
  const int dof = arm->dof();
  std::mt19937_64 rng(12);
  std::uniform_real_distribution<double> unit(0, 1);
  // A random tree: node 0 the root, each later node under an earlier one, a long or a short step away.
  const int nodes = 60;
  RowMatrixXd state(nodes, dof);
  std::vector<int> parent(nodes, -1);
  for (int i = 0; i < nodes; ++i) {
    if (i > 0) parent[i] = static_cast<int>(rng() % static_cast<unsigned>(i));
    for (int j = 0; j < dof; ++j) {
      const double lo = arm->lower_limits()[j], hi = arm->upper_limits()[j];
      state(i, j) = (i > 0 && i % 4 == 0) ? std::clamp(state(parent[i], j) + 0.01 * (unit(rng) - 0.5), lo, hi) : lo + unit(rng) * (hi - lo);
    }
  }
  PrefixScratch scratch;  // one for both encoders, as a planner's cost workspace would hold
  for (int trial = 0; trial < 300; ++trial) {
    const MotionEncoder& encoder = trial % 5 == 4 ? other : trial % 5 == 2 ? *towards : drawn;
    // The path to a node (60 nodes, 300 trials: many share all or part of one), every other one a state longer.
    const int node = static_cast<int>(rng() % nodes);
    std::vector<int> chain;
    for (int n = node; n >= 0; n = parent[n]) chain.insert(chain.begin(), n);
    RowMatrixXd path(static_cast<Eigen::Index>(chain.size()) + (trial % 2), dof);
    for (std::size_t i = 0; i < chain.size(); ++i) path.row(static_cast<Eigen::Index>(i)) = state.row(chain[i]);
    if (trial % 2) {
      for (int j = 0; j < dof; ++j) path(path.rows() - 1, j) = arm->lower_limits()[j] + unit(rng) * (arm->upper_limits()[j] - arm->lower_limits()[j]);
    }
    if (path.rows() < 2) continue;
    const RowMatrixXd expected = encoder.encode(path);
    const RowMatrixXd points = encoder.key_points(path);
    std::vector<double> got(static_cast<std::size_t>(expected.size()));
    encoder.encode_prefix(path.data(), points.data(), static_cast<int>(path.rows()), got.data(), scratch);
    for (Eigen::Index k = 0; k < expected.size(); ++k) {
      ASSERT_EQ(got[static_cast<std::size_t>(k)], expected.data()[k]) << "trial " << trial << " (" << path.rows() << " states), value " << k;
    }
  }
}

TEST(MotionEncoder, AGoalIsOneMoreKeyPointAtEveryState) {
  const auto arm = std::make_shared<RobotModel>(advplan::test::load_human_arm());
  const MotionEncoder plain(arm, {"shoulder", "elbow", "hand"}, 30, MotionEncoder::Normalisation::None, 0.15);
  const Eigen::Vector3d goal(0.4, -0.2, 0.3);
  const auto towards = plain.with_goal(goal);
  EXPECT_EQ(towards->width(), plain.width() + 3);
  EXPECT_EQ(towards->key_links(), (std::vector<std::string>{"shoulder", "elbow", "hand", "goal"}));
  RowMatrixXd path(3, 7);
  path << 0, 0, 0, 0, 0, 0, 0, 0.4, 0.6, -0.2, 0.9, 0, 0, 0, 0.8, 1.2, 0.1, 1.2, 0, 0, 0;
  const RowMatrixXd drawn = plain.drawn(path);
  const RowMatrixXd points = plain.key_points(drawn);
  RowMatrixXd with_goal(points.rows(), points.cols() + 3);
  with_goal << points, goal.transpose().replicate(points.rows(), 1);
  EXPECT_EQ(towards->key_points(drawn), with_goal);
  // r is the key-point encoder's of the points with the goal appended; the last segment's direction
  // at the last sample is the unit vector from the hand to the goal.
  const MotionEncoder four(4, 30);
  const RowMatrixXd r = towards->encode(path);
  EXPECT_EQ(r, four.encode_key_points(with_goal));
  const Eigen::Vector3d hand = points.row(points.rows() - 1).segment<3>(6).transpose();
  EXPECT_TRUE(r.row(29).segment<3>(6).transpose().isApprox((goal - hand).normalized(), 1e-12));
  EXPECT_THROW(towards->with_goal(goal), std::invalid_argument);
  EXPECT_THROW(plain.with_goal(Eigen::Vector3d(0, NAN, 0)), std::invalid_argument);
  EXPECT_THROW(MotionEncoder(3, 30).with_goal(goal), std::invalid_argument);
}

}  // namespace
