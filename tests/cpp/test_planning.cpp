#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <limits>
#include <random>

#include <cmath>

#include "advplan/planning/cost.hpp"
#include "planning/nearest_neighbors.hpp"
#include "test_support.hpp"

using advplan::detail::NearestNeighbors;

namespace sk = advplan::scan_kernels;

/// `blocks` blocks of random 7-D nodes in the scan's layout, and a random query.
struct RandomBlocks {
  static constexpr int dof = 7;
  std::vector<double> data, query;
  RandomBlocks(std::size_t blocks, std::uint64_t seed) : data(blocks * dof * sk::kLanes), query(dof) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(-3, 3);
    for (auto& x : data) x = u(rng);
    for (auto& x : query) x = u(rng);
  }
};

// Every scan kernel the CPU runs gives the squared distances of a plain loop, to the bit (so a seeded
// plan does not depend on the CPU); an unknown name is refused.
TEST(ScanKernels, EveryVariantGivesThePlainLoopsBits) {
  const int dof = RandomBlocks::dof;
  const std::size_t blocks = 37;
  auto [data, query] = RandomBlocks(blocks, 5);
  int count = 0;
  const char* const* names = sk::available(&count);
  ASSERT_GT(count, 0);
  // Every compiled variant the CPU runs is offered, and each is run below (v3 and v2 are compiled).
  EXPECT_EQ(std::vector<std::string>(names, names + count), advplan::test::expected_kernels({"v3", "v2"}));
  EXPECT_EQ(sk::fastest(), sk::find(names[0]));
  EXPECT_EQ(sk::find("v9"), nullptr);
  for (int v = 0; v < count; ++v) {
    std::vector<double> squared(blocks * sk::kLanes);
    sk::find(names[v])(data.data(), blocks, dof, query.data(), squared.data());
    for (std::size_t b = 0; b < blocks; ++b) {
      for (int lane = 0; lane < sk::kLanes; ++lane) {
        double expected = 0;
        for (int d = 0; d < dof; ++d) {
          const double delta = data[(b * dof + d) * sk::kLanes + lane] - query[d];
          expected += delta * delta;
        }
        ASSERT_EQ(squared[b * sk::kLanes + lane], expected) << names[v] << ", block " << b << ", lane " << lane;
      }
    }
  }
}

// Every variant's radius kernel keeps the nodes of the plain loops — those whose squared distance
// (the bits above) is below the limit, in index order, with those distances; limits on nodes' own
// distances try lanes on both sides of each, and an infinite one every lane but the unused.
TEST(ScanKernels, EveryVariantKeepsThePlainLoopsNodesWithinARadius) {
  const int dof = RandomBlocks::dof;
  const std::size_t blocks = 41;
  auto [data, query] = RandomBlocks(blocks, 6);
  const std::size_t nodes = blocks * sk::kLanes - 3;  // the last block's last lanes unused (+∞), as the planner leaves them
  for (int d = 0; d < dof; ++d) {
    for (std::size_t node = nodes; node < blocks * sk::kLanes; ++node) {
      data[((node / sk::kLanes) * dof + d) * sk::kLanes + node % sk::kLanes] = std::numeric_limits<double>::infinity();
    }
  }
  const auto squared_of = [&](std::size_t node) {
    double sum = 0;
    for (int d = 0; d < dof; ++d) {
      const double delta = data[((node / sk::kLanes) * dof + d) * sk::kLanes + node % sk::kLanes] - query[d];
      sum += delta * delta;
    }
    return sum;
  };
  int count = 0;
  const char* const* names = sk::available(&count);
  ASSERT_EQ(sk::fastest_within(), sk::find_within(names[0]));
  EXPECT_EQ(sk::find_within("v9"), nullptr);
  for (double limit : {squared_of(3), std::nextafter(squared_of(77), 1e9), squared_of(200), 0.0,
                       std::numeric_limits<double>::infinity()}) {
    std::vector<std::size_t> expected;
    for (std::size_t node = 0; node < nodes; ++node) {
      if (squared_of(node) < limit) expected.push_back(node);
    }
    for (int v = 0; v < count; ++v) {
      std::vector<std::uint32_t> index(blocks * sk::kLanes);
      std::vector<double> squared(blocks * sk::kLanes);
      const std::size_t found = sk::find_within(names[v])(data.data(), blocks, dof, query.data(), limit, index.data(), squared.data());
      ASSERT_EQ(found, expected.size()) << names[v] << ", limit " << limit;
      for (std::size_t j = 0; j < found; ++j) {
        ASSERT_EQ(index[j], expected[j]) << names[v] << ", limit " << limit;
        ASSERT_EQ(squared[j], squared_of(expected[j])) << names[v] << ", limit " << limit;
      }
    }
  }
}

