#pragma once

#include "advplan/planning/rrt_star.hpp"

namespace advplan {

/// The OMPL planners advplan is measured against.
enum class OmplPlanner {
  RRTstar,     ///< geometric RRTstar with OMPL's own neighbour rule (k-nearest, k = k_rrt · ln n, OMPL's k_rrt)
  BITstar,     ///< Batch Informed Trees (OMPL's defaults: batches of 100 samples, pruning)
  RRTConnect,  ///< bidirectional RRT to a first solution, then OMPL's PathSimplifier for the rest of the budget
};
const char* to_string(OmplPlanner planner);

/// The same problem solved by an OMPL planner: advplan's yardsticks, and RRTstar the paper's "naive"
/// planner. Path-length objective only (problem.cost must be null or JointPathLength); the same
/// validity checker, checking resolution, goal tolerance and budget (max_iterations, max_time_s),
/// and where the planner has them range and goal bias. OMPL seeds its random numbers once per
/// process, so runs are not reproducible. `stop` joins OMPL's termination condition (checked by
/// OMPL's planners once per iteration, and by the simplifier).
PlanResult solve_with_ompl(const PlanningProblem& problem, const RrtStarSettings& settings,
                           OmplPlanner planner = OmplPlanner::RRTstar, const StopCondition& stop = {});

}  // namespace advplan
