#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "advplan/model/robot_model.hpp"
#include "advplan/types.hpp"

namespace advplan {

/// What costs keep between their calls within one plan — buffers, caches such as the encoder's
/// drawn-edge memo — one slot per cost object. A planner owns one per plan and passes it down with
/// every batch, so it is freed with the planner and never shared between threads (plan_many's
/// threads each plan with their own). Before it, such scratch was thread_local and lived as long
/// as its thread.
class CostWorkspace {
 public:
  /// The slot of `owner` (a cost's `this`), made on first use; an owner always asks for one type.
  template <class T>
  T& get(const void* owner) {
    std::shared_ptr<void>& slot = slots_[owner];
    if (!slot) slot = std::make_shared<T>();
    return *static_cast<T*>(slot.get());
  }

 private:
  std::unordered_map<const void*, std::shared_ptr<void>> slots_;
};

/// Candidate paths, each from the tree's root: their states and the per-state features a cost
/// asked for (cached per tree node, so forward kinematics runs once per node), and the plan's
/// CostWorkspace (a batch made without one has its own).
class PrefixBatch {
 public:
  PrefixBatch(int dof, int feature_size, std::shared_ptr<CostWorkspace> workspace = nullptr)
      : dof_(dof), feature_size_(feature_size), workspace_(workspace ? std::move(workspace) : std::make_shared<CostWorkspace>()) {}

  int dof() const { return dof_; }
  int feature_size() const { return feature_size_; }
  int size() const { return static_cast<int>(offsets_.size()) - 1; }
  /// Number of states of prefix i.
  int length(int i) const { return offsets_[i + 1] - offsets_[i]; }
  const double* state(int i, int j) const { return states_.data() + static_cast<std::size_t>(offsets_[i] + j) * dof_; }
  const double* feature(int i, int j) const {
    return features_.data() + static_cast<std::size_t>(offsets_[i] + j) * feature_size_;
  }
  /// All states of prefix i, as a (length × dof) row-major block.
  Eigen::Map<const RowMatrixXd> states(int i) const { return {state(i, 0), length(i), dof_}; }
  Eigen::Map<const RowMatrixXd> features(int i) const { return {feature(i, 0), length(i), feature_size_}; }
  /// The plan's scratch for the costs that score this batch (mutable through a const batch: it
  /// holds no part of the batch's value).
  CostWorkspace& workspace() const { return *workspace_; }
  const std::shared_ptr<CostWorkspace>& shared_workspace() const { return workspace_; }

  void clear() {
    states_.clear();
    features_.clear();
    offsets_.assign(1, 0);
  }
  /// Appends one state to the prefix being built; end_prefix() closes it.
  void push(const double* state, const double* feature) {
    states_.insert(states_.end(), state, state + dof_);
    if (feature_size_ > 0) features_.insert(features_.end(), feature, feature + feature_size_);
    ++open_length_;
  }
  void end_prefix() {
    offsets_.push_back(offsets_.back() + open_length_);
    open_length_ = 0;
  }

 private:
  int dof_;
  int feature_size_;
  std::shared_ptr<CostWorkspace> workspace_;
  int open_length_ = 0;
  std::vector<double> states_;
  std::vector<double> features_;
  std::vector<int> offsets_{0};
};

/// An objective over paths: a node's cost-to-come is a function of its whole path from the root.
///
/// Costs that are sums of edge costs say so (is_additive) and give edge_cost: the planner then
/// updates costs incrementally. Others are evaluated on whole prefixes, many in one call.
/// Implementations must be thread-safe: one cost object serves every thread of plan_many.
class Cost {
 public:
  virtual ~Cost() = default;
  virtual std::string name() const = 0;

  /// How many joint values a state has for this cost; 0 when it takes states of any size (it only
  /// compares states as a whole, e.g. a PythonCost given no dof). A cost never reads past dof().
  virtual int dof() const = 0;
  /// Throws std::invalid_argument, naming what differs, unless the cost measures states of this
  /// robot: its dof() (unless 0), and for costs that run forward kinematics, a robot with the same
  /// active joints. Both planners call it on every problem (check_planning_input).
  virtual void check_robot(const RobotModel& robot) const;

  /// Values the cost wants per state (e.g. key-point positions), computed once per tree node.
  virtual int feature_size() const { return 0; }
  virtual void compute_features(const double* state, double* out) const;

  virtual bool is_additive() const { return false; }
  /// For additive costs: the cost of the straight edge a → b (with their features).
  virtual double edge_cost(const double* a, const double* feature_a, const double* b, const double* feature_b) const;
  /// True when edge_cost(a, b) equals edge_cost(b, a) to the bit, so that a planner may use one for
  /// the other (RRT* rewires along the edges it has just priced the other way).
  virtual bool is_symmetric() const { return false; }
  /// True when edge_cost(a, b) is exactly √(Σᵢ (bᵢ − aᵢ)²), summed in index order: the planner then
  /// takes it from the squared distances its neighbour search has already summed that way.
  virtual bool is_joint_distance() const { return false; }

