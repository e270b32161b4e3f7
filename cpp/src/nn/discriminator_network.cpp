#include "advplan/nn/discriminator_network.hpp"

#include <cmath>
#include <cstdint>
#include <algorithm>
#include <array>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "advplan/error.hpp"

namespace advplan {

namespace {

using json = nlohmann::json;

std::string shape_string(const std::vector<long long>& shape) {
  std::string out = "[";
  for (std::size_t i = 0; i < shape.size(); ++i) out += (i ? ", " : "") + std::to_string(shape[i]);
  return out + "]";
}

/// The tensors and metadata of a safetensors file, checked against the file's size.
struct SafetensorsFile {
  std::string path;
  std::string bytes;  ///< the whole file
  std::size_t data_start = 0;
  json header;
  std::map<std::string, std::string> metadata;

  static SafetensorsFile read(const std::string& path) {
    SafetensorsFile file;
    file.path = path;
    std::ifstream in(path, std::ios::binary);
    if (!in) throw FileNotFound("cannot open weights file '" + path + "'");
    std::ostringstream contents;
    contents << in.rdbuf();
    file.bytes = contents.str();
    if (file.bytes.size() < 8) throw Error("weights file '" + path + "' is truncated: " + std::to_string(file.bytes.size()) + " bytes, no header");
    std::uint64_t header_size = 0;
    for (int i = 7; i >= 0; --i) header_size = (header_size << 8) | static_cast<unsigned char>(file.bytes[i]);
    if (header_size > file.bytes.size() - 8) {
      throw Error("weights file '" + path + "' is truncated: its header claims " + std::to_string(header_size) +
                  " bytes, the file holds " + std::to_string(file.bytes.size() - 8) + " after the size field");
    }
    file.data_start = 8 + header_size;
    try {
      file.header = json::parse(file.bytes.begin() + 8, file.bytes.begin() + static_cast<std::ptrdiff_t>(file.data_start));
    } catch (const json::exception& error) {
      throw Error("weights file '" + path + "': the safetensors header is not valid JSON: " + error.what());
    }
    if (!file.header.is_object()) throw Error("weights file '" + path + "': the safetensors header is not a JSON object");
    if (file.header.contains("__metadata__")) {
      for (const auto& [key, value] : file.header["__metadata__"].items()) {
        if (!value.is_string()) throw Error("weights file '" + path + "': metadata '" + key + "' is not a string");
        file.metadata[key] = value.get<std::string>();
      }
    }
    return file;
  }

  std::string where(const std::string& tensor) const { return "weights file '" + path + "': tensor '" + tensor + "'"; }

  /// A float32 tensor of the given shape, copied out.
  std::vector<float> tensor(const std::string& name, const std::vector<long long>& shape) const {
    if (!header.contains(name)) throw Error(where(name) + " is missing");
    const json& entry = header[name];
    try {
      const std::string dtype = entry.at("dtype").get<std::string>();
      if (dtype != "F32") throw Error(where(name) + " has dtype " + dtype + ", expected F32");
      const auto actual = entry.at("shape").get<std::vector<long long>>();
      if (actual != shape) throw Error(where(name) + " has shape " + shape_string(actual) + ", expected " + shape_string(shape));
      const auto offsets = entry.at("data_offsets").get<std::vector<std::uint64_t>>();
      long long count = 1;
      for (long long d : shape) count *= d;
      if (offsets.size() != 2 || offsets[1] < offsets[0] || offsets[1] - offsets[0] != static_cast<std::uint64_t>(count) * 4) {
        throw Error(where(name) + " has data offsets that do not match its shape");
      }
      if (data_start + offsets[1] > bytes.size()) {
        throw Error(where(name) + " is truncated: its data ends at byte " + std::to_string(data_start + offsets[1]) +
                    ", the file has " + std::to_string(bytes.size()));
      }
      std::vector<float> values(static_cast<std::size_t>(count));
      std::memcpy(values.data(), bytes.data() + data_start + offsets[0], static_cast<std::size_t>(count) * 4);
      for (float v : values) {
        if (!std::isfinite(v)) throw Error(where(name) + " contains NaN or infinity");
      }
      return values;
    } catch (const json::exception& error) {
      throw Error(where(name) + ": malformed entry: " + error.what());
    }
  }

