#include "advplan/kinematics/inverse_kinematics.hpp"

#include <Eigen/Cholesky>
#include <random>
#include <stdexcept>

namespace advplan {

namespace {

double uniform01(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

/// Position error (3) and orientation error (3, axis × angle in the model frame).
Eigen::Matrix<double, 6, 1> pose_error(const Eigen::Isometry3d& T, const Eigen::Isometry3d& target) {
  Eigen::Matrix<double, 6, 1> e;
  e.head<3>() = target.translation() - T.translation();
  const Eigen::AngleAxisd rotation(target.linear() * T.linear().transpose());
  e.tail<3>() = rotation.axis() * rotation.angle();
  return e;
}

}  // namespace

IkResult solve_ik(const RobotModel& robot, int link, const Eigen::Isometry3d& T_model_target,
                  const Eigen::Ref<const Eigen::VectorXd>& guess, const IkSettings& settings, const std::vector<int>& locked) {
  robot.check_configuration(guess);
  if (link < 0 || link >= robot.num_links()) throw std::invalid_argument("solve_ik: link index out of range");
  if (!T_model_target.matrix().allFinite()) throw std::invalid_argument("solve_ik: target pose contains NaN or infinity");
  if (settings.max_iterations < 1 || settings.attempts < 1 || !(settings.damping >= 0)) {
    throw std::invalid_argument("IkSettings: max_iterations and attempts must be ≥ 1, damping ≥ 0");
  }
  const int dof = robot.dof();
  std::vector<char> is_locked(dof, 0);
  for (int j : locked) {
    if (j < 0 || j >= dof) throw std::invalid_argument("solve_ik: locked joint index " + std::to_string(j) + " out of range");
    is_locked[j] = 1;
  }
  const auto& lower = robot.lower_limits();
  const auto& upper = robot.upper_limits();
  const int rows = settings.orientation ? 6 : 3;
  std::mt19937_64 rng(settings.seed);
  FkWorkspace ws = robot.make_workspace();
  IkResult best;
  double best_score = std::numeric_limits<double>::infinity();

  for (int attempt = 0; attempt < settings.attempts; ++attempt) {
    Eigen::VectorXd q = guess.cwiseMax(lower).cwiseMin(upper);
    if (attempt > 0) {
      for (int j = 0; j < dof; ++j) {
        if (!is_locked[j]) q[j] = lower[j] + uniform01(rng) * (upper[j] - lower[j]);
      }
    }
    for (int it = 1; it <= settings.max_iterations; ++it) {
      robot.forward_kinematics_unchecked(q, ws);
      const Eigen::Matrix<double, 6, 1> e = pose_error(ws.T_model_link[link], T_model_target);
      const double position_error = e.head<3>().norm(), orientation_error = e.tail<3>().norm();
      const double score = position_error + (settings.orientation ? 0.1 * orientation_error : 0.0);
      if (score < best_score) {
        best_score = score;
        best = {false, q, position_error, settings.orientation ? orientation_error : 0.0, it};
      }
      if (position_error <= settings.position_tolerance &&
          (!settings.orientation || orientation_error <= settings.orientation_tolerance)) {
        best.success = true;
        return best;
      }
      Eigen::MatrixXd J = robot.jacobian(q, link).topRows(rows);
      for (int j = 0; j < dof; ++j) {
        if (is_locked[j]) J.col(j).setZero();
      }
      const Eigen::MatrixXd JJt = J * J.transpose() + settings.damping * settings.damping * Eigen::MatrixXd::Identity(rows, rows);
      const Eigen::VectorXd step = J.transpose() * JJt.ldlt().solve(e.head(rows));
      q = (q + step).cwiseMax(lower).cwiseMin(upper);
    }
  }
  return best;
}

RowMatrixXd sample_goal_set(const CollisionWorld& world, int link, const Eigen::Isometry3d& T_model_target,
                            int redundant_joint, int samples, const IkSettings& settings) {
  const RobotModel& robot = world.robot();
  if (redundant_joint < 0 || redundant_joint >= robot.dof()) {
    throw std::invalid_argument("sample_goal_set: redundant joint index " + std::to_string(redundant_joint) + " out of range");
  }
  if (samples < 1) throw std::invalid_argument("sample_goal_set: samples must be at least 1");
  std::mt19937_64 rng(settings.seed);
  const double lower = robot.lower_limits()[redundant_joint], upper = robot.upper_limits()[redundant_joint];
  std::vector<Eigen::VectorXd> goals;
  Eigen::VectorXd guess = 0.5 * (robot.lower_limits() + robot.upper_limits());
  for (int i = 0; i < samples; ++i) {
    guess[redundant_joint] = lower + (i + uniform01(rng)) / samples * (upper - lower);
    IkSettings attempt = settings;
    attempt.seed = rng();
    const IkResult ik = solve_ik(robot, link, T_model_target, guess, attempt, {redundant_joint});
    if (ik.success && world.is_valid(ik.q)) goals.push_back(ik.q);
  }
  RowMatrixXd out(static_cast<Eigen::Index>(goals.size()), robot.dof());
  for (std::size_t i = 0; i < goals.size(); ++i) out.row(static_cast<Eigen::Index>(i)) = goals[i].transpose();
  return out;
}

}  // namespace advplan
