// Helpers for reading tcss-tool input documents with clear errors.
#pragma once

#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

#include "tool_registry.hpp"

namespace tcss::tool {

/// The member `key` of `obj`, or InputError("missing field 'key'").
const Json& field(const Json& obj, const std::string& key);

/// A finite number; `what` names it in the error.
double number(const Json& v, const std::string& what);

/// An array of exactly `n` finite numbers (n == 0: any length).
std::vector<double> numbers(const Json& v, const std::string& what, std::size_t n = 0);

/// A rows × cols matrix as an array of rows (rows or cols == 0: any, but rectangular).
std::vector<std::vector<double>> matrix(const Json& v, const std::string& what,
                                        std::size_t rows = 0, std::size_t cols = 0);

}  // namespace tcss::tool
