// libFuzzer target: URDF text through RobotModel::from_urdf_string (urdfdom, TinyXML, advplan's
// checks), then FK and collision geometry. Any std::exception is a clean refusal; a crash, a hang,
// a leak or a sanitizer report is a finding.
#include <cstdint>
#include <exception>
#include <string>

#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  advplan::RobotLoadOptions options;
  // Relative meshes resolve against a folder that holds none; absolute ones are tried as given.
  options.base_directory = "/nonexistent-advplan-fuzz";
  try {
    advplan::fuzz::exercise(advplan::RobotModel::from_urdf_string(std::string(reinterpret_cast<const char*>(data), size), options));
  } catch (const std::exception&) {
  }
  return 0;
}
