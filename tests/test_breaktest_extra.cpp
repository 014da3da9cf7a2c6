// Extra regression tests proposed by the break-test of the issue-6 fixes:
// each one fails under a re-introduced defect that the existing suite lets pass.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "switchtune/core/integrator.hpp"
#include "switchtune/core/metrics.hpp"
#include "switchtune/io/scenario.hpp"
#include "switchtune/core/simulator.hpp"
#include "switchtune/verification/verifier.hpp"

namespace {

using namespace switchtune;

// Defect 7: a set-up failure must be recorded as such, not left for SUNDIALS
// to trip over at the first step (or, for a harmless-looking option, never).
TEST(IntegratorFailureTest, SetupFailureIsRecordedAtSetupAndRepeatedByEveryCall) {
  IntegratorOptions bad;
  bad.kind = IntegratorKind::accurate;
  bad.accurate_backend = AccurateBackend::cvode;  // issue 9: the accurate default is now ARKODE's ERK 8 (NativeRkTest covers it)
  bad.atol = -1.0;  // CVodeSStolerances: CV_ILL_INPUT
  const std::unique_ptr<FlowIntegrator> integ = make_integrator(bad, 2, nullptr);
  const AdvanceResult s = integ->setup_status();
  EXPECT_EQ(s.status, AdvanceStatus::failure);
  EXPECT_LT(s.flag, 0);
  EXPECT_NE(s.flag_name.find("set-up failed in CVodeSStolerances"), std::string::npos) << s.flag_name;
  Vec y = Vec::Zero(4);
  const AdvanceResult r = integ->reset(0.0, y);
  EXPECT_EQ(r.status, AdvanceStatus::failure);
  EXPECT_EQ(r.flag, s.flag);
  const AdvanceResult a = integ->advance(0.001, y);
  EXPECT_EQ(a.status, AdvanceStatus::failure);
  EXPECT_EQ(a.flag, s.flag);
  // And simulate() says it was the set-up.
  const Scenario sc = load_default_scenario({"simulation.duration_s=0.01"});
  SimulationWorkspace ws;
  ws.set_integrator_factory([](const IntegratorOptions& o, int n, FlowContext* ctx) {
    IntegratorOptions b = o;
    b.accurate_backend = AccurateBackend::cvode;
    b.atol = -1.0;
    return make_integrator(b, n, ctx);
  });
  SimulationOptions opt = sc.simulation;
  opt.integrator.kind = IntegratorKind::accurate;
  SimulationResult res;
  ASSERT_NO_THROW(res = simulate(build_system(sc), opt, initial_state(sc), ws, nullptr, false));
  EXPECT_EQ(res.status, SimulationStatus::integrator_failure);
  EXPECT_NE(res.message.find("set-up failed in CVodeSStolerances"), std::string::npos) << res.message;
}

// Defect 4: the phase-combined distance is the smallest over ALL phases, not phase 0's.
TEST(PhaseTest, CombinedSwitchSampleDistanceIsTheSmallestOverAllPhases) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<Metrics> runs(4);
  const double d[4] = {3e-5, nan, 1e-5, 2e-5};
  for (int j = 0; j < 4; ++j) runs[j].min_switch_sample_distance_s = d[j];
  EXPECT_EQ(combine_phases(runs).min_switch_sample_distance_s, 1e-5);
  runs[0].min_switch_sample_distance_s = nan;  // phase 0 without a switch
  EXPECT_EQ(combine_phases(runs).min_switch_sample_distance_s, 1e-5);
  for (Metrics& m : runs) m.min_switch_sample_distance_s = nan;
  EXPECT_TRUE(std::isnan(combine_phases(runs).min_switch_sample_distance_s));
}

// Defect 8: with Bhat held constant the bound term (Bhat - B)^2 / 2 eta is a
// constant offset of V: no verdict (flow, Vdot, switch, sequence) may depend on B.
TEST(VerifierToleranceTest, NoVerdictDependsOnAConstantBoundTerm) {
  const Scenario sc = load_default_scenario({});
  const SystemModel sys = build_system(sc);
  SimulationResult res = simulate(sys, sc.simulation, initial_state(sc));
  ASSERT_TRUE(res.ok()) << res.message;
  for (Sample& s : res.trace.samples) s.bhat.setZero();
  for (Event& e : res.trace.events) e.bhat.setZero();
  VerifierOptions small, large;
  small.bound = std::vector<double>{0.0, 0.0};
  large.bound = std::vector<double>{1000.0, 1000.0};  // bound term 1e6 J / eta
  Trace ts = res.trace, tl = res.trace;
  const TrajectoryReport a = check_lyapunov(sys, sc.simulation, sc.metrics, ts, small);
  const TrajectoryReport b = check_lyapunov(sys, sc.simulation, sc.metrics, tl, large);
  // The paper run has a flow rise, a Vdot excess and a sequence rise to hide.
  ASSERT_FALSE(a.flow_ok);
  ASSERT_FALSE(a.vdot_ok);
  ASSERT_FALSE(a.sequence_ok);
  EXPECT_EQ(a.flow_ok, b.flow_ok);
  EXPECT_EQ(a.vdot_ok, b.vdot_ok);
  EXPECT_EQ(a.sequence_ok, b.sequence_ok);
  EXPECT_EQ(a.switch_ok, b.switch_ok);
  EXPECT_NEAR(a.worst_excess, b.worst_excess, 1e-8);
}

}  // namespace
