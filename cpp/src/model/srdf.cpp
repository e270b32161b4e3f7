#include "model/srdf.hpp"

#include <tinyxml.h>

#include <fstream>
#include <sstream>

#include "advplan/error.hpp"
#include "advplan/limits.hpp"
#include "model/xml_text.hpp"

namespace advplan::detail {

namespace {

std::string required_attribute(const TiXmlElement* element, const char* attribute, const std::string& source) {
  const char* value = element->Attribute(attribute);
  if (value == nullptr || *value == '\0') {
    std::ostringstream message;
    message << source << ":" << element->Row() << ": <" << element->Value() << "> lacks the attribute '"
            << attribute << "'";
    throw Error(message.str());
  }
  return value;
}

}  // namespace

std::string read_text_file(const std::string& path, const std::string& what) {
  std::ifstream file(path, std::ios::binary | std::ios::ate);
  if (!file) throw FileNotFound("cannot open " + what + " '" + path + "'");
  const std::streamoff size = file.tellg();
  if (size < 0) throw Error("cannot tell the size of " + what + " '" + path + "'");
  if (static_cast<std::uint64_t>(size) > limits::kDescriptionBytes) {  // refused before it is read
    throw Error(what + " '" + path + "' is " + std::to_string(size) + " bytes, more than the " +
                std::to_string(limits::kDescriptionBytes >> 20) + " MiB a robot description may take");
  }
  file.seekg(0);
  std::string contents(static_cast<std::size_t>(size), '\0');
  if (!file.read(contents.data(), size)) throw Error("cannot read " + what + " '" + path + "'");
  return contents;
}

SrdfContents parse_srdf(const std::string& xml, const std::string& source) {
  check_xml_text(xml, source, "SRDF");
  TiXmlDocument document;
  document.Parse(xml.c_str());
  if (document.Error()) {
    std::ostringstream message;
    message << source << ":" << document.ErrorRow() << ":" << document.ErrorCol()
            << ": malformed SRDF XML: " << document.ErrorDesc();
    throw Error(message.str());
  }
  const TiXmlElement* robot = document.FirstChildElement("robot");
  if (robot == nullptr) throw Error(source + ": SRDF has no <robot> element");

  SrdfContents contents;
  contents.source = source;
  for (const TiXmlElement* group = robot->FirstChildElement("group"); group != nullptr;
       group = group->NextSiblingElement("group")) {
    SrdfGroup parsed;
    parsed.name = required_attribute(group, "name", source);
    parsed.line = group->Row();
    for (const TiXmlElement* chain = group->FirstChildElement("chain"); chain != nullptr;
         chain = chain->NextSiblingElement("chain")) {
      parsed.chains.emplace_back(required_attribute(chain, "base_link", source),
                                 required_attribute(chain, "tip_link", source));
    }
    for (const TiXmlElement* joint = group->FirstChildElement("joint"); joint != nullptr;
         joint = joint->NextSiblingElement("joint")) {
      parsed.joints.push_back(required_attribute(joint, "name", source));
    }
    contents.groups.push_back(std::move(parsed));
  }
  for (const TiXmlElement* pair = robot->FirstChildElement("disable_collisions"); pair != nullptr;
       pair = pair->NextSiblingElement("disable_collisions")) {
    if (contents.disabled_pairs.size() >= static_cast<std::size_t>(limits::kSrdfPairs)) {
      throw Error(source + ":" + std::to_string(pair->Row()) + ": more than " + std::to_string(limits::kSrdfPairs) +
                  " <disable_collisions> entries");
    }
    contents.disabled_pairs.push_back(
        {required_attribute(pair, "link1", source), required_attribute(pair, "link2", source), pair->Row()});
  }
  return contents;
}

}  // namespace advplan::detail
