#include "json_input.hpp"

namespace tcss::tool {

const Json& field(const Json& obj, const std::string& key) {
  if (!obj.is_object()) throw InputError("expected a JSON object holding '" + key + "'");
  auto it = obj.find(key);
  if (it == obj.end()) throw InputError("missing field '" + key + "'");
  return *it;
}

double number(const Json& v, const std::string& what) {
  if (!v.is_number()) throw InputError(what + " must be a number");
  const double x = v.get<double>();
  if (!std::isfinite(x)) throw InputError(what + " must be finite");
  return x;
}

std::vector<double> numbers(const Json& v, const std::string& what, std::size_t n) {
  if (!v.is_array()) throw InputError(what + " must be an array of numbers");
  if (n != 0 && v.size() != n) {
    throw InputError(what + " must have " + std::to_string(n) + " elements, not " +
                     std::to_string(v.size()));
  }
  std::vector<double> out;
  out.reserve(v.size());
  for (std::size_t i = 0; i < v.size(); ++i) {
    out.push_back(number(v[i], what + "[" + std::to_string(i) + "]"));
  }
  return out;
}

std::vector<std::vector<double>> matrix(const Json& v, const std::string& what, std::size_t rows,
                                        std::size_t cols) {
  if (!v.is_array()) throw InputError(what + " must be an array of rows");
  if (rows != 0 && v.size() != rows) {
    throw InputError(what + " must have " + std::to_string(rows) + " rows, not " +
                     std::to_string(v.size()));
  }
  std::vector<std::vector<double>> out;
  for (std::size_t i = 0; i < v.size(); ++i) {
    auto row = numbers(v[i], what + "[" + std::to_string(i) + "]", cols);
    if (!out.empty() && row.size() != out.front().size()) {
      throw InputError(what + " rows must all have the same length");
    }
    out.push_back(std::move(row));
  }
  return out;
}

}  // namespace tcss::tool
