#pragma once
// A static k-d tree whose leaves are blocks of the neighbour scan (planning/scan_kernels.hpp): each
// leaf holds up to kLeafBlocks · kLanes nodes, copied dimension-major in tree order, and a search
// scores a leaf with the same vector kernel the linear scan uses, so it gives the same squared
// distances, bit for bit (subtract, multiply, add, dimension by dimension). It replaced nanoflann's
// tree, whose leaves point back into the planner's states in insertion order: there a 7-D nearest
// query spent its time waiting on scattered loads and unpredictable branches, one node at a time.

#include "planning/scan_kernels.hpp"

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

namespace advplan::detail {

class KdTree {
 public:
  static constexpr int kLanes = scan_kernels::kLanes;
  /// A leaf is at most this many blocks (measured on 7-D trees of 3k–50k nodes: one block per leaf is
  /// a third slower; 2, 4 and 8 are within noise of each other).
  static constexpr std::size_t kLeafBlocks = 4;
  using Match = std::pair<double, std::size_t>;  ///< (squared distance, node)

  /// The nodes the tree holds: 0 … size() − 1.
  std::size_t size() const { return count_; }

  /// Rebuilds the tree over nodes 0 … count − 1 of `states` (dof doubles per node).
  void build(const std::vector<double>& states, int dof, std::size_t count) {
    dof_ = dof;
    count_ = count;
    nodes_.clear();
    blocks_.clear();
    lane_node_.clear();
    order_.resize(count);
    for (std::size_t i = 0; i < count; ++i) order_[i] = static_cast<std::uint32_t>(i);
    if (count > 0) split(states, 0, count);
    squared_.resize(kLeafBlocks * kLanes);
    offsets_.resize(static_cast<std::size_t>(dof));
  }

  /// Lowers (best, found) to the nearest node the tree holds if that one is nearer than `best`.
  void nearest(const double* query, double& best, std::size_t& found) const {
    search(query, [&](std::size_t node, double squared) {
      if (squared < best) {
        best = squared;
        found = node;
      }
    }, [&] { return best; });
  }

  /// Appends every node strictly within sqrt(limit) to `out`, in no particular order.
  void within(const double* query, double limit, std::vector<Match>& out) const {
    search(query, [&](std::size_t node, double squared) {
      if (squared < limit) out.emplace_back(squared, node);
    }, [&] { return limit; });
  }

  /// Appends the k nearest nodes the tree holds to `out`, in no particular order.
  void k_nearest(const double* query, std::size_t k, std::vector<Match>& out) const {
    if (k == 0) return;
    heap_.clear();
    search(query, [&](std::size_t node, double squared) {
      if (heap_.size() < k) {
        heap_.emplace_back(squared, node);
        std::push_heap(heap_.begin(), heap_.end());
      } else if (squared < heap_.front().first) {
        std::pop_heap(heap_.begin(), heap_.end());
        heap_.back() = {squared, node};
        std::push_heap(heap_.begin(), heap_.end());
      }
    }, [&] { return heap_.size() < k ? std::numeric_limits<double>::infinity() : heap_.front().first; });
    out.insert(out.end(), heap_.begin(), heap_.end());
  }

 private:
  /// An inner node splits on `dim` at `cut` (its left subtree ≤ cut, its right ≥ cut; children at
  /// `a` and `b`); a leaf (dim < 0) holds blocks a … b − 1.
  struct Node {
    double cut;
    int dim;
    std::uint32_t a, b;
  };