// The scan and the k-d tree must give the same answers: grown past kScanNearest (and through the
// tree's rebuilds, so that answers mix what it holds with the tail the scan adds), with radii that
// return a few nodes (k-d tree) and a large share of them (scan). Each answer's squared distances
// are the ones a joint-distance edge cost sums (Σᵢ (bᵢ − aᵢ)², in index order), to the bit.
TEST(NearestNeighbors, MatchesBruteForceWhileGrowing) {
  const int dof = 7;
  std::vector<double> states;
  NearestNeighbors nn(states, dof);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-3, 3);
  std::vector<std::size_t> found;
  const std::size_t last = 4 * NearestNeighbors::kScanNearest;
  for (std::size_t n = 0; n < last; ++n) {
    for (int i = 0; i < dof; ++i) states.push_back(u(rng));
    nn.add(n);
    if (n % 97 != 0 && n + 1 != last) continue;
    std::vector<double> query(dof);
    for (auto& x : query) x = u(rng);
    std::vector<std::pair<double, std::size_t>> brute;
    for (std::size_t m = 0; m <= n; ++m) {
      double d = 0;
      for (int i = 0; i < dof; ++i) d += (states[m * dof + i] - query[i]) * (states[m * dof + i] - query[i]);
      brute.emplace_back(d, m);
    }
    std::sort(brute.begin(), brute.end());
    ASSERT_EQ(nn.nearest(query.data()), brute[0].second) << "n = " << n;
    const advplan::JointPathLength length(dof);
    const auto expect_distances = [&](const char* query_kind) {
      ASSERT_EQ(nn.squared_distances().size(), found.size()) << query_kind;
      for (std::size_t j = 0; j < found.size(); ++j) {
        ASSERT_EQ(std::sqrt(nn.squared_distances()[j]), length.edge_cost(states.data() + found[j] * dof, nullptr, query.data(), nullptr))
            << query_kind << ", n = " << n << ", j = " << j;
      }
    };
    for (std::size_t k : {std::size_t{10}, (n + 1) / 3}) {  // a few (k-d tree), a third (scan)
      k = std::max<std::size_t>(1, std::min(k, n + 1));
      nn.k_nearest(query.data(), k, found);
      ASSERT_EQ(found.size(), k);
      for (std::size_t j = 0; j < k; ++j) ASSERT_EQ(found[j], brute[j].second) << "n = " << n << ", k = " << k << ", j = " << j;
      expect_distances("k_nearest");
      // Twice each, so that the radius queries also run on the structure the previous one chose.
      for (int repeat = 0; repeat < 2; ++repeat) {
        const double radius = std::sqrt(brute[k - 1].first) + 1e-9;
        nn.within_radius(query.data(), radius, found);
        std::vector<std::size_t> expected;
        for (std::size_t j = 0; j < k; ++j) expected.push_back(brute[j].second);
        std::sort(expected.begin(), expected.end());
        ASSERT_EQ(found, expected) << "n = " << n << ", k = " << k << " (index order)";
        expect_distances("within_radius");
        const std::size_t cap = std::max<std::size_t>(1, k / 2);
        nn.nearest_within_radius(query.data(), radius, cap, found);
        ASSERT_EQ(found.size(), cap);
        for (std::size_t j = 0; j < cap; ++j) ASSERT_EQ(found[j], brute[j].second) << "n = " << n << ", cap = " << cap;
        expect_distances("nearest_within_radius");
      }
    }
  }
}

