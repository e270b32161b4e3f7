#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "advplan/model/robot_model.hpp"
#include "advplan/planning/cost.hpp"

namespace advplan {

/// The motion representation r of DESIGN.md. Each state of a key-point path (shoulder, elbow,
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
/// Degenerate input is handled explicitly: fewer than two states is an error; a motion whose
/// directions never change (zero arc length) gives K copies of its first state; a segment of zero
/// length (coincident key points) gets the zero vector as its direction.
class MotionEncoder {
 public:
  enum class Normalisation { None, MeanDirection };

  /// For key-point sequences given directly (motion capture): m key points per state.
  MotionEncoder(int num_key_points, int samples, Normalisation normalisation = Normalisation::None);
  /// For joint-space paths of a robot: key points are the origins of `key_links` (forward kinematics).
  MotionEncoder(std::shared_ptr<const RobotModel> robot, const std::vector<std::string>& key_links, int samples,
                Normalisation normalisation = Normalisation::None);

  int samples() const { return samples_; }
  int num_key_points() const { return num_key_points_; }
  /// Values per resampled state: 3 (m − 1).
  int width() const { return 3 * (num_key_points_ - 1); }
  const std::vector<std::string>& key_links() const { return key_link_names_; }
  const std::shared_ptr<const RobotModel>& robot() const { return robot_; }
  static constexpr const char* resampling_rule() { return "direction_arc_length"; }
  Normalisation normalisation() const { return normalisation_; }
  /// "none" or "mean_direction": the name weight files record.
  static const char* normalisation_name(Normalisation normalisation);
  /// The inverse of normalisation_name; throws std::invalid_argument naming the valid ones.
  static Normalisation parse_normalisation(const std::string& name);

  /// Key points of a joint-space path (n × dof) → n × 3m (model frame, metres). Needs a robot.
  RowMatrixXd key_points(const Eigen::Ref<const RowMatrixXd>& path) const;
  /// Key points of one configuration into out[0 … 3m); no checks, no allocation (planner use).
  void key_points_of(const double* q, double* out) const;

  /// r of a key-point path (n × 3m, n ≥ 2) into out (samples × width, row-major floats or doubles).
  template <class Scalar>
  void encode_key_points(const double* points, int n, Scalar* out) const;
  RowMatrixXd encode_key_points(const Eigen::Ref<const RowMatrixXd>& points) const;
  /// r of a joint-space path (n × dof).
  RowMatrixXd encode(const Eigen::Ref<const RowMatrixXd>& path) const;

 private:
  std::shared_ptr<const RobotModel> robot_;
  std::vector<std::string> key_link_names_;
  std::vector<int> key_links_;
  int num_key_points_;
  int samples_;
  Normalisation normalisation_;
};

}  // namespace advplan
