#pragma once

#include <memory>
#include <string>
#include <vector>

#include "advplan/motion/motion_encoder.hpp"
#include "advplan/nn/discriminator_network.hpp"
#include "advplan/planning/cost.hpp"

namespace advplan {

/// φ maps D's probability that a motion is a demonstration to a cost the planner minimises.
enum class Phi { NegLog, OneMinus };  ///< −log D (default), 1 − D

/// The adversarial term: a node's cost-to-come is φ(D(r(path from the root))), or with several
/// networks (an ensemble, e.g. the last iterations' discriminators) the mean of their φ. Per node
/// it caches the key points (forward kinematics once per node); each batch of prefixes is encoded
/// once and scored in one forward pass per network. A single-state prefix (the root) costs 0.
class DiscriminatorCost final : public Cost {
 public:
  /// Throws std::invalid_argument when the network was not made for this encoder (samples, width,
  /// key links, resampling rule), naming what differs.
  ///
  /// Key points match by link name, or — to carry a network to another arm, deliberately — by role:
  /// `roles` says which part of the body (e.g. "shoulder", "elbow", "wrist") each of the encoder's
  /// key links plays, and must equal the roles the network was trained with (its metadata's
  /// `key_roles`, in order); the links' names may then differ.
  DiscriminatorCost(std::shared_ptr<const MotionEncoder> encoder, std::shared_ptr<const DiscriminatorNetwork> network,
                    Phi phi = Phi::NegLog, std::vector<std::string> roles = {});
  /// The mean φ over the networks (at least one; each checked as above).
  DiscriminatorCost(std::shared_ptr<const MotionEncoder> encoder,
                    std::vector<std::shared_ptr<const DiscriminatorNetwork>> networks, Phi phi = Phi::NegLog,
                    std::vector<std::string> roles = {});

  std::string name() const override { return "discriminator"; }
  int dof() const override { return encoder_->robot()->dof(); }
  /// Also refuses a problem whose robot is not the encoder's (other joints), naming both.
  void check_robot(const RobotModel& robot) const override;
  int feature_size() const override { return 3 * encoder_->num_key_points(); }
  void compute_features(const double* state, double* out) const override { encoder_->key_points_of(state, out); }
  void evaluate(const PrefixBatch& batch, double* out) const override;
  bool is_non_negative() const override { return true; }  ///< −log D ≥ 0 and 1 − D ≥ 0

  Phi phi() const { return phi_; }
  std::size_t networks() const { return networks_.size(); }
  /// The roles the key points were matched by, or empty when matched by link name.
  const std::vector<std::string>& roles() const { return roles_; }
  static double apply_phi(Phi phi, float logit);

 private:
  void check(const DiscriminatorNetwork& network) const;

  std::shared_ptr<const MotionEncoder> encoder_;
  std::vector<std::shared_ptr<const DiscriminatorNetwork>> networks_;
  Phi phi_;
  std::vector<std::string> roles_;
};

}  // namespace advplan
