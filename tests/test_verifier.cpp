// The verifier (issue 3): V recomputed independently, the must-pass and the
// must-fail cases, falsification of a planted violation, thread independence,
// and the command line's bad-input handling.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <thread>
#include <string>
#include <vector>

#include "cli_support.hpp"
#include "switchtune/core/metrics.hpp"
#include "switchtune/io/scenario.hpp"
#include "switchtune/core/simulator.hpp"
#include "switchtune/verification/falsify.hpp"
#include "switchtune/io/gains_file.hpp"
#include "switchtune/verification/verifier.hpp"

namespace {

using namespace switchtune;
using namespace switchtune_test;

const std::string kVerifier = SWITCHTUNE_VERIFIER_EXE;
const std::string kSourceDir = SWITCHTUNE_SOURCE_DIR;

bool has(const std::vector<std::string>& v, const std::string& x) {
  return std::find(v.begin(), v.end(), x) != v.end();
}

// V of SPEC section 6 for the paper's 2-link arm written out by hand (T3):
// M from SPEC section 1, s_eps elementwise, bound term with eta.
double hand_v(const Scenario& sc, const Vec& q, const Vec& dq, const Vec& qd, const Vec& dqd, const Vec& bhat, const Vec& b) {
  const double m1 = sc.robot.mass_kg[0], m2 = sc.robot.mass_kg[1];
  const double l1 = sc.robot.link_length_m[0], l2 = sc.robot.link_length_m[1];
  const double a = m2 * l1 * l2 * std::cos(q[0] - q[1]);
  const double M[2][2] = {{(m1 + m2) * l1 * l1, a}, {a, m2 * l2 * l2}};
  double se[2];
  for (int i = 0; i < 2; ++i) {
    const double s = (dq[i] - dqd[i]) + sc.controller.gamma * (q[i] - qd[i]);
    const double eps = sc.controller.epsilon;
    se[i] = std::abs(s) <= eps ? 0.0 : s - eps * (s > 0 ? 1.0 : -1.0);
  }
  double v = 0.0;
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j) v += 0.5 * se[i] * M[i][j] * se[j];
  for (int i = 0; i < 2; ++i) v += (bhat[i] - b[i]) * (bhat[i] - b[i]) / (2.0 * sc.controller.eta);
  return v;
}

Scenario paper(std::vector<std::string> ov = {}) { return load_default_scenario(ov); }

Scenario smoothed_pass_case(std::vector<std::string> extra = {}) {
  // Smoothed reference, plastic impacts, ideal sensors; epsilon wide enough that
  // the small impact at the corner stays inside the boundary layer, MB above
  // the run's bound (B is about (4.0, 2.4) N m on the nominal trajectory).
  std::vector<std::string> ov = {"controller.epsilon=0.05", "controller.mb=[20,20]", "environment.restitution=0"};
  ov.insert(ov.end(), extra.begin(), extra.end());
  return load_scenario_file(kSourceDir + "/data/scenarios/paper-smoothed.yaml", ov);
}

VerifierOptions nominal_only() {
  VerifierOptions o;
  o.trajectories = 0;
  return o;
}

// ---------------------------------------------------------------------------

TEST(VerifierTest, LyapunovAtSwitchesEqualsIndependentRecomputation) {
  const Scenario sc = paper({"simulation.duration_s=3.5"});
  const SystemModel sys = build_system(sc);
  SimulationResult res = simulate(sys, sc.simulation, initial_state(sc));
  ASSERT_TRUE(res.ok()) << res.message;
  const Vec b = run_bound(res.trace);
  const VerifierOptions opt = nominal_only();
  const std::vector<InitialCondition> ics = draw_initial_conditions(sc, opt);
  const TrajectoryReport tr = check_trajectory(sc, ics[0], 0, opt);
  ASSERT_EQ(tr.status, SimulationStatus::ok);
  // Same deterministic run: the verifier's bound and switches are the trace's.
  for (int i = 0; i < 2; ++i) EXPECT_EQ(tr.bound[i], b[i]);
  std::vector<const Event*> sw;
  for (const Event& e : res.trace.events)
    if (e.kind == EventKind::constraint_switch) sw.push_back(&e);
  ASSERT_EQ(sw.size(), tr.switches.size());
  ASSERT_GE(sw.size(), 2u);
  const double ts = 1.0 / sc.simulation.control_rate_hz;
  int grouped = 0;
  for (std::size_t k = 0; k < sw.size(); ++k) {
    const Event& e = *sw[k];
    const SwitchCheck& c = tr.switches[k];
    EXPECT_EQ(c.t, e.t);
    // Each jump at its own event's state, by hand.
    const JointReference rs = sys.reference.joint(e.t);
    const double vs_minus = hand_v(sc, e.q, e.dq_minus, rs.q, rs.dq, e.bhat, b);
    const double vs_plus = hand_v(sc, e.q, e.dq_plus, rs.q, rs.dq, e.bhat, b);
    double v_minus = vs_minus, v_plus = vs_plus, dv_ref = 0.0;
    if (c.t_reference >= 0) {
      ++grouped;
      EXPECT_LE(std::abs(c.t_reference - c.t), ts);
      const Event* r = nullptr;
      for (const Event& x : res.trace.events)
        if (x.kind == EventKind::reference && x.t == c.t_reference) r = &x;
      ASSERT_NE(r, nullptr);
      const JointReference rl = sys.reference.joint_left(r->t), rr = sys.reference.joint(r->t);
      const double vr_minus = hand_v(sc, r->q, r->dq_minus, rl.q, rl.dq, r->bhat, b);
      const double vr_plus = hand_v(sc, r->q, r->dq_plus, rr.q, rr.dq, r->bhat, b);
      dv_ref = vr_plus - vr_minus;
      v_minus = r->t < e.t ? vr_minus : vs_minus;
      v_plus = r->t < e.t ? vs_plus : vr_plus;
    }
    // Same formula, different code: agreement to round-off of V ~ 150 J.
    const double tol = 1e-12 * std::max(1.0, v_minus);
    EXPECT_NEAR(c.v_minus, v_minus, tol);
    EXPECT_NEAR(c.v_plus, v_plus, tol);
    EXPECT_NEAR(c.dv_impact, vs_plus - vs_minus, tol);
    EXPECT_NEAR(c.dv_reference, dv_ref, tol);
    EXPECT_NEAR(c.dv, c.dv_impact + c.dv_reference + c.dv_flow, tol);
    // The flow between the two events lasts microseconds: it changes V little.
    EXPECT_LT(std::abs(c.dv_flow), 1e-2 * std::abs(c.dv));
  }
  EXPECT_GE(grouped, 2) << "the paper's corner vertices belong to the switches";
}

