// The verifier (verification/verifier.cpp, gains.cpp): V recomputed
// independently, the must-pass and the must-fail cases, thread independence,
// the gains file, and the fast-trace verdict of the tuner against the
// accurate verifier. Falsification: test_falsify.cpp; the command line:
// test_cli_verifier.cpp.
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
#include "switchtune/core/evaluation.hpp"
#include "switchtune/verification/lyapunov.hpp"
#include "test_support.hpp"
#include "switchtune/core/metrics.hpp"
#include "switchtune/io/scenario.hpp"
#include "switchtune/core/simulator.hpp"
#include "switchtune/verification/falsify.hpp"
#include "switchtune/io/gains_file.hpp"
#include "switchtune/verification/verifier.hpp"
#include "switchtune/verification/report_json.hpp"

namespace {

using namespace switchtune;
using namespace switchtune_test;

const std::string kVerifier = SWITCHTUNE_VERIFIER_EXE;
const std::string kSourceDir = SWITCHTUNE_SOURCE_DIR;

bool has(const std::vector<Check>& v, Check x) {
  return std::find(v.begin(), v.end(), x) != v.end();
}

// V of SPEC section 6 for the paper's 2-link arm written out by hand (T3):
// M from SPEC section 1, s_eps elementwise, bound term with eta.
double hand_v(const Scenario& sc, const Vec& q, const Vec& dq, const Vec& qd, const Vec& dqd, const Vec& bhat, const Vec& b) {
  const double m1 = sc.robot.masses_kg[0], m2 = sc.robot.masses_kg[1];
  const double l1 = sc.robot.link_lengths_m[0], l2 = sc.robot.link_lengths_m[1];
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
  EXPECT_EQ(rep.verdict, Verdict::verified) << joined(rep.violated_checks, ", ");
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
  EXPECT_FALSE(has(rep.violated_checks, Check::ultimate_bound));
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
  EXPECT_TRUE(has(rep.violated_checks, Check::flow_rise));
  EXPECT_GT(t.flow_max_net_rise, 1e3 * rep.tol_abs);
}

TEST(VerifierTest, FlowRiseOfAMismatchedModelIsStillCaught) {
  // The controller's masses 10 % low: s leaves the layer for good and V rises
  // along the flow (4.0e-3 J, Bhat < B here: the lowering steps stay with it).
  const VerificationReport rep = verify(load_scenario_file(kSourceDir + "/data/scenarios/paper-smoothed.yaml",
                                                           {"controller.epsilon=0.1", "controller.mb=[20,20]",
                                                            "controller.model_mass_scale=0.9", "simulation.duration_s=7.0"}),
                                        nominal_only());
  EXPECT_TRUE(has(rep.violated_checks, Check::flow_rise));
  EXPECT_TRUE(has(rep.violated_checks, Check::vdot_bound));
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
    EXPECT_EQ(rep.verdict, Verdict::verified) << joined(rep.violated_checks, ", ");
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
  EXPECT_TRUE(has(rep.violated_checks, Check::switch_delta_v));
  EXPECT_TRUE(has(rep.violated_checks, Check::reference_continuity));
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
  EXPECT_TRUE(has(rep.violated_checks, Check::kd_nonnegative));
  EXPECT_TRUE(has(rep.violated_checks, Check::flow_rise) || has(rep.violated_checks, Check::vdot_bound));
  EXPECT_GT(rep.trajectories[0].flow_max_rise, rep.tol_abs);
  // The same run with the paper's kd has no rise at all between events.
  const VerificationReport ok = verify(paper({"simulation.duration_s=0.3"}), nominal_only());
  EXPECT_FALSE(has(ok.violated_checks, Check::flow_rise));
  EXPECT_FALSE(has(ok.violated_checks, Check::vdot_bound));
}

TEST(VerifierTest, MbBelowRunBoundFailsAssumption) {
  const VerificationReport rep = verify(paper({"simulation.duration_s=1.0"}), nominal_only());
  EXPECT_TRUE(has(rep.violated_checks, Check::mb_ge_bound));
  EXPECT_FALSE(rep.assumptions.mb_ok);
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_LT(rep.assumptions.mb_margin[i], 0.0);
    EXPECT_NEAR(rep.assumptions.mb_margin[i], 0.2 - rep.assumptions.bound_max[i], 1e-12);
  }
}

TEST(VerifierTest, PaperPrintedCoriolisInControllerFailsP2) {
  const VerificationReport rep = verify(paper({"controller.model_coriolis=paper_eq61", "simulation.duration_s=0.5"}), nominal_only());
  EXPECT_TRUE(has(rep.violated_checks, Check::controller_model_p1_p2));
  EXPECT_FALSE(rep.assumptions.controller_model.p2_holds);
  EXPECT_TRUE(rep.assumptions.plant.p2_holds);
  EXPECT_FALSE(has(rep.violated_checks, Check::plant_model_p1_p2));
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
    const Evaluator ev = make_evaluator(fast_sc);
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
      return joined(r.violated_checks, " ");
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
