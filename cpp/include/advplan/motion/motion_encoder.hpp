#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "advplan/model/robot_model.hpp"
#include "advplan/types.hpp"

namespace advplan {

/// What MotionEncoder::encode_prefix keeps from one call to the next: the previous prefix's rows
/// (a planner's prefixes share most of their nodes) and the memo of what is drawn inside each edge.
/// The caller owns it — a planner one per plan, freed with it (through its CostWorkspace) — so no
/// thread keeps it after its plan; it grows with the tree (the memo to 2 × 20,000 edges, ≈ 10–20 MB
/// on a 7-joint arm) and must not be shared by two threads at once. Any encoder may use it.
class PrefixScratch {
 public:
  PrefixScratch();
  ~PrefixScratch();
  PrefixScratch(PrefixScratch&&) noexcept;
  PrefixScratch& operator=(PrefixScratch&&) noexcept;
  /// Bytes of the buffers and memo it holds (what a plan's encoding keeps while it runs).
  std::size_t bytes() const;

 private:
  friend class MotionEncoder;
  struct State;
  std::unique_ptr<State> state_;
};

/// The motion representation r (docs/design.md). Each state of a key-point path (shoulder, elbow,
/// hand, …) becomes the unit directions of its consecutive key-point segments (elbow − shoulder,
/// hand − elbow, …); the direction path is resampled to K states equally spaced in its own arc
/// length (the summed change of all directions) and re-normalised: K × 3(m − 1) values. The same
/// rule serves demonstrations and planner paths, whatever their timing or density, and neither the
/// directions nor the resampling see segment lengths, so bodies of other proportions making the
/// same movement encode alike.
///
/// Optionally (Normalisation::MeanDirection, the paper's preprocessing for motion capture) the
/// encoded motion is rotated about its base so that its mean "hand direction" lies on +Z. The hand
/// direction of a state is the normalised sum of its unit segment directions (blind to lengths like
/// the rest of r), its mean is taken over the K resampled states, and the rotation is the smallest
/// one taking it to +Z. Applied inside r, it treats demonstrations and every planner prefix alike.
///
/// What r sees of a joint-space path is the motion the arm makes, not only its states: with an
/// edge step (radians, joint-space norm) every edge longer than it is drawn as equal pieces no
/// longer than it, and the key points of the drawn states are encoded. A planner path is a few
/// states 0.2–0.5 rad apart joined by straight joint-space edges, along which the elbow and hand
/// sweep arcs; drawn, a detour around an obstacle and a cut through it look different even when
/// their nodes nearly coincide. Planner prefixes in DiscriminatorCost are drawn by the same rule.
///
/// Degenerate input is handled explicitly: fewer than two states is an error; a motion whose
/// directions never change (zero arc length) gives K copies of its first state; a segment of zero
/// length (coincident key points) gets the zero vector as its direction.
class MotionEncoder {
 public:
  enum class Normalisation { None, MeanDirection };

  /// For key-point sequences given directly (motion capture): m key points per state.
  MotionEncoder(int num_key_points, int samples, Normalisation normalisation = Normalisation::None);
  /// For joint-space paths of a robot: key points are the origins of `key_links` (forward kinematics).
  /// edge_step: 0 encodes the states as given; > 0 draws every edge at that step first (radians).
  MotionEncoder(std::shared_ptr<const RobotModel> robot, const std::vector<std::string>& key_links, int samples,
                Normalisation normalisation = Normalisation::None, double edge_step = 0.0);

  /// This encoder, also seeing where the motion goes: `goal` (model frame, metres; e.g. the hand's
  /// position at the query's goal) appended to every state's key points, so that r gains, per
  /// sample, the unit direction from the last key point to the goal — how the hand approaches it,
  /// which directions along the motion alone cannot show. Its key links end in "goal" (what a weight
  /// file records, so a network trained without the goal is refused). Robot encoders only; throws
  /// std::invalid_argument for a non-finite goal or an encoder that has one already.
  std::shared_ptr<MotionEncoder> with_goal(const Eigen::Vector3d& goal) const;
  bool has_goal() const { return has_goal_; }
  const Eigen::Vector3d& goal() const { return goal_; }

