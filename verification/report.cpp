#include <cmath>
#include <cstdio>
#include <sstream>

#include "switchtune/io/json.hpp"
#include "switchtune/io/number_format.hpp"
#include "switchtune/io/scenario_yaml.hpp"
#include "switchtune/verification/report_json.hpp"

namespace switchtune {
namespace {

nlohmann::json model_json(const ModelCheckResult& c) {
  return {{"p1_holds", c.p1_holds}, {"p2_holds", c.p2_holds}, {"min_eigenvalue", c.min_eigenvalue},
          {"max_p2_violation", c.max_p2_violation}, {"message", c.message}};
}

std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

std::string vec_text(const std::vector<double>& v, const char* f = "%.4g") {
  std::string s = "(";
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + fmt(f, v[i]);
  return s + ")";
}

nlohmann::json activity_json(const RobustActivity& a) {
  return {{"active", a.active},
          {"adapted", a.adapted},
          {"samples", a.samples},
          {"max_abs_s", a.max_abs_s},
          {"max_s_over_epsilon", a.max_s_over_epsilon},
          {"active_share", a.active_share},
          {"active_share_any_joint", a.active_share_any},
          {"true_active_share_any_joint", a.true_active_share_any},
          {"bhat_min", a.bhat_min},
          {"bhat_max", a.bhat_max}};
}

std::string activity_text(const RobustActivity& a) {
  std::string s = "max |s|/eps=" + vec_text(a.max_s_over_epsilon, "%.3g") + ", s_eps != 0 on " + vec_text(a.active_share, "%.3g") +
                  " of the samples (some joint: " + fmt("%.3g", a.active_share_any) + "; true state: " +
                  fmt("%.3g", a.true_active_share_any) + "), Bhat in [";
  for (std::size_t i = 0; i < a.bhat_min.size(); ++i)
    s += (i ? ", " : "") + fmt("%.4g", a.bhat_min[i]) + ".." + fmt("%.4g", a.bhat_max[i]);
  return s + "] N m" + (a.active ? "" : "  (INACTIVE)");
}

}  // namespace

nlohmann::json report_json(const Scenario& sc, const VerificationReport& r) {
  nlohmann::json j;
  j["verdict"] = std::string(to_string(r.verdict));
  j["violated_checks"] = check_names(r.violated_checks);
  j["notes"] = r.notes;
  // Whether the robust term Bhat o sgn(s_eps) ever acted: false = the verdict is vacuous.
  j["robust_term_active"] = r.robust.active;
  j["robust_term"] = activity_json(r.robust);
  j["robust_term"]["trajectories_active"] = r.robust_active_trajectories;
  j["tolerances"] = {{"absolute_J", r.tol_abs}, {"relative", r.tol_rel},
                     {"rule", "a rise counts as a violation if it exceeds absolute + relative * (1/2 z'Mz), the kinetic part of V at the start of the rise (the bound term carries no integration error)"}};
  j["options"] = {{"trajectories", r.options.trajectories},
                  {"seed", r.options.seed},
                  {"box_position_m", r.options.box_position_m},
                  {"box_velocity_m_per_s", r.options.box_velocity_m_per_s},
                  {"group_window_s", r.options.group_window_s < 0 ? 1.0 / sc.simulation.control_rate_hz : r.options.group_window_s},
                  {"bound", r.options.bound ? nlohmann::json(*r.options.bound) : nlohmann::json("run's max |f_i|")}};
  j["scenario"] = yaml_to_json(to_yaml(sc));
  j["gains"] = gains_json(Gains::of(sc.controller));
  j["gains"]["type"] = std::string(to_string(sc.controller.type));
  const AssumptionReport& a = r.assumptions;
  j["assumptions"] = {{"mb_ge_bound", {{"holds", a.mb_ok}, {"mb", a.mb}, {"bound_max", a.bound_max}, {"margin", a.mb_margin}}},
                      {"kd_nonnegative", a.kd_ok},
                      {"ultimate_bound", {{"holds", a.ub_ok}}},
                      {"reference_continuity", {{"holds", a.reference_continuous}, {"velocity_jumps", a.reference_velocity_jumps}}},
                      {"plant_model", model_json(a.plant)},
                      {"controller_model", model_json(a.controller_model)}};
  nlohmann::json trs = nlohmann::json::array();
  for (const TrajectoryReport& t : r.trajectories) {
    nlohmann::json tj;
    tj["index"] = t.index;
    tj["initial"] = {{"q_rad", t.initial.q_rad}, {"dq_rad_per_s", t.initial.dq_rad_per_s}, {"bhat0", t.initial.bhat0}};
    tj["status"] = std::string(to_string(t.status));
    if (!t.message.empty()) tj["message"] = t.message;
    tj["bound"] = t.bound;
    tj["run_bound"] = t.run_bound;
    nlohmann::json sw = nlohmann::json::array();
    for (const SwitchCheck& s : t.switches)
      sw.push_back({{"t", s.t}, {"sigma_from", s.sigma_from}, {"sigma_to", s.sigma_to}, {"v_minus", s.v_minus},
                    {"v_impact", s.v_impact}, {"v_plus", s.v_plus}, {"dv", s.dv}, {"dv_impact", s.dv_impact},
                    {"dv_reference", s.dv_reference}, {"dv_flow", s.dv_flow}, {"t_reference", s.t_reference},
                    {"violated", s.violated}});
    tj["switches"] = sw;
    nlohmann::json rj = nlohmann::json::array();
    for (const ReferenceJumpCheck& x : t.reference_jumps)
      rj.push_back({{"t", x.t}, {"from_leg", x.from_leg}, {"to_leg", x.to_leg}, {"v_minus", x.v_minus},
                    {"v_plus", x.v_plus}, {"dv", x.dv}, {"dqd_jump", x.dqd_jump}});
    tj["reference_events"] = rj;
    tj["checks"] = {{"switch_delta_v", {{"ok", t.switch_ok}, {"max", t.switch_max_dv}, {"t", t.switch_max_dv_t}}},
                    {"flow_rise", {{"ok", t.flow_ok}, {"max", t.flow_max_rise}, {"t", t.flow_max_rise_t},
                                   {"judged_max", t.flow_max_net_rise}, {"judged_t", t.flow_max_net_rise_t}}},
                    {"vdot_bound", {{"ok", t.vdot_ok}, {"max_excess", t.vdot_max_excess}, {"t", t.vdot_max_excess_t}}},
                    {"switch_sequence", {{"ok", t.sequence_ok}, {"max_rise", t.sequence_max_rise}, {"t", t.sequence_max_rise_t}}},
                    {"ultimate_bound", {{"ok", t.ub_ok}, {"t_enter", t.ub_t_enter}, {"held_share", t.ub_held_share},
                                        {"excess_max", t.ub_excess}, {"excess_max_t", t.ub_excess_t}}}};
    // Reported, not judged: the digital adaptation steps (SPEC section 6, item 2).
    tj["adaptation_steps"] = {{"steps", t.adapt_steps},
                              {"max_dv", t.adapt_max_dv},
                              {"max_dv_t", t.adapt_max_dv_t},
                              {"sum_dv", t.adapt_sum_dv},
                              {"set_apart_max_dv", t.adapt_apart_max_dv},
                              {"set_apart_max_dv_t", t.adapt_apart_max_dv_t},
                              {"set_apart_sum_dv", t.adapt_apart_sum_dv},
                              {"max_mismatch", t.adapt_max_mismatch},
                              {"max_mismatch_t", t.adapt_max_mismatch_t},
                              {"sum_mismatch", t.adapt_sum_mismatch}};
    tj["robust_term"] = activity_json(t.robust);
    if (std::isfinite(t.worst_excess)) tj["worst_excess_over_tolerance"] = t.worst_excess;
    if (t.status == SimulationStatus::ok) tj["metrics"] = metrics_json(t.metrics);
    trs.push_back(tj);
  }
  j["trajectories"] = trs;
  j["simulations"] = r.simulations;
  j["wall_time_s"] = r.wall_time_s;
  return j;
}

std::string switches_csv(const VerificationReport& r) {
  std::string os = "trajectory,t,sigma_from,sigma_to,V_minus,V_impact,V_plus,dV,dV_impact,dV_reference,dV_flow,t_reference,violated\n";
  // Each value with the significant digits the column has always had (io's number_text).
  auto put = [&os](double v, int digits) { os += ',' + number_text(v, digits); };
  for (const TrajectoryReport& t : r.trajectories)
    for (const SwitchCheck& s : t.switches) {
      os += std::to_string(t.index);
      put(s.t, 10), put(s.sigma_from, 6), put(s.sigma_to, 6);
      for (double v : {s.v_minus, s.v_impact, s.v_plus}) put(v, 10);
      for (double v : {s.dv, s.dv_impact, s.dv_reference, s.dv_flow}) put(v, 6);
      put(s.t_reference, 10);
      os += s.violated ? ",1\n" : ",0\n";
    }
  return os;
}

namespace {

/// One trajectory's block of the text report: its start, every switch, the
/// flow, the adaptation steps, the robust term, the sequence, the ultimate bound.
void trajectory_text(std::ostream& os, const TrajectoryReport& t) {
  os << "trajectory " << t.index << (t.index == 0 ? " (nominal)" : "") << ": q0=" << vec_text(t.initial.q_rad)
     << " dq0=" << vec_text(t.initial.dq_rad_per_s) << " Bhat0=" << vec_text(t.initial.bhat0) << "\n";
  if (t.status != SimulationStatus::ok) {
    os << "  SIMULATION FAILED (" << to_string(t.status) << "): " << t.message << "\n";
    return;
  }
  os << "  B used in V = " << vec_text(t.bound) << " N m\n";
  os << "  switches:        t [s]  sigma     V-          V+          dV      dV(impact)  dV(reference)\n";
  for (const SwitchCheck& s : t.switches) {
    char b[256];
    std::snprintf(b, sizeof b, "    %s %12.6f  %g->%g  %10.5g  %10.5g  %+10.3e  %+10.3e  %+10.3e\n", s.violated ? "!" : " ", s.t,
                  s.sigma_from, s.sigma_to, s.v_minus, s.v_plus, s.dv, s.dv_impact, s.dv_reference);
    os << b;
  }
  int jumps = 0;
  double worst = 0.0, worst_t = 0.0;
  for (const auto& x : t.reference_jumps)
    if (x.dqd_jump > 1e-9) {
      ++jumps;
      if (x.dv > worst) worst = x.dv, worst_t = x.t;
    }
  os << "  reference events apart from switches: " << t.reference_jumps.size() << " (" << jumps
     << " with a velocity jump; largest dV " << fmt("%+.3e", worst) << " at t=" << fmt("%.4f", worst_t) << ")\n";
  os << "  flow (Bhat held at Bhat_k): largest rise of V between events " << fmt("%+.3e", t.flow_max_rise) << " at t=" << fmt("%.4f", t.flow_max_rise_t)
     << "; judged (with the adaptation shares that lower V) " << fmt("%+.3e", t.flow_max_net_rise) << " at t=" << fmt("%.4f", t.flow_max_net_rise_t)
     << (t.flow_ok ? "  ok" : "  VIOLATED") << "\n";
  os << "  Vdot <= -kd se'se: largest excess " << fmt("%+.3e", t.vdot_max_excess) << " at t=" << fmt("%.4f", t.vdot_max_excess_t)
     << (t.vdot_ok ? "  ok" : "  VIOLATED") << "\n";
  if (t.adapt_steps > 0)
    os << "  adaptation steps (Bhat_k -> Bhat_k+1, apart from the flow; reported): " << t.adapt_steps << ", largest dV "
       << fmt("%+.3e", t.adapt_max_dv) << " at t=" << fmt("%.4f", t.adapt_max_dv_t) << ", sum " << fmt("%+.3e", t.adapt_sum_dv)
       << "; set apart from the flow (the shares raising V, Bhat >= B): largest " << fmt("%+.3e", t.adapt_apart_max_dv)
       << " at t=" << fmt("%.4f", t.adapt_apart_max_dv_t) << ", sum " << fmt("%+.3e", t.adapt_apart_sum_dv)
       << "; beyond the continuous-time cancellation: largest " << fmt("%+.3e", t.adapt_max_mismatch) << " at t="
       << fmt("%.4f", t.adapt_max_mismatch_t) << ", sum " << fmt("%+.3e", t.adapt_sum_mismatch) << "\n";
  else
    os << "  adaptation steps: none (Bhat constant)\n";
  os << "  robust term: " << activity_text(t.robust) << "\n";
  os << "  switching sequence (V+ at successive switches): largest rise " << fmt("%+.3e", t.sequence_max_rise)
     << (t.sequence_ok ? "  ok" : "  VIOLATED") << "\n";
  os << "  ultimate bound |e| <= |e(t_e)| exp(-gamma (t - t_e)) + eps/gamma, |de| <= gamma |e| + eps while |s| <= eps: entered at t="
     << vec_text(t.ub_t_enter) << ", held at " << vec_text(t.ub_held_share, "%.3f") << " of the samples in the layer, largest excess "
     << vec_text(t.ub_excess, "%+.3e") << " rad at t=" << vec_text(t.ub_excess_t, "%.4f") << (t.ub_ok ? "  ok" : "  FAILS") << "\n";
}

/// The assumptions' block of the text report.
void assumptions_text(std::ostream& os, const VerificationReport& r) {
  const AssumptionReport& a = r.assumptions;
  os << "\nassumptions:\n";
  os << "  MB >= B (Theorems 2, 3): MB=" << vec_text(a.mb) << " max B=" << vec_text(a.bound_max) << " margin="
     << vec_text(a.mb_margin) << (a.mb_ok ? "  holds" : "  FAILS") << "\n";
  os << "  kd >= 0: " << (a.kd_ok ? "holds" : "FAILS") << "\n";
  os << "  ultimate bound on every trajectory: " << (a.ub_ok ? "holds" : "FAILS") << "\n";
  os << "  reference continuity (dqd continuous): " << a.reference_velocity_jumps << " velocity jumps"
     << (a.reference_continuous ? "  holds" : "  FAILS") << "\n";
  os << "  plant model: " << a.plant.message << "\n";
  os << "  controller model: " << a.controller_model.message << "\n";
}

}  // namespace

std::string report_text(const Scenario& sc, const VerificationReport& r, bool all) {
  std::ostringstream os;
  os << to_string(r.verdict);
  if (r.verdict == Verdict::verified && !r.robust.active) os << " (vacuous: the robust term never acted)";
  if (!r.violated_checks.empty()) {
    os << ": " << joined(r.violated_checks, ", ");
  }
  os << "\n";
  for (const auto& n : r.notes) os << "  note: " << n << "\n";
  os << "scenario " << sc.name << " (" << sc.source << "), " << to_string(sc.controller.type) << " gamma=" << sc.controller.gamma
     << " epsilon=" << sc.controller.epsilon << " kd=" << sc.controller.kd << " eta=" << sc.controller.eta
     << " MB=" << vec_text(sc.controller.mb) << "\n";
  os << "tolerance: a rise of V counts if > " << r.tol_abs << " J + " << r.tol_rel << " (1/2 z'Mz); " << r.simulations
     << " trajectories (nominal + " << r.options.trajectories << ", seed " << r.options.seed << "), "
     << fmt("%.2f", r.wall_time_s) << " s\n\n";
  for (const TrajectoryReport& t : r.trajectories) {
    const bool interesting = t.index == 0 || all || t.status != SimulationStatus::ok;
    if (!interesting) continue;
    trajectory_text(os, t);
  }
  if (!all) {
    int bad = 0;
    for (const TrajectoryReport& t : r.trajectories)
      if (t.index > 0 && t.violation_score() > 0) ++bad;  // beyond tolerance
    os << "(" << r.trajectories.size() - 1 << " perturbed trajectories, " << bad
       << " with a rise of V beyond tolerance; without --brief each is printed; report.json has all)\n";
  }
  os << "\nrobust term over all trajectories (acted on " << r.robust_active_trajectories << " of " << r.trajectories.size()
     << "): " << activity_text(r.robust) << "\n";
  assumptions_text(os, r);
  return os.str();
}

}  // namespace switchtune
