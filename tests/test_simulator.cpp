// Integration tests of the simulator (SPEC sections 2-4): constraint residual,
// Lagrange multipliers, energy of the passive constrained motion, location of
// the constraint switches against an analytic crossing time, and agreement of
// the fast and the accurate integrator.
//
// The physical checks use an independent implementation of the paper's model
// (SPEC section 1, written out below from the formulas, not from the library).
#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <map>
#include <memory>
#include <string>
#include <random>
#include <tuple>
#include <vector>

#include "switchtune/core/dynamics.hpp"
#include "switchtune/core/reference.hpp"
#include "switchtune/io/scenario.hpp"
#include "switchtune/core/simulator.hpp"
#include "switchtune/io/output.hpp"
#include "test_support.hpp"

namespace {

using namespace switchtune;

// ---------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------

using switchtune_test::num;
using switchtune_test::switches_of;

std::string vec_override(const std::string& key, const Eigen::Vector2d& v) {
  return key + "=[" + num(v[0]) + ", " + num(v[1]) + "]";
}

struct SimRun {
  Scenario sc;
  SystemModel sys;
  SimulationResult res;
};

std::unique_ptr<SimRun> run_scenario(const std::vector<std::string>& overrides) {
  Scenario sc = load_default_scenario(overrides);
  SystemModel sys = build_system(sc);
  SimulationResult res = simulate(sys, sc.simulation, initial_state(sc));
  return std::make_unique<SimRun>(SimRun{std::move(sc), std::move(sys), std::move(res)});
}

/// The paper run (default scenario) with the given integrator, computed once.
const SimRun& paper_run(IntegratorKind kind) {
  static std::map<IntegratorKind, std::unique_ptr<SimRun>> cache;
  auto& slot = cache[kind];
  if (!slot)
    slot = run_scenario({std::string("simulation.integrator=") + std::string(to_string(kind))});
  return *slot;
}

// Independent model of SPEC section 1 (2-link arm, absolute angles from +y).
struct Model2 {
  double m1 = 1.0, m2 = 1.0, l1 = 1.0, l2 = 1.0, g = 9.8;

