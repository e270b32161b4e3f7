#pragma once

#include <string>

#include "advplan/error.hpp"

namespace advplan::detail {

/// Throws Error("<source>:line:col: …") unless `text` is UTF-8 without NUL bytes. Run before TinyXML
/// (and urdfdom, which uses it) sees a file: TinyXML 2.6 reads past the end of a buffer that ends in
/// a broken multi-byte sequence (found by fuzzing), and a NUL would silently cut the document short.
inline void check_xml_text(const std::string& text, const std::string& source, const char* kind) {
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
}

}  // namespace advplan::detail
