#pragma once

#include "advplan/planning/rrt_star.hpp"

namespace advplan {

/// The same problem solved by OMPL's geometric RRTstar: advplan's yardstick and the paper's
/// "naive" planner. Path-length objective only (problem.cost must be null or JointPathLength), the
/// same validity checker, checking resolution, range, goal bias and goal tolerance; OMPL's own
/// neighbour rule (k-nearest, k = k_rrt · ln n with OMPL's k_rrt). Stops at max_iterations or
/// max_time_s. OMPL seeds its random numbers once per process, so runs are not reproducible.
PlanResult solve_with_ompl_rrtstar(const PlanningProblem& problem, const RrtStarSettings& settings);

}  // namespace advplan
