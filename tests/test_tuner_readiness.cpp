// Issue 6 ("Core ready for the tuner"): one regression test per defect, and
// the evaluation API the tuner builds on. Each defect's test failed on the
// code before the fix (the comment says how); property tests draw many
// random inputs from a seed that can be raised with SWITCHTUNE_PROPERTY_SEED
// and SWITCHTUNE_PROPERTY_COUNT for a long run.
#include <gtest/gtest.h>

#include <Eigen/LU>

#include <cmath>
#include <cstdlib>
#include <iostream>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "switchtune/core/controller.hpp"
#include "switchtune/core/evaluation.hpp"
#include "switchtune/core/metrics.hpp"
#include "switchtune/tuning/parameter_space.hpp"
#include "switchtune/io/scenario.hpp"
#include "switchtune/core/simulator.hpp"
#include "switchtune/verification/lyapunov.hpp"
#include "switchtune/verification/verifier.hpp"

namespace {

using namespace switchtune;

const std::string kSourceDir = SWITCHTUNE_SOURCE_DIR;

std::uint64_t property_seed() {
  const char* s = std::getenv("SWITCHTUNE_PROPERTY_SEED");
  return s ? std::strtoull(s, nullptr, 10) : 20261214u;
}
int property_count(int dflt) {
  const char* s = std::getenv("SWITCHTUNE_PROPERTY_COUNT");
  return s ? std::atoi(s) : dflt;
}

std::string num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

Evaluator evaluator_of(const Scenario& sc) { return Evaluator(build_system(sc), sc.simulation, initial_state(sc), sc.metrics); }

const Evaluator& paper_evaluator() {
  static const Evaluator ev = evaluator_of(load_default_scenario());
  return ev;
}

double rel_diff(double a, double b) {
  const double m = std::max(std::abs(a), std::abs(b));
  return m == 0.0 ? 0.0 : std::abs(a - b) / m;
}

// ---------------------------------------------------------------------------
// Defect 1: the boundary layer leaked round-off into sgn(s_eps)
// ---------------------------------------------------------------------------

TEST(BoundaryLayerTest, DeadZoneIsExactlyZeroInsideTheLayerForRandomInputs) {
  // Before the fix s - eps sat(s/eps) left +-1e-19 residues for most draws.
  std::mt19937_64 rng(property_seed());
  std::uniform_real_distribution<double> log_eps(-6.0, 0.0), u(-1.0, 1.0);
  const int count = property_count(200000);
  int outside = 0;
  for (int k = 0; k < count; ++k) {
    // s and eps from independent draws (s = eps * u would make s / eps * eps
    // round back to s and hide the residue).
    const double s_in = std::pow(10.0, log_eps(rng)) * u(rng);
    const double eps = std::abs(s_in) * (1.0 + 2.0 * std::abs(u(rng))) + 1e-300;
    ASSERT_EQ(boundary_layer_error(s_in, eps), 0.0) << "s = " << num(s_in) << ", eps = " << num(eps);
    ASSERT_EQ(sgn(boundary_layer_error(s_in, eps)), 0.0);
    // Outside: s - eps sgn(s), same sign as s, never zero.
    const double s_out = s_in + (s_in >= 0.0 ? eps : -eps) * (1.0 + std::abs(u(rng)));
    if (std::abs(s_out) <= eps) continue;
    ++outside;
    const double se = boundary_layer_error(s_out, eps);
    ASSERT_EQ(se, s_out - eps * sgn(s_out));
    ASSERT_EQ(sgn(se), sgn(s_out)) << "s = " << num(s_out) << ", eps = " << num(eps);
  }
  EXPECT_GT(outside, count / 2);
  // The edges belong to the layer.
  EXPECT_EQ(boundary_layer_error(0.01, 0.01), 0.0);
  EXPECT_EQ(boundary_layer_error(-0.01, 0.01), 0.0);
}

TEST(BoundaryLayerTest, InsideTheLayerTheBhatTermIsSilent) {
  // T3 torque inside the layer must not depend on Bhat at all (the full Bhat
  // sgn(s_eps) term fired on round-off before the fix).
  const Scenario sc = load_default_scenario();
  const SystemModel sys = build_system(sc);
  std::mt19937_64 rng(property_seed() + 1);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int checked = 0;
  for (int k = 0; k < property_count(2000); ++k) {
    const double t = 4.0 * std::abs(u(rng));
    const JointReference ref = sys.reference.joint(t);
    // A state whose s lies strictly inside the layer on both joints.
    Vec e(2), de(2);
    for (int i = 0; i < 2; ++i) {
      e[i] = 1e-4 * u(rng);
      de[i] = 0.99 * sc.controller.epsilon * u(rng) - sc.controller.gamma * e[i];
    }
    const Vec q = ref.q + e, dq = ref.dq + de;
    const ControlOutput a = sys.law.compute(q, dq, ref, Vec::Zero(2));
    Vec big(2);
    big << 5.0, 7.0;
    const ControlOutput b = sys.law.compute(q, dq, ref, big);
    ASSERT_EQ(a.se, Vec::Zero(2));
    ASSERT_EQ(a.tau, b.tau) << "Bhat leaked into tau inside the boundary layer at t = " << t;
    ++checked;
  }
  EXPECT_GT(checked, 100);
}

TEST(BoundaryLayerTest, PaperMetricsAreContinuousAroundGammaTen) {
  // Before the fix: switching rate 2.9 /s at gamma = 10 and 76.6 /s at 10.001
  // (tau's total variation +10 %). A relative move of gamma by 1e-4 now moves
  // every metric by at most a few times 1e-4 (measured: <= 3e-5 for the
  // settled tracking and total variation): the bound is 5 x |dgamma / gamma|.
  const Evaluator& ev = paper_evaluator();
  const Gains g0 = Gains::of(ev.system().law.parameters());
  std::map<double, Metrics> m;
  for (double gamma : {10.0, 10.0 - 1e-3, 10.0 + 1e-3}) {
    Gains g = g0;
    g.gamma = gamma;
    const Evaluation e = ev.evaluate(g);
    ASSERT_TRUE(e.ok()) << e.message;
    m[gamma] = e.metrics;
  }
  const Metrics& c = m[10.0];
  std::cout << "[ measured ] gamma = 10: settled switch rate (" << c.switch_rate[0] << ", " << c.switch_rate[1]
            << ") 1/s, settled tv_tau (" << c.tv_tau[0] << ", " << c.tv_tau[1] << ") N m/s, event windows' share of tv ("
            << c.tv_tau_event_share[0] << ", " << c.tv_tau_event_share[1] << ")\n";
  const double tol = 5.0 * 1e-3 / 10.0;
  double worst = 0.0;
  for (double gamma : {10.0 - 1e-3, 10.0 + 1e-3}) {
    const Metrics& o = m[gamma];
    for (int i = 0; i < 2; ++i) {
      SCOPED_TRACE("gamma = " + num(gamma) + ", joint " + std::to_string(i + 1));
      EXPECT_LE(rel_diff(o.switch_rate[i], c.switch_rate[i]), tol);
      EXPECT_LE(rel_diff(o.switch_rate_events[i], c.switch_rate_events[i]), tol);
      EXPECT_LE(rel_diff(o.tv_tau[i], c.tv_tau[i]), tol);
      EXPECT_LE(rel_diff(o.tv_tau_total[i], c.tv_tau_total[i]), tol);
      EXPECT_LE(rel_diff(o.hf_power_share[i], c.hf_power_share[i]), tol);
      EXPECT_LE(rel_diff(o.e_rms_settled[i], c.e_rms_settled[i]), tol);
      EXPECT_LE(rel_diff(o.tau_rms[i], c.tau_rms[i]), tol);
      for (double d : {rel_diff(o.tv_tau[i], c.tv_tau[i]), rel_diff(o.tv_tau_total[i], c.tv_tau_total[i]),
                       rel_diff(o.e_rms_settled[i], c.e_rms_settled[i]), rel_diff(o.tau_rms[i], c.tau_rms[i]),
                       rel_diff(o.hf_power_share[i], c.hf_power_share[i]), rel_diff(o.switch_rate[i], c.switch_rate[i])})
        worst = std::max(worst, d);
    }
  }
  std::cout << "[ measured ] largest relative change of a metric for gamma 10 +/- 1e-3: " << worst << "\n";
}

// ---------------------------------------------------------------------------
// Defects 2 and 3: chattering on the settled window; windows from the reference
// ---------------------------------------------------------------------------

// A synthetic trace: n = 1, 1 kHz, tau = 1 everywhere except an oscillation
// of +-amp in [t0, t0 + len).
Trace synthetic_trace(double duration, double t0, double len, double amp) {
  Trace tr;
  tr.n = 1;
  const long K = std::lround(duration * 1000.0);
  for (long k = 0; k <= K; ++k) {
    Sample s;
    s.t = static_cast<double>(k) / 1000.0;
    s.q = s.dq = s.qd = s.dqd = s.ddqd = s.e = s.de = s.s = s.se = s.bhat = s.f = s.qm = s.dqm = Vec::Zero(1);
    s.se_meas = Vec::Constant(1, 1.0);
    s.tau = Vec::Constant(1, 1.0);
    if (s.t >= t0 && s.t < t0 + len) {
      s.tau[0] += (k % 2 ? amp : -amp);
      s.se_meas[0] = (k % 2 ? 1.0 : -1.0);
    }
    s.e[0] = 1e-3 * std::sin(s.t);
    s.p = s.pd = Vec2::Zero();
    tr.samples.push_back(s);
  }
  return tr;
}

Event synthetic_event(double t, EventKind kind) {
  Event e;
  e.t = t;
  e.kind = kind;
  e.f_plus = Vec::Zero(1);
  return e;
}

TEST(MetricsWindowTest, TransientAfterAReferenceVertexIsNotChatter) {
  // Before the fix tv_tau counted the whole run: the 50 ms oscillation after
  // the vertex at 1 s gave tv_tau = 24 N m/s with tau constant elsewhere.
  Trace tr = synthetic_trace(4.0, 1.0, 0.05, 1.0);
  tr.events.push_back(synthetic_event(1.0, EventKind::reference));
  MetricsOptions mo;
  const Metrics m = compute_metrics(tr, 10.0, 0.01, mo, 1000.0);
  EXPECT_EQ(m.tv_tau[0], 0.0) << "the settled window holds no torque change";
  EXPECT_EQ(m.switch_rate[0], 0.0);
  EXPECT_EQ(m.hf_power_share[0], 0.0);
  EXPECT_GT(m.tv_tau_events[0], 100.0);
  EXPECT_EQ(m.tv_tau_event_share[0], 1.0);
  EXPECT_GT(m.switch_rate_events[0], 100.0);
  EXPECT_NEAR(m.tv_tau_total[0], 2.0 * 50.0 / 4.0, 1.0);  // ~50 changes of 2 N m over 4 s
  // Without the vertex, the same oscillation is settled chatter.
  Trace tr2 = synthetic_trace(4.0, 1.0, 0.05, 1.0);
  const Metrics m2 = compute_metrics(tr2, 10.0, 0.01, mo, 1000.0);
  EXPECT_GT(m2.tv_tau[0], 20.0);
  EXPECT_GT(m2.hf_power_share[0], 0.5);
}

TEST(MetricsWindowTest, SettledSetDoesNotDependOnTheRunsOwnSwitches) {
  // Before the fix every event (switches included) opened a window: an extra
  // bounce of one gain set removed samples from its settled set.
  Trace a = synthetic_trace(3.0, 10.0, 0.0, 0.0);
  a.events.push_back(synthetic_event(1.0, EventKind::reference));
  Trace b = a;
  b.events.insert(b.events.begin(), synthetic_event(0.5, EventKind::constraint_switch));
  b.events.push_back(synthetic_event(2.2, EventKind::constraint_switch));
  MetricsOptions mo;
  const Metrics ma = compute_metrics(a, 10.0, 0.01, mo, 1000.0), mb = compute_metrics(b, 10.0, 0.01, mo, 1000.0);
  EXPECT_EQ(ma.settled_share, mb.settled_share);
  EXPECT_EQ(ma.e_rms_settled, mb.e_rms_settled);
  // Windows: [0, 0.1) after the start and [1.0, 1.1) after the vertex.
  EXPECT_NEAR(ma.settled_share, 1.0 - 200.0 / 3001.0, 1e-12);
  EXPECT_EQ(mb.switch_count, 2);
}

TEST(MetricsWindowTest, PaperSettledSetIsTheSameForEveryGainSet) {
  const Evaluator& ev = paper_evaluator();
  const Gains g0 = Gains::of(ev.system().law.parameters());
  std::vector<Gains> sets(3, g0);
  sets[1].gamma = 30.0;
  sets[2].kd = 5.0;
  sets[2].epsilon = 0.001;
  double share = -1.0;
  for (const Gains& g : sets) {
    const Evaluation e = ev.evaluate(g, EvaluationOptions{1, false, false, IntegratorKind::fast});
    ASSERT_TRUE(e.ok()) << e.message;
    if (share < 0.0) share = e.metrics.settled_share;
    EXPECT_EQ(e.metrics.settled_share, share) << "gamma " << g.gamma << ", kd " << g.kd;
  }
}

TEST(MetricsWindowTest, PaperRunChatterIsMostlyInTheEventWindows) {
  // The review's finding, kept as a measured property of the paper run:
  // ~8-10 % of the samples hold most of tau's total variation.
  const Evaluation e = paper_evaluator().evaluate(Gains::of(paper_evaluator().system().law.parameters()));
  ASSERT_TRUE(e.ok()) << e.message;
  const Metrics& m = e.metrics;
  std::cout << "[ measured ] paper run: settled share " << m.settled_share << ", event windows hold ("
            << m.tv_tau_event_share[0] << ", " << m.tv_tau_event_share[1] << ") of tau's total variation\n";
  EXPECT_GT(1.0 - m.settled_share, 0.05);
  EXPECT_LT(1.0 - m.settled_share, 0.15);
  for (int i = 0; i < 2; ++i) {
    EXPECT_GT(m.tv_tau_event_share[i], 0.5);
    EXPECT_LT(m.tv_tau[i], m.tv_tau_total[i]);
  }
}

// ---------------------------------------------------------------------------
// Defect 4: sample phase: the distance is reported, phases can be averaged
// ---------------------------------------------------------------------------

TEST(PhaseTest, SmallestSwitchToSampleDistanceIsReported) {
  const Evaluation e = paper_evaluator().evaluate(Gains::of(paper_evaluator().system().law.parameters()),
                                                  EvaluationOptions{1, true, false, std::nullopt});
  ASSERT_TRUE(e.ok()) << e.message;
  ASSERT_TRUE(e.trace);
  double d = 1.0;
  for (const Event& ev : e.trace->events)
    if (ev.kind == EventKind::constraint_switch) d = std::min(d, std::abs(ev.t - std::round(ev.t * 1000.0) / 1000.0));
  std::cout << "[ measured ] paper run: smallest |t_switch - t_k| = " << e.min_switch_sample_distance_s << " s\n";
  EXPECT_EQ(e.min_switch_sample_distance_s, d);
  EXPECT_LT(d, 1e-4) << "the paper's corners are reached within microseconds of a sample";
  // No switch: NaN.
  Trace tr = synthetic_trace(1.0, 5.0, 0.0, 0.0);
  EXPECT_TRUE(std::isnan(compute_metrics(tr, 10.0, 0.01, MetricsOptions{}, 1000.0).min_switch_sample_distance_s));
}

TEST(PhaseTest, PhaseAveragingIsTheMeanOfRunsAtShiftedReferences) {
  const Scenario sc = load_default_scenario({"simulation.integrator=fast", "simulation.duration_s=5.5"});
  const Evaluator ev = evaluator_of(sc);
  const Gains g = Gains::of(sc.controller);
  const Evaluation both = ev.evaluate(g, EvaluationOptions{2, false, false, std::nullopt});
  const Evaluation p0 = ev.evaluate(g);
  const Evaluation p1 =
      evaluator_of(load_default_scenario({"simulation.integrator=fast", "simulation.duration_s=5.5", "reference.time_offset_s=0.0005"}))
          .evaluate(g);
  ASSERT_TRUE(both.ok() && p0.ok() && p1.ok());
  EXPECT_EQ(both.metrics.phases, 2);
  for (int i = 0; i < 2; ++i) {
    EXPECT_DOUBLE_EQ(both.metrics.tv_tau[i], 0.5 * (p0.metrics.tv_tau[i] + p1.metrics.tv_tau[i]));
    EXPECT_DOUBLE_EQ(both.metrics.e_rms_settled[i], 0.5 * (p0.metrics.e_rms_settled[i] + p1.metrics.e_rms_settled[i]));
    EXPECT_EQ(both.metrics.f_max[i], std::max(p0.metrics.f_max[i], p1.metrics.f_max[i]));
  }
  EXPECT_EQ(both.min_switch_sample_distance_s, std::min(p0.min_switch_sample_distance_s, p1.min_switch_sample_distance_s));
  const std::vector<ReferenceEvent> base = ev.system().reference.events(5.5);
  {
    // The settled share, counted independently: the samples at least
    // settle_window_s after the last reference vertex (or t = 0). A sample on
    // a window's edge may go either way (round-off of k Ts): one per window.
    const double w = sc.metrics.settle_window_s;
    int settled = 0, K = 0;
    for (int k = 0; k * 1e-3 <= 5.5 + 1e-9; ++k, ++K) {
      const double t = k * 1e-3;
      double last = 0.0;
      for (const ReferenceEvent& v : base)
        if (v.t <= t) last = std::max(last, v.t);
      if (t >= last + w) ++settled;
    }
    ASSERT_GT(base.size(), 3u);
    EXPECT_NEAR(p0.metrics.settled_share, static_cast<double>(settled) / K, (base.size() + 1.0) / K);
    EXPECT_LT(p0.metrics.settled_share, 1.0 - 3 * w / 5.5 + 1e-9) << "at least three windows left out";
  }
  const std::vector<ReferenceEvent> shifted = ev.system().reference.with_time_offset(0.0005).events(5.5);
  ASSERT_EQ(base.size(), shifted.size());
  int on_grid = 0;
  for (std::size_t i = 0; i < base.size(); ++i) {
    EXPECT_NEAR(shifted[i].t, base[i].t - 0.0005, 1e-12);
    if (std::abs(base[i].t * 1000.0 - std::round(base[i].t * 1000.0)) < 1e-6) {
      ++on_grid;  // the vertex at 5 s: on the grid unshifted, half a period off when shifted
      EXPECT_NEAR(std::abs(shifted[i].t * 1000.0 - std::round(shifted[i].t * 1000.0)), 0.5, 1e-6);
    }
  }
  EXPECT_GE(on_grid, 1);
}

// ---------------------------------------------------------------------------
// Defect 5: a corner entered during the flow is left at the entry instant
// ---------------------------------------------------------------------------

TEST(CornerTest, PointMassReleasedByGravityLeavesTheCornerAtEntry) {
  // A free point mass (masses [0, 1]) slides +x along y = 1.2 at 0.3 m/s into
  // a corner whose second segment runs down and back under the first (to
  // (0.4, 0.6)): the plastic impact leaves no velocity along it, so it is held
  // in the corner, and gravity pulls it out along segment 2 at once. Before
  // the fix it dwelt in the corner until the next control sample.
  const PlanarArm arm;
  Vec q0;
  ASSERT_TRUE(Reference::inverse_kinematics(arm, Vec2(0.1, 1.2), ElbowBranch::positive, q0));
  const Eigen::Matrix2d j = arm.jacobian(q0);
  const Vec dq0 = j.inverse() * Eigen::Vector2d(0.3, 0.0);
  for (IntegratorKind kind : {IntegratorKind::accurate, IntegratorKind::fast}) {
    SCOPED_TRACE(std::string(to_string(kind)));
    const Scenario sc = load_default_scenario({"robot.masses_kg=[0, 1]", "controller.type=none",
                                               "environment.vertices_m=[[0, 1.2], [0.5, 1.2], [0.4, 0.6]]",
                                               "simulation.duration_s=1.5",
                                               std::string("simulation.integrator=") + std::string(to_string(kind)),
                                               "initial.q_rad=[" + num(q0[0]) + ", " + num(q0[1]) + "]",
                                               "initial.dq_rad_per_s=[" + num(dq0[0]) + ", " + num(dq0[1]) + "]"});
    const SimulationResult res = simulate(build_system(sc), sc.simulation, initial_state(sc));
    ASSERT_TRUE(res.ok()) << res.message;
    std::vector<const Event*> sw;
    for (const Event& e : res.trace.events)
      if (e.kind == EventKind::constraint_switch) sw.push_back(&e);
    ASSERT_GE(sw.size(), 2u);
    const double t_star = 0.4 / 0.3;
    EXPECT_NEAR(sw[0]->t, t_star, kind == IntegratorKind::accurate ? 1e-9 : 1e-6);
    EXPECT_EQ(sw[0]->from, 1.0);
    EXPECT_EQ(sw[0]->to, 1.5) << "pinned: the impact leaves the tip moving back under segment 1, so it is held";
    EXPECT_EQ(sw[1]->from, 1.5);
    EXPECT_EQ(sw[1]->to, 2.0) << "gravity pulls it out along segment 2";
    EXPECT_EQ(sw[1]->t, sw[0]->t) << "left the corner " << sw[1]->t - sw[0]->t << " s after entering it";
    // Then it slides down segment 2 under gravity and never returns.
    EXPECT_EQ(sw.size(), 2u);
    EXPECT_EQ(res.trace.samples.back().sigma, 2.0);
  }
}

// ---------------------------------------------------------------------------
// Defect 7: a SUNDIALS failure is a status, never an exception
// ---------------------------------------------------------------------------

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

TEST(IntegratorFailureTest, EvaluatorReportsFailuresAsStatus) {
  // kd = 1e9 (the largest accepted): the fast integrator cannot follow; the evaluation says so.
  const Evaluator& ev = paper_evaluator();
  Gains g = Gains::of(ev.system().law.parameters());
  g.kd = 1e9;
  Evaluation e;
  ASSERT_NO_THROW(e = ev.evaluate(g, EvaluationOptions{1, false, false, IntegratorKind::fast}));
  EXPECT_FALSE(e.ok());
  EXPECT_FALSE(e.message.empty());
}

// ---------------------------------------------------------------------------
// Defect 8: verifier tolerance and the flow inside event intervals
// ---------------------------------------------------------------------------

TEST(VerifierToleranceTest, SwitchVerdictDoesNotDependOnTheBoundConstant) {
  // Before the fix the tolerance was tol_abs + tol_rel |V| with |V| > 99 % the
  // bound term: the same Delta V was a violation with B = (4, 2.5) and passed
  // with B = (20, 20).
  const Scenario sc = load_scenario_file(kSourceDir + "/data/scenarios/paper-smoothed.yaml");
  const SystemModel sys = build_system(sc);
  SimulationResult res = simulate(sys, sc.simulation, initial_state(sc));
  ASSERT_TRUE(res.ok()) << res.message;
  VerifierOptions a, b;
  a.bound = std::vector<double>{4.0, 2.5};
  b.bound = std::vector<double>{20.0, 20.0};
  Trace ta = res.trace, tb = res.trace;
  const TrajectoryReport ra = check_lyapunov(sys, sc.simulation, sc.metrics, ta, a);
  const TrajectoryReport rb = check_lyapunov(sys, sc.simulation, sc.metrics, tb, b);
  ASSERT_EQ(ra.switches.size(), rb.switches.size());
  ASSERT_FALSE(ra.switches.empty());
  int violated = 0;
  for (std::size_t i = 0; i < ra.switches.size(); ++i) {
    EXPECT_EQ(ra.switches[i].tolerance, rb.switches[i].tolerance);
    EXPECT_NEAR(ra.switches[i].dv, rb.switches[i].dv, 1e-9);
    EXPECT_EQ(ra.switches[i].violated, rb.switches[i].violated) << "switch at t = " << ra.switches[i].t;
    violated += ra.switches[i].violated;
    EXPECT_LT(ra.switches[i].tolerance, 1e-5) << "the tolerance is ~tol_abs here, not 1e-4";
  }
  std::cout << "[ measured ] smoothed reference, paper gains: " << violated << " of " << ra.switches.size()
            << " switches raise V beyond the tolerance, whatever the bound\n";
  EXPECT_EQ(ra.switch_ok, rb.switch_ok);
}

TEST(VerifierToleranceTest, FlowInsideAnEventIntervalIsChecked) {
  // Before the fix sample intervals holding an event were skipped. With the
  // reference shifted 0.4 ms off the sample grid the vertices fall inside
  // intervals, and the piecewise check finds what the skip hid: right after
  // the reversal at the top of the vertical leg (t = 2.0833 - 0.0004 s) the
  // torque held since t_k was computed for the old leg, and V rises until the
  // next sample (a sampled-data effect; on the paper's grid-aligned vertices
  // the next sample comes at the vertex itself).
  const Scenario sc = load_default_scenario({"reference.time_offset_s=0.0004", "simulation.duration_s=3"});
  const SystemModel sys = build_system(sc);
  SimulationResult res = simulate(sys, sc.simulation, initial_state(sc));
  ASSERT_TRUE(res.ok()) << res.message;
  VerifierOptions opt;
  const Event* reversal = nullptr;
  for (const Event& e : res.trace.events)
    if (e.kind == EventKind::reference && e.from == 1.0) reversal = &e;  // end of the upward leg
  ASSERT_NE(reversal, nullptr);
  ASSERT_NE(reversal->t * 1000.0, std::round(reversal->t * 1000.0)) << "the vertex must lie inside a sample interval";
  Trace clean = res.trace;
  const TrajectoryReport r0 = check_lyapunov(sys, sc.simulation, sc.metrics, clean, opt);
  std::cout << "[ measured ] vertices 0.4 ms off the grid: flow max rise " << r0.flow_max_rise << " J at t = "
            << num(r0.flow_max_rise_t) << " s (reversal vertex at " << num(reversal->t) << " s), Vdot excess "
            << r0.vdot_max_excess << " J, " << r0.flow_event_intervals << " event intervals checked piecewise\n";
  EXPECT_GT(r0.flow_event_intervals, 0);
  EXPECT_FALSE(r0.flow_ok);
  EXPECT_EQ(r0.flow_max_rise_t, reversal->t) << "the rise starts at the vertex, inside its sample interval";
  // And a rise planted before a vertex (a higher velocity stored at t_e-) is
  // found on the piece t_k -> t_e-.
  Trace planted = res.trace;
  for (Event& e : planted.events)
    if (e.kind == EventKind::reference && e.from == 1.0) e.dq_minus = e.dq_plus = e.dq_minus + Vec::Constant(2, 0.5);
  const TrajectoryReport r1 = check_lyapunov(sys, sc.simulation, sc.metrics, planted, opt);
  EXPECT_FALSE(r1.flow_ok);
  EXPECT_GT(r1.flow_max_rise, 10.0 * r0.flow_max_rise);
  EXPECT_NEAR(r1.flow_max_rise_t, std::floor(reversal->t * 1000.0) / 1000.0, 1e-9);
}

// ---------------------------------------------------------------------------
// The evaluation API
// ---------------------------------------------------------------------------

bool same_metrics(const Metrics& a, const Metrics& b) {
  return a.e_rms == b.e_rms && a.e_rms_settled == b.e_rms_settled && a.tv_tau == b.tv_tau &&
         a.hf_power_share == b.hf_power_share && a.switch_rate == b.switch_rate && a.f_max == b.f_max &&
         a.tau_rms == b.tau_rms && a.tv_tau_events == b.tv_tau_events && a.settled_share == b.settled_share &&
         (a.min_switch_sample_distance_s == b.min_switch_sample_distance_s ||
          (std::isnan(a.min_switch_sample_distance_s) && std::isnan(b.min_switch_sample_distance_s)));
}

TEST(EvaluatorTest, StreamedMetricsEqualTheMetricsOfTheRecordedTrace) {
  const Evaluator& ev = paper_evaluator();
  const Gains g = Gains::of(ev.system().law.parameters());
  const Evaluation e = ev.evaluate(g, EvaluationOptions{1, true, false, IntegratorKind::fast});
  ASSERT_TRUE(e.ok() && e.trace);
  const Metrics batch = compute_metrics(*e.trace, g.gamma, g.epsilon, ev.metrics_options(), 1000.0);
  EXPECT_TRUE(same_metrics(e.metrics, batch));
  // And the trace is the one simulate() records.
  SimulationOptions so = ev.simulation();
  so.integrator.kind = IntegratorKind::fast;
  const SimulationResult r = simulate(ev.system(), so, ev.initial());
  ASSERT_EQ(r.trace.samples.size(), e.trace->samples.size());
  for (std::size_t k = 0; k < r.trace.samples.size(); ++k) ASSERT_EQ(r.trace.samples[k].q, e.trace->samples[k].q);
}

TEST(EvaluatorTest, BitIdenticalOnAnyThreadAndWithAReusedWorkspace) {
  const Scenario sc = load_default_scenario({"simulation.duration_s=5.2", "sensors.encoder_bits=16",
                                             "sensors.velocity=difference", "sensors.noise_std_rad=1e-5"});
  const Evaluator ev = evaluator_of(sc);
  std::vector<Gains> sets(4, Gains::of(sc.controller));
  sets[1].gamma = 25.0;
  sets[2].epsilon = 0.002;
  sets[3].mb = {1.0, 3.0};
  for (IntegratorKind kind : {IntegratorKind::fast, IntegratorKind::accurate}) {
    SCOPED_TRACE(std::string(to_string(kind)));
    const EvaluationOptions o{1, false, false, kind};
    std::vector<Metrics> fresh;
    for (const Gains& g : sets) {
      SimulationWorkspace ws;  // a fresh workspace per evaluation
      fresh.push_back(ev.evaluate(g, o, ws).metrics);
    }
    // One workspace, reused in a different order.
    SimulationWorkspace ws;
    for (int i : {3, 1, 0, 2, 0}) EXPECT_TRUE(same_metrics(ev.evaluate(sets[i], o, ws).metrics, fresh[i])) << "set " << i;
    // Two threads sharing the const evaluator (their own thread_local workspaces).
    std::vector<Metrics> par(sets.size());
    std::thread t1([&] {
      for (std::size_t i = 0; i < sets.size(); i += 2) par[i] = ev.evaluate(sets[i], o).metrics;
    });
    std::thread t2([&] {
      for (std::size_t i = 1; i < sets.size(); i += 2) par[i] = ev.evaluate(sets[i], o).metrics;
    });
    t1.join();
    t2.join();
    for (std::size_t i = 0; i < sets.size(); ++i) EXPECT_TRUE(same_metrics(par[i], fresh[i])) << "set " << i;
  }
}

TEST(EvaluatorTest, ResidualsSquareToTheSettledMetrics) {
  const Evaluator& ev = paper_evaluator();
  const Gains g = Gains::of(ev.system().law.parameters());
  const Evaluation e = ev.evaluate(g, EvaluationOptions{2, false, true, IntegratorKind::fast});
  ASSERT_TRUE(e.ok());
  double rt = 0.0, ri = 0.0;
  for (double r : e.residuals.tracking) rt += r * r;
  for (double r : e.residuals.torque_increments) ri += r * r;
  double expect = 0.0;
  for (double v : e.metrics.e_rms_settled) expect += v * v;
  // e_rms_settled is averaged as RMS per phase, the residuals as squares: equal within the phases' spread.
  EXPECT_NEAR(rt, expect, 0.02 * expect);
  EXPECT_FALSE(e.residuals.tracking.empty());
  // The torque increments are (tau_k+1 - tau_k) / sqrt(N) over the N settled
  // sample pairs per joint; tv_tau is sum |tau_k+1 - tau_k| over those pairs per
  // settled second (N Ts). So, with one phase, sum |r| = Ts sqrt(N) sum_i tv_tau_i.
  const Evaluation one = ev.evaluate(g, EvaluationOptions{1, false, true, IntegratorKind::fast});
  ASSERT_TRUE(one.ok());
  const double n_pairs = static_cast<double>(one.residuals.torque_increments.size()) / 2.0;
  double abs_sum = 0.0, tv_sum = 0.0;
  for (double r : one.residuals.torque_increments) abs_sum += std::abs(r);
  for (double v : one.metrics.tv_tau) tv_sum += v;
  const double ts = 1.0 / ev.simulation().control_rate_hz;
  EXPECT_GT(tv_sum, 0.0);
  EXPECT_NEAR(abs_sum, ts * std::sqrt(n_pairs) * tv_sum, 0.01 * ts * std::sqrt(n_pairs) * tv_sum);
}

TEST(EvaluatorTest, BadGainsAndOptionsNameTheParameter) {
  const Evaluator& ev = paper_evaluator();
  Gains g = Gains::of(ev.system().law.parameters());
  g.gamma = -1.0;
  EXPECT_THROW(
      {
        try {
          ev.evaluate(g);
        } catch (const InputError& e) {
          EXPECT_NE(std::string(e.what()).find("gamma: -1: must be > 0"), std::string::npos) << e.what();
          throw;
        }
      },
      InputError);
  g = Gains::of(ev.system().law.parameters());
  g.mb = {0.2};
  EXPECT_THROW(ev.evaluate(g), InputError);
  EXPECT_THROW(ev.evaluate(Gains::of(ev.system().law.parameters()), EvaluationOptions{0, false, false, std::nullopt}),
               InputError);
}

TEST(ParameterSpaceTest, ValidationNamesTheBadParameter) {
  ParameterSpace ps = ParameterSpace::standard(Gains{}, false);
  std::string why;
  EXPECT_TRUE(ps.IsValid(&why)) << why;
  ps.set_bounds("gamma", 5.0, 1.0);
  EXPECT_FALSE(ps.IsValid(&why));
  EXPECT_EQ(why, "gamma: bounds [5, 1]: lower must be <= upper");
  ps = ParameterSpace::standard(Gains{}, false);
  ps.set_bounds("epsilon", 0.0, 0.1);
  EXPECT_FALSE(ps.IsValid(&why));
  EXPECT_EQ(why, "epsilon: bounds [0, 0.1]: log scaling needs lower > 0");
  ps = ParameterSpace::standard(Gains{}, false);
  ps.set_log_scale("eta", false);
  ps.set_bounds("eta", -1.0, 1.0);
  EXPECT_FALSE(ps.IsValid(&why));
  EXPECT_EQ(why, "eta: bounds [-1, 1]: must be > 0 over the whole range");
  try {
    ps.spec("gama");
    ADD_FAILURE() << "unknown name accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("gama: unknown parameter (did you mean 'gamma'?)"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ps.spec("mb1"), InputError);  // shared mb here
  EXPECT_NO_THROW(ParameterSpace::standard(Gains{}, true).spec("mb2"));
}

TEST(ParameterSpaceTest, UnitCubeRoundTripAndFixedValues) {
  ParameterSpace ps = ParameterSpace::standard(Gains{}, true);
  ps.fix("kd", 30.0);
  ps.fix("eta", 1.0);
  EXPECT_EQ(ps.free_names(), (std::vector<std::string>{"gamma", "epsilon", "mb1", "mb2"}));
  std::mt19937_64 rng(property_seed() + 7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int k = 0; k < property_count(1000); ++k) {
    const std::vector<double> unit{u(rng), u(rng), u(rng), u(rng)};
    const std::vector<double> x = ps.from_unit(unit);
    const Gains g = ps.to_gains(x);
    EXPECT_EQ(g.kd, 30.0);
    EXPECT_EQ(g.eta, 1.0);
    ASSERT_GE(g.gamma, 1.0);
    ASSERT_LE(g.gamma, 100.0);
    ASSERT_GE(g.epsilon, 1e-4);
    ASSERT_LE(g.epsilon, 0.1);
    const std::vector<double> back = ps.to_unit(ps.from_gains(g));
    for (std::size_t i = 0; i < unit.size(); ++i) ASSERT_NEAR(back[i], unit[i], 1e-12);
  }
  // Log scaling: the middle of the cube is the geometric mean.
  EXPECT_NEAR(ps.from_unit({0.5, 0.5, 0.5, 0.5})[0], 10.0, 1e-12);
  EXPECT_NEAR(ps.from_unit({0.5, 0.5, 0.5, 0.5})[2], 25.0, 1e-12);
}

// The tuner's --require verified judges every candidate by check_lyapunov +
// assess on the evaluator's fast-integrator trace (src/apps/tuner.cpp,
// the verdict hook); its recommendation is then re-verified with verify()
// and the accurate integrator. The two must agree on the verdict for the
// fast verdict to be a usable filter (issue 18, item 15).
TEST(EvaluatorTest, FastTraceVerdictAgreesWithAccurateVerifier) {
  const std::string smoothed = kSourceDir + "/data/scenarios/paper-smoothed.yaml";
  struct Case {
    std::string name;
    Scenario sc;
  };
  std::vector<Case> cases;
  for (const char* eps : {"0.1", "0.05", "0.01"})
    cases.push_back({std::string("smoothed eps ") + eps + " MB 20",
                     load_scenario_file(smoothed, {std::string("controller.epsilon=") + eps, "controller.mb=[20,20]"})});
  cases.push_back({"smoothed, paper gains", load_scenario_file(smoothed)});
  cases.push_back({"paper scenario, paper gains", load_default_scenario({"simulation.duration_s=4.5667"})});
  {
    // A start where the robust term acts and Bhat moves (trajectory 27 of the verifier's default draw).
    const Scenario base = load_scenario_file(smoothed, {"controller.epsilon=0.1", "controller.mb=[20,20]"});
    cases.push_back({"smoothed eps 0.1 MB 20, perturbed start 27", with_initial(base, draw_initial_conditions(base, VerifierOptions{}).at(27))});
  }
  int verified = 0, active = 0;
  for (Case& c : cases) {
    SCOPED_TRACE(c.name);
    // The tuner's path: fast integrator, the evaluator's trace, the verdict hook's calls.
    Scenario fast_sc = c.sc;
    fast_sc.simulation.integrator.kind = IntegratorKind::fast;
    const Evaluator ev = evaluator_of(fast_sc);
    Evaluation e = ev.evaluate(Gains::of(fast_sc.controller), EvaluationOptions{1, true, false, std::nullopt});
    ASSERT_TRUE(e.ok() && e.trace) << e.message;
    VerificationReport fast;
    fast.trajectories.push_back(check_lyapunov(ev.system(), ev.simulation(), ev.metrics_options(), *e.trace, VerifierOptions{}));
    assess(ev.system(), fast_sc.controller, fast);
    // The verifier's path: verify() with the accurate integrator, the scenario's own start.
    Scenario acc_sc = c.sc;
    acc_sc.simulation.integrator.kind = IntegratorKind::accurate;
    VerifierOptions vo;
    vo.trajectories = 0;
    const VerificationReport acc = verify(acc_sc, vo);
    auto checks = [](const VerificationReport& r) {
      std::string s;
      for (const auto& x : r.violated_checks) s += x + " ";
      return s;
    };
    const TrajectoryReport &tf = fast.trajectories[0], &ta = acc.trajectories[0];
    EXPECT_EQ(fast.verdict, acc.verdict) << "fast: " << to_string(fast.verdict) << " " << checks(fast) << " (flow " << tf.flow_max_net_rise
                                         << ", vdot " << tf.vdot_max_excess << ", switch " << tf.switch_max_dv << ")  accurate: "
                                         << to_string(acc.verdict) << " " << checks(acc) << " (flow " << ta.flow_max_net_rise << ", vdot "
                                         << ta.vdot_max_excess << ", switch " << ta.switch_max_dv << ")";
    EXPECT_EQ(fast.robust.active, acc.robust.active);
    verified += acc.verdict == Verdict::verified;
    active += acc.robust.active;
  }
  // Both verdicts occur, and the robust term acts in at least one case: the comparison can fail.
  EXPECT_GE(verified, 1);
  EXPECT_LT(verified, static_cast<int>(cases.size()));
  EXPECT_GE(active, 1);
}

}  // namespace
