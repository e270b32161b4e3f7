#include "planning/scan_kernels.hpp"

#include "simd/dispatch.hpp"

namespace advplan::scan_kernels {

namespace {

#if defined(__x86_64__)
const simd::Variant<BlockDistances> kVariants[] = {{"v3", v3::block_distances, simd::runs_v3},
                                                   {"v2", v2::block_distances, simd::runs_v2}};
const simd::Variant<BlocksWithin> kWithinVariants[] = {{"v3", v3::blocks_within, simd::runs_v3},
                                                       {"v2", v2::blocks_within, simd::runs_v2}};
#else
const simd::Variant<BlockDistances> kVariants[] = {{"generic", generic::block_distances, simd::runs_always}};
const simd::Variant<BlocksWithin> kWithinVariants[] = {{"generic", generic::blocks_within, simd::runs_always}};
#endif

}  // namespace

const char* const* available(int* count) { return simd::supported_names(kVariants, count); }

BlockDistances find(const char* name) { return simd::find_kernel(kVariants, name); }

BlocksWithin find_within(const char* name) { return simd::find_kernel(kWithinVariants, name); }

BlockDistances fastest() {
  static const BlockDistances kernel = simd::fastest_kernel(kVariants);
  return kernel;
}

BlocksWithin fastest_within() {
  static const BlocksWithin kernel = simd::fastest_kernel(kWithinVariants);
  return kernel;
}

}  // namespace advplan::scan_kernels
