#include "advplan/planning/ompl_baseline.hpp"

#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/goals/GoalStates.h>
#include <ompl/base/objectives/PathLengthOptimizationObjective.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/base/terminationconditions/IterationTerminationCondition.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/geometric/planners/rrt/RRTstar.h>
#include <ompl/util/Console.h>

#include <chrono>
#include <stdexcept>

namespace advplan {

namespace ob = ompl::base;
namespace og = ompl::geometric;

PlanResult solve_with_ompl_rrtstar(const PlanningProblem& problem, const RrtStarSettings& settings) {
  check_planning_input(problem, settings);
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
  auto planner = std::make_shared<og::RRTstar>(si);
  pdef->setIntermediateSolutionCallback([&](const ob::Planner*, const std::vector<const ob::State*>&, const ob::Cost cost) {
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    result.cost_history.push_back({static_cast<long long>(planner->numIterations()), elapsed, cost.value()});
  });
  planner->setRange(settings.range);
  planner->setGoalBias(settings.goal_bias);
  planner->setProblemDefinition(pdef);
  planner->setup();
  ob::IterationTerminationCondition iterations(static_cast<unsigned>(settings.max_iterations));
  const ob::PlannerTerminationCondition ptc = ob::plannerOrTerminationCondition(
      ob::timedPlannerTerminationCondition(std::isfinite(settings.max_time_s) ? settings.max_time_s : 1e9), iterations);
  const ob::PlannerStatus status = planner->solve(ptc);
  result.stats.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  result.stats.iterations = planner->numIterations();
  result.stats.states_checked = states_checked;
  result.stats.time_collision_s = time_collision_s;
  ob::PlannerData data(si);
  planner->getPlannerData(data);
  result.stats.nodes = data.numVertices();

  switch (ob::PlannerStatus::StatusType(status)) {
    case ob::PlannerStatus::INVALID_START: result.status = PlanStatus::InvalidStart; break;
    case ob::PlannerStatus::INVALID_GOAL: result.status = PlanStatus::InvalidGoal; break;
    case ob::PlannerStatus::EXACT_SOLUTION: result.status = PlanStatus::Exact; break;
    case ob::PlannerStatus::APPROXIMATE_SOLUTION: result.status = PlanStatus::Approximate; break;
    default: result.status = PlanStatus::Timeout; break;
  }
  if (result.status == PlanStatus::Exact || (result.status == PlanStatus::Approximate && settings.approximate_solutions)) {
    const auto& path = *pdef->getSolutionPath()->as<og::PathGeometric>();
    result.path.resize(static_cast<Eigen::Index>(path.getStateCount()), dof);
    for (std::size_t i = 0; i < path.getStateCount(); ++i) {
      const auto* values = path.getState(i)->as<ob::RealVectorStateSpace::StateType>()->values;
      for (int j = 0; j < dof; ++j) result.path(static_cast<Eigen::Index>(i), j) = values[j];
    }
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
    result.status = PlanStatus::Timeout;
  }
  return result;
}

}  // namespace advplan
