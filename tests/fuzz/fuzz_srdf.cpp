// libFuzzer target: SRDF text with the shipped human arm URDF (groups, disabled collision pairs,
// group chains), then FK and collision geometry of the chain the SRDF selects.
#include <cstdint>
#include <exception>
#include <fstream>
#include <sstream>
#include <string>

#include "fuzz_common.hpp"

namespace {

const std::string& arm_urdf() {
  static const std::string text = [] {
    std::ifstream file(ADVPLAN_SOURCE_DIR "/data/robots/human_arm/human_arm.urdf");
    std::stringstream buffer;
    buffer << file.rdbuf();
    return buffer.str();
  }();
  return text;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string srdf(reinterpret_cast<const char*>(data), size);
  advplan::RobotLoadOptions options;
  options.srdf_xml = srdf;
  // One model per input (building the arm's collision geometry is most of an execution): the
  // SRDF alone, or its "arm" group's chain, by the input's length, so the search meets both.
  if (size % 2 == 1) options.group = "arm";
  try {
    advplan::fuzz::exercise(advplan::RobotModel::from_urdf_string(arm_urdf(), options));
  } catch (const std::exception&) {
  }
  return 0;
}
