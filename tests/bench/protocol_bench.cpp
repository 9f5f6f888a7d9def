// Protocol costs per 4 ms tick: a request decoded and queued by ControllerLink, one
// ProtocolServer step with both arms' requests, an answer encoded.
#include <benchmark/benchmark.h>

#include "drivers/controller/controller_link.hpp"
#include "firmware/protocol_server.hpp"

namespace {

using namespace tcss;
namespace pc = drivers::controller;

class Port final : public firmware::SkillPort {
 public:
  void activate(const control::SelectionVectors&) noexcept override {
    csm = control::CsmState::kExecuting;
  }
  bool transition(const control::SelectionVectors&) noexcept override { return true; }
  void deactivate() noexcept override { csm = control::CsmState::kIdle; }
  control::CsmState state() const noexcept override { return csm; }
  bool suspend_request() const noexcept override { return false; }
  bool blocking_returns_active() const noexcept override { return false; }
  void set_path_stopped(bool) noexcept override {}
  control::CsmState csm = control::CsmState::kIdle;
};

pc::ProtocolMessage request(std::uint8_t arm, pc::ProtocolInstruction in) {
  pc::ProtocolMessage m;
  m.arm = arm;
  m.instruction = in;
  (void)pc::set_protocol_string(m.string1, "222331");
  return m;
}

void BM_RequestDecodeAndQueue(benchmark::State& state) {
  pc::ControllerLink link;
  pc::ProtocolMessage m = request(0, pc::ProtocolInstruction::kTransition);
  static hal::CanFrame frames[256];
  for (int i = 0; i < 256; ++i) {
    m.counter = static_cast<std::uint8_t>(i);
    (void)pc::encode_request(m, frames[i]);
  }
  std::size_t k = 0;
  for (auto _ : state) {
    link.protocol().clear_tick();
    benchmark::DoNotOptimize(link.on_frame(frames[k]));
    k = (k + 1) & 255U;
  }
}
BENCHMARK(BM_RequestDecodeAndQueue);

void BM_ServerStepTwoRequests(benchmark::State& state) {
  Port l, r;
  firmware::ProtocolServer server(l, r);
  pc::ProtocolMessage reqs[2] = {request(0, pc::ProtocolInstruction::kActivate),
                                 request(1, pc::ProtocolInstruction::kActivate)};
  pc::ProtocolMessage ans[2];
  std::int64_t t = 0;
  server.step(t, reqs, 2, ans, 2);
  reqs[0] = request(0, pc::ProtocolInstruction::kPoll);
  reqs[1] = request(1, pc::ProtocolInstruction::kTransition);
  for (auto _ : state) {
    t += 4'000'000;
    benchmark::DoNotOptimize(server.step(t, reqs, 2, ans, 2));
    benchmark::DoNotOptimize(ans);
  }
}
BENCHMARK(BM_ServerStepTwoRequests);

void BM_AnswerEncode(benchmark::State& state) {
  pc::ProtocolRx rx;
  pc::ProtocolMessage a = request(1, pc::ProtocolInstruction::kPoll);
  hal::CanFrame f;
  for (auto _ : state) {
    benchmark::DoNotOptimize(rx.make_answer(a, f));
    benchmark::DoNotOptimize(f);
  }
}
BENCHMARK(BM_AnswerEncode);

}  // namespace
BENCHMARK_MAIN();
