#pragma once

// The neighbour scan's distance loop (planning/nearest_neighbors.hpp), compiled once per x86-64
// level (v2: SSE4.2, v3: AVX2) and chosen at run time, so a portable build runs the vector units
// the CPU has. (v4's AVX-512 measured no faster than v3 on this loop.) Every variant is the same
// source: per node, subtract, multiply and add dimension by dimension, without fused multiply-adds
// (-ffp-contract=off), so all give the same bits — the ones a joint-distance edge cost sums.

#include <cstddef>
#include <cstdint>

namespace advplan::scan_kernels {

/// Nodes per block: a whole number of vectors on every level.
constexpr int kLanes = 8;

/// squared[b · kLanes + lane] ← Σ_d (blocks[b · dof · kLanes + d · kLanes + lane] − query[d])² for
/// every block b < block_count (blocks are dimension-major within).
using BlockDistances = void (*)(const double* blocks, std::size_t block_count, int dof, const double* query, double* squared);

/// The nodes whose squared distance (summed as BlockDistances sums it) is below `limit`: their
/// indices (b · kLanes + lane) into index[0 … n), in index order, their squared distances into
/// squared[0 … n); returns n. Both need room for block_count · kLanes entries (the compaction
/// writes whole vectors past the last node kept).
using BlocksWithin = std::size_t (*)(const double* blocks, std::size_t block_count, int dof, const double* query,
                                     double limit, std::uint32_t* index, double* squared);

/// Variant names, fastest the CPU can run first ("v3", "v2"; "generic" off x86-64).
const char* const* available(int* count);
/// The kernel of a variant; null for an unknown name or one this CPU cannot run.
BlockDistances find(const char* name);
BlocksWithin find_within(const char* name);
/// The fastest kernel this CPU runs.
BlockDistances fastest();
BlocksWithin fastest_within();

#define ADVPLAN_DECLARE_SCAN_VARIANT(ns) \
  namespace ns {                         \
  void block_distances(const double* blocks, std::size_t block_count, int dof, const double* query, double* squared); \
  std::size_t blocks_within(const double* blocks, std::size_t block_count, int dof, const double* query, double limit, \
                            std::uint32_t* index, double* squared);                                                   \
  }
ADVPLAN_DECLARE_SCAN_VARIANT(v2)
ADVPLAN_DECLARE_SCAN_VARIANT(v3)
ADVPLAN_DECLARE_SCAN_VARIANT(generic)
#undef ADVPLAN_DECLARE_SCAN_VARIANT

}  // namespace advplan::scan_kernels