TEST(VerifierTest, TraceVColumnEqualsIndependentRecomputation) {
  // V written by `simulate` into trace.csv, recomputed from the trace's own
  // columns and summary.json's bound with the hand formula.
  TempDir tmp;
  const CliResult r = run_command(SWITCHTUNE_SIMULATE_EXE, tmp,
                                  {"--quiet", "--set", "simulation.duration_s=1.5", "--out", (tmp / "out").string()});
  ASSERT_EQ(r.rc, 0) << r.err;
  const nlohmann::json sum = nlohmann::json::parse(read_text(tmp / "out/summary.json"));
  const std::vector<double> bv = sum["lyapunov_bound"].get<std::vector<double>>();
  Vec b(2);
  b << bv[0], bv[1];
  std::istringstream in(read_text(tmp / "out/trace.csv"));
  std::string line;
  std::getline(in, line);
  std::vector<std::string> head;
  for (std::stringstream hs(line); std::getline(hs, line, ',');) head.push_back(line);
  auto col = [&](const std::string& n) { return static_cast<std::size_t>(std::find(head.begin(), head.end(), n) - head.begin()); };
  const Scenario sc = paper();
  int rows = 0;
  double worst = 0.0;
  for (std::string row; std::getline(in, row);) {
    std::vector<double> v;
    for (std::stringstream rs(row); std::getline(rs, line, ',');) v.push_back(std::stod(line));
    Vec q(2), dq(2), qd(2), dqd(2), bh(2);
    q << v[col("q1")], v[col("q2")];
    dq << v[col("dq1")], v[col("dq2")];
    qd << v[col("qd1")], v[col("qd2")];
    dqd << v[col("dqd1")], v[col("dqd2")];
    bh << v[col("Bhat1")], v[col("Bhat2")];
    const double vv = hand_v(sc, q, dq, qd, dqd, bh, b);
    // The CSV keeps 10 significant digits; the tracking error is ~1e-3 of q,
    // so s is known to ~1e-7 relative and V (dominated by the bound term) to 1e-8.
    worst = std::max(worst, std::abs(vv - v[col("V")]) / std::max(1.0, std::abs(vv)));
    ++rows;
  }
  EXPECT_EQ(rows, 1501);
  EXPECT_LT(worst, 1e-6);
}

TEST(VerifierTest, SmoothedReferenceWithMbAboveBoundVerifies) {
  const Scenario sc = smoothed_pass_case();
  const VerificationReport rep = verify(sc, nominal_only());
  EXPECT_EQ(rep.verdict, Verdict::verified) << (rep.violated_checks.empty() ? "" : rep.violated_checks.front());
  ASSERT_EQ(rep.trajectories.size(), 1u);
  const TrajectoryReport& t = rep.trajectories[0];
  ASSERT_GE(t.switches.size(), 2u);
  for (const SwitchCheck& s : t.switches) EXPECT_LE(s.dv, rep.tol_abs + rep.tol_rel * std::abs(s.v_minus)) << "t = " << s.t;
  EXPECT_TRUE(rep.assumptions.reference_continuous);
  EXPECT_EQ(rep.assumptions.reference_velocity_jumps, 0);
  EXPECT_TRUE(rep.assumptions.mb_ok);
  for (double m : rep.assumptions.mb_margin) EXPECT_GT(m, 0.0);
}

