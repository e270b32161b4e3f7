#pragma once

#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace advplan {

namespace conv_kernels {
struct Layer;  // cpp/src/nn/conv_kernels.hpp: the dispatched convolutions stay internal
}

/// The discriminator D exported by advplan.discriminator (PyTorch), evaluated in C++ (float32):
/// conv1d layers with ReLU over the K resampled states (channels = the representation's width,
/// kernel k, padding k / 2), then one fully connected layer to a logit.
class DiscriminatorNetwork {
 public:
  /// Reads a safetensors file. Throws FileNotFound, or Error naming the file and, where it applies,
  /// the tensor: truncated files, a malformed header, missing or misshapen tensors, dtypes other
  /// than F32, metadata that is missing or not advplan's.
  static DiscriminatorNetwork load(const std::string& path);

  int samples() const { return samples_; }
  int width() const { return width_; }
  const std::map<std::string, std::string>& metadata() const { return metadata_; }
  /// Multiply-adds of one evaluation.
  long long multiply_adds() const;

  /// The activations of a forward pass, owned by the caller (a planner's CostWorkspace, or the call
  /// itself), so that no thread keeps a large batch's activations after it.
  struct Activations {
    std::vector<float> a, b;
  };
  /// Logits of `batch` inputs, each samples × width floats (row-major, as MotionEncoder writes
  /// them), into logits[0 … batch). Thread-safe (each thread its own Activations); allocates only
  /// when a batch is larger than any `activations` has held.
  void forward(const float* inputs, int batch, float* logits, Activations& activations) const;
  /// The same with activations of its own, freed on return.
  void forward(const float* inputs, int batch, float* logits) const;

  /// The convolution kernels this CPU can run, fastest first ("v4" AVX-512, "v3" AVX2, "v2"
  /// SSE4.2; "generic" off x86-64). All give the same bits; a loaded network uses the first.
  static std::vector<std::string> available_kernels();
  const std::string& kernel() const { return kernel_name_; }
  /// Chooses the kernel by name; throws std::invalid_argument for one this CPU cannot run.
  void use_kernel(const std::string& name);

 private:
  using MatrixRf = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  struct Conv {
    int in_channels, out_channels, kernel, stride, padding, in_length, out_length;
    MatrixRf weight;          ///< (kernel · in_channels) × out_channels, rows ordered (tap, channel)
    Eigen::RowVectorXf bias;  ///< out_channels
  };
  std::vector<Conv> convs_;
  Eigen::VectorXf fc_weight_;  ///< channel-last order (position, channel)
  float fc_bias_ = 0.0f;
  int samples_ = 0;
  int width_ = 0;
  std::map<std::string, std::string> metadata_;
  std::string kernel_name_;
  void (*kernel_)(const conv_kernels::Layer& layer, const float* x, float* y, int batch) = nullptr;
};

}  // namespace advplan
