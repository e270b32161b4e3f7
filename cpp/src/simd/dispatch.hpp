#pragma once

// Kernels compiled once per x86-64 micro-architecture level (v2: SSE4.2, v3: AVX2, v4: AVX-512)
// and chosen at run time (nn/conv_kernels.hpp, planning/scan_kernels.hpp): which levels this CPU
// runs, and a table of a kernel's variants, fastest first.

#include <cstddef>
#include <cstring>
#include <string>
#include <vector>

namespace advplan::simd {

bool runs_v2();
bool runs_v3();
bool runs_v4();
inline bool runs_always() { return true; }

template <class Kernel>
struct Variant {
  const char* name;
  Kernel kernel;
  bool (*supported)();
};

/// The names of the table's variants this CPU runs, in its order; *count of them. (Found once per
/// kernel type and table size: one table per kernel, as each kernel family has.)
template <class Kernel, std::size_t N>
const char* const* supported_names(const Variant<Kernel> (&table)[N], int* count) {
  static const char* names[N];
  static const int found = [&] {
    int n = 0;
    for (const auto& v : table) {
      if (v.supported()) names[n++] = v.name;
    }
    return n;
  }();
  *count = found;
  return names;
}

/// The first variant in the table this CPU runs — the fastest, as tables list them fastest first;
/// null if it runs none.
template <class Kernel, std::size_t N>
Kernel fastest_kernel(const Variant<Kernel> (&table)[N]) {
  for (const auto& v : table) {
    if (v.supported()) return v.kernel;
  }
  return nullptr;
}

/// The kernel of the named variant; null for an unknown name or one this CPU cannot run.
template <class Kernel, std::size_t N>
Kernel find_kernel(const Variant<Kernel> (&table)[N], const char* name) {
  for (const auto& v : table) {
    if (std::strcmp(v.name, name) == 0) return v.supported() ? v.kernel : nullptr;
  }
  return nullptr;
}

/// A table's supported names (from its family's available()) as strings, for the public API.
std::vector<std::string> as_strings(const char* const* names, int count);

/// Throws std::invalid_argument "<what> '<name>' on this CPU (available: …)", `what` saying whose
/// kernel is missing (e.g. "CollisionWorld: no batch kernel").
[[noreturn]] void throw_unknown_kernel(const std::string& what, const std::string& name, const std::vector<std::string>& available);

}  // namespace advplan::simd
