// tcss-irc5: the emulated IRC5 main computer's task programs. For now it checks programs
// (--check); running them against the firmware comes with the motion generation.
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "sim/task_program.hpp"

namespace {

void usage(std::FILE* out) {
  std::fputs(
      "usage: tcss-irc5 --check PROGRAM...\n"
      "       tcss-irc5 --help\n"
      "\n"
      "The emulated IRC5 main computer. Task programs are written in the RAPID-like task\n"
      "language of docs/task-language.md: one MODULE T_ROB_L or T_ROB_R per .mod file.\n"
      "\n"
      "  --check PROGRAM...  parse and check the programs without running them (programs\n"
      "                      given together run together: at most one per arm, and the\n"
      "                      synchronisation of dual-arm skills is checked across them);\n"
      "                      prints each program's skills with their constraint types, or\n"
      "                      the first error as file:line:col: message\n"
      "  --help              this text\n"
      "\n"
      "Exit status: 0 programs are valid, 2 an error (bad program or bad usage).\n",
      out);
}

}  // namespace

int main(int argc, char** argv) {
  using namespace tcss;
  bool check = false;
  std::vector<std::string> files;
  for (int i = 1; i < argc; ++i) {
    const char* a = argv[i];
    if (std::strcmp(a, "--help") == 0 || std::strcmp(a, "-h") == 0) {
      usage(stdout);
      return 0;
    }
    if (std::strcmp(a, "--check") == 0) {
      check = true;
    } else if (a[0] == '-' && a[1] != '\0') {
      std::fprintf(stderr, "tcss-irc5: unknown option %s (see tcss-irc5 --help)\n", a);
      return 2;
    } else {
      files.emplace_back(a);
    }
  }
  if (!check) {
    std::fputs(
        "tcss-irc5: running task programs is not available yet; only --check is implemented "
        "(see tcss-irc5 --help)\n",
        stderr);
    return 2;
  }
  if (files.empty()) {
    std::fputs("tcss-irc5: --check needs at least one program file (see tcss-irc5 --help)\n",
               stderr);
    return 2;
  }
  try {
    std::vector<sim::Program> programs;
    programs.reserve(files.size());
    for (const auto& f : files)
      programs.push_back(sim::load_task_program(f));
    sim::check_task_set(programs);
    for (const auto& p : programs)
      std::printf("%s\n", sim::format_skills(p).c_str());
  } catch (const sim::TaskProgramError& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 2;
  }
  return 0;
}
