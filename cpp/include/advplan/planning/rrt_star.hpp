#pragma once

#include <Eigen/Core>
#include <cstdint>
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
};

struct RrtStarSettings {
  long long max_iterations = 10000;
  double max_time_s = std::numeric_limits<double>::infinity();  ///< wall-clock budget
  double range = 0.5;              ///< longest edge added in one step (joint-space norm)
  double goal_bias = 0.05;         ///< probability of sampling a goal configuration
  /// Neighbours (choose-parent and rewire candidates): the k = min(max_neighbours, k_rrt · ln n)
  /// nearest nodes within the connection radius.
  double k_rrt = 0.0;              ///< 0: 1.1 · e · (1 + 1/dof)
  int max_neighbours = 64;
  double neighbour_radius = 0.0;   ///< connection radius; 0: `range`; inf: unbounded (plain k-nearest)
  bool rewire = true;
  double resolution = 0.01;        ///< motion checking step (joint-space norm)
  std::uint64_t seed = 1;
  bool stop_at_first_solution = false;
  bool approximate_solutions = false;  ///< without a solution, return the path to the node nearest a goal
  /// Every this many iterations, check the tree (links, no cycle, each up-to-date cost equal to a
  /// fresh evaluation of its prefix) and throw std::logic_error on a violation; 0: never. For tests.
  int check_tree_every = 0;
};

enum class PlanStatus { InvalidStart, InvalidGoal, Timeout, Approximate, Exact };
const char* to_string(PlanStatus status);

/// Throws std::invalid_argument naming what is wrong with the settings or the problem (null world,
/// start or goals of the wrong size or outside the limits, NaN, a negative tolerance, a continuous
/// joint); both planners, advplan's and the OMPL baseline, check with this.
void check_planning_input(const PlanningProblem& problem, const RrtStarSettings& settings);

struct PlanStats {
  long long iterations = 0;
  long long nodes = 0;
  long long states_checked = 0;     ///< configurations collision-checked, motion checks included
  long long motion_checks = 0;
  long long cost_evaluations = 0;   ///< prefixes scored plus edge costs computed
  long long cost_batches = 0;       ///< calls of Cost::evaluate
  long long rewires = 0;
  long long stale_marked = 0;         ///< descendants marked stale by rewires (an eager scheme's recomputations)
  long long cost_recomputations = 0;  ///< stale node costs actually recomputed (lazily, when next compared)
  int valid_goals = 0;
  double time_s = 0;
  double time_nearest_s = 0;
  double time_collision_s = 0;
  double time_cost_s = 0;      ///< scoring prefixes (Cost::evaluate); additive edge costs are not timed
  double time_features_s = 0;  ///< per-node features (Cost::compute_features, e.g. key-point FK)
};

/// The best cost when it improved.
struct CostSample {
  long long iteration;
  double time_s;
  double cost;
};

struct PlanResult {
  PlanStatus status = PlanStatus::Timeout;
  RowMatrixXd path;  ///< N × dof, start first; empty without a solution
  double cost = std::numeric_limits<double>::infinity();
  int goal_index = -1;  ///< the goal configuration reached (row of PlanningProblem::goals)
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
  /// goal set is a status.
  PlanResult solve(const PlanningProblem& problem) const;

 private:
  RrtStarSettings settings_;
};

/// Plans every query on `threads` threads; query i uses seed derive_seed(settings.seed, first_index + i),
/// so the results depend neither on the thread count nor on how a list of queries is cut into calls.
std::vector<PlanResult> plan_many(const std::vector<PlanningProblem>& problems, const RrtStarSettings& settings,
                                  int threads, std::uint64_t first_index = 0);
std::uint64_t derive_seed(std::uint64_t base_seed, std::uint64_t index);

}  // namespace advplan
