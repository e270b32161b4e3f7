#pragma once
// Nearest neighbours over the planner's growing node set, Euclidean in joint space.
//
// Two structures hold the same nodes and give the same answers (the same squared distances, summed
// dimension by dimension in one order by one vector kernel, the same strict radius test):
// - a linear scan over nodes stored in blocks of kLanes, dimension-major within a block (a
//   structure of arrays), so the distance loop is straight vector code with no branches, compiled
//   for each x86-64 level and run on the widest the CPU has (planning/scan_kernels.hpp). The
//   planner's radius queries return a good part of the tree (r = γ (ln n / n)^(1/d) is over a
//   radian in 7-D for thousands of nodes), and there a k-d tree visits almost every leaf anyway;
// - a k-d tree whose leaves are such blocks (planning/kd_tree.hpp), cheaper when the answer is a
//   small part of a large tree: the nearest node beyond kScanNearest nodes, a radius or k-nearest
//   query that returns less than 1/kScanShare of the nodes. It is one static tree over the nodes
//   but the latest few (at most 1/kTailShare of those it holds), which the scan adds to its
//   answers, rebuilt when they grow more: one search of one tree.
// Both give the same set, in the same order (by index, or nearest first then by index), so which one
// answers changes the time of a query, not its answer — but for exact ties in distance, which random
// states do not produce: the k-d tree orders those as it finds them.

#include "planning/kd_tree.hpp"
#include "planning/scan_kernels.hpp"

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <stdexcept>
#include <utility>
#include <vector>

namespace advplan::detail {

/// Room for at least n in a scratch vector that never shrinks: shrunk and grown again, a vector
/// zero-fills what it grows by (for a radius scan, the whole tree's worth every query; for the
/// planner's per-neighbour arrays, whatever the neighbour count swings by between nodes).
template <class T>
void grow(std::vector<T>& scratch, std::size_t n) {
  if (scratch.size() < n) scratch.resize(n);
}

class NearestNeighbors {
 public:
  /// Nodes per block of the scan: a whole number of vectors on every x86-64 level.
  static constexpr int kLanes = scan_kernels::kLanes;
  /// Up to this many nodes the scan finds the nearest node; beyond it the k-d tree (measured:
  /// benchmarks/neighbour_rules.py, and the crossover of the two in a 7-D tree).
  static constexpr std::size_t kScanNearest = 2048;
  /// The scan answers radius and k-nearest queries that return at least 1/kScanShare of the nodes
  /// (for a radius query: as the previous one did), however large the tree: the k-d tree would
  /// visit most of its leaves for them too.
  static constexpr std::size_t kScanShare = 16;

  /// The k-d tree leaves out at most 1/kTailShare as many nodes as it holds (the latest).
  static constexpr std::size_t kTailShare = 8;

  /// `states` holds dof doubles per node and must outlive this object; nodes are added in order.
  NearestNeighbors(const std::vector<double>& states, int dof) : states_(states), dof_(dof) {}

  std::size_t size() const { return size_; }

  /// Makes node `index` (already in `states`, and the next one: 0, 1, 2, …) searchable.
  void add(std::size_t index) {
    const auto dof = static_cast<std::size_t>(dof_);
    if (index >= std::numeric_limits<std::uint32_t>::max()) throw std::length_error("NearestNeighbors: more than 2³² − 1 nodes");
    // A new block starts filled with +∞, so that its unused lanes are never within any radius.
    if (index % kLanes == 0) blocks_.resize(blocks_.size() + dof * kLanes, std::numeric_limits<double>::infinity());
    double* block = blocks_.data() + (index / kLanes) * dof * kLanes;
    for (std::size_t d = 0; d < dof; ++d) block[d * kLanes + index % kLanes] = states_[index * dof + d];
    ++size_;
    // The tree takes every whole block once the tail outgrows its share (the tail starts a block).
    if (size_ > kScanNearest && (size_ - tree_.size()) * kTailShare > tree_.size() + kScanNearest) {
      tree_.build(states_, dof_, size_ / kLanes * kLanes);
    }
  }

  /// The nearest node.
  std::size_t nearest(const double* query) const {
    double best = std::numeric_limits<double>::infinity();
    std::size_t found = 0;
    // The tail by the scan (all of the nodes while they are few), then the tree, which only
    // improves on it.
    scan(query, tree_.size() / kLanes, [&](std::size_t first, const double* squared) {
      for (int lane = 0; lane < kLanes; ++lane) {
        if (squared[lane] < best) {
          best = squared[lane];
          found = first + static_cast<std::size_t>(lane);
        }
      }
    });
    tree_.nearest(query, best, found);
    return found;
  }

  /// The squared distances of the last k_nearest / within_radius / nearest_within_radius answer,
  /// one per node in its order: what the planner's edge costs can reuse (see the header comment:
  /// either structure computes them the same way).
  std::span<const double> squared_distances() const { return answer_squared_; }

  /// The k nearest nodes, nearest first (ties by index).
  void k_nearest(const double* query, std::size_t k, std::vector<std::size_t>& out) {
    matches_.clear();
    if (k * kScanShare < size_) {
      tree_.k_nearest(query, k, matches_);
      add_tail(query, std::numeric_limits<double>::infinity());
    } else {
      scan(query, 0, [&](std::size_t first, const double* squared) {
        for (int lane = 0; lane < kLanes; ++lane) matches_.emplace_back(squared[lane], first + static_cast<std::size_t>(lane));
      });
      matches_.resize(size_);  // the last block's unused lanes
    }
    keep_nearest(k, out);
  }