// The k-d tree on its own, where a tree is easy to get wrong: nodes repeated exactly (no spread to
// split on), nodes on a line (one dimension with any spread), clusters far apart; answers compared
// by their squared distances (repeated nodes tie, and the tree may return either).
TEST(KdTree, MatchesBruteForceOnRepeatedAndDegenerateNodes) {
  const int dof = 7;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-3, 3);
  std::vector<double> states;
  for (int n = 0; n < 700; ++n) {
    const int kind = n % 3;
    for (int i = 0; i < dof; ++i) {
      if (kind == 0) states.push_back(0.25);                                  // one node, repeated
      else if (kind == 1) states.push_back(i == 2 ? u(rng) : -1.0);           // a line along dimension 2
      else states.push_back((n % 2 ? 40.0 : -40.0) + 0.01 * u(rng));        // two tight clusters
    }
  }
  const std::size_t count = states.size() / dof;
  advplan::detail::KdTree tree;
  tree.build(states, dof, count);
  ASSERT_EQ(tree.size(), count);
  for (int q = 0; q < 300; ++q) {
    std::vector<double> query(dof);
    for (auto& x : query) x = q % 4 == 0 ? 0.25 : u(rng) * (q % 2 ? 15.0 : 1.0);
    std::vector<double> brute;
    for (std::size_t m = 0; m < count; ++m) {
      double d = 0;
      for (int i = 0; i < dof; ++i) d += (states[m * dof + i] - query[i]) * (states[m * dof + i] - query[i]);
      brute.push_back(d);
    }
    std::vector<double> sorted = brute;
    std::sort(sorted.begin(), sorted.end());
    double best = std::numeric_limits<double>::infinity();
    std::size_t found = count;
    tree.nearest(query.data(), best, found);
    ASSERT_LT(found, count);
    ASSERT_EQ(best, sorted[0]) << "query " << q;
    ASSERT_EQ(brute[found], best) << "query " << q;
    const std::size_t k = 1 + static_cast<std::size_t>(q) % 50;
    std::vector<advplan::detail::KdTree::Match> matches;
    tree.k_nearest(query.data(), k, matches);
    ASSERT_EQ(matches.size(), k);
    std::sort(matches.begin(), matches.end());
    for (std::size_t j = 0; j < k; ++j) ASSERT_EQ(matches[j].first, sorted[j]) << "query " << q << ", k = " << k;
    const double limit = sorted[k - 1];  // strictly within: the nodes closer than the k-th
    matches.clear();
    tree.within(query.data(), limit, matches);
    const auto expected = static_cast<std::size_t>(std::lower_bound(sorted.begin(), sorted.end(), limit) - sorted.begin());
    ASSERT_EQ(matches.size(), expected) << "query " << q;
    for (const auto& [squared, node] : matches) ASSERT_EQ(squared, brute[node]);
  }
}

#include "advplan/collision/collision_world.hpp"
#include "advplan/planning/ompl_baseline.hpp"
#include "advplan/planning/rrt_star.hpp"

