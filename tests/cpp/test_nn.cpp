#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "advplan/nn/discriminator_network.hpp"
#include "test_support.hpp"

using namespace advplan;

namespace {

/// A safetensors file written by hand: the header's JSON, then the tensors' float32 bytes in order.
struct Tensor {
  std::string name;
  std::vector<int> shape;
  std::vector<float> values;
};

std::string write_network(const std::string& file, int samples, int width, int kernel, const std::vector<int>& channels,
                          const std::vector<int>& strides, const std::vector<Tensor>& tensors) {
  auto list = [](const std::vector<int>& v) {
    std::string text = "[";
    for (std::size_t i = 0; i < v.size(); ++i) text += (i ? "," : "") + std::to_string(v[i]);
    return text + "]";
  };
  std::string header = "{\"__metadata__\":{\"format\":\"advplan.discriminator\",\"samples\":\"" + std::to_string(samples) +
                       "\",\"width\":\"" + std::to_string(width) + "\",\"kernel\":\"" + std::to_string(kernel) +
                       "\",\"channels\":\"" + list(channels) + "\",\"strides\":\"" + list(strides) + "\"}";
  std::size_t offset = 0;
  for (const Tensor& t : tensors) {
    const std::size_t bytes = t.values.size() * sizeof(float);
    header += ",\"" + t.name + "\":{\"dtype\":\"F32\",\"shape\":" + list(t.shape) + ",\"data_offsets\":[" +
              std::to_string(offset) + "," + std::to_string(offset + bytes) + "]}";
    offset += bytes;
  }
  header += "}";
  const std::string path = (std::filesystem::temp_directory_path() / file).string();
  std::ofstream out(path, std::ios::binary);
  const std::uint64_t size = header.size();
  for (int b = 0; b < 8; ++b) out.put(static_cast<char>((size >> (8 * b)) & 0xFF));  // little-endian
  out << header;
  for (const Tensor& t : tensors) out.write(reinterpret_cast<const char*>(t.values.data()), static_cast<std::streamsize>(t.values.size() * sizeof(float)));
  return path;
}

/// PyTorch's Conv1d (zero padding kernel / 2) + ReLU layers, then Linear on the (channel, position)
/// flattening, written the plainest way, in double: the reference the dispatched kernels must meet.
double reference_logit(const std::vector<float>& input, int samples, int width, int kernel, const std::vector<int>& channels,
                       const std::vector<int>& strides, const std::vector<Tensor>& tensors) {
  // x[c][t], channel-first, from the row-major (samples × width) input.
  std::vector<std::vector<double>> x(static_cast<std::size_t>(width), std::vector<double>(static_cast<std::size_t>(samples)));
  for (int t = 0; t < samples; ++t) {
    for (int c = 0; c < width; ++c) x[c][t] = input[static_cast<std::size_t>(t * width + c)];
  }
  const int pad = kernel / 2;
  for (std::size_t layer = 0; layer < channels.size(); ++layer) {
    const auto& w = tensors[2 * layer].values;
    const auto& b = tensors[2 * layer + 1].values;
    const int in_c = static_cast<int>(x.size()), in_len = static_cast<int>(x[0].size());
    const int out_len = (in_len + 2 * pad - kernel) / strides[layer] + 1;
    std::vector<std::vector<double>> y(static_cast<std::size_t>(channels[layer]), std::vector<double>(static_cast<std::size_t>(out_len)));
    for (int o = 0; o < channels[layer]; ++o) {
      for (int t = 0; t < out_len; ++t) {
        double sum = b[o];
        for (int c = 0; c < in_c; ++c) {
          for (int j = 0; j < kernel; ++j) {
            const int at = t * strides[layer] + j - pad;
            if (at >= 0 && at < in_len) sum += w[static_cast<std::size_t>((o * in_c + c) * kernel + j)] * x[c][at];
          }
        }
        y[o][t] = std::max(0.0, sum);
      }
    }
    x = std::move(y);
  }
  const auto& fc_w = tensors[2 * channels.size()].values;
  double logit = tensors[2 * channels.size() + 1].values[0];
  const int length = static_cast<int>(x[0].size());
  for (std::size_t c = 0; c < x.size(); ++c) {
    for (int l = 0; l < length; ++l) logit += fc_w[c * length + l] * x[c][l];
  }
  return logit;
}

}  // namespace

