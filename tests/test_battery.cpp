// Issue 6, item 9: the fast integrator as shipped (since issue 9 the native
// Bogacki-Shampine stepper, fixed step 1 ms) against the accurate one (since
// issue 9 ARKODE ERKStep, adaptive, order 8, rtol 1e-10) over a
// battery of controllers (T1, T2, T3) x scenarios (paper, 20-bit encoders,
// smoothed) x gain sets, each agreeing to a stated tolerance:
//   - the same switching sequence (sigma before -> after, in order: the mode
//     decision is pinned, not "either"),
//   - joint positions and switch times within the tolerance of the class:
//     * ideal sensors, paper reference: 1e-6 rad, 1e-6 s (the aim);
//     * smoothed reference: 1e-6 rad, 5e-6 s: the end effector reaches the
//       corner while the reference speed goes to zero there, a grazing
//       approach at ~1 cm/s that turns 1e-8 m of position into 1e-6 s;
//     * 20-bit encoders: 5e-5 rad (8 quanta of 2 pi / 2^20 = 6.0e-6 rad),
//       1e-4 s: a position a hair from a count boundary flips the measured
//       count, and with it tau for a sample, in one run and not the other.
// The order-2 variant is not in the battery: measured on the same cases it
// reaches 1.8e-4 rad and 9 ms (T1, smoothed reference), see the README.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <map>
#include <memory>
#include <string>
#include <tuple>
#include <vector>

#include "battery_gains.hpp"
#include "switchtune/io/scenario.hpp"
#include "switchtune/core/simulator.hpp"

namespace {

using namespace switchtune;

const std::string kSourceDir = SWITCHTUNE_SOURCE_DIR;

struct Tolerance {
  double dq_rad, dt_s;
};
Tolerance tolerance_of(const std::string& scenario) {
  if (scenario == "paper-encoder") return {5e-5, 1e-4};
  if (scenario == "paper-smoothed") return {1e-6, 5e-6};
  return {1e-6, 1e-6};
}

using switchtune_test::GainSet;
using switchtune_test::gain_sets;

const char* kScenarios[] = {"paper", "paper-encoder", "paper-smoothed"};
const char* kControllers[] = {"sliding_mode", "adaptive", "robust_adaptive"};

using Param = std::tuple<std::string, std::string, int, int>;  // controller, scenario, gain set, fast order

struct Run {
  SimulationResult res;
};

const SimulationResult& run(const std::string& controller, const std::string& scenario, int gains, const std::string& integ,
                            int order) {
  static std::map<std::string, std::unique_ptr<Run>> cache;
  const std::string key = controller + "/" + scenario + "/" + std::to_string(gains) + "/" + integ + std::to_string(order);
  auto& slot = cache[key];
  if (!slot) {
    std::vector<std::string> ov = gain_sets()[gains].overrides;
    ov.push_back("controller.type=" + controller);
    ov.push_back("simulation.integrator=" + integ);
    ov.push_back("simulation.fast_order=" + std::to_string(order));
    const Scenario sc = load_scenario_file(kSourceDir + "/data/scenarios/" + scenario + ".yaml", ov);
    slot = std::make_unique<Run>(Run{simulate(build_system(sc), sc.simulation, initial_state(sc))});
  }
  return slot->res;
}

class FastVsAccurateBattery : public ::testing::TestWithParam<Param> {};

TEST_P(FastVsAccurateBattery, AgreeWithinTheStatedTolerance) {
  const auto& [controller, scenario, gains, order] = GetParam();
  const SimulationResult& acc = run(controller, scenario, gains, "accurate", 3);
  const SimulationResult& fast = run(controller, scenario, gains, "fast", order);
  ASSERT_TRUE(acc.ok()) << acc.message;
  ASSERT_TRUE(fast.ok()) << fast.message;
  const auto& sa = acc.trace.samples;
  const auto& sf = fast.trace.samples;
  ASSERT_EQ(sa.size(), sf.size());
  double dq_max = 0.0, t_at = 0.0;
  for (std::size_t k = 0; k < sa.size(); ++k) {
    const double d = (sa[k].q - sf[k].q).cwiseAbs().maxCoeff();
    if (d > dq_max) dq_max = d, t_at = sa[k].t;
  }
  std::vector<const Event*> swa, swf;
  for (const Event& e : acc.trace.events)
    if (e.kind == EventKind::constraint_switch) swa.push_back(&e);
  for (const Event& e : fast.trace.events)
    if (e.kind == EventKind::constraint_switch) swf.push_back(&e);
  double dt_max = 0.0;
  const std::size_t common = std::min(swa.size(), swf.size());
  for (std::size_t i = 0; i < common; ++i) dt_max = std::max(dt_max, std::abs(swa[i]->t - swf[i]->t));
  const Tolerance tol = tolerance_of(scenario);
  std::cout << "[ measured ] " << controller << " / " << scenario << " / " << gain_sets()[gains].name << " / order "
            << order << ": max |dq| = " << dq_max << " rad (t = " << t_at << " s, tol " << tol.dq_rad << "), switches "
            << swa.size() << " vs " << swf.size() << ", max |dt| = " << dt_max << " s (tol " << tol.dt_s << ")\n";
  ASSERT_EQ(swa.size(), swf.size()) << "the two integrators see different switching sequences";
  ASSERT_GE(swa.size(), 2u) << "the battery is meant to pass the corners";
  for (std::size_t i = 0; i < common; ++i) {
    EXPECT_EQ(swa[i]->from, swf[i]->from) << "switch " << i;
    EXPECT_EQ(swa[i]->to, swf[i]->to) << "switch " << i;
  }
  EXPECT_LE(dt_max, tol.dt_s);
  EXPECT_LE(dq_max, tol.dq_rad);
}

std::vector<Param> battery() {
  std::vector<Param> out;
  for (const char* c : kControllers)
    for (const char* s : kScenarios)
      for (int g = 0; g < static_cast<int>(gain_sets().size()); ++g)
        out.emplace_back(c, s, g, 3);
  return out;
}

std::string param_name(const ::testing::TestParamInfo<Param>& info) {
  std::string s = std::get<0>(info.param) + "_" + std::get<1>(info.param) + "_" +
                  gain_sets()[std::get<2>(info.param)].name + "_order" + std::to_string(std::get<3>(info.param));
  std::replace(s.begin(), s.end(), '-', '_');
  return s;
}

INSTANTIATE_TEST_SUITE_P(Battery, FastVsAccurateBattery, ::testing::ValuesIn(battery()), param_name);

}  // namespace
