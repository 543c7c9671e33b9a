#pragma once

// JSON text in and out, one home for what every document reader and every
// JSON answer needs: nlohmann throws for more than syntax (a number too
// large for a double is out_of_range, a string that is not UTF-8 cannot be
// dumped), and a reader that catches only parse_error crashes on the rest
// (both found by the fuzz targets, tests/fuzz).

#include <nlohmann/json.hpp>
#include <string>

namespace cairn {

/// Parses `text`. @throws InputError "<source>: not valid JSON (<what is
/// wrong, with its line and column>)" for any text nlohmann refuses.
nlohmann::json ParseJson(const std::string& text, const std::string& source);

/// `value` as compact JSON text; bytes of its strings that are not UTF-8
/// are written as U+FFFD (a request's path or a file's name may carry
/// them into a message). Never throws for content.
std::string DumpJson(const nlohmann::json& value, int indent = -1);

/// `value` as a whole number: nlohmann's get<int>() of a float is a plain
/// cast, undefined behaviour when it does not fit (found by fuzzing).
/// @throws nlohmann::json::type_error (as get<>() would) when `value` is
///   not an integer in the JSON or does not fit an int.
int WholeNumber(const nlohmann::json& value);

}  // namespace cairn
