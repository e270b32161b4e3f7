#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "advplan/collision/collision_world.hpp"
#include "advplan/model/robot_model.hpp"
#include "advplan/types.hpp"

namespace advplan {

struct IkSettings {
  int max_iterations = 300;           ///< damped least-squares steps per attempt
  int attempts = 20;                  ///< the first from the given guess, the rest from random configurations
  double damping = 0.05;              ///< λ of (J Jᵀ + λ² I)⁻¹
  double position_tolerance = 1e-4;   ///< metres
  double orientation_tolerance = 1e-3;  ///< radians
  bool orientation = true;            ///< false: position only
  std::uint64_t seed = 1;
};

struct IkResult {
  bool success = false;
  Eigen::VectorXd q;  ///< within the joint limits; the best found when not successful
  double position_error = 0;     ///< metres
  double orientation_error = 0;  ///< radians
  int iterations = 0;
};

/// Inverse kinematics of `link` to the pose T_model_target by damped least squares, each step
/// clamped into the joint limits. Joints listed in `locked` keep their value from `guess`.
IkResult solve_ik(const RobotModel& robot, int link, const Eigen::Isometry3d& T_model_target,
                  const Eigen::Ref<const Eigen::VectorXd>& guess, const IkSettings& settings,
                  const std::vector<int>& locked = {});

/// A goal set for a redundant arm, as in Virga et al.: `samples` values of the redundant joint
/// spread over its range (one uniform draw in each of `samples` equal strata), inverse
/// kinematics for the other joints, and only the solutions that reach the pose and are valid in
/// `world` kept (rows of the result, each a configuration).
RowMatrixXd sample_goal_set(const CollisionWorld& world, int link, const Eigen::Isometry3d& T_model_target,
                            int redundant_joint, int samples, const IkSettings& settings);

}  // namespace advplan
