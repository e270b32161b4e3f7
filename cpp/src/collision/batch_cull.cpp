#include "collision/batch_cull.hpp"

#include <algorithm>
#include <limits>

#include "simd/dispatch.hpp"

namespace advplan::batch_cull {

namespace {

#if defined(__x86_64__)
const simd::Variant<Settle> kVariants[] = {{"v3", v3::settle, simd::runs_v3}, {"v2", v2::settle, simd::runs_v2}};
#else
const simd::Variant<Settle> kVariants[] = {{"generic", generic::settle, simd::runs_always}};
#endif

}  // namespace

std::size_t scratch_size(const Model& model) {
  // In vectors (kLanes numbers each): a pose is 12, a point 3, a capsule two points and two
  // scalars (two capsules per shape, bounding and inner, with a vector each to spare, which holds
  // the shape's mask), each joint's position, sine and cosine; then two flags per shape, and a
  // vector's worth for the alignment.
  constexpr std::size_t kVectorDoubles = kLanes * sizeof(Real) / sizeof(double);
  const std::size_t vectors = 12 * static_cast<std::size_t>(model.num_links) + 3 * static_cast<std::size_t>(model.num_balls) +
                              2 * 8 * static_cast<std::size_t>(model.num_shapes) + 3 * static_cast<std::size_t>(model.dof);
  return (vectors + 1) * kVectorDoubles + 2 * static_cast<std::size_t>(model.num_shapes);
}

double float_margin(double extent, int links, double at_least) {
  constexpr double kRoundingsPerLink = 64;
  return std::max(at_least, kRoundingsPerLink * std::max(links, 1) * std::numeric_limits<Real>::epsilon() * extent);
}

const char* const* available(int* count) { return simd::supported_names(kVariants, count); }

Settle find(const char* name) { return simd::find_kernel(kVariants, name); }

Settle fastest() {
  static const Settle kernel = simd::fastest_kernel(kVariants);
  return kernel;
}

}  // namespace advplan::batch_cull