  Eigen::Vector2d fk(const Vec& q) const {
    return {l1 * std::sin(q[0]) + l2 * std::sin(q[1]), l1 * std::cos(q[0]) + l2 * std::cos(q[1])};
  }
  Eigen::Matrix2d jac(const Vec& q) const {
    Eigen::Matrix2d j;
    j << l1 * std::cos(q[0]), l2 * std::cos(q[1]), -l1 * std::sin(q[0]), -l2 * std::sin(q[1]);
    return j;
  }
  /// Jdot * dq: d/dt of J with dq fixed, applied to dq.
  Eigen::Vector2d jdot_dq(const Vec& q, const Vec& dq) const {
    return {-l1 * std::sin(q[0]) * dq[0] * dq[0] - l2 * std::sin(q[1]) * dq[1] * dq[1],
            -l1 * std::cos(q[0]) * dq[0] * dq[0] - l2 * std::cos(q[1]) * dq[1] * dq[1]};
  }
  Eigen::Matrix2d mass(const Vec& q) const {
    const double a = m2 * l1 * l2;
    Eigen::Matrix2d m;
    m << (m1 + m2) * l1 * l1, a * std::cos(q[0] - q[1]), a * std::cos(q[0] - q[1]), m2 * l2 * l2;
    return m;
  }
  Eigen::Matrix2d coriolis(const Vec& q, const Vec& dq) const {
    const double a = m2 * l1 * l2 * std::sin(q[0] - q[1]);
    Eigen::Matrix2d c;
    c << 0.0, a * dq[1], -a * dq[0], 0.0;
    return c;
  }
  Eigen::Vector2d gravity(const Vec& q) const {
    return {-(m1 + m2) * l1 * g * std::sin(q[0]), -m2 * l2 * g * std::sin(q[1])};
  }
  double kinetic(const Vec& q, const Vec& dq) const {
    const Eigen::Vector2d v = dq.head<2>();
    return 0.5 * v.dot(mass(q) * v);
  }
};

// The paper's L-shaped guide, with the library's sign convention (normal =
// tangent rotated by +90 deg, guide.hpp): segment 1 runs +x along y = 1.2,
// normal (0, 1), phi1 = y - 1.2; segment 2 runs +y along x = 0.5, normal
// (-1, 0), phi2 = -(x - 0.5).
struct Row {
  Eigen::Vector2d n;
  double phi;
};
std::vector<Row> active_rows(double sigma, const Eigen::Vector2d& p) {
  const Row r1{{0.0, 1.0}, p.y() - 1.2};
  const Row r2{{-1.0, 0.0}, -(p.x() - 0.5)};
  if (sigma == 1.0) return {r1};
  if (sigma == 2.0) return {r2};
  if (sigma == 1.5) return {r1, r2};
  ADD_FAILURE() << "unexpected sigma " << sigma;
  return {};
}

// ---------------------------------------------------------------------------
// 1. Constraint residual and switch events along the paper run
// ---------------------------------------------------------------------------

TEST(SimulationTest, PaperRunKeepsConstraintResidualBelow1e8AndSwitches) {
  const SimRun& run = paper_run(IntegratorKind::accurate);
  ASSERT_TRUE(run.res.ok()) << run.res.message;
  const Trace& tr = run.res.trace;
  ASSERT_EQ(tr.n, 2);
  ASSERT_EQ(tr.samples.size(), static_cast<std::size_t>(std::lround(8.3333 * 1000.0)) + 1);

  const Model2 model;
  double phi_max = 0.0, phi_max_indep = 0.0;
  for (const Sample& s : tr.samples) {
    // Independent residual: forward kinematics of the sample's q against the active rows.
    double indep = 0.0;
    for (const Row& r : active_rows(s.sigma, model.fk(s.q))) indep = std::max(indep, std::abs(r.phi));
    phi_max = std::max(phi_max, s.phi);
    phi_max_indep = std::max(phi_max_indep, indep);
    ASSERT_LE(indep, 1e-8) << "constraint residual at t = " << s.t << " s, sigma = " << s.sigma;
    ASSERT_LE(s.phi, 1e-8) << "recorded residual at t = " << s.t << " s";
    ASSERT_NEAR(s.phi, indep, 1e-12) << "recorded phi disagrees with forward kinematics at t = " << s.t;
  }
  std::cout << "[ measured ] paper run: max |phi| = " << phi_max << " m (independent FK: " << phi_max_indep << " m)\n";
  ::testing::Test::RecordProperty("phi_max_m", num(phi_max));

  // Events: time-ordered, with the expected counts.
  for (std::size_t i = 1; i < tr.events.size(); ++i)
    EXPECT_LE(tr.events[i - 1].t, tr.events[i].t) << "events " << i - 1 << " and " << i << " out of order";
  const auto sw = switches_of(tr);
  int n12 = 0, n21 = 0, nref = 0;
  for (const Event& e : tr.events) {
    if (e.kind == EventKind::reference) ++nref;
    if (e.kind == EventKind::constraint_switch && e.from == 1.0 && e.to == 2.0) ++n12;
    if (e.kind == EventKind::constraint_switch && e.from == 2.0 && e.to == 1.0) ++n21;
  }
  std::cout << "[ measured ] paper run: " << sw.size() << " constraint switches (" << n12 << " x 1->2, " << n21
            << " x 2->1), " << nref << " reference events\n";
  EXPECT_GE(n12, 1);
  EXPECT_GE(n21, 1);
  EXPECT_EQ(sw.size(), 4u);
  // Vertices at 0.8333, 2.0833, 3.3333, 4.1667, 5.0, 6.25, 7.5 s (the next one, 8.33333 s, is after the end).
  EXPECT_EQ(nref, 7);

  // A switch happens at the corner (0.5, 1.2): the guard is the arc coordinate.
  for (const Event* e : sw) {
    const Eigen::Vector2d p = model.fk(e->q);
    EXPECT_NEAR(p.x(), 0.5, 1e-8) << "switch at t = " << e->t;
    EXPECT_NEAR(p.y(), 1.2, 1e-8) << "switch at t = " << e->t;
  }
  // Sigma of every sample is the mode the last switch left it in.
  double sigma = 1.0;
  std::size_t next = 0;
  for (const Sample& s : tr.samples) {
    while (next < sw.size() && sw[next]->t <= s.t) sigma = sw[next++]->to;
    ASSERT_EQ(s.sigma, sigma) << "sample at t = " << s.t;
  }
}

// ---------------------------------------------------------------------------
// 2. Lagrange multipliers: recompute the constrained dynamics independently
// ---------------------------------------------------------------------------

TEST(SimulationTest, LambdaSatisfiesConstrainedDynamicsAlongPaperRun) {
  const SimRun& run = paper_run(IntegratorKind::accurate);
  ASSERT_TRUE(run.res.ok()) << run.res.message;
  const Model2 model;
  const double wb = run.sc.environment.baumgarte_rate_per_s;
  std::size_t checked = 0, in_segment2 = 0;
  double worst_lambda = 0.0, worst_residual = 0.0;
  for (const Sample& s : run.res.trace.samples) {
    const Eigen::Vector2d p = model.fk(s.q);
    const std::vector<Row> rows = active_rows(s.sigma, p);
    const int m = static_cast<int>(rows.size());
    const Eigen::Matrix2d M = model.mass(s.q), C = model.coriolis(s.q, s.dq), J = model.jac(s.q);
    const Eigen::Vector2d G = model.gravity(s.q), dq = s.dq.head<2>(), tau = s.tau.head<2>();
    const Eigen::Vector2d jdq = model.jdot_dq(s.q, s.dq);
    // [M -A'; A 0] [ddq; lambda] = [tau - C dq - G; -n.Jdot dq - 2 wb A dq - wb^2 phi]
    Eigen::MatrixXd K = Eigen::MatrixXd::Zero(2 + m, 2 + m);
    Eigen::VectorXd b(2 + m);
    Eigen::MatrixXd A(m, 2);
    for (int r = 0; r < m; ++r) A.row(r) = rows[r].n.transpose() * J;
    K.topLeftCorner(2, 2) = M;
    K.topRightCorner(2, m) = -A.transpose();
    K.bottomLeftCorner(m, 2) = A;
    b.head(2) = tau - C * dq - G;
    for (int r = 0; r < m; ++r)
      b[2 + r] = -rows[r].n.dot(jdq) - 2.0 * wb * (A.row(r) * dq)(0) - wb * wb * rows[r].phi;
    const Eigen::VectorXd x = K.fullPivLu().solve(b);

    // The recorded multipliers and constraint torque against the independent solution.
    const double scale = 1.0 + tau.cwiseAbs().maxCoeff() + G.cwiseAbs().maxCoeff();
    for (int r = 0; r < m; ++r) {
      worst_lambda = std::max(worst_lambda, std::abs(s.lambda[r] - x[2 + r]));
      ASSERT_NEAR(s.lambda[r], x[2 + r], 1e-9 * scale) << "lambda[" << r << "] at t = " << s.t << ", sigma " << s.sigma;
    }
    if (m == 1) {
      EXPECT_EQ(s.lambda[1], 0.0) << "inactive multiplier at t = " << s.t;
    }
    const Eigen::VectorXd lam = Eigen::Map<const Eigen::VectorXd>(s.lambda, m);
    const Eigen::Vector2d f = A.transpose() * lam;
    ASSERT_NEAR((s.f.head<2>() - f).cwiseAbs().maxCoeff(), 0.0, 1e-9 * scale) << "f at t = " << s.t;

    // The library's own constrained dynamics at this state: the equation of motion holds.
    const Mode mode{s.sigma == 2.0 ? 1 : 0, s.sigma == 1.5};
    const ConstrainedAcceleration ca = constrained_dynamics(run.sys.plant, run.sys.guide, mode, s.q, s.dq, s.tau);
    const Eigen::Vector2d residual = M * ca.ddq.head<2>() + C * dq + G - tau - A.transpose() * lam;
    worst_residual = std::max(worst_residual, residual.cwiseAbs().maxCoeff());
    ASSERT_LE(residual.cwiseAbs().maxCoeff(), 1e-9 * scale) << "M ddq + C dq + G - tau - A'lambda at t = " << s.t;
    ASSERT_NEAR((ca.ddq.head<2>() - x.head(2)).cwiseAbs().maxCoeff(), 0.0, 1e-8 * scale) << "ddq at t = " << s.t;
    ++checked;
    if (s.sigma == 2.0) ++in_segment2;
  }
  std::cout << "[ measured ] lambda: worst |lambda - independent| = " << worst_lambda
            << " N, worst equation-of-motion residual = " << worst_residual << " N m over " << checked << " samples ("
            << in_segment2 << " on segment 2)\n";
  EXPECT_GT(in_segment2, 100u) << "the run must also exercise segment 2";
}

// ---------------------------------------------------------------------------
// 3. Passive motion along segment 1 without gravity conserves kinetic energy
// ---------------------------------------------------------------------------

TEST(SimulationTest, PassiveMotionAlongOneConstraintConservesEnergy) {
  const Model2 model{1.0, 1.0, 1.0, 1.0, 0.0};
  const PlanarArm arm;  // the paper's arm (only for the IK)
  Vec q0;
  ASSERT_TRUE(Reference::inverse_kinematics(arm, Vec2(0.1, 1.2), ElbowBranch::positive, q0));
  const double v = 0.3;  // tip speed along +x [m/s]
  const Eigen::Vector2d dq0 = model.jac(q0).inverse() * Eigen::Vector2d(v, 0.0);
  const double duration = 0.5;
  auto run = run_scenario({"controller.type=none", "robot.gravity_m_per_s2=0", "simulation.duration_s=" + num(duration),
                           "simulation.rtol=1e-10", "simulation.atol=1e-12", vec_override("initial.q_rad", q0),
                           vec_override("initial.dq_rad_per_s", dq0), "initial.sigma=1"});
  ASSERT_TRUE(run->res.ok()) << run->res.message;
  const Trace& tr = run->res.trace;
  ASSERT_TRUE(switches_of(tr).empty()) << "the run must stay on segment 1 (shorten it)";
  ASSERT_GE(tr.samples.size(), 2u);

  const Vec dq0v = dq0;
  const double e0 = model.kinetic(q0, dq0v);
  ASSERT_GT(e0, 0.0);
  // Tolerance: the guide is ideal (lambda does no work when A dq = 0) and
  // there is no gravity or torque, so the only energy error is the
  // integrator's. CVODE is restarted at every control sample (500 here) and
  // each restart contributes a local error of order rtol = 1e-10 relative; if
  // these add up coherently (they do: the low-order steps after a restart are
  // dissipative) the drift is ~500 x 1e-10 = 5e-8. 1e-7 allows a factor 2;
  // with rtol = 1e-8 the drift is ~100 times larger and the check fails.
  const double rel_tol = 1e-7;
  double worst = 0.0, y_dev = 0.0;
  for (const Sample& s : tr.samples) {
    ASSERT_EQ(s.sigma, 1.0);
    ASSERT_EQ(s.tau.cwiseAbs().maxCoeff(), 0.0) << "controller none must give tau = 0";
    const double e = model.kinetic(s.q, s.dq);
    EXPECT_NEAR(run->sys.plant.kinetic_energy(s.q, s.dq), e, 1e-14 * (1.0 + e));
    worst = std::max(worst, std::abs(e - e0) / e0);
    ASSERT_LE(std::abs(e - e0), rel_tol * e0) << "kinetic energy drift at t = " << s.t << " s";
    // Same residual bound as the paper run (requirement: |phi| <= 1e-8 m).
    y_dev = std::max(y_dev, std::abs(model.fk(s.q).y() - 1.2));
    ASSERT_NEAR(model.fk(s.q).y(), 1.2, 1e-8) << "left the line y = 1.2 at t = " << s.t;
  }
  // The motion is not trivial: the tip moved along the line.
  const double x_end = model.fk(tr.samples.back().q).x();
  EXPECT_GT(std::abs(x_end - 0.1), 0.05);
  EXPECT_LT(x_end, 0.5);
  std::cout << "[ measured ] passive motion on segment 1: E0 = " << e0 << " J, worst relative drift = " << worst
            << ", max |y - 1.2| = " << y_dev << " m, tip x from 0.1 to " << x_end << " m\n";
  ::testing::Test::RecordProperty("energy_rel_drift", num(worst));
}

// ---------------------------------------------------------------------------
// 4. Switch time against the analytic crossing of a free point mass
// ---------------------------------------------------------------------------

struct PointMassCase {
  double x0 = 0.1, v = 0.3;
  double t_star() const { return (0.5 - x0) / v; }
};

std::unique_ptr<SimRun> point_mass_run(const PointMassCase& pc, IntegratorKind kind, double duration,
                                    const std::vector<std::string>& extra = {}) {
  // masses [0, 1]: M = m2 J'J, the tip is a free point mass; gravity 0, tau = 0.
  const PlanarArm arm;
  Vec q0;
  if (!Reference::inverse_kinematics(arm, Vec2(pc.x0, 1.2), ElbowBranch::positive, q0)) return nullptr;
  const Model2 model{0.0, 1.0, 1.0, 1.0, 0.0};
  const Eigen::Vector2d dq0 = model.jac(q0).inverse() * Eigen::Vector2d(pc.v, 0.0);
  std::vector<std::string> ov{"robot.masses_kg=[0, 1]",
                              "robot.gravity_m_per_s2=0",
                              "controller.type=none",
                              "simulation.duration_s=" + num(duration),
                              std::string("simulation.integrator=") + std::string(to_string(kind)),
                              vec_override("initial.q_rad", q0),
                              vec_override("initial.dq_rad_per_s", dq0),
                              "initial.sigma=1"};
  ov.insert(ov.end(), extra.begin(), extra.end());
  return run_scenario(ov);
}

TEST(SimulationTest, SwitchTimeMatchesAnalyticCrossingOfFreePointMass) {
  const PointMassCase pc{0.1, 0.3};  // t* = 4/3 s, not on a sample instant
  const double t_star = pc.t_star();
  const Model2 model{0.0, 1.0, 1.0, 1.0, 0.0};
  for (IntegratorKind kind : {IntegratorKind::accurate, IntegratorKind::fast}) {
    SCOPED_TRACE(std::string(to_string(kind)));
    const double tol = kind == IntegratorKind::accurate ? 1e-9 : 1e-6;
    auto run = point_mass_run(pc, kind, t_star + 0.2);
    ASSERT_TRUE(run);
    ASSERT_TRUE(run->res.ok()) << run->res.message;
    const auto sw = switches_of(run->res.trace);
    ASSERT_GE(sw.size(), 1u);
    const Event& e = *sw.front();
    const Eigen::Vector2d v_minus = model.jac(e.q) * e.dq_minus.head<2>();
    const Eigen::Vector2d v_plus = model.jac(e.q) * e.dq_plus.head<2>();
    std::cout << "[ measured ] " << to_string(kind) << ": first switch " << e.from << " -> " << e.to << " at t = "
              << num(e.t) << " s, t* = " << num(t_star) << " s, |dt| = " << std::abs(e.t - t_star)
              << " s; tip velocity before (" << v_minus.x() << ", " << v_minus.y() << "), after (" << v_plus.x() << ", "
              << v_plus.y() << ") m/s; " << sw.size() << " switches in total\n";
    ::testing::Test::RecordProperty(std::string("switch_time_error_") + std::string(to_string(kind)),
                                    num(std::abs(e.t - t_star)));
    EXPECT_EQ(e.from, 1.0);
    EXPECT_NEAR(e.t, t_star, tol);
    // Before the impact the tip moves at constant speed v along the line y = 1.2 ...
    EXPECT_NEAR(v_minus.x(), pc.v, kind == IntegratorKind::accurate ? 1e-8 : 1e-6);
    EXPECT_NEAR(v_minus.y(), 0.0, 1e-8);
    // ... and the plastic impact on x = 0.5 removes the x-velocity. A point
    // mass then has (up to drift) no velocity left, so it is held at the
    // corner: the corner mode (sigma 1.5, both rows act in the impact, the
    // tip stops). Pinned: an outward speed of round-off size (< 1e-9 of the
    // approach speed) does not count as leaving along segment 2.
    EXPECT_NEAR(v_plus.x(), 0.0, 1e-12);
    EXPECT_EQ(e.to, 1.5);
    EXPECT_NEAR(v_plus.y(), 0.0, 1e-12);
    // The tip stays at rest at the corner until the end.
    for (const Sample& s : run->res.trace.samples) {
      if (s.t <= e.t) continue;
      const Eigen::Vector2d p = model.fk(s.q);
      ASSERT_NEAR(p.x(), 0.5, 1e-8) << "t = " << s.t;
      ASSERT_NEAR(p.y(), 1.2, 1e-8) << "t = " << s.t;
    }
  }
}

TEST(SimulationTest, SwitchTimeIsExactWithHighOrderIntegration) {
  // Separates event location from integration error: with an order-8 ERK
  // (global error ~1e-15 for this smooth motion at h = 1 ms) the root finder
  // must put the switch where the analytic crossing is, to round-off
  // (SUNDIALS' root tolerance is ~100 u (|t| + |h|), u = 2.2e-16).
  const PointMassCase pc{0.1, 0.3};
  auto run = point_mass_run(pc, IntegratorKind::fast, pc.t_star() + 0.05, {"simulation.fast_order=8"});
  ASSERT_TRUE(run);
  ASSERT_TRUE(run->res.ok()) << run->res.message;
  const auto sw = switches_of(run->res.trace);
  ASSERT_GE(sw.size(), 1u);
  std::cout << "[ measured ] fast, order 8: |t_switch - t*| = " << std::abs(sw.front()->t - pc.t_star()) << " s\n";
  EXPECT_EQ(sw.front()->from, 1.0);
  EXPECT_NEAR(sw.front()->t, pc.t_star(), 1e-12);
}

TEST(SimulationTest, SwitchOntoSlantedSegmentKeepsTangentialVelocity) {
  // Second segment at 45 deg: after the plastic impact the point mass keeps
  // the component of its velocity along the new segment, (v.t) t = (v/2, v/2),
  // and slides on at constant speed: a genuine 1 -> 2 switch with an analytic
  // post-impact state. Integrated with an order-8 ERK so that integration
  // error (~1e-15) does not mask the impact map and the mode logic.
  const PointMassCase pc{0.2, 0.25};  // t* = 1.2 s
  const double t_star = pc.t_star(), t_after = 0.15;
  const Model2 model{0.0, 1.0, 1.0, 1.0, 0.0};
  auto run = point_mass_run(pc, IntegratorKind::fast, t_star + t_after,
                            {"environment.vertices_m=[[0, 1.2], [0.5, 1.2], [0.8, 1.5]]", "simulation.fast_order=8"});
  ASSERT_TRUE(run);
  ASSERT_TRUE(run->res.ok()) << run->res.message;
  const auto sw = switches_of(run->res.trace);
  ASSERT_EQ(sw.size(), 1u);
  const Event& e = *sw.front();
  EXPECT_EQ(e.from, 1.0);
  EXPECT_EQ(e.to, 2.0);
  EXPECT_NEAR(e.t, t_star, 1e-12);
  // Impact map, exactly: the tip keeps (v_minus . t) t with t the new tangent.
  const Eigen::Vector2d tangent = Eigen::Vector2d(1.0, 1.0).normalized();
  const Eigen::Vector2d v_minus = model.jac(e.q) * e.dq_minus.head<2>();
  const Eigen::Vector2d v_plus = model.jac(e.q) * e.dq_plus.head<2>();
  const Eigen::Vector2d expected_plus = v_minus.dot(tangent) * tangent;
  EXPECT_NEAR(v_plus.x(), expected_plus.x(), 1e-12);
  EXPECT_NEAR(v_plus.y(), expected_plus.y(), 1e-12);
  EXPECT_NEAR(v_plus.x(), pc.v / 2.0, 1e-10);
  EXPECT_NEAR(v_plus.y(), pc.v / 2.0, 1e-10);
  // Then constant-speed sliding along the slanted segment.
  const Sample& last = run->res.trace.samples.back();
  EXPECT_EQ(last.sigma, 2.0);
  const Eigen::Vector2d expected = Eigen::Vector2d(0.5, 1.2) + (pc.v / 2.0) * (last.t - t_star) * Eigen::Vector2d(1, 1);
  const Eigen::Vector2d p = model.fk(last.q);
  EXPECT_NEAR(p.x(), expected.x(), 1e-10);
  EXPECT_NEAR(p.y(), expected.y(), 1e-10);
}

TEST(SimulationTest, PointMassAtRestInCornerDoesNotChatter) {
  // After the plastic impact into the corner the point mass is at rest and no
  // force acts (tau = 0, no gravity): the constraint force of either row is
  // zero up to round-off. SPEC section 2: the end effector is held in the
  // corner "until the constrained force pulls it out along one of them"; a
  // round-off-level force must not make it leave and re-enter over and over.
  // Allow the first switch and at most one more (leaving the corner once).
  // Run at a 100 Hz control rate (valid input; the paper's rate gives fewer
  // restarts of the noise but the same guard).
  const PointMassCase pc{0.1, 0.3};
  auto run = point_mass_run(pc, IntegratorKind::accurate, pc.t_star() + 0.1, {"simulation.control_rate_hz=100"});
  ASSERT_TRUE(run);
  ASSERT_TRUE(run->res.ok()) << run->res.message;
  const auto sw = switches_of(run->res.trace);
  std::cout << "[ measured ] point mass at rest in the corner (100 Hz): " << sw.size() << " switches:";
  for (std::size_t i = 0; i < std::min<std::size_t>(sw.size(), 6); ++i)
    std::cout << " " << sw[i]->from << "->" << sw[i]->to << "@" << num(sw[i]->t);
  std::cout << (sw.size() > 6 ? " ...\n" : "\n");
  ASSERT_GE(sw.size(), 1u);
  EXPECT_LE(sw.size(), 2u) << "spurious corner switches driven by round-off-level constraint forces";
}

// ---------------------------------------------------------------------------
// 5. Fast vs accurate integrator on the paper scenario
// ---------------------------------------------------------------------------

TEST(SimulationTest, FastModeAgreesWithAccurateModeOnPaperRun) {
  const SimRun& acc = paper_run(IntegratorKind::accurate);
  const SimRun& fast = paper_run(IntegratorKind::fast);
  ASSERT_TRUE(acc.res.ok()) << acc.res.message;
  ASSERT_TRUE(fast.res.ok()) << fast.res.message;
  const auto& sa = acc.res.trace.samples;
  const auto& sf = fast.res.trace.samples;
  ASSERT_EQ(sa.size(), sf.size());
  double dq_max = 0.0, t_at = 0.0;
  for (std::size_t k = 0; k < sa.size(); ++k) {
    ASSERT_EQ(sa[k].t, sf[k].t);
    const double d = (sa[k].q - sf[k].q).cwiseAbs().maxCoeff();
    if (d > dq_max) dq_max = d, t_at = sa[k].t;
  }
  const auto swa = switches_of(acc.res.trace), swf = switches_of(fast.res.trace);
  ASSERT_EQ(swa.size(), swf.size()) << "the two modes see different switching sequences";
  double dt_max = 0.0;
  for (std::size_t i = 0; i < swa.size(); ++i) {
    EXPECT_EQ(swa[i]->from, swf[i]->from);
    EXPECT_EQ(swa[i]->to, swf[i]->to);
    dt_max = std::max(dt_max, std::abs(swa[i]->t - swf[i]->t));
  }
  std::cout << "[ measured ] fast vs accurate (paper run): max |dq| = " << dq_max << " rad (at t = " << t_at
            << " s), max |dt_switch| = " << dt_max << " s over " << swa.size() << " switches; steps "
            << acc.res.stats.steps << " vs " << fast.res.stats.steps << ", wall " << acc.res.stats.wall_time_s << " vs "
            << fast.res.stats.wall_time_s << " s\n";
  ::testing::Test::RecordProperty("fast_vs_accurate_max_dq_rad", num(dq_max));
  ::testing::Test::RecordProperty("fast_vs_accurate_max_dt_switch_s", num(dt_max));
  // The issue's aim.
  EXPECT_LE(dq_max, 1e-6);
  EXPECT_LE(dt_max, 1e-6);
}

// ---------------------------------------------------------------------------
// Numerical failures are reported, not hidden
// ---------------------------------------------------------------------------

TEST(SimulationTest, StalledIntegratorIsNotReportedAsSuccess) {
  // kd = 1e9 (the largest gain a scenario accepts; 1e300 was used before the
  // ranges of issue 10) gives accelerations that CVODE cannot follow within its
  // step limit. A run that cannot advance the state must end with a failure
  // status (exit code 3 in the CLI), never "ok" with a frozen plant.
  auto run = run_scenario({"controller.kd=1e9", "simulation.duration_s=0.005"});
  const auto& s = run->res.trace.samples;
  ASSERT_FALSE(s.empty());
  ASSERT_TRUE(std::isfinite(s.front().tau.cwiseAbs().maxCoeff()));
  const bool frozen = s.size() > 1 && s.back().q == s.front().q && s.back().dq == s.front().dq;
  std::cout << "[ measured ] kd = 1e9: status " << to_string(run->res.status) << ", " << s.size() << " samples, "
            << run->res.stats.steps << " steps, state " << (frozen ? "never advanced" : "advanced") << "\n";
  EXPECT_FALSE(run->res.ok()) << "status ok although |tau| = " << s.front().tau.cwiseAbs().maxCoeff()
                              << " N m and the state " << (frozen ? "never advanced (CVODE step h = 0)" : "advanced");
}

// ---------------------------------------------------------------------------
// Determinism of the library (the CLI test compares files)
// ---------------------------------------------------------------------------

TEST(SimulationTest, RepeatedRunIsBitIdentical) {
  auto a = run_scenario({"simulation.duration_s=1.5"});
  auto b = run_scenario({"simulation.duration_s=1.5"});
  ASSERT_TRUE(a->res.ok() && b->res.ok());
  ASSERT_EQ(a->res.trace.samples.size(), b->res.trace.samples.size());
  for (std::size_t k = 0; k < a->res.trace.samples.size(); ++k) {
    ASSERT_EQ(a->res.trace.samples[k].q, b->res.trace.samples[k].q);
    ASSERT_EQ(a->res.trace.samples[k].tau, b->res.trace.samples[k].tau);
  }
  ASSERT_EQ(a->res.trace.events.size(), b->res.trace.events.size());
  for (std::size_t i = 0; i < a->res.trace.events.size(); ++i) EXPECT_EQ(a->res.trace.events[i].t, b->res.trace.events[i].t);
}

}  // namespace

