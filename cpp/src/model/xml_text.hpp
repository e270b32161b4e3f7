#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <string>

#include "advplan/error.hpp"
#include "advplan/limits.hpp"

namespace advplan::detail {

void check_xml_depth(const std::string& text, const std::string& source, const char* kind);

/// Throws Error("<source>:line:col: …") unless `text` is UTF-8 without NUL bytes, at most
/// limits::kDescriptionBytes long and nested at most limits::kXmlDepth deep. Run before TinyXML (and
/// urdfdom, which uses it) sees a file: TinyXML 2.6 reads past the end of a buffer that ends in a
/// broken multi-byte sequence (found by fuzzing), a NUL would silently cut the document short, and
/// its parser recurses once per nesting level.
inline void check_xml_text(const std::string& text, const std::string& source, const char* kind) {
  if (text.size() > limits::kDescriptionBytes) {
    throw Error(source + ": " + kind + " text is " + std::to_string(text.size()) + " bytes, more than the " +
                std::to_string(limits::kDescriptionBytes >> 20) + " MiB a robot description may take");
  }
  int line = 1, column = 1;
  const auto fail = [&](const std::string& what) {
    throw Error(source + ":" + std::to_string(line) + ":" + std::to_string(column) + ": not " + kind + " text: " + what);
  };
  const auto* bytes = reinterpret_cast<const unsigned char*>(text.data());
  const std::size_t n = text.size();
  for (std::size_t i = 0; i < n;) {
    const unsigned char c = bytes[i];
    int length = 0;
    unsigned int code = 0, least = 0;
    if (c == 0) fail("a NUL byte");
    if (c < 0x80) {
      length = 1;
    } else if ((c & 0xE0) == 0xC0) {
      length = 2, code = c & 0x1F, least = 0x80;
    } else if ((c & 0xF0) == 0xE0) {
      length = 3, code = c & 0x0F, least = 0x800;
    } else if ((c & 0xF8) == 0xF0) {
      length = 4, code = c & 0x07, least = 0x10000;
    } else {
      fail("byte " + std::to_string(i) + " is not UTF-8");
    }
    if (i + length > n) fail("a UTF-8 sequence cut off at the end");
    for (int k = 1; k < length; ++k) {
      if ((bytes[i + k] & 0xC0) != 0x80) fail("byte " + std::to_string(i + k) + " is not UTF-8");
      code = (code << 6) | (bytes[i + k] & 0x3F);
    }
    if (length > 1 && (code < least || code > 0x10FFFF || (code >= 0xD800 && code <= 0xDFFF))) {
      fail("byte " + std::to_string(i) + " starts an invalid UTF-8 sequence");
    }
    if (c == '\n') {
      ++line;
      column = 1;
    } else {
      ++column;
    }
    i += length;
  }
  check_xml_depth(text, source, kind);
}

/// The elements' nesting depth, found without recursion: markup is scanned from '<' to its '>'
/// (quotes in attribute values respected), comments, CDATA, declarations and processing
/// instructions skipped. Malformed markup is left for TinyXML to report; only depth is judged here.
inline void check_xml_depth(const std::string& text, const std::string& source, const char* kind) {
  int depth = 0, line = 1;
  const std::size_t n = text.size();
  // Moves i past `end` (or to the end of the text), counting the lines it passes.
  const auto skip_past = [&](std::size_t& i, const char* end) {
    const std::size_t found = text.find(end, i);
    const std::size_t stop = found == std::string::npos ? n : found + std::char_traits<char>::length(end);
    for (; i < stop; ++i) line += text[i] == '\n';
  };
  for (std::size_t i = 0; i < n;) {
    if (text[i] != '<') {
      line += text[i++] == '\n';
      continue;
    }
    if (text.compare(i, 4, "<!--") == 0) {
      skip_past(i, "-->");
    } else if (text.compare(i, 9, "<![CDATA[") == 0) {
      skip_past(i, "]]>");
    } else if (text.compare(i, 2, "<?") == 0) {
      skip_past(i, "?>");
    } else if (text.compare(i, 2, "<!") == 0) {  // a declaration; an internal DTD subset ends in "]>"
      // '[' is looked for only up to the declaration's first '>': a search to the end of the text
      // for every declaration would make many declarations cost quadratic time.
      const std::size_t close = std::min(text.find('>', i), n);
      const bool subset = std::find(text.begin() + static_cast<std::ptrdiff_t>(i), text.begin() + static_cast<std::ptrdiff_t>(close), '[') !=
                          text.begin() + static_cast<std::ptrdiff_t>(close);
      skip_past(i, subset ? "]>" : ">");
    } else {
      const bool closing = i + 1 < n && text[i + 1] == '/';
      const int start_line = line;
      char quote = 0;
      std::size_t j = i + 1;
      for (; j < n && (quote || text[j] != '>'); ++j) {
        line += text[j] == '\n';
        if (quote) {
          quote = text[j] == quote ? 0 : quote;
        } else if (text[j] == '"' || text[j] == '\'') {
          quote = text[j];
        }
      }
      const bool self_closing = j < n && text[j - 1] == '/';
      i = j + 1;
      if (closing) {
        depth -= depth > 0;
      } else if (!self_closing && ++depth > limits::kXmlDepth) {
        throw Error(source + ":" + std::to_string(start_line) + ": " + kind + " elements nest deeper than " +
                    std::to_string(limits::kXmlDepth) + " levels");
      }
    }
  }
}

}  // namespace advplan::detail
