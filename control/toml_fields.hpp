// Init-time helpers shared by tcss's TOML readers (work cell, people, scenarios): a field
// error carrying the source position, the unknown-key check, numbers. They allocate and
// throw; never call them on the 4 ms path. Each reader catches FieldError and turns it into
// its "file:line:col: sentence" result.
#pragma once

#include <toml++/toml.h>

#include <cmath>
#include <cstdint>
#include <fstream>
#include <initializer_list>
#include <sstream>
#include <string>
#include <utility>

#include "control/robot_model.hpp"

namespace tcss::control::toml_fields {

struct FieldError {
  std::uint32_t line = 0;
  std::uint32_t column = 0;
  std::string sentence;
};

/// The result of a reader that caught `f`: kInvalid at f's line and column.
inline void to_result(const FieldError& f, ModelLoadResult& r) {
  r.status = ModelLoadStatus::kInvalid;
  r.line = f.line;
  r.column = f.column;
  r.sentence = f.sentence;
}

/// Reads the whole file at `path` into `text`. When it cannot be opened, returns false with `r`
/// saying so ("cannot open the <what>; check the path").
inline bool read_file(const std::string& path, const char* what, std::string& text,
                      ModelLoadResult& r) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    r.status = ModelLoadStatus::kFileUnreadable;
    r.file = path;
    r.sentence = std::string("cannot open the ") + what + "; check the path";
    return false;
  }
  std::ostringstream all;
  all << in.rdbuf();
  text = all.str();
  return true;
}

[[noreturn]] inline void fail(const toml::source_region& where, std::string sentence) {
  throw FieldError{where.begin.line, where.begin.column, std::move(sentence)};
}

/// Every key of `t` must be one of `allowed` (a range of const char*); the error lists them.
template <typename Keys>
inline void check_keys_in(const toml::table& t, const Keys& allowed, const std::string& what) {
  for (auto&& [key, node] : t) {
    bool known = false;
    std::string list;
    for (const char* k : allowed) {
      known = known || key.str() == k;
      list += (list.empty() ? "" : ", ") + std::string(k);
    }
    if (!known) {
      fail(key.source(), "unknown key '" + std::string(key.str()) + "' in " + what +
                             "; the keys allowed there are: " + list);
    }
  }
}

inline void check_keys(const toml::table& t, std::initializer_list<const char*> allowed,
                       const std::string& what) {
  check_keys_in(t, allowed, what);
}

/// A finite number (TOML integer or float).
inline double number(const toml::node& n, const std::string& what) {
  double x = 0.0;
  if (const auto* f = n.as_floating_point()) {
    x = f->get();
  } else if (const auto* i = n.as_integer()) {
    x = static_cast<double>(i->get());
  } else {
    fail(n.source(), what + " must be a number");
  }
  if (!std::isfinite(x)) fail(n.source(), what + " must be finite");
  return x;
}

}  // namespace tcss::control::toml_fields