  /// Every node within `radius` (strictly), in index order.
  void within_radius(const double* query, double radius, std::vector<std::size_t>& out) {
    if (collect_within(query, radius)) {
      out.assign(scan_index_.begin(), scan_index_.begin() + static_cast<std::ptrdiff_t>(answer_squared_.size()));
      return;
    }
    std::sort(matches_.begin(), matches_.end(), [](const auto& a, const auto& b) { return a.second < b.second; });
    take(out);
  }

  /// The at most k nearest nodes within `radius` (strictly), nearest first (ties by index).
  void nearest_within_radius(const double* query, double radius, std::size_t k, std::vector<std::size_t>& out) {
    if (collect_within(query, radius)) {
      matches_.clear();
      for (std::size_t j = 0; j < answer_squared_.size(); ++j) matches_.emplace_back(answer_squared_[j], scan_index_[j]);
    }
    keep_nearest(k, out);
  }

 private:
  /// Calls visit(first, squared) for each block from block `first_block` on: squared[lane] is the
  /// squared distance of node first + lane (+∞ for the last block's unused lanes).
  template <class Visit>
  void scan(const double* query, std::size_t first_block, Visit&& visit) const {
    const auto block_size = static_cast<std::size_t>(dof_) * kLanes;
    const std::size_t block_count = blocks_.size() / block_size - first_block;
    grow(scanned_squared_, block_count * kLanes);
    distances_kernel_(blocks_.data() + first_block * block_size, block_count, dof_, query, scanned_squared_.data());
    for (std::size_t b = 0; b < block_count; ++b) visit((first_block + b) * kLanes, scanned_squared_.data() + b * kLanes);
  }

  /// Appends to matches_ the nodes the k-d tree leaves out that are within sqrt(limit) (strictly).
  void add_tail(const double* query, double limit) {
    scan(query, tree_.size() / kLanes, [&](std::size_t first, const double* squared) {
      for (int lane = 0; lane < kLanes; ++lane) {
        const std::size_t index = first + static_cast<std::size_t>(lane);
        if (index < size_ && squared[lane] < limit) matches_.emplace_back(squared[lane], index);
      }
    });
  }

  /// Every node within `radius`, by the scan or the k-d tree: true when the scan found them
  /// (scan_index_[0 … n) ← their indices, answer_squared_ ← their n squared distances, in index order),
  /// false when the k-d tree did (matches_ ← (squared distance, index), in its order).
  bool collect_within(const double* query, double radius) {
    const double limit = radius * radius;
    // The previous query's share of the tree predicts this one's (the radius changes slowly).
    const bool scanned = previous_matches_ * kScanShare >= previous_size_;
    previous_size_ = size_;
    if (!scanned) {
      matches_.clear();
      tree_.within(query, limit, matches_);
      add_tail(query, limit);
      previous_matches_ = matches_.size();
      return false;
    }
    const std::size_t block_count = blocks_.size() / (static_cast<std::size_t>(dof_) * kLanes);
    grow(scan_index_, block_count * kLanes);
    grow(scan_squared_, block_count * kLanes);
    const std::size_t found =
        within_kernel_(blocks_.data(), block_count, dof_, query, limit, scan_index_.data(), scan_squared_.data());
    answer_squared_ = {scan_squared_.data(), found};
    previous_matches_ = found;
    return true;
  }

  /// out ← the k nearest of matches_, nearest first, ties by index.
  void keep_nearest(std::size_t k, std::vector<std::size_t>& out) {
    if (matches_.size() > k) {
      std::nth_element(matches_.begin(), matches_.begin() + static_cast<std::ptrdiff_t>(k), matches_.end());
      matches_.resize(k);
    }
    std::sort(matches_.begin(), matches_.end());
    take(out);
  }

  /// out ← matches_'s indices, squared_ ← their squared distances, in matches_'s order.
  void take(std::vector<std::size_t>& out) {
    out.clear();
    squared_.clear();
    for (const auto& [squared, index] : matches_) {
      out.push_back(index);
      squared_.push_back(squared);
    }
    answer_squared_ = squared_;
  }

  const std::vector<double>& states_;
  int dof_;
  KdTree tree_;  ///< nodes 0 … tree_.size() − 1; the scan adds the rest
  std::size_t size_ = 0;
  std::size_t previous_matches_ = 0, previous_size_ = 0;
  std::vector<double> blocks_;  ///< kLanes nodes per block, dof × kLanes doubles, dimension-major
  scan_kernels::BlockDistances distances_kernel_ = scan_kernels::fastest();
  scan_kernels::BlocksWithin within_kernel_ = scan_kernels::fastest_within();
  mutable std::vector<double> scanned_squared_;  ///< the scan's squared distances, kLanes per block
  std::vector<std::uint32_t> scan_index_;  ///< the radius scan's answer, answer_squared_.size() nodes (room for every lane)
  std::vector<double> scan_squared_;       ///< its squared distances (room for every lane)
  std::vector<double> squared_;  ///< the squared distances of an answer taken from matches_
  std::span<const double> answer_squared_;  ///< the last answer's: squared_, or the radius scan's
  std::vector<std::pair<double, std::size_t>> matches_;  ///< (squared distance, index)
};

}  // namespace advplan::detail
