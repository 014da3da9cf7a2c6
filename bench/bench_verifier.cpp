// Speed of the verifier: the paper gains on 1 + 32 trajectories with the
// accurate integrator (both cores), and a falsification run of 200 simulations.
#include <benchmark/benchmark.h>

#include <thread>

#include "switchtune/io/scenario.hpp"
#include "switchtune/verification/falsify.hpp"
#include "switchtune/verification/verifier.hpp"

using namespace switchtune;

static void BM_VerifyPaper33(benchmark::State& state) {
  const Scenario sc = load_default_scenario({});
  VerifierOptions o;
  o.trajectories = 32;
  o.threads = static_cast<int>(state.range(0));
  long sims = 0;
  for (auto _ : state) {
    const VerificationReport r = verify(sc, o);
    sims = r.simulations;
    benchmark::DoNotOptimize(r.verdict);
  }
  state.counters["simulations"] = static_cast<double>(sims);
  state.counters["threads"] = o.threads;
}
BENCHMARK(BM_VerifyPaper33)->Arg(1)->Arg(2)->Unit(benchmark::kSecond)->Iterations(1)->Repetitions(3)->ReportAggregatesOnly(true)->UseRealTime();

static void BM_Falsify200(benchmark::State& state) {
  const Scenario sc = load_default_scenario({});
  VerifierOptions o;
  FalsifyOptions f;
  f.evaluations = 200;
  long sims = 0;
  for (auto _ : state) {
    const FalsifyResult r = falsify(sc, o, f);
    sims = r.simulations;
    benchmark::DoNotOptimize(r.worst_score);
  }
  state.counters["simulations"] = static_cast<double>(sims);
}
BENCHMARK(BM_Falsify200)->Unit(benchmark::kSecond)->Iterations(1)->Repetitions(1)->UseRealTime();

BENCHMARK_MAIN();
