#include "advplan/planning/discriminator_cost.hpp"

#include <cmath>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <stdexcept>

namespace advplan {

namespace {

std::string step_text(double step) {
  std::ostringstream text;
  text << step << " rad";
  return text.str();
}

}  // namespace

DiscriminatorCost::DiscriminatorCost(std::shared_ptr<const MotionEncoder> encoder,
                                     std::shared_ptr<const DiscriminatorNetwork> network, Phi phi,
                                     std::vector<std::string> roles)
    : DiscriminatorCost(std::move(encoder), std::vector<std::shared_ptr<const DiscriminatorNetwork>>{std::move(network)}, phi,
                        std::move(roles)) {}

DiscriminatorCost::DiscriminatorCost(std::shared_ptr<const MotionEncoder> encoder,
                                     std::vector<std::shared_ptr<const DiscriminatorNetwork>> networks, Phi phi,
                                     std::vector<std::string> roles)
    : encoder_(std::move(encoder)), networks_(std::move(networks)), phi_(phi), roles_(std::move(roles)) {
  if (!encoder_) throw std::invalid_argument("DiscriminatorCost: encoder is null");
  if (!encoder_->robot()) throw std::invalid_argument("DiscriminatorCost: the encoder needs a robot (key links)");
  if (networks_.empty()) throw std::invalid_argument("DiscriminatorCost: no network");
  if (!roles_.empty() && roles_.size() != encoder_->key_links().size()) {
    throw std::invalid_argument("DiscriminatorCost: " + std::to_string(roles_.size()) + " roles " + nlohmann::json(roles_).dump() +
                                " for the encoder's " + std::to_string(encoder_->key_links().size()) + " key links " +
                                nlohmann::json(encoder_->key_links()).dump() + "; give one role per key link, in order");
  }
  for (const auto& network : networks_) {
    if (!network) throw std::invalid_argument("DiscriminatorCost: a network is null");
    check(*network);
  }
}

void DiscriminatorCost::check_robot(const RobotModel& robot) const {
  Cost::check_robot(robot);
  check_same_joints(*encoder_->robot(), robot, "cost 'discriminator' (its encoder)");
}

void DiscriminatorCost::check(const DiscriminatorNetwork& network) const {
  if (network.samples() != encoder_->samples() || network.width() != encoder_->width()) {
    throw std::invalid_argument("DiscriminatorCost: the network takes " + std::to_string(network.samples()) + " × " +
                                std::to_string(network.width()) + " inputs, the encoder makes " +
                                std::to_string(encoder_->samples()) + " × " + std::to_string(encoder_->width()));
  }
  const auto& meta = network.metadata();
  const auto rule = meta.find("resampling");
  if (rule == meta.end() || rule->second != MotionEncoder::resampling_rule()) {
    throw std::invalid_argument(std::string("DiscriminatorCost: the network was trained with resampling '") +
                                (rule == meta.end() ? "?" : rule->second) + "', the encoder uses '" +
                                MotionEncoder::resampling_rule() + "'");
  }
  // Files written before normalisation existed carry no entry: they were trained without one.
  const auto normalisation = meta.find("normalisation");
  const std::string trained_normalisation = normalisation == meta.end() ? "none" : normalisation->second;
  if (trained_normalisation != MotionEncoder::normalisation_name(encoder_->normalisation())) {
    throw std::invalid_argument("DiscriminatorCost: the network was trained with normalisation '" + trained_normalisation +
                                "', the encoder uses '" + MotionEncoder::normalisation_name(encoder_->normalisation()) + "'");
  }
  // Files written before edges were drawn carry no entry: they saw the states as given.
  const auto step = meta.find("edge_step");
  double trained_step = 0.0;
  if (step != meta.end()) {
    char* end = nullptr;
    trained_step = std::strtod(step->second.c_str(), &end);
    if (step->second.empty() || *end != '\0' || !std::isfinite(trained_step) || trained_step < 0) {
      throw std::invalid_argument("DiscriminatorCost: metadata 'edge_step' is not a number ≥ 0: '" + step->second + "'");
    }
  }
  if (trained_step != encoder_->edge_step()) {
    throw std::invalid_argument("DiscriminatorCost: the network was trained on motions drawn at edge_step " + step_text(trained_step) +
                                ", the encoder draws at " + step_text(encoder_->edge_step()));
  }
  // Key points by name: a network trained on the hand is no use on the wrist, however many there are.
  // By role where the caller says so: the same parts of another body, under other names.
  const auto names = [&meta](const char* key) -> std::optional<std::vector<std::string>> {
    const auto entry = meta.find(key);
    if (entry == meta.end()) return std::nullopt;
    try {
      return nlohmann::json::parse(entry->second).get<std::vector<std::string>>();
    } catch (const nlohmann::json::exception&) {
      throw std::invalid_argument(std::string("DiscriminatorCost: metadata '") + key + "' is not a JSON list of names: '" +
                                  entry->second + "'");
    }
  };
  const auto trained = names("key_links");
  if (!trained) throw std::invalid_argument("DiscriminatorCost: the weights file names no 'key_links' (metadata)");
  const auto trained_roles = names("key_roles");
  const std::string of_network = "the network was trained on key links " + nlohmann::json(*trained).dump() +
                                 (trained_roles ? " as roles " + nlohmann::json(*trained_roles).dump() : "");
  if (roles_.empty()) {
    if (*trained != encoder_->key_links()) {
      throw std::invalid_argument("DiscriminatorCost: " + of_network + ", the encoder uses " +
                                  nlohmann::json(encoder_->key_links()).dump() +
                                  (trained_roles ? "; to use it with other links, say which role each plays (roles=)" : ""));
    }
    return;
  }
  if (!trained_roles) {
    throw std::invalid_argument("DiscriminatorCost: roles " + nlohmann::json(roles_).dump() + " given, but " + of_network +
                                " and records no roles ('key_roles'): it can be used only with those links");
  }
  if (*trained_roles != roles_) {
    throw std::invalid_argument("DiscriminatorCost: " + of_network + ", the encoder's key links " +
                                nlohmann::json(encoder_->key_links()).dump() + " are given as roles " +
                                nlohmann::json(roles_).dump());
  }
}

double DiscriminatorCost::apply_phi(Phi phi, float logit) {
  const double z = logit;
  if (phi == Phi::OneMinus) return 1.0 - 1.0 / (1.0 + std::exp(-z));
  // −log σ(z) = softplus(−z), computed without overflow for either sign.
  return z > 0 ? std::log1p(std::exp(-z)) : -z + std::log1p(std::exp(z));
}

void DiscriminatorCost::evaluate(const PrefixBatch& batch, double* out) const {
  const int n = batch.size();
  const int per_input = encoder_->samples() * encoder_->width();
  // This cost's scratch for the plan (see CostWorkspace).
  struct Scratch {
    PrefixScratch encoding;
    DiscriminatorNetwork::Activations activations;
    std::vector<float> inputs, logits;
    std::vector<int> scored;
    std::vector<double> sums;
  };
  Scratch& scratch = batch.workspace().get<Scratch>(this);
  auto& [encoding, activations, inputs, logits, scored, sums] = scratch;
  scored.clear();
  inputs.resize(static_cast<std::size_t>(n) * per_input);
  for (int i = 0; i < n; ++i) {
    if (batch.length(i) < 2) {
      out[i] = 0.0;
      continue;
    }
    float* input = inputs.data() + scored.size() * per_input;
    if (encoder_->edge_step() > 0) {  // the motion along the edges, as the training data saw it
      encoder_->encode_prefix(batch.state(i, 0), batch.feature(i, 0), batch.length(i), input, encoding);
    } else {
      encoder_->encode_key_points(batch.feature(i, 0), batch.length(i), input, encoding);
    }
    scored.push_back(i);
  }
  logits.resize(scored.size());
  sums.assign(scored.size(), 0.0);
  for (const auto& network : networks_) {  // in order, so the sum's rounding is fixed
    network->forward(inputs.data(), static_cast<int>(scored.size()), logits.data(), activations);
    for (std::size_t j = 0; j < scored.size(); ++j) sums[j] += apply_phi(phi_, logits[j]);
  }
  for (std::size_t j = 0; j < scored.size(); ++j) out[scored[j]] = sums[j] / static_cast<double>(networks_.size());
}

}  // namespace advplan
