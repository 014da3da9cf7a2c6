// The control law (controller.cpp): the torque of each controller (sliding
// mode T1, adaptive T2, robust adaptive T3) against its formula written out
// by hand, the bound update with projection, the torque limit, the model
// mismatch, parameter validation; the boundary layer's dead zone; the
// fixed-size control terms of a 2-link arm against the general ones; the
// general path's C(q, dq) w products against its former matrix form.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <iostream>
#include <limits>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "switchtune/core/arm.hpp"
#include "switchtune/core/controller.hpp"
#include "switchtune/core/evaluation.hpp"
#include "switchtune/core/reference.hpp"
#include "switchtune/core/types.hpp"
#include "switchtune/io/scenario.hpp"
#include "switchtune/core/simulator.hpp"
#include "test_support.hpp"

namespace switchtune {
namespace {

using namespace switchtune_test;

double HandSgn(double x) { return x > 0 ? 1.0 : (x < 0 ? -1.0 : 0.0); }

struct HandOut {
  Vec tau, s, se;
};

// SPEC section 4 written out: T1/T2 tau = C dqr + G + M ddqr - B o sgn(s) - kd s;
// T3 tau = C (eps sat(s/eps) + dqr) + M ddqr + G - Bhat o sgn(s_eps) - kd s.
HandOut HandLaw(ControllerType type, const ControllerParameters& cp, const PlanarArm& arm, const Vec& q, const Vec& dq,
                const JointReference& r, const Vec& b) {
  const int n = 2;
  const Vec e = q - r.q, de = dq - r.dq;
  const Vec s = de + cp.gamma * e;
  const Vec dqr = r.dq - cp.gamma * e;
  const Vec ddqr = r.ddq - cp.gamma * de;
  const Mat m = arm.mass_matrix(q), c = arm.coriolis_matrix(q, dq);
  const Vec g = arm.gravity(q);
  HandOut o;
  o.s = s;
  if (type == ControllerType::robust_adaptive) {
    Vec esat(n), se(n);
    for (int i = 0; i < n; ++i) {
      esat[i] = std::abs(s[i]) <= cp.epsilon ? s[i] : cp.epsilon * HandSgn(s[i]);
      se[i] = s[i] - esat[i];
    }
    o.se = se;
    o.tau = c * (esat + dqr) + m * ddqr + g - cp.kd * s;
    for (int i = 0; i < n; ++i) o.tau[i] -= b[i] * HandSgn(se[i]);
  } else {
    o.se = s;
    o.tau = c * dqr + g + m * ddqr - cp.kd * s;
    for (int i = 0; i < n; ++i) o.tau[i] -= b[i] * HandSgn(s[i]);
  }
  return o;
}

JointReference TestRef() {
  JointReference r;
  r.q = V2(0.2, 0.9);
  r.dq = V2(0.3, -0.1);
  r.ddq = V2(0.5, 0.2);
  return r;
}

struct CtrlState {
  const char* name;
  Vec q, dq;
};

// s = de + 10 e; epsilon = 0.01.
std::vector<CtrlState> CtrlStates() {
  const JointReference r = TestRef();
  return {
      // e = (0.05, -0.03), de = (0.1, 0.2): s = (0.6, -0.1), both outside the layer.
      {"outside", Vec(r.q + V2(0.05, -0.03)), Vec(r.dq + V2(0.1, 0.2))},
      // e = (0.001, -0.0005), de = (-0.006, 0.008): s = (0.004, 0.003), both inside.
      {"inside", Vec(r.q + V2(0.001, -0.0005)), Vec(r.dq + V2(-0.006, 0.008))},
      // s = (0.004, 0.6): joint 1 inside, joint 2 outside.
      {"mixed", Vec(r.q + V2(0.001, 0.05)), Vec(r.dq + V2(-0.006, 0.1))},
  };
}

ControllerParameters Params(ControllerType t) {
  ControllerParameters p;
  p.type = t;
  return p;
}

// Torques are O(10) N m; the law and the hand formula differ only in the order
// of a dozen floating-point operations: 1e-12 absolute.
constexpr double kTauTol = 1e-12;

TEST(ControllerTest, SgnAndSat) {
  EXPECT_EQ(sgn(0.0), 0.0);
  EXPECT_EQ(sgn(-0.0), 0.0);
  EXPECT_EQ(sgn(1e-300), 1.0);
  EXPECT_EQ(sgn(-3.0), -1.0);
  EXPECT_EQ(sgn(7.5), 1.0);
  EXPECT_EQ(sat(0.5), 0.5);
  EXPECT_EQ(sat(-0.25), -0.25);
  EXPECT_EQ(sat(1.0), 1.0);
  EXPECT_EQ(sat(2.0), 1.0);
  EXPECT_EQ(sat(-7.0), -1.0);
  EXPECT_EQ(sat(0.0), 0.0);
}

// The torque of each controller against its formula written out by hand
// (HandLaw), on states outside, inside and across the boundary layer.
struct FormulaCase {
  const char* name;
  ControllerType type;
  Vec bound;      ///< B (T1: the known bound mb) or Bhat
  bool check_se;  ///< s_eps is part of the law (T1: s_eps = s; T3: the boundary layer)
};

void PrintTo(const FormulaCase& c, std::ostream* os) { *os << c.name; }

class ControllerFormulaTest : public testing::TestWithParam<FormulaCase> {};

TEST_P(ControllerFormulaTest, TorqueMatchesTheSpecFormula) {
  const FormulaCase& c = GetParam();
  const PlanarArm arm;
  const ControllerParameters cp = Params(c.type);
  const ControlLaw law(cp, arm);
  for (const CtrlState& st : CtrlStates()) {
    SCOPED_TRACE(st.name);
    const ControlOutput out = law.compute(st.q, st.dq, TestRef(), c.bound);
    const HandOut h = HandLaw(c.type, cp, arm, st.q, st.dq, TestRef(), c.bound);
    ExpectVecNear(out.tau, h.tau, kTauTol, "tau");
    ExpectVecNear(out.s, h.s, 1e-15, "s");
    if (c.check_se) ExpectVecNear(out.se, h.se, 1e-15, "s_eps");
    ExpectVecNear(out.e, Vec(st.q - TestRef().q), 1e-15, "e");
    ExpectVecNear(out.de, Vec(st.dq - TestRef().dq), 1e-15, "de");
  }
}

INSTANTIATE_TEST_SUITE_P(Controllers, ControllerFormulaTest,
                         testing::Values(FormulaCase{"sliding_mode_T1", ControllerType::sliding_mode, V2(0.2, 0.2), true},
                                         FormulaCase{"adaptive_T2", ControllerType::adaptive, V2(0.05, 0.15), false},
                                         FormulaCase{"robust_adaptive_T3", ControllerType::robust_adaptive, V2(0.05, 0.15), true}),
                         [](const testing::TestParamInfo<FormulaCase>& i) { return std::string(i.param.name); });

TEST(ControllerTest, SlidingModeT1BoundIsTheKnownBound) {
  const PlanarArm arm;
  const ControlLaw law(Params(ControllerType::sliding_mode), arm);
  ExpectVecNear(law.initial_bound(), V2(0.2, 0.2), 0.0, "T1 initial bound = mb");  // B = mb, the known bound
}

TEST(ControllerTest, AdaptiveT2HasNoBoundaryLayer) {
  const PlanarArm arm;
  const ControlLaw law(Params(ControllerType::adaptive), arm);
  const Vec bhat = V2(0.05, 0.15);
  // T2 has no boundary layer: even for |s| < eps, Bhat o sgn(s) acts.
  const CtrlState in = CtrlStates()[1];
  const Vec d = law.compute(in.q, in.dq, TestRef(), V2(0.0, 0.0)).tau - law.compute(in.q, in.dq, TestRef(), bhat).tau;
  ExpectVecNear(d, bhat, 1e-12, "tau(B=0) - tau(Bhat) = Bhat o sgn(s), s > 0");
}

TEST(ControllerTest, RobustAdaptiveT3BoundaryLayerValues) {
  const PlanarArm arm;
  const ControlLaw law(Params(ControllerType::robust_adaptive), arm);
  const Vec bhat = V2(0.05, 0.15);
  // Explicit boundary-layer values: outside s = (0.6, -0.1) -> s_eps = (0.59, -0.09).
  const CtrlState out_st = CtrlStates()[0];
  const ControlOutput o = law.compute(out_st.q, out_st.dq, TestRef(), bhat);
  EXPECT_NEAR(o.s[0], 0.6, 1e-12);
  EXPECT_NEAR(o.s[1], -0.1, 1e-12);
  EXPECT_NEAR(o.se[0], 0.59, 1e-12);
  EXPECT_NEAR(o.se[1], -0.09, 1e-12);
  // Inside (|s| < eps): s_eps = 0 exactly, sgn(0) = 0, so Bhat does not act at all.
  const CtrlState in = CtrlStates()[1];
  const ControlOutput oi = law.compute(in.q, in.dq, TestRef(), bhat);
  EXPECT_EQ(oi.se[0], 0.0);
  EXPECT_EQ(oi.se[1], 0.0);
  ExpectVecNear(oi.tau, law.compute(in.q, in.dq, TestRef(), V2(0.2, 0.2)).tau, 1e-15, "tau independent of Bhat inside");
  // Mixed: only joint 2 (outside, s_eps > 0) feels Bhat.
  const CtrlState mx = CtrlStates()[2];
  const Vec d = law.compute(mx.q, mx.dq, TestRef(), V2(0.0, 0.0)).tau - law.compute(mx.q, mx.dq, TestRef(), bhat).tau;
  EXPECT_NEAR(d[0], 0.0, 1e-12);
  EXPECT_NEAR(d[1], 0.15, 1e-12);
}

TEST(ControllerTest, NoneIsZeroTorque) {
  const PlanarArm arm;
  const ControlLaw law(Params(ControllerType::none), arm);
  const CtrlState st = CtrlStates()[0];
  const ControlOutput o = law.compute(st.q, st.dq, TestRef(), V2(0.1, 0.1));
  ExpectVecNear(o.tau, V2(0.0, 0.0), 0.0, "tau");
  ExpectVecNear(law.initial_bound(), V2(0.0, 0.0), 0.0, "initial bound");
  ExpectVecNear(law.update_bound(V2(0.1, 0.1), o, 1e-3), V2(0.1, 0.1), 0.0, "Bhat unchanged");
}

TEST(ControllerTest, BoundUpdateWithProjection) {
  const PlanarArm arm;
  const double ts = 1e-3;
  ControllerParameters cp = Params(ControllerType::robust_adaptive);
  cp.eta = 20.0;
  cp.bhat0 = {0.05, 0.1};
  const ControlLaw t3(cp, arm);
  ExpectVecNear(t3.initial_bound(), V2(0.05, 0.1), 0.0, "T3 initial bound = bhat0");
  ExpectVecNear(t3.mb(), V2(0.2, 0.2), 0.0, "MB");
  const CtrlState st = CtrlStates()[0];  // s_eps = (0.59, -0.09)
  const ControlOutput o = t3.compute(st.q, st.dq, TestRef(), V2(0.05, 0.199));
  // Hand: min(MB, Bhat + Ts eta |s_eps|) = (min(0.2, 0.05 + 0.0118), min(0.2, 0.199 + 0.0018)).
  const Vec b1 = t3.update_bound(V2(0.05, 0.199), o, ts);
  EXPECT_NEAR(b1[0], 0.05 + ts * 20.0 * 0.59, 1e-12);
  EXPECT_EQ(b1[1], 0.2);  // clipped at MB exactly
  // Iterate: monotone, never above MB, reaches MB and stays there.
  Vec b = t3.initial_bound();
  for (int k = 0; k < 100; ++k) {
    const Vec nb = t3.update_bound(b, o, ts);
    for (int i = 0; i < 2; ++i) {
      ASSERT_LE(nb[i], 0.2) << "step " << k;
      ASSERT_GE(nb[i], b[i]) << "step " << k;
    }
    b = nb;
  }
  ExpectVecNear(b, V2(0.2, 0.2), 0.0, "Bhat at MB after 100 steps");
  ExpectVecNear(t3.update_bound(b, o, ts), V2(0.2, 0.2), 0.0, "stays at MB");
  // Inside the layer s_eps = 0: T3 does not adapt; T2 adapts on |s|.
  const CtrlState in = CtrlStates()[1];  // s = (0.004, 0.003)
  const ControlOutput oi = t3.compute(in.q, in.dq, TestRef(), V2(0.05, 0.1));
  ExpectVecNear(t3.update_bound(V2(0.05, 0.1), oi, ts), V2(0.05, 0.1), 0.0, "T3 inside: unchanged");
  ControllerParameters cp2 = cp;
  cp2.type = ControllerType::adaptive;
  const ControlLaw t2(cp2, arm);
  const ControlOutput oi2 = t2.compute(in.q, in.dq, TestRef(), V2(0.05, 0.1));
  ExpectVecNear(t2.update_bound(V2(0.05, 0.1), oi2, ts), V2(0.05 + ts * 20.0 * 0.004, 0.1 + ts * 20.0 * 0.003), 1e-12,
                "T2: Bhat + Ts eta |s|");
  const ControlOutput oo2 = t2.compute(st.q, st.dq, TestRef(), V2(0.05, 0.199));
  ExpectVecNear(t2.update_bound(V2(0.05, 0.199), oo2, ts), V2(0.05 + ts * 20.0 * 0.6, 0.2), 1e-12, "T2 outside, clipped");
  // T1: the known bound is fixed.
  ControllerParameters cp1 = cp;
  cp1.type = ControllerType::sliding_mode;
  const ControlLaw t1(cp1, arm);
  const ControlOutput o1 = t1.compute(st.q, st.dq, TestRef(), t1.initial_bound());
  ExpectVecNear(t1.update_bound(V2(0.2, 0.2), o1, ts), V2(0.2, 0.2), 0.0, "T1 unchanged");
  ExpectVecNear(t1.update_bound(V2(0.07, 0.2), o1, ts), V2(0.07, 0.2), 0.0, "T1 unchanged");
}

TEST(ControllerTest, TorqueLimitClips) {
  const PlanarArm arm;
  ControllerParameters cp = Params(ControllerType::robust_adaptive);
  cp.torque_limit_nm = 1.0;
  const ControlLaw law(cp, arm);
  const Vec bhat = V2(0.05, 0.15);
  for (const CtrlState& st : CtrlStates()) {
    SCOPED_TRACE(st.name);
    const HandOut h = HandLaw(ControllerType::robust_adaptive, cp, arm, st.q, st.dq, TestRef(), bhat);
    ASSERT_GT(h.tau.cwiseAbs().maxCoeff(), 1.0);  // gravity alone is ~5-8 N m here: the limit is active
    const Vec tau = law.compute(st.q, st.dq, TestRef(), bhat).tau;
    for (int i = 0; i < 2; ++i) EXPECT_NEAR(tau[i], std::clamp(h.tau[i], -1.0, 1.0), kTauTol) << "joint " << i;
  }
}

TEST(ControllerTest, ControllerModelMismatchScalesModel) {
  const PlanarArm arm;
  ControllerParameters cp = Params(ControllerType::robust_adaptive);
  cp.model_mass_scale = 2.0;
  const ControlLaw law(cp, arm);
  const Vec q = V2(0.3, -0.7);
  const Mat diff = law.model().mass_matrix(q) - 2.0 * arm.mass_matrix(q);
  EXPECT_LT(diff.cwiseAbs().maxCoeff(), 1e-12);
  // The law uses its own model: with kd = 0, s = 0 (on the reference) and dq = 0 = dqd,
  // ddqd = 0, tau is the model's gravity = 2 G.
  cp.kd = 0.0;
  const ControlLaw law0(cp, arm);
  JointReference r;
  r.q = q;
  r.dq = V2(0.0, 0.0);
  r.ddq = V2(0.0, 0.0);
  ExpectVecNear(law0.compute(q, V2(0.0, 0.0), r, V2(0.1, 0.1)).tau, Vec(2.0 * arm.gravity(q)), 1e-12, "tau = 2 G");
}

TEST(ControllerTest, ParametersValidation) {
  const PlanarArm arm;
  std::string why;
  EXPECT_TRUE(ControllerParameters{}.IsValid(2, &why)) << why;
  ControllerParameters kd0;
  kd0.kd = 0.0;
  EXPECT_TRUE(kd0.IsValid(2, &why)) << why;  // kd >= 0 allowed
  ControllerParameters b_at_mb;
  b_at_mb.bhat0 = {0.2, 0.0};
  EXPECT_TRUE(b_at_mb.IsValid(2, &why)) << why;  // closed interval [0, MB]

  struct Case {
    const char* name;
    ControllerParameters p;
  };
  std::vector<Case> bad;
  auto add = [&](const char* name, auto mutate) {
    ControllerParameters p;
    mutate(p);
    bad.push_back({name, p});
  };
  add("gamma = 0", [](ControllerParameters& p) { p.gamma = 0.0; });
  add("gamma < 0", [](ControllerParameters& p) { p.gamma = -1.0; });
  add("epsilon = 0", [](ControllerParameters& p) { p.epsilon = 0.0; });
  add("epsilon < 0", [](ControllerParameters& p) { p.epsilon = -0.01; });
  add("eta = 0", [](ControllerParameters& p) { p.eta = 0.0; });
  add("eta < 0", [](ControllerParameters& p) { p.eta = -1.0; });
  add("negative mb", [](ControllerParameters& p) { p.mb = {-0.1, 0.2}; });
  add("bhat0 > mb", [](ControllerParameters& p) { p.bhat0 = {0.3, 0.0}; });
  add("bhat0 < 0", [](ControllerParameters& p) { p.bhat0 = {0.0, -0.01}; });
  add("mb wrong size", [](ControllerParameters& p) { p.mb = {0.2, 0.2, 0.2}; });
  add("bhat0 wrong size", [](ControllerParameters& p) { p.bhat0 = {0.0}; });
  add("NaN gamma", [](ControllerParameters& p) { p.gamma = std::nan(""); });
  add("negative torque limit", [](ControllerParameters& p) { p.torque_limit_nm = -1.0; });
  for (const Case& c : bad) {
    SCOPED_TRACE(c.name);
    why.clear();
    EXPECT_FALSE(c.p.IsValid(2, &why));
    EXPECT_FALSE(why.empty());
    EXPECT_THROW(ControlLaw(c.p, arm), InputError);
  }
  // Sizes are checked against the number of joints.
  EXPECT_FALSE(ControllerParameters{}.IsValid(3, &why));
}

// kd < 0 breaks Theorems 1-3 but is accepted on purpose (commit e494467: the
// verifier must be able to show what fails); it must still be finite, and the
// law must use it as given.
TEST(ControllerTest, NegativeKdAcceptedButMustBeFinite) {
  const PlanarArm arm;
  ControllerParameters p = Params(ControllerType::robust_adaptive);
  p.kd = -1.0;
  std::string why;
  EXPECT_TRUE(p.IsValid(2, &why)) << why;
  const ControlLaw law(p, arm);
  const Vec bhat = V2(0.05, 0.15);
  for (const CtrlState& st : CtrlStates()) {
    SCOPED_TRACE(st.name);
    const HandOut h = HandLaw(ControllerType::robust_adaptive, p, arm, st.q, st.dq, TestRef(), bhat);
    ExpectVecNear(law.compute(st.q, st.dq, TestRef(), bhat).tau, h.tau, kTauTol, "tau with kd = -1");
  }
  for (double bad : {std::nan(""), std::numeric_limits<double>::infinity()}) {
    p.kd = bad;
    EXPECT_FALSE(p.IsValid(2, &why)) << "kd = " << bad;
    EXPECT_THROW(ControlLaw(p, arm), InputError);
  }
}

// ---------------------------------------------------------------------------
// The boundary layer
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

double rel_diff(double a, double b) {
  const double m = std::max(std::abs(a), std::abs(b));
  return m == 0.0 ? 0.0 : std::abs(a - b) / m;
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
// PlanarArm::control_terms_2 against control_terms (the fixed-size fast path)
// ---------------------------------------------------------------------------

TEST(FastPathTest, FixedSizeControlTermsEqualTheGeneralOnes) {
  std::mt19937_64 rng(20261215);
  std::uniform_real_distribution<double> angle(-7.0, 7.0), rate(-20.0, 20.0), length(0.1, 3.0), mass(0.0, 5.0);
  int cases = 0;
  for (CoriolisModel model : {CoriolisModel::christoffel, CoriolisModel::paper_eq61}) {
    for (int a = 0; a < 20; ++a) {
      ArmParameters p;
      p.link_lengths_m = {length(rng), length(rng)};
      p.masses_kg = {mass(rng) + 0.1, mass(rng)};
      p.coriolis = model;
      const PlanarArm arm(p);
      for (int i = 0; i < 50; ++i, ++cases) {
        Vec q(2), dq(2);
        q << angle(rng), angle(rng);
        dq << rate(rng), rate(rng);
        const ControlTerms t = arm.control_terms(q, dq);
        Eigen::Matrix2d m, c;
        Eigen::Vector2d g;
        arm.control_terms_2(q, dq, m, c, g);
        for (int r = 0; r < 2; ++r) {
          ASSERT_EQ(g[r], t.G[r]) << to_string(model) << " q = " << q.transpose();
          for (int k = 0; k < 2; ++k) {
            ASSERT_EQ(m(r, k), t.M(r, k)) << to_string(model) << " M(" << r << "," << k << ")";
            ASSERT_EQ(c(r, k), t.C(r, k)) << to_string(model) << " C(" << r << "," << k << ")";
          }
        }
      }
    }
  }
  EXPECT_EQ(cases, 2000);
}

// ---------------------------------------------------------------------------
// The general path (n != 2): C(q, dq) w through RobotModel::coriolis_times
// ---------------------------------------------------------------------------

// The torque of the general path as it was computed from the matrices of
// PlanarArm::control_terms, in the same operation order.
Vec MatrixFormTorque(const ControllerParameters& cp, const PlanarArm& model, const Vec& q, const Vec& dq,
                     const JointReference& ref, const Vec& bhat) {
  const ControlTerms mt = model.control_terms(q, dq);
  const Vec e = q - ref.q, de = dq - ref.dq;
  const Vec s = de + cp.gamma * e;
  const Vec se = cp.type == ControllerType::robust_adaptive ? boundary_layer_error(s, cp.epsilon) : s;
  const Vec dqr = ref.dq - cp.gamma * e;
  const Vec ddqr = ref.ddq - cp.gamma * de;
  Vec robust = s;
  if (cp.type == ControllerType::robust_adaptive) {
    Vec esat = s;
    for (int i = 0; i < s.size(); ++i) esat[i] = (std::abs(s[i]) <= cp.epsilon) ? s[i] : cp.epsilon * sgn(s[i]);
    for (int i = 0; i < s.size(); ++i) robust[i] = bhat[i] * sgn(se[i]);
    return mt.C * (esat + dqr) + mt.M * ddqr + mt.G - robust - cp.kd * s;
  }
  for (int i = 0; i < s.size(); ++i) robust[i] = bhat[i] * sgn(s[i]);
  return mt.C * dqr + mt.G + mt.M * ddqr - robust - cp.kd * s;
}

TEST(GeneralPathTest, TorqueThroughCoriolisProductsIsTheMatrixFormBitForBit) {
  std::mt19937_64 rng(property_seed() + 19);
  std::uniform_real_distribution<double> u(-1.0, 1.0), length(0.2, 1.5), mass(0.2, 3.0), log_eps(-3.0, 0.0);
  int cases = 0;
  for (int n : {1, 3, 4, 5, 6})
    for (ControllerType type : {ControllerType::sliding_mode, ControllerType::adaptive, ControllerType::robust_adaptive})
      for (CoriolisModel model : {CoriolisModel::christoffel, CoriolisModel::paper_eq61})
        for (int a = 0; a < 4; ++a) {
          ArmParameters ap;
          ap.link_lengths_m.clear();
          ap.masses_kg.clear();
          for (int i = 0; i < n; ++i) ap.link_lengths_m.push_back(length(rng)), ap.masses_kg.push_back(mass(rng));
          const PlanarArm arm(ap);
          ControllerParameters cp = Params(type);
          cp.mb.assign(n, 0.5);
          cp.bhat0.assign(n, 0.1);
          cp.epsilon = std::pow(10.0, log_eps(rng));
          cp.model_mass_scale = 1.0 + 0.5 * u(rng);
          cp.model_coriolis = model;
          const ControlLaw law(cp, arm);
          const PlanarArm model_arm = arm.scaled(cp.model_mass_scale, cp.model_length_scale, cp.model_coriolis);
          for (int k = 0; k < 25; ++k, ++cases) {
            Vec q(n), dq(n), bhat(n);
            JointReference ref;
            ref.q.resize(n), ref.dq.resize(n), ref.ddq.resize(n);
            for (int i = 0; i < n; ++i) {
              q[i] = 3.0 * u(rng), dq[i] = 5.0 * u(rng), bhat[i] = 0.5 * std::abs(u(rng));
              ref.q[i] = q[i] + 0.05 * u(rng), ref.dq[i] = dq[i] + 0.5 * u(rng), ref.ddq[i] = 5.0 * u(rng);
            }
            const Vec tau = law.compute(q, dq, ref, bhat).tau;
            const Vec expected = MatrixFormTorque(cp, model_arm, q, dq, ref, bhat);
            ASSERT_EQ(tau.size(), n);
            for (int i = 0; i < n; ++i)
              ASSERT_EQ(std::memcmp(&tau[i], &expected[i], sizeof(double)), 0)
                  << "n = " << n << ", " << to_string(type) << ", " << to_string(model) << ": tau[" << i << "] = " << num(tau[i])
                  << ", matrix form " << num(expected[i]);
          }
        }
  EXPECT_EQ(cases, 5 * 3 * 2 * 4 * 25);
}

}  // namespace
}  // namespace switchtune
