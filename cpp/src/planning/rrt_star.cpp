#include "advplan/planning/rrt_star.hpp"

#include <algorithm>
#include <bit>
#include <cassert>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <functional>
#include <memory>
#include <numbers>
#include <numeric>
#include <random>
#include <stdexcept>
#include <string>

#include "planning/informed_set.hpp"
#include "planning/nearest_neighbors.hpp"

namespace advplan {

const char* to_string(PlanStatus status) {
  switch (status) {
    case PlanStatus::InvalidStart: return "invalid_start";
    case PlanStatus::InvalidGoal: return "invalid_goal";
    case PlanStatus::TimeLimit: return "time_limit";
    case PlanStatus::IterationLimit: return "iteration_limit";
    case PlanStatus::Approximate: return "approximate";
    case PlanStatus::Exact: return "exact";
    case PlanStatus::Stopped: return "stopped";
  }
  return "unknown";
}

const char* to_string(NeighbourRule rule) {
  switch (rule) {
    case NeighbourRule::KNearest: return "k_nearest";
    case NeighbourRule::ShrinkingRadius: return "shrinking_radius";
    case NeighbourRule::FixedRadius: return "fixed_radius";
  }
  return "unknown";
}

namespace {

using Clock = std::chrono::steady_clock;

/// Candidate parents whose motions choose_parent checks together, once the cheapest has failed: as
/// many as the batch culls have lanes, whose first call then holds each one's first state.
constexpr std::size_t kParentsChecked = 8;

double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

/// Adds the time of a scope to a counter.
class ScopedTimer {
 public:
  explicit ScopedTimer(double& total) : total_(total), start_(Clock::now()) {}
  ~ScopedTimer() { total_ += seconds_since(start_); }

 private:
  double& total_;
  Clock::time_point start_;
};

void validate(const RrtStarSettings& s) {
  auto fail = [](const std::string& message) { throw std::invalid_argument("RrtStarSettings: " + message); };
  if (s.max_iterations <= 0) fail("max_iterations must be positive, got " + std::to_string(s.max_iterations));
  if (!(s.max_time_s > 0)) fail("max_time_s must be positive, got " + std::to_string(s.max_time_s));
  if (!std::isfinite(s.range) || s.range <= 0) fail("range must be positive and finite, got " + std::to_string(s.range));
  if (!(s.goal_bias >= 0 && s.goal_bias <= 1)) fail("goal_bias must lie in [0, 1], got " + std::to_string(s.goal_bias));
  if (!std::isfinite(s.k_rrt) || s.k_rrt < 0) fail("k_rrt must be non-negative (0: automatic), got " + std::to_string(s.k_rrt));
  if (s.max_neighbours < 0) fail("max_neighbours must be ≥ 0 (0: no cap), got " + std::to_string(s.max_neighbours));
  if (s.neighbour_rule == NeighbourRule::FixedRadius) {
    if (!(s.neighbour_radius > 0)) fail("neighbour_rule fixed_radius needs a positive neighbour_radius, got " + std::to_string(s.neighbour_radius));
  } else if (s.neighbour_radius != 0) {
    fail("neighbour_radius is used by neighbour_rule fixed_radius only (the rule is " + std::string(to_string(s.neighbour_rule)) + ")");
  }
  if (!std::isfinite(s.rewire_factor) || s.rewire_factor <= 0) fail("rewire_factor must be positive and finite, got " + std::to_string(s.rewire_factor));
  if (s.shortcut_attempts < 0) fail("shortcut_attempts must be ≥ 0, got " + std::to_string(s.shortcut_attempts));
  if (s.check_tree_every < 0) fail("check_tree_every must be ≥ 0 (0: never), got " + std::to_string(s.check_tree_every));
  if (!std::isfinite(s.resolution) || s.resolution <= 0) fail("resolution must be positive and finite, got " + std::to_string(s.resolution));
}

/// ‖a − b‖² summed in index order, as the neighbour search and JointPathLength sum it.
double squared_distance(const double* a, const double* b, int dof) {
  double sum = 0.0;
  for (int j = 0; j < dof; ++j) sum += (a[j] - b[j]) * (a[j] - b[j]);
  return sum;
}

/// The search tree and everything the planner caches per node.
struct Tree {
  int dof;
  int feature_size;
  std::vector<double> states;    ///< dof per node
  std::vector<double> features;  ///< feature_size per node
  std::vector<int> parent;
  std::vector<std::vector<int>> children;
  std::vector<double> cost;
  std::vector<char> cost_stale;  ///< an ancestor was rewired since the cost was computed
  std::vector<double> length;    ///< joint-space length root → node (kept when the planner bounds prefixes)

  int size() const { return static_cast<int>(parent.size()); }
  const double* state(int n) const { return states.data() + static_cast<std::size_t>(n) * dof; }
  const double* feature(int n) const { return features.data() + static_cast<std::size_t>(n) * feature_size; }
  Eigen::Map<const Eigen::VectorXd> q(int n) const { return {state(n), dof}; }

  int add(const double* state, const double* feature, int parent_node, double node_cost) {
    states.insert(states.end(), state, state + dof);
    features.insert(features.end(), feature, feature + feature_size);
    parent.push_back(parent_node);
    children.emplace_back();
    cost.push_back(node_cost);
    cost_stale.push_back(0);
    const int node = size() - 1;
    if (parent_node >= 0) children[parent_node].push_back(node);
    return node;
  }

  void reparent(int node, int new_parent) {
    auto& siblings = children[parent[node]];
    siblings.erase(std::find(siblings.begin(), siblings.end(), node));
    parent[node] = new_parent;
    children[new_parent].push_back(node);
  }

  /// Root → node, into `out` (node indices).
  void path_to(int node, std::vector<int>& out) const {
    out.clear();
    for (int n = node; n >= 0; n = parent[n]) out.push_back(n);
    std::reverse(out.begin(), out.end());
  }
};

class Solver {
 public:
  Solver(const RrtStarSettings& settings, const PlanningProblem& problem, const StopCondition& stop)
      : s_(settings),
        p_(problem),
        stop_(stop),
        world_(*problem.world),
        robot_(world_.robot()),
        dof_(robot_.dof()),
        cost_(problem.cost ? problem.cost : std::make_shared<JointPathLength>(dof_)),
        additive_(cost_->is_additive()),
        length_bound_(s_.informed_sampling ? cost_->length_lower_bound() : 0.0),
        prefix_bound_(additive_ ? 0.0 : cost_->length_lower_bound()),
        symmetric_(additive_ && cost_->is_symmetric()),
        joint_distance_(additive_ && cost_->is_joint_distance()),
        k_rrt_(settings.k_rrt > 0 ? settings.k_rrt
                                  : settings.rewire_factor * std::pow(2.0, dof_ + 1) * std::numbers::e * (1 + 1.0 / dof_)),
        radius_gamma_(settings.rewire_factor *
                      std::pow(2 * (1 + 1.0 / dof_) * (robot_.upper_limits() - robot_.lower_limits()).prod() /
                                   detail::unit_ball_volume(dof_),
                               1.0 / dof_)),
        tree_{dof_, cost_->feature_size(), {}, {}, {}, {}, {}, {}, {}},
        nn_(tree_.states, dof_),
        batch_(dof_, cost_->feature_size()),
        ws_(world_.make_workspace()),
        rng_(settings.seed),
        q_rand_(dof_),
        q_new_(dof_),
        feature_new_(static_cast<std::size_t>(cost_->feature_size())) {
    result_.path.resize(0, dof_);
  }

