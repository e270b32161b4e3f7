#pragma once

// The discriminator's convolution layers, compiled once per x86-64 level (v2: SSE4.2, v3: AVX2,
// v4: AVX-512) and chosen at run time, so a portable build runs the vector units the CPU has.
// Every variant is the same source: elementwise multiplies and adds in one fixed order, without
// fused multiply-adds (-ffp-contract=off), so all give the same bits — a seeded run does not
// depend on the CPU it runs on.

namespace advplan::conv_kernels {

/// One conv1d layer with ReLU, channel-last: x is batch × in_length × in_channels, y batch ×
/// out_length × out_channels; weight rows are (tap, in_channel), each out_channels wide.
struct Layer {
  const float* weight;
  const float* bias;
  int in_channels, out_channels, kernel, stride, padding, in_length, out_length;
};

using ConvRelu = void (*)(const Layer& layer, const float* x, float* y, int batch);

/// Variant names, fastest the CPU can run first ("v4", "v3", "v2"; "generic" off x86-64).
const char* const* available(int* count);
/// The kernel of a variant; null for an unknown name or one this CPU cannot run.
ConvRelu find(const char* name);

#define ADVPLAN_DECLARE_CONV_VARIANT(ns) \
  namespace ns {                         \
  void conv_relu(const Layer& layer, const float* x, float* y, int batch); \
  }
ADVPLAN_DECLARE_CONV_VARIANT(v2)
ADVPLAN_DECLARE_CONV_VARIANT(v3)
ADVPLAN_DECLARE_CONV_VARIANT(v4)
ADVPLAN_DECLARE_CONV_VARIANT(generic)
#undef ADVPLAN_DECLARE_CONV_VARIANT

}  // namespace advplan::conv_kernels
