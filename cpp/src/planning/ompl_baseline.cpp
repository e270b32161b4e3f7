#include "advplan/planning/ompl_baseline.hpp"

#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/goals/GoalStates.h>
#include <ompl/base/objectives/PathLengthOptimizationObjective.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/base/terminationconditions/IterationTerminationCondition.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/geometric/PathSimplifier.h>
#include <ompl/geometric/planners/informedtrees/BITstar.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/geometric/planners/rrt/RRTstar.h>
#include <ompl/util/Console.h>

#include <chrono>
#include <climits>
#include <functional>
#include <stdexcept>

namespace advplan {

namespace ob = ompl::base;
namespace og = ompl::geometric;

const char* to_string(OmplPlanner planner) {
  switch (planner) {
    case OmplPlanner::RRTstar: return "rrtstar";
    case OmplPlanner::BITstar: return "bitstar";
    case OmplPlanner::RRTConnect: return "rrtconnect";
  }
  return "unknown";
}

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

RowMatrixXd to_matrix(const og::PathGeometric& path, int dof) {
  RowMatrixXd out(static_cast<Eigen::Index>(path.getStateCount()), dof);
  for (std::size_t i = 0; i < path.getStateCount(); ++i) {
    const auto* values = path.getState(i)->as<ob::RealVectorStateSpace::StateType>()->values;
    for (int j = 0; j < dof; ++j) out(static_cast<Eigen::Index>(i), j) = values[j];
  }
  return out;
}

}  // namespace