TEST(DiscriminatorNetwork, AOneWeightNetworkGivesTheLogitWorkedByHand) {
  // One channel, kernel 1: y = relu(2x − 1) per sample, logit = 0.5 + Σ y. Inputs (0, 1, 2) give
  // y = (0, 1, 3), logit 4.5; (−1, 0.25, 0.5): y = (0, 0, 0), logit 0.5.
  const std::vector<Tensor> tensors{{"conv1.weight", {1, 1, 1}, {2.0f}}, {"conv1.bias", {1}, {-1.0f}},
                                    {"fc.weight", {1, 3}, {1.0f, 1.0f, 1.0f}}, {"fc.bias", {1}, {0.5f}}};
  auto network = DiscriminatorNetwork::load(write_network("advplan_nn_by_hand.safetensors", 3, 1, 1, {1}, {1}, tensors));
  EXPECT_EQ(network.multiply_adds(), 3 + 3);
  const std::vector<float> inputs{0.0f, 1.0f, 2.0f, -1.0f, 0.25f, 0.5f};
  for (const std::string& kernel : DiscriminatorNetwork::available_kernels()) {
    network.use_kernel(kernel);
    float logits[2];
    network.forward(inputs.data(), 2, logits);
    EXPECT_EQ(logits[0], 4.5f) << kernel;
    EXPECT_EQ(logits[1], 0.5f) << kernel;
  }
}

TEST(DiscriminatorNetwork, EveryKernelMatchesThePlainForwardPass) {
  // Two layers (stride 1, then 2), padding at both ends, odd lengths, batches of 1 and 7.
  const int samples = 9, width = 4, kernel = 3;
  const std::vector<int> channels{5, 3}, strides{1, 2};
  std::mt19937 rng(11);
  std::normal_distribution<float> normal(0.0f, 0.5f);
  auto random = [&](std::size_t n) {
    std::vector<float> v(n);
    for (float& x : v) x = normal(rng);
    return v;
  };
  const int out_len = (samples + 2 * (kernel / 2) - kernel) / 2 + 1;
  const std::vector<Tensor> tensors{{"conv1.weight", {5, 4, 3}, random(5 * 4 * 3)}, {"conv1.bias", {5}, random(5)},
                                    {"conv2.weight", {3, 5, 3}, random(3 * 5 * 3)}, {"conv2.bias", {3}, random(3)},
                                    {"fc.weight", {1, 3 * out_len}, random(static_cast<std::size_t>(3 * out_len))},
                                    {"fc.bias", {1}, random(1)}};
  auto network = DiscriminatorNetwork::load(write_network("advplan_nn_two_layers.safetensors", samples, width, kernel, channels,
                                                          strides, tensors));
  const int batch = 7;
  const std::vector<float> inputs = random(static_cast<std::size_t>(batch * samples * width));
  std::vector<double> expected(batch);
  double spread = 0;
  for (int i = 0; i < batch; ++i) {
    const std::vector<float> one(inputs.begin() + i * samples * width, inputs.begin() + (i + 1) * samples * width);
    expected[i] = reference_logit(one, samples, width, kernel, channels, strides, tensors);
    spread = std::max(spread, std::abs(expected[i] - expected[0]));
  }
  ASSERT_GT(spread, 0.05);  // inputs the network tells apart: a constant output would not pass
  std::vector<float> first;
  for (const std::string& name : DiscriminatorNetwork::available_kernels()) {
    network.use_kernel(name);
    std::vector<float> logits(batch);
    network.forward(inputs.data(), batch, logits.data());
    for (int i = 0; i < batch; ++i) EXPECT_NEAR(logits[i], expected[i], 1e-5 * (1 + std::abs(expected[i]))) << name << ", input " << i;
    float alone;
    network.forward(inputs.data() + 3 * samples * width, 1, &alone);
    EXPECT_EQ(alone, logits[3]) << name << ": a batch of one gives the bits of the same input in a batch";
    if (first.empty()) first = logits;
    EXPECT_EQ(logits, first) << name << " differs from " << DiscriminatorNetwork::available_kernels().front();
  }
  EXPECT_EQ(DiscriminatorNetwork::available_kernels(), test::expected_kernels({"v4", "v3", "v2"}));  // each run above
  EXPECT_THROW(network.use_kernel("v9"), std::invalid_argument);
}
