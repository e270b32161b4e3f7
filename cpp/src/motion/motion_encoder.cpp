#include "advplan/motion/motion_encoder.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <unordered_map>

namespace advplan {

namespace {

std::uint64_t next_encoder_id() {
  static std::atomic<std::uint64_t> next{1};
  return next.fetch_add(1);
}

/// Whether the edge a → b is drawn from a (else from b): the lexicographically smaller end (a ≤ b),
/// so that an edge and its reverse are drawn through the very same states, bit for bit.
bool drawn_from_a(const double* a, const double* b, int dof) { return !std::lexicographical_compare(b, b + dof, a, a + dof); }

/// a + (k / pieces)(b − a), as drawn from `from` towards `to`.
void interpolate(const double* from, const double* to, int k, int pieces, int dof, double* q) {
  const double t = static_cast<double>(k) / pieces;
  for (int j = 0; j < dof; ++j) q[j] = from[j] + t * (to[j] - from[j]);
}

/// State k of the `pieces` an edge a → b is drawn as (0 < k < pieces), computed from the edge's
/// smaller end (drawn_from_a). The one rule for every drawn state, for the encoder's own paths and
/// the planner's prefixes.
void edge_state(const double* a, const double* b, int k, int pieces, int dof, double* q) {
  if (drawn_from_a(a, b, dof)) {
    interpolate(a, b, k, pieces, dof, q);
  } else {
    interpolate(b, a, pieces - k, pieces, dof, q);
  }
}

/// What is drawn inside edges (encode_prefix), per thread, in the order from the edge's smaller
/// end: key = encoder id and the two states, smaller first, bit for bit — so a planner's candidate
/// edge parent → new and the rewiring edge new → neighbour share an entry. The values are a pure
/// function of the key, so the memo never changes a result, only how often forward kinematics and
/// the normalising run.
/// Two generations: when the newer fills up the older is dropped, so edges still in use (the
/// tree's) survive and one-off candidates age out.
struct EdgeMemo {
  struct Hash {
    std::size_t operator()(const std::vector<double>& key) const {
      std::uint64_t h = 1469598103934665603ull;
      for (double v : key) {
        std::uint64_t bits;
        std::memcpy(&bits, &v, sizeof bits);
        h = (h ^ bits) * 1099511628211ull;
      }
      return static_cast<std::size_t>(h ^ (h >> 29));
    }
  };
  using Entries = std::unordered_map<std::vector<double>, std::vector<double>, Hash>;
  static constexpr std::size_t kMaxEntries = 20000;  // per generation: ≈ 10–20 MB per thread on a 7-joint arm
  Entries newer, older;
  std::vector<double> key;

