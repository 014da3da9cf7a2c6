// Speed of one paper cycle (4.1667 s simulated, 1 kHz control, T3, ideal
// sensors), single thread: the fast mode with the native RK stepper (the
// default) and with ARKODE ERKStep (its yardstick), both Bogacki-Shampine,
// h = 1 ms; the accurate mode (ARKODE ERK order 8, adaptive, rtol 1e-10).
// FastNoTrace runs on a reused workspace without a trace, as the evaluator
// does (its sampled reference is cached after the first run). Counters: RHS evaluations
// and steps per cycle, peak resident memory. And the writing of that cycle's
// trace.csv (shortest round-trip numbers; the "%.10g" ostringstream writer it
// replaced as the yardstick).
// Scaling in simulated time (issue 9 "speed"): 1, 2, 4 and 8 cycles per run,
// fast and accurate without trace on a reused workspace, and fast with the
// trace of simulate() (BM_Scaling*/cycles:N;
// scripts/bench_scaling.sh fits ms per cycle and the fixed cost per run).
// The `simulate` process as a whole: one fast cycle, the three default files
// written (and fsync'ed: results are always durable), wall time per process.
//
//   build/bin/bench_simulate                                  # everything
//   build/bin/bench_simulate --benchmark_filter=PaperCycle
//   scripts/bench_scaling.sh                                  # BM_Scaling, fitted
//   build/bin/bench_simulate --benchmark_filter=SimulateProcess
#include <benchmark/benchmark.h>
#include <sys/resource.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <sstream>

#include "child_process.hpp"

#include "switchtune/io/output.hpp"
#include "switchtune/io/scenario.hpp"
#include "switchtune/core/simulator.hpp"

using namespace switchtune;

namespace {
double peak_rss_mib() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return ru.ru_maxrss / 1024.0;  // Linux: KiB
}

/// `cycles` paper cycles (4.1667 s simulated each) per run.
void run_cycle(benchmark::State& state, const char* integrator, int fast_order = 3,
               FastBackend backend = FastBackend::native, bool trace = true, int cycles = 1) {
  char duration[64];
  std::snprintf(duration, sizeof duration, "simulation.duration_s=%.10g", 4.1667 * cycles);
  Scenario sc = load_default_scenario({std::string("simulation.integrator=") + integrator, duration,
                                       "simulation.rtol=1e-10", "simulation.fast_order=" + std::to_string(fast_order)});
  sc.simulation.integrator.fast_backend = backend;
  const SystemModel sys = build_system(sc);
  const InitialState init = initial_state(sc);
  SimulationStats stats;
  SimulationWorkspace ws;
  for (auto _ : state) {
    // With the trace: simulate() as the CLI calls it (a new workspace, every
    // sample recorded); without: a reused workspace and no trace, as the
    // evaluator runs it.
    SimulationResult r = trace ? simulate(sys, sc.simulation, init) : simulate(sys, sc.simulation, init, ws, nullptr, false);
    if (!r.ok()) state.SkipWithError(r.message.c_str());
    stats = r.stats;
    benchmark::DoNotOptimize(r.trace.samples.data());
  }
  state.counters["rhs_evals"] = static_cast<double>(stats.rhs_evals);
  state.counters["steps"] = static_cast<double>(stats.steps);
  state.counters["peak_rss_MiB"] = peak_rss_mib();
}
}  // namespace

static void BM_PaperCycleFast(benchmark::State& s) { run_cycle(s, "fast"); }
static void BM_PaperCycleFastSundials(benchmark::State& s) { run_cycle(s, "fast", 3, FastBackend::sundials); }
static void BM_PaperCycleFastNoTrace(benchmark::State& s) { run_cycle(s, "fast", 3, FastBackend::native, false); }
static void BM_PaperCycleAccurate(benchmark::State& s) { run_cycle(s, "accurate"); }
static void BM_PaperCycleFastOrder2(benchmark::State& s) { run_cycle(s, "fast", 2); }
BENCHMARK(BM_PaperCycleFast)->Unit(benchmark::kMillisecond)->Repetitions(5)->ReportAggregatesOnly(true);
BENCHMARK(BM_PaperCycleFastSundials)->Unit(benchmark::kMillisecond)->Repetitions(5)->ReportAggregatesOnly(true);
BENCHMARK(BM_PaperCycleFastNoTrace)->Unit(benchmark::kMillisecond)->Repetitions(5)->ReportAggregatesOnly(true);
BENCHMARK(BM_PaperCycleFastOrder2)->Unit(benchmark::kMillisecond)->Repetitions(5)->ReportAggregatesOnly(true);
BENCHMARK(BM_PaperCycleAccurate)->Unit(benchmark::kMillisecond)->Repetitions(5)->ReportAggregatesOnly(true);

