// Compiled once per variant (CMake sets ADVPLAN_SCAN_VARIANT and the matching -march); see
// scan_kernels.hpp. Nothing here may be an inline function or template shared with other
// translation units (the linker would keep one copy, perhaps one built for a wider vector unit
// than the CPU has): the entry points, and what this variant's namespace holds, are all there is.
#include "planning/scan_kernels.hpp"

#if defined(__AVX2__)
#include <immintrin.h>
#endif

#if !defined(ADVPLAN_SCAN_VARIANT)
#error "ADVPLAN_SCAN_VARIANT must name the variant (v2, v3 or generic)"
#endif

namespace advplan::scan_kernels::ADVPLAN_SCAN_VARIANT {

namespace {

#if defined(__AVX2__)
static_assert(kLanes == 8, "a block is two vectors of four doubles");

/// distances_of_block in two vectors (low: lanes 0–3, high: 4–7), the same operations lane by lane
/// (a multiply, then an add: no fused multiply-add), so the same bits. Written out because the
/// compiler, not knowing dof, vectorises the plain loop across dimensions and shuffles.
void distances_of_block(const double* block, int dof, const double* query, __m256d& low, __m256d& high) {
  low = _mm256_setzero_pd();
  high = _mm256_setzero_pd();
  for (int d = 0; d < dof; ++d) {
    const __m256d q = _mm256_set1_pd(query[d]);
    const __m256d delta_low = _mm256_sub_pd(_mm256_loadu_pd(block + d * kLanes), q);
    const __m256d delta_high = _mm256_sub_pd(_mm256_loadu_pd(block + d * kLanes + 4), q);
    low = _mm256_add_pd(low, _mm256_mul_pd(delta_low, delta_low));
    high = _mm256_add_pd(high, _mm256_mul_pd(delta_high, delta_high));
  }
}

/// For each 8-bit mask, the lanes of its set bits in order (the indices' compaction), and for each
/// 4-bit mask the 32-bit halves of the doubles of its set lanes (the distances' compaction).
struct CompressTables {
  alignas(8) unsigned char lanes[256][8];
  alignas(32) int halves[16][8];
};
constexpr CompressTables make_compress_tables() {
  CompressTables tables{};
  for (int mask = 0; mask < 256; ++mask) {
    int n = 0;
    for (int lane = 0; lane < 8; ++lane) {
      if ((mask >> lane) & 1) tables.lanes[mask][n++] = static_cast<unsigned char>(lane);
    }
  }
  for (int mask = 0; mask < 16; ++mask) {
    int n = 0;
    for (int lane = 0; lane < 4; ++lane) {
      if ((mask >> lane) & 1) {
        tables.halves[mask][2 * n] = 2 * lane;
        tables.halves[mask][2 * n + 1] = 2 * lane + 1;
        ++n;
      }
    }
  }
  return tables;
}
constexpr CompressTables kCompress = make_compress_tables();

/// Writes the lanes of `values` under `mask` (4 bits) to out[0 …), in order; returns how many.
int compress_into(__m256d values, int mask, double* out) {
  const __m256i halves = _mm256_load_si256(reinterpret_cast<const __m256i*>(kCompress.halves[mask]));
  _mm256_storeu_pd(out, _mm256_castps_pd(_mm256_permutevar8x32_ps(_mm256_castpd_ps(values), halves)));
  return __builtin_popcount(static_cast<unsigned>(mask));
}
#else
/// sum[lane] ← Σ_d (block[d · kLanes + lane] − query[d])², dimension by dimension.
void distances_of_block(const double* block, int dof, const double* query, double* sum) {
  for (int lane = 0; lane < kLanes; ++lane) sum[lane] = 0.0;
  for (int d = 0; d < dof; ++d) {
    const double q = query[d];
    for (int lane = 0; lane < kLanes; ++lane) {
      const double delta = block[d * kLanes + lane] - q;
      sum[lane] += delta * delta;
    }
  }
}
#endif

}  // namespace

void block_distances(const double* blocks, std::size_t block_count, int dof, const double* query, double* squared) {
  for (std::size_t b = 0; b < block_count; ++b) {
    const double* block = blocks + b * static_cast<std::size_t>(dof) * kLanes;
#if defined(__AVX2__)
    __m256d low, high;
    distances_of_block(block, dof, query, low, high);
    _mm256_storeu_pd(squared + b * kLanes, low);
    _mm256_storeu_pd(squared + b * kLanes + 4, high);
#else
    double sum[kLanes];
    distances_of_block(block, dof, query, sum);
    for (int lane = 0; lane < kLanes; ++lane) squared[b * kLanes + lane] = sum[lane];
#endif
  }
}

std::size_t blocks_within(const double* blocks, std::size_t block_count, int dof, const double* query, double limit,
                          std::uint32_t* index, double* squared) {
  // The kept lanes are written without a branch: a radius query keeps some lanes of most blocks,
  // in no pattern a branch predictor could learn.
  std::size_t found = 0;
  for (std::size_t b = 0; b < block_count; ++b) {
    const double* block = blocks + b * static_cast<std::size_t>(dof) * kLanes;
    const auto first = static_cast<std::uint32_t>(b * kLanes);
#if defined(__AVX2__)
    __m256d low, high;
    distances_of_block(block, dof, query, low, high);
    const __m256d bound = _mm256_set1_pd(limit);
    const int low_mask = _mm256_movemask_pd(_mm256_cmp_pd(low, bound, _CMP_LT_OQ));
    const int high_mask = _mm256_movemask_pd(_mm256_cmp_pd(high, bound, _CMP_LT_OQ));
    const int mask = low_mask | (high_mask << 4);
    const __m256i lanes = _mm256_cvtepu8_epi32(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(kCompress.lanes[mask])));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(index + found), _mm256_add_epi32(lanes, _mm256_set1_epi32(static_cast<int>(first))));
    const int kept_low = compress_into(low, low_mask, squared + found);
    found += static_cast<std::size_t>(kept_low + compress_into(high, high_mask, squared + found + kept_low));
#else
    double sum[kLanes];
    distances_of_block(block, dof, query, sum);
    for (int lane = 0; lane < kLanes; ++lane) {
      index[found] = first + static_cast<std::uint32_t>(lane);
      squared[found] = sum[lane];
      found += sum[lane] < limit ? 1 : 0;
    }
#endif
  }
  return found;
}

}  // namespace advplan::scan_kernels::ADVPLAN_SCAN_VARIANT
