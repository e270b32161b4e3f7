#pragma once
// Shared by the libFuzzer targets: what a model read from fuzzed bytes is put through, so that a
// file that loads is also exercised (FK, collision geometry, a check), not only parsed.

#include <Eigen/Core>
#include <memory>

#include "advplan/collision/collision_world.hpp"
#include "advplan/model/robot_model.hpp"

namespace advplan::fuzz {

inline void exercise(RobotModel model) {
  auto robot = std::make_shared<const RobotModel>(std::move(model));
  // The middle of the limits where both are finite, else 0: a configuration every model accepts.
  Eigen::VectorXd q = Eigen::VectorXd::Zero(robot->dof());
  for (int i = 0; i < robot->dof(); ++i) {
    const double lo = robot->lower_limits()[i], hi = robot->upper_limits()[i];
    if (std::isfinite(lo) && std::isfinite(hi)) q[i] = 0.5 * (lo + hi);
  }
  FkWorkspace ws = robot->make_workspace();
  robot->forward_kinematics(q, ws);
  CollisionWorld world(robot);
  (void)world.is_valid(q);
}

}  // namespace advplan::fuzz
