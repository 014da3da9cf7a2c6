// Unit tests of the simulation components: Reference (SPEC section 3),
// ControlLaw (section 4), SensorModel (section 4, "sensors decide
// chattering") and the constrained dynamics / impact map / guards (section 2).
// Expected values are written out by hand from the SPEC formulas; the model's
// M, C, G, J (tested in test_model.cpp) are used as building blocks only.

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <regex>
#include <string>
#include <vector>

#include "switchtune/core/arm.hpp"
#include "switchtune/core/controller.hpp"
#include "switchtune/core/dynamics.hpp"
#include "switchtune/core/guide.hpp"
#include "switchtune/core/reference.hpp"
#include "switchtune/core/sensors.hpp"
#include "switchtune/core/types.hpp"

namespace switchtune {
namespace {

Vec V2(double a, double b) {
  Vec v(2);
  v << a, b;
  return v;
}

void ExpectVecNear(const Vec& actual, const Vec& expected, double tol, const std::string& what) {
  ASSERT_EQ(actual.size(), expected.size()) << what;
  for (int i = 0; i < expected.size(); ++i) EXPECT_NEAR(actual[i], expected[i], tol) << what << " entry " << i;
}

Vec IK(const PlanarArm& arm, const Vec2& p, ElbowBranch b = ElbowBranch::positive) {
  Vec q;
  EXPECT_TRUE(Reference::inverse_kinematics(arm, p, b, q)) << "IK failed at " << p.transpose();
  return q;
}

// Joint velocity for a task velocity v at configuration q: dq = J^-1 v.
Vec JointVelocity(const PlanarArm& arm, const Vec& q, const Vec2& v) {
  const Eigen::Matrix2d j = arm.jacobian(q);
  return Vec(j.inverse() * v);
}

// ===========================================================================
// Reference

// Paper path: vertices and vertex times (leg lengths 0.2, 0.3, 0.3, 0.2 m at 0.24 m/s).
const Vec2 kWp[5] = {Vec2(0.3, 1.2), Vec2(0.5, 1.2), Vec2(0.5, 1.5), Vec2(0.5, 1.2), Vec2(0.3, 1.2)};
const double kTv[5] = {0.0, 0.2 / 0.24, 0.5 / 0.24, 0.8 / 0.24, 1.0 / 0.24};

TEST(ReferenceTest, InverseKinematicsRoundTripBothBranches) {
  const PlanarArm arm;
  const std::vector<Vec2> pts = {Vec2(0.3, 1.2),  Vec2(0.5, 1.2),  Vec2(0.5, 1.5), Vec2(0.4, 1.35),
                                 Vec2(-0.7, 0.9), Vec2(1.2, -0.3), Vec2(0.0, 1.0), Vec2(-0.2, -1.6)};
  for (ElbowBranch b : {ElbowBranch::positive, ElbowBranch::negative}) {
    for (const Vec2& p : pts) {
      SCOPED_TRACE(testing::Message() << (b == ElbowBranch::positive ? "positive" : "negative") << " branch, p = "
                                      << p.transpose());
      Vec q;
      ASSERT_TRUE(Reference::inverse_kinematics(arm, p, b, q));
      ASSERT_EQ(q.size(), 2);
      const Vec2 back = arm.end_effector(q);
      // Closed-form IK then FK: a few ulps of trig round-off.
      EXPECT_NEAR(back.x(), p.x(), 1e-12);
      EXPECT_NEAR(back.y(), p.y(), 1e-12);
      if (b == ElbowBranch::positive) {
        EXPECT_GT(q[1] - q[0], 0.0);
      } else {
        EXPECT_LT(q[1] - q[0], 0.0);
      }
      // Law of cosines with l1 = l2 = 1: |p|^2 = 2 + 2 cos(q2 - q1).
      EXPECT_NEAR(std::cos(q[1] - q[0]), (p.squaredNorm() - 2.0) / 2.0, 1e-12);
    }
  }
  Vec q;
  EXPECT_FALSE(Reference::inverse_kinematics(arm, Vec2(2.1, 0.0), ElbowBranch::positive, q));   // |p| > l1 + l2
  EXPECT_FALSE(Reference::inverse_kinematics(arm, Vec2(1.5, 1.5), ElbowBranch::negative, q));
  ArmParameters p;
  p.link_length_m = {1.0, 0.5};
  const PlanarArm uneven(p);
  EXPECT_FALSE(Reference::inverse_kinematics(uneven, Vec2(0.2, 0.1), ElbowBranch::positive, q));  // |p| < |l1 - l2|
  ASSERT_TRUE(Reference::inverse_kinematics(uneven, Vec2(0.9, 0.7), ElbowBranch::negative, q));
  EXPECT_NEAR(uneven.end_effector(q).x(), 0.9, 1e-12);
  EXPECT_NEAR(uneven.end_effector(q).y(), 0.7, 1e-12);
}

TEST(ReferenceTest, PaperStartPointOnPositiveBranch) {
  const PlanarArm arm;
  const Vec q = IK(arm, Vec2(0.3, 1.2), ElbowBranch::positive);
  // SPEC section 3 quotes q ~ (-0.6590, 1.1490) to 4 decimals.
  EXPECT_NEAR(q[0], -0.6590, 5e-5);
  EXPECT_NEAR(q[1], 1.1490, 5e-5);
  // Exact closed form for l1 = l2: beta = acos((|p|^2 - 2)/2), q1 = atan2(x, y) - beta/2.
  const double beta = std::acos((0.09 + 1.44 - 2.0) / 2.0);
  EXPECT_NEAR(q[0], std::atan2(0.3, 1.2) - beta / 2.0, 1e-12);
  EXPECT_NEAR(q[1], std::atan2(0.3, 1.2) + beta / 2.0, 1e-12);
  // The reference starts there: qd(0) = that q.
  const Reference ref(ReferenceParameters{}, arm);
  ExpectVecNear(ref.joint(0.0).q, q, 1e-12, "qd(0)");
  // The negative branch is the mirror image about the direction of p.
  ReferenceParameters neg;
  neg.elbow = ElbowBranch::negative;
  const Reference refn(neg, arm);
  const Vec qn = refn.joint(0.0).q;
  EXPECT_NEAR(qn[0], std::atan2(0.3, 1.2) + beta / 2.0, 1e-12);
  EXPECT_NEAR(qn[1], std::atan2(0.3, 1.2) - beta / 2.0, 1e-12);
}

TEST(ReferenceTest, PaperCycleDuration) {
  const PlanarArm arm;
  const Reference ref(ReferenceParameters{}, arm);
  EXPECT_NEAR(ref.cycle_duration_s(), 1.0 / 0.24, 1e-12);
  EXPECT_NEAR(ref.cycle_duration_s(), 4.1667, 1e-4);
}

TEST(ReferenceTest, PaperTaskReferenceMovesAtConstantSpeedAlongEachLeg) {
  const PlanarArm arm;
  const Reference ref(ReferenceParameters{}, arm);
  // Unit directions of the legs: +x, +y, -y, -x.
  const Vec2 dir[4] = {Vec2(1, 0), Vec2(0, 1), Vec2(0, -1), Vec2(-1, 0)};
  for (int k = 0; k < 4; ++k) {
    for (double frac : {0.1, 0.5, 0.9}) {
      const double t = kTv[k] + frac * (kTv[k + 1] - kTv[k]);
      SCOPED_TRACE(testing::Message() << "leg " << k << ", t = " << t);
      const TaskReference tr = ref.task(t);
      const Vec2 p = kWp[k] + 0.24 * (t - kTv[k]) * dir[k];
      EXPECT_NEAR(tr.p.x(), p.x(), 1e-12);
      EXPECT_NEAR(tr.p.y(), p.y(), 1e-12);
      EXPECT_NEAR(tr.v.x(), 0.24 * dir[k].x(), 1e-12);
      EXPECT_NEAR(tr.v.y(), 0.24 * dir[k].y(), 1e-12);
      EXPECT_NEAR(tr.a.norm(), 0.0, 1e-12);
      EXPECT_EQ(tr.leg, k);
      // Periodic: one cycle later the same point, leg index counted on.
      const TaskReference tr2 = ref.task(t + ref.cycle_duration_s());
      EXPECT_NEAR((tr2.p - tr.p).norm(), 0.0, 1e-9);
      EXPECT_NEAR((tr2.v - tr.v).norm(), 0.0, 1e-12);
      EXPECT_EQ(tr2.leg, k + 4);
    }
  }
}

TEST(ReferenceTest, PaperReferenceJumpsInVelocityAtVertex) {
  const PlanarArm arm;
  const Reference ref(ReferenceParameters{}, arm);
  const double t1 = 0.2 / 0.24;  // first corner (0.5, 1.2)
  const TaskReference left = ref.task_left(t1), right = ref.task(t1);
  EXPECT_NEAR((left.p - Vec2(0.5, 1.2)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((right.p - Vec2(0.5, 1.2)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((left.v - Vec2(0.24, 0.0)).norm(), 0.0, 1e-12);   // still moving +x
  EXPECT_NEAR((right.v - Vec2(0.0, 0.24)).norm(), 0.0, 1e-12);  // already moving +y
  EXPECT_EQ(left.leg, 0);
  EXPECT_EQ(right.leg, 1);
  // The reversal at (0.5, 1.5): +y -> -y.
  const double t2 = 0.5 / 0.24;
  EXPECT_NEAR((ref.task_left(t2).v - Vec2(0.0, 0.24)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((ref.task(t2).v - Vec2(0.0, -0.24)).norm(), 0.0, 1e-12);
  // The joint reference jumps accordingly.
  const Vec qc = IK(arm, Vec2(0.5, 1.2));
  ExpectVecNear(ref.joint_left(t1).dq, JointVelocity(arm, qc, Vec2(0.24, 0.0)), 1e-10, "dqd(t1-)");
  ExpectVecNear(ref.joint(t1).dq, JointVelocity(arm, qc, Vec2(0.0, 0.24)), 1e-10, "dqd(t1+)");
}

TEST(ReferenceTest, PaperEventsListVerticesWithJumps) {
  const PlanarArm arm;
  const Reference ref(ReferenceParameters{}, arm);
  const double T = 1.0 / 0.24;
  const std::vector<ReferenceEvent> ev = ref.events(T);
  ASSERT_EQ(ev.size(), 4u);
  // Velocity before/after each vertex, by hand.
  const Vec2 vin[4] = {Vec2(0.24, 0), Vec2(0, 0.24), Vec2(0, -0.24), Vec2(-0.24, 0)};
  const Vec2 vout[4] = {Vec2(0, 0.24), Vec2(0, -0.24), Vec2(-0.24, 0), Vec2(0.24, 0)};
  for (int k = 0; k < 4; ++k) {
    SCOPED_TRACE(testing::Message() << "event " << k);
    EXPECT_NEAR(ev[k].t, kTv[k + 1], 1e-12);
    EXPECT_EQ(ev[k].from_leg, k);
    EXPECT_EQ(ev[k].to_leg, k + 1);
    const Vec qv = IK(arm, kWp[(k + 1) % 4]);
    ExpectVecNear(ev[k].dqd_minus, JointVelocity(arm, qv, vin[k]), 1e-10, "dqd_minus");
    ExpectVecNear(ev[k].dqd_plus, JointVelocity(arm, qv, vout[k]), 1e-10, "dqd_plus");
    EXPECT_GT((ev[k].dqd_minus - ev[k].dqd_plus).norm(), 0.1);  // a real jump (|dv| >= 0.34 m/s)
  }
  EXPECT_EQ(ref.events(T - 0.01).size(), 3u);
  EXPECT_EQ(ref.events(0.5).size(), 0u);
  const std::vector<ReferenceEvent> ev2 = ref.events(2 * T);
  ASSERT_EQ(ev2.size(), 8u);
  for (int k = 0; k < 8; ++k) {
    EXPECT_NEAR(ev2[k].t, (k / 4) * T + kTv[k % 4 + 1], 1e-9) << "event " << k;
    EXPECT_GT((ev2[k].dqd_minus - ev2[k].dqd_plus).norm(), 0.1) << "event " << k;
  }
}

TEST(ReferenceTest, SmoothedReferenceIsContinuousWithBoundedAcceleration) {
  const PlanarArm arm;
  ReferenceParameters p;
  p.kind = ReferenceKind::smoothed;
  const Reference ref(p, arm);
  const double T = ref.cycle_duration_s();
  EXPECT_GT(T, 1.0 / 0.24);  // slower than the paper's profile: it must stop at each vertex
  const std::vector<ReferenceEvent> ev = ref.events(T);
  ASSERT_EQ(ev.size(), 4u);
  for (int k = 0; k < 4; ++k) {
    SCOPED_TRACE(testing::Message() << "vertex " << k + 1);
    // The path still passes through the vertices, at rest.
    EXPECT_NEAR((ref.task(ev[k].t).p - kWp[(k + 1) % 4]).norm(), 0.0, 1e-12);
    EXPECT_NEAR(ref.task(ev[k].t).v.norm(), 0.0, 1e-12);
    EXPECT_NEAR(ref.task_left(ev[k].t).v.norm(), 0.0, 1e-12);
    // dqd continuous across the vertex (both sides zero).
    EXPECT_LT((ev[k].dqd_minus - ev[k].dqd_plus).norm(), 1e-12);
  }
  // Sample the cycle: speed <= cruise speed, |a| <= a_max, and the finite
  // differences of p and v respect the same bounds (1e-9 relative slack for
  // round-off of the differences).
  const double h = 1e-3, vmax = p.speed_m_per_s, amax = p.max_accel_m_per_s2;
  double top_speed = 0.0;
  for (double t = 0.0; t + h <= T; t += h) {
    const TaskReference a = ref.task(t), b = ref.task(t + h);
    top_speed = std::max(top_speed, a.v.norm());
    ASSERT_LE(a.v.norm(), vmax + 1e-12) << "t = " << t;
    ASSERT_LE(a.a.norm(), amax + 1e-12) << "t = " << t;
    ASSERT_LE((b.p - a.p).norm(), vmax * h * (1 + 1e-9)) << "t = " << t;
    ASSERT_LE((b.v - a.v).norm(), amax * h * (1 + 1e-9)) << "t = " << t;
    // Velocity and acceleration are along the current leg direction.
    const Vec2 d = kWp[std::min(a.leg, 3) + 1] - kWp[std::min(a.leg, 3)];
    ASSERT_NEAR(d.x() * a.v.y() - d.y() * a.v.x(), 0.0, 1e-12) << "t = " << t;
  }
  EXPECT_NEAR(top_speed, vmax, 1e-9);  // the cruise speed is reached on these legs (v^2/a = 0.024 m < 0.2 m)
}

// dqd = d/dt qd and ddqd = d/dt dqd by central differences inside a leg.
// h = 1e-5: truncation h^2/6 |q'''| ~ 1e-11, round-off eps |q| / h ~ 1e-11.
void ExpectJointDerivativesConsistent(const Reference& ref, double t) {
  SCOPED_TRACE(testing::Message() << "t = " << t);
  const double h = 1e-5;
  const JointReference j = ref.joint(t), jp = ref.joint(t + h), jm = ref.joint(t - h);
  ASSERT_EQ(jp.leg, jm.leg) << "t +- h must stay inside one leg";
  ExpectVecNear(j.dq, Vec((jp.q - jm.q) / (2 * h)), 1e-8, "dqd vs FD of qd");
  ExpectVecNear(j.ddq, Vec((jp.dq - jm.dq) / (2 * h)), 1e-7, "ddqd vs FD of dqd");
}

TEST(ReferenceTest, JointReferenceDerivativesMatchFiniteDifferences) {
  const PlanarArm arm;
  const Reference paper(ReferenceParameters{}, arm);
  for (double t : {0.4, 1.5, 2.8, 3.8}) ExpectJointDerivativesConsistent(paper, t);
  ReferenceParameters ps;
  ps.kind = ReferenceKind::smoothed;
  const Reference smooth(ps, arm);
  // Leg 0 of the smoothed profile: accelerates for v/a = 0.1 s, cruises, brakes.
  for (double t : {0.05, 0.5, 0.87}) ExpectJointDerivativesConsistent(smooth, t);
  // The joint image is consistent with the task reference: FK(qd) = p, J dqd = v.
  for (double t : {0.05, 0.5, 1.7}) {
    const TaskReference tr = smooth.task(t);
    const JointReference jr = smooth.joint(t);
    EXPECT_NEAR((arm.end_effector(jr.q) - tr.p).norm(), 0.0, 1e-12);
    EXPECT_NEAR((arm.jacobian(jr.q) * jr.dq - tr.v).norm(), 0.0, 1e-12);
    EXPECT_NEAR((arm.jacobian(jr.q) * jr.ddq + arm.jacobian_dot_times_dq(jr.q, jr.dq) - tr.a).norm(), 0.0, 1e-11);
  }
}

TEST(ReferenceTest, OutOfReachWaypointNamesItsIndex) {
  const PlanarArm arm;
  ReferenceParameters p;
  p.waypoints_m = {Vec2(0.3, 1.2), Vec2(0.5, 1.2), Vec2(0.5, 2.5), Vec2(0.3, 1.2)};  // |(0.5, 2.5)| = 2.55 > 2
  try {
    const Reference ref(p, arm);
    ADD_FAILURE() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_TRUE(std::regex_search(e.what(), std::regex("waypoints_m\\[2\\]"))) << e.what();
  }
}

TEST(ReferenceTest, InvalidParametersRejected) {
  const PlanarArm arm;
  std::string why;
  EXPECT_TRUE(ReferenceParameters{}.IsValid(&why)) << why;
  ReferenceParameters p;
  p.speed_m_per_s = 0.0;
  EXPECT_FALSE(p.IsValid(&why));
  EXPECT_THROW(Reference(p, arm), InputError);
  p = {};
  p.max_accel_m_per_s2 = -1.0;
  EXPECT_FALSE(p.IsValid(&why));
  p = {};
  p.waypoints_m = {Vec2(0.3, 1.2)};
  EXPECT_FALSE(p.IsValid(&why));
  // Closed-form IK needs a 2-link arm.
  ArmParameters a3;
  a3.link_length_m = {1.0, 0.5, 0.5};
  a3.mass_kg = {1.0, 1.0, 1.0};
  EXPECT_THROW(Reference(ReferenceParameters{}, PlanarArm(a3)), InputError);
}

// ===========================================================================
// Controller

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

TEST(ControllerTest, SlidingModeT1MatchesSpecFormula) {
  const PlanarArm arm;
  const ControllerParameters cp = Params(ControllerType::sliding_mode);
  const ControlLaw law(cp, arm);
  const Vec b = law.initial_bound();
  ExpectVecNear(b, V2(0.2, 0.2), 0.0, "T1 initial bound = mb");  // B = mb, the known bound
  for (const CtrlState& st : CtrlStates()) {
    SCOPED_TRACE(st.name);
    const ControlOutput out = law.compute(st.q, st.dq, TestRef(), b);
    const HandOut h = HandLaw(ControllerType::sliding_mode, cp, arm, st.q, st.dq, TestRef(), V2(0.2, 0.2));
    ExpectVecNear(out.tau, h.tau, kTauTol, "tau");
    ExpectVecNear(out.s, h.s, 1e-15, "s");
    ExpectVecNear(out.se, h.s, 1e-15, "se = s for T1");
    ExpectVecNear(out.e, Vec(st.q - TestRef().q), 1e-15, "e");
    ExpectVecNear(out.de, Vec(st.dq - TestRef().dq), 1e-15, "de");
  }
}

TEST(ControllerTest, AdaptiveT2MatchesSpecFormula) {
  const PlanarArm arm;
  const ControllerParameters cp = Params(ControllerType::adaptive);
  const ControlLaw law(cp, arm);
  const Vec bhat = V2(0.05, 0.15);
  for (const CtrlState& st : CtrlStates()) {
    SCOPED_TRACE(st.name);
    const ControlOutput out = law.compute(st.q, st.dq, TestRef(), bhat);
    const HandOut h = HandLaw(ControllerType::adaptive, cp, arm, st.q, st.dq, TestRef(), bhat);
    ExpectVecNear(out.tau, h.tau, kTauTol, "tau");
    ExpectVecNear(out.s, h.s, 1e-15, "s");
  }
  // T2 has no boundary layer: even for |s| < eps, Bhat o sgn(s) acts.
  const CtrlState in = CtrlStates()[1];
  const Vec d = law.compute(in.q, in.dq, TestRef(), V2(0.0, 0.0)).tau - law.compute(in.q, in.dq, TestRef(), bhat).tau;
  ExpectVecNear(d, bhat, 1e-12, "tau(B=0) - tau(Bhat) = Bhat o sgn(s), s > 0");
}

TEST(ControllerTest, RobustAdaptiveT3MatchesSpecFormula) {
  const PlanarArm arm;
  const ControllerParameters cp = Params(ControllerType::robust_adaptive);
  const ControlLaw law(cp, arm);
  const Vec bhat = V2(0.05, 0.15);
  for (const CtrlState& st : CtrlStates()) {
    SCOPED_TRACE(st.name);
    const ControlOutput out = law.compute(st.q, st.dq, TestRef(), bhat);
    const HandOut h = HandLaw(ControllerType::robust_adaptive, cp, arm, st.q, st.dq, TestRef(), bhat);
    ExpectVecNear(out.tau, h.tau, kTauTol, "tau");
    ExpectVecNear(out.s, h.s, 1e-15, "s");
    ExpectVecNear(out.se, h.se, 1e-15, "s_eps");
  }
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

// ===========================================================================
// Sensors

TEST(SensorTest, EncoderQuantisation) {
  for (int bits : {8, 10, 16}) {
    SCOPED_TRACE(testing::Message() << bits << " bits");
    SensorParameters p;
    p.encoder_bits = bits;
    const SensorModel sm(p);
    const double res = 2.0 * std::numbers::pi / std::pow(2.0, bits);
    EXPECT_NEAR(p.resolution_rad(), res, 1e-18);
    double max_err = 0.0;
    for (int k = 0; k <= 2000; ++k) {
      const double a = -4.0 + 8.0 * k / 2000.0 + 1e-7 * k;  // not aligned with the grid
      const double qa = sm.quantise(a);
      const double err = std::abs(qa - a);
      max_err = std::max(max_err, err);
      ASSERT_LE(err, res / 2 * (1 + 1e-12)) << "angle " << a;
      const double cnt = qa / res;
      ASSERT_NEAR(cnt, std::round(cnt), 1e-6) << "angle " << a << ": not on the encoder grid";
    }
    EXPECT_GT(max_err, 0.4 * res);  // it really quantises
    // measure() applies the same quantisation per joint.
    SensorState st = sm.initial_state();
    Vec qm, dqm;
    const Vec q = V2(0.123456789, -2.3456789), dq = V2(0.5, -0.25);
    sm.measure(q, dq, 1e-3, st, qm, dqm);
    for (int i = 0; i < 2; ++i) {
      EXPECT_LE(std::abs(qm[i] - q[i]), res / 2 * (1 + 1e-12));
      EXPECT_NEAR(qm[i] / res, std::round(qm[i] / res), 1e-6);
    }
    ExpectVecNear(dqm, dq, 0.0, "ideal velocity passes through");
  }
}

TEST(SensorTest, IdealSensorIsIdentity) {
  const SensorModel sm(SensorParameters{});
  EXPECT_EQ(sm.parameters().resolution_rad(), 0.0);
  EXPECT_EQ(sm.quantise(0.123456789), 0.123456789);
  SensorState st = sm.initial_state();
  Vec qm, dqm;
  for (int k = 0; k < 5; ++k) {
    const Vec q = V2(0.1 * k + 0.0123, -0.3 * k), dq = V2(1.5 - k, 0.25 * k);
    sm.measure(q, dq, 1e-3, st, qm, dqm);
    ExpectVecNear(qm, q, 0.0, "q");
    ExpectVecNear(dqm, dq, 0.0, "dq");
  }
}

TEST(SensorTest, BackwardDifferenceVelocity) {
  SensorParameters p;
  p.encoder_bits = 12;
  p.velocity = VelocityEstimate::difference;
  const SensorModel sm(p);
  const double ts = 1e-3, res = p.resolution_rad();
  SensorState st = sm.initial_state();
  Vec qm, dqm, prev;
  for (int k = 0; k < 50; ++k) {
    const double t = k * ts;
    const Vec q = V2(0.3 * std::sin(2 * std::numbers::pi * 1.3 * t), -0.5 + 0.8 * t);
    const Vec dq = V2(99.0, 99.0);  // must be ignored by the difference estimate
    sm.measure(q, dq, ts, st, qm, dqm);
    for (int i = 0; i < 2; ++i) EXPECT_LE(std::abs(qm[i] - q[i]), res / 2 * (1 + 1e-12));
    if (k == 0) {
      ExpectVecNear(dqm, V2(0.0, 0.0), 0.0, "first sample: no previous sample");
    } else {
      // Velocities are multiples of res / ts ~ 1.5 rad/s: 1e-9 is far below one count.
      ExpectVecNear(dqm, Vec((qm - prev) / ts), 1e-9, "backward difference");
    }
    prev = qm;
  }
}

TEST(SensorTest, FirstOrderFilterFollowsDocumentedFormula) {
  SensorParameters p;
  p.velocity = VelocityEstimate::difference;
  p.velocity_filter_hz = 20.0;
  const SensorModel sm(p);
  const double ts = 1e-3;
  const double alpha = std::exp(-2.0 * std::numbers::pi * 20.0 * ts);
  // Ramp input q = q0 + c t: raw difference = c from sample 1 on, 0 at sample 0;
  // v_k = alpha v_{k-1} + (1 - alpha) raw_k, v_0 = 0  =>  v_k = c (1 - alpha^k).
  SensorState st = sm.initial_state();
  Vec qm, dqm;
  const Vec c = V2(0.5, -1.2), q0 = V2(0.1, 0.7);
  for (int k = 0; k < 60; ++k) {
    sm.measure(Vec(q0 + c * (k * ts)), V2(0.0, 0.0), ts, st, qm, dqm);
    // Raw differences carry round-off eps |q| / ts ~ 1e-13 per sample.
    ExpectVecNear(dqm, Vec(c * (1.0 - std::pow(alpha, k))), 1e-9, "filtered ramp velocity, sample " + std::to_string(k));
  }
  // General recursion on a quantised sine.
  p.encoder_bits = 10;
  const SensorModel sq(p);
  SensorState s2 = sq.initial_state();
  Vec v = V2(0.0, 0.0), prev;
  for (int k = 0; k < 60; ++k) {
    const Vec q = V2(std::sin(20.0 * k * ts), std::cos(13.0 * k * ts));
    sq.measure(q, V2(0.0, 0.0), ts, s2, qm, dqm);
    const Vec raw = (k == 0) ? V2(0.0, 0.0) : Vec((qm - prev) / ts);
    v = (k == 0) ? raw : Vec(alpha * v + (1.0 - alpha) * raw);
    ExpectVecNear(dqm, v, 1e-9, "filter recursion, sample " + std::to_string(k));
    prev = qm;
  }
}

std::vector<double> NoisySamples(std::uint64_t seed, int count) {
  SensorParameters p;
  p.noise_std_rad = 1e-3;
  p.seed = seed;
  const SensorModel sm(p);
  SensorState st = sm.initial_state();
  std::vector<double> out;
  Vec qm, dqm;
  for (int k = 0; k < count; ++k) {
    sm.measure(V2(0.5, -0.5), V2(0.0, 0.0), 1e-3, st, qm, dqm);
    out.push_back(qm[0] - 0.5);
    out.push_back(qm[1] + 0.5);
  }
  return out;
}

TEST(SensorTest, NoiseIsSeededAndReproducible) {
  const std::vector<double> a = NoisySamples(42, 2000), b = NoisySamples(42, 2000), c = NoisySamples(43, 2000);
  EXPECT_EQ(a, b);  // bitwise reproducible
  int same = 0;
  for (std::size_t i = 0; i < a.size(); ++i) same += (a[i] == c[i]);
  EXPECT_LT(same, 10) << "another seed must give another sequence";
  // Statistics of N = 4000 samples: the mean's standard error is 1e-3/63 = 1.6e-5
  // (tolerance 1e-4 ~ 6 sigma); the std's relative standard error is 1/sqrt(2N) = 1.1%
  // (tolerance 10%).
  double mean = 0.0, var = 0.0;
  for (double x : a) mean += x;
  mean /= static_cast<double>(a.size());
  for (double x : a) var += (x - mean) * (x - mean);
  var /= static_cast<double>(a.size() - 1);
  EXPECT_NEAR(mean, 0.0, 1e-4);
  EXPECT_NEAR(std::sqrt(var), 1e-3, 1e-4);
}

TEST(SensorTest, InvalidParametersRejected) {
  std::string why;
  EXPECT_TRUE(SensorParameters{}.IsValid(&why)) << why;
  SensorParameters p;
  p.encoder_bits = -1;
  EXPECT_FALSE(p.IsValid(&why));
  EXPECT_FALSE(why.empty());
  EXPECT_THROW(SensorModel{p}, InputError);
  p = {};
  p.noise_std_rad = -1e-3;
  EXPECT_FALSE(p.IsValid(&why));
  EXPECT_THROW(SensorModel{p}, InputError);
  p = {};
  p.velocity_filter_hz = -5.0;
  EXPECT_FALSE(p.IsValid(&why));
  EXPECT_THROW(SensorModel{p}, InputError);
}

// ===========================================================================
// Dynamics: constrained dynamics, impact map, guards

struct DynCase {
  const char* name;
  Mode mode;
  Vec2 p;  // end-effector position (slightly off the constraint: exercises the phi term)
  Vec dq, tau;
};

std::vector<DynCase> DynCases() {
  return {
      {"segment 0", Mode{0, false}, Vec2(0.3, 1.21), V2(0.4, -0.9), V2(1.5, -0.7)},
      {"segment 1", Mode{1, false}, Vec2(0.495, 1.4), V2(-0.2, 0.6), V2(-3.0, 2.0)},
      {"corner 0/1", Mode{0, true}, Vec2(0.505, 1.195), V2(0.3, 0.2), V2(-2.0, 3.0)},
  };
}

TEST(DynamicsTest, GuideGeometryOfDefaultL) {
  const Guide guide;
  ASSERT_EQ(guide.segment_count(), 2);
  // Tangent rotated by +90 deg: segment 0 (+x) -> (0, 1); segment 1 (+y) -> (-1, 0).
  EXPECT_NEAR((guide.normal(0) - Vec2(0, 1)).norm(), 0.0, 1e-15);
  EXPECT_NEAR((guide.normal(1) - Vec2(-1, 0)).norm(), 0.0, 1e-15);
  EXPECT_NEAR(guide.length(0), 0.5, 1e-15);
  EXPECT_NEAR(guide.length(1), 0.8, 1e-15);
  EXPECT_NEAR(guide.phi(0, Vec2(0.3, 1.25)), 0.05, 1e-15);     // y - y_c
  EXPECT_NEAR(guide.phi(1, Vec2(0.45, 1.5)), 0.05, 1e-15);     // -(x - x_c)
  EXPECT_NEAR(guide.arc(0, Vec2(0.3, 1.25)), 0.3, 1e-15);
  EXPECT_NEAR(guide.arc(1, Vec2(0.45, 1.5)), 0.3, 1e-15);
}

TEST(DynamicsTest, ConstraintRowsAreNormalTimesJacobian) {
  const PlanarArm arm;
  const Guide guide;
  for (const DynCase& c : DynCases()) {
    SCOPED_TRACE(c.name);
    const Vec q = IK(arm, c.p);
    const ConstraintMat a = constraint_rows(arm, guide, c.mode, q);
    // J = [[cos q1, cos q2], [-sin q1, -sin q2]]; n0 = (0, 1) picks row 2, n1 = (-1, 0) minus row 1.
    const Vec row_n0 = V2(-std::sin(q[0]), -std::sin(q[1]));
    const Vec row_n1 = V2(-std::cos(q[0]), -std::cos(q[1]));
    ASSERT_EQ(a.cols(), 2);
    ASSERT_EQ(a.rows(), c.mode.corner ? 2 : 1);
    const Vec& first = c.mode.segment == 0 ? row_n0 : row_n1;
    for (int j = 0; j < 2; ++j) EXPECT_NEAR(a(0, j), first[j], 1e-15);
    if (c.mode.corner) {
      for (int j = 0; j < 2; ++j) EXPECT_NEAR(a(1, j), row_n1[j], 1e-15);
    }
  }
}

TEST(DynamicsTest, ConstrainedDynamicsSatisfiesBothEquations) {
  const PlanarArm arm;
  const Guide guide;
  const double wb = guide.parameters().baumgarte_rate_per_s;
  for (const DynCase& c : DynCases()) {
    SCOPED_TRACE(c.name);
    const Vec q = IK(arm, c.p);
    const ConstrainedAcceleration ca = constrained_dynamics(arm, guide, c.mode, q, c.dq, c.tau);
    const ConstraintMat a = constraint_rows(arm, guide, c.mode, q);
    const int m = a.rows();
    ASSERT_EQ(ca.ddq.size(), 2);
    ASSERT_EQ(ca.lambda.size(), m);
    const Mat mm = arm.mass_matrix(q);
    const Vec cdq = arm.coriolis_matrix(q, c.dq) * c.dq, g = arm.gravity(q);
    const Vec atl = a.transpose() * ca.lambda;
    // Equation of motion M ddq + C dq + G = tau + A' lambda.
    const Vec r1 = mm * ca.ddq + cdq + g - c.tau - atl;
    const double s1 = std::max({(mm * ca.ddq).norm(), cdq.norm(), g.norm(), c.tau.norm(), atl.norm()});
    EXPECT_LT(r1.norm(), 1e-10 * s1) << "scale " << s1;
    // Stabilised constraint A ddq = -D Jdot dq - 2 wb A dq - wb^2 phi, row by row.
    const Vec2 jdq = arm.jacobian_dot_times_dq(q, c.dq);
    const Vec2 pe = arm.end_effector(q);
    for (int r = 0; r < m; ++r) {
      const Vec2 n = guide.normal(c.mode.segment + r);
      const double phi = n.dot(pe - guide.vertex(c.mode.segment + r));
      const double adq = a.row(r).dot(c.dq);
      const double rhs = -n.dot(jdq) - 2.0 * wb * adq - wb * wb * phi;
      const double lhs = a.row(r).dot(ca.ddq);
      const double s2 = std::abs(n.dot(jdq)) + std::abs(2.0 * wb * adq) + std::abs(wb * wb * phi);
      EXPECT_NEAR(lhs, rhs, 1e-10 * s2) << "row " << r;
      EXPECT_GT(std::abs(phi), 1e-3) << "the case is meant to exercise the Baumgarte phi term";
    }
    // f = A' lambda.
    ASSERT_EQ(ca.f.size(), 2);
    for (int j = 0; j < 2; ++j) EXPECT_NEAR(ca.f[j], atl[j], 1e-12 * (1.0 + atl.norm()));
    // Independent solve of the full KKT system [M -A'; A 0][ddq; lambda] = [..].
    Eigen::MatrixXd kkt = Eigen::MatrixXd::Zero(2 + m, 2 + m);
    Eigen::VectorXd rhs(2 + m);
    kkt.topLeftCorner(2, 2) = mm;
    kkt.topRightCorner(2, m) = -Eigen::MatrixXd(a.transpose());
    kkt.bottomLeftCorner(m, 2) = a;
    rhs.head(2) = c.tau - cdq - g;
    for (int r = 0; r < m; ++r) {
      const Vec2 n = guide.normal(c.mode.segment + r);
      rhs[2 + r] = -n.dot(jdq) - 2.0 * wb * a.row(r).dot(c.dq) - wb * wb * n.dot(pe - guide.vertex(c.mode.segment + r));
    }
    const Eigen::VectorXd sol = kkt.fullPivLu().solve(rhs);
    for (int j = 0; j < 2; ++j) EXPECT_NEAR(ca.ddq[j], sol[j], 1e-9 * (1.0 + sol.norm()));
    for (int r = 0; r < m; ++r) EXPECT_NEAR(ca.lambda[r], sol[2 + r], 1e-9 * (1.0 + sol.norm()));
  }
}

// The n-link path of the solver (no 2-link fast path): a 3-link arm on a segment
// and in the corner. Same two equations, checked against an independent KKT solve.
TEST(DynamicsTest, ThreeLinkConstrainedDynamicsAndImpact) {
  ArmParameters ap;
  ap.link_length_m = {0.7, 0.6, 0.5};
  ap.mass_kg = {1.0, 0.8, 0.5};
  const PlanarArm arm(ap);
  const Guide guide;
  const double wb = guide.parameters().baumgarte_rate_per_s;
  Vec q(3), dq(3), tau(3);
  q << -0.5, 0.6, 1.6;  // tip near (0.4, 1.05): off both lines, phi != 0
  dq << 0.3, -0.4, 0.7;
  tau << 1.0, -2.0, 0.5;
  for (const Mode& mode : {Mode{0, false}, Mode{1, false}, Mode{0, true}}) {
    SCOPED_TRACE(testing::Message() << "sigma = " << mode.sigma());
    const ConstrainedAcceleration ca = constrained_dynamics(arm, guide, mode, q, dq, tau);
    const ConstraintMat a = constraint_rows(arm, guide, mode, q);
    const int m = a.rows();
    ASSERT_EQ(a.cols(), 3);
    ASSERT_EQ(ca.lambda.size(), m);
    const Mat mm = arm.mass_matrix(q);
    const Vec h = arm.coriolis_matrix(q, dq) * dq + arm.gravity(q);
    const Vec r1 = mm * ca.ddq + h - tau - Vec(a.transpose() * ca.lambda);
    EXPECT_LT(r1.norm(), 1e-10 * (1.0 + h.norm() + tau.norm() + (mm * ca.ddq).norm()));
    const Vec2 jdq = arm.jacobian_dot_times_dq(q, dq), pe = arm.end_effector(q);
    for (int r = 0; r < m; ++r) {
      const Vec2 n = guide.normal(mode.segment + r);
      const double phi = n.dot(pe - guide.vertex(mode.segment + r));
      const double adq = a.row(r).dot(dq);
      const double rhs = -n.dot(jdq) - 2.0 * wb * adq - wb * wb * phi;
      EXPECT_NEAR(a.row(r).dot(ca.ddq), rhs, 1e-10 * (1.0 + std::abs(rhs) + wb * wb * std::abs(phi)));
      // Row r of A is n' J (J by hand for absolute angles).
      for (int j = 0; j < 3; ++j)
        EXPECT_NEAR(a(r, j), n.x() * ap.link_length_m[j] * std::cos(q[j]) - n.y() * ap.link_length_m[j] * std::sin(q[j]),
                    1e-15);
    }
    ExpectVecNear(ca.f, Vec(a.transpose() * ca.lambda), 1e-12 * (1.0 + ca.f.norm()), "f = A' lambda");
    // Impact: A dq+ = -e A dq-, KE does not increase (e < 1), is kept (e = 1).
    const double ke0 = arm.kinetic_energy(q, dq);
    for (double e : {0.0, 0.5, 1.0}) {
      const Vec dqp = impact(arm, guide, mode, q, dq, e);
      for (int r = 0; r < m; ++r) EXPECT_NEAR(a.row(r).dot(dqp), -e * a.row(r).dot(dq), 1e-12) << "e = " << e;
      const double ke1 = arm.kinetic_energy(q, dqp);
      if (e < 1.0)
        EXPECT_LE(ke1, ke0 * (1 + 1e-12)) << "e = " << e;
      else
        EXPECT_NEAR(ke1, ke0, 1e-12 * ke0);
    }
  }
}

// Static corner: dq = 0, tau = G + J' F. The corner rows A = N' J (N = [n0 n1]) are
// square, so ddq = 0 and N lambda = -F: lambda1 = F.x, lambda0 = -F.y (n0 = (0,1),
// n1 = (-1,0)). Guards: g[0] = lambda1 n1.(-t0) = F.x (leave onto segment 0, -x),
// g[1] = lambda0 n0.t1 = -F.y (leave onto segment 1, +y), each plus a tiny release
// threshold (dynamics.hpp kCornerReleaseForce, 1e-6 N): tolerance 1e-5 N for the
// guards, against forces of 2..5 N.
TEST(DynamicsTest, CornerMultipliersAndGuardsFromAppliedForce) {
  const PlanarArm arm;
  const Guide guide;
  const Mode corner{0, true};
  const Vec q = IK(arm, Vec2(0.5, 1.2));
  const Vec dq = V2(0.0, 0.0);
  struct F {
    Vec2 f;
    bool leave0, leave1;
  };
  // Pull -x and press down: slides back along segment 0. Press into the corner: stays.
  // Press +x and pull up: leaves up along segment 1.
  for (const F& c : {F{Vec2(-5.0, -3.0), true, false}, F{Vec2(3.0, -2.0), false, false}, F{Vec2(2.0, 4.0), false, true}}) {
    SCOPED_TRACE(testing::Message() << "F = " << c.f.transpose());
    const Vec tau = arm.gravity(q) + Vec(arm.jacobian(q).transpose() * c.f);
    const ConstrainedAcceleration ca = constrained_dynamics(arm, guide, corner, q, dq, tau);
    // phi ~ 1e-16 from IK round-off, times wb^2 = 2500: ddq ~ 1e-12.
    EXPECT_NEAR(ca.ddq.norm(), 0.0, 1e-9);
    ASSERT_EQ(ca.lambda.size(), 2);
    EXPECT_NEAR(ca.lambda[0], -c.f.y(), 1e-9);
    EXPECT_NEAR(ca.lambda[1], c.f.x(), 1e-9);
    double g[kGuardCount];
    guards(arm, guide, corner, q, dq, tau, g);
    EXPECT_NEAR(g[0], c.f.x(), 1e-5);
    EXPECT_NEAR(g[1], -c.f.y(), 1e-5);
    EXPECT_EQ(g[0] < 0, c.leave0);
    EXPECT_EQ(g[1] < 0, c.leave1);
  }
}

struct ImpactSetup {
  Mode mode;
  Vec q, dq;
};

ImpactSetup SegmentImpact(const PlanarArm& arm) {
  // Arriving at the vertical segment 1 at (0.5, 1.25) with a velocity that has a normal component.
  return {Mode{1, false}, IK(arm, Vec2(0.5, 1.25)), V2(0.8, -0.3)};
}

// Normal velocity and KE loss of the impact map, by hand: for one row A,
// dKE = (1 - e^2)/2 (A dq-)^2 / (A M^-1 A').
TEST(DynamicsTest, PlasticImpactRemovesNormalVelocity) {
  const PlanarArm arm;
  const Guide guide;
  const ImpactSetup s = SegmentImpact(arm);
  const ConstraintMat a = constraint_rows(arm, guide, s.mode, s.q);
  const double vn = a.row(0).dot(s.dq);
  ASSERT_GT(std::abs(vn), 0.1);
  const Vec dqp = impact(arm, guide, s.mode, s.q, s.dq, 0.0);
  EXPECT_NEAR(a.row(0).dot(dqp), 0.0, 1e-12);
  const double ke0 = arm.kinetic_energy(s.q, s.dq), ke1 = arm.kinetic_energy(s.q, dqp);
  EXPECT_LE(ke1, ke0 * (1 + 1e-12));
  const Mat mm = arm.mass_matrix(s.q);
  const Eigen::Matrix2d minv = Eigen::Matrix2d(mm).inverse();
  const Eigen::RowVector2d ar = a.row(0);
  const double amia = ar * minv * ar.transpose();
  EXPECT_NEAR(ke0 - ke1, 0.5 * vn * vn / amia, 1e-12 * ke0);
  // The impulse acts along the constraint normal in joint space: M (dq+ - dq-) parallel to A'.
  const Vec2 mdelta = mm * (dqp - s.dq);
  EXPECT_NEAR(mdelta.x() * ar(1) - mdelta.y() * ar(0), 0.0, 1e-12);
  // An impact with no normal velocity changes nothing.
  const Eigen::Matrix2d jac = arm.jacobian(s.q);
  const Vec tangential = Vec(jac.inverse() * Vec2(0.0, 0.3));  // moving along segment 1
  ExpectVecNear(impact(arm, guide, s.mode, s.q, tangential, 0.0), tangential, 1e-12, "tangential dq unchanged");
}

TEST(DynamicsTest, ElasticImpactReversesNormalVelocityAndConservesEnergy) {
  const PlanarArm arm;
  const Guide guide;
  const ImpactSetup s = SegmentImpact(arm);
  const ConstraintMat a = constraint_rows(arm, guide, s.mode, s.q);
  const double vn = a.row(0).dot(s.dq);
  const Vec dqp = impact(arm, guide, s.mode, s.q, s.dq, 1.0);
  EXPECT_NEAR(a.row(0).dot(dqp), -vn, 1e-12);
  const double ke0 = arm.kinetic_energy(s.q, s.dq);
  EXPECT_NEAR(arm.kinetic_energy(s.q, dqp), ke0, 1e-12 * ke0);
}

TEST(DynamicsTest, PartialRestitutionLosesEnergy) {
  const PlanarArm arm;
  const Guide guide;
  const ImpactSetup s = SegmentImpact(arm);
  const ConstraintMat a = constraint_rows(arm, guide, s.mode, s.q);
  const double vn = a.row(0).dot(s.dq);
  const Mat mm = arm.mass_matrix(s.q);
  const Eigen::RowVector2d ar = a.row(0);
  const double amia = ar * Eigen::Matrix2d(mm).inverse() * ar.transpose();
  const double ke0 = arm.kinetic_energy(s.q, s.dq);
  for (double e : {0.25, 0.5, 0.9}) {
    SCOPED_TRACE(testing::Message() << "e = " << e);
    const Vec dqp = impact(arm, guide, s.mode, s.q, s.dq, e);
    EXPECT_NEAR(a.row(0).dot(dqp), -e * vn, 1e-12);
    const double ke1 = arm.kinetic_energy(s.q, dqp);
    EXPECT_LT(ke1, ke0);
    EXPECT_NEAR(ke0 - ke1, 0.5 * (1 - e * e) * vn * vn / amia, 1e-12 * ke0);
  }
}

TEST(DynamicsTest, CornerImpactStopsTwoLinkArm) {
  // In the corner both rows are active; for a 2-link arm A is square, so a plastic
  // impact removes all velocity.
  const PlanarArm arm;
  const Guide guide;
  const Vec q = IK(arm, Vec2(0.5, 1.2));
  const Vec dqp = impact(arm, guide, Mode{0, true}, q, V2(0.7, -0.4), 0.0);
  ExpectVecNear(dqp, V2(0.0, 0.0), 1e-12, "dq+ in the corner");
}

TEST(DynamicsTest, SegmentGuards) {
  const PlanarArm arm;
  const Guide guide;
  const Vec dq = V2(0.1, 0.2), tau = V2(0.0, 0.0);
  double g[kGuardCount];
  // Segment 0 from (0, 1.2) to the corner (0.5, 1.2): g[0] = L0 - arc = 0.5 - x; no corner behind: g[1] = 1.
  for (double x : {0.2, 0.45, 0.499, 0.55}) {
    SCOPED_TRACE(testing::Message() << "x = " << x);
    guards(arm, guide, Mode{0, false}, IK(arm, Vec2(x, 1.2)), dq, tau, g);
    EXPECT_NEAR(g[0], 0.5 - x, 1e-10);  // IK/FK round-off ~ 1e-15
    EXPECT_EQ(g[1], 1.0);
  }
  // Segment 1 (last) from the corner up: no corner ahead: g[0] = 1; g[1] = arc = y - 1.2.
  for (double y : {1.5, 1.21, 1.15}) {
    SCOPED_TRACE(testing::Message() << "y = " << y);
    guards(arm, guide, Mode{1, false}, IK(arm, Vec2(0.5, y)), dq, tau, g);
    EXPECT_EQ(g[0], 1.0);
    EXPECT_NEAR(g[1], y - 1.2, 1e-10);
  }
}

}  // namespace
}  // namespace switchtune
