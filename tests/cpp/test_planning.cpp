#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "planning/nearest_neighbors.hpp"

using advplan::detail::NearestNeighbors;

TEST(NearestNeighbors, MatchesBruteForceWhileGrowing) {
  const int dof = 7;
  std::vector<double> states;
  NearestNeighbors nn(states, dof);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-3, 3);
  std::vector<std::size_t> found;
  for (std::size_t n = 0; n < 3000; ++n) {
    for (int i = 0; i < dof; ++i) states.push_back(u(rng));
    nn.add(n);
    if (n % 97 != 0) continue;
    std::vector<double> query(dof);
    for (auto& x : query) x = u(rng);
    std::vector<std::pair<double, std::size_t>> brute;
    for (std::size_t m = 0; m <= n; ++m) {
      double d = 0;
      for (int i = 0; i < dof; ++i) d += (states[m * dof + i] - query[i]) * (states[m * dof + i] - query[i]);
      brute.emplace_back(d, m);
    }
    std::sort(brute.begin(), brute.end());
    ASSERT_EQ(nn.nearest(query.data()), brute[0].second) << "n = " << n;
    const std::size_t k = std::min<std::size_t>(10, n + 1);
    nn.k_nearest(query.data(), k, found);
    ASSERT_EQ(found.size(), k);
    for (std::size_t j = 0; j < k; ++j) ASSERT_EQ(found[j], brute[j].second) << "n = " << n << ", j = " << j;
    const double radius = std::sqrt(brute[k - 1].first) + 1e-9;
    nn.within_radius(query.data(), radius, found);
    ASSERT_EQ(found.size(), k);
  }
}
