// The fast mode's native fixed-step RK stepper (src/core/rk_integrator.cpp)
// against its yardstick, ARKODE ERKStep with the same table and step:
//   - a battery of controllers x scenarios x gain sets: the same switching
//     sequence, switch times within 1e-8 s, joint positions within 1e-9 rad;
//   - the order of convergence on a smooth stretch (BS3: error ratio ~ 8 when h halves);
//   - root location against SUNDIALS' root finding and the analytic crossing;
//   - failures as statuses (set-up, NaN right-hand side, a step that overflows);
//   - determinism (bit-identical runs, fresh or reused workspace).
#include <gtest/gtest.h>

#include <Eigen/LU>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <tuple>
#include <vector>

#include "switchtune/core/dynamics.hpp"
#include "switchtune/core/reference.hpp"
#include "switchtune/io/scenario.hpp"
#include "switchtune/core/simulator.hpp"
#include "nvector_kernels.hpp"
#include "test_support.hpp"

namespace {

using namespace switchtune;

const std::string kSourceDir = SWITCHTUNE_SOURCE_DIR;

using switchtune_test::switches_of;

SimulationResult run_with(const std::string& scenario, const std::vector<std::string>& ov, IntegratorKind kind,
                          FastBackend backend) {
  Scenario sc = load_scenario_file(kSourceDir + "/data/scenarios/" + scenario + ".yaml", ov);
  sc.simulation.integrator.kind = kind;
  sc.simulation.integrator.fast_backend = backend;
  return simulate(build_system(sc), sc.simulation, initial_state(sc));
}

// ---------------------------------------------------------------------------
// Native vs SUNDIALS ERK over the battery (test_support.hpp)
// ---------------------------------------------------------------------------

using switchtune_test::GainSet;
using switchtune_test::gain_sets;

using Param = std::tuple<std::string, std::string, int>;  // controller, scenario, gain set

class NativeVsSundialsErk : public ::testing::TestWithParam<Param> {};

TEST_P(NativeVsSundialsErk, SameSwitchesAndStates) {
  const auto& [controller, scenario, gains] = GetParam();
  std::vector<std::string> ov = gain_sets()[gains].overrides;
  ov.push_back("controller.type=" + controller);
  const SimulationResult nat = run_with(scenario, ov, IntegratorKind::fast, FastBackend::native);
  const SimulationResult sun = run_with(scenario, ov, IntegratorKind::fast, FastBackend::sundials);
  ASSERT_TRUE(nat.ok()) << nat.message;
  ASSERT_TRUE(sun.ok()) << sun.message;
  const auto& sn = nat.trace.samples;
  const auto& ss = sun.trace.samples;
  ASSERT_EQ(sn.size(), ss.size());
  double dq_max = 0.0;
  for (std::size_t k = 0; k < sn.size(); ++k) dq_max = std::max(dq_max, (sn[k].q - ss[k].q).cwiseAbs().maxCoeff());
  const auto wn = switches_of(nat.trace), ws = switches_of(sun.trace);
  double dt_max = 0.0;
  for (std::size_t i = 0; i < std::min(wn.size(), ws.size()); ++i) dt_max = std::max(dt_max, std::abs(wn[i]->t - ws[i]->t));
  std::cout << "[ measured ] native vs SUNDIALS ERK, " << controller << " / " << scenario << " / " << gain_sets()[gains].name
            << ": max |dq| = " << dq_max << " rad, switches " << wn.size() << " vs " << ws.size()
            << ", max |dt_switch| = " << dt_max << " s; RHS " << nat.stats.rhs_evals << " vs " << sun.stats.rhs_evals
            << ", steps " << nat.stats.steps << " vs " << sun.stats.steps << "\n";
  ASSERT_EQ(wn.size(), ws.size());
  ASSERT_GE(wn.size(), 2u) << "the battery is meant to pass the corners";
  for (std::size_t i = 0; i < wn.size(); ++i) {
    EXPECT_EQ(wn[i]->from, ws[i]->from) << "switch " << i;
    EXPECT_EQ(wn[i]->to, ws[i]->to) << "switch " << i;
  }
  EXPECT_LE(dt_max, 1e-8);
  EXPECT_LE(dq_max, 1e-9);
  EXPECT_EQ(nat.stats.steps, sun.stats.steps) << "the same step sequence (fixed step, shortened onto stops and roots)";
}

std::vector<Param> battery() {
  std::vector<Param> out;
  for (const std::string& c : switchtune_test::battery_controllers())
    for (const char* s : {"paper", "paper-smoothed"})
      for (int g = 0; g < static_cast<int>(gain_sets().size()); ++g) out.emplace_back(c, s, g);
  return out;
}
std::string param_name(const ::testing::TestParamInfo<Param>& info) {
  return switchtune_test::battery_name(std::get<0>(info.param), std::get<1>(info.param), std::get<2>(info.param));
}
INSTANTIATE_TEST_SUITE_P(Battery, NativeVsSundialsErk, ::testing::ValuesIn(battery()), param_name);

// ---------------------------------------------------------------------------
// The stepper on its own: a plant, a guide and a held torque in a context
// ---------------------------------------------------------------------------

struct Plant {
  RobotModel robot;
  Guide guide;
  FlowContext ctx;
  Vec y0;
  Plant() {
    ctx.robot = &robot;
    ctx.guide = &guide;
    ctx.mode = Mode{0, false};
    ctx.tau = Vec::Zero(2);
    ctx.tau << 3.0, -1.0;  // a constant torque: a smooth, non-trivial flow along segment 1
    Vec q0;
    const bool ok = Reference::inverse_kinematics(*robot.planar_arm(), Vec2(0.1, 1.2), ElbowBranch::positive, q0);
    EXPECT_TRUE(ok);
    const Eigen::Matrix2d j = robot.tool_jacobian(q0);
    const Vec dq0 = j.inverse() * Eigen::Vector2d(0.3, 0.0);
    y0.resize(4);
    y0 << q0, dq0;
  }
};

IntegratorOptions fast_options(double h, int order = 3, FastBackend b = FastBackend::native) {
  IntegratorOptions o;
  o.kind = IntegratorKind::fast;
  o.fast_step_s = h;
  o.fast_order = order;
  o.fast_backend = b;
  return o;
}

// Integrates to t_end (no guard crossing expected); returns the state.
Vec integrate(Plant& p, const IntegratorOptions& o, double t_end) {
  const auto integ = make_integrator(o, 2, &p.ctx);
  EXPECT_EQ(integ->setup_status().status, AdvanceStatus::reached);
  StateVec y = p.y0;
  EXPECT_EQ(integ->reset(0.0, y).status, AdvanceStatus::reached);
  const AdvanceResult r = integ->advance(t_end, y);
  EXPECT_EQ(r.status, AdvanceStatus::reached) << r.flag_name;
  EXPECT_EQ(r.t, t_end);
  return y;
}

TEST(NativeRkTest, Bs3ConvergesAtOrderThree) {
  Plant p;
  const double t_end = 0.4;  // the tip moves 0.12 m + the torque's push: stays before the corner at x = 0.5
  const Vec y_ref = integrate(p, fast_options(1e-5, 8), t_end);
  double err[3];
  const double hs[3] = {4e-3, 2e-3, 1e-3};
  for (int i = 0; i < 3; ++i) err[i] = (integrate(p, fast_options(hs[i]), t_end) - y_ref).cwiseAbs().maxCoeff();
  const double r1 = err[0] / err[1], r2 = err[1] / err[2];
  std::cout << "[ measured ] BS3 errors at h = 4, 2, 1 ms: " << err[0] << ", " << err[1] << ", " << err[2]
            << "; ratios " << r1 << ", " << r2 << " (2^3 = 8)\n";
  EXPECT_GT(err[2], 1e-13) << "the errors must be above round-off for the ratio to mean anything";
  EXPECT_NEAR(r1, 8.0, 1.0);
  EXPECT_NEAR(r2, 8.0, 1.0);
}

TEST(NativeRkTest, AgreesWithSundialsErkToRoundOffWithoutEvents) {
  // Orders 2 and 6 are left out: there SUNDIALS 6.4.1's fixed-step ERKStep
  // result differs from the table's (8.1e-7 and 3.5e-9 here) and is the less
  // accurate one against an order-8 run at h = 1e-5 s (order 6: its error
  // grows like h^3, 4.8e-10 / 3.5e-9 / 2.4e-8 at h = 0.5 / 1 / 2 ms, the
  // native one stays at 4e-13), see the README.
  for (int order : {3, 4, 5, 7, 8}) {
    SCOPED_TRACE("order " + std::to_string(order));
    Plant p;
    const Vec a = integrate(p, fast_options(1e-3, order, FastBackend::native), 0.3);
    const Vec b = integrate(p, fast_options(1e-3, order, FastBackend::sundials), 0.3);
    const double d = (a - b).cwiseAbs().maxCoeff();
    std::cout << "[ measured ] order " << order << ": native vs SUNDIALS ERK after 300 steps: max |dy| = " << d << "\n";
    EXPECT_LE(d, 1e-12 * (1.0 + b.cwiseAbs().maxCoeff()));
  }
}

TEST(NativeRkTest, RootMatchesSundialsAndTheAnalyticCrossing) {
  // A free point mass (masses [0, 1], no gravity, tau = 0) moving at 0.3 m/s
  // along y = 1.2 from x = 0.1 reaches the corner at x = 0.5 at t* = 4/3 s.
  for (int order : {3, 8}) {
    SCOPED_TRACE("order " + std::to_string(order));
    double t_root[2] = {0, 0};
    Vec y_root[2];
    for (FastBackend b : {FastBackend::native, FastBackend::sundials}) {
      Plant p;
      ArmParameters ap;
      ap.masses_kg = {0.0, 1.0};
      ap.gravity_m_per_s2 = 0.0;
      p.robot = PlanarArm(ap);
      p.ctx.tau = Vec::Zero(2);
      const auto integ = make_integrator(fast_options(1e-3, order, b), 2, &p.ctx);
      StateVec y = p.y0;
      ASSERT_EQ(integ->reset(0.0, y).status, AdvanceStatus::reached);
      AdvanceResult r;
      for (int k = 1; k <= 2000; ++k) {  // sample by sample, as the simulator calls it
        r = integ->advance(k * 1e-3, y);
        if (r.status != AdvanceStatus::reached) break;
      }
      ASSERT_EQ(r.status, AdvanceStatus::root) << r.flag_name;
      EXPECT_NE(r.roots[0], 0) << "the forward corner guard";
      EXPECT_EQ(r.roots[1], 0);
      const int i = b == FastBackend::native ? 0 : 1;
      t_root[i] = r.t;
      y_root[i] = y;
    }
    const double t_star = 0.4 / 0.3;
    std::cout << "[ measured ] order " << order << ": root native " << t_root[0] << " s, SUNDIALS " << t_root[1]
              << " s: |native - SUNDIALS| = " << std::abs(t_root[0] - t_root[1]) << " s, |native - t*| = "
              << std::abs(t_root[0] - t_star) << " s; |dy| at the root = " << (y_root[0] - y_root[1]).cwiseAbs().maxCoeff()
              << "\n";
    EXPECT_LE(std::abs(t_root[0] - t_root[1]), 1e-10);
    EXPECT_LE(std::abs(t_root[0] - t_star), order == 8 ? 1e-12 : 1e-8);
    EXPECT_LE((y_root[0] - y_root[1]).cwiseAbs().maxCoeff(), 1e-9);
  }
}

TEST(NativeRkTest, BadSetUpIsAStatusRepeatedByEveryCall) {
  for (const IntegratorOptions& o : {fast_options(1e-3, 1000), fast_options(-1.0), fast_options(0.0, 3)}) {
    const auto integ = make_integrator(o, 2, nullptr);
    const AdvanceResult s = integ->setup_status();
    EXPECT_EQ(s.status, AdvanceStatus::failure);
    EXPECT_EQ(s.flag, -22) << "ARK_ILL_INPUT";
    EXPECT_NE(s.flag_name.find("set-up failed"), std::string::npos) << s.flag_name;
    StateVec y = Vec::Zero(4);
    EXPECT_EQ(integ->reset(0.0, y).status, AdvanceStatus::failure);
    EXPECT_EQ(integ->advance(1e-3, y).status, AdvanceStatus::failure);
  }
}

TEST(AccurateModeTest, Erk8SetUpFailureIsAStatus) {
  IntegratorOptions bad;
  bad.kind = IntegratorKind::accurate;
  bad.atol = -1.0;
  const auto integ = make_integrator(bad, 2, nullptr);
  const AdvanceResult s = integ->setup_status();
  EXPECT_EQ(s.status, AdvanceStatus::failure);
  EXPECT_LT(s.flag, 0);
  EXPECT_NE(s.flag_name.find("set-up failed in ERKStepSStolerances"), std::string::npos) << s.flag_name;
  StateVec y = Vec::Zero(4);
  EXPECT_EQ(integ->reset(0.0, y).status, AdvanceStatus::failure);
  EXPECT_EQ(integ->advance(1e-3, y).status, AdvanceStatus::failure);
}

TEST(NativeRkTest, NanRightHandSideIsAFailureWithAMessage) {
  Plant p;
  p.ctx.tau[0] = std::numeric_limits<double>::quiet_NaN();
  const auto integ = make_integrator(fast_options(1e-3), 2, &p.ctx);
  StateVec y = p.y0;
  ASSERT_EQ(integ->reset(0.0, y).status, AdvanceStatus::reached);
  const AdvanceResult r = integ->advance(1e-3, y);
  EXPECT_EQ(r.status, AdvanceStatus::failure);
  EXPECT_EQ(r.flag, -8) << "ARK_RHSFUNC_FAIL";
  EXPECT_NE(r.flag_name.find("right-hand side is not finite"), std::string::npos) << r.flag_name;
  EXPECT_EQ(r.t, 0.0);
  EXPECT_TRUE(y.allFinite()) << "the state stays the last good one";
}

TEST(NativeRkTest, AStepThatOverflowsIsAFailureNotAState) {
  // A finite but absurd torque and a huge fixed step: the stages or the new
  // state overflow. Never "reached" with a non-finite state.
  Plant p;
  p.ctx.tau << 1e300, -1e300;
  const auto integ = make_integrator(fast_options(1e3), 2, &p.ctx);
  StateVec y = p.y0;
  ASSERT_EQ(integ->reset(0.0, y).status, AdvanceStatus::reached);
  const AdvanceResult r = integ->advance(1e3, y);
  std::cout << "[ measured ] overflowing step: flag " << r.flag << " (" << r.flag_name << ")\n";
  EXPECT_EQ(r.status, AdvanceStatus::failure);
  EXPECT_TRUE(r.flag == -8 || r.flag == -3) << r.flag;
  EXPECT_TRUE(y.allFinite());
  // Through simulate: an integrator failure, as with the SUNDIALS ERK (CLI test absurd_gain_fast).
  const SimulationResult res = run_with("paper", {"controller.kd=1e9", "simulation.duration_s=0.01"}, IntegratorKind::fast,
                                        FastBackend::native);
  EXPECT_EQ(res.status, SimulationStatus::integrator_failure) << res.message;
  EXPECT_NE(res.message.find("SUNDIALS flag"), std::string::npos) << res.message;
}

TEST(NativeRkTest, RunsAreBitIdenticalFreshOrWithAReusedWorkspace) {
  Scenario sc = load_default_scenario({"simulation.integrator=fast", "simulation.duration_s=4.1667"});
  ASSERT_EQ(sc.simulation.integrator.fast_backend, FastBackend::native) << "native is the default fast backend";
  const SystemModel sys = build_system(sc);
  const SimulationResult a = simulate(sys, sc.simulation, initial_state(sc));
  SimulationWorkspace ws;
  const SimulationResult b = simulate(sys, sc.simulation, initial_state(sc), ws, nullptr, true);
  const SimulationResult c = simulate(sys, sc.simulation, initial_state(sc), ws, nullptr, true);
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  for (const SimulationResult* r : {&b, &c}) {
    ASSERT_EQ(a.trace.samples.size(), r->trace.samples.size());
    for (std::size_t k = 0; k < a.trace.samples.size(); ++k) {
      ASSERT_EQ(a.trace.samples[k].q, r->trace.samples[k].q) << "k = " << k;
      ASSERT_EQ(a.trace.samples[k].dq, r->trace.samples[k].dq) << "k = " << k;
    }
    ASSERT_EQ(a.trace.events.size(), r->trace.events.size());
    for (std::size_t i = 0; i < a.trace.events.size(); ++i) EXPECT_EQ(a.trace.events[i].t, r->trace.events[i].t);
  }
}

}  // namespace