  PlanResult run();

 private:
  // The steps of the search, in the order run() takes them.
  /// Checks the start and goals, plants the root; false when the start or every goal is invalid.
  bool plant_root();
  /// connect_first: RRT-Connect from the start and the goals until its trees meet or the budget runs
  /// out; the path found becomes a chain of nodes under the root.
  void connect_first();
  /// The path root → … → a goal (each step a checked motion of at most `range`) added under the root.
  void plant(const std::vector<const double*>& chain);
  /// Samples, steers from the nearest node up to `range` and checks that motion: q_new_ and near_,
  /// or false when the step is void or collides.
  bool extend();
  /// The cheapest neighbour whose motion to q_new_ is valid becomes its parent; returns the new node.
  int choose_parent();
  /// The slot of the lowest of candidate_cost_'s first k (ties: the first), as std::min_element finds it for
  /// costs that are not NaN, in a quarter of the dependent steps.
  int cheapest_slot(std::size_t k) const;
  /// marks_, with room for k slots and the 8 zero bytes past them that for_each_marked reads.
  unsigned char* slot_marks(std::size_t k) {
    detail::grow(marks_, k + 8);
    std::fill_n(marks_.begin() + static_cast<std::ptrdiff_t>(k), 8, 0);
    return marks_.data();
  }
  /// visit(slot) for each of the first k slots marked 1 in marks_, in slot order, eight at a time:
  /// a mark set by a pass without a branch (which the compiler vectorises) picks out a few slots
  /// of thousands.
  template <class Visit>
  void for_each_marked(std::size_t k, Visit&& visit) const {
    for (std::size_t base = 0; base < k; base += 8) {
      std::uint64_t eight;
      std::memcpy(&eight, marks_.data() + base, sizeof eight);
      for (; eight != 0; eight &= eight - 1) visit(base + static_cast<std::size_t>(std::countr_zero(eight)) / 8);  // one bit per mark
    }
  }
  /// choose_parent's pick for bounded prefixes (prefix_bound_ > 0): the same parent, scoring only the
  /// neighbours whose bound could still beat the cheapest scored one. Returns its slot.
  int cheapest_valid_slot_bounded();
  /// Neighbours that get cheaper through `node` are moved under it.
  void rewire(int node);
  /// rewire's pass for additive costs: each cost through `node` is the node's plus an edge.
  void rewire_additive(int node);
  /// The path to the node nearest a goal, when no solution was found (approximate_solutions).
  void approximate();
  /// Random shortcuts of the best path, kept where the objective goes down.
  void shortcut();

  double uniform01() { return static_cast<double>(rng_() >> 11) * 0x1.0p-53; }
  void sample(Eigen::VectorXd& out);
  /// A sample uniform within the joint limits.
  void sample_uniform(Eigen::VectorXd& out);
  /// Adds a node and what the planner keeps per node (its root → node joint length `length` when
  /// prefixes are bounded, goal membership, the nearest-neighbour search); returns it.
  int add_node(const double* state, const double* feature, int parent, double cost, double length);
  /// Whether the motion from a valid state to `to` is valid; `to` is checked unless it is known
  /// valid (a tree node, or q_new_ once extend() has checked it).
  bool motion_valid(const Eigen::Ref<const Eigen::VectorXd>& from, const Eigen::Ref<const Eigen::VectorXd>& to,
                    bool to_known_valid = false) {
    ScopedTimer timer(result_.stats.time_collision_s);
    ++result_.stats.motion_checks;
    auto& checked = result_.stats.states_checked;
    return to_known_valid ? world_.is_motion_valid_between_valid(from, to, s_.resolution, *ws_, checked)
                          : world_.is_motion_valid_from_valid(from, to, s_.resolution, *ws_, checked);
  }
  /// motion_known_ for the neighbours in `slots`: their motions to q_new_ (from q_new_ with
  /// `from_new`: a rewire's direction), each between valid states, checked together.
  void check_motions(const std::vector<int>& slots, bool from_new);
  /// Appends prefix root → node (+ the extra state, if given) to batch_.
  void push_prefix(int node, const double* extra_state, const double* extra_feature);
  void evaluate_batch(std::vector<double>& out);
  /// A lower bound on the cost of the prefix root → node, then an edge of `edge_length`:
  /// prefix_bound_ times its joint length, less a relative 1e-9 for the rounding of the two sums
  /// (the cost's and tree_.length's).
  double prefix_lower_bound(int node, double edge_length) const {
    return prefix_bound_ * (tree_.length[node] + edge_length) * (1 - 1e-9);
  }
  /// Scores `count` prefixes, push(j) appending the j-th to batch_, into out[j]. A lone prefix is
  /// scored twice when the unbounded planner would have scored it among others (`among_others`): a
  /// network's last layer rounds differently for a batch of one (a dot product, not the
  /// matrix–vector kernel), and bounding must not change a single score.
  template <class Push>
  void score_prefixes(std::size_t count, bool among_others, Push push, std::vector<double>& out) {
    batch_.clear();
    for (std::size_t j = 0; j < count; ++j) push(j);
    if (count == 1 && among_others) push(0);
    evaluate_batch(out);
  }
  double edge(int from, const double* to_state, const double* to_feature) {
    ++result_.stats.cost_evaluations;
    return cost_->edge_cost(tree_.state(from), tree_.feature(from), to_state, to_feature);
  }
  /// Marks the costs below `node` stale (and, with bounded prefixes, shifts their lengths by length_delta).
  void mark_subtree_stale(int node, double length_delta);
  void shift_subtree_cost(int node, double delta);
  /// Recomputes the stale costs among `nodes`, in one batch.
  void refresh_costs(const std::vector<int>& nodes);
  /// Records `node` as reaching a goal if it lies within the tolerance of one.
  void note_if_goal(int node);
  /// The terminal cost of reaching the goal of problem row `row` (PlanningProblem::goal_costs).
  double goal_cost(int row) const { return p_.goal_costs.size() ? p_.goal_costs[row] : 0.0; }
  void update_best(double elapsed);
  /// result_.path ← the tree path root → node.
  void store_path(int node);
  void neighbours_of(const double* state);
  /// Throws std::logic_error if the tree breaks an invariant (see RrtStarSettings::check_tree_every).
  void check_tree(long long iteration);

  /// True once the caller's stop condition has asked for it (then for good).
  bool stop_requested() {
    if (!result_.stopped && stop_ && stop_()) result_.stopped = true;
    return result_.stopped;
  }

