// Speed of one paper cycle (4.1667 s simulated, 1 kHz control, T3, ideal
// sensors), single thread: the fast mode with the native RK stepper (the
// default) and with ARKODE ERKStep (its yardstick), both Bogacki-Shampine,
// h = 1 ms; the accurate mode (CVODE, rtol 1e-10). Counters: RHS evaluations
// and steps per cycle, peak resident memory.
#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include "switchtune/scenario.hpp"
#include "switchtune/simulator.hpp"

using namespace switchtune;

namespace {
double peak_rss_mib() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return ru.ru_maxrss / 1024.0;  // Linux: KiB
}

void run_cycle(benchmark::State& state, const char* integrator, int fast_order = 3,
               FastBackend backend = FastBackend::native, bool trace = true) {
  Scenario sc = load_default_scenario({std::string("simulation.integrator=") + integrator, "simulation.duration_s=4.1667",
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

BENCHMARK_MAIN();
