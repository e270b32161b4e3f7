#pragma once
// Informed sampling for RRT*: once a solution of cost C exists and every path costs at least
// c · its joint-space length, a cheaper path can only pass through states q with
// ‖q − start‖ + min_g ‖q − g‖ ≤ C / c (Gammell et al. 2014, extended here to a goal set).

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include "advplan/types.hpp"

namespace advplan::detail {

/// Volume of the unit ball in d dimensions, ζ_d = π^(d/2) / Γ(d/2 + 1).
inline double unit_ball_volume(int d) { return std::pow(std::numbers::pi, d / 2.0) / std::tgamma(d / 2.0 + 1); }

/// Where a cheaper solution can pass once one exists: {q : ‖q − start‖ + min_g ‖q − g‖ ≤ L}, a union
/// of prolate hyperspheroids with foci start and g. Sampled uniformly (an ellipsoid picked by volume,
/// a point in it, kept with probability 1 / the number of ellipsoids holding it), or, when the union is
/// about as large as the joint-limit box, by rejection from the box.
class InformedSet {
 public:
  InformedSet(const Eigen::VectorXd& start, const RowMatrixXd& goals, const Eigen::VectorXd& lower, const Eigen::VectorXd& upper)
      : start_(start), goals_(goals), lower_(lower), upper_(upper), dof_(static_cast<int>(start.size())) {
    box_volume_ = (upper - lower).prod();
    focal_.resize(goals.rows());
    for (Eigen::Index g = 0; g < goals.rows(); ++g) focal_[g] = (goals.row(g).transpose() - start).norm();
  }

  /// Sets the bound L (a solution was found or improved).
  void set_bound(double bound) {
    bound_ = bound;
    ellipsoids_.clear();
    double total = 0;
    for (Eigen::Index g = 0; g < goals_.rows(); ++g) {
      if (!(focal_[g] < bound)) continue;  // no cheaper path can reach this goal
      const double minor = std::sqrt(bound * bound - focal_[g] * focal_[g]) / 2;
      // Volume ∝ (L/2) · minor^(d−1); the unit ball's volume cancels out of the choice.
      total += bound / 2 * std::pow(minor, dof_ - 1);
      ellipsoids_.push_back({static_cast<int>(g), minor, total});
    }
    from_box_ = total * unit_ball_volume(dof_) >= box_volume_;
  }

  bool empty() const { return ellipsoids_.empty(); }

  bool contains(const Eigen::VectorXd& q) const {
    double to_goal = std::numeric_limits<double>::infinity();
    for (const auto& e : ellipsoids_) to_goal = std::min(to_goal, (goals_.row(e.goal).transpose() - q).norm());
    return (q - start_).norm() + to_goal <= bound_;
  }

  /// A uniform sample of the set within the limits, or false after `tries` rejections.
  template <class Uniform>
  bool sample(Uniform&& uniform01, Eigen::VectorXd& out, int tries) {
    for (int attempt = 0; attempt < tries; ++attempt) {
      if (from_box_) {
        for (int i = 0; i < dof_; ++i) out[i] = lower_[i] + uniform01() * (upper_[i] - lower_[i]);
        if (contains(out)) return true;
        continue;
      }
      const double pick = uniform01() * ellipsoids_.back().cumulative_volume;
      const auto chosen = std::find_if(ellipsoids_.begin(), ellipsoids_.end(),
                                       [&](const Ellipsoid& e) { return pick < e.cumulative_volume; });
      const Ellipsoid& e = chosen == ellipsoids_.end() ? ellipsoids_.back() : *chosen;
      in_ellipsoid(uniform01, e, out);
      if (((out.array() < lower_.array()) || (out.array() > upper_.array())).any()) continue;
      int holding = 0;  // ellipsoids holding the point: keep it with probability 1/holding
      const double from_start = (out - start_).norm();
      for (const auto& other : ellipsoids_) {
        if (from_start + (goals_.row(other.goal).transpose() - out).norm() <= bound_) ++holding;
      }
      if (holding <= 1 || uniform01() * holding < 1.0) return true;
    }
    return false;
  }

 private:
  struct Ellipsoid {
    int goal;
    double minor;  ///< semi-axes across the focal axis
    double cumulative_volume;
  };

  template <class Uniform>
  void in_ellipsoid(Uniform&& uniform01, const Ellipsoid& e, Eigen::VectorXd& out) const {
    // A point uniform in the unit ball: a Gaussian direction (Box–Muller, so that the stream is the
    // same with every standard library) times radius u^(1/d).
    for (int i = 0; i < dof_; i += 2) {
      const double r = std::sqrt(-2 * std::log(1 - uniform01())), t = 2 * std::numbers::pi * uniform01();
      out[i] = r * std::cos(t);
      if (i + 1 < dof_) out[i + 1] = r * std::sin(t);
    }
    out *= std::pow(uniform01(), 1.0 / dof_) / out.norm();
    out[0] *= bound_ / 2;
    out.tail(dof_ - 1) *= e.minor;
    // A reflection taking the first axis onto the focal axis (the ball is symmetric, so a reflection
    // serves as well as a rotation).
    const Eigen::VectorXd axis = (goals_.row(e.goal).transpose() - start_) / focal_[e.goal];
    Eigen::VectorXd v = -axis;
    v[0] += 1;
    const double vv = v.squaredNorm();
    if (vv > 1e-24) out -= v * (2 * v.dot(out) / vv);
    out += (start_ + goals_.row(e.goal).transpose()) / 2;
  }

  Eigen::VectorXd start_;
  RowMatrixXd goals_;
  Eigen::VectorXd lower_, upper_;
  int dof_;
  double box_volume_;
  Eigen::VectorXd focal_;  ///< ‖g − start‖ per goal
  double bound_ = std::numeric_limits<double>::infinity();
  std::vector<Ellipsoid> ellipsoids_;
  bool from_box_ = true;
};

}  // namespace advplan::detail