namespace {

// Review regressions: events that fall on (or a few ULP off) a sample instant,
// and the B-hat an event records.
TEST(SimulationTest, VertexOnASampleInstantIsNotAFailure) {
  // At 0.3 m/s the vertex after one cycle lands at 5.000000000000001 s, a few
  // ULP after the sample at 5 s: it is that sample's instant.
  auto run = run_scenario({"reference.speed_m_per_s=0.3"});
  ASSERT_TRUE(run->res.ok()) << run->res.message;
  bool at_five = false;
  for (const Event& e : run->res.trace.events)
    if (e.kind == EventKind::reference && std::abs(e.t - 5.0) < 1e-6) at_five = (e.t == 5.0);
  EXPECT_TRUE(at_five) << "the vertex near t = 5 s is snapped onto the sample instant";
}

TEST(SimulationTest, EventsRecordTheBhatHeldOverTheirInterval) {
  // MB large, a thin boundary layer and coarse encoders (a noisy measured
  // s_eps) so that Bhat is still adapting over the event intervals (with the
  // paper's setup s_eps = 0 there and the check could not fail).
  auto runp = run_scenario({"controller.mb=[50,50]", "controller.epsilon=0.0001", "sensors.encoder_bits=16",
                            "sensors.velocity=difference", "simulation.duration_s=4"});
  const SimRun& run = *runp;
  ASSERT_TRUE(run.res.ok()) << run.res.message;
  const auto& smp = run.res.trace.samples;
  int checked = 0, adapting = 0;
  for (const Event& e : run.res.trace.events) {
    // The sample row k with t_k <= t_event < t_k+1 holds Bhat_k over the interval.
    auto it = std::upper_bound(smp.begin(), smp.end(), e.t, [](double t, const Sample& s) { return t < s.t; });
    ASSERT_NE(it, smp.begin());
    const Sample& row = *std::prev(it);
    if (row.t == e.t) continue;  // an event at a sample instant belongs to the interval before it
    EXPECT_EQ(e.bhat, row.bhat) << "event at t = " << e.t;
    adapting += (it != smp.end() && it->bhat != row.bhat);
    ++checked;
  }
  EXPECT_GE(checked, 4);
  EXPECT_GE(adapting, 1) << "no event where Bhat changes over its interval: the check would be vacuous";
}

}  // namespace

