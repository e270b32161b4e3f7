#pragma once

#include <stdexcept>
#include <string>

namespace advplan {

/// Base of every error advplan raises for files, parsing and world state.
/// Argument errors (wrong size, NaN, unknown names) are std::invalid_argument instead.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A file that does not exist or cannot be read.
class FileNotFound : public Error {
 public:
  using Error::Error;
};

}  // namespace advplan