  const RrtStarSettings& s_;
  const PlanningProblem& p_;
  const StopCondition& stop_;
  const CollisionWorld& world_;
  const RobotModel& robot_;
  const int dof_;
  std::shared_ptr<const Cost> cost_;
  const bool additive_;
  const double length_bound_;  ///< informed sampling's c; 0: off
  /// For a non-additive cost with cost ≥ c · (joint length) (e.g. length + w · φ(D)): c. Neighbours
  /// whose prefix cannot beat the best candidate by that bound are then never scored. 0: off.
  const double prefix_bound_;
  /// An additive cost whose edges cost the same both ways: rewiring reuses choose_parent's edge costs.
  const bool symmetric_;
  /// An additive cost whose edge is the joint distance: choose_parent takes it from the neighbour search.
  const bool joint_distance_;
  const double k_rrt_;         ///< k = ⌈k_rrt_ · ln n⌉ (k_nearest, fixed_radius)
  const double radius_gamma_;  ///< shrinking_radius: r = radius_gamma_ · (ln n / n)^(1/d)
  Tree tree_;
  detail::NearestNeighbors nn_;
  PrefixBatch batch_;
  CollisionWorkspacePtr ws_;
  std::mt19937_64 rng_;
  Clock::time_point start_time_;
  PlanResult result_;
  RowMatrixXd goals_;            ///< the valid goals
  std::vector<int> goal_rows_;   ///< their rows in the problem
  std::vector<int> goal_nodes_;  ///< nodes that reach a goal
  std::vector<int> goal_of_node_;
  std::unique_ptr<detail::InformedSet> informed_;
  double informed_for_cost_ = std::numeric_limits<double>::infinity();  ///< the best cost informed_ was set for
  double min_goal_cost_ = 0.0;  ///< the smallest terminal cost among the valid goals
  // Per-iteration scratch, kept to reuse its memory.
  Eigen::VectorXd q_rand_, q_new_;
  std::vector<double> feature_new_;
  std::size_t near_ = 0;
  bool sampled_goal_ = false;  ///< q_rand_ is a goal of the set
  bool connecting_ = false;    ///< goal_connect: keep steering toward q_rand_ next iteration
  std::vector<std::size_t> neighbours_;
  std::vector<double> candidate_cost_, rewire_cost_, lower_, scores_;
  std::vector<double> edge_cost_;  ///< per neighbour slot: the edge neighbour → q_new_ (additive costs)
  std::vector<double> neighbour_cost_;  ///< per neighbour slot: its cost before the new node (additive costs)
  /// Per neighbour slot, 0 or 1, and 8 zeros past the last (slot_marks, for_each_marked).
  std::vector<unsigned char> marks_;
  /// Per neighbour slot, ‖q_new_ − neighbour‖ (√ of Σᵢ in index order, as JointPathLength sums it),
  /// when a joint-distance cost or the prefix bounds need it: the edge lengths of choose-parent and
  /// rewiring alike.
  std::vector<double> distance_;
  std::vector<int> order_, rewire_nodes_, slots_, checking_;
  std::vector<const double*> motion_from_, motion_to_;
  std::vector<char> verdicts_;
  std::vector<std::pair<double, int>> ranked_;  ///< choose_parent's heap of (cost, slot)
  std::vector<char> scored_;
  std::vector<char> motion_known_;  ///< per neighbour: 0 unknown, 1 valid, 2 invalid
  std::vector<long long> ancestor_stamp_;
  std::vector<int> scratch_path_;
  std::vector<int> stack_;
  double best_cost_ = std::numeric_limits<double>::infinity();
};

void Solver::sample(Eigen::VectorXd& out) {
  if (connecting_) return;  // out still holds the goal being connected to
  sampled_goal_ = s_.goal_bias > 0 && uniform01() < s_.goal_bias;
  if (sampled_goal_) {
    out = goals_.row(static_cast<Eigen::Index>(rng_() % static_cast<std::uint64_t>(goals_.rows()))).transpose();
    return;
  }
  if (length_bound_ > 0 && std::isfinite(best_cost_)) {
    if (best_cost_ < informed_for_cost_) {
      // A path reaches within goal_tolerance of its goal, so it may be that much shorter.
      // A cheaper solution's path costs less than the best minus its goal's terminal cost.
      informed_->set_bound((best_cost_ - min_goal_cost_) / length_bound_ + p_.goal_tolerance);
      informed_for_cost_ = best_cost_;
    }
    if (!informed_->empty() && informed_->sample([this] { return uniform01(); }, out, 64)) {
      ++result_.stats.informed_samples;
      return;
    }
  }
  sample_uniform(out);
}

void Solver::sample_uniform(Eigen::VectorXd& out) {
  for (int i = 0; i < dof_; ++i) {
    out[i] = robot_.lower_limits()[i] + uniform01() * (robot_.upper_limits()[i] - robot_.lower_limits()[i]);
  }
}

int Solver::add_node(const double* state, const double* feature, int parent, double cost, double length) {
  const int node = tree_.add(state, feature, parent, cost);
  if (prefix_bound_ > 0) tree_.length.push_back(length);
  goal_of_node_.push_back(-1);
  {
    ScopedTimer timer(result_.stats.time_nearest_s);
    nn_.add(static_cast<std::size_t>(node));
  }
  result_.stats.nodes = tree_.size();
  note_if_goal(node);
  return node;
}

void Solver::push_prefix(int node, const double* extra_state, const double* extra_feature) {
  tree_.path_to(node, scratch_path_);
  for (int n : scratch_path_) batch_.push(tree_.state(n), tree_.feature(n));
  if (extra_state != nullptr) batch_.push(extra_state, extra_feature);
  batch_.end_prefix();
}

void Solver::evaluate_batch(std::vector<double>& out) {
  ScopedTimer timer(result_.stats.time_cost_s);
  out.resize(static_cast<std::size_t>(batch_.size()));
  if (batch_.size() == 0) return;
  cost_->evaluate(batch_, out.data());
  result_.stats.cost_evaluations += batch_.size();
  ++result_.stats.cost_batches;
}

void Solver::mark_subtree_stale(int node, double length_delta) {
  stack_.assign(tree_.children[node].begin(), tree_.children[node].end());
  while (!stack_.empty()) {
    const int n = stack_.back();
    stack_.pop_back();
    tree_.cost_stale[n] = 1;
    if (prefix_bound_ > 0) tree_.length[n] += length_delta;
    ++result_.stats.stale_marked;
    stack_.insert(stack_.end(), tree_.children[n].begin(), tree_.children[n].end());
  }
}

void Solver::shift_subtree_cost(int node, double delta) {
  stack_.assign(tree_.children[node].begin(), tree_.children[node].end());
  while (!stack_.empty()) {
    const int n = stack_.back();
    stack_.pop_back();
    tree_.cost[n] += delta;
    stack_.insert(stack_.end(), tree_.children[n].begin(), tree_.children[n].end());
  }
}

void Solver::refresh_costs(const std::vector<int>& nodes) {
  batch_.clear();
  std::vector<int> stale;
  for (int n : nodes) {
    if (tree_.cost_stale[n]) {
      stale.push_back(n);
      push_prefix(n, nullptr, nullptr);
    }
  }
  if (stale.empty()) return;
  std::vector<double> costs;
  evaluate_batch(costs);
  for (std::size_t i = 0; i < stale.size(); ++i) {
    tree_.cost[stale[i]] = costs[i];
    tree_.cost_stale[stale[i]] = 0;
  }
  result_.stats.cost_recomputations += static_cast<long long>(stale.size());
}

void Solver::check_tree(long long iteration) {
  const int size = tree_.size();
  const auto fail = [&](int node, const std::string& what) {
    throw std::logic_error("RrtStar tree check at iteration " + std::to_string(iteration) + ": node " + std::to_string(node) + " " + what);
  };
  if (size == 0 || tree_.parent[0] != -1) fail(0, "(the root) has a parent");
  std::size_t links = 0;
  for (int n = 0; n < size; ++n) {
    const int parent = tree_.parent[n];
    if (n > 0 && (parent < 0 || parent >= size)) fail(n, "has parent " + std::to_string(parent) + ", not a node");
    if (n > 0 && std::count(tree_.children[parent].begin(), tree_.children[parent].end(), n) != 1) {
      fail(n, "is not listed once among its parent's children");
    }
    for (int child : tree_.children[n]) {
      if (child <= 0 || child >= size || tree_.parent[child] != n) fail(n, "lists child " + std::to_string(child) + " whose parent it is not");
    }
    links += tree_.children[n].size();
    int steps = 0;
    for (int a = n; a != 0; a = tree_.parent[a]) {
      if (++steps > size) fail(n, "is on a cycle: its ancestors never reach the root");
    }
  }
  if (links != static_cast<std::size_t>(size - 1)) fail(0, "the tree has " + std::to_string(links) + " child links for " + std::to_string(size) + " nodes");
  std::vector<int> path;
  for (int n = 1; n < size; ++n) {
    if (prefix_bound_ > 0) {  // the lengths behind the bounds: exact whether or not the cost is stale
      const double fresh = tree_.length[tree_.parent[n]] + (tree_.q(n) - tree_.q(tree_.parent[n])).norm();
      if (!(std::abs(fresh - tree_.length[n]) <= 1e-9 * std::max(1.0, fresh))) {
        fail(n, "has length " + std::to_string(tree_.length[n]) + ", its parent's plus the edge is " + std::to_string(fresh));
      }
    }
    if (tree_.cost_stale[n]) continue;
    tree_.path_to(n, path);
    RowMatrixXd states(static_cast<Eigen::Index>(path.size()), dof_);
    for (std::size_t i = 0; i < path.size(); ++i) states.row(static_cast<Eigen::Index>(i)) = tree_.q(path[i]).transpose();
    const double fresh = cost_->evaluate_path(states, batch_.shared_workspace());
    // Within float32 rounding: a network scores a prefix in a batch of others here and alone
    // there, and its last layer sums in another order then (Eigen's GEMM vs. GEMV). A stale or
    // misattributed cost is off by far more.
    if (!(std::abs(fresh - tree_.cost[n]) <= 1e-6 * std::max(1.0, std::abs(fresh)))) {
      char numbers[96];
      std::snprintf(numbers, sizeof numbers, "%.17g, a fresh evaluation of its prefix gives %.17g", tree_.cost[n], fresh);
      fail(n, std::string("has cost ") + numbers);
    }
  }
}

void Solver::note_if_goal(int node) {
  for (Eigen::Index g = 0; g < goals_.rows(); ++g) {
    if ((goals_.row(g).transpose() - tree_.q(node)).norm() <= p_.goal_tolerance) {
      goal_of_node_[node] = goal_rows_[static_cast<std::size_t>(g)];
      goal_nodes_.push_back(node);
      return;
    }
  }
}

void Solver::update_best(double elapsed) {
  if (goal_nodes_.empty()) return;
  if (!additive_) refresh_costs(goal_nodes_);
  int best = -1;
  double cheapest = best_cost_;
  for (int n : goal_nodes_) {
    const double total = tree_.cost[n] + goal_cost(goal_of_node_[n]);
    if (total < cheapest) {
      cheapest = total;
      best = n;
    }
  }
  if (best < 0) return;
  best_cost_ = cheapest;
  store_path(best);
  result_.cost = best_cost_;
  result_.goal_index = goal_of_node_[best];
  result_.status = PlanStatus::Exact;
  result_.cost_history.push_back({result_.stats.iterations, elapsed, best_cost_});
}

void Solver::store_path(int node) {
  tree_.path_to(node, scratch_path_);
  result_.path.resize(static_cast<Eigen::Index>(scratch_path_.size()), dof_);
  for (std::size_t i = 0; i < scratch_path_.size(); ++i) {
    result_.path.row(static_cast<Eigen::Index>(i)) = tree_.q(scratch_path_[i]).transpose();
  }
}

void Solver::neighbours_of(const double* state) {
  ScopedTimer timer(result_.stats.time_nearest_s);
  const double n = tree_.size();
  std::size_t k = std::max<std::size_t>(1, static_cast<std::size_t>(std::ceil(k_rrt_ * std::log(n + 1.0))));
  if (s_.max_neighbours > 0) k = std::min<std::size_t>(k, static_cast<std::size_t>(s_.max_neighbours));
  switch (s_.neighbour_rule) {
    case NeighbourRule::KNearest:
      nn_.k_nearest(state, k, neighbours_);
      return;
    case NeighbourRule::ShrinkingRadius: {
      const double radius = radius_gamma_ * std::pow(std::log(n + 1.0) / (n + 1.0), 1.0 / dof_);
      // Uncapped, the neighbours come in index order: they are many, and sorting them by distance
      // would cost more than the rest of the iteration.
      if (s_.max_neighbours > 0) {
        nn_.nearest_within_radius(state, radius, static_cast<std::size_t>(s_.max_neighbours), neighbours_);
      } else {
        nn_.within_radius(state, radius, neighbours_);
      }
      return;
    }
    case NeighbourRule::FixedRadius:
      // One radius query truncated to the k nearest: in sparse 7-D trees far cheaper than a
      // k-nearest query that must reach k points.
      nn_.nearest_within_radius(state, s_.neighbour_radius, k, neighbours_);
      return;
  }
}

bool Solver::plant_root() {
  if (!world_.is_valid(p_.start, *ws_)) {
    result_.status = PlanStatus::InvalidStart;
    return false;
  }
  for (Eigen::Index g = 0; g < p_.goals.rows(); ++g) {
    if (world_.is_valid(p_.goals.row(g).transpose(), *ws_)) goal_rows_.push_back(static_cast<int>(g));
  }
  result_.stats.valid_goals = static_cast<int>(goal_rows_.size());
  if (goal_rows_.empty()) {
    result_.status = PlanStatus::InvalidGoal;
    return false;
  }
  goals_.resize(static_cast<Eigen::Index>(goal_rows_.size()), dof_);
  for (std::size_t i = 0; i < goal_rows_.size(); ++i) goals_.row(static_cast<Eigen::Index>(i)) = p_.goals.row(goal_rows_[i]);
  min_goal_cost_ = std::numeric_limits<double>::infinity();
  for (int row : goal_rows_) min_goal_cost_ = std::min(min_goal_cost_, goal_cost(row));
  if (length_bound_ > 0) informed_ = std::make_unique<detail::InformedSet>(p_.start, goals_, robot_.lower_limits(), robot_.upper_limits());

  {
    ScopedTimer timer(result_.stats.time_features_s);
    cost_->compute_features(p_.start.data(), feature_new_.data());
  }
  double root_cost = 0.0;
  if (!additive_) {
    batch_.clear();
    batch_.push(p_.start.data(), feature_new_.data());
    batch_.end_prefix();
    std::vector<double> out;
    evaluate_batch(out);
    root_cost = out[0];
  }
  add_node(p_.start.data(), feature_new_.data(), -1, root_cost, 0.0);  // a start in the goal set is a solution
  update_best(0.0);
  return true;
}

bool Solver::extend() {
  sample(q_rand_);
  {
    ScopedTimer timer(result_.stats.time_nearest_s);
    near_ = nn_.nearest(q_rand_.data());
  }
  const auto q_near = tree_.q(static_cast<int>(near_));
  const double distance = (q_rand_ - q_near).norm();
  connecting_ = false;
  if (distance < 1e-12) return false;
  if (distance > s_.range) {
    q_new_ = q_near + (q_rand_ - q_near) * (s_.range / distance);
  } else {
    q_new_ = q_rand_;
  }
  if (!motion_valid(q_near, q_new_)) return false;
  connecting_ = s_.goal_connect && sampled_goal_ && distance > s_.range;
  ScopedTimer timer(result_.stats.time_features_s);
  cost_->compute_features(q_new_.data(), feature_new_.data());
  return true;
}

int Solver::choose_parent() {
  neighbours_of(q_new_.data());
  // The nearest node's slot: its motion was checked in extend(), so it bounds every search below.
  const auto near_slot = static_cast<int>(std::find(neighbours_.begin(), neighbours_.end(), near_) - neighbours_.begin());
  if (near_slot == static_cast<int>(neighbours_.size())) neighbours_.push_back(near_);
  const std::size_t k = neighbours_.size();
  // The per-slot arrays only grow (detail::grow): the neighbour count swings by thousands.
  detail::grow(candidate_cost_, k);
  motion_known_.assign(k, 0);
  if (joint_distance_ || prefix_bound_ > 0) {
    // The search's squared distances cover every neighbour but the nearest node appended after them.
    const auto& squared = nn_.squared_distances();
    detail::grow(distance_, k);
    // Thousands of square roots under a shrinking radius: a loop without a branch, which the
    // compiler vectorises, then the appended nearest node.
    const std::size_t searched = std::min(squared.size(), k);
    for (std::size_t i = 0; i < searched; ++i) distance_[i] = std::sqrt(squared[i]);
    for (std::size_t i = searched; i < k; ++i) {
      distance_[i] = std::sqrt(squared_distance(q_new_.data(), tree_.state(static_cast<int>(neighbours_[i])), dof_));
    }
  }
  int parent_slot = -1;
  if (prefix_bound_ > 0) {
    parent_slot = cheapest_valid_slot_bounded();
  } else {
    if (additive_) {
      if (joint_distance_) {
        edge_cost_.swap(distance_);  // not read again for this node
        result_.stats.cost_evaluations += static_cast<long long>(k);
      } else {
        detail::grow(edge_cost_, k);
        for (std::size_t i = 0; i < k; ++i) edge_cost_[i] = edge(static_cast<int>(neighbours_[i]), q_new_.data(), feature_new_.data());
      }
      detail::grow(neighbour_cost_, k);
      for (std::size_t i = 0; i < k; ++i) neighbour_cost_[i] = tree_.cost[neighbours_[i]];
      for (std::size_t i = 0; i < k; ++i) candidate_cost_[i] = neighbour_cost_[i] + edge_cost_[i];
    } else {
      batch_.clear();
      for (std::size_t n : neighbours_) push_prefix(static_cast<int>(n), q_new_.data(), feature_new_.data());
      evaluate_batch(candidate_cost_);
    }
    // Cheapest first, ties to the earlier slot. Most new nodes keep their first choice, so one scan
    // finds it. When its motion collides, the next are ordered lazily from a heap of (cost, slot)
    // (O(m) to build, where sorting costs O(m log m)), and only of the m slots ahead of the nearest
    // node: that one's motion is valid, so the search never passes it.
    const auto try_slot = [&](int slot) {
      const int n = static_cast<int>(neighbours_[slot]);
      const bool valid = n == static_cast<int>(near_) || motion_valid(tree_.q(n), q_new_, true);
      motion_known_[slot] = valid ? 1 : 2;
      return valid;
    };
    const int first = cheapest_slot(k);
    if (try_slot(first)) {
      parent_slot = first;
    } else {
      const std::pair<double, int> bar{candidate_cost_[near_slot], near_slot};
      {  // Plain pointers: see rewire_additive.
        const double* cost = candidate_cost_.data();
        unsigned char* ahead = slot_marks(k);
        for (std::size_t i = 0; i < k; ++i) ahead[i] = cost[i] <= bar.first;  // ties sorted out below
      }
      ranked_.clear();
      for_each_marked(k, [&](std::size_t i) {
        const std::pair<double, int> entry{candidate_cost_[i], static_cast<int>(i)};
        if (entry < bar && static_cast<int>(i) != first) ranked_.push_back(entry);
      });
      const auto after = std::greater<std::pair<double, int>>();
      std::make_heap(ranked_.begin(), ranked_.end(), after);
      parent_slot = near_slot;
      // The next cheapest few at a time, their motions checked together: most collide (in a
      // cluttered scene, dozens per new node), and together each such takes a lane of the batch
      // culls, not a call. The first valid of them is the pick, as one by one. (For a path-
      // dependent cost, one at a time: the bounded search checks so, and must check the same.)
      const std::size_t together = additive_ ? kParentsChecked : 1;
      for (auto end = ranked_.end(); end != ranked_.begin() && parent_slot == near_slot;) {
        checking_.clear();
        while (checking_.size() < together && end != ranked_.begin()) {
          std::pop_heap(ranked_.begin(), end, after);
          --end;
          checking_.push_back(end->second);
        }
        check_motions(checking_, false);
        const auto valid = std::find_if(checking_.begin(), checking_.end(), [&](int slot) { return motion_known_[slot] == 1; });
        if (valid != checking_.end()) parent_slot = *valid;
      }
      if (parent_slot == near_slot) motion_known_[near_slot] = 1;
    }
  }
  assert(parent_slot >= 0);  // the nearest node's motion was checked in extend()
  const int parent = static_cast<int>(neighbours_[parent_slot]);
  return add_node(q_new_.data(), feature_new_.data(), parent, candidate_cost_[parent_slot],
                  prefix_bound_ > 0 ? tree_.length[parent] + distance_[parent_slot] : 0.0);
}

int Solver::cheapest_slot(std::size_t k) const {
  // Four running minima side by side (a minimum waits for the one before it: one chain would take
  // the latency of every comparison in turn), then the first slot holding the least.
  const double* c = candidate_cost_.data();
  double m[4] = {INFINITY, INFINITY, INFINITY, INFINITY};
  std::size_t i = 0;
  for (; i + 4 <= k; i += 4) {
    for (int j = 0; j < 4; ++j) m[j] = c[i + j] < m[j] ? c[i + j] : m[j];
  }
  for (; i < k; ++i) m[0] = c[i] < m[0] ? c[i] : m[0];
  const double least = std::min(std::min(m[0], m[1]), std::min(m[2], m[3]));
  const auto found = std::find(c, c + k, least);
  return found == c + k ? 0 : static_cast<int>(found - c);
}

int Solver::cheapest_valid_slot_bounded() {
  // The unbounded pick is the cheapest (ties: the earliest) slot whose motion is valid, the
  // motions checked cheapest first. A slot is returned here once it is the cheapest scored one
  // left and no unscored bound is as low: then it is that same pick, reached by the same checks.
  const std::size_t k = neighbours_.size();
  // The first batch: the neighbours of the lowest bounds (most new nodes take one of them).
  constexpr std::size_t first_batch = 8;
  lower_.resize(k);
  for (std::size_t i = 0; i < k; ++i) lower_[i] = prefix_lower_bound(static_cast<int>(neighbours_[i]), distance_[i]);
  order_.resize(k);
  std::iota(order_.begin(), order_.end(), 0);
  std::sort(order_.begin(), order_.end(), [&](int a, int b) { return lower_[a] < lower_[b] || (lower_[a] == lower_[b] && a < b); });
  scored_.assign(k, 0);
  std::size_t next = 0;  // order_[next …] are unscored
  while (true) {
    int best = -1;
    for (std::size_t i = 0; i < k; ++i) {
      if (scored_[i] && motion_known_[i] != 2 && (best < 0 || candidate_cost_[i] < candidate_cost_[best])) best = static_cast<int>(i);
    }
    const double floor = next < k ? lower_[order_[next]] : std::numeric_limits<double>::infinity();
    if (best >= 0 && candidate_cost_[best] < floor) {
      const int n = static_cast<int>(neighbours_[best]);
      const bool valid = n == static_cast<int>(near_) || motion_valid(tree_.q(n), q_new_, true);
      motion_known_[best] = valid ? 1 : 2;
      if (valid) return best;
      continue;
    }
    // Score all that could still beat the best scored slot (with none, the next lowest bounds).
    assert(next < k);  // the nearest node's motion is valid, so it ends the search once scored
    const std::size_t first = next;
    while (next < k && (best >= 0 ? lower_[order_[next]] <= candidate_cost_[best] : next - first < first_batch)) ++next;
    score_prefixes(next - first, k > 1, [&](std::size_t j) {
      push_prefix(static_cast<int>(neighbours_[order_[first + j]]), q_new_.data(), feature_new_.data());
    }, scores_);
    for (std::size_t j = first; j < next; ++j) {
      candidate_cost_[order_[j]] = scores_[j - first];
      scored_[order_[j]] = 1;
    }
  }
}

void Solver::rewire(int node) {
  auto& stats = result_.stats;
  // The new node's ancestors are excluded: with path-dependent costs (increments may be negative)
  // they could otherwise qualify and close a cycle.
  ancestor_stamp_.resize(static_cast<std::size_t>(tree_.size()), -1);
  for (int a = tree_.parent[node]; a >= 0; a = tree_.parent[a]) ancestor_stamp_[a] = stats.iterations;
  if (additive_) {
    rewire_additive(node);
    return;
  }
  rewire_nodes_.clear();
  slots_.clear();
  for (std::size_t slot = 0; slot < neighbours_.size(); ++slot) {
    const int n = static_cast<int>(neighbours_[slot]);
    if (ancestor_stamp_[n] == stats.iterations) continue;
    rewire_nodes_.push_back(n);
    slots_.push_back(static_cast<int>(slot));
  }
  rewire_cost_.resize(rewire_nodes_.size());
  const auto through_node = [&](int i) { push_prefix(node, tree_.state(rewire_nodes_[i]), tree_.feature(rewire_nodes_[i])); };
  if (!rewire_nodes_.empty()) {
    refresh_costs(rewire_nodes_);
    const std::size_t m = rewire_nodes_.size();
    if (prefix_bound_ > 0) {
      // Through `node` a neighbour costs at least its bound: score only those the bound lets win.
      lower_.resize(m);
      scored_.assign(m, 0);
      order_.clear();
      for (std::size_t i = 0; i < m; ++i) {
        lower_[i] = prefix_lower_bound(node, distance_[slots_[i]]);
        if (lower_[i] < tree_.cost[rewire_nodes_[i]] - 1e-12) order_.push_back(static_cast<int>(i));
      }
      score_prefixes(order_.size(), m > 1, [&](std::size_t j) { through_node(order_[j]); }, scores_);
      for (std::size_t j = 0; j < order_.size(); ++j) {
        rewire_cost_[order_[j]] = scores_[j];
        scored_[order_[j]] = 1;
      }
    } else {
      score_prefixes(m, m > 1, [&](std::size_t j) { through_node(static_cast<int>(j)); }, rewire_cost_);
    }
  }
  for (std::size_t i = 0; i < rewire_nodes_.size(); ++i) {
    const int n = rewire_nodes_[i];
    // A neighbour rewired just before may own this one: compare with its cost as it is now.
    // (Its cost through the new node stays right: the new node's own path does not change.)
    if (tree_.cost_stale[n]) refresh_costs({n});
    if (prefix_bound_ > 0 && !scored_[i]) {  // a rewire just before may have raised its cost above its bound
      if (!(lower_[i] < tree_.cost[n] - 1e-12)) continue;
      score_prefixes(1, rewire_nodes_.size() > 1, [&](std::size_t) { through_node(static_cast<int>(i)); }, scores_);
      rewire_cost_[i] = scores_[0];
    }
    if (!(rewire_cost_[i] < tree_.cost[n] - 1e-12)) continue;
    const int slot = slots_[i];
    if (motion_known_[slot] == 0) motion_known_[slot] = motion_valid(q_new_, tree_.q(n), true) ? 1 : 2;
    if (motion_known_[slot] != 1) continue;
    tree_.reparent(n, node);
    tree_.cost[n] = rewire_cost_[i];
    tree_.cost_stale[n] = 0;
    ++stats.rewires;
    double length_delta = 0.0;
    if (prefix_bound_ > 0) {
      const double length = tree_.length[node] + distance_[slot];
      length_delta = length - tree_.length[n];
      tree_.length[n] = length;
    }
    mark_subtree_stale(n, length_delta);
  }
}

void Solver::rewire_additive(int node) {
  auto& stats = result_.stats;
  // The new node's cost stays put (its ancestors are never moved), and a rewire only lowers costs
  // (of the rewired node's subtree). So the neighbours that would be cheaper through the new node
  // now are all that can be rewired: their motions are checked together first. Then one pass in
  // slot order, each comparison reading the neighbour's cost as the rewires before left it.
  const double through = tree_.cost[node];
  const std::size_t k = neighbours_.size();
  detail::grow(rewire_cost_, k);  // per slot: the neighbour's cost through the new node
  slots_.clear();
  checking_.clear();
  const auto qualify = [&](std::size_t slot, double cost) {
    rewire_cost_[slot] = cost;
    slots_.push_back(static_cast<int>(slot));
    if (motion_known_[slot] == 0) checking_.push_back(static_cast<int>(slot));
  };
  if (symmetric_) {
    // Thousands of neighbours under a shrinking radius, a few of them cheaper through the new node:
    // first a pass without a branch over the costs choose_parent read (the compiler vectorises it),
    // then those few, found eight slots at a time. Ancestors are rare among the neighbours, and are
    // looked for only once their cost would qualify.
    {  // Plain pointers: a store through a char pointer could change a vector's own, for all GCC knows.
      const double* edge = edge_cost_.data();
      const double* before = neighbour_cost_.data();
      unsigned char* cheaper = slot_marks(k);
      for (std::size_t slot = 0; slot < k; ++slot) cheaper[slot] = through + edge[slot] < before[slot] - 1e-12;
    }
    for_each_marked(k, [&](std::size_t slot) {
      if (ancestor_stamp_[neighbours_[slot]] != stats.iterations) qualify(slot, through + edge_cost_[slot]);
    });
  } else {
    for (std::size_t slot = 0; slot < k; ++slot) {
      const int n = static_cast<int>(neighbours_[slot]);
      if (ancestor_stamp_[n] == stats.iterations) continue;
      const double cost = through + edge(node, tree_.state(n), tree_.feature(n));
      if (cost < tree_.cost[n] - 1e-12) qualify(slot, cost);
    }
  }
  check_motions(checking_, true);
  for (const int slot : slots_) {
    const int n = static_cast<int>(neighbours_[static_cast<std::size_t>(slot)]);
    const double cost = rewire_cost_[static_cast<std::size_t>(slot)];
    if (!(cost < tree_.cost[n] - 1e-12) || motion_known_[static_cast<std::size_t>(slot)] != 1) continue;
    const double delta = cost - tree_.cost[n];
    tree_.reparent(n, node);
    tree_.cost[n] = cost;
    ++stats.rewires;
    shift_subtree_cost(n, delta);
  }
}

void Solver::check_motions(const std::vector<int>& slots, bool from_new) {
  if (slots.empty()) return;
  ScopedTimer timer(result_.stats.time_collision_s);
  result_.stats.motion_checks += static_cast<long long>(slots.size());
  motion_from_.clear();
  motion_to_.clear();
  for (const int slot : slots) {
    const double* node = tree_.state(static_cast<int>(neighbours_[static_cast<std::size_t>(slot)]));
    motion_from_.push_back(from_new ? q_new_.data() : node);
    motion_to_.push_back(from_new ? node : q_new_.data());
  }
  verdicts_.resize(slots.size());
  world_.motions_valid_between_valid(slots.size(), motion_from_.data(), motion_to_.data(), s_.resolution, *ws_,
                                     result_.stats.states_checked, verdicts_.data());
  for (std::size_t i = 0; i < slots.size(); ++i) motion_known_[static_cast<std::size_t>(slots[i])] = verdicts_[i] ? 1 : 2;
}

void Solver::approximate() {
  int best = 0;
  double best_distance = std::numeric_limits<double>::infinity();
  for (int n = 0; n < tree_.size(); ++n) {
    for (Eigen::Index g = 0; g < goals_.rows(); ++g) {
      const double d = (goals_.row(g).transpose() - tree_.q(n)).norm();
      if (d < best_distance) {
        best_distance = d;
        best = n;
        result_.goal_index = goal_rows_[static_cast<std::size_t>(g)];
      }
    }
  }
  if (!additive_) refresh_costs({best});
  store_path(best);
  result_.cost = tree_.cost[best];
  result_.status = PlanStatus::Approximate;
}

void Solver::shortcut() {
  ScopedTimer timer(result_.stats.time_shortcut_s);
  RowMatrixXd& path = result_.path;
  std::vector<double> along;  // arc length at each state
  for (int attempt = 0; attempt < s_.shortcut_attempts && path.rows() >= 3; ++attempt) {
    const Eigen::Index n = path.rows();
    along.assign(1, 0.0);
    for (Eigen::Index i = 1; i < n; ++i) along.push_back(along.back() + (path.row(i) - path.row(i - 1)).norm());
    double t1 = uniform01() * along.back(), t2 = uniform01() * along.back();
    if (t1 > t2) std::swap(t1, t2);
    // Edge i holds t1 and edge j holds t2 (edge i runs from state i to state i + 1).
    const auto edge_of = [&](double t) {
      const auto it = std::upper_bound(along.begin(), along.end(), t);
      return std::clamp<Eigen::Index>(static_cast<Eigen::Index>(it - along.begin()) - 1, 0, n - 2);
    };
    const Eigen::Index i = edge_of(t1), j = edge_of(t2);
    if (i == j) continue;  // one straight edge already
    const auto point = [&](Eigen::Index e, double t) -> Eigen::VectorXd {
      const double length = along[e + 1] - along[e];
      const double f = length > 0 ? std::clamp((t - along[e]) / length, 0.0, 1.0) : 0.0;
      return path.row(e).transpose() + f * (path.row(e + 1) - path.row(e)).transpose();
    };
    const Eigen::VectorXd a = point(i, t1), b = point(j, t2);
    // The pieces of edges i and j that stay are checked again on their own, so that the result holds
    // at the checking resolution however it is re-checked (a motion check checks its end state first,
    // so a is known valid before a → b is checked from it).
    if (!motion_valid(path.row(i).transpose(), a) || !motion_valid(a, b) ||
        !motion_valid(b, path.row(j + 1).transpose())) {
      continue;
    }
    // start … state i, a, b, state j + 1 … end (a or b dropped where it falls on a state).
    RowMatrixXd candidate(n + 2, dof_);
    Eigen::Index rows = 0;
    for (Eigen::Index r = 0; r <= i; ++r) candidate.row(rows++) = path.row(r);
    if ((a - path.row(i).transpose()).norm() > 1e-12) candidate.row(rows++) = a.transpose();
    if ((b - path.row(j + 1).transpose()).norm() > 1e-12) candidate.row(rows++) = b.transpose();
    for (Eigen::Index r = j + 1; r < n; ++r) candidate.row(rows++) = path.row(r);
    candidate.conservativeResize(rows, dof_);
    double cost;
    {
      ScopedTimer cost_timer(result_.stats.time_cost_s);
      cost = cost_->evaluate_path(candidate, batch_.shared_workspace());
    }
    ++result_.stats.cost_evaluations;
    cost += goal_cost(result_.goal_index);  // a shortcut keeps the path's end, and so its goal
    if (!(cost < result_.cost - 1e-12)) continue;
    path = std::move(candidate);
    result_.cost = cost;
    ++result_.stats.shortcuts;
  }
}

/// One of connect_first's trees: its nodes (a root per start or goal), their parents, and a search
/// for the nearest of them.
struct ConnectTree {
  explicit ConnectTree(int dof) : dof(dof), nn(states, dof) {}
  ConnectTree(const ConnectTree&) = delete;  // nn refers to this tree's own states
  ConnectTree& operator=(const ConnectTree&) = delete;
  int dof;
  std::vector<double> states;
  std::vector<int> parent;
  detail::NearestNeighbors nn;