  std::string meta(const std::string& key) const {
    const auto it = metadata.find(key);
    if (it == metadata.end()) throw Error("weights file '" + path + "': metadata '" + key + "' is missing");
    return it->second;
  }
  int meta_int(const std::string& key) const {
    try {
      return std::stoi(meta(key));
    } catch (const std::logic_error&) {
      throw Error("weights file '" + path + "': metadata '" + key + "' is not an integer: '" + meta(key) + "'");
    }
  }
  std::vector<int> meta_ints(const std::string& key) const {
    try {
      return json::parse(meta(key)).get<std::vector<int>>();
    } catch (const json::exception&) {
      throw Error("weights file '" + path + "': metadata '" + key + "' is not a JSON list of integers: '" + meta(key) + "'");
    }
  }
};

}  // namespace

DiscriminatorNetwork DiscriminatorNetwork::load(const std::string& path) {
  const SafetensorsFile file = SafetensorsFile::read(path);
  if (file.metadata.count("format") == 0 || file.metadata.at("format") != "advplan.discriminator") {
    throw Error("weights file '" + path + "' is not an advplan discriminator (metadata 'format' must be 'advplan.discriminator')");
  }
  DiscriminatorNetwork network;
  network.metadata_ = file.metadata;
  network.samples_ = file.meta_int("samples");
  network.width_ = file.meta_int("width");
  const int kernel = file.meta_int("kernel");
  const std::vector<int> channels = file.meta_ints("channels");
  const std::vector<int> strides = file.meta_ints("strides");
  // Each size within [1, 2^16]: products of a few stay far from int overflow, and a real network is
  // far smaller (advplan's: 30 samples, 6 wide, 16 channels, kernel 5).
  constexpr int limit = 1 << 16;
  const auto in_range = [](int value) { return value >= 1 && value <= limit; };
  bool sizes_ok = in_range(network.samples_) && in_range(network.width_) && in_range(kernel) && kernel % 2 == 1 &&
                  !channels.empty() && channels.size() == strides.size() && channels.size() <= 64;
  for (std::size_t i = 0; sizes_ok && i < channels.size(); ++i) sizes_ok = in_range(channels[i]) && in_range(strides[i]);
  if (!sizes_ok) {
    throw Error("weights file '" + path + "': inconsistent architecture metadata (samples, width, channels and strides in "
                "[1, 65536], an odd kernel, one stride per layer)");
  }
  int in_channels = network.width_, length = network.samples_;
  for (std::size_t i = 0; i < channels.size(); ++i) {
    Conv conv;
    conv.in_channels = in_channels;
    conv.out_channels = channels[i];
    conv.kernel = kernel;
    conv.stride = strides[i];
    conv.padding = kernel / 2;
    conv.in_length = length;
    conv.out_length = (length + 2 * conv.padding - kernel) / conv.stride + 1;
    const std::string name = "conv" + std::to_string(i + 1);
    const auto w = file.tensor(name + ".weight", {conv.out_channels, conv.in_channels, kernel});
    const auto b = file.tensor(name + ".bias", {conv.out_channels});
    conv.weight.resize(kernel * conv.in_channels, conv.out_channels);
    for (int o = 0; o < conv.out_channels; ++o) {
      for (int c = 0; c < conv.in_channels; ++c) {
        for (int j = 0; j < kernel; ++j) conv.weight(j * conv.in_channels + c, o) = w[(o * conv.in_channels + c) * kernel + j];
      }
    }
    conv.bias = Eigen::Map<const Eigen::RowVectorXf>(b.data(), conv.out_channels);
    network.convs_.push_back(std::move(conv));
    in_channels = channels[i];
    length = network.convs_.back().out_length;
  }
  // PyTorch flattens (channel, position); the C++ layers keep (position, channel).
  const auto w = file.tensor("fc.weight", {1, static_cast<long long>(in_channels) * length});
  network.fc_weight_.resize(in_channels * length);
  for (int c = 0; c < in_channels; ++c) {
    for (int l = 0; l < length; ++l) network.fc_weight_[l * in_channels + c] = w[c * length + l];
  }
  network.fc_bias_ = file.tensor("fc.bias", {1})[0];
  return network;
}

long long DiscriminatorNetwork::multiply_adds() const {
  long long total = fc_weight_.size();
  for (const auto& conv : convs_) total += static_cast<long long>(conv.out_length) * conv.out_channels * conv.in_channels * conv.kernel;
  return total;
}

namespace {

constexpr int kBlock = 16;  // output channels per vector accumulator (one AVX-512 register)
using Block = Eigen::Array<float, kBlock, 1>;

}  // namespace

template <int P>
void DiscriminatorNetwork::interior_positions(const Conv& conv, const float* x, float* y, int l) {
  // P consecutive output positions whose taps all lie inside the input share each weight load;
  // (tap, channel) rows are contiguous in the channel-last input as in the weights.
  const float* xs = x + static_cast<std::size_t>(l * conv.stride - conv.padding) * conv.in_channels;
  const std::size_t step = static_cast<std::size_t>(conv.stride) * conv.in_channels;
  float* ys = y + static_cast<std::size_t>(l) * conv.out_channels;
  const int taps = conv.kernel * conv.in_channels;
  for (int o = 0; o < conv.out_channels; o += kBlock) {
    std::array<Block, P> acc;
    acc.fill(Eigen::Map<const Block>(conv.bias.data() + o));
    for (int r = 0; r < taps; ++r) {
      const Eigen::Map<const Block> w(conv.weight.data() + static_cast<std::size_t>(r) * conv.out_channels + o);
      for (int p = 0; p < P; ++p) acc[p] += xs[r + p * step] * w;
    }
    for (int p = 0; p < P; ++p) Eigen::Map<Block>(ys + p * conv.out_channels + o) = acc[p].max(0.0f);
  }
}

void DiscriminatorNetwork::forward(const float* inputs, int batch, float* logits) const {
  if (batch <= 0) return;
  thread_local std::vector<float> activation_a, activation_b;
  const float* in = inputs;
  std::vector<float>* out = &activation_a;
  for (const Conv& conv : convs_) {
    // Direct convolution, channel-last: each output position accumulates kernel × in_channels
    // broadcast-multiply-adds into blocks of 16 output channels, which the compiler keeps in
    // vector registers. (An im2col GEMM spends more on packing than on arithmetic at this size.)
    out->resize(static_cast<std::size_t>(batch) * conv.out_length * conv.out_channels);
    const float* weight = conv.weight.data();  // row (tap, channel) holds out_channels weights
    for (int b = 0; b < batch; ++b) {
      const float* x = in + static_cast<std::size_t>(b) * conv.in_length * conv.in_channels;
      float* y_sample = out->data() + static_cast<std::size_t>(b) * conv.out_length * conv.out_channels;
      int l = 0;
      // Four (or two) output positions at a time share each weight load; the borders (where
      // taps fall into the padding) and leftover positions take the general path.
      const int inner_first = (conv.padding + conv.stride - 1) / conv.stride;
      const int inner_last = (conv.in_length + conv.padding - conv.kernel) / conv.stride;  // last l with all taps inside
      auto general = [&](int position) {
        float* y = y_sample + static_cast<std::size_t>(position) * conv.out_channels;
        const int first_tap = std::max(0, conv.padding - position * conv.stride);
        const int last_tap = std::min(conv.kernel, conv.in_length + conv.padding - position * conv.stride);
        int o = 0;
        for (; o + kBlock <= conv.out_channels; o += kBlock) {
          Block acc = Eigen::Map<const Block>(conv.bias.data() + o);
          for (int j = first_tap; j < last_tap; ++j) {
            const float* x_row = x + static_cast<std::size_t>(position * conv.stride - conv.padding + j) * conv.in_channels;
            const float* w_row = weight + static_cast<std::size_t>(j) * conv.in_channels * conv.out_channels + o;
            for (int c = 0; c < conv.in_channels; ++c) acc += x_row[c] * Eigen::Map<const Block>(w_row + c * conv.out_channels);
          }
          Eigen::Map<Block>(y + o) = acc.max(0.0f);
        }
        for (; o < conv.out_channels; ++o) {  // channels beyond the last full block
          float acc = conv.bias[o];
          for (int j = first_tap; j < last_tap; ++j) {
            const float* x_row = x + static_cast<std::size_t>(position * conv.stride - conv.padding + j) * conv.in_channels;
            for (int c = 0; c < conv.in_channels; ++c) acc += x_row[c] * conv.weight(j * conv.in_channels + c, o);
          }
          y[o] = std::max(acc, 0.0f);
        }
      };
      const bool paired = conv.out_channels % kBlock == 0;
      for (; l < conv.out_length; ++l) {
        if (!paired || l < inner_first || l + 1 > inner_last) {
          general(l);
          continue;
        }
        if (l + 3 <= inner_last) {
          interior_positions<4>(conv, x, y_sample, l);
          l += 3;
        } else {
          interior_positions<2>(conv, x, y_sample, l);
          ++l;
        }
      }
    }
    in = out->data();
    out = out == &activation_a ? &activation_b : &activation_a;
  }
  const Conv& last = convs_.back();
  const Eigen::Map<const MatrixRf> features(in, batch, static_cast<Eigen::Index>(last.out_length) * last.out_channels);
  Eigen::Map<Eigen::VectorXf>(logits, batch) = (features * fc_weight_).array() + fc_bias_;
}

}  // namespace advplan