  /// Builds the subtree of order_[begin … end) and returns its node.
  std::uint32_t split(const std::vector<double>& states, std::size_t begin, std::size_t end) {
    const auto coordinate = [&](std::uint32_t node, int dim) {
      return states[node * static_cast<std::size_t>(dof_) + static_cast<std::size_t>(dim)];
    };
    const auto id = static_cast<std::uint32_t>(nodes_.size());
    nodes_.push_back({});
    const std::size_t n = end - begin;
    if (n <= kLeafBlocks * kLanes) {
      const auto first = static_cast<std::uint32_t>(blocks_.size() / (static_cast<std::size_t>(dof_) * kLanes));
      const std::size_t block_count = (n + kLanes - 1) / kLanes;
      // Unused lanes hold +∞: never within any radius, never nearer than anything.
      blocks_.resize(blocks_.size() + block_count * static_cast<std::size_t>(dof_) * kLanes, std::numeric_limits<double>::infinity());
      lane_node_.resize(lane_node_.size() + block_count * kLanes, 0);
      for (std::size_t i = 0; i < n; ++i) {
        const std::size_t block = first + i / kLanes, lane = i % kLanes;
        for (int d = 0; d < dof_; ++d) blocks_[(block * static_cast<std::size_t>(dof_) + static_cast<std::size_t>(d)) * kLanes + lane] = coordinate(order_[begin + i], d);
        lane_node_[block * kLanes + lane] = order_[begin + i];
      }
      nodes_[id] = {0.0, -1, first, first + static_cast<std::uint32_t>(block_count)};
      return id;
    }
    // The dimension of widest spread, split near its median, at a whole number of blocks so the
    // leaves are full.
    int dim = 0;
    double widest = -1.0;
    for (int d = 0; d < dof_; ++d) {
      double lo = std::numeric_limits<double>::infinity(), hi = -lo;
      for (std::size_t i = begin; i < end; ++i) {
        lo = std::min(lo, coordinate(order_[i], d));
        hi = std::max(hi, coordinate(order_[i], d));
      }
      if (hi - lo > widest) {
        widest = hi - lo;
        dim = d;
      }
    }
    const std::size_t half = std::max<std::size_t>(kLanes, (n / 2 + kLanes / 2) / kLanes * kLanes);
    const auto middle = order_.begin() + static_cast<std::ptrdiff_t>(begin + half);
    std::nth_element(order_.begin() + static_cast<std::ptrdiff_t>(begin), middle, order_.begin() + static_cast<std::ptrdiff_t>(end),
                     [&](std::uint32_t x, std::uint32_t y) { return coordinate(x, dim) < coordinate(y, dim); });
    const double cut = coordinate(*middle, dim);
    const std::uint32_t left = split(states, begin, begin + half);
    const std::uint32_t right = split(states, begin + half, end);
    nodes_[id] = {cut, dim, left, right};
    return id;
  }

  /// Calls visit(node, squared) for every node of every leaf that might hold one with a squared
  /// distance below bound() (read again after each leaf).
  template <class Visit, class Bound>
  void search(const double* query, Visit&& visit, Bound&& bound) const {
    if (nodes_.empty()) return;
    std::fill(offsets_.begin(), offsets_.end(), 0.0);
    descend(0, query, 0.0, visit, bound);
  }

  /// `reach`: a lower bound on the squared distance of every node under `id` (the sum of offsets_,
  /// each the squared gap to a cut on the way down in its dimension).
  template <class Visit, class Bound>
  void descend(std::uint32_t id, const double* query, double reach, Visit& visit, Bound& bound) const {
    const Node& node = nodes_[id];
    if (node.dim < 0) {
      const std::size_t block_size = static_cast<std::size_t>(dof_) * kLanes;
      kernel_(blocks_.data() + node.a * block_size, node.b - node.a, dof_, query, squared_.data());
      const std::size_t lanes = (node.b - node.a) * kLanes;
      const std::uint32_t* nodes = lane_node_.data() + static_cast<std::size_t>(node.a) * kLanes;
      for (std::size_t i = 0; i < lanes; ++i) visit(nodes[i], squared_[i]);
      return;
    }
    const double gap = query[node.dim] - node.cut;
    const bool left_first = gap < 0.0;
    descend(left_first ? node.a : node.b, query, reach, visit, bound);
    // The far side is at least gap² away in this dimension. The bound is summed in another order
    // than the distances are, so it may round a little high: the far side is skipped only when
    // clearly beyond.
    const double saved = offsets_[node.dim];
    const double far_reach = reach - saved + gap * gap;
    if (far_reach * (1.0 - 1e-9) < bound()) {
      offsets_[node.dim] = gap * gap;
      descend(left_first ? node.b : node.a, query, far_reach, visit, bound);
      offsets_[node.dim] = saved;
    }
  }

  int dof_ = 0;
  std::size_t count_ = 0;
  std::vector<Node> nodes_;
  std::vector<double> blocks_;            ///< the leaves' blocks, dof × kLanes doubles each, dimension-major
  std::vector<std::uint32_t> lane_node_;  ///< the node in each lane of each block
  std::vector<std::uint32_t> order_;      ///< build scratch: the nodes in tree order
  scan_kernels::BlockDistances kernel_ = scan_kernels::fastest();
  mutable std::vector<double> squared_;  ///< a leaf's squared distances
  mutable std::vector<double> offsets_;  ///< per dimension, the squared gap to the last cut crossed in it
  mutable std::vector<Match> heap_;      ///< k_nearest's best so far (a max-heap)
};

}  // namespace advplan::detail
