#pragma once
// Nearest neighbours over the planner's growing node set: nanoflann's dynamic k-d tree
// (a logarithmic forest of static trees), Euclidean in joint space.

#include <nanoflann.hpp>

#include <cstddef>
#include <utility>
#include <vector>

namespace advplan::detail {

class NearestNeighbors {
 public:
  /// `states` holds dof doubles per node and must outlive this object; nodes are added in order.
  NearestNeighbors(const std::vector<double>& states, int dof)
      : adaptor_{states, dof}, index_(dof, adaptor_, nanoflann::KDTreeSingleIndexAdaptorParams(16)) {}

  /// Makes node `index` (already in `states`) searchable.
  void add(std::size_t index) { index_.addPoints(index, index); }

  std::size_t nearest(const double* query) const {
    std::size_t index = 0;
    double distance = 0.0;
    nanoflann::KNNResultSet<double, std::size_t, std::size_t> result(1);
    result.init(&index, &distance);
    index_.findNeighbors(result, query, nanoflann::SearchParams());
    return index;
  }

  /// The k nearest nodes, nearest first (ties by index, so results are reproducible).
  void k_nearest(const double* query, std::size_t k, std::vector<std::size_t>& out) {
    indices_.resize(k);
    distances_.resize(k);
    nanoflann::KNNResultSet<double, std::size_t, std::size_t> result(k);
    result.init(indices_.data(), distances_.data());
    index_.findNeighbors(result, query, nanoflann::SearchParams());
    out.assign(indices_.begin(), indices_.begin() + static_cast<std::ptrdiff_t>(result.size()));
  }

  /// Every node within `radius`.
  void within_radius(const double* query, double radius, std::vector<std::size_t>& out) {
    matches_.clear();
    nanoflann::RadiusResultSet<double, std::size_t> result(radius * radius, matches_);
    index_.findNeighbors(result, query, nanoflann::SearchParams());
    std::sort(matches_.begin(), matches_.end(), [](const auto& a, const auto& b) {
      return a.second < b.second || (a.second == b.second && a.first < b.first);
    });
    out.clear();
    for (const auto& [index, _] : matches_) out.push_back(index);
  }

 private:
  struct Adaptor {
    const std::vector<double>& states;
    int dof;
    std::size_t kdtree_get_point_count() const { return states.size() / static_cast<std::size_t>(dof); }
    double kdtree_get_pt(std::size_t index, std::size_t dim) const { return states[index * static_cast<std::size_t>(dof) + dim]; }
    template <class Box>
    bool kdtree_get_bbox(Box&) const {
      return false;
    }
  };
  using Index = nanoflann::KDTreeSingleIndexDynamicAdaptor<nanoflann::L2_Simple_Adaptor<double, Adaptor>, Adaptor, -1,
                                                           std::size_t>;
  Adaptor adaptor_;
  Index index_;
  std::vector<std::size_t> indices_;
  std::vector<double> distances_;
  std::vector<std::pair<std::size_t, double>> matches_;
};

}  // namespace advplan::detail
