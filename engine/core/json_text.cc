#include "engine/core/json_text.h"

#include <limits>

#include "engine/core/error.h"

namespace cairn {

nlohmann::json ParseJson(const std::string& text, const std::string& source) {
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& error) {
    // "[json.exception.parse_error.101] parse error at line 1, column 2: …":
    // the id is nlohmann's, not the user's; keep what follows it, on one line.
    std::string what = error.what();
    if (const size_t id_end = what.find("] ");
        what.rfind("[json.exception.", 0) == 0 && id_end != std::string::npos) {
      what.erase(0, id_end + 2);
    }
    constexpr size_t kLongest = 200;  // a fuzzed number can be thousands of digits
    if (what.size() > kLongest) what = what.substr(0, kLongest) + "…";
    for (char& c : what) {
      if (c == '\n' || c == '\r') c = ' ';
    }
    throw InputError(source + ": not valid JSON (" + what + ")");
  }
}

std::string DumpJson(const nlohmann::json& value, int indent) {
  return value.dump(indent, ' ', false, nlohmann::json::error_handler_t::replace);
}

int WholeNumber(const nlohmann::json& value) {
  if (value.is_number_unsigned()) {
    if (value.get<unsigned long long>() <= std::numeric_limits<int>::max()) {
      return static_cast<int>(value.get<unsigned long long>());
    }
  } else if (value.is_number_integer()) {
    const long long whole = value.get<long long>();
    if (whole >= std::numeric_limits<int>::min() && whole <= std::numeric_limits<int>::max()) {
      return static_cast<int>(whole);
    }
  } else {
    throw nlohmann::json::type_error::create(302, "expected a whole number, not " + value.dump(),
                                             &value);
  }
  throw nlohmann::json::type_error::create(302, "whole number out of range: " + value.dump(),
                                           &value);
}

}  // namespace cairn
