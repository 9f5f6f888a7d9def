// tcss-tool: offline commands on JSON (see docs/tcss-tool.md). Usage: tcss-tool COMMAND < in.json
#include <cstdio>
#include <cstring>
#include <iostream>
#include <iterator>
#include <map>
#include <string>

#include "tool_registry.hpp"

namespace tcss::tool {
namespace {

struct Entry {
  const char* summary;
  CommandFn fn;
};

std::map<std::string, Entry>& registry() {
  static std::map<std::string, Entry> commands;
  return commands;
}

void usage(std::FILE* to) {
  std::fprintf(to,
               "usage: tcss-tool COMMAND < input.json > output.json\n\n"
               "Offline tcss computations on JSON. Bad input prints {\"error\": ...} and exits 2.\n"
               "Formats: docs/tcss-tool.md.\n\ncommands:\n");
  for (const auto& [name, entry] : registry()) {
    std::fprintf(to, "  %-12s %s\n", name.c_str(), entry.summary);
  }
}

int fail(const std::string& message) {
  std::cout << Json{{"error", message}}.dump() << "\n";
  return 2;
}

}  // namespace

bool register_command(const char* name, const char* summary, CommandFn fn) {
  registry()[name] = Entry{summary, fn};
  return true;
}

}  // namespace tcss::tool

int main(int argc, char** argv) {
  using namespace tcss::tool;
  if (argc < 2 || std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0) {
    usage(argc < 2 ? stderr : stdout);
    return argc < 2 ? 2 : 0;
  }
  auto it = registry().find(argv[1]);
  if (it == registry().end()) {
    usage(stderr);
    return fail(std::string("unknown command '") + argv[1] + "'; see tcss-tool --help");
  }
  const std::string text{std::istreambuf_iterator<char>(std::cin),
                         std::istreambuf_iterator<char>()};
  Json in;
  try {
    in = Json::parse(text);
  } catch (const Json::parse_error& e) {
    return fail(std::string("input is not valid JSON: ") + e.what());
  }
  Json out;
  try {
    it->second.fn(in, out);
  } catch (const InputError& e) {
    return fail(e.what());
  } catch (const Json::exception& e) {
    return fail(std::string("input has the wrong shape: ") + e.what());
  }
  std::cout << out.dump() << "\n";
  return 0;
}
