#pragma once

#include <string>
#include <utility>
#include <vector>

namespace advplan::detail {

/// What advplan reads from an SRDF: groups and disabled collision pairs (names only; the
/// URDF loader resolves them against the model).
struct SrdfGroup {
  std::string name;
  int line = 0;
  std::vector<std::pair<std::string, std::string>> chains;  ///< (base_link, tip_link)
  std::vector<std::string> joints;
};

struct SrdfDisabledPair {
  std::string link1, link2;
  int line = 0;
};

struct SrdfContents {
  std::string source;  ///< file path, or "<string>"
  std::vector<SrdfGroup> groups;
  std::vector<SrdfDisabledPair> disabled_pairs;
};

/// Parses SRDF XML. Throws advplan::Error naming `source` and the line for malformed input.
SrdfContents parse_srdf(const std::string& xml, const std::string& source);

/// Reads a whole text file; throws FileNotFound naming `what` and the path.
std::string read_text_file(const std::string& path, const std::string& what);

}  // namespace advplan::detail