TEST(VerifierTest, UltimateBoundIsTheEnvelopeOnPerturbedTrajectories) {
  // Issue 18, item 10: large gamma, wide layer, MB above the bound, on the
  // smoothed reference. Perturbed starts put q~ at up to 1.3e-3 rad, above
  // eps/gamma = 7.4e-4, while s is already inside the layer: Theorem 3 says
  // |q~| decays inside exp(-gamma (t - t_e)) towards eps/gamma, not that it is
  // there at once. The old check (|q~| <= eps/gamma at every settled sample
  // after entry) failed trajectories 10, 15 and 16 of seed 1 (held 0.998).
  VerifierOptions o;
  o.trajectories = 16;
  const VerificationReport rep =
      verify(smoothed_pass_case({"controller.gamma=95", "controller.epsilon=0.07", "controller.kd=30"}), o);
  EXPECT_FALSE(has(rep.violated_checks, "ultimate_bound"));
  EXPECT_TRUE(rep.assumptions.ub_ok);
  const double limit = 0.07 / 95.0;
  double e_max_settled = 0.0, worst = -1.0;
  for (const TrajectoryReport& t : rep.trajectories) {
    ASSERT_EQ(t.status, SimulationStatus::ok) << t.message;
    for (std::size_t i = 0; i < 2; ++i) {
      EXPECT_TRUE(t.ub_ok);
      EXPECT_GE(t.ub_t_enter[i], 0.0);
      EXPECT_EQ(t.ub_held_share[i], 1.0) << "trajectory " << t.index << ", joint " << i + 1;
      EXPECT_LT(t.ub_excess[i], 0.0);
      e_max_settled = std::max(e_max_settled, t.metrics.e_max_settled[i]);
      worst = std::max(worst, t.ub_excess[i] / limit);
    }
  }
  std::cout << "[ measured ] gamma 95, eps 0.07: largest settled |q~| " << e_max_settled << " rad (eps/gamma " << limit
            << "); smallest envelope margin " << -worst << " of eps/gamma\n";
  EXPECT_GT(e_max_settled, limit) << "the case must have q~ above eps/gamma after entering the layer, or it tests nothing";
}

// Issue 18, item 11: the digital adaptation step Bhat_k+1 = Bhat_k + Ts eta |s_eps_k|
// raises the bound term by about (Bhat - B) Ts |s_eps_k| where Bhat > B, while the
// flow cancels only (Bhat - B) int |s_eps| dt. Trajectory 27 of the default draw
// (seed 1) at epsilon 0.1, MB 20 has Bhat0 = (19.1, 1.4) against B = (1.7, 2.7) on
// this 0.1 s run; V_k+1 - V_k rises by 5.9e-5 J at t = 1 ms, which the flow check
// called a violation before the step had its own share.
Scenario adaptation_case() {
  return load_scenario_file(kSourceDir + "/data/scenarios/paper-smoothed.yaml",
                            {"controller.epsilon=0.1", "controller.mb=[20,20]", "simulation.duration_s=0.1"});
}

TEST(VerifierTest, DigitalAdaptationStepIsNotAFlowRise) {
  const Scenario sc = adaptation_case();
  VerifierOptions vo;  // the default draw: 32 trajectories, seed 1
  const InitialCondition ic = draw_initial_conditions(sc, vo).at(27);
  Scenario s = with_initial(sc, ic);
  s.simulation.integrator.kind = IntegratorKind::accurate;
  const SystemModel sys = build_system(s);
  SimulationResult res = simulate(sys, s.simulation, initial_state(s));
  ASSERT_TRUE(res.ok()) << res.message;
  const TrajectoryReport tr = check_lyapunov(sys, s.simulation, s.metrics, res.trace, vo);
  ASSERT_GT(ic.bhat0[0], tr.bound[0]) << "the case needs Bhat > B on joint 1";
  // V_k+1 - V_k as a whole (flow and adaptation step together) rises beyond tolerance:
  double combined = 0.0, combined_t = 0.0;
  const auto& smp = res.trace.samples;
  for (std::size_t k = 0; k + 1 < smp.size(); ++k)
    if (smp[k + 1].V - smp[k].V > combined) combined = smp[k + 1].V - smp[k].V, combined_t = smp[k].t;
  EXPECT_GT(combined, 10.0 * vo.tol_abs) << "at t = " << combined_t;
  EXPECT_LT(combined_t, 0.005);
  // ... but the rise is the adaptation step's: the flow checks pass, the step is reported.
  EXPECT_TRUE(tr.flow_ok) << "judged flow rise " << tr.flow_max_net_rise << " at t = " << tr.flow_max_net_rise_t;
  EXPECT_TRUE(tr.vdot_ok) << "Vdot excess " << tr.vdot_max_excess << " at t = " << tr.vdot_max_excess_t;
  EXPECT_LE(tr.flow_max_net_rise, vo.tol_abs);
  EXPECT_GT(tr.adapt_steps, 0);
  EXPECT_GE(tr.adapt_apart_max_dv, combined) << "the step set apart holds the whole rise";
  EXPECT_LT(tr.adapt_apart_max_dv_t, 0.006);
  EXPECT_GT(tr.adapt_apart_sum_dv, 0.0);
  // The digital step exceeds its continuous-time counterpart (Bhat - B) int |s_eps| dt: the O(Ts) surplus.
  EXPECT_GT(tr.adapt_max_mismatch, 0.0);
  EXPECT_LT(tr.adapt_max_mismatch, tr.adapt_apart_max_dv);
}

TEST(VerifierTest, FlowRiseIsStillCaughtWhereEveryAdaptationStepIsSetApart) {
  // kd -> -30 with Bhat > B on both joints (B = 0 given): every adaptation
  // step raises V and is set apart; the flow's own rise must still fail.
  const Scenario sc = paper({"controller.kd=-30", "controller.bhat0=[0.1,0.1]", "simulation.duration_s=0.3"});
  VerifierOptions vo = nominal_only();
  vo.bound = std::vector<double>{0.0, 0.0};
  const VerificationReport rep = verify(sc, vo);
  const TrajectoryReport& t = rep.trajectories.at(0);
  ASSERT_EQ(t.status, SimulationStatus::ok);
  EXPECT_GT(t.adapt_steps, 0);
  EXPECT_GT(t.adapt_apart_sum_dv, 0.0);
  EXPECT_FALSE(t.flow_ok);
  EXPECT_TRUE(has(rep.violated_checks, "flow_rise"));
  EXPECT_GT(t.flow_max_net_rise, 1e3 * rep.tol_abs);
}

