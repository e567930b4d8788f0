// `rowfeed bench …`: performance figures. Benchmarks measure wall time here, in tools/,
// and nowhere else; the firmware and the plant only ever see simulated time.
#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <utility>
#include <vector>
#if defined(__x86_64__) || defined(__i386__)
#include <x86intrin.h>
#endif

#include "hal/sim/sim_backend.hpp"

#include "tools/cli/app.hpp"
#include "cmd_dem.hpp"
#include "tools/cli/commands.hpp"
#include "rig/cycle_test.hpp"
#include "sequences/homing.hpp"

namespace rowfeed::tools {

namespace {

struct BenchOptions {
  CommonOptions common;
  int repeats = 5;
  bool profile = false;
};

// Where a scan's wall time goes, by phase: the sim backend and a wrapper around the program
// say where the scan is, and this adds up the steady clock between their calls.
enum Part { kFirmwareIo, kProgram, kHalRead, kHalWrite, kPulses, kMachine, kScoring, kParts };
constexpr std::array<const char*, kParts> kPartNames = {
    "firmware: binding, input filters, process image, task", "firmware: program (step chains, IEC blocks)",
    "hal sim: read (sensors, axis status)",                   "hal sim: write (outputs, axis commands)",
    "hal sim: pulse generators, reference",                   "plant: machine sub-steps",
    "plant: seedlings and scoring"};

// The time-stamp counter where there is one: a steady_clock reading costs 50-90 ns on this
// VM's kvm-clock, as much as a plant sub-step, and would swamp what it measures.
std::uint64_t ticks() {
#if defined(__x86_64__) || defined(__i386__)
  unsigned aux = 0;
  return __rdtscp(&aux);  // waits for the work before it: the part's tail is not charged to the next
#else
  return static_cast<std::uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count());
#endif
}

class PhaseClock final : public hal::sim::SimPhaseObserver {
 public:
  void enter(hal::sim::SimPhase p) override {
    using P = hal::sim::SimPhase;
    switch (p) {
      case P::outside: to(kFirmwareIo); break;
      case P::read: to(kHalRead); break;
      case P::write: to(kHalWrite); break;
      case P::pulses: to(kPulses); break;
      case P::machine: to(kMachine); break;
      case P::scoring: to(kScoring); break;
    }
  }
  void to(Part p) {
    const std::uint64_t now = ticks();
    ticks_[part_] += now - last_;
    ++calls_[part_];
    part_ = p;
    last_ = now;
  }
  void start() {
    last_ = ticks();
    part_ = kFirmwareIo;
  }
  // In ns, the readings' own cost included (taking it out back-to-back-calibrated left
  // some parts negative: a reading costs less in a cold loop than in a tight one).
  std::array<double, kParts> ns(double ns_per_tick) const {
    std::array<double, kParts> out{};
    for (std::size_t i = 0; i < kParts; ++i) out[i] = static_cast<double>(ticks_[i]) * ns_per_tick;
    return out;
  }
  std::uint64_t readings() const {
    std::uint64_t n = 0;
    for (auto c : calls_) n += c;
    return n;
  }

 private:
  std::array<std::uint64_t, kParts> ticks_{};
  std::array<std::uint64_t, kParts> calls_{};
  Part part_ = kFirmwareIo;
  std::uint64_t last_ = 0;
};

class TimedProgram final : public firmware::Program {
 public:
  TimedProgram(firmware::Program& inner, PhaseClock& clock) : inner_(inner), clock_(clock) {}
  void update(hal::Duration now, hal::Duration period) override {
    clock_.to(kProgram);
    inner_.update(now, period);
    clock_.to(kFirmwareIo);
  }
  void on_fault(hal::Duration now) override { inner_.on_fault(now); }

