#pragma once
// Paths shared by the C++ tests: the repository and ../shared/data (override: ADVPLAN_SHARED_DATA).

#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "advplan/model/robot_model.hpp"

namespace advplan::test {

inline std::string source_dir() { return ADVPLAN_SOURCE_DIR; }

inline std::string shared_data_dir() {
  const char* env = std::getenv("ADVPLAN_SHARED_DATA");
  return env != nullptr ? env : ADVPLAN_SHARED_DATA_DIR;
}

inline RobotModel load_human_arm() {
  RobotLoadOptions options;
  options.base_link = "torso";
  options.tip_link = "hand";
  return RobotModel::from_urdf_file(source_dir() + "/data/robots/human_arm/human_arm.urdf", options);
}

/// The Panda from its collision meshes (panda.urdf) or its primitive description (panda_collision.urdf).
inline RobotModel load_panda(const std::string& urdf = "panda.urdf") {
  const std::string root = shared_data_dir() + "/robots/panda";
  RobotLoadOptions options;
  options.srdf_path = root + "/srdf/panda.srdf";
  options.group = "arm";
  options.package_map = {{"example-robot-data/robots/panda_description", root}};
  return RobotModel::from_urdf_file(root + "/urdf/" + urdf, options);
}

inline RobotModel load_iiwa() {
  RobotLoadOptions options;
  options.tip_link = "lbr_iiwa_link_7";
  return RobotModel::from_urdf_file(shared_data_dir() + "/robots/kuka_iiwa/model.urdf", options);
}

/// The x86-64 levels ("v2", "v3", "v4") this CPU runs, from /proc/cpuinfo's flags (the psABI's
/// lists) — independent of the dispatcher's own test, which the kernel tests check against it.
inline std::set<std::string> cpu_levels() {
  std::ifstream cpuinfo("/proc/cpuinfo");
  std::string line;
  std::set<std::string> flags;
  while (std::getline(cpuinfo, line)) {
    if (line.rfind("flags", 0) != 0) continue;
    std::istringstream words(line.substr(line.find(':') + 1));
    for (std::string word; words >> word;) flags.insert(word);
    break;
  }
  const std::vector<std::pair<std::string, std::vector<std::string>>> levels{
      {"v2", {"cx16", "lahf_lm", "popcnt", "sse4_1", "sse4_2", "ssse3"}},
      {"v3", {"avx", "avx2", "bmi1", "bmi2", "f16c", "fma", "abm", "movbe", "xsave"}},
      {"v4", {"avx512f", "avx512bw", "avx512cd", "avx512dq", "avx512vl"}}};
  std::set<std::string> runs;
  for (const auto& [level, needs] : levels) {
    for (const auto& flag : needs) {
      if (flags.count(flag) == 0) return runs;
    }
    runs.insert(level);
  }
  return runs;
}

/// Of `compiled` (fastest first), those this CPU runs.
inline std::vector<std::string> expected_kernels(const std::vector<std::string>& compiled) {
  const auto levels = cpu_levels();
  std::vector<std::string> out;
  for (const auto& name : compiled) {
    if (levels.count(name)) out.push_back(name);
  }
  return out;
}

}  // namespace advplan::test