namespace {

using namespace advplan;

/// Σ‖Δs‖ of prefix i of the batch.
double prefix_length(const PrefixBatch& batch, int i) {
  const auto states = batch.states(i);
  double length = 0;
  for (Eigen::Index j = 1; j < states.rows(); ++j) length += (states.row(j) - states.row(j - 1)).norm();
  return length;
}

/// (Σ‖Δs‖)²: a prefix's increment depends on the length before it, so it is not edge-additive.
class SquaredLength final : public Cost {
 public:
  std::string name() const override { return "squared_length"; }
  int dof() const override { return 2; }  // the disk world's
  void evaluate(const PrefixBatch& batch, double* out) const override {
    for (int i = 0; i < batch.size(); ++i) out[i] = prefix_length(batch, i) * prefix_length(batch, i);
  }
};

/// Length + a path-dependent term ≥ 0 (0.3 (1 + sin 3n) for n states: a deeper node may cost more
/// or less than its parent, as under a discriminator) that, like a network's float rounding,
/// comes out different (here by 0.2) when a prefix is scored alone in its batch. With `bounded`, it
/// declares its length bound (1), so that the planner scores only the neighbours the bound lets win.
class LengthPlusLonePrefixQuirk final : public Cost {
 public:
  explicit LengthPlusLonePrefixQuirk(bool bounded) : bounded_(bounded) {}
  std::string name() const override { return "length_plus_quirk"; }
  int dof() const override { return 2; }  // the disk world's
  void evaluate(const PrefixBatch& batch, double* out) const override {
    for (int i = 0; i < batch.size(); ++i) {
      out[i] = prefix_length(batch, i) + 0.3 * (1 + std::sin(3.0 * static_cast<double>(batch.length(i)))) +
               (batch.size() == 1 ? 0.2 : 0.0);
    }
  }
  double length_lower_bound() const override { return bounded_ ? 1.0 : 0.0; }
  bool is_non_negative() const override { return true; }

 private:
  bool bounded_;
};

/// Path length that says neither that its edges are symmetric nor that they are the joint distance:
/// the planner prices every edge itself, both ways.
class UnsymmetricLength final : public Cost {
 public:
  std::string name() const override { return "unsymmetric_length"; }
  int dof() const override { return 2; }  // the disk world's
  bool is_additive() const override { return true; }
  double edge_cost(const double* a, const double* fa, const double* b, const double* fb) const override {
    return length_.edge_cost(a, fa, b, fb);
  }
  double length_lower_bound() const override { return 1.0; }
  bool is_non_negative() const override { return true; }

 private:
  JointPathLength length_{2};
};

std::shared_ptr<const CollisionWorld> disk_world() {
  const char* urdf = R"(<robot name="disk"><link name="plane"/><link name="sx"/>
    <link name="disk"><collision><geometry><cylinder radius="0.2" length="0.1"/></geometry></collision></link>
    <joint name="x" type="prismatic"><parent link="plane"/><child link="sx"/><axis xyz="1 0 0"/>
      <limit lower="0" upper="10" effort="1" velocity="1"/></joint>
    <joint name="y" type="prismatic"><parent link="sx"/><child link="disk"/><axis xyz="0 1 0"/>
      <limit lower="0" upper="10" effort="1" velocity="1"/></joint></robot>)";
  auto robot = std::make_shared<RobotModel>(RobotModel::from_urdf_string(urdf, {}));
  auto world = std::make_shared<CollisionWorld>(robot);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() << 5, 5, 0;
  world->add_obstacle("pillar", Shape::cylinder(1.5, 0.1), T);
  return world;
}

PlanningProblem disk_problem(std::shared_ptr<const Cost> cost) {
  PlanningProblem problem;
  problem.world = disk_world();
  problem.start = Eigen::Vector2d(1, 1);
  problem.goals = RowMatrixXd(1, 2);
  problem.goals << 9, 9;
  problem.cost = std::move(cost);
  return problem;
}

/// The disk problem's planner: enough iterations to solve it and rewire a lot.
RrtStarSettings disk_settings() {
  RrtStarSettings settings;
  settings.max_iterations = 1500;
  settings.range = 1.0;
  settings.resolution = 0.05;
  return settings;
}

/// Starts at the start, ends within the goal tolerance, every edge collision free at the resolution.
void expect_valid_path(const PlanningProblem& problem, const PlanResult& result) {
  EXPECT_EQ(result.path.row(0), problem.start.transpose());
  EXPECT_LE((result.path.row(result.path.rows() - 1) - problem.goals.row(0)).norm(), problem.goal_tolerance);
  for (Eigen::Index i = 1; i < result.path.rows(); ++i) {
    EXPECT_TRUE(problem.world->is_motion_valid(result.path.row(i - 1).transpose(), result.path.row(i).transpose(), 0.05));
  }
}

}  // namespace

