// Tuner speed (issue "tuner"): evaluations per second through the tuner's
// engine on the paper scenario (fast integrator, a batch of distinct gain sets,
// 1 thread and all threads), and the wall time of the whole `tuner` process for
// the default 5-parameter tune and for --paper-study (each run once: they take
// seconds; the counters say evaluations and evaluations per second).
//
//   build/bin/bench_tuner                         # everything
//   build/bin/bench_tuner --benchmark_filter=Engine
#include <benchmark/benchmark.h>
#include <nlohmann/json.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <thread>

#include "switchtune/scenario.hpp"
#include "switchtune/tuning/tuner.hpp"

using namespace switchtune;
using namespace switchtune::tuning;

namespace {

Evaluator paper_evaluator() {
  Scenario sc = load_default_scenario();
  sc.simulation.integrator.kind = IntegratorKind::fast;
  return Evaluator(build_system(sc), sc.simulation, initial_state(sc), sc.metrics);
}

void BM_EngineBatch(benchmark::State& s) {
  const Evaluator ev = paper_evaluator();
  TunerOptions o;
  o.threads = static_cast<int>(s.range(0));
  long evals = 0, round = 0;
  for (auto _ : s) {
    Engine E(evaluator_function(ev, o), o);
    E.begin_stage("bench", -1);
    std::vector<Gains> gs;
    for (int k = 0; k < 16; ++k) {
      Gains g;
      g.gamma = 5.0 + 0.37 * k + 1e-3 * static_cast<double>(round);
      gs.push_back(g);
    }
    ++round;
    benchmark::DoNotOptimize(E.eval_batch(gs));
    evals += 16;
  }
  s.counters["evals_per_s"] = benchmark::Counter(static_cast<double>(evals), benchmark::Counter::kIsRate);
}

/// Run the tuner program once per iteration; report its own counts.
void run_tuner(benchmark::State& s, const std::string& args) {
  const std::string out = (std::filesystem::temp_directory_path() / "switchtune-bench-tuner").string();
  double evals = 0, sims = 0;
  for (auto _ : s) {
    std::filesystem::remove_all(out);
    const std::string cmd = std::string(SWITCHTUNE_TUNER_EXE) + " " + args + " --no-plots --out " + out + " >/dev/null 2>&1";
    const int rc = std::system(cmd.c_str());
    if (rc != 0 && WEXITSTATUS(rc) != 1) {
      s.SkipWithError(("tuner failed: " + cmd).c_str());
      return;
    }
    std::ifstream in(out + "/summary.json");
    const nlohmann::json j = nlohmann::json::parse(in);
    evals = j["timing"]["evaluations"].get<double>();
    sims = j["timing"]["simulations"].get<double>();
  }
  s.counters["evaluations"] = evals;
  s.counters["simulations"] = sims;
  std::filesystem::remove_all(out);
}

void BM_TunerDefault(benchmark::State& s) { run_tuner(s, ""); }
void BM_TunerPaperStudy(benchmark::State& s) { run_tuner(s, "--paper-study"); }
void BM_TunerQuick(benchmark::State& s) { run_tuner(s, "--quick"); }

}  // namespace

BENCHMARK(BM_EngineBatch)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->MinTime(2.0)->UseRealTime();
BENCHMARK(BM_TunerQuick)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK(BM_TunerDefault)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK(BM_TunerPaperStudy)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();

BENCHMARK_MAIN();