// range(0): paper cycles per run.
static void BM_ScalingFastNoTrace(benchmark::State& s) {
  run_cycle(s, "fast", 3, FastBackend::native, false, static_cast<int>(s.range(0)));
}
static void BM_ScalingAccurate(benchmark::State& s) {
  run_cycle(s, "accurate", 3, FastBackend::native, false, static_cast<int>(s.range(0)));
}
// With the trace, as simulate() records it (a fresh workspace and trace of
// ~1.2 kB per sample each run): what the memory of a long trace costs.
static void BM_ScalingFastTrace(benchmark::State& s) {
  run_cycle(s, "fast", 3, FastBackend::native, true, static_cast<int>(s.range(0)));
}
BENCHMARK(BM_ScalingFastNoTrace)->ArgName("cycles")->Arg(1)->Arg(2)->Arg(4)->Arg(8)->Unit(benchmark::kMillisecond)->Repetitions(5)->ReportAggregatesOnly(true);
BENCHMARK(BM_ScalingAccurate)->ArgName("cycles")->Arg(1)->Arg(2)->Arg(4)->Arg(8)->Unit(benchmark::kMillisecond)->Repetitions(5)->ReportAggregatesOnly(true);
BENCHMARK(BM_ScalingFastTrace)->ArgName("cycles")->Arg(1)->Arg(2)->Arg(4)->Arg(8)->Unit(benchmark::kMillisecond)->Repetitions(5)->ReportAggregatesOnly(true);

namespace {
Trace paper_cycle_trace() {
  Scenario sc = load_default_scenario({"simulation.integrator=fast", "simulation.duration_s=4.1667"});
  return simulate(build_system(sc), sc.simulation, initial_state(sc)).trace;
}

// The writer before: snprintf("%.10g") through an ostringstream (not round-trip).
std::string trace_csv_printf(const Trace& tr) {
  std::ostringstream os;
  auto put = [&](double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.10g", v);
    os << buf;
  };
  for (const Sample& s : tr.samples) {
    put(s.t);
    os << ',';
    put(s.sigma);
    for (const Vec* v : {&s.q, &s.dq, &s.qd, &s.dqd, &s.ddqd, &s.e, &s.s, &s.se, &s.bhat, &s.tau, &s.f, &s.qm, &s.dqm, &s.se_meas})
      for (int i = 0; i < tr.n; ++i) os << ',', put((*v)[i]);
    for (double x : {s.lambda[0], s.lambda[1], s.p.x(), s.p.y(), s.pd.x(), s.pd.y(), s.phi, s.V}) os << ',', put(x);
    os << '\n';
  }
  return os.str();
}

template <class F>
void run_trace_csv(benchmark::State& state, F write) {
  const Trace tr = paper_cycle_trace();
  std::size_t bytes = 0;
  for (auto _ : state) {
    std::string csv = write(tr);
    bytes = csv.size();
    benchmark::DoNotOptimize(csv.data());
  }
  state.counters["rows"] = static_cast<double>(tr.samples.size());
  state.counters["MB"] = bytes / 1e6;
}
}  // namespace

static void BM_TraceCsvPaperCycle(benchmark::State& s) { run_trace_csv(s, [](const Trace& t) { return trace_csv(t); }); }
static void BM_TraceCsvPaperCyclePrintf10g(benchmark::State& s) { run_trace_csv(s, trace_csv_printf); }
BENCHMARK(BM_TraceCsvPaperCycle)->Unit(benchmark::kMillisecond)->Repetitions(5)->ReportAggregatesOnly(true);
BENCHMARK(BM_TraceCsvPaperCyclePrintf10g)->Unit(benchmark::kMillisecond)->Repetitions(5)->ReportAggregatesOnly(true);

// stream_trace_csv as `simulate` writes trace.csv (the writer here only
// counts the bytes): threads = state.range(0).
static void BM_StreamTraceCsvPaperCycle(benchmark::State& state) {
  const Trace tr = paper_cycle_trace();
  std::size_t bytes = 0;
  for (auto _ : state) {
    bytes = 0;
    stream_trace_csv(tr, [&bytes](std::string_view p) { bytes += p.size(); }, static_cast<std::size_t>(state.range(0)));
    benchmark::DoNotOptimize(bytes);
  }
  state.counters["MB"] = bytes / 1e6;
  state.counters["ns_per_number"] = benchmark::Counter(static_cast<double>(tr.samples.size()) * 38.0,
                                                       benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_StreamTraceCsvPaperCycle)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime()->Repetitions(5)->ReportAggregatesOnly(true);

namespace {
/// The `simulate` program for one fast paper cycle (trace.csv, events.csv,
/// summary.json written as by default, into a fresh temporary folder), one
/// process per iteration; wall time per process (the folder's removal before
/// each run is not timed).
void run_simulate_process(benchmark::State& state, const std::vector<std::string>& extra) {
  const std::filesystem::path out =
      std::filesystem::temp_directory_path() / ("switchtune-bench-simulate-" + std::to_string(getpid()));
  const std::filesystem::path err = out.string() + ".stderr";
  std::vector<std::string> argv{SWITCHTUNE_SIMULATE_EXE, "--set", "simulation.integrator=fast", "--set",
                                "simulation.duration_s=4.1667", "--quiet", "--out", out.string()};
  argv.insert(argv.end(), extra.begin(), extra.end());
  for (auto _ : state) {
    state.PauseTiming();
    std::filesystem::remove_all(out);
    state.ResumeTiming();
    const bench::ChildResult r = bench::run_program(argv, err);
    if (!r.ok()) {
      state.SkipWithError(("simulate: " + r.describe()).c_str());
      break;
    }
  }
  std::filesystem::remove_all(out);
  std::filesystem::remove(err);
}
}  // namespace

static void BM_SimulateProcess(benchmark::State& s) { run_simulate_process(s, {}); }
BENCHMARK(BM_SimulateProcess)->Unit(benchmark::kMillisecond)->UseRealTime()->Repetitions(9)->ReportAggregatesOnly(true);

BENCHMARK_MAIN();