  /// Cost-to-come of every prefix in the batch, into out[0 … batch.size()). The default sums
  /// edge costs (for additive costs).
  virtual void evaluate(const PrefixBatch& batch, double* out) const;

  /// The cost of one whole path (N × dof(), or N × any for a cost of dof() 0): computes features,
  /// then evaluate (with `workspace`, a planner's, or one of its own). Throws std::invalid_argument
  /// for a path of another width, empty or not finite.
  double evaluate_path(const Eigen::Ref<const RowMatrixXd>& path, std::shared_ptr<CostWorkspace> workspace = nullptr) const;

  /// A c ≥ 0 with cost(path) ≥ c · (joint-space length of the path) for every path; 0 when no such
  /// bound is known. With c > 0 the planner, once it has a solution, samples only where a cheaper
  /// path can pass (informed sampling).
  virtual double length_lower_bound() const { return 0.0; }
  /// True when no path costs less than zero, so that a sum keeps its other terms' length bounds.
  virtual bool is_non_negative() const { return false; }
};

/// Length of the path in joint space: Σ ‖s_{i+1} − s_i‖₂ (radians, metres for prismatic joints).
class JointPathLength final : public Cost {
 public:
  /// dof ≥ 1: the number of joints summed (the robot's, which the planners check).
  explicit JointPathLength(int dof);
  std::string name() const override { return "joint_path_length"; }
  int dof() const override { return dof_; }
  bool is_additive() const override { return true; }
  double edge_cost(const double* a, const double*, const double* b, const double*) const override;
  bool is_symmetric() const override { return true; }  ///< (b_i − a_i)² = (a_i − b_i)², summed in one order
  bool is_joint_distance() const override { return true; }
  double length_lower_bound() const override { return 1.0; }
  bool is_non_negative() const override { return true; }

 private:
  int dof_;
};

/// Length of the paths traced by key links in the model frame, summed over the links (metres).
class CartesianPathLength final : public Cost {
 public:
  CartesianPathLength(std::shared_ptr<const RobotModel> robot, const std::vector<std::string>& links);
  std::string name() const override { return "cartesian_path_length"; }
  int dof() const override { return robot_->dof(); }
  void check_robot(const RobotModel& robot) const override;
  int feature_size() const override { return 3 * static_cast<int>(links_.size()); }
  void compute_features(const double* state, double* out) const override;
  bool is_additive() const override { return true; }
  double edge_cost(const double*, const double* feature_a, const double*, const double* feature_b) const override;
  bool is_symmetric() const override { return true; }
  bool is_non_negative() const override { return true; }

 private:
  std::shared_ptr<const RobotModel> robot_;
  std::vector<int> links_;
};

/// Σ weight_i · term_i. Additive when every term is; with non-negative weights and terms, its
/// length bound is Σ weight_i · (term_i's bound).
class WeightedSumCost final : public Cost {
 public:
  /// Throws std::invalid_argument when two terms measure states of different sizes.
  explicit WeightedSumCost(std::vector<std::pair<double, std::shared_ptr<const Cost>>> terms);
  std::string name() const override;
  int dof() const override { return dof_; }  ///< the terms' (0 when every term takes any size)
  void check_robot(const RobotModel& robot) const override;
  int feature_size() const override { return feature_size_; }
  void compute_features(const double* state, double* out) const override;
  bool is_additive() const override { return additive_; }
  double edge_cost(const double* a, const double* feature_a, const double* b, const double* feature_b) const override;
  bool is_symmetric() const override;
  void evaluate(const PrefixBatch& batch, double* out) const override;
  double length_lower_bound() const override;
  bool is_non_negative() const override;
  const std::vector<std::pair<double, std::shared_ptr<const Cost>>>& terms() const { return terms_; }

 private:
  std::vector<std::pair<double, std::shared_ptr<const Cost>>> terms_;
  std::vector<int> feature_offsets_;
  int feature_size_ = 0;
  int dof_ = 0;
  bool additive_ = true;
};

/// Throws std::invalid_argument unless `cost_robot` (the robot a cost runs forward kinematics on)
/// has the same active joints, in order, as `robot` (the problem's): a model loaded twice, or with
/// other collision geometry, passes; another arm with as many joints does not. `who` starts the
/// message.
void check_same_joints(const RobotModel& cost_robot, const RobotModel& robot, const std::string& who);

}  // namespace advplan
