// lockstep_record: writes a bench log recorded in lockstep (tests/support/lockstep_recording.hpp)
// — the golden-master logs under tests/golden/ are made with it (docs/replay.md).
//
//   lockstep_record OUT.log [--ticks N] [--gap FROM:TICKS]
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "lockstep_recording.hpp"

int main(int argc, char** argv) {
  tcss::test::RecordingPlan plan;
  std::string out;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "-h" || a == "--help") {
      std::puts(
          "usage: lockstep_record OUT.log [--ticks N] [--gap FROM:TICKS]\n"
          "Runs the firmware cycle with the emulated main computer and axes computer in\n"
          "lockstep (virtual time) for N ticks of 4 ms (default 250) and writes every frame of\n"
          "the three buses as a candump log (vcan0 sensor, vcan1 controller, vcan2 axes).\n"
          "--gap: the main computer is silent for TICKS ticks from tick FROM.");
      return 0;
    } else if (a == "--ticks" && i + 1 < argc) {
      plan.ticks = std::strtoull(argv[++i], nullptr, 10);
    } else if (a == "--gap" && i + 1 < argc) {
      const char* v = argv[++i];
      const char* colon = std::strchr(v, ':');
      if (colon == nullptr) {
        std::fprintf(stderr, "lockstep_record: --gap needs FROM:TICKS\n");
        return 2;
      }
      plan.gap_from = std::strtoll(v, nullptr, 10);
      plan.gap_ticks = std::strtoull(colon + 1, nullptr, 10);
    } else if (out.empty() && a[0] != '-') {
      out = a;
    } else {
      std::fprintf(stderr, "lockstep_record: unknown argument '%s' (see --help)\n", a.c_str());
      return 2;
    }
  }
  if (out.empty()) {
    std::fprintf(stderr, "lockstep_record: no output file (see --help)\n");
    return 2;
  }
  std::string error;
  std::uint64_t frames = 0;
  if (!tcss::test::record_lockstep_log(out, plan, error, &frames)) {
    std::fprintf(stderr, "lockstep_record: %s\n", error.c_str());
    return 1;
  }
  std::printf("lockstep_record: %llu frames, %llu ticks -> %s\n",
              static_cast<unsigned long long>(frames), static_cast<unsigned long long>(plan.ticks),
              out.c_str());
  return 0;
}