namespace {

// ---------------------------------------------------------------------------
// The accurate mode (ARKODE ERKStep, adaptive, order 8) against a tighter run
// of an independent method (CVODE Adams, rtol 1e-13)
// ---------------------------------------------------------------------------

TEST(AccurateModeTest, StateWithin1e10RelativeOfATighterIndependentRun) {
  for (const char* scenario : {"paper", "paper-smoothed"}) {
    SCOPED_TRACE(scenario);
    const Scenario sc = load_scenario_file(kSourceDir + "/data/scenarios/" + std::string(scenario) + ".yaml",
                                           {"simulation.integrator=accurate", "simulation.duration_s=4.1667"});
    ASSERT_EQ(sc.simulation.integrator.accurate_backend, AccurateBackend::arkode_erk8) << "the default";
    const SystemModel sys = build_system(sc);
    SimulationOptions tight = sc.simulation;
    tight.integrator.accurate_backend = AccurateBackend::cvode;
    tight.integrator.rtol = 1e-13;
    tight.integrator.atol = 1e-15;
    SimulationOptions old = sc.simulation;
    old.integrator.accurate_backend = AccurateBackend::cvode;
    const SimulationResult a = simulate(sys, sc.simulation, initial_state(sc));
    const SimulationResult r = simulate(sys, tight, initial_state(sc));
    const SimulationResult c = simulate(sys, old, initial_state(sc));
    ASSERT_TRUE(a.ok() && r.ok() && c.ok()) << a.message << r.message << c.message;
    auto rel = [&](const SimulationResult& x) {
      double m = 0.0;
      for (std::size_t k = 0; k < x.trace.samples.size(); ++k) {
        const Sample& p = x.trace.samples[k];
        const Sample& q = r.trace.samples[k];
        m = std::max(m, (p.q - q.q).cwiseAbs().maxCoeff() / std::max(1.0, q.q.cwiseAbs().maxCoeff()));
        m = std::max(m, (p.dq - q.dq).cwiseAbs().maxCoeff() / std::max(1.0, q.dq.cwiseAbs().maxCoeff()));
      }
      return m;
    };
    ASSERT_EQ(a.trace.samples.size(), r.trace.samples.size());
    ASSERT_EQ(a.trace.events.size(), r.trace.events.size());
    double dt = 0.0;
    for (std::size_t i = 0; i < a.trace.events.size(); ++i) dt = std::max(dt, std::abs(a.trace.events[i].t - r.trace.events[i].t));
    std::cout << "[ measured ] " << scenario << ": accurate (ERK8, rtol 1e-10) vs CVODE rtol 1e-13: max rel state diff "
              << rel(a) << ", max |dt_event| " << dt << " s; CVODE rtol 1e-10 (the accurate mode before): " << rel(c)
              << "; RHS " << a.stats.rhs_evals << " vs " << c.stats.rhs_evals << "\n";
    EXPECT_LE(rel(a), 1e-10);
    EXPECT_LE(dt, 1e-9);
  }
}

}  // namespace

