// libFuzzer target: weight files through DiscriminatorNetwork::load (safetensors header, JSON
// metadata, tensor shapes and dtypes), then one forward pass of a network that loads.
#include <unistd.h>

#include <cstdint>
#include <exception>
#include <fstream>
#include <string>
#include <vector>

#include "advplan/nn/discriminator_network.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  // The loader reads files, as users hand it; one file per fuzzing process.
  static const std::string path = "/tmp/advplan-fuzz-" + std::to_string(getpid()) + ".safetensors";
  {
    std::ofstream file(path, std::ios::binary | std::ios::trunc);
    file.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  try {
    const auto network = advplan::DiscriminatorNetwork::load(path);
    // Absurd sizes are refused by the loader; cap what a forward pass may allocate here anyway.
    if (static_cast<long long>(network.samples()) * network.width() <= (1 << 20)) {
      std::vector<float> input(static_cast<std::size_t>(network.samples()) * network.width(), 0.5f);
      float logit = 0.0f;
      network.forward(input.data(), 1, &logit);
    }
  } catch (const std::exception&) {
  }
  return 0;
}