namespace {

using namespace switchtune;
using namespace switchtune_test;

// ---------------------------------------------------------------------------
// A corner entered during the flow is left at the entry instant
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
// The sampled-reference cache of SimulationWorkspace
// ---------------------------------------------------------------------------

void ExpectSameRun(const SimulationResult& fresh, const SimulationResult& reused, const std::string& what) {
  ASSERT_TRUE(fresh.ok()) << what << ": " << fresh.message;
  ASSERT_TRUE(reused.ok()) << what << ": " << reused.message;
  ASSERT_EQ(fresh.trace.samples.size(), reused.trace.samples.size()) << what;
  for (std::size_t k = 0; k < fresh.trace.samples.size(); ++k) {
    const Sample& a = fresh.trace.samples[k];
    const Sample& b = reused.trace.samples[k];
    ASSERT_EQ(a.qd, b.qd) << what << ", k = " << k;
    ASSERT_EQ(a.dqd, b.dqd) << what << ", k = " << k;
    ASSERT_EQ(a.ddqd, b.ddqd) << what << ", k = " << k;
    ASSERT_EQ(a.pd, b.pd) << what << ", k = " << k;
    ASSERT_EQ(a.tau, b.tau) << what << ", k = " << k;
    ASSERT_EQ(a.q, b.q) << what << ", k = " << k;
  }
  ASSERT_EQ(fresh.trace.events.size(), reused.trace.events.size()) << what;
}

struct Variant {
  std::string name;
  std::vector<std::string> overrides;
};

TEST(FastPathTest, AReusedWorkspaceFollowsEveryPathRateAndLength) {
  // Each variant changes one thing joint() or the sample grid depends on; one
  // workspace runs them in turn (and again), each must equal a fresh run.
  const std::vector<Variant> variants = {
      {"paper", {}},
      {"offset 0.4 ms", {"reference.time_offset_s=0.0004"}},
      {"offset 0.7 ms", {"reference.time_offset_s=0.0007"}},
      {"slower", {"reference.speed_m_per_s=0.2"}},
      {"500 Hz", {"simulation.control_rate_hz=500"}},
      {"shorter", {"simulation.duration_s=2.5"}},
      {"smoothed", {"reference.kind=smoothed"}},
  };
  std::vector<SimulationResult> fresh;
  std::vector<SystemModel> systems;
  std::vector<Scenario> scenarios;
  for (const Variant& v : variants) {
    std::vector<std::string> o = {"simulation.integrator=fast", "simulation.duration_s=4.1667"};
    o.insert(o.end(), v.overrides.begin(), v.overrides.end());
    scenarios.push_back(load_default_scenario(o));
  }
  for (const Scenario& sc : scenarios) systems.push_back(build_system(sc));
  for (std::size_t i = 0; i < variants.size(); ++i) {
    SimulationWorkspace uncached;  // the baseline computes the reference at every sample
    uncached.set_reference_cache_capacity(0);
    fresh.push_back(simulate(systems[i], scenarios[i].simulation, initial_state(scenarios[i]), uncached, nullptr, true));
  }
  SimulationWorkspace ws;
  for (int pass = 0; pass < 2; ++pass)
    for (std::size_t i = 0; i < variants.size(); ++i) {
      const SimulationResult r = simulate(systems[i], scenarios[i].simulation, initial_state(scenarios[i]), ws, nullptr, true);
      ExpectSameRun(fresh[i], r, variants[i].name + ", pass " + std::to_string(pass));
    }
  // The variants really differ (else the test could not catch a cache that ignores them).
  for (std::size_t i = 1; i < variants.size(); ++i)
    EXPECT_TRUE(fresh[0].trace.samples.size() != fresh[i].trace.samples.size() ||
                fresh[0].trace.samples[100].qd != fresh[i].trace.samples[100].qd)
        << variants[i].name;
}

TEST(FastPathTest, TheReferenceCacheKeyHoldsEveryInputOfTheJointReference) {
  // References that differ in one input each of Reference::joint() (path kind,
  // waypoints, speed, acceleration bound, elbow, time offset, link lengths):
  // one workspace serves them in turn, and every entry of every sample equals
  // the reference's own joint() (a key that left one out would serve another's).
  ArmParameters longer;
  longer.link_lengths_m = {1.05, 0.95};
  const PlanarArm arm0, arm1(longer);
  std::vector<ReferenceParameters> ps(8);
  ps[1].kind = ReferenceKind::smoothed;
  ps[2].waypoints_m[2] = Vec2(0.5, 1.45);
  ps[3].speed_m_per_s = 0.2;
  ps[4] = ps[1], ps[4].max_accel_m_per_s2 = 1.2;
  ps[5].elbow = ElbowBranch::negative;
  ps[6].time_offset_s = 0.0004;
  std::vector<Reference> refs;
  for (std::size_t i = 0; i < ps.size(); ++i) refs.emplace_back(ps[i], i == 7 ? arm1 : arm0);
  SimulationWorkspace ws;
  const double rate = 1000.0;
  const long last = 4167;
  for (int pass = 0; pass < 2; ++pass)
    for (std::size_t i = 0; i < refs.size(); ++i) {
      const SampledReference* c = ws.sampled_reference(refs[i], rate, last);
      ASSERT_NE(c, nullptr);
      ASSERT_EQ(c->size(), static_cast<std::size_t>(last + 1));
      for (long k = 0; k <= last; ++k) {
        const JointReference d = refs[i].joint(static_cast<double>(k) / rate);
        const JointReference e = c->at(static_cast<std::size_t>(k));
        ASSERT_TRUE(e.q == d.q && e.dq == d.dq && e.ddq == d.ddq && e.p == d.p && e.leg == d.leg)
            << "reference " << i << ", pass " << pass << ", k = " << k;
      }
    }
  for (std::size_t i = 1; i < refs.size(); ++i) EXPECT_FALSE(refs[i].same_joint_path(refs[0])) << i;
  EXPECT_TRUE(Reference(ps[0], arm0).same_joint_path(refs[0]));
}

TEST(FastPathTest, TheReferenceCacheStaysBoundedAndALongerRunIsNotCached) {
  // A cache of 10000 samples: three one-cycle runs (4168 samples each) of
  // different phases fill more than it holds, so the oldest is dropped and
  // computed again when it comes back; a two-cycle run (8334 samples) joins
  // only after dropping the others, a 2.5-cycle run (10418) is not cached at
  // all. Every run equals a fresh one.
  EXPECT_EQ(SimulationWorkspace().reference_cache_capacity(), SimulationWorkspace::kReferenceCacheSamples);
  SimulationWorkspace ws;
  ws.set_reference_cache_capacity(10000);
  auto run = [&](const std::vector<std::string>& o, const std::string& what) {
    std::vector<std::string> all = {"simulation.integrator=fast"};
    all.insert(all.end(), o.begin(), o.end());
    const Scenario sc = load_default_scenario(all);
    const SystemModel sys = build_system(sc);
    ExpectSameRun(simulate(sys, sc.simulation, initial_state(sc)),
                  simulate(sys, sc.simulation, initial_state(sc), ws, nullptr, true), what);
    EXPECT_LE(ws.reference_cache_size(), 10000) << what;
    return ws.sampled_reference(sys.reference, sc.simulation.control_rate_hz, sc.simulation.last_sample());
  };
  for (const char* off : {"0", "0.0003", "0.0006", "0"}) {
    const SampledReference* c =
        run({"simulation.duration_s=4.1667", std::string("reference.time_offset_s=") + off}, std::string("offset ") + off);
    ASSERT_NE(c, nullptr) << off;
    EXPECT_EQ(c->size(), 4168u);
  }
  const SampledReference* two = run({"simulation.duration_s=8.3333"}, "two cycles");
  ASSERT_NE(two, nullptr);
  EXPECT_EQ(two->size(), 8334u);
  EXPECT_EQ(ws.reference_cache_size(), 8334) << "the one-cycle entries were dropped for it";
  EXPECT_EQ(run({"simulation.duration_s=10.417"}, "2.5 cycles"), nullptr) << "10418 samples are more than the cache holds";
  // What the cache holds is the reference itself.
  const Scenario sc = load_default_scenario({"simulation.duration_s=8.3333"});
  const SystemModel sys = build_system(sc);
  const SampledReference* cached = ws.sampled_reference(sys.reference, 1000.0, 8333);
  ASSERT_EQ(cached, two) << "the two-cycle entry is still there";
  for (long k : {0L, 1L, 4167L, 5000L, 8333L}) {
    const JointReference direct = sys.reference.joint(static_cast<double>(k) / 1000.0);
    EXPECT_EQ(cached->at(k).q, direct.q) << "k = " << k;
    EXPECT_EQ(cached->at(k).dq, direct.dq) << "k = " << k;
    EXPECT_EQ(cached->at(k).ddq, direct.ddq) << "k = " << k;
  }
  ws.set_reference_cache_capacity(0);
  EXPECT_EQ(ws.sampled_reference(sys.reference, 1000.0, 8333), nullptr) << "capacity 0: no cache";
}

// ---------------------------------------------------------------------------
// Samples built in place: what a sink sees without a trace is what the trace records
// ---------------------------------------------------------------------------

class CopySink final : public SampleSink {
 public:
  void on_sample(const Sample& s) override { samples.push_back(s); }
  void on_event(const Event&) override {}
  std::vector<Sample> samples;
};

TEST(FastPathTest, ASinkWithoutATraceSeesTheSamplesATraceRecords) {
  for (const char* file : {"paper", "paper-smoothed"}) {
    const Scenario sc = load_scenario_file(std::string(SWITCHTUNE_SOURCE_DIR) + "/data/scenarios/" + file + ".yaml",
                                           {"simulation.integrator=fast"});
    const SystemModel sys = build_system(sc);
    SimulationWorkspace ws;
    CopySink sink;
    const SimulationResult traced = simulate(sys, sc.simulation, initial_state(sc), ws, nullptr, true);
    const SimulationResult bare = simulate(sys, sc.simulation, initial_state(sc), ws, &sink, false);
    ASSERT_TRUE(traced.ok() && bare.ok());
    EXPECT_TRUE(bare.trace.samples.empty());
    ASSERT_EQ(sink.samples.size(), traced.trace.samples.size()) << file;
    for (std::size_t k = 0; k < sink.samples.size(); ++k) {
      const Sample& a = sink.samples[k];
      const Sample& b = traced.trace.samples[k];
      ASSERT_EQ(a.sigma, b.sigma) << file << " k = " << k;
      ASSERT_EQ(a.lambda[0], b.lambda[0]) << file << " k = " << k;
      ASSERT_EQ(a.lambda[1], b.lambda[1]) << file << " k = " << k << ", sigma " << a.sigma;
      ASSERT_EQ(a.f, b.f) << file << " k = " << k;
      ASSERT_EQ(a.tau, b.tau) << file << " k = " << k;
      ASSERT_EQ(a.se, b.se) << file << " k = " << k;
      ASSERT_EQ(a.p, b.p) << file << " k = " << k;
      ASSERT_EQ(a.phi, b.phi) << file << " k = " << k;
    }
  }
}

// ---------------------------------------------------------------------------
// The sample step's f(y_k) as the flow's first stage (known_derivative)
// ---------------------------------------------------------------------------

/// Forwards everything but known_derivative: the integrator evaluates every stage itself.
class IgnoresKnownDerivative final : public FlowIntegrator {
 public:
  explicit IgnoresKnownDerivative(std::unique_ptr<FlowIntegrator> in) : in_(std::move(in)) {}
  AdvanceResult setup_status() const override { return in_->setup_status(); }
  AdvanceResult reset(double t, const StateVec& y) override { return in_->reset(t, y); }
  AdvanceResult advance(double t_stop, StateVec& y) override { return in_->advance(t_stop, y); }
  long steps() override { return in_->steps(); }

