#include "advplan/nn/discriminator_network.hpp"

#include <cmath>
#include <cstdint>
#include <cassert>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "advplan/error.hpp"
#include "nn/conv_kernels.hpp"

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
  network.use_kernel(available_kernels().front());
  return network;
}

long long DiscriminatorNetwork::multiply_adds() const {
  long long total = fc_weight_.size();
  for (const auto& conv : convs_) total += static_cast<long long>(conv.out_length) * conv.out_channels * conv.in_channels * conv.kernel;
  return total;
}

std::vector<std::string> DiscriminatorNetwork::available_kernels() {
  int count = 0;
  const char* const* names = conv_kernels::available(&count);
  return {names, names + count};
}

void DiscriminatorNetwork::use_kernel(const std::string& name) {
  const conv_kernels::ConvRelu kernel = conv_kernels::find(name.c_str());
  if (!kernel) {
    std::string known;
    for (const auto& k : available_kernels()) known += (known.empty() ? "" : ", ") + k;
    throw std::invalid_argument("DiscriminatorNetwork: no kernel '" + name + "' on this CPU (available: " + known + ")");
  }
  kernel_ = kernel;
  kernel_name_ = name;
}

void DiscriminatorNetwork::forward(const float* inputs, int batch, float* logits) const {
  if (batch <= 0) return;
  assert(kernel_ != nullptr);
  thread_local std::vector<float> activation_a, activation_b;
  const float* in = inputs;
  std::vector<float>* out = &activation_a;
  for (const Conv& conv : convs_) {
    // Direct convolution, channel-last, in the dispatched kernel (see conv_kernels.hpp). (An
    // im2col GEMM spends more on packing than on arithmetic at this size.)
    out->resize(static_cast<std::size_t>(batch) * conv.out_length * conv.out_channels);
    const conv_kernels::Layer layer{conv.weight.data(), conv.bias.data(), conv.in_channels, conv.out_channels, conv.kernel,
                                    conv.stride, conv.padding, conv.in_length, conv.out_length};
    kernel_(layer, in, out->data(), batch);
    in = out->data();
    out = out == &activation_a ? &activation_b : &activation_a;
  }
  const Conv& last = convs_.back();
  const Eigen::Map<const MatrixRf> features(in, batch, static_cast<Eigen::Index>(last.out_length) * last.out_channels);
  Eigen::Map<Eigen::VectorXf>(logits, batch) = (features * fc_weight_).array() + fc_bias_;
}

}  // namespace advplan