TEST(VerifierTest, FlowRiseOfAMismatchedModelIsStillCaught) {
  // The controller's masses 10 % low: s leaves the layer for good and V rises
  // along the flow (4.0e-3 J, Bhat < B here: the lowering steps stay with it).
  const VerificationReport rep = verify(load_scenario_file(kSourceDir + "/data/scenarios/paper-smoothed.yaml",
                                                           {"controller.epsilon=0.1", "controller.mb=[20,20]",
                                                            "controller.model_mass_scale=0.9", "simulation.duration_s=7.0"}),
                                        nominal_only());
  EXPECT_TRUE(has(rep.violated_checks, "flow_rise"));
  EXPECT_TRUE(has(rep.violated_checks, "vdot_bound"));
  EXPECT_GT(rep.trajectories.at(0).flow_max_net_rise, 1e3 * rep.tol_abs);
}

TEST(VerifierTest, AdaptationSharesThatLowerVStayWithTheFlow) {
  // Where Bhat < B the flow share alone (Bhat held) may rise by up to
  // (B - Bhat) int |s_eps| dt: the constraint torque against an under-estimated
  // bound, which Theorem 3 cancels with the adaptation's (Bhat - B)|s_eps| < 0.
  // Trajectory 4 at epsilon 0.01, MB 20 (B = (79, 30) > MB after a bounce):
  // the flow share rises by 1.1e-2 J at t = 9.03 s, the step lowers V by more.
  const Scenario sc = load_scenario_file(kSourceDir + "/data/scenarios/paper-smoothed.yaml",
                                         {"controller.epsilon=0.01", "controller.mb=[20,20]"});
  VerifierOptions vo;
  const TrajectoryReport t = check_trajectory(sc, draw_initial_conditions(sc, vo).at(4), 4, vo);
  ASSERT_EQ(t.status, SimulationStatus::ok);
  EXPECT_GT(t.bound[0], sc.controller.mb[0]);
  EXPECT_GT(t.flow_max_rise, 1e-3) << "the raw flow share rises";
  EXPECT_TRUE(t.flow_ok) << t.flow_max_net_rise << " at t = " << t.flow_max_net_rise_t;
  EXPECT_TRUE(t.vdot_ok) << t.vdot_max_excess << " at t = " << t.vdot_max_excess_t;
  EXPECT_LT(t.adapt_sum_dv, 0.0);
}

// Issue 18, item 12: a VERIFIED with the robust term silent is vacuous, and says so.
TEST(VerifierTest, VacuousVerdictIsMarked) {
  const Scenario sc = smoothed_pass_case();
  const VerificationReport rep = verify(sc, nominal_only());
  ASSERT_EQ(rep.verdict, Verdict::verified);
  const RobustActivity& a = rep.robust;
  EXPECT_FALSE(a.active);
  EXPECT_FALSE(a.adapted);
  EXPECT_EQ(rep.robust_active_trajectories, 0);
  EXPECT_EQ(a.active_share_any, 0.0);
  EXPECT_EQ(a.true_active_share_any, 0.0);
  for (int i = 0; i < 2; ++i) {
    EXPECT_LT(a.max_s_over_epsilon[i], 1.0);
    EXPECT_EQ(a.bhat_min[i], 0.0);
    EXPECT_EQ(a.bhat_max[i], 0.0);
  }
  bool noted = false;
  for (const auto& n : rep.notes) noted = noted || n.rfind("vacuous: the robust term never acted", 0) == 0;
  EXPECT_TRUE(noted);
  EXPECT_TRUE(matches(report_text(sc, rep, false), "^VERIFIED \\(vacuous: the robust term never acted\\)\n"));
  const nlohmann::json j = report_json(sc, rep);
  EXPECT_EQ(j.at("robust_term_active"), false);
  EXPECT_EQ(j.at("robust_term").at("active_share_any_joint"), 0.0);
  EXPECT_EQ(j.at("trajectories").at(0).at("robust_term").at("active"), false);
}

