#pragma once

#include <stdexcept>
#include <string>

namespace cairn {

/// Thrown for bad input: a file, a request, a parameter or a user action that
/// Cairn cannot use. The message is one line naming the input and the problem,
/// fit to show a user as it is ("stone_003.obj: 14 boundary edges (holes)").
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Thrown when a required system facility (an EGL display, a GPU driver, a
/// port) is unavailable. The message names what is missing.
class EnvironmentError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace cairn