PlanResult solve_with_ompl(const PlanningProblem& problem, const RrtStarSettings& settings, OmplPlanner which,
                           const StopCondition& stop) {
  check_planning_input(problem, settings);
  if (problem.goal_costs.size() != 0) {
    throw std::invalid_argument("PlanningProblem: goal_costs are not supported by the OMPL baseline (its goal set is "
                                "reached at no cost); plan with advplan's RrtStar, or leave them out");
  }
  if (problem.cost && !dynamic_cast<const JointPathLength*>(problem.cost.get())) {
    throw std::invalid_argument("the OMPL baseline minimises joint-space path length only, not '" + problem.cost->name() + "'");
  }
  const CollisionWorld& world = *problem.world;
  const RobotModel& robot = world.robot();
  const int dof = robot.dof();
  ompl::msg::setLogLevel(ompl::msg::LOG_NONE);

  auto space = std::make_shared<ob::RealVectorStateSpace>(dof);
  ob::RealVectorBounds bounds(dof);
  for (int i = 0; i < dof; ++i) {
    bounds.setLow(i, robot.lower_limits()[i]);
    bounds.setHigh(i, robot.upper_limits()[i]);
  }
  space->setBounds(bounds);
  auto si = std::make_shared<ob::SpaceInformation>(space);
  auto ws = world.make_workspace();
  long long states_checked = 0;
  double time_collision_s = 0;
  si->setStateValidityChecker([&](const ob::State* state) {
    const auto start = std::chrono::steady_clock::now();
    ++states_checked;
    const auto* values = state->as<ob::RealVectorStateSpace::StateType>()->values;
    const bool valid = world.is_valid_unchecked(Eigen::Map<const Eigen::VectorXd>(values, dof), *ws);
    time_collision_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return valid;
  });
  // OMPL states its resolution as a fraction of the space's extent; ours is absolute.
  si->setStateValidityCheckingResolution(settings.resolution / space->getMaximumExtent());
  si->setup();

  auto pdef = std::make_shared<ob::ProblemDefinition>(si);
  ob::ScopedState<> start(space);
  for (int i = 0; i < dof; ++i) start[i] = problem.start[i];
  pdef->addStartState(start);
  auto goal = std::make_shared<ob::GoalStates>(si);
  for (Eigen::Index g = 0; g < problem.goals.rows(); ++g) {
    ob::ScopedState<> state(space);
    for (int i = 0; i < dof; ++i) state[i] = problem.goals(g, i);
    goal->addState(state);
  }
  goal->setThreshold(problem.goal_tolerance);
  pdef->setGoal(goal);
  auto objective = std::make_shared<ob::PathLengthOptimizationObjective>(si);
  pdef->setOptimizationObjective(objective);

  PlanResult result;
  const auto t0 = std::chrono::steady_clock::now();
  ob::PlannerPtr planner;
  std::function<long long()> iterations_so_far;
  switch (which) {
    case OmplPlanner::RRTstar: {
      auto rrtstar = std::make_shared<og::RRTstar>(si);
      rrtstar->setRange(settings.range);
      rrtstar->setGoalBias(settings.goal_bias);
      iterations_so_far = [rrtstar] { return static_cast<long long>(rrtstar->numIterations()); };
      planner = rrtstar;
      break;
    }
    case OmplPlanner::BITstar: {
      auto bitstar = std::make_shared<og::BITstar>(si);
      iterations_so_far = [bitstar] { return static_cast<long long>(bitstar->numIterations()); };
      planner = bitstar;
      break;
    }
    case OmplPlanner::RRTConnect: {
      auto connect = std::make_shared<og::RRTConnect>(si);
      connect->setRange(settings.range);
      // RRTConnect does not count its iterations; its tree sizes stand in (set after solving).
      iterations_so_far = [] { return 0LL; };
      planner = connect;
      break;
    }
  }
  pdef->setIntermediateSolutionCallback([&](const ob::Planner*, const std::vector<const ob::State*>&, const ob::Cost cost) {
    result.cost_history.push_back({iterations_so_far(), seconds_since(t0), cost.value()});
  });
  planner->setProblemDefinition(pdef);
  planner->setup();
  const double budget = std::isfinite(settings.max_time_s) ? settings.max_time_s : 1e9;
  ob::IterationTerminationCondition iteration_limit(static_cast<unsigned>(std::min<long long>(settings.max_iterations, UINT_MAX)));
  bool stopped = false;
  const ob::PlannerTerminationCondition caller_stop([&] { return stopped = stopped || (stop && stop()); });
  const ob::PlannerTerminationCondition ptc = ob::plannerOrTerminationCondition(
      ob::plannerOrTerminationCondition(ob::timedPlannerTerminationCondition(budget), iteration_limit), caller_stop);
  const ob::PlannerStatus status = planner->solve(ptc);
  ob::PlannerData data(si);
  planner->getPlannerData(data);
  result.stats.nodes = data.numVertices();
  result.stats.iterations = which == OmplPlanner::RRTConnect ? result.stats.nodes : iterations_so_far();

  switch (ob::PlannerStatus::StatusType(status)) {
    case ob::PlannerStatus::INVALID_START: result.status = PlanStatus::InvalidStart; break;
    case ob::PlannerStatus::INVALID_GOAL: result.status = PlanStatus::InvalidGoal; break;
    case ob::PlannerStatus::EXACT_SOLUTION: result.status = PlanStatus::Exact; break;
    case ob::PlannerStatus::APPROXIMATE_SOLUTION: result.status = PlanStatus::Approximate; break;
    default:
      result.status = stopped                                               ? PlanStatus::Stopped
                      : result.stats.iterations >= settings.max_iterations ? PlanStatus::IterationLimit
                                                                            : PlanStatus::TimeLimit;
      break;
  }
  if (result.status == PlanStatus::Exact || (result.status == PlanStatus::Approximate && settings.approximate_solutions)) {
    auto& path = *pdef->getSolutionPath()->as<og::PathGeometric>();
    if (which == OmplPlanner::RRTConnect && result.status == PlanStatus::Exact) {
      // RRTConnect reports no cost; its first solution, then OMPL's simplification in the time left.
      result.cost_history.push_back({result.stats.iterations, seconds_since(t0), path.length()});
      og::PathSimplifier simplifier(si, pdef->getGoal());
      simplifier.simplify(path, ob::plannerOrTerminationCondition(
                                    ob::timedPlannerTerminationCondition(std::max(0.0, budget - seconds_since(t0))), caller_stop));
      result.cost_history.push_back({result.stats.iterations, seconds_since(t0), path.length()});
    }
    result.path = to_matrix(path, dof);
    result.cost = path.length();
    double best = std::numeric_limits<double>::infinity();
    for (Eigen::Index g = 0; g < problem.goals.rows(); ++g) {
      const double d = (problem.goals.row(g) - result.path.row(result.path.rows() - 1)).norm();
      if (d < best) {
        best = d;
        result.goal_index = static_cast<int>(g);
      }
    }
  } else if (result.status == PlanStatus::Approximate) {
    result.status = stopped ? PlanStatus::Stopped : PlanStatus::TimeLimit;
  }
  result.stopped = stopped;  // also when it stopped the simplifier
  result.stats.time_s = seconds_since(t0);
  result.stats.states_checked = states_checked;
  result.stats.time_collision_s = time_collision_s;
  return result;
}

}  // namespace advplan
