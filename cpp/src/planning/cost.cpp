#include "advplan/planning/cost.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace advplan {

void Cost::compute_features(const double*, double*) const {}

void Cost::check_robot(const RobotModel& robot) const {
  if (dof() != 0 && dof() != robot.dof()) {
    throw std::invalid_argument("cost '" + name() + "' measures states of " + std::to_string(dof()) + " joints, the robot '" +
                                robot.name() + "' has " + std::to_string(robot.dof()) + " (expected " +
                                std::to_string(robot.dof()) + ", got " + std::to_string(dof()) + ")");
  }
}

void check_same_joints(const RobotModel& cost_robot, const RobotModel& robot, const std::string& who) {
  if (&cost_robot == &robot) return;
  const auto ours = cost_robot.joint_names();
  const auto theirs = robot.joint_names();
  if (ours == theirs) return;
  auto list = [](const std::vector<std::string>& names) {
    std::string text;
    for (const auto& name : names) text += (text.empty() ? "" : ", ") + name;
    return text;
  };
  throw std::invalid_argument(who + " runs forward kinematics on robot '" + cost_robot.name() + "' (" +
                              std::to_string(ours.size()) + " joints: " + list(ours) + "), the problem's robot is '" +
                              robot.name() + "' (" + std::to_string(theirs.size()) + " joints: " + list(theirs) + ")");
}

double Cost::edge_cost(const double*, const double*, const double*, const double*) const {
  throw std::logic_error("cost '" + name() + "' is not additive: it has no edge cost");
}

void Cost::evaluate(const PrefixBatch& batch, double* out) const {
  for (int i = 0; i < batch.size(); ++i) {
    double total = 0.0;
    for (int j = 1; j < batch.length(i); ++j) {
      total += edge_cost(batch.state(i, j - 1), batch.feature(i, j - 1), batch.state(i, j), batch.feature(i, j));
    }
    out[i] = total;
  }
}

double Cost::evaluate_path(const Eigen::Ref<const RowMatrixXd>& path, std::shared_ptr<CostWorkspace> workspace) const {
  if (dof() != 0 && path.cols() != dof()) {
    throw std::invalid_argument("cost '" + name() + "': path has " + std::to_string(path.cols()) + " columns, expected " +
                                std::to_string(dof()));
  }
  const int dof = static_cast<int>(path.cols());
  if (path.rows() == 0) throw std::invalid_argument("path is empty");
  if (!path.allFinite()) throw std::invalid_argument("path contains NaN or infinity");
  PrefixBatch batch(dof, feature_size(), std::move(workspace));
  std::vector<double> feature(static_cast<std::size_t>(feature_size()));
  const RowMatrixXd states = path;  // contiguous rows
  for (Eigen::Index i = 0; i < states.rows(); ++i) {
    compute_features(states.row(i).data(), feature.data());
    batch.push(states.row(i).data(), feature.data());
  }
  batch.end_prefix();
  double cost = 0.0;
  evaluate(batch, &cost);
  return cost;
}

JointPathLength::JointPathLength(int dof) : dof_(dof) {
  if (dof < 1) throw std::invalid_argument("JointPathLength: dof must be at least 1, got " + std::to_string(dof));
}

double JointPathLength::edge_cost(const double* a, const double*, const double* b, const double*) const {
  double squared = 0.0;
  for (int i = 0; i < dof_; ++i) squared += (b[i] - a[i]) * (b[i] - a[i]);
  return std::sqrt(squared);
}

CartesianPathLength::CartesianPathLength(std::shared_ptr<const RobotModel> robot, const std::vector<std::string>& links)
    : robot_(std::move(robot)) {
  if (!robot_) throw std::invalid_argument("CartesianPathLength: robot is null");
  if (links.empty()) throw std::invalid_argument("CartesianPathLength: no links given");
  for (const auto& link : links) links_.push_back(robot_->link_index(link));
}

void CartesianPathLength::check_robot(const RobotModel& robot) const {
  Cost::check_robot(robot);
  check_same_joints(*robot_, robot, "cost 'cartesian_path_length'");
}

void CartesianPathLength::compute_features(const double* state, double* out) const {
  robot_->link_origins_unchecked(state, links_, out);
}