 private:
  firmware::Program& inner_;
  PhaseClock& clock_;
};

// Ticks one reading costs (back to back), and ns per tick (against the steady clock).
std::pair<double, double> calibrate_ticks() {
  constexpr int n = 200000;
  const std::uint64_t a = ticks();
  std::uint64_t b = a;
  for (int i = 0; i < n; ++i) b = ticks();
  const double per_reading = static_cast<double>(b - a) / n;
  const auto w0 = std::chrono::steady_clock::now();
  const std::uint64_t t0 = ticks();
  while (std::chrono::steady_clock::now() - w0 < std::chrono::milliseconds(20)) {
  }
  const double ns = std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - w0).count();
  return {per_reading, ns / static_cast<double>(ticks() - t0)};
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const auto n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

struct PhaseRun {
  std::array<double, kParts> ns_per_sim_ms{};
  double instrumented_ns_per_sim_ms = 0, sim_ms = 0, reading_ns = 0;
  std::uint64_t scans = 0, substeps = 0, readings = 0;
};

// One homing run with the phase clock in it; the breakdown per simulated millisecond.
PhaseRun profile_run(const rig::ConfigFolder& config) {
  rig::Rig rig(config, rig::WorldChoice{});
  sequences::HomingProgram program(sequences::HomingPlan::feeder_default(), rig.image(), rig.io(), rig.alarms());
  PhaseClock clock;
  TimedProgram timed(program, clock);
  rig.sim()->set_phase_observer(&clock);
  firmware::CyclicTask task = rig.make_task(timed);
  const auto [per_reading, ns_per_tick] = calibrate_ticks();
  clock.start();
  const auto t0 = std::chrono::steady_clock::now();
  task.run_until([&] { return program.homed() || rig.alarms().any_active(); }, std::chrono::seconds(60));
  clock.to(kFirmwareIo);
  const double wall_ns = std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count();
  rig.sim()->set_phase_observer(nullptr);
  PhaseRun r;
  r.sim_ms = hal::to_seconds(task.now()) * 1e3;
  const auto ns = clock.ns(ns_per_tick);
  for (std::size_t i = 0; i < kParts; ++i) r.ns_per_sim_ms[i] = ns[i] / r.sim_ms;
  r.instrumented_ns_per_sim_ms = wall_ns / r.sim_ms;
  r.reading_ns = per_reading * ns_per_tick;
  r.scans = task.stats().scans;
  r.substeps = rig.sim()->substeps();
  r.readings = clock.readings();
  return r;
}

// Each phase's median over `repeats` runs: a preemption lands in one phase of one run.
void profile_scan(const rig::ConfigFolder& config, int repeats) {
  std::vector<PhaseRun> runs;
  for (int k = 0; k < repeats; ++k) runs.push_back(profile_run(config));
  auto med = [&](auto get) {
    std::vector<double> v;
    for (const auto& r : runs) v.push_back(get(r));
    return median(v);
  };
  std::array<double, kParts> part{};
  double total = 0;
  for (std::size_t i = 0; i < kParts; ++i) {
    part[i] = med([i](const PhaseRun& r) { return r.ns_per_sim_ms[i]; });
    total += part[i];
  }
  const PhaseRun& r0 = runs.front();
  std::printf("profile of the homing run (%.0f ms simulated, %llu scans, %llu plant sub-steps): wall time by phase,\n",
              r0.sim_ms, static_cast<unsigned long long>(r0.scans), static_cast<unsigned long long>(r0.substeps));
  std::printf("median of %d runs; %llu clock readings a run of about %.1f ns each are included (%.0f ns per simulated ms)\n",
              repeats, static_cast<unsigned long long>(r0.readings), med([](const PhaseRun& r) { return r.reading_ns; }),
              med([](const PhaseRun& r) { return r.instrumented_ns_per_sim_ms; }));
  std::printf("%-56s %12s %8s\n", "phase", "ns/sim ms", "share");
  for (std::size_t i = 0; i < kParts; ++i)
    std::printf("%-56s %12.1f %7.1f%%\n", kPartNames[i], part[i], total > 0 ? 100.0 * part[i] / total : 0.0);
  std::printf("%-56s %12.1f %7.1f%%\n", "total", total, 100.0);
  std::printf("profile_ns_per_sim_ms=%.1f", total);
  const char* keys[kParts] = {"firmware_io", "program", "hal_read", "hal_write", "pulses", "machine", "scoring"};
  for (std::size_t i = 0; i < kParts; ++i) std::printf(" %s=%.1f", keys[i], part[i]);
  std::printf("\n");
}


void bench_scan(const BenchOptions& o) {
  std::vector<double> ratios;
  double sim_s = 0;
  std::uint64_t scans = 0, substeps = 0;
  double substep_ms = 0.0, period_ms = 0.0;
  const rig::ConfigFolder config = config_folder(o.common);
  if (o.profile) profile_scan(config, o.repeats);
  for (int r = 0; r < o.repeats; ++r) {
    rig::Rig rig(config, rig::WorldChoice{});
    sequences::HomingProgram program(sequences::HomingPlan::feeder_default(), rig.image(), rig.io(), rig.alarms());
    firmware::CyclicTask task = rig.make_task(program);
    const auto t0 = std::chrono::steady_clock::now();
    task.run_until([&] { return program.homed() || rig.alarms().any_active(); }, std::chrono::seconds(60));
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    sim_s = hal::to_seconds(task.now());
    scans = task.stats().scans;
    substeps = rig.sim()->substeps();
    substep_ms = hal::to_seconds(rig.sim()->substep()) * 1e3;
    period_ms = hal::to_seconds(config.task.period) * 1e3;
    ratios.push_back(sim_s / wall);
    std::printf("run %d: %.3f s simulated in %.4f s wall = %.0fx real time\n", r + 1, sim_s, wall,
                sim_s / wall);
  }
  const double m = median(ratios);
  std::printf("homing run, %g ms scans, %g ms plant sub-steps: median %.0fx real time over %d runs\n", period_ms,
              substep_ms, m, o.repeats);
  std::printf("sim_s_per_wall_s=%.0f scans=%llu substeps=%llu sim_s=%.3f repeats=%d\n", m,
              static_cast<unsigned long long>(scans), static_cast<unsigned long long>(substeps),
              sim_s, o.repeats);
}

// The whole 72-cell, 2-tray table at 16/20/24/min with the analytic plug.
void bench_cycletest(const BenchOptions& o) {
  std::vector<double> walls, ratios;
  double sim_s = 0;
  std::uint64_t scans = 0, substeps = 0;
  const rig::ConfigFolder config = config_folder(o.common);
  for (int r = 0; r < o.repeats; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    sim_s = 0;
    scans = substeps = 0;
    for (double rate : {16.0, 20.0, 24.0}) {
      const rig::RateResult res = rig::run_cycle_test(config, rig::CycleTestOptions{}, rate);
      sim_s += res.sim_s;
      scans += res.scans;
      substeps += res.substeps;
    }
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    walls.push_back(wall);
    ratios.push_back(sim_s / wall);
    std::printf("run %d: the 16/20/24 table (%.1f s simulated) in %.3f s wall = %.0fx real time\n", r + 1,
                sim_s, wall, sim_s / wall);
  }
  std::printf("72-cell, 2 trays, analytic plug: median %.3f s wall for the table, %.0fx real time (%d runs)\n",
              median(walls), median(ratios), o.repeats);
  std::printf("sim_s_per_wall_s=%.0f table_wall_s=%.3f sim_s=%.2f scans=%llu substeps=%llu repeats=%d\n",
              median(ratios), median(walls), sim_s, static_cast<unsigned long long>(scans),
              static_cast<unsigned long long>(substeps), o.repeats);
}

}  // namespace

void register_bench(CLI::App& app) {
  auto* bench = app.add_subcommand("bench", "performance figures (not tests)");
  bench->require_subcommand(1);
  auto o = std::make_shared<BenchOptions>();
  register_bench_realtime(*bench);
  register_bench_dem(*bench);
  auto* scan = bench->add_subcommand("scan", "simulated seconds per wall second of the homing run");
  add_common_options(*scan, o->common);
  scan->add_option("--repeats", o->repeats, "runs; the median is reported")
      ->check(integer_in(1, 100))
      ->capture_default_str();
  scan->add_flag("--profile", o->profile,
                 "first the wall time split by phase (firmware, HAL, plant, scoring), median of --repeats runs");
  scan->callback([o] {
    apply_log_level(o->common.log_level);
    bench_scan(*o);
  });
  auto* cyc = bench->add_subcommand("cycletest", "wall time of the 72-cell 16/20/24 cycle-test table");
  add_common_options(*cyc, o->common);
  cyc->add_option("--repeats", o->repeats, "runs; the median is reported")
      ->check(integer_in(1, 100))
      ->capture_default_str();
  cyc->callback([o] {
    apply_log_level(o->common.log_level);
    bench_cycletest(*o);
  });
}

}  // namespace rowfeed::tools