  int samples() const { return samples_; }
  int num_key_points() const { return num_key_points_; }
  /// Values per resampled state: 3 (m − 1).
  int width() const { return 3 * (num_key_points_ - 1); }
  const std::vector<std::string>& key_links() const { return key_link_names_; }
  const std::shared_ptr<const RobotModel>& robot() const { return robot_; }
  static constexpr const char* resampling_rule() { return "direction_arc_length"; }
  Normalisation normalisation() const { return normalisation_; }
  /// Joint-space step at which edges are drawn (radians); 0: states as given.
  double edge_step() const { return edge_step_; }
  /// Pieces edge a → b is drawn as: ⌈‖b − a‖ / edge_step⌉ (at least 1; 1 without an edge step).
  int edge_pieces(const double* a, const double* b) const;
  /// The drawn path (see edge_step): its states, and in node_rows the row each input state landed on.
  RowMatrixXd drawn(const Eigen::Ref<const RowMatrixXd>& path, std::vector<int>* node_rows = nullptr) const;
  /// r of the path of n ≥ 2 states (n × dof) drawn at edge_step, into out (samples × width): what
  /// encode gives, to the bit, from the states' own key points (node_points, n × 3m, as the planner
  /// caches them). What is drawn inside an edge — its states' segment directions and the arc steps
  /// between them — is memoised per edge in `scratch`, so a planner that scores the same tree edges
  /// in many prefixes runs forward kinematics and normalises those directions once. No checks
  /// (planner use).
  template <class Scalar>
  void encode_prefix(const double* states, const double* node_points, int n, Scalar* out, PrefixScratch& scratch) const;
  /// "none" or "mean_direction": the name weight files record.
  static const char* normalisation_name(Normalisation normalisation);
  /// The inverse of normalisation_name; throws std::invalid_argument naming the valid ones.
  static Normalisation parse_normalisation(const std::string& name);

  /// Key points of a joint-space path (n × dof) → n × 3m (model frame, metres). Needs a robot.
  RowMatrixXd key_points(const Eigen::Ref<const RowMatrixXd>& path) const;
  /// Key points of one configuration into out[0 … 3m); no checks, no allocation (planner use).
  void key_points_of(const double* q, double* out) const;

  /// r of a key-point path (n × 3m, n ≥ 2) into out (samples × width, row-major floats or doubles),
  /// its buffers in `scratch` (a planner's, so that a prefix allocates nothing).
  template <class Scalar>
  void encode_key_points(const double* points, int n, Scalar* out, PrefixScratch& scratch) const;
  template <class Scalar>
  void encode_key_points(const double* points, int n, Scalar* out) const;
  RowMatrixXd encode_key_points(const Eigen::Ref<const RowMatrixXd>& points) const;
  /// r of a joint-space path (n × dof), drawn at edge_step.
  RowMatrixXd encode(const Eigen::Ref<const RowMatrixXd>& path) const;

 private:
  /// The unit directions of the key-point chain's segments (zero for a zero-length one): width() values.
  void chain_directions(const double* points, double* out) const;
  /// The arc step between two consecutive rows of directions: Σ_k ‖current_k − previous_k‖.
  double direction_step(const double* previous, const double* current) const;
  /// r from n rows of directions and their arc lengths: resampled to `samples` equal steps of arc,
  /// normalised as the encoder says.
  template <class Scalar>
  void encode_directions(const double* directions, const double* arc, int n, Scalar* out, std::vector<double>& resampled) const;

  std::shared_ptr<const RobotModel> robot_;
  std::vector<std::string> key_link_names_;
  std::vector<int> key_links_;
  int num_key_points_;
  int samples_;
  Normalisation normalisation_;
  double edge_step_ = 0.0;
  bool has_goal_ = false;
  Eigen::Vector3d goal_ = Eigen::Vector3d::Zero();
  std::uint64_t id_;  ///< names this encoder's entries in the per-thread edge memo
};

}  // namespace advplan