// A VERIFIED that is not vacuous (docs/verification.md): epsilon 0.1, MB 20 on
// the smoothed reference, the default 32 perturbed starts (seed 1). Measured
// with eta = 1: the robust term acts on 12 of 33 trajectories (the perturbed
// starts leave the layer, up to |s|/eps = 2.16), s_eps != 0 on 93 of 301 422
// samples (3.1e-4, all in the first 25 ms of those runs), 93 adaptation steps,
// Bhat moving by up to 9.6e-4 N m on one run; with eta = 1000 the same starts
// move Bhat by up to 0.92 N m (89 steps) and the verdict stays VERIFIED.
// Before issue 18's item 11 both were VIOLATED (flow_rise, vdot_bound: the
// adaptation steps of the Bhat0 > B starts).
TEST(VerifierTest, NonVacuousVerifiedCase) {
  for (const auto& [eta, min_move] : std::vector<std::pair<std::string, double>>{{"1", 5e-4}, {"1000", 0.5}}) {
    SCOPED_TRACE("eta = " + eta);
    const Scenario sc = load_scenario_file(kSourceDir + "/data/scenarios/paper-smoothed.yaml",
                                           {"controller.epsilon=0.1", "controller.mb=[20,20]", "controller.eta=" + eta});
    const VerificationReport rep = verify(sc, VerifierOptions{});
    EXPECT_EQ(rep.verdict, Verdict::verified) << (rep.violated_checks.empty() ? "" : rep.violated_checks.front());
    const RobustActivity& a = rep.robust;
    EXPECT_TRUE(a.active);
    EXPECT_TRUE(a.adapted);
    EXPECT_GE(rep.robust_active_trajectories, 10);
    EXPECT_GT(a.active_share_any, 2.5e-4);
    EXPECT_GT(a.true_active_share_any, 2.5e-4);
    EXPECT_GT(std::max(a.max_s_over_epsilon[0], a.max_s_over_epsilon[1]), 2.0);
    double moved = 0.0;
    int steps = 0;
    for (const TrajectoryReport& t : rep.trajectories) {
      steps += t.adapt_steps;
      for (int i = 0; i < 2; ++i) moved = std::max(moved, t.robust.bhat_max[i] - t.robust.bhat_min[i]);
    }
    EXPECT_GT(moved, min_move) << "largest Bhat movement on one run [N m]";
    EXPECT_GE(steps, 50);
    for (const auto& n : rep.notes) EXPECT_EQ(n.find("vacuous"), std::string::npos) << n;
  }
}

TEST(VerifierTest, PaperReferenceRaisesVAtTwoToOneSwitch) {
  const VerificationReport rep = verify(paper(), nominal_only());
  EXPECT_EQ(rep.verdict, Verdict::violated);
  EXPECT_TRUE(has(rep.violated_checks, "switch_delta_v"));
  EXPECT_TRUE(has(rep.violated_checks, "reference_continuity"));
  bool found = false;
  for (const SwitchCheck& s : rep.trajectories[0].switches)
    if (s.sigma_from == 2.0 && s.sigma_to == 1.0 && s.violated) {
      found = true;
      EXPECT_GT(s.dv, 0.0);
      // Attributed to the jumps: the impact's and the reference's shares add up
      // to the rise, and at least one of them is itself a rise.
      EXPECT_GT(std::max(s.dv_impact, s.dv_reference), 0.0);
      EXPECT_GE(s.t_reference, 0.0) << "the corner's reference vertex is grouped with the switch";
    }
  EXPECT_TRUE(found) << "no violated 2->1 switch";
}

TEST(VerifierTest, FlippedKdRaisesVBetweenSwitches) {
  // kd -> -kd: V rises along the flow (short run: the loop is unstable).
  const VerificationReport rep = verify(paper({"controller.kd=-30", "simulation.duration_s=0.3"}), nominal_only());
  EXPECT_EQ(rep.verdict, Verdict::violated);
  EXPECT_TRUE(has(rep.violated_checks, "kd_nonnegative"));
  EXPECT_TRUE(has(rep.violated_checks, "flow_rise") || has(rep.violated_checks, "vdot_bound"));
  EXPECT_GT(rep.trajectories[0].flow_max_rise, rep.tol_abs);
  // The same run with the paper's kd has no rise at all between events.
  const VerificationReport ok = verify(paper({"simulation.duration_s=0.3"}), nominal_only());
  EXPECT_FALSE(has(ok.violated_checks, "flow_rise"));
  EXPECT_FALSE(has(ok.violated_checks, "vdot_bound"));
}

TEST(VerifierTest, MbBelowRunBoundFailsAssumption) {
  const VerificationReport rep = verify(paper({"simulation.duration_s=1.0"}), nominal_only());
  EXPECT_TRUE(has(rep.violated_checks, "mb_ge_bound"));
  EXPECT_FALSE(rep.assumptions.mb_ok);
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_LT(rep.assumptions.mb_margin[i], 0.0);
    EXPECT_NEAR(rep.assumptions.mb_margin[i], 0.2 - rep.assumptions.bound_max[i], 1e-12);
  }
}

TEST(VerifierTest, PaperPrintedCoriolisInControllerFailsP2) {
  const VerificationReport rep = verify(paper({"controller.model_coriolis=paper_eq61", "simulation.duration_s=0.5"}), nominal_only());
  EXPECT_TRUE(has(rep.violated_checks, "controller_model_p1_p2"));
  EXPECT_FALSE(rep.assumptions.controller_model.p2_holds);
  EXPECT_TRUE(rep.assumptions.plant.p2_holds);
  EXPECT_FALSE(has(rep.violated_checks, "plant_model_p1_p2"));
}

TEST(VerifierTest, ResultsDoNotDependOnThreads) {
  const Scenario sc = paper({"simulation.duration_s=1.0"});
  VerifierOptions o;
  o.trajectories = 5;
  o.threads = 1;
  const VerificationReport a = verify(sc, o);
  o.threads = 2;
  const VerificationReport b = verify(sc, o);
  nlohmann::json ja = report_json(sc, a), jb = report_json(sc, b);
  ja.erase("wall_time_s");
  jb.erase("wall_time_s");
  EXPECT_EQ(ja.dump(), jb.dump());
  EXPECT_EQ(switches_csv(a), switches_csv(b));
}