TEST(RrtStar, PathDependentCostIsExactAfterRewiring) {
  auto cost = std::make_shared<SquaredLength>();
  const PlanningProblem problem = disk_problem(cost);
  RrtStarSettings settings = disk_settings();
  settings.seed = 4;
  const PlanResult result = RrtStar(settings).solve(problem);
  ASSERT_EQ(result.status, PlanStatus::Exact);
  EXPECT_GT(result.stats.rewires, 0);
  EXPECT_GT(result.stats.cost_recomputations, 0);
  EXPECT_NEAR(result.cost, cost->evaluate_path(result.path), 1e-9 * result.cost);
  for (std::size_t i = 1; i < result.cost_history.size(); ++i) {
    EXPECT_LE(result.cost_history[i].cost, result.cost_history[i - 1].cost);
  }
  expect_valid_path(problem, result);
  const PlanResult again = RrtStar(settings).solve(problem);
  EXPECT_EQ(again.path, result.path);
  EXPECT_EQ(again.cost, result.cost);
}

TEST(RrtStar, AdditiveCostMatchesFreshEvaluationAndPlanManyIsThreadIndependent) {
  auto cost = std::make_shared<JointPathLength>(2);
  std::vector<PlanningProblem> problems;
  for (int i = 0; i < 5; ++i) {
    PlanningProblem problem = disk_problem(cost);
    problem.start = Eigen::Vector2d(1 + 0.3 * i, 1);
    problems.push_back(problem);
  }
  RrtStarSettings settings;
  settings.max_iterations = 800;
  settings.range = 1.0;
  settings.resolution = 0.05;
  const auto one = plan_many(problems, settings, 1);
  const auto four = plan_many(problems, settings, 4);
  for (std::size_t i = 0; i < problems.size(); ++i) {
    ASSERT_EQ(one[i].status, PlanStatus::Exact);
    EXPECT_EQ(one[i].path, four[i].path);
    EXPECT_NEAR(one[i].cost, cost->evaluate_path(one[i].path), 1e-9);
  }
}

#include "planning/informed_set.hpp"

TEST(InformedSet, SamplesTheUnionOfEllipsoidsUniformlyWithinTheLimits) {
  // Two goals in 3-D; the bound leaves two overlapping ellipsoids of different size. Samples must lie
  // in the union and inside the limits, and a cell must get its share of the union's volume
  // (estimated by rejection from the box).
  const int dof = 3;
  Eigen::VectorXd start = Eigen::VectorXd::Zero(dof), lower = Eigen::VectorXd::Constant(dof, -3),
                  upper = Eigen::VectorXd::Constant(dof, 3);
  RowMatrixXd goals(2, dof);
  goals << 2, 0, 0, 0, 1.5, 0;
  const double bound = 3.0;
  detail::InformedSet set(start, goals, lower, upper);
  set.set_bound(bound);
  std::mt19937_64 rng(5);
  const auto uniform01 = [&] { return static_cast<double>(rng() >> 11) * 0x1.0p-53; };
  const auto in_union = [&](const Eigen::VectorXd& q) {
    return q.norm() + std::min((q - goals.row(0).transpose()).norm(), (q - goals.row(1).transpose()).norm()) <= bound;
  };
  const auto cell = [](const Eigen::VectorXd& q) { return q[0] > 1.0; };  // a region both ellipsoids cover in part
  Eigen::VectorXd q(dof);
  int sampled = 0, sampled_in_cell = 0;
  for (int i = 0; i < 40000; ++i) {
    ASSERT_TRUE(set.sample(uniform01, q, 64));
    ASSERT_TRUE(in_union(q)) << q.transpose();
    ASSERT_TRUE((q.array() >= lower.array()).all() && (q.array() <= upper.array()).all());
    ++sampled;
    sampled_in_cell += cell(q);
  }
  int in = 0, in_cell = 0;
  for (int i = 0; i < 400000; ++i) {
    for (int d = 0; d < dof; ++d) q[d] = -3 + 6 * uniform01();
    if (!in_union(q)) continue;
    ++in;
    in_cell += cell(q);
  }
  const double expected = static_cast<double>(in_cell) / in, got = static_cast<double>(sampled_in_cell) / sampled;
  EXPECT_NEAR(got, expected, 0.01) << "share of the union's samples in the cell";
  // A bound below every goal's distance leaves nothing to sample.
  set.set_bound(1.0);
  EXPECT_TRUE(set.empty());
}