  /// The entry for `key`, or null.
  const std::vector<double>* find() {
    if (const auto hit = newer.find(key); hit != newer.end()) return &hit->second;
    const auto hit = older.find(key);
    if (hit == older.end()) return nullptr;
    return &insert(std::move(hit->second));  // still in use: keep it
  }
  const std::vector<double>& insert(std::vector<double> values) {
    if (newer.size() >= kMaxEntries) {
      older = std::move(newer);
      newer = Entries();
    }
    return newer.insert_or_assign(key, std::move(values)).first->second;
  }
};

}  // namespace

MotionEncoder::MotionEncoder(int num_key_points, int samples, Normalisation normalisation)
    : num_key_points_(num_key_points), samples_(samples), normalisation_(normalisation), id_(next_encoder_id()) {
  if (num_key_points < 2) throw std::invalid_argument("MotionEncoder: need at least 2 key points, got " + std::to_string(num_key_points));
  if (samples < 2) throw std::invalid_argument("MotionEncoder: need at least 2 samples, got " + std::to_string(samples));
}

MotionEncoder::MotionEncoder(std::shared_ptr<const RobotModel> robot, const std::vector<std::string>& key_links, int samples,
                             Normalisation normalisation, double edge_step)
    : MotionEncoder(static_cast<int>(key_links.size()), samples, normalisation) {
  if (!robot) throw std::invalid_argument("MotionEncoder: robot is null");
  if (!(edge_step >= 0) || !std::isfinite(edge_step)) {
    throw std::invalid_argument("MotionEncoder: edge_step must be finite and ≥ 0 (radians), got " + std::to_string(edge_step));
  }
  edge_step_ = edge_step;
  robot_ = std::move(robot);
  key_link_names_ = key_links;
  for (const auto& link : key_links) key_links_.push_back(robot_->link_index(link));
}

std::shared_ptr<MotionEncoder> MotionEncoder::with_goal(const Eigen::Vector3d& goal) const {
  if (!robot_) throw std::invalid_argument("MotionEncoder::with_goal: a key-point encoder has no robot; append the goal to the key points");
  if (has_goal_) throw std::invalid_argument("MotionEncoder::with_goal: the encoder has a goal already");
  if (!goal.allFinite()) throw std::invalid_argument("MotionEncoder::with_goal: goal contains NaN or infinity");
  auto out = std::make_shared<MotionEncoder>(*this);
  out->has_goal_ = true;
  out->goal_ = goal;
  out->num_key_points_ = num_key_points_ + 1;
  out->key_link_names_.push_back("goal");
  out->id_ = next_encoder_id();  // its memo entries are its own: the directions include the goal's
  return out;
}

const char* MotionEncoder::normalisation_name(Normalisation normalisation) {
  return normalisation == Normalisation::MeanDirection ? "mean_direction" : "none";
}

MotionEncoder::Normalisation MotionEncoder::parse_normalisation(const std::string& name) {
  if (name == "none") return Normalisation::None;
  if (name == "mean_direction") return Normalisation::MeanDirection;
  throw std::invalid_argument("unknown normalisation '" + name + "' (expected 'none' or 'mean_direction')");
}

namespace {

/// The smallest rotation taking the unit vector u to +Z (a half turn about X when u = −Z).
Eigen::Matrix3d rotation_onto_z(const Eigen::Vector3d& u) {
  const Eigen::Vector3d z = Eigen::Vector3d::UnitZ();
  if (u.dot(z) < -1.0 + 1e-12) return Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  return Eigen::Quaterniond::FromTwoVectors(u, z).toRotationMatrix();
}

}  // namespace

struct PrefixScratch::State {
  /// The previous call's prefix: its rows up to a node depend on nothing but the states and key
  /// points up to that node (and the encoder), so the rows of the nodes a prefix shares with it,
  /// from the root on, are kept. A planner's batches share most of their nodes: every rewiring
  /// candidate is the new node's path plus one edge, and candidate parents share ancestors.
  struct Previous {
    std::uint64_t encoder = 0;  ///< id_ of the encoder that wrote the rows (0: none)
    std::vector<double> states, points;
    std::vector<int> node_row, pieces_of;  ///< per node its row; per edge its pieces
  } previous;
  std::vector<double> directions, arc, q, points, resampled;
  EdgeMemo memo;
};

PrefixScratch::PrefixScratch() : state_(std::make_unique<State>()) {}
PrefixScratch::~PrefixScratch() = default;
PrefixScratch::PrefixScratch(PrefixScratch&&) noexcept = default;
PrefixScratch& PrefixScratch::operator=(PrefixScratch&&) noexcept = default;

std::size_t PrefixScratch::bytes() const {
  const State& s = *state_;
  const auto doubles = [](const std::vector<double>& v) { return v.capacity() * sizeof(double); };
  std::size_t total = doubles(s.previous.states) + doubles(s.previous.points) + doubles(s.directions) + doubles(s.arc) +
                      doubles(s.q) + doubles(s.points) + doubles(s.resampled) + doubles(s.memo.key) +
                      (s.previous.node_row.capacity() + s.previous.pieces_of.capacity()) * sizeof(int);
  for (const auto* entries : {&s.memo.newer, &s.memo.older}) {
    total += entries->bucket_count() * sizeof(void*);
    for (const auto& [key, values] : *entries) total += doubles(key) + doubles(values) + 4 * sizeof(void*);
  }
  return total;
}

void MotionEncoder::key_points_of(const double* q, double* out) const {
  robot_->link_origins_unchecked(q, key_links_, out);
  if (has_goal_) Eigen::Map<Eigen::Vector3d>(out + 3 * key_links_.size()) = goal_;
}

int MotionEncoder::edge_pieces(const double* a, const double* b) const {
  if (edge_step_ <= 0) return 1;
  const int dof = robot_->dof();
  double squared = 0.0;
  for (int j = 0; j < dof; ++j) squared += (b[j] - a[j]) * (b[j] - a[j]);
  // Bounded so that a corrupt path cannot ask for billions of states.
  return static_cast<int>(std::clamp(std::ceil(std::sqrt(squared) / edge_step_), 1.0, 1e6));
}

RowMatrixXd MotionEncoder::drawn(const Eigen::Ref<const RowMatrixXd>& path, std::vector<int>* node_rows) const {
  if (!robot_) throw std::invalid_argument("MotionEncoder: this encoder takes key points, not joint-space paths (no robot)");
  if (path.cols() != robot_->dof()) {
    throw std::invalid_argument("path has " + std::to_string(path.cols()) + " columns, expected " + std::to_string(robot_->dof()));
  }
  if (!path.allFinite()) throw std::invalid_argument("path contains NaN or infinity");
  const RowMatrixXd nodes = path;
  std::vector<int> pieces;
  long long rows = nodes.rows() > 0 ? 1 : 0;
  for (Eigen::Index i = 0; i + 1 < nodes.rows(); ++i) {
    pieces.push_back(edge_pieces(nodes.row(i).data(), nodes.row(i + 1).data()));
    rows += pieces.back();
  }
  if (rows > 10'000'000) throw std::invalid_argument("path drawn at edge_step " + std::to_string(edge_step_) + " would have " + std::to_string(rows) + " states");
  RowMatrixXd out(rows, nodes.cols());
  if (node_rows) node_rows->assign(1, 0);
  Eigen::Index row = 0;
  if (nodes.rows() > 0) out.row(row++) = nodes.row(0);
  for (Eigen::Index i = 0; i + 1 < nodes.rows(); ++i) {
    for (int k = 1; k < pieces[i]; ++k, ++row) {
      edge_state(nodes.row(i).data(), nodes.row(i + 1).data(), k, pieces[i], static_cast<int>(nodes.cols()), out.row(row).data());
    }
    out.row(row++) = nodes.row(i + 1);
    if (node_rows) node_rows->push_back(static_cast<int>(row - 1));
  }
  return out;
}

template <class Scalar>
void MotionEncoder::encode_prefix(const double* states, const double* node_points, int n, Scalar* out,
                                  PrefixScratch& scratch) const {
  const int dof = robot_->dof();
  const int stride = 3 * num_key_points_;
  const int w = width();
  PrefixScratch::State& state = *scratch.state_;
  auto& previous = state.previous;
  auto& directions = state.directions;
  auto& arc = state.arc;
  auto& q = state.q;
  auto& points = state.points;
  auto& memo = state.memo;
  int shared = 0;  // leading nodes the same as the previous prefix's, bit for bit
  if (previous.encoder == id_) {
    const int before = static_cast<int>(previous.node_row.size());
    const std::size_t state_bytes = static_cast<std::size_t>(dof) * sizeof(double), point_bytes = static_cast<std::size_t>(stride) * sizeof(double);
    while (shared < std::min(n, before) &&
           std::memcmp(states + static_cast<std::ptrdiff_t>(shared) * dof, previous.states.data() + static_cast<std::ptrdiff_t>(shared) * dof, state_bytes) == 0 &&
           std::memcmp(node_points + static_cast<std::ptrdiff_t>(shared) * stride, previous.points.data() + static_cast<std::ptrdiff_t>(shared) * stride, point_bytes) == 0) {
      ++shared;
    }
  }
  std::vector<int>& pieces_of = previous.pieces_of;  // per edge; the shared edges' stay
  pieces_of.resize(static_cast<std::size_t>(std::max(n - 1, 0)));
  int rows = 1;
  for (int i = 0; i + 1 < n; ++i) {
    if (i + 1 >= shared) pieces_of[i] = edge_pieces(states + i * dof, states + (i + 1) * dof);
    rows += pieces_of[i];
  }
  previous.encoder = 0;  // until the rows are all written (a throw below must not leave half of them)
  previous.states.assign(states, states + static_cast<std::ptrdiff_t>(n) * dof);
  previous.points.assign(node_points, node_points + static_cast<std::ptrdiff_t>(n) * stride);
  previous.node_row.resize(static_cast<std::size_t>(n));
  directions.resize(static_cast<std::size_t>(rows) * w);  // keeps the shared rows
  arc.resize(static_cast<std::size_t>(rows));
  q.resize(dof);
  points.resize(stride);
  if (shared == 0) {
    chain_directions(node_points, directions.data());
    arc[0] = 0.0;
    previous.node_row[0] = 0;
    shared = 1;
  }
  int row = previous.node_row[shared - 1] + 1;
  for (int i = shared - 1; i + 1 < n; ++i) {
    const double* a = states + i * dof;
    const double* b = a + dof;
    const int pieces = pieces_of[i];
    double* end_row = directions.data() + static_cast<std::ptrdiff_t>(row + pieces - 1) * w;
    chain_directions(node_points + (i + 1) * stride, end_row);
    if (pieces == 1) {
      arc[row] = arc[row - 1] + direction_step(end_row - w, end_row);
      previous.node_row[i + 1] = row;
      ++row;
      continue;
    }
    // Inside the edge: the drawn states' directions and the steps between consecutive rows (the
    // ends' included), memoised from the smaller end; an edge drawn the other way takes them in
    // reverse (a step is the same both ways: ‖x − y‖ = ‖y − x‖, to the bit).
    const bool forward = drawn_from_a(a, b, dof);
    const double* from = forward ? a : b;
    const double* to = forward ? b : a;
    memo.key.assign(1, static_cast<double>(id_));  // exact as a double below 2^53 encoders
    memo.key.insert(memo.key.end(), from, from + dof);
    memo.key.insert(memo.key.end(), to, to + dof);
    const std::vector<double>* entry = memo.find();
    if (entry == nullptr) {
      // [(pieces − 1) × w inner directions][pieces steps], rows in the order from → to.
      std::vector<double> drawn(static_cast<std::size_t>(pieces - 1) * w + pieces);
      const double* start_row = end_row - static_cast<std::ptrdiff_t>(pieces) * w;  // node i's directions
      double* steps = drawn.data() + static_cast<std::ptrdiff_t>(pieces - 1) * w;
      const double* before = forward ? start_row : end_row;
      for (int k = 1; k < pieces; ++k) {
        interpolate(from, to, k, pieces, dof, q.data());  // from ≤ to already: edge_state's rule
        key_points_of(q.data(), points.data());
        double* current = drawn.data() + static_cast<std::ptrdiff_t>(k - 1) * w;
        chain_directions(points.data(), current);
        steps[k - 1] = direction_step(before, current);
        before = current;
      }
      steps[pieces - 1] = direction_step(before, forward ? end_row : start_row);
      entry = &memo.insert(std::move(drawn));
    }
    const double* steps = entry->data() + static_cast<std::ptrdiff_t>(pieces - 1) * w;
    for (int k = 1; k < pieces; ++k, ++row) {
      const int stored = forward ? k - 1 : pieces - 1 - k;
      std::copy_n(entry->begin() + static_cast<std::ptrdiff_t>(stored) * w, w, directions.begin() + static_cast<std::ptrdiff_t>(row) * w);
      arc[row] = arc[row - 1] + steps[forward ? k - 1 : pieces - k];
    }
    arc[row] = arc[row - 1] + steps[forward ? pieces - 1 : 0];
    previous.node_row[i + 1] = row;
    ++row;
  }
  previous.encoder = id_;
  encode_directions(directions.data(), arc.data(), rows, out, state.resampled);
}

void MotionEncoder::chain_directions(const double* points, double* out) const {
  for (int k = 0; k + 1 < num_key_points_; ++k) {
    const Eigen::Vector3d d = Eigen::Map<const Eigen::Vector3d>(points + 3 * (k + 1)) - Eigen::Map<const Eigen::Vector3d>(points + 3 * k);
    const double norm = d.norm();
    Eigen::Map<Eigen::Vector3d>(out + 3 * k) = norm > 1e-12 ? Eigen::Vector3d(d / norm) : Eigen::Vector3d::Zero();
  }
}

double MotionEncoder::direction_step(const double* previous, const double* current) const {
  double step = 0.0;
  for (int k = 0; k + 1 < num_key_points_; ++k) {
    step += (Eigen::Map<const Eigen::Vector3d>(current + 3 * k) - Eigen::Map<const Eigen::Vector3d>(previous + 3 * k)).norm();
  }
  return step;
}

RowMatrixXd MotionEncoder::key_points(const Eigen::Ref<const RowMatrixXd>& path) const {
  if (!robot_) throw std::invalid_argument("MotionEncoder: this encoder takes key points, not joint-space paths (no robot)");
  if (path.cols() != robot_->dof()) {
    throw std::invalid_argument("path has " + std::to_string(path.cols()) + " columns, expected " + std::to_string(robot_->dof()));
  }
  RowMatrixXd points(path.rows(), 3 * num_key_points_);
  Eigen::VectorXd q(robot_->dof());
  for (Eigen::Index i = 0; i < path.rows(); ++i) {
    q = path.row(i).transpose();
    try {
      robot_->check_configuration(q);
    } catch (const std::invalid_argument& error) {
      throw std::invalid_argument("path row " + std::to_string(i) + ": " + error.what());
    }
    key_points_of(q.data(), points.row(i).data());
  }
  return points;
}

template <class Scalar>
void MotionEncoder::encode_key_points(const double* points, int n, Scalar* out, PrefixScratch& scratch) const {
  const int stride = 3 * num_key_points_;
  const int w = width();
  // Unit directions of the segments at every input state (zero for a zero-length segment), and
  // the arc length of the directions' own path: invariant to segment lengths, so a long and a
  // short arm making the same movement resample alike.
  auto& directions = scratch.state_->directions;
  auto& arc = scratch.state_->arc;
  scratch.state_->previous.encoder = 0;  // its rows are overwritten here
  directions.resize(static_cast<std::size_t>(n) * w);
  arc.assign(static_cast<std::size_t>(n), 0.0);
  for (int i = 0; i < n; ++i) {
    chain_directions(points + i * stride, directions.data() + i * w);
    if (i > 0) arc[i] = arc[i - 1] + direction_step(directions.data() + (i - 1) * w, directions.data() + i * w);
  }
  encode_directions(directions.data(), arc.data(), n, out, scratch.state_->resampled);
}

template <class Scalar>
void MotionEncoder::encode_key_points(const double* points, int n, Scalar* out) const {
  PrefixScratch scratch;  // freed on return: a long motion capture take leaves nothing behind
  encode_key_points(points, n, out, scratch);
}

template <class Scalar>
void MotionEncoder::encode_directions(const double* directions, const double* arc, int n, Scalar* out,
                                      std::vector<double>& resampled) const {
  const int w = width();
  const double total = arc[n - 1];
  resampled.resize(static_cast<std::size_t>(samples_) * w);
  int segment = 0;
  for (int s = 0; s < samples_; ++s) {
    const double target = total > 0 ? total * s / (samples_ - 1) : 0.0;
    while (segment < n - 2 && arc[segment + 1] < target) ++segment;
    const double length = arc[segment + 1] - arc[segment];
    const double t = (total > 0 && length > 0) ? std::clamp((target - arc[segment]) / length, 0.0, 1.0) : 0.0;
    for (int k = 0; k + 1 < num_key_points_; ++k) {
      // Linear interpolation of unit vectors, normalised again.
      const Eigen::Map<const Eigen::Vector3d> a(directions + segment * w + 3 * k);
      const Eigen::Map<const Eigen::Vector3d> b(directions + (segment + 1) * w + 3 * k);
      const Eigen::Vector3d d = a + t * (b - a);
      const double norm = d.norm();
      Eigen::Map<Eigen::Vector3d>(resampled.data() + s * w + 3 * k) = norm > 1e-12 ? Eigen::Vector3d(d / norm) : Eigen::Vector3d::Zero();
    }
  }
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  if (normalisation_ == Normalisation::MeanDirection) {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (int s = 0; s < samples_; ++s) {
      Eigen::Vector3d hand = Eigen::Vector3d::Zero();
      for (int k = 0; k + 1 < num_key_points_; ++k) hand += Eigen::Map<const Eigen::Vector3d>(resampled.data() + s * w + 3 * k);
      const double norm = hand.norm();
      if (norm > 1e-12) mean += hand / norm;
    }
    // No mean direction (e.g. a motion that cancels out exactly): leave it as it is.
    if (mean.norm() > 1e-9) rotation = rotation_onto_z(mean.normalized());
  }
  for (int s = 0; s < samples_; ++s) {
    for (int k = 0; k + 1 < num_key_points_; ++k) {
      const Eigen::Vector3d d = rotation * Eigen::Map<const Eigen::Vector3d>(resampled.data() + s * w + 3 * k);
      for (int c = 0; c < 3; ++c) out[s * w + 3 * k + c] = static_cast<Scalar>(d[c]);
    }
  }
}

template void MotionEncoder::encode_key_points<float>(const double*, int, float*, PrefixScratch&) const;
template void MotionEncoder::encode_key_points<double>(const double*, int, double*, PrefixScratch&) const;
template void MotionEncoder::encode_key_points<float>(const double*, int, float*) const;
template void MotionEncoder::encode_key_points<double>(const double*, int, double*) const;
template void MotionEncoder::encode_prefix<float>(const double*, const double*, int, float*, PrefixScratch&) const;
template void MotionEncoder::encode_prefix<double>(const double*, const double*, int, double*, PrefixScratch&) const;

RowMatrixXd MotionEncoder::encode_key_points(const Eigen::Ref<const RowMatrixXd>& points) const {
  if (points.cols() != 3 * num_key_points_) {
    throw std::invalid_argument("key points have " + std::to_string(points.cols()) + " columns, expected " +
                                std::to_string(3 * num_key_points_) + " (3 per key point)");
  }
  if (points.rows() < 2) throw std::invalid_argument("a motion needs at least 2 states, got " + std::to_string(points.rows()));
  if (!points.allFinite()) throw std::invalid_argument("key points contain NaN or infinity");
  const RowMatrixXd contiguous = points;
  RowMatrixXd out(samples_, width());
  encode_key_points(contiguous.data(), static_cast<int>(contiguous.rows()), out.data());
  return out;
}

RowMatrixXd MotionEncoder::encode(const Eigen::Ref<const RowMatrixXd>& path) const {
  if (path.rows() < 2) throw std::invalid_argument("a motion needs at least 2 states, got " + std::to_string(path.rows()));
  return encode_key_points(key_points(drawn(path)));
}

}  // namespace advplan
