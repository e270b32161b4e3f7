#include "advplan/nn/discriminator_network.hpp"

#include <algorithm>
#include <cassert>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <set>
#include <nlohmann/json.hpp>

#include "advplan/error.hpp"
#include "advplan/limits.hpp"
#include "nn/conv_kernels.hpp"
#include "simd/dispatch.hpp"

namespace advplan {

namespace {

using json = nlohmann::json;

std::string shape_string(const std::vector<long long>& shape) {
  std::string out = "[";
  for (std::size_t i = 0; i < shape.size(); ++i) out += (i ? ", " : "") + std::to_string(shape[i]);
  return out + "]";
}

/// A weights file is read whole; advplan's networks take tens of kilobytes, so anything beyond the
/// limit is not a discriminator (and reading it would only spend the user's memory).
constexpr std::uint64_t kMaxFileBytes = limits::kWeightBytes;

/// One tensor's entry in the header, its extent already checked against the data section.
struct TensorEntry {
  std::string dtype;
  std::vector<long long> shape;
  std::uint64_t begin = 0, end = 0;  ///< byte offsets within the data section, begin ≤ end ≤ its size
};

/// The tensors and metadata of a safetensors file, checked against the file's size. Every number
/// comes from an untrusted file: offsets are compared by subtraction (never added, so nothing
/// wraps), the tensors must tile the data section exactly (no overlap, no bytes owned by nobody),
/// and load() requires every tensor to be one the architecture uses.
struct SafetensorsFile {
  std::string path;
  std::string bytes;  ///< the whole file
  std::size_t data_start = 0;
  std::map<std::string, TensorEntry> tensors;
  std::map<std::string, std::string> metadata;
  mutable std::set<std::string> used;

  static SafetensorsFile read(const std::string& path) {
    SafetensorsFile file;
    file.path = path;
    std::ifstream in(path, std::ios::binary | std::ios::ate);
    if (!in) throw FileNotFound("cannot open weights file '" + path + "'");
    const std::streamoff size = in.tellg();
    if (size < 0) throw Error("weights file '" + path + "': cannot tell its size");
    if (static_cast<std::uint64_t>(size) > kMaxFileBytes) {
      throw Error("weights file '" + path + "' is " + std::to_string(size) + " bytes, more than the " +
                  std::to_string(kMaxFileBytes >> 20) + " MiB a discriminator's weights may take");
    }
    in.seekg(0);
    file.bytes.resize(static_cast<std::size_t>(size));
    if (!in.read(file.bytes.data(), size)) throw Error("weights file '" + path + "': read failed");
    if (file.bytes.size() < 8) throw Error("weights file '" + path + "' is truncated: " + std::to_string(file.bytes.size()) + " bytes, no header");
    std::uint64_t header_size = 0;
    for (int i = 7; i >= 0; --i) header_size = (header_size << 8) | static_cast<unsigned char>(file.bytes[i]);
    if (header_size > file.bytes.size() - 8) {
      throw Error("weights file '" + path + "' is truncated: its header claims " + std::to_string(header_size) +
                  " bytes, the file holds " + std::to_string(file.bytes.size() - 8) + " after the size field");
    }
    file.data_start = 8 + static_cast<std::size_t>(header_size);
    json header;
    try {
      header = json::parse(file.bytes.begin() + 8, file.bytes.begin() + static_cast<std::ptrdiff_t>(file.data_start));
    } catch (const json::exception& error) {
      throw Error("weights file '" + path + "': the safetensors header is not valid JSON: " + error.what());
    }
    if (!header.is_object()) throw Error("weights file '" + path + "': the safetensors header is not a JSON object");
    const std::uint64_t data_size = file.bytes.size() - file.data_start;
    for (const auto& [name, entry] : header.items()) {
      if (name == "__metadata__") {
        if (!entry.is_object()) throw Error("weights file '" + path + "': '__metadata__' is not a JSON object");
        for (const auto& [key, value] : entry.items()) {
          if (!value.is_string()) throw Error("weights file '" + path + "': metadata '" + key + "' is not a string");
          file.metadata[key] = value.get<std::string>();
        }
      } else {
        file.tensors[name] = file.entry(name, entry, data_size);
      }
    }
    file.check_tiling(data_size);
    return file;
  }

  std::string where(const std::string& tensor) const { return "weights file '" + path + "': tensor '" + tensor + "'"; }

  TensorEntry entry(const std::string& name, const json& entry, std::uint64_t data_size) const {
    if (!entry.is_object()) throw Error(where(name) + ": its entry is not a JSON object");
    TensorEntry parsed;
    const auto dtype = entry.find("dtype");
    if (dtype == entry.end() || !dtype->is_string()) throw Error(where(name) + ": 'dtype' is missing or not a string");
    parsed.dtype = dtype->get<std::string>();
    const auto shape = entry.find("shape");
    if (shape == entry.end() || !shape->is_array()) throw Error(where(name) + ": 'shape' is missing or not a list");
    for (const json& d : *shape) {
      // is_number_unsigned: a JSON integer ≥ 0 that fits 64 bits (negatives, fractions and larger
      // numbers parse as other kinds); bounded further so that a product of a few cannot overflow.
      if (!d.is_number_unsigned() || d.get<std::uint64_t>() > (std::uint64_t{1} << 31)) {
        throw Error(where(name) + ": shape " + shape->dump() + " is not a list of integers in [0, 2^31]");
      }
      parsed.shape.push_back(static_cast<long long>(d.get<std::uint64_t>()));
    }
    const auto offsets = entry.find("data_offsets");
    if (offsets == entry.end() || !offsets->is_array() || offsets->size() != 2 || !(*offsets)[0].is_number_unsigned() ||
        !(*offsets)[1].is_number_unsigned()) {
      throw Error(where(name) + ": data_offsets " + (offsets == entry.end() ? std::string("missing") : offsets->dump()) +
                  " are not two integers ≥ 0");
    }
    parsed.begin = (*offsets)[0].get<std::uint64_t>();
    parsed.end = (*offsets)[1].get<std::uint64_t>();
    if (parsed.begin > parsed.end) throw Error(where(name) + ": data_offsets " + offsets->dump() + " end before they begin");
    if (parsed.end > data_size) {
      throw Error(where(name) + " is truncated: its data ends at byte " + std::to_string(parsed.end) + " of the data section, which has " +
                  std::to_string(data_size));
    }
    return parsed;
  }