// A planted violation: MB = 0 (so the assumption MB >= B fails by design),
// epsilon wide, the smoothed reference starting 0.14 m before the corner, and
// a wide velocity box. Only a narrow band of starts (fast away from the
// corner) makes the end effector arrive at the corner late, while the
// reference already turns; V then rises in the last samples before the switch
// (measured: 1 of 33 random starts). The nominal trajectory is clean.
Scenario planted() {
  return load_scenario_file(kSourceDir + "/data/scenarios/paper-smoothed.yaml",
                            {"controller.epsilon=0.05", "controller.mb=[0,0]",
                             "reference.waypoints_m=[[0.36,1.2],[0.5,1.2],[0.5,1.5],[0.5,1.2],[0.36,1.2]]",
                             "simulation.duration_s=0.8"});
}
VerifierOptions planted_box() {
  VerifierOptions o;
  o.box_position_m = 0.04;
  o.box_velocity_m_per_s = 1.0;
  return o;
}

TEST(VerifierTest, FalsificationFindsPlantedViolationAndReplaysIt) {
  const Scenario sc = planted();
  VerifierOptions o = planted_box();
  // Random sampling mostly misses the band.
  o.trajectories = 32;
  const VerificationReport rep = verify(sc, o);
  EXPECT_LE(rep.trajectories[0].violation_score(), 0.0) << "the nominal trajectory must be clean";
  int hits = 0;
  for (const TrajectoryReport& t : rep.trajectories) hits += t.violation_score() > 0.0;
  std::cout << "[ measured ] planted band: " << hits << " of " << rep.trajectories.size() << " random starts violate\n";
  // Narrow: a random start mostly misses it (5 of 33 since the relative
  // tolerance applies to 1/2 z'Mz only, issue 6 item 8; 3 before).
  EXPECT_LE(hits, 8) << "the planted band is meant to be narrow (under a quarter of random starts)";
  FalsifyOptions fo;
  fo.evaluations = 50;
  fo.seed = 3;
  const FalsifyResult fr = falsify(sc, o, fo);
  EXPECT_LE(fr.simulations, 50);
  EXPECT_GT(fr.worst_score, 0.0) << "falsification missed the planted violation";
  EXPECT_FALSE(fr.worst_report.switches.empty()) << "the violation found is at the corner passage";
  EXPECT_LT(fr.score_nominal, 0.0);
  // Replay from the written scenario text, exactly.
  YAML::Emitter e;
  e << to_yaml(fr.worst_scenario);
  const Scenario back = parse_scenario(e.c_str(), "falsified.yaml");
  const InitialCondition ic{*back.initial_q_rad, back.initial_dq_rad_per_s, back.controller.bhat0};
  const TrajectoryReport again = check_trajectory(back, ic, 0, o);
  EXPECT_EQ(again.violation_score(), fr.worst_score);
  // Same seed, same search.
  const FalsifyResult fr2 = falsify(sc, o, fo);
  EXPECT_EQ(fr2.worst_score, fr.worst_score);
  EXPECT_EQ(fr2.worst.q_rad, fr.worst.q_rad);
}

TEST(VerifierTest, GainsFileRoundTripAndOverridesScenario) {
  TempDir tmp;
  write_text(tmp / "g.yaml", gains_yaml("robust_adaptive", Gains{12.5, 0.02, 25, 2, {0.3, 0.4}}, "unit test"));
  const GainsFile g = load_gains_file((tmp / "g.yaml").string());
  EXPECT_EQ(g.source, "unit test");
  const Scenario sc = load_scenario("", {{g.overrides, g.path}});
  EXPECT_EQ(sc.controller.gamma, 12.5);
  EXPECT_EQ(sc.controller.epsilon, 0.02);
  EXPECT_EQ(sc.controller.kd, 25);
  EXPECT_EQ(sc.controller.eta, 2);
  EXPECT_EQ(sc.controller.mb, (std::vector<double>{0.3, 0.4}));
}

// ---------------------------------------------------------------------------
// The command line
// ---------------------------------------------------------------------------

TEST(VerifierCliTest, PaperGainsViolatedWithReportFilesAndReplayableCounterexamples) {
  TempDir tmp;
  const std::string out = (tmp / "v").string();
  const CliResult r = run_command(kVerifier, tmp, {"--trajectories", "2", "--set", "simulation.duration_s=4.1667", "--out", out});
  EXPECT_EQ(r.rc, 1) << r.err;
  EXPECT_TRUE(matches(r.out, "^VIOLATED: .*switch_delta_v")) << r.out;
  const nlohmann::json j = nlohmann::json::parse(read_text(tmp / "v/report.json"));
  EXPECT_EQ(j["verdict"], "VIOLATED");
  EXPECT_EQ(j["trajectories"].size(), 3u);
  EXPECT_TRUE(j["tolerances"].contains("absolute_J"));
  EXPECT_EQ(j["scenario"]["controller"]["gamma"], 10);
  const std::string csv = read_text(tmp / "v/switches.csv");
  EXPECT_TRUE(matches(csv, "^trajectory,t,sigma_from,sigma_to,V_minus,V_impact,V_plus,dV,dV_impact,dV_reference"));
  // Each counterexample replays with simulate (exit 0) and verifier (same verdict).
  for (const auto& [check, info] : j["counterexamples"].items()) {
    const std::string file = (tmp / "v" / info["file"].get<std::string>()).string();
    ASSERT_TRUE(fs::exists(file)) << file;
    const CliResult s = run_command(SWITCHTUNE_SIMULATE_EXE, tmp, {file, "--quiet", "--out", (tmp / ("s-" + check)).string()});
    EXPECT_EQ(s.rc, 0) << check << ": " << s.err;
    const CliResult v = run_command(kVerifier, tmp, {"--scenario", file, "--trajectories", "0", "--quiet", "--out", (tmp / ("r-" + check)).string()});
    EXPECT_EQ(v.rc, 1) << check << ": " << v.out << v.err;
    const nlohmann::json jr = nlohmann::json::parse(read_text(tmp / ("r-" + check) / "report.json"));
    EXPECT_TRUE(std::find(jr["violated_checks"].begin(), jr["violated_checks"].end(), check) != jr["violated_checks"].end())
        << check << " does not replay";
  }
}