TEST(RrtStar, InformedSamplingAndShortcutsKeepTheCostExact) {
  for (const bool path_dependent : {false, true}) {
    std::shared_ptr<const Cost> cost;
    if (path_dependent) {
      cost = std::make_shared<SquaredLength>();
    } else {
      cost = std::make_shared<JointPathLength>(2);
    }
    const PlanningProblem problem = disk_problem(cost);
    RrtStarSettings settings = disk_settings();
    settings.check_tree_every = 100;
    const PlanResult plain = RrtStar(settings).solve(problem);
    settings.shortcut_attempts = 200;
    const PlanResult shortened = RrtStar(settings).solve(problem);
    ASSERT_EQ(shortened.status, PlanStatus::Exact);
    // Informed sampling needs a length bound: path length has one (1), (Σ‖Δs‖)² has none.
    EXPECT_EQ(shortened.stats.informed_samples > 0, !path_dependent);
    EXPECT_GT(shortened.stats.shortcuts, 0);
    EXPECT_LT(shortened.cost, plain.cost);
    EXPECT_NEAR(shortened.cost, cost->evaluate_path(shortened.path), 1e-9 * shortened.cost);
    EXPECT_EQ(shortened.cost_history.back().cost, shortened.cost);
    expect_valid_path(problem, shortened);
  }
}

TEST(RrtStar, BoundedPrefixesPlanWhatScoringEveryPrefixPlans) {
  // A path-dependent cost with a length bound: the planner skips the neighbours whose bound cannot
  // win. The tree, and so the plan, must be the one scoring every neighbour gives — even for a cost
  // whose score of a prefix depends on whether it was batched (as a network's rounding does).
  RrtStarSettings settings = disk_settings();
  settings.informed_sampling = false;  // it needs the bound the reference lacks
  for (const auto rule : {NeighbourRule::ShrinkingRadius, NeighbourRule::KNearest}) for (const std::uint64_t seed : {1, 2, 3, 4}) {
    settings.neighbour_rule = rule;
    settings.seed = seed;
    const PlanResult full = RrtStar(settings).solve(disk_problem(std::make_shared<LengthPlusLonePrefixQuirk>(false)));
    const PlanResult fast = RrtStar(settings).solve(disk_problem(std::make_shared<LengthPlusLonePrefixQuirk>(true)));
    ASSERT_EQ(full.status, PlanStatus::Exact);
    EXPECT_EQ(fast.path, full.path) << to_string(rule) << ", seed " << seed;
    EXPECT_EQ(fast.cost, full.cost);
    EXPECT_EQ(fast.stats.rewires, full.stats.rewires);
    EXPECT_EQ(fast.stats.motion_checks, full.stats.motion_checks);
    EXPECT_LT(fast.stats.cost_evaluations, full.stats.cost_evaluations * 3 / 4) << to_string(rule);
  }
}