 private:
  std::unique_ptr<FlowIntegrator> in_;
};

TEST(FastPathTest, TheSampleStepsDerivativeAsFirstStageChangesNoBit) {
  for (const char* file : {"paper", "paper-smoothed", "paper-encoder"}) {
    const Scenario sc = load_scenario_file(std::string(SWITCHTUNE_SOURCE_DIR) + "/data/scenarios/" + file + ".yaml",
                                           {"simulation.integrator=fast"});
    const SystemModel sys = build_system(sc);
    SimulationWorkspace plain;
    plain.set_integrator_factory([](const IntegratorOptions& o, int n, FlowContext* ctx) {
      return std::unique_ptr<FlowIntegrator>(new IgnoresKnownDerivative(make_integrator(o, n, ctx)));
    });
    SimulationWorkspace hinted;
    const SimulationResult a = simulate(sys, sc.simulation, initial_state(sc), plain, nullptr, true);
    const SimulationResult b = simulate(sys, sc.simulation, initial_state(sc), hinted, nullptr, true);
    ASSERT_TRUE(a.ok() && b.ok()) << file;
    ASSERT_EQ(a.trace.samples.size(), b.trace.samples.size());
    for (std::size_t k = 0; k < a.trace.samples.size(); ++k) {
      ASSERT_EQ(a.trace.samples[k].q, b.trace.samples[k].q) << file << " k = " << k;
      ASSERT_EQ(a.trace.samples[k].dq, b.trace.samples[k].dq) << file << " k = " << k;
      ASSERT_EQ(a.trace.samples[k].tau, b.trace.samples[k].tau) << file << " k = " << k;
    }
    ASSERT_EQ(a.trace.events.size(), b.trace.events.size()) << file;
    for (std::size_t i = 0; i < a.trace.events.size(); ++i) ASSERT_EQ(a.trace.events[i].t, b.trace.events[i].t) << file;
    // One stage fewer per sample.
    EXPECT_LT(b.stats.rhs_evals, a.stats.rhs_evals - static_cast<long>(a.trace.samples.size()) / 2) << file;
    std::cout << "[ measured ] " << file << ": RHS evaluations " << a.stats.rhs_evals << " -> " << b.stats.rhs_evals << "\n";
  }
}

// ---------------------------------------------------------------------------
// The fast vs accurate battery (the controllers and gain sets of test_support.hpp)
// ---------------------------------------------------------------------------

// Issue 6, item 9: the fast integrator as shipped (since issue 9 the native
// Bogacki-Shampine stepper, fixed step 1 ms) against the accurate one (since
// issue 9 ARKODE ERKStep, adaptive, order 8, rtol 1e-10) over a
// battery of controllers (T1, T2, T3) x scenarios (paper, 20-bit encoders,
// smoothed) x gain sets, each agreeing to a stated tolerance:
//   - the same switching sequence (sigma before -> after, in order: the mode
//     decision is pinned, not "either"),
//   - joint positions and switch times within the tolerance of the class:
//     * ideal sensors, paper reference: 1e-6 rad, 1e-6 s (the issue's aim);
//     * smoothed reference: 1e-6 rad, 5e-6 s: the end effector reaches the
//       corner while the reference speed goes to zero there, a grazing
//       approach at ~1 cm/s that turns 1e-8 m of position into 1e-6 s;
//     * 20-bit encoders: 5e-5 rad (8 quanta of 2 pi / 2^20 = 6.0e-6 rad),
//       1e-4 s: a position a hair from a count boundary flips the measured
//       count, and with it tau for a sample, in one run and not the other.
// The order-2 variant is not in the battery: measured on the same cases it
// reaches 1.8e-4 rad and 9 ms (T1, smoothed reference), see the README.

const std::string kSourceDir = SWITCHTUNE_SOURCE_DIR;

struct Tolerance {
  double dq_rad, dt_s;
};
Tolerance tolerance_of(const std::string& scenario) {
  if (scenario == "paper-encoder") return {5e-5, 1e-4};
  if (scenario == "paper-smoothed") return {1e-6, 5e-6};
  return {1e-6, 1e-6};
}

const char* kScenarios[] = {"paper", "paper-encoder", "paper-smoothed"};

using BatteryParam = std::tuple<std::string, std::string, int, int>;  // controller, scenario, gain set, fast order

struct Run {
  SimulationResult res;
};

const SimulationResult& battery_run(const std::string& controller, const std::string& scenario, int gains, const std::string& integ,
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

class FastVsAccurateBattery : public ::testing::TestWithParam<BatteryParam> {};

TEST_P(FastVsAccurateBattery, AgreeWithinTheStatedTolerance) {
  const auto& [controller, scenario, gains, order] = GetParam();
  const SimulationResult& acc = battery_run(controller, scenario, gains, "accurate", 3);
  const SimulationResult& fast = battery_run(controller, scenario, gains, "fast", order);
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

std::vector<BatteryParam> fast_vs_accurate_battery() {
  std::vector<BatteryParam> out;
  for (const std::string& c : battery_controllers())
    for (const char* s : kScenarios)
      for (int g = 0; g < static_cast<int>(gain_sets().size()); ++g)
        out.emplace_back(c, s, g, 3);
  return out;
}

std::string battery_param_name(const ::testing::TestParamInfo<BatteryParam>& info) {
  return battery_name(std::get<0>(info.param), std::get<1>(info.param), std::get<2>(info.param)) + "_order" +
         std::to_string(std::get<3>(info.param));
}

INSTANTIATE_TEST_SUITE_P(Battery, FastVsAccurateBattery, ::testing::ValuesIn(fast_vs_accurate_battery()), battery_param_name);

}  // namespace