namespace {

using namespace switchtune;
using namespace switchtune_test;

// ---------------------------------------------------------------------------
// Set-up failures are a status repeated by every call, never an exception
// ---------------------------------------------------------------------------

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
  StateVec y = Vec::Zero(4);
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

TEST(IntegratorFailureTest, SundialsSetupFailureIsAStatus) {
  // A real SUNDIALS failure: CVodeSStolerances rejects atol < 0 (CV_ILL_INPUT).
  // Before the fix check() threw std::runtime_error out of simulate().
  const Scenario sc = load_default_scenario({"simulation.duration_s=0.01"});
  const SystemModel sys = build_system(sc);
  for (IntegratorKind kind : {IntegratorKind::accurate, IntegratorKind::fast}) {
    SimulationOptions opt = sc.simulation;
    opt.integrator.kind = kind;
    SimulationWorkspace ws;
    ws.set_integrator_factory([](const IntegratorOptions& o, int n, FlowContext* ctx) {
      IntegratorOptions bad = o;
      bad.atol = -1.0;     // CVODE: CVodeSStolerances fails
      bad.fast_step_s = -1.0;  // ARKODE: ERKStepSetFixedStep ignores it, so also break the order table below
      bad.fast_order = 1000;
      return make_integrator(bad, n, ctx);
    });
    SimulationResult res;
    ASSERT_NO_THROW(res = simulate(sys, opt, initial_state(sc), ws, nullptr, true));
    std::cout << "[ measured ] " << to_string(kind) << " with a broken set-up: " << to_string(res.status) << ": "
              << res.message << "\n";
    EXPECT_EQ(res.status, SimulationStatus::integrator_failure);
    EXPECT_NE(res.sundials_flag, 0);
    EXPECT_NE(res.message.find("SUNDIALS"), std::string::npos);
  }
}

// ---------------------------------------------------------------------------
// linear_combination_4 against N_VLinearCombination_Serial (the yardstick)
// ---------------------------------------------------------------------------

TEST(FastPathTest, SmallLinearCombinationIsBitForBitSundials) {
  SUNContext ctx = nullptr;
  ASSERT_EQ(SUNContext_Create(nullptr, &ctx), 0);
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_int_distribution<int> pick(0, 5);
  constexpr int kMax = 16;
  std::vector<N_Vector> mine(kMax), ref(kMax);
  for (int i = 0; i < kMax; ++i) mine[i] = N_VNew_Serial(4, ctx), ref[i] = N_VNew_Serial(4, ctx);
  N_Vector zm = N_VNew_Serial(4, ctx), zr = N_VNew_Serial(4, ctx);
  int cases = 0, in_place = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    const int nvec = 1 + trial % kMax;
    std::vector<double> c(nvec);
    for (int i = 0; i < nvec; ++i) {
      // Coefficients as ARKODE passes them: h a_ij of any size, exact 1 and equal pairs too.
      const int k = pick(rng);
      c[i] = k == 0 ? 1.0 : (k == 1 && i > 0 ? c[i - 1] : u(rng) * std::pow(10.0, 6.0 * u(rng)));
    }
    for (int i = 0; i < nvec; ++i)
      for (int j = 0; j < 4; ++j) NV_Ith_S(mine[i], j) = NV_Ith_S(ref[i], j) = u(rng) * std::pow(10.0, 4.0 * u(rng));
    const bool alias = trial % 3 == 0;  // z is X[0], as in ARKODE's in-place stage sums
    std::vector<N_Vector> xm(mine.begin(), mine.begin() + nvec), xr(ref.begin(), ref.begin() + nvec);
    N_Vector outm = alias ? xm[0] : zm, outr = alias ? xr[0] : zr;
    in_place += alias;
    ASSERT_EQ(linear_combination_4(nvec, c.data(), xm.data(), outm), N_VLinearCombination_Serial(nvec, c.data(), xr.data(), outr));
    for (int j = 0; j < 4; ++j)
      ASSERT_EQ(NV_Ith_S(outm, j), NV_Ith_S(outr, j)) << "nvec " << nvec << ", element " << j << (alias ? ", in place" : "");
    ++cases;
  }
  EXPECT_EQ(cases, 20000);
  EXPECT_GT(in_place, 6000);
  // Only length-4 vectors get the kernel; others keep SUNDIALS' own.
  N_Vector six = N_VNew_Serial(6, ctx);
  EXPECT_TRUE(use_small_vector_kernels(zm));
  EXPECT_EQ(zm->ops->nvlinearcombination, &linear_combination_4);
  EXPECT_FALSE(use_small_vector_kernels(six));
  EXPECT_NE(six->ops->nvlinearcombination, &linear_combination_4);
  N_VDestroy(six);
  for (int i = 0; i < kMax; ++i) N_VDestroy(mine[i]), N_VDestroy(ref[i]);
  N_VDestroy(zm), N_VDestroy(zr);
  SUNContext_Free(&ctx);
}

}  // namespace