TEST(VerifierCliTest, VerifiedCaseExitsZero) {
  TempDir tmp;
  write_text(tmp / "g.yaml", gains_yaml("robust_adaptive", Gains{10, 0.05, 30, 1, {20, 20}}, "must-pass case"));
  const CliResult r = run_command(kVerifier, tmp,
                                  {"--scenario", kSourceDir + "/data/scenarios/paper-smoothed.yaml", "--gains", (tmp / "g.yaml").string(),
                                   "--trajectories", "0", "--quiet", "--out", (tmp / "v").string()});
  EXPECT_EQ(r.rc, 0) << r.out << r.err;
  EXPECT_TRUE(matches(r.out, "^VERIFIED")) << r.out;
  // The robust term never acts in this case: the verdict says it is vacuous (exit code unchanged).
  EXPECT_TRUE(matches(r.out, "^VERIFIED \\(vacuous: the robust term never acted\\)")) << r.out;
  const nlohmann::json j = nlohmann::json::parse(read_text(tmp / "v" / "report.json"));
  EXPECT_EQ(j.at("robust_term_active"), false);
}

TEST(VerifierCliTest, SimulationFailureExitsThreeAndSaysWhere) {
  TempDir tmp;
  const CliResult r = run_command(kVerifier, tmp, {"--set", "controller.kd=1e9", "--set", "simulation.duration_s=0.01",
                                                   "--trajectories", "1", "--quiet", "--out", (tmp / "v").string()});
  EXPECT_EQ(r.rc, 3) << r.out << r.err;
  EXPECT_TRUE(matches(r.err, "error: trajectory 0 failed: integrator failure at t = [0-9.e-]+ s: SUNDIALS flag")) << r.err;
  const nlohmann::json j = nlohmann::json::parse(read_text(tmp / "v/report.json"));
  EXPECT_EQ(j["trajectories"][0]["status"], "integrator_failure");
  EXPECT_TRUE(matches(j["trajectories"][0]["message"].get<std::string>(), "at t = .* SUNDIALS flag"));
}

struct VerifierBadCase {
  const char* name;
  std::vector<std::string> args;  // "{tmp}" is replaced by the temp folder
  const char* file_content;       // written to {tmp}/g.yaml if not null
  const char* error_regex;
};

void PrintTo(const VerifierBadCase& c, std::ostream* os) { *os << c.name; }

class VerifierBadInputTest : public testing::TestWithParam<VerifierBadCase> {};

TEST_P(VerifierBadInputTest, ExitCode2ClearMessageNoOutput) {
  const VerifierBadCase& c = GetParam();
  TempDir tmp;
  if (c.file_content) write_text(tmp / "g.yaml", c.file_content);
  std::vector<std::string> args;
  for (std::string a : c.args) {
    const auto p = a.find("{tmp}");
    if (p != std::string::npos) a.replace(p, 5, tmp.path().string());
    args.push_back(a);
  }
  args.push_back("--out");
  args.push_back((tmp / "out").string());
  const CliResult r = run_command(kVerifier, tmp, args);
  EXPECT_EQ(r.rc, 2) << r.out << r.err;
  EXPECT_TRUE(matches(r.err, c.error_regex)) << r.err;
  EXPECT_FALSE(fs::exists(tmp / "out")) << "bad input must not write results";
}

