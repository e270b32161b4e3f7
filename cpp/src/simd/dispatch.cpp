#include "simd/dispatch.hpp"

#include <stdexcept>

namespace advplan::simd {

#if defined(__x86_64__)
bool runs_v4() {
  return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512dq") &&
         __builtin_cpu_supports("avx512vl") && runs_v3();
}
bool runs_v3() {
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") && __builtin_cpu_supports("bmi") &&
         __builtin_cpu_supports("bmi2") && runs_v2();
}
bool runs_v2() { return __builtin_cpu_supports("sse4.2") && __builtin_cpu_supports("popcnt"); }
#else
bool runs_v4() { return false; }
bool runs_v3() { return false; }
bool runs_v2() { return false; }
#endif

std::vector<std::string> as_strings(const char* const* names, int count) { return {names, names + count}; }

void throw_unknown_kernel(const std::string& what, const std::string& name, const std::vector<std::string>& available) {
  std::string known;
  for (const auto& k : available) known += (known.empty() ? "" : ", ") + k;
  throw std::invalid_argument(what + " '" + name + "' on this CPU (available: " + known + ")");
}

}  // namespace advplan::simd
