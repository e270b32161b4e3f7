#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <vector>

#include "advplan/collision/collision_world.hpp"
#include "advplan/planning/cost.hpp"

namespace advplan {

/// One query: a start, a set of goal configurations, and what to minimise.
struct PlanningProblem {
  std::shared_ptr<const CollisionWorld> world;  ///< validity: joint limits and collisions
  Eigen::VectorXd start;
  RowMatrixXd goals;                 ///< G × dof goal configurations (a goal set)
  double goal_tolerance = 0.01;      ///< a node within this joint-space distance of a goal reaches it
  std::shared_ptr<const Cost> cost;  ///< null: joint-space path length
  /// A terminal cost per goal (G values, finite, ≥ 0; empty: none): a solution reaching goal g costs
  /// its path's cost plus goal_costs[g], so the planner weighs which goal of the set to reach, not
  /// only how (e.g. a learned preference among a redundant arm's postures). advplan's RRT* only.
  Eigen::VectorXd goal_costs;
};

/// Which tree nodes are the candidates of choose-parent and rewiring.
enum class NeighbourRule {
  /// The k = ⌈k_rrt · ln n⌉ nearest nodes, however far (no radius bound).
  KNearest,
  /// The nodes within r = rewire_factor · γ · (ln n / n)^(1/d), γ = (2 (1 + 1/d) · μ / ζ_d)^(1/d) with μ
  /// the volume of the joint-limit box and ζ_d the unit d-ball's: the constant of Karaman and
  /// Frazzoli's RRT* theorem, as OMPL's RRTstar computes it for its radius rule. In index order (oldest
  /// first), or nearest first when max_neighbours caps them.
  ShrinkingRadius,
  /// The nodes within neighbour_radius, nearest first, at most ⌈k_rrt · ln n⌉.
  FixedRadius,
};
const char* to_string(NeighbourRule rule);

struct RrtStarSettings {
  long long max_iterations = 10000;
  double max_time_s = std::numeric_limits<double>::infinity();  ///< wall-clock budget
  double range = 0.5;              ///< longest edge added in one step (joint-space norm)
  double goal_bias = 0.05;         ///< probability of sampling a goal configuration
  NeighbourRule neighbour_rule = NeighbourRule::ShrinkingRadius;
  /// k = ⌈k_rrt · ln n⌉ (k_nearest, fixed_radius); 0: rewire_factor · 2^(d+1) · e · (1 + 1/d), the
  /// constant OMPL's k-nearest RRTstar uses (≈ 875 in 7-D: thorough and slow).
  double k_rrt = 0.0;
  int max_neighbours = 0;          ///< at most this many neighbours under any rule; 0: no cap
  double neighbour_radius = 0.0;   ///< fixed_radius only: the connection radius
  double rewire_factor = 1.1;      ///< the factor over the theorems' constants (shrinking_radius's γ, the automatic k_rrt)
  /// Once a solution exists, sample only where a cheaper one can pass: {q : ‖q − start‖ + min_g ‖q − g‖
  /// ≤ best / c + goal_tolerance}, c the cost's length_lower_bound() (a union of ellipsoids, one per
  /// goal). Without a bound (c = 0) the sampling stays uniform.
  bool informed_sampling = true;
  /// After the search, try this many random shortcuts of the best path (a straight motion between two
  /// points along it), each kept only if it is valid and the whole objective goes down. Outside
  /// max_time_s; its time is in stats.time_shortcut_s.
  int shortcut_attempts = 0;
  /// A goal sample is steered toward in steps of `range` over the following iterations, each step a
  /// normal insertion, until the goal is reached or a step collides (RRT-Connect's greedy extension,
  /// inside one tree). Off: each goal sample gives one step, as in plain RRT*.
  bool goal_connect = true;
  /// Before RRT*, find a first solution as RRT-Connect does — a tree from the start and one from the
  /// goals, each new node of one greedily connected to by the other, in turns — and plant its path in
  /// the RRT* tree, which then improves on it. Its iterations count toward max_iterations (each one
  /// sample) and its time toward max_time_s; no connection in the budget leaves the RRT* tree the root.
  bool connect_first = false;
  bool rewire = true;
  double resolution = 0.01;        ///< motion checking step (joint-space norm)
  std::uint64_t seed = 1;
  bool stop_at_first_solution = false;
  bool approximate_solutions = false;  ///< without a solution, return the path to the node nearest a goal
  /// Every this many iterations, check the tree (links, no cycle, each up-to-date cost equal to a
  /// fresh evaluation of its prefix) and throw std::logic_error on a violation; 0: never. For tests.
  int check_tree_every = 0;
};

/// How a plan ended. Exact and Approximate carry a path; TimeLimit and IterationLimit say which
/// budget ran out before any solution was found, Stopped that the caller's stop condition ended the
/// search first (PlanResult::stopped says it of a search that had found a solution, too).
enum class PlanStatus { InvalidStart, InvalidGoal, TimeLimit, IterationLimit, Approximate, Exact, Stopped };

/// Asks a running plan to stop: the planners call it once per iteration (and a waiting plan_many
/// every few milliseconds), from every planning thread at once, so it must be thread-safe and
/// cheap; true ends the search, which returns what it has found (OMPL's PlannerTerminationCondition
/// plays this part there). An empty function never stops.
using StopCondition = std::function<bool()>;
const char* to_string(PlanStatus status);

/// Throws std::invalid_argument naming what is wrong with the settings or the problem (null world,
/// start or goals of the wrong size or outside the limits, NaN, a negative tolerance, a continuous
/// joint); both planners, advplan's and the OMPL baseline, check with this.
void check_planning_input(const PlanningProblem& problem, const RrtStarSettings& settings);

struct PlanStats {
  long long iterations = 0;
  long long nodes = 0;
  /// Configurations whose verdict a check used, motion checks included (a motion stops at its first
  /// colliding state; states the batch culls looked at beside it are not counted).
  long long states_checked = 0;
  long long motion_checks = 0;
  long long cost_evaluations = 0;   ///< prefixes scored plus edge costs computed
  long long cost_batches = 0;       ///< calls of Cost::evaluate
  long long rewires = 0;
  long long informed_samples = 0;     ///< samples drawn from the informed set
  long long shortcuts = 0;            ///< shortcuts kept
  long long stale_marked = 0;         ///< descendants marked stale by rewires (an eager scheme's recomputations)
  long long cost_recomputations = 0;  ///< stale node costs actually recomputed (lazily, when next compared)
  int valid_goals = 0;
  double time_s = 0;
  double time_nearest_s = 0;
  double time_collision_s = 0;
  double time_cost_s = 0;      ///< scoring prefixes (Cost::evaluate); additive edge costs are not timed
  double time_features_s = 0;  ///< per-node features (Cost::compute_features, e.g. key-point FK)
  double time_shortcut_s = 0;  ///< the shortcutting post-step
};

/// The best cost when it improved.
struct CostSample {
  long long iteration;
  double time_s;
  double cost;
};

struct PlanResult {
  PlanStatus status = PlanStatus::IterationLimit;
  RowMatrixXd path;  ///< N × dof, start first; empty without a solution
  /// The path's cost, plus the goal's goal_costs entry for an exact solution.
  double cost = std::numeric_limits<double>::infinity();
  int goal_index = -1;  ///< the goal configuration reached (row of PlanningProblem::goals)
  /// True when the stop condition ended the search before its budget: the path, if any, is the best
  /// found so far (not shortcut); a query plan_many never started has status Stopped and 0 iterations.
  bool stopped = false;
  PlanStats stats;
  std::vector<CostSample> cost_history;
};

/// RRT* whose costs may depend on a node's whole path from the root (see Cost).
///
/// Additive costs are updated incrementally, as in classic RRT*. Other costs are evaluated on
/// whole prefixes, the candidates of choose-parent in one batch and those of rewiring in another;
/// when a rewire changes a node's ancestry its descendants' costs are marked stale and recomputed,
/// batched, before they are next compared. The best solution is kept as a path, so the reported
/// cost never increases and always equals a fresh evaluation of the returned path.
class RrtStar {
 public:
  explicit RrtStar(RrtStarSettings settings = {}) : settings_(settings) {}
  const RrtStarSettings& settings() const { return settings_; }

  /// Throws std::invalid_argument for bad settings or a malformed problem; an invalid start or
  /// goal set is a status. `stop` is polled once per iteration (see StopCondition).
  PlanResult solve(const PlanningProblem& problem, const StopCondition& stop = {}) const;

 private:
  RrtStarSettings settings_;
};

/// Plans every query on `threads` threads; query i uses seed derive_seed(settings.seed, first_index + i),
/// so the results depend neither on the thread count nor on how a list of queries is cut into calls.
/// Once `stop` returns true (polled by every query's search, and by the calling thread every 5 ms
/// while it waits for the others), the running queries return what they have and the rest are not
/// started (status Stopped).
std::vector<PlanResult> plan_many(const std::vector<PlanningProblem>& problems, const RrtStarSettings& settings,
                                  int threads, std::uint64_t first_index = 0, const StopCondition& stop = {});
std::uint64_t derive_seed(std::uint64_t base_seed, std::uint64_t index);

}  // namespace advplan