TEST(RrtStar, EdgesPricedFromTheSearchAndOnceGiveTheSamePlan) {
  // Path length says its edge is the joint distance (choose_parent takes it from the neighbour
  // search's squared distances) and costs the same both ways (rewiring reuses choose_parent's);
  // both hold to the bit, and the plan is the one pricing every edge itself, twice, gives.
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> uniform(-3, 3);
  const JointPathLength length(7);
  for (int i = 0; i < 1000; ++i) {
    double a[7], b[7];
    for (int j = 0; j < 7; ++j) a[j] = uniform(rng), b[j] = uniform(rng);
    ASSERT_EQ(length.edge_cost(a, nullptr, b, nullptr), length.edge_cost(b, nullptr, a, nullptr));
  }
  EXPECT_TRUE(JointPathLength(2).is_symmetric() && JointPathLength(2).is_joint_distance());
  EXPECT_FALSE(UnsymmetricLength().is_symmetric() || UnsymmetricLength().is_joint_distance());
  EXPECT_FALSE(WeightedSumCost({{1.0, std::make_shared<JointPathLength>(2)}, {1.0, std::make_shared<UnsymmetricLength>()}}).is_symmetric());
  RrtStarSettings settings = disk_settings();
  for (const auto rule : {NeighbourRule::ShrinkingRadius, NeighbourRule::KNearest}) {
    settings.neighbour_rule = rule;
    const PlanResult once = RrtStar(settings).solve(disk_problem(std::make_shared<JointPathLength>(2)));
    const PlanResult twice = RrtStar(settings).solve(disk_problem(std::make_shared<UnsymmetricLength>()));
    ASSERT_EQ(once.status, PlanStatus::Exact);
    EXPECT_EQ(once.path, twice.path) << to_string(rule);
    EXPECT_EQ(once.cost, twice.cost);
    EXPECT_EQ(once.stats.rewires, twice.stats.rewires);
    EXPECT_LT(once.stats.cost_evaluations, twice.stats.cost_evaluations * 3 / 4) << to_string(rule);
  }
}

TEST(RrtStar, GoalCostsChooseWhichGoalToReach) {
  // Two goals: (9, 9) beyond the pillar and (9, 1), nearer. A terminal cost on the near goal larger
  // than the detour to the far one must send the plan to the far one; the reported cost is the path's
  // plus its goal's terminal cost, with informed sampling and shortcuts on.
  auto cost = std::make_shared<JointPathLength>(2);
  PlanningProblem problem = disk_problem(cost);
  problem.goals = RowMatrixXd(2, 2);
  problem.goals << 9, 9, 9, 1;
  RrtStarSettings settings = disk_settings();
  settings.shortcut_attempts = 50;
  settings.check_tree_every = 100;
  const PlanResult free_choice = RrtStar(settings).solve(problem);
  ASSERT_EQ(free_choice.status, PlanStatus::Exact);
  EXPECT_EQ(free_choice.goal_index, 1);
  problem.goal_costs = Eigen::Vector2d(0.5, 20.0);
  const PlanResult weighed = RrtStar(settings).solve(problem);
  ASSERT_EQ(weighed.status, PlanStatus::Exact);
  EXPECT_EQ(weighed.goal_index, 0);
  EXPECT_NEAR(weighed.cost, cost->evaluate_path(weighed.path) + 0.5, 1e-9 * weighed.cost);
  EXPECT_LE((weighed.path.row(weighed.path.rows() - 1) - problem.goals.row(0)).norm(), problem.goal_tolerance);
  problem.goal_costs = Eigen::Vector3d(0, 0, 0);
  EXPECT_THROW(RrtStar(settings).solve(problem), std::invalid_argument);
  problem.goal_costs = Eigen::Vector2d(0, -1);
  EXPECT_THROW(RrtStar(settings).solve(problem), std::invalid_argument);
}