double CartesianPathLength::edge_cost(const double*, const double* feature_a, const double*, const double* feature_b) const {
  double total = 0.0;
  for (std::size_t k = 0; k < links_.size(); ++k) {
    total += (Eigen::Map<const Eigen::Vector3d>(feature_b + 3 * k) - Eigen::Map<const Eigen::Vector3d>(feature_a + 3 * k)).norm();
  }
  return total;
}

WeightedSumCost::WeightedSumCost(std::vector<std::pair<double, std::shared_ptr<const Cost>>> terms)
    : terms_(std::move(terms)) {
  if (terms_.empty()) throw std::invalid_argument("WeightedSumCost: no terms");
  for (const auto& [weight, term] : terms_) {
    if (!term) throw std::invalid_argument("WeightedSumCost: a term is null");
    if (!std::isfinite(weight)) throw std::invalid_argument("WeightedSumCost: weight of '" + term->name() + "' is not finite");
    feature_offsets_.push_back(feature_size_);
    feature_size_ += term->feature_size();
    additive_ = additive_ && term->is_additive();
    if (term->dof() == 0) continue;
    if (dof_ != 0 && term->dof() != dof_) {
      throw std::invalid_argument("WeightedSumCost: term " + std::to_string(feature_offsets_.size() - 1) + " ('" + term->name() +
                                  "') measures states of " + std::to_string(term->dof()) + " joints, an earlier term of " +
                                  std::to_string(dof_));
    }
    dof_ = term->dof();
  }
}

void WeightedSumCost::check_robot(const RobotModel& robot) const {
  for (std::size_t t = 0; t < terms_.size(); ++t) {
    try {
      terms_[t].second->check_robot(robot);
    } catch (const std::invalid_argument& error) {
      throw std::invalid_argument("WeightedSumCost term " + std::to_string(t) + ": " + error.what());
    }
  }
}

std::string WeightedSumCost::name() const {
  std::string name;
  for (const auto& [weight, term] : terms_) name += (name.empty() ? "" : " + ") + std::to_string(weight) + "·" + term->name();
  return name;
}

void WeightedSumCost::compute_features(const double* state, double* out) const {
  for (std::size_t t = 0; t < terms_.size(); ++t) terms_[t].second->compute_features(state, out + feature_offsets_[t]);
}

double WeightedSumCost::edge_cost(const double* a, const double* feature_a, const double* b, const double* feature_b) const {
  double total = 0.0;
  for (std::size_t t = 0; t < terms_.size(); ++t) {
    const int offset = feature_offsets_[t];
    total += terms_[t].first * terms_[t].second->edge_cost(a, feature_a + offset, b, feature_b + offset);
  }
  return total;
}

void WeightedSumCost::evaluate(const PrefixBatch& batch, double* out) const {
  if (terms_.size() == 1 && feature_size_ == terms_[0].second->feature_size()) {
    terms_[0].second->evaluate(batch, out);
    for (int i = 0; i < batch.size(); ++i) out[i] *= terms_[0].first;
    return;
  }
  // Each term sees the batch with only its own slice of the features.
  std::vector<double> term_out(static_cast<std::size_t>(batch.size()));
  for (int i = 0; i < batch.size(); ++i) out[i] = 0.0;
  for (std::size_t t = 0; t < terms_.size(); ++t) {
    const Cost& term = *terms_[t].second;
    PrefixBatch view(batch.dof(), term.feature_size(), batch.shared_workspace());
    for (int i = 0; i < batch.size(); ++i) {
      for (int j = 0; j < batch.length(i); ++j) view.push(batch.state(i, j), batch.feature(i, j) + feature_offsets_[t]);
      view.end_prefix();
    }
    term.evaluate(view, term_out.data());
    for (int i = 0; i < batch.size(); ++i) out[i] += terms_[t].first * term_out[i];
  }
}

bool WeightedSumCost::is_symmetric() const {
  return std::all_of(terms_.begin(), terms_.end(), [](const auto& t) { return t.second->is_symmetric(); });
}

bool WeightedSumCost::is_non_negative() const {
  return std::all_of(terms_.begin(), terms_.end(), [](const auto& t) { return t.first >= 0 && t.second->is_non_negative(); });
}

double WeightedSumCost::length_lower_bound() const {
  if (!is_non_negative()) return 0.0;  // a negative term could undercut the others' bounds
  double bound = 0.0;
  for (const auto& [weight, term] : terms_) bound += weight * term->length_lower_bound();
  return bound;
}

}  // namespace advplan
