// tcss-tool: offline commands, JSON on stdin, JSON on stdout.
//
// Each command lives in its own cmd_<name>.cpp and registers itself at static-initialisation
// time:
//
//   static const bool registered = tcss::tool::register_command(
//       "danger", "danger field of links against obstacle points", &run_danger);
//
// A command reads its input document and fills `out`. On bad input it throws
// tcss::tool::InputError with a sentence a user can act on; the dispatcher prints
// {"error": "<sentence>"} and exits 2. This is offline, init-time code: exceptions are fine here.
#pragma once

#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

namespace tcss::tool {

using Json = nlohmann::json;
using CommandFn = void (*)(const Json& in, Json& out);

/// Bad input: the message is shown to the user as {"error": message}.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

bool register_command(const char* name, const char* summary, CommandFn fn);

}  // namespace tcss::tool