  const double* state(int n) const { return states.data() + static_cast<std::size_t>(n) * dof; }
  Eigen::Map<const Eigen::VectorXd> q(int n) const { return {state(n), dof}; }
  int add(const double* q_new, int parent_node) {
    states.insert(states.end(), q_new, q_new + dof);
    parent.push_back(parent_node);
    nn.add(parent.size() - 1);
    return static_cast<int>(parent.size()) - 1;
  }
};

void Solver::connect_first() {
  auto& stats = result_.stats;
  ConnectTree from_start(dof_), from_goals(dof_);
  from_start.add(p_.start.data(), -1);
  for (Eigen::Index g = 0; g < goals_.rows(); ++g) from_goals.add(goals_.row(g).data(), -1);
  // One step from `tree` toward `target`, of at most `range`: the node it ends at (new, or the nearest
  // when that is the target), or −1 when the motion collides.
  struct Step {
    int node;
    bool added, arrived;
  };
  Eigen::VectorXd q_step(dof_);
  const auto step_toward = [&](ConnectTree& tree, const Eigen::VectorXd& target) -> Step {
    std::size_t near;
    {
      ScopedTimer timer(stats.time_nearest_s);
      near = tree.nn.nearest(target.data());
    }
    const auto q_near = tree.q(static_cast<int>(near));
    const double distance = (target - q_near).norm();
    if (distance < 1e-12) return {static_cast<int>(near), false, true};
    const bool arrived = distance <= s_.range;
    q_step = arrived ? target : Eigen::VectorXd(q_near + (target - q_near) * (s_.range / distance));
    if (!motion_valid(q_near, q_step)) return {-1, false, false};
    return {tree.add(q_step.data(), static_cast<int>(near)), true, arrived};
  };
  ConnectTree* grown = &from_start;  // the tree that takes the sample; the other connects to it
  ConnectTree* other = &from_goals;
  Eigen::VectorXd target(dof_);
  while (stats.iterations < s_.max_iterations && seconds_since(start_time_) < s_.max_time_s && !stop_requested()) {
    ++stats.iterations;
    sample_uniform(target);
    const Step extended = step_toward(*grown, target);
    if (extended.added) {
      target = grown->q(extended.node);
      Step connected;
      do {
        connected = step_toward(*other, target);
      } while (connected.node >= 0 && !connected.arrived);
      if (connected.node >= 0) {
        const int at_start = grown == &from_start ? extended.node : connected.node;
        const int at_goal = grown == &from_start ? connected.node : extended.node;  // the same state as at_start
        std::vector<const double*> chain;  // after the root, in path order
        for (int n = at_start; from_start.parent[n] >= 0; n = from_start.parent[n]) chain.push_back(from_start.state(n));
        std::reverse(chain.begin(), chain.end());
        for (int n = from_goals.parent[at_goal]; n >= 0; n = from_goals.parent[n]) chain.push_back(from_goals.state(n));
        plant(chain);
        return;
      }
    }
    std::swap(grown, other);
  }
}

void Solver::plant(const std::vector<const double*>& chain) {
  std::vector<int> planted;
  int previous = 0;
  for (const double* q : chain) {
    {
      ScopedTimer timer(result_.stats.time_features_s);
      cost_->compute_features(q, feature_new_.data());
    }
    const double cost = additive_ ? tree_.cost[previous] + edge(previous, q, feature_new_.data())
                                  : std::numeric_limits<double>::quiet_NaN();  // scored below, with the others
    const double length = prefix_bound_ > 0 ? tree_.length[previous] + std::sqrt(squared_distance(tree_.state(previous), q, dof_)) : 0.0;
    previous = add_node(q, feature_new_.data(), previous, cost, length);
    planted.push_back(previous);
  }
  if (!additive_) {
    batch_.clear();
    for (const int node : planted) push_prefix(node, nullptr, nullptr);
    evaluate_batch(scores_);
    for (std::size_t j = 0; j < planted.size(); ++j) tree_.cost[planted[j]] = scores_[j];
  }
  update_best(seconds_since(start_time_));
}

PlanResult Solver::run() {
  start_time_ = Clock::now();
  auto& stats = result_.stats;
  if (!plant_root()) {
    stats.time_s = seconds_since(start_time_);
    return result_;
  }
  bool searching = true;
  if (s_.connect_first && result_.status != PlanStatus::Exact) {
    connect_first();
    searching = !(s_.stop_at_first_solution && result_.status == PlanStatus::Exact);
  }
  double elapsed = 0.0;
  bool out_of_time = false;
  while (searching && stats.iterations < s_.max_iterations) {
    elapsed = seconds_since(start_time_);
    if (elapsed >= s_.max_time_s) {
      out_of_time = true;
      break;
    }
    if (stop_requested()) break;
    ++stats.iterations;
    if (!extend()) continue;
    const int node = choose_parent();
    if (s_.rewire) rewire(node);
    update_best(elapsed);
    if (s_.check_tree_every > 0 && stats.iterations % s_.check_tree_every == 0) check_tree(stats.iterations);
    if (s_.stop_at_first_solution && result_.status == PlanStatus::Exact) break;
  }

  if (result_.status != PlanStatus::Exact) {
    result_.status = result_.stopped ? PlanStatus::Stopped : out_of_time ? PlanStatus::TimeLimit : PlanStatus::IterationLimit;
    if (s_.approximate_solutions) approximate();
  } else if (s_.shortcut_attempts > 0 && !result_.stopped) {
    const double before = result_.cost;
    shortcut();
    if (result_.cost < before) result_.cost_history.push_back({stats.iterations, seconds_since(start_time_), result_.cost});
  }
  stats.nodes = tree_.size();
  stats.time_s = seconds_since(start_time_);
  return result_;
}

}  // namespace

void check_planning_input(const PlanningProblem& problem, const RrtStarSettings& settings) {
  validate(settings);
  if (!problem.world) throw std::invalid_argument("PlanningProblem: world is null");
  const RobotModel& robot = problem.world->robot();
  for (const Joint& joint : robot.joints()) {
    // Distances, steering and interpolation treat every joint as an interval: a continuous joint
    // would be planned the long way round past ±π. Refused rather than planned wrongly.
    if (joint.active_index >= 0 && joint.type == JointType::Continuous) {
      throw std::invalid_argument("PlanningProblem: joint '" + joint.name + "' is continuous; the planners treat joints as "
                                  "intervals (no wrapping at ±π): give it limits in the URDF, or leave it out of the chain");
    }
  }
  try {
    robot.check_configuration(problem.start);
  } catch (const std::invalid_argument& error) {
    throw std::invalid_argument(std::string("PlanningProblem: start: ") + error.what());
  }
  if (problem.goals.rows() == 0) throw std::invalid_argument("PlanningProblem: the goal set is empty");
  if (problem.goals.cols() != robot.dof()) {
    throw std::invalid_argument("PlanningProblem: goals have " + std::to_string(problem.goals.cols()) + " columns, expected " +
                                std::to_string(robot.dof()));
  }
  if (!problem.goals.allFinite()) throw std::invalid_argument("PlanningProblem: goals contain NaN or infinity");
  if (!std::isfinite(problem.goal_tolerance) || problem.goal_tolerance < 0) {
    throw std::invalid_argument("PlanningProblem: goal_tolerance must be non-negative and finite");
  }
  if (problem.cost) {
    try {
      problem.cost->check_robot(robot);
    } catch (const std::invalid_argument& error) {
      throw std::invalid_argument(std::string("PlanningProblem: ") + error.what());
    }
  }
  if (problem.goal_costs.size() != 0) {
    if (problem.goal_costs.size() != problem.goals.rows()) {
      throw std::invalid_argument("PlanningProblem: goal_costs has " + std::to_string(problem.goal_costs.size()) +
                                  " entries, expected one per goal (" + std::to_string(problem.goals.rows()) + ")");
    }
    for (Eigen::Index g = 0; g < problem.goal_costs.size(); ++g) {
      if (!std::isfinite(problem.goal_costs[g]) || problem.goal_costs[g] < 0) {
        throw std::invalid_argument("PlanningProblem: goal_costs[" + std::to_string(g) + "] = " +
                                    std::to_string(problem.goal_costs[g]) + ": terminal costs must be finite and ≥ 0");
      }
    }
  }
}

PlanResult RrtStar::solve(const PlanningProblem& problem, const StopCondition& stop) const {
  check_planning_input(problem, settings_);
  return Solver(settings_, problem, stop).run();
}

}  // namespace advplan
