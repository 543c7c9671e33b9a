#pragma once

namespace cairn {

/// The release of this build ("0.1.0"), from the top-level CMake project.
inline const char* Version() {
  return CAIRN_VERSION;
}

}  // namespace cairn