const VerifierBadCase kVerifierBad[] = {
    {"falsify_unbounded", {"--falsify", "2000000000"}, nullptr, "^error: --falsify: 2000000000: at most 1000000 simulations"},
    {"missing_gains_file", {"--gains", "{tmp}/nope.yaml"}, nullptr, "^error: .*nope\\.yaml: cannot open the gains file"},
    {"garbled_gains_file", {"--gains", "{tmp}/g.yaml"}, "controller: [gamma: 1\n", "^error: .*g\\.yaml: line [0-9]+, column [0-9]+: malformed YAML"},
    {"gains_unknown_field", {"--gains", "{tmp}/g.yaml"}, "controller:\n  gama: 3\n", "^error: .*g\\.yaml: controller\\.gama: unknown field"},
    {"gains_bad_value", {"--gains", "{tmp}/g.yaml"}, "controller:\n  gamma: -1\n", "^error: .*g\\.yaml: controller\\.gamma: -1: must be > 0"},
    {"unknown_controller_type", {"--gains", "{tmp}/g.yaml"}, "controller:\n  type: pid\n",
     "^error: .*g\\.yaml: controller\\.type: pid: unknown value; choose one of"},
    {"negative_tolerance", {"--tol", "-1"}, nullptr, "^error: --tol: -1: must be >= 0"},
    {"negative_trajectories", {"--trajectories", "-3"}, nullptr, "^error: --trajectories: -3: must be in \\[0, 100000\\]"},
    {"absurd_trajectories", {"--trajectories", "2000000000"}, nullptr, "^error: --trajectories: 2000000000: must be in \\[0, 100000\\]"},
    {"bound_wrong_size", {"--bound", "1,2,3"}, nullptr, "^error: --bound: needs 2 entries"},
    // Issue 10: every class, through the gains file and the options.
    {"gains_non_string_key", {"--gains", "{tmp}/g.yaml"}, "controller:\n  ? [a, b]\n  : 1\n",
     "^error: .*g\\.yaml: controller: a key must be a plain string, not \\[a, b\\]"},
    {"gains_duplicate_key", {"--gains", "{tmp}/g.yaml"}, "controller:\n  gamma: 1\n  gamma: 2\n", "^error: .*g\\.yaml: controller\\.gamma: duplicate key"},
    {"gains_alias_cycle", {"--gains", "{tmp}/g.yaml"}, "controller:\n  mb: &m [0.2, *m]\n", "^error: .*g\\.yaml: controller\\.mb.*nested deeper than 64 levels"},
    {"gains_is_a_directory", {"--gains", "{tmp}"}, nullptr, "^error: .*: not a regular file"},
    {"gains_absurd_value", {"--gains", "{tmp}/g.yaml"}, "controller:\n  kd: 1e300\n", "^error: .*g\\.yaml: controller\\.kd: 1e\\+300: must be in \\[-1e9, 1e9\\]"},
    {"gains_infinite_value", {"--gains", "{tmp}/g.yaml"}, "controller:\n  eta: .inf\n", "^error: .*g\\.yaml: controller\\.eta: inf: must be <= 1e9"},
    {"memory_estimate", {"--set", "simulation.duration_s=3900", "--trajectories", "4", "--threads", "2"}, nullptr,
     "(^|\\n)error: --trajectories: 4: 5 runs of 3\\.9e\\+06 samples and [0-9]+ reference events on 2 threads would need about [0-9.]+ GB \\(limit 12 GB\\)"},
    {"set_list_element", {"--set", "controller.mb=[0.2,abc]"}, nullptr, "^error: --set: controller\\.mb\\[1\\]: abc: expected a number\\n"},
};

INSTANTIATE_TEST_SUITE_P(VerifierCliTest, VerifierBadInputTest, testing::ValuesIn(kVerifierBad),
                         [](const testing::TestParamInfo<VerifierBadCase>& i) { return std::string(i.param.name); });

// Issue 10, class 5: an interrupted falsification keeps what it found.
TEST(FalsifyInterruptTest, StopFlagEndsTheSearchWithWhatWasFound) {
  const Scenario sc = planted();
  const VerifierOptions o = planted_box();
  std::atomic<bool> stop{false};
  FalsifyOptions fo;
  fo.evaluations = 200;
  fo.seed = 3;
  fo.stop = &stop;
  fo.progress = [&](long done, long, double) {
    if (done == 12) stop = true;
  };
  const FalsifyResult fr = falsify(sc, o, fo);
  EXPECT_TRUE(fr.interrupted);
  EXPECT_EQ(fr.simulations, 12) << "stops at the next simulation";
  EXPECT_NE(fr.termination.find("interrupted"), std::string::npos) << fr.termination;
  // What was found is there and replays.
  ASSERT_TRUE(fr.worst_scenario.initial_q_rad.has_value());
  const InitialCondition ic{*fr.worst_scenario.initial_q_rad, fr.worst_scenario.initial_dq_rad_per_s, fr.worst_scenario.controller.bhat0};
  EXPECT_EQ(check_trajectory(fr.worst_scenario, ic, 0, o).violation_score(), fr.worst_score);
  // Without the flag the same search runs its whole budget.
  fo.stop = nullptr;
  fo.evaluations = 20;
  EXPECT_FALSE(falsify(sc, o, fo).interrupted);
}

TEST(FalsifyInterruptTest, SigintDuringFalsificationWritesWhatWasFoundAndExits130) {
  TempDir tmp;
  const fs::path out = tmp / "v", err = tmp / "err.txt";
  const int st = signal_when_stderr_shows(kVerifier,
                                          {"--trajectories", "0", "--falsify", "5000", "--set", "simulation.duration_s=1", "--threads", "1",
                                           "--out", out.string()},
                                          err, "falsify: ", SIGINT);
  ASSERT_NE(st, -1) << "never saw the falsification's progress: " << read_text(err);
  ASSERT_TRUE(WIFEXITED(st));
  EXPECT_EQ(WEXITSTATUS(st), 130) << read_text(err);
  const nlohmann::json j = nlohmann::json::parse(read_text(out / "report.json"));
  EXPECT_TRUE(j["falsification"]["interrupted"].get<bool>());
  EXPECT_LT(j["falsification"]["simulations"].get<long>(), 5000);
  EXPECT_GT(j["falsification"]["simulations"].get<long>(), 0);
  EXPECT_NO_THROW((void)load_scenario_file((out / "falsified.yaml").string())) << "what was found replays";
  EXPECT_TRUE(matches(read_text(err), "verifier: interrupted; the falsification's findings so far are written")) << read_text(err);
}

}  // namespace
