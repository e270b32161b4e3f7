#include "nn/conv_kernels.hpp"

#include <cstring>

namespace advplan::conv_kernels {

namespace {

struct Variant {
  const char* name;
  ConvRelu kernel;
  bool (*supported)();
};

#if defined(__x86_64__)
bool has_v4() {
  return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512dq") &&
         __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx2") && __builtin_cpu_supports("bmi2");
}
bool has_v3() {
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") && __builtin_cpu_supports("bmi") &&
         __builtin_cpu_supports("bmi2");
}
bool has_v2() { return __builtin_cpu_supports("sse4.2") && __builtin_cpu_supports("popcnt"); }
const Variant kVariants[] = {{"v4", v4::conv_relu, has_v4}, {"v3", v3::conv_relu, has_v3}, {"v2", v2::conv_relu, has_v2}};
#else
bool always() { return true; }
const Variant kVariants[] = {{"generic", generic::conv_relu, always}};
#endif

}  // namespace

const char* const* available(int* count) {
  static const char* names[sizeof kVariants / sizeof kVariants[0]];
  static const int found = [] {
    int n = 0;
    for (const Variant& v : kVariants) {
      if (v.supported()) names[n++] = v.name;
    }
    return n;
  }();
  *count = found;
  return names;
}

ConvRelu find(const char* name) {
  for (const Variant& v : kVariants) {
    if (std::strcmp(v.name, name) == 0) return v.supported() ? v.kernel : nullptr;
  }
  return nullptr;
}

}  // namespace advplan::conv_kernels
