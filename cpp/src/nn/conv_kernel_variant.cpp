// Compiled once per variant (CMake sets ADVPLAN_CONV_VARIANT and the matching -march); see
// conv_kernels.hpp. Nothing here may be an inline function or template shared with other
// translation units (the linker would keep one copy, perhaps one built for a wider vector unit
// than the CPU has): everything but the entry point has internal linkage, and no standard
// library templates are used.
#include <cstring>

#include "nn/conv_kernels.hpp"

#if !defined(ADVPLAN_CONV_VARIANT) || !defined(ADVPLAN_CONV_WIDTH)
#error "ADVPLAN_CONV_VARIANT must name the variant (v2, v3, v4 or generic), ADVPLAN_CONV_WIDTH its floats per vector"
#endif

namespace advplan::conv_kernels::ADVPLAN_CONV_VARIANT {

namespace {

constexpr int kBlock = 16;  // output channels per accumulator block
// Vectors of the variant's own width (CMake: 4 floats for SSE, 8 for AVX2, 16 for AVX-512): a
// block is kBlock / kWidth of them. Wider vector types than the unit has compile to scalar code.
constexpr int kWidth = ADVPLAN_CONV_WIDTH;
constexpr int kParts = kBlock / kWidth;
static_assert(kBlock % kWidth == 0, "the block must be whole vectors");
typedef float Vec __attribute__((vector_size(kWidth * sizeof(float))));
struct Block {
  Vec part[kParts];
};

// One vector-sized copy per part: a single unaligned vector load or store each (one copy of the
// whole block would go through the stack and stall store-to-load forwarding).
inline Block load(const float* p) {
  Block b;
  for (int k = 0; k < kParts; ++k) std::memcpy(&b.part[k], p + k * kWidth, sizeof(Vec));
  return b;
}

inline void multiply_add(Block& acc, float x, const Block& w) {
  for (int k = 0; k < kParts; ++k) acc.part[k] += x * w.part[k];
}

inline void store_relu(float* p, Block b) {
  const Vec zero = {};
  for (int k = 0; k < kParts; ++k) {
    const Vec relu = b.part[k] > zero ? b.part[k] : zero;
    std::memcpy(p + k * kWidth, &relu, sizeof(Vec));
  }
}

inline int imax(int a, int b) { return a > b ? a : b; }
inline int imin(int a, int b) { return a < b ? a : b; }

/// P consecutive interior output positions (all taps inside the input) share each weight load.
template <int P>
inline void interior(const Layer& c, const float* x, float* y, int l) {
  const float* xs = x + (l * c.stride - c.padding) * c.in_channels;
  const int step = c.stride * c.in_channels;
  const int taps = c.kernel * c.in_channels;
  for (int o = 0; o + kBlock <= c.out_channels; o += kBlock) {
    Block acc[P];
    for (int p = 0; p < P; ++p) acc[p] = load(c.bias + o);
    for (int r = 0; r < taps; ++r) {
      const Block w = load(c.weight + r * c.out_channels + o);
      for (int p = 0; p < P; ++p) multiply_add(acc[p], xs[r + p * step], w);
    }
    for (int p = 0; p < P; ++p) store_relu(y + (l + p) * c.out_channels + o, acc[p]);
  }
}

/// Any output position: taps in the padding are skipped; channels beyond the last whole block
/// are summed one by one (same order).
inline void general(const Layer& c, const float* x, float* y, int l) {
  const int first_tap = imax(0, c.padding - l * c.stride);
  const int last_tap = imin(c.kernel, c.in_length + c.padding - l * c.stride);
  float* out = y + l * c.out_channels;
  int o = 0;
  for (; o + kBlock <= c.out_channels; o += kBlock) {
    Block acc = load(c.bias + o);
    for (int j = first_tap; j < last_tap; ++j) {
      const float* x_row = x + (l * c.stride - c.padding + j) * c.in_channels;
      const float* w_row = c.weight + j * c.in_channels * c.out_channels + o;
      for (int i = 0; i < c.in_channels; ++i) multiply_add(acc, x_row[i], load(w_row + i * c.out_channels));
    }
    store_relu(out + o, acc);
  }
  for (; o < c.out_channels; ++o) {
    float acc = c.bias[o];
    for (int j = first_tap; j < last_tap; ++j) {
      const float* x_row = x + (l * c.stride - c.padding + j) * c.in_channels;
      for (int i = 0; i < c.in_channels; ++i) acc += x_row[i] * c.weight[(j * c.in_channels + i) * c.out_channels + o];
    }
    out[o] = acc > 0.0f ? acc : 0.0f;
  }
}

}  // namespace

// flatten: every call inside is inlined, so all of the variant's wide instructions lie within this
// one exported function (test_packaging.py checks the wheel's extension for wide instructions
// anywhere else).
__attribute__((flatten)) void conv_relu(const Layer& c, const float* x, float* y, int batch) {
  const int inner_first = (c.padding + c.stride - 1) / c.stride;
  const int inner_last = (c.in_length + c.padding - c.kernel) / c.stride;  // last l with all taps inside
  const bool blocked = c.out_channels % kBlock == 0;
  for (int b = 0; b < batch; ++b) {
    const float* xb = x + static_cast<long long>(b) * c.in_length * c.in_channels;
    float* yb = y + static_cast<long long>(b) * c.out_length * c.out_channels;
    for (int l = 0; l < c.out_length; ++l) {
      if (!blocked || l < inner_first || l + 1 > inner_last) {
        general(c, xb, yb, l);
      } else if (l + 3 <= inner_last) {
        interior<4>(c, xb, yb, l);
        l += 3;
      } else {
        interior<2>(c, xb, yb, l);
        ++l;
      }
    }
  }
}

}  // namespace advplan::conv_kernels::ADVPLAN_CONV_VARIANT