TEST(RrtStar, ACostOfAnotherDimensionOrRobotIsRefused) {
  // The 7-joint human arm planned with JointPathLength(3) summed three joints silently, and with
  // JointPathLength(12) read past every state's end; both planners now refuse either, naming the
  // sizes, and a cost that runs forward kinematics on another robot with as many joints.
  auto arm = std::make_shared<const RobotModel>(test::load_human_arm());
  auto world = std::make_shared<CollisionWorld>(arm);
  PlanningProblem problem;
  problem.world = world;
  problem.start = Eigen::VectorXd::Zero(7);
  problem.goals = RowMatrixXd::Constant(1, 7, 0.3);
  RrtStarSettings settings;
  settings.max_iterations = 50;
  auto message_of = [&](std::shared_ptr<const Cost> cost) {
    problem.cost = std::move(cost);
    try {
      RrtStar(settings).solve(problem);
    } catch (const std::invalid_argument& error) {
      try {
        solve_with_ompl(problem, settings, OmplPlanner::RRTstar);
      } catch (const std::invalid_argument& ompl_error) {
        EXPECT_EQ(std::string(error.what()), std::string(ompl_error.what()));
        return std::string(error.what());
      }
      ADD_FAILURE() << "the OMPL baseline accepted what RrtStar refused: " << error.what();
      return std::string(error.what());
    }
    return std::string();
  };
  for (int dof : {3, 12}) {
    const std::string message = message_of(std::make_shared<JointPathLength>(dof));
    EXPECT_NE(message.find("expected 7, got " + std::to_string(dof)), std::string::npos) << message;
  }
  auto hand = std::make_shared<CartesianPathLength>(arm, std::vector<std::string>{"hand"});
  EXPECT_THROW(WeightedSumCost({{1.0, std::make_shared<JointPathLength>(12)}, {0.5, hand}}), std::invalid_argument);
  EXPECT_EQ(message_of(std::make_shared<WeightedSumCost>(
                std::vector<std::pair<double, std::shared_ptr<const Cost>>>{{1.0, std::make_shared<JointPathLength>(7)}, {0.5, hand}})),
            "");
  auto iiwa = std::make_shared<const RobotModel>(test::load_iiwa());
  const std::string other = message_of(std::make_shared<CartesianPathLength>(iiwa, std::vector<std::string>{"lbr_iiwa_link_7"}));
  EXPECT_NE(other.find("robot '" + iiwa->name() + "'"), std::string::npos) << other;
  EXPECT_NE(other.find("the problem's robot is '" + arm->name() + "'"), std::string::npos) << other;
  const RowMatrixXd path = RowMatrixXd::Zero(2, 7);
  EXPECT_THROW(JointPathLength(12).evaluate_path(path), std::invalid_argument);
  EXPECT_THROW(JointPathLength(0), std::invalid_argument);
}

TEST(RrtStar, AStopConditionEndsTheSearchWithWhatItHas) {
  RrtStarSettings settings = disk_settings();
  settings.max_iterations = 1'000'000;
  settings.shortcut_attempts = 50;
  // Stops on its 400th poll: the disk problem is solved by then (it is, in about 100 iterations).
  std::atomic<int> polls{0};
  const StopCondition after_400 = [&] { return ++polls >= 400; };
  const PlanResult stopped = RrtStar(settings).solve(disk_problem(nullptr), after_400);
  EXPECT_TRUE(stopped.stopped);
  ASSERT_EQ(stopped.status, PlanStatus::Exact);
  EXPECT_EQ(stopped.stats.iterations, 399);
  EXPECT_EQ(stopped.stats.shortcuts, 0);  // a stopped search returns at once
  EXPECT_NEAR(stopped.cost, JointPathLength(2).evaluate_path(stopped.path), 1e-9 * stopped.cost);
  // Stopped before a solution: status Stopped, no path.
  const PlanResult at_once = RrtStar(settings).solve(disk_problem(nullptr), [] { return true; });
  EXPECT_EQ(at_once.status, PlanStatus::Stopped);
  EXPECT_TRUE(at_once.stopped && at_once.path.rows() == 0 && at_once.stats.iterations == 0);
  // plan_many: the first stop is heard by every thread; queries not yet started come back Stopped.
  std::vector<PlanningProblem> problems(8, disk_problem(nullptr));
  polls = 0;
  const auto results = plan_many(problems, settings, 2, 0, after_400);
  int never_started = 0;
  for (const PlanResult& result : results) {
    EXPECT_TRUE(result.stopped);
    never_started += result.stats.iterations == 0 && result.status == PlanStatus::Stopped;
  }
  EXPECT_GE(never_started, 6);
  // An unstopped search is not marked.
  settings.max_iterations = 300;
  EXPECT_FALSE(RrtStar(settings).solve(disk_problem(nullptr), [] { return false; }).stopped);
}