  /// The tensors' extents, sorted, must cover [0, data_size) with neither gap nor overlap.
  void check_tiling(std::uint64_t data_size) const {
    std::vector<std::pair<const std::string*, const TensorEntry*>> sorted;
    for (const auto& [name, t] : tensors) sorted.emplace_back(&name, &t);
    std::sort(sorted.begin(), sorted.end(), [](const auto& a, const auto& b) {
      return a.second->begin != b.second->begin ? a.second->begin < b.second->begin : a.second->end < b.second->end;
    });
    std::uint64_t covered = 0;
    const std::string* previous = nullptr;
    for (const auto& [name, t] : sorted) {
      if (t->begin < covered) throw Error(where(*name) + " overlaps tensor '" + *previous + "'");
      if (t->begin > covered) {
        throw Error("weights file '" + path + "': bytes " + std::to_string(covered) + "–" + std::to_string(t->begin) +
                    " of the data section belong to no tensor");
      }
      covered = t->end;
      previous = name;
    }
    if (covered != data_size) {
      throw Error("weights file '" + path + "': bytes " + std::to_string(covered) + "–" + std::to_string(data_size) +
                  " of the data section belong to no tensor");
    }
  }

  /// A float32 tensor of the given shape, copied out.
  std::vector<float> tensor(const std::string& name, const std::vector<long long>& shape) const {
    const auto found = tensors.find(name);
    if (found == tensors.end()) throw Error(where(name) + " is missing");
    const TensorEntry& t = found->second;
    if (t.dtype != "F32") throw Error(where(name) + " has dtype " + t.dtype + ", expected F32");
    if (t.shape != shape) throw Error(where(name) + " has shape " + shape_string(t.shape) + ", expected " + shape_string(shape));
    // The expected shape comes from architecture metadata already bounded by load(): no overflow.
    std::uint64_t count = 1;
    for (long long d : shape) count *= static_cast<std::uint64_t>(d);
    if (t.end - t.begin != count * 4) {
      throw Error(where(name) + " has data_offsets [" + std::to_string(t.begin) + ", " + std::to_string(t.end) + "]: " +
                  std::to_string(t.end - t.begin) + " bytes, its shape needs " + std::to_string(count * 4));
    }
    std::vector<float> values(static_cast<std::size_t>(count));
    std::memcpy(values.data(), bytes.data() + data_start + t.begin, static_cast<std::size_t>(count) * 4);
    for (float v : values) {
      if (!std::isfinite(v)) throw Error(where(name) + " contains NaN or infinity");
    }
    used.insert(name);
    return values;
  }

  /// After load() took what the architecture needs: a tensor left over means the file describes
  /// another network than its metadata says.
  void check_all_used() const {
    for (const auto& [name, t] : tensors) {
      if (used.count(name) == 0) throw Error(where(name) + " is not part of the network the metadata describes");
    }
  }

  std::string meta(const std::string& key) const {
    const auto it = metadata.find(key);
    if (it == metadata.end()) throw Error("weights file '" + path + "': metadata '" + key + "' is missing");
    return it->second;
  }
  /// The whole string must be a decimal integer that fits an int ("30abc", " 30", "3e1" are refused).
  int meta_int(const std::string& key) const {
    const std::string text = meta(key);
    int value = 0;
    const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
    if (text.empty() || error != std::errc() || end != text.data() + text.size()) {
      throw Error("weights file '" + path + "': metadata '" + key + "' is not an integer: '" + text + "'");
    }
    return value;
  }
  std::vector<int> meta_ints(const std::string& key) const {
    const std::string text = meta(key);
    const auto refuse = [&] {
      return Error("weights file '" + path + "': metadata '" + key + "' is not a JSON list of integers: '" + text + "'");
    };
    json list;
    try {
      list = json::parse(text);
    } catch (const json::exception&) {
      throw refuse();
    }
    if (!list.is_array()) throw refuse();
    std::vector<int> values;
    for (const json& v : list) {
      if (!v.is_number_integer() || v.get<long long>() < std::numeric_limits<int>::min() ||
          v.get<long long>() > std::numeric_limits<int>::max()) {
        throw refuse();
      }
      values.push_back(static_cast<int>(v.get<long long>()));
    }
    return values;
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
  file.check_all_used();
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
  return simd::as_strings(names, count);
}

void DiscriminatorNetwork::use_kernel(const std::string& name) {
  const conv_kernels::ConvRelu kernel = conv_kernels::find(name.c_str());
  if (!kernel) simd::throw_unknown_kernel("DiscriminatorNetwork: no kernel", name, available_kernels());
  kernel_ = kernel;
  kernel_name_ = name;
}

void DiscriminatorNetwork::forward(const float* inputs, int batch, float* logits) const {
  Activations activations;
  forward(inputs, batch, logits, activations);
}

void DiscriminatorNetwork::forward(const float* inputs, int batch, float* logits, Activations& activations) const {
  if (batch <= 0) return;
  assert(kernel_ != nullptr);
  std::vector<float>& activation_a = activations.a;
  std::vector<float>& activation_b = activations.b;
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
