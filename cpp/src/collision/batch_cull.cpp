#include "collision/batch_cull.hpp"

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
  // A pose is 12 vectors, a point 3, a capsule two points and two doubles (two capsules per shape:
  // bounding and inner); then each joint's position, sine and cosine, a mask and two flags per
  // shape, and a vector's worth for the alignment.
  const std::size_t poses = 12 * kLanes * static_cast<std::size_t>(model.num_links);
  const std::size_t centres = 3 * kLanes * static_cast<std::size_t>(model.num_balls);
  const std::size_t capsules = 2 * (6 * kLanes + kLanes + kLanes) * static_cast<std::size_t>(model.num_shapes);
  const std::size_t joints = 3 * kLanes * static_cast<std::size_t>(model.dof);
  return poses + centres + capsules + joints + 2 * static_cast<std::size_t>(model.num_shapes) + kLanes;
}

const char* const* available(int* count) { return simd::supported_names(kVariants, count); }

Settle find(const char* name) { return simd::find_kernel(kVariants, name); }

Settle fastest() {
  static const Settle kernel = simd::fastest_kernel(kVariants);
  return kernel;
}

}  // namespace advplan::batch_cull
