// Reference (reference.cpp): the paper's polygonal path and the smoothed
// profile, inverse kinematics on both elbow branches, the vertex events and
// their velocity jumps, and the joint reference's derivatives. Expected
// values are written out by hand from the formulas of docs/model.md.
#include <gtest/gtest.h>

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <regex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "switchtune/core/arm.hpp"
#include "switchtune/core/reference.hpp"
#include "switchtune/core/robot_model.hpp"
#include "switchtune/core/types.hpp"
#include "test_support.hpp"

namespace switchtune {
namespace {

using namespace switchtune_test;

// Joint velocity for a task velocity v at configuration q: dq = J^-1 v.
Vec JointVelocity(const PlanarArm& arm, const Vec& q, const Vec2& v) {
  const Eigen::Matrix2d j = arm.jacobian(q);
  return Vec(j.inverse() * v);
}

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
  p.link_lengths_m = {1.0, 0.5};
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
  // Waypoints of mixed or wrong dimension.
  p = {};
  p.waypoints_m = {Vec2(0.3, 1.2), TaskVec(Eigen::Vector3d(0.5, 1.2, 0.0))};
  EXPECT_FALSE(p.IsValid(&why));
  EXPECT_NE(why.find("waypoints_m[1]"), std::string::npos) << why;
  p = {};
  p.waypoints_m = {TaskVec(Eigen::Vector3d(0.3, 1.2, 0.0)), TaskVec(Eigen::Vector3d(0.5, 1.2, 0.0))};
  EXPECT_TRUE(p.IsValid(&why)) << why;
  EXPECT_TRUE(std::regex_search(input_error_of([&] { (void)Reference(p, arm); }), std::regex("waypoints_m\\[0\\].*3 coordinates.*2-D")));
  // The closed form takes no numerical-IK fields.
  p = {};
  p.q_seed_rad = {0.0, 1.0};
  EXPECT_TRUE(std::regex_search(input_error_of([&] { (void)Reference(p, arm); }), std::regex("q_seed_rad.*closed form")));
}

// ---------------------------------------------------------------------------
// NumericIk: the joint map of every robot but the 2-link planar arm
// ---------------------------------------------------------------------------

ArmParameters three_links() {
  ArmParameters a3;
  a3.link_lengths_m = {1.0, 0.5, 0.5};
  a3.masses_kg = {1.0, 1.0, 1.0};
  return a3;
}

TEST(NumericIkTest, EqualsTheClosedFormOnThePaperArm) {
  // Same robot, same points: the numerical IK (started near the branch) and
  // the closed form agree to round-off, and so do dq, ddq from J^-1.
  const PlanarArm arm;
  const NumericIk ik(RobotModel(arm), ReferenceParameters{});
  EXPECT_EQ(ik.task_rows(), 2);
  EXPECT_TRUE(ik.posture_joints().empty());
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  double worst_q = 0.0, worst_dq = 0.0, worst_ddq = 0.0;
  for (int trial = 0; trial < 300; ++trial) {
    const Vec2 p(0.6 * u(rng), 1.3 + 0.4 * u(rng));
    Vec q_cf;
    ASSERT_TRUE(Reference::inverse_kinematics(arm, p, ElbowBranch::positive, q_cf));
    Vec q = q_cf + 0.05 * Vec(Vec2(u(rng), u(rng)));  // a warm start nearby
    const double res = ik.solve(TaskVec(p), q);
    ASSERT_LE(res, NumericIk::kTolerance) << "p = " << p.transpose();
    worst_q = std::max(worst_q, (q - q_cf).cwiseAbs().maxCoeff());
    const Vec2 v(u(rng), u(rng)), a(u(rng), u(rng));
    Vec dq, ddq;
    ik.rates(q_cf, TaskVec(v), TaskVec(a), dq, ddq);
    const Eigen::Matrix2d j = arm.jacobian(q_cf);
    const Vec dq_cf = Vec(j.inverse() * v);
    const Vec ddq_cf = Vec(j.inverse() * (a - arm.jacobian_dot_times_dq(q_cf, dq_cf)));
    worst_dq = std::max(worst_dq, (dq - dq_cf).cwiseAbs().maxCoeff());
    worst_ddq = std::max(worst_ddq, (ddq - ddq_cf).cwiseAbs().maxCoeff());
  }
  EXPECT_LE(worst_q, 1e-12);
  EXPECT_LE(worst_dq, 1e-12);
  EXPECT_LE(worst_ddq, 1e-11);
}

TEST(NumericIkTest, RedundantPlanarArmFollowsThePathWithItsPostureJointHeld) {
  // A 3-link planar arm on the paper's path: one posture row, chosen
  // automatically; FK(qd) is on the path to 1e-10 m, the posture joint stays
  // at its seed, and dq, ddq are the derivatives of qd (central differences).
  ReferenceParameters rp;
  rp.waypoints_m = {Vec2(0.3, 1.2), Vec2(0.5, 1.2), Vec2(0.5, 1.5), Vec2(0.5, 1.2), Vec2(0.3, 1.2)};
  rp.q_seed_rad = {-0.3, 0.6, 1.2};
  const RobotModel robot{PlanarArm(three_links())};
  const Reference ref(rp, robot);
  ASSERT_TRUE(ref.numeric());
  const NumericIk ik(robot, rp);
  ASSERT_EQ(ik.posture_joints().size(), 1u);
  const int pj = ik.posture_joints()[0];
  double worst_p = 0.0, worst_dq = 0.0, worst_ddq = 0.0;
  const double h = 1e-5;
  for (int k = 1; k < 400; ++k) {
    const double t = k * ref.cycle_duration_s() / 400.0 + 1e-4;  // off the vertices
    const JointReference jr = ref.joint(t);
    worst_p = std::max(worst_p, (robot.tool_point(jr.q) - ref.task(t).p).norm());
    EXPECT_DOUBLE_EQ(jr.q[pj], rp.q_seed_rad[pj]);
    const JointReference a = ref.joint(t - h), b = ref.joint(t + h);
    worst_dq = std::max(worst_dq, ((b.q - a.q) / (2 * h) - jr.dq).cwiseAbs().maxCoeff());
    worst_ddq = std::max(worst_ddq, ((b.dq - a.dq) / (2 * h) - jr.ddq).cwiseAbs().maxCoeff());
  }
  EXPECT_LE(worst_p, 1e-10);
  EXPECT_LE(worst_dq, 1e-6);
  EXPECT_LE(worst_ddq, 1e-4);
}

TEST(NumericIkTest, JointReferenceDoesNotDependOnCallOrderOrThread) {
  ReferenceParameters rp;
  rp.q_seed_rad = {-0.3, 0.6, 1.2};
  const Reference ref(rp, RobotModel(PlanarArm(three_links())));
  std::vector<double> ts;
  for (int k = 0; k < 200; ++k) ts.push_back(k * 0.0417);
  std::vector<Vec> forward, backward(ts.size()), threaded(ts.size());
  for (double t : ts) forward.push_back(ref.joint(t).q);
  for (std::size_t i = ts.size(); i-- > 0;) backward[i] = ref.joint(ts[i]).q;
  std::thread th([&] {
    for (std::size_t i = 0; i < ts.size(); i += 3) threaded[i] = ref.joint(ts[i]).q;
  });
  th.join();
  for (std::size_t i = 0; i < ts.size(); ++i) {
    EXPECT_TRUE(forward[i] == backward[i]) << "t = " << ts[i];
    if (i % 3 == 0) {
      EXPECT_TRUE(forward[i] == threaded[i]) << "t = " << ts[i];
    }
  }
}

TEST(NumericIkTest, PathChecksNameTheWaypointOrLegAndTheValue) {
  const RobotModel robot{PlanarArm(three_links())};
  ReferenceParameters rp;
  rp.q_seed_rad = {-0.3, 0.6, 1.2};
  rp.waypoints_m = {Vec2(0.3, 1.2), Vec2(0.5, 1.2), Vec2(2.5, 1.0), Vec2(0.3, 1.2)};  // |(2.5, 1)| > 2 = reach
  EXPECT_TRUE(std::regex_search(input_error_of([&] { (void)Reference(rp, robot); }),
                                std::regex("waypoints_m: leg 1 at \\(.*unreachable.*residual")));
  rp.waypoints_m = {Vec2(0.3, 1.2), Vec2(0.5, 1.2)};
  rp.q_seed_rad = {0.0, 0.0};
  EXPECT_TRUE(std::regex_search(input_error_of([&] { (void)Reference(rp, robot); }), std::regex("q_seed_rad: 2 entries.*3 joints")));
  rp.q_seed_rad = {-0.3, 0.6, 1.2};
  rp.posture_joints = {3};
  EXPECT_TRUE(std::regex_search(input_error_of([&] { (void)Reference(rp, robot); }), std::regex("posture_joints\\[0\\]: 3")));
  rp.posture_joints = {0, 1};
  EXPECT_TRUE(std::regex_search(input_error_of([&] { (void)Reference(rp, robot); }), std::regex("posture_joints: 2 joints given.*1 beyond")));
  rp.posture_joints = {};
  rp.orientation_rpy_rad = {0.0, 0.0, 0.0};
  EXPECT_TRUE(std::regex_search(input_error_of([&] { (void)Reference(rp, robot); }), std::regex("orientation_rpy_rad: .*n >= 6")));
  // Through the singularity of the stretched arm: holding joint 1 at 0 and
  // joints 2, 3 aligned, the point (0, 2) of the path is reached only stretched.
  rp.orientation_rpy_rad = {};
  rp.posture_joints = {0};
  rp.q_seed_rad = {0.0, 0.3, 0.3};
  rp.waypoints_m = {Vec2(0.2, 1.9), Vec2(0.0, 2.0)};
  EXPECT_TRUE(std::regex_search(input_error_of([&] { (void)Reference(rp, robot); }), std::regex("singular configuration|unreachable")));
}

}  // namespace
}  // namespace switchtune
