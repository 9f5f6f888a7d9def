// Foundation benchmarks: ring push/pop, joint-frame codec, sim-transport send/receive and the
// pass-through control tick. `make bench` writes JSON to build/bench/.
#include <benchmark/benchmark.h>

#include <chrono>
#include <memory>

#include "drivers/joint_stream/joint_frame.hpp"
#include "hal/clock.hpp"
#include "hal/sim_can_bus.hpp"
#include "hal/spsc_ring.hpp"
#include "lockstep_rig.hpp"

namespace {

using namespace tcss;

void BM_SpscRingPushPop(benchmark::State& state) {
  static hal::SpscRing<hal::CanFrame, 512> ring;
  hal::CanFrame f;
  f.len = 64;
  for (auto _ : state) {
    benchmark::DoNotOptimize(ring.try_push(f));
    hal::CanFrame out;
    benchmark::DoNotOptimize(ring.try_pop(out));
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_SpscRingPushPop);

drivers::JointSample bench_sample() {
  double q[7] = {0.1, -0.5, 0.9, -1.3, 0.2, 0.4, -0.7};
  double qd[7] = {0.01, -0.02, 0.03, 0.0, 0.1, -0.1, 0.05};
  drivers::JointSample s;
  (void)drivers::make_joint_sample(q, qd, 12345, 0, s);
  return s;
}

void BM_JointFrameEncode(benchmark::State& state) {
  drivers::JointSample s = bench_sample();
  hal::CanFrame f;
  for (auto _ : state) {
    ++s.counter;
    benchmark::DoNotOptimize(drivers::encode_joint_frame(0x100, 0x1100, s, f));
    benchmark::DoNotOptimize(f);
  }
}
BENCHMARK(BM_JointFrameEncode);

void BM_JointFrameDecode(benchmark::State& state) {
  hal::CanFrame f;
  (void)drivers::encode_joint_frame(0x100, 0x1100, bench_sample(), f);
  drivers::JointSample s;
  for (auto _ : state) {
    benchmark::DoNotOptimize(drivers::decode_joint_frame(f, 0x1100, s));
    benchmark::DoNotOptimize(s);
  }
}
BENCHMARK(BM_JointFrameDecode);

void BM_SimBusSendReceive(benchmark::State& state) {
  const std::string name = "bench-" + std::to_string(::getpid());
  hal::SimCanBus tx, rx;
  if (!tx.open(name, {}) || !rx.open(name, {})) {
    state.SkipWithError("cannot open the sim bus");
    return;
  }
  hal::CanFrame f;
  (void)drivers::encode_joint_frame(0x100, 0x1100, bench_sample(), f);
  for (auto _ : state) {
    benchmark::DoNotOptimize(tx.try_send(f));
    hal::CanFrame g;
    benchmark::DoNotOptimize(rx.try_receive(g));
  }
  hal::SimCanBus::unlink(name);
}
BENCHMARK(BM_SimBusSendReceive);

// One full 4 ms period of the lockstep rig: the emulated main computer encodes and sends two
// set points, the firmware's tick drains, decodes, supervises, forwards and publishes
// telemetry, and the emulated axes computer consumes and reports feedback.
void BM_PassThroughPeriodWithPeers(benchmark::State& state) {
  auto rig = std::make_unique<test::LockstepRig>();
  for (int i = 0; i < 20; ++i)
    rig->step();
  for (auto _ : state)
    benchmark::DoNotOptimize(rig->step());
}
BENCHMARK(BM_PassThroughPeriodWithPeers);

// The firmware's tick alone (ControlCycle::run_tick), timed around the call only.
void BM_PassThroughControlTick(benchmark::State& state) {
  auto rig = std::make_unique<test::LockstepRig>();
  for (int i = 0; i < 20; ++i)
    rig->step();
  for (auto _ : state) {
    const std::int64_t due = rig->timer.due_ns(rig->timer.stats().ticks);
    rig->clock.set_ns(due - 1'000'000);
    rig->main_computer.step(rig->seq, rig->seq * 0.004, *rig->mc_bus);
    rig->pump(*rig->fw_controller, rig->rings[1]);
    rig->pump(*rig->fw_axes, rig->rings[2]);
    const hal::TickInfo tick = rig->timer.wait_next();
    const auto t0 = std::chrono::steady_clock::now();
    rig->cycle.run_tick(tick, rig->clock);
    const auto t1 = std::chrono::steady_clock::now();
    state.SetIterationTime(std::chrono::duration<double>(t1 - t0).count());
    hal::CanFrame f;
    while (rig->ax_bus->try_receive(f) == hal::IoResult::kOk)
      rig->axes_computer.on_frame(f);
    rig->clock.set_ns(tick.t_due_ns + 1'000'000);
    rig->axes_computer.step(rig->seq, rig->clock.now_ns(), *rig->ax_bus);
    ++rig->seq;
    firmware::CycleRecord r;
    while (rig->telemetry.try_pop(r)) {
    }
  }
}
BENCHMARK(BM_PassThroughControlTick)->UseManualTime();

}  // namespace

BENCHMARK_MAIN();
