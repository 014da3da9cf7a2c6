#include "switchtune/verification/verifier.hpp"

#include <Eigen/LU>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <random>
#include <sstream>
#include <thread>

#include "switchtune/core/metrics.hpp"
#include "switchtune/core/workers.hpp"
#include "switchtune/verification/lyapunov.hpp"

namespace switchtune {

bool VerifierOptions::IsValid(std::string* why) const {
  std::ostringstream s;
  if (trajectories < 0 || trajectories > 100000) s << "--trajectories: " << trajectories << ": must be in [0, 100000]";
  else if (!(tol_abs >= 0.0) || !std::isfinite(tol_abs)) s << "--tol: " << tol_abs << ": must be >= 0";
  else if (!(tol_rel >= 0.0) || !std::isfinite(tol_rel)) s << "--tol-rel: " << tol_rel << ": must be >= 0";
  else if (!(box_position_m >= 0.0)) s << "--box-position: " << box_position_m << ": must be >= 0";
  else if (!(box_velocity_m_per_s >= 0.0)) s << "--box-velocity: " << box_velocity_m_per_s << ": must be >= 0";
  else if (threads < 0) s << "--threads: " << threads << ": must be >= 0";
  else if (bound) {
    for (double b : *bound)
      if (!(b >= 0.0) || !std::isfinite(b)) {
        s << "--bound: " << b << ": every entry must be >= 0";
        break;
      }
  }
  if (s.str().empty()) return true;
  if (why) *why = s.str();
  return false;
}

namespace {

std::vector<double> to_std(const Vec& v) { return std::vector<double>(v.data(), v.data() + v.size()); }

// The robust term's activity along a trace: s_eps as the controller computed
// it (Sample::se_meas; its sgn is what the law applies), s of the true state.
RobustActivity robust_activity(const Trace& trace, const ControllerParameters& cp) {
  RobustActivity a;
  const int n = trace.n;
  a.max_abs_s.assign(n, 0.0);
  a.active_share.assign(n, 0.0);
  a.bhat_min.assign(n, std::numeric_limits<double>::infinity());
  a.bhat_max.assign(n, -std::numeric_limits<double>::infinity());
  std::vector<long> active(n, 0);
  long any = 0, any_true = 0;
  for (const Sample& s : trace.samples) {
    bool some = false;
    any_true += (s.se.array() != 0.0).any() ? 1 : 0;
    for (int i = 0; i < n; ++i) {
      a.max_abs_s[i] = std::max(a.max_abs_s[i], std::abs(s.s[i]));
      if (s.se_meas[i] != 0.0) ++active[i], some = true;
      a.bhat_min[i] = std::min(a.bhat_min[i], s.bhat[i]);
      a.bhat_max[i] = std::max(a.bhat_max[i], s.bhat[i]);
    }
    if (some) ++any;
  }
  a.samples = static_cast<long>(trace.samples.size());
  a.max_s_over_epsilon.resize(n);
  for (int i = 0; i < n; ++i) {
    a.max_s_over_epsilon[i] = cp.epsilon > 0.0 ? a.max_abs_s[i] / cp.epsilon : std::numeric_limits<double>::infinity();
    a.active_share[i] = a.samples ? static_cast<double>(active[i]) / a.samples : 0.0;
    if (a.bhat_max[i] > a.bhat_min[i]) a.adapted = true;
  }
  a.active_share_any = a.samples ? static_cast<double>(any) / a.samples : 0.0;
  a.true_active_share_any = a.samples ? static_cast<double>(any_true) / a.samples : 0.0;
  a.active = any > 0;
  return a;
}

// int_0^h max(0, |s(t)| - eps) dt for s linear from sa to sb: the integral of
// |z| over a piece, exact where z enters or leaves the dead zone inside it (a
// trapezoid over |z| overestimates it there by up to half the piece).
double dead_zone_integral(double sa, double sb, double eps, double h) {
  auto g = [eps](double x) { return std::max(0.0, std::abs(x) - eps); };
  auto G = [eps](double x) {  // antiderivative of g, odd, G(0) = 0
    const double d = std::max(0.0, std::abs(x) - eps);
    return (x < 0.0 ? -0.5 : 0.5) * d * d;
  };
  const double ds = sb - sa;
  if (std::abs(ds) <= 1e-9 * (std::abs(sa) + std::abs(sb) + eps)) return 0.5 * h * (g(sa) + g(sb));
  return h * (G(sb) - G(sa)) / ds;
}

// Combine per-trajectory activities: maxima, sample-weighted shares, widest range.
void add_activity(RobustActivity& total, const RobustActivity& a) {
  const std::size_t n = a.max_abs_s.size();
  if (total.samples == 0) {
    total = a;
    return;
  }
  const double w0 = static_cast<double>(total.samples), w1 = static_cast<double>(a.samples), w = w0 + w1;
  for (std::size_t i = 0; i < n; ++i) {
    total.max_abs_s[i] = std::max(total.max_abs_s[i], a.max_abs_s[i]);
    total.max_s_over_epsilon[i] = std::max(total.max_s_over_epsilon[i], a.max_s_over_epsilon[i]);
    total.active_share[i] = w > 0 ? (total.active_share[i] * w0 + a.active_share[i] * w1) / w : 0.0;
    total.bhat_min[i] = std::min(total.bhat_min[i], a.bhat_min[i]);
    total.bhat_max[i] = std::max(total.bhat_max[i], a.bhat_max[i]);
  }
  total.active_share_any = w > 0 ? (total.active_share_any * w0 + a.active_share_any * w1) / w : 0.0;
  total.true_active_share_any = w > 0 ? (total.true_active_share_any * w0 + a.true_active_share_any * w1) / w : 0.0;
  total.samples += a.samples;
  total.active = total.active || a.active;
  total.adapted = total.adapted || a.adapted;
}

}  // namespace

std::vector<InitialCondition> draw_initial_conditions(const Scenario& sc, const VerifierOptions& opt) {
  const SystemModel sys = build_system(sc);
  const InitialState nominal = initial_state(sc);
  const int n = sys.plant.dof();
  std::vector<InitialCondition> out;
  const JointReference r0 = sys.reference.joint(0.0);
  InitialCondition ic0;
  ic0.q_rad = to_std(nominal.q ? *nominal.q : r0.q);
  ic0.dq_rad_per_s = to_std(nominal.dq.size() ? nominal.dq : Vec(Vec::Zero(n)));
  ic0.bhat0 = sc.controller.bhat0;
  out.push_back(ic0);
  std::mt19937_64 rng(opt.seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0), u01(0.0, 1.0);
  for (int k = 0; k < opt.trajectories; ++k) {
    const double du = opt.box_position_m * u(rng);
    const double v = opt.box_velocity_m_per_s * u(rng);
    std::vector<double> share(n);
    for (int i = 0; i < n; ++i) share[i] = u01(rng);
    InitialCondition ic;
    if (!initial_condition_in_box(sc, sys, du, v, share, ic))
      throw InputError("verifier: initial-state box: an offset of " + std::to_string(du) +
                       " m along the start segment is out of reach; reduce --box-position");
    out.push_back(ic);
  }
  return out;
}

namespace {

// What every step of check_lyapunov reads: the system, the controller's
// parameters, the bound B used in V and the options' tolerances.
struct LyapunovContext {
  const SystemModel& sys;
  const ControllerParameters& cp;
  const Vec& bound;
  const VerifierOptions& opt;
  bool adaptive;  ///< the bound term (Bhat - B)^2 / 2 eta is part of V
  Vec mb;         ///< MB per joint (adaptive laws only)
  // The relative tolerance applies to the kinetic part 1/2 z'Mz only: the
  // bound term (Bhat - B)^2 / 2 eta carries no integration error and does not
  // change across an event, so scaling with it would make the verdict depend
  // on an arbitrary constant (the bound).
  double tol(double v_kinetic) const { return opt.tol_abs + opt.tol_rel * std::abs(v_kinetic); }
  double V(const Vec& q, const Vec& dq, const JointReference& r, const Vec& bhat) const {
    return lyapunov_value(sys, q, dq, r.q, r.dq, bhat, bound);
  }
  double Vkin(const Vec& q, const Vec& dq, const JointReference& r) const { return lyapunov_kinetic(sys, q, dq, r.q, r.dq); }
  // The bound term of V (lyapunov_value adds it to the kinetic part the same way).
  double bound_term(const Vec& bhat) const { return adaptive ? (bhat - bound).squaredNorm() / (2.0 * cp.eta) : 0.0; }
};

// The reference event not yet grouped that lies nearest the switch `e`, within
// `window`; events.size() if none.
std::size_t nearest_reference_event(const std::vector<Event>& events, const std::vector<char>& grouped, const Event& e,
                                    double window) {
  std::size_t best = events.size();
  for (std::size_t j = 0; j < events.size(); ++j)
    if (events[j].kind == EventKind::reference && !grouped[j] && std::abs(events[j].t - e.t) <= window &&
        (best == events.size() || std::abs(events[j].t - e.t) < std::abs(events[best].t - e.t)))
      best = j;
  return best;
}

// The jump of V across the switch `e` and the reference event `r` grouped with
// it (nullptr if none), judged against the tolerance; `kin_plus` gets the
// kinetic part of V just after both.
SwitchCheck switch_jump(const LyapunovContext& c, const Event& e, const Event* r, double* kin_plus) {
  SwitchCheck sw;
  sw.t = e.t;
  sw.sigma_from = e.from;
  sw.sigma_to = e.to;
  if (r) sw.t_reference = r->t;
  // Each jump at its own event's state; the reference is continuous at the
  // switch instant unless a vertex falls exactly there (then left/right limits).
  const JointReference rs_minus = c.sys.reference.joint_left(e.t), rs_plus = c.sys.reference.joint(e.t);
  const double vs_minus = c.V(e.q, e.dq_minus, rs_minus, e.bhat);
  const double vs_plus = c.V(e.q, e.dq_plus, rs_plus, e.bhat);
  double kin_minus = c.Vkin(e.q, e.dq_minus, rs_minus);
  *kin_plus = c.Vkin(e.q, e.dq_plus, rs_plus);
  sw.dv_impact = vs_plus - vs_minus;
  if (r) {
    const JointReference rr_minus = c.sys.reference.joint_left(r->t), rr_plus = c.sys.reference.joint(r->t);
    const double vr_minus = c.V(r->q, r->dq_minus, rr_minus, r->bhat);
    const double vr_plus = c.V(r->q, r->dq_plus, rr_plus, r->bhat);
    sw.dv_reference = vr_plus - vr_minus;
    sw.v_minus = (r->t < e.t) ? vr_minus : vs_minus;
    sw.v_plus = (r->t < e.t) ? vs_plus : vr_plus;
    if (r->t < e.t) kin_minus = c.Vkin(r->q, r->dq_minus, rr_minus);
    else *kin_plus = c.Vkin(r->q, r->dq_plus, rr_plus);
  } else {
    sw.v_minus = vs_minus;
    sw.v_plus = vs_plus;
  }
  sw.v_impact = sw.v_minus + sw.dv_impact;
  sw.dv = sw.v_plus - sw.v_minus;
  sw.dv_flow = sw.dv - sw.dv_impact - sw.dv_reference;
  sw.tolerance = c.tol(kin_minus);
  sw.violated = sw.dv > sw.tolerance;
  return sw;
}

// 1. Across every constraint switch (with any reference event within
// `window`, marked in `grouped`), and 2. the switching sequence: V after
// successive switches non-increasing.
void check_switches(const LyapunovContext& c, const std::vector<Event>& events, double window, std::vector<char>& grouped,
                    TrajectoryReport& tr) {
  double prev_vplus = std::numeric_limits<double>::quiet_NaN(), prev_vplus_kin = 0.0;
  for (std::size_t i = 0; i < events.size(); ++i) {
    const Event& e = events[i];
    if (e.kind != EventKind::constraint_switch) continue;
    const std::size_t best = nearest_reference_event(events, grouped, e, window);
    if (best < events.size()) grouped[best] = 1;
    double kin_plus = 0.0;
    const SwitchCheck sw = switch_jump(c, e, best < events.size() ? &events[best] : nullptr, &kin_plus);
    tr.worst_excess = std::max(tr.worst_excess, sw.dv - sw.tolerance);
    if (tr.switches.empty() || sw.dv > tr.switch_max_dv) {
      tr.switch_max_dv = sw.dv;
      tr.switch_max_dv_t = sw.t;
    }
    if (sw.violated) tr.switch_ok = false;
    if (!std::isnan(prev_vplus)) {
      const double rise = sw.v_plus - prev_vplus;
      if (rise > tr.sequence_max_rise) {
        tr.sequence_max_rise = rise;
        tr.sequence_max_rise_t = sw.t;
      }
      if (rise > c.tol(prev_vplus_kin)) tr.sequence_ok = false;
      tr.worst_excess = std::max(tr.worst_excess, rise - c.tol(prev_vplus_kin));
    }
    prev_vplus = sw.v_plus;
    prev_vplus_kin = kin_plus;
    tr.switches.push_back(sw);
  }
}

// 3. Reference events not grouped with a switch: their own Delta V.
void check_reference_jumps(const LyapunovContext& c, const std::vector<Event>& events, const std::vector<char>& grouped,
                           TrajectoryReport& tr) {
  for (std::size_t j = 0; j < events.size(); ++j) {
    const Event& e = events[j];
    if (e.kind != EventKind::reference || grouped[j]) continue;
    ReferenceJumpCheck rj;
    rj.t = e.t;
    rj.from_leg = static_cast<int>(e.from);
    rj.to_leg = static_cast<int>(e.to);
    const JointReference rm = c.sys.reference.joint_left(e.t), rp = c.sys.reference.joint(e.t);
    rj.v_minus = c.V(e.q, e.dq_minus, rm, e.bhat);
    rj.v_plus = c.V(e.q, e.dq_plus, rp, e.bhat);
    rj.dv = rj.v_plus - rj.v_minus;
    rj.dqd_jump = (e.dqd_plus - e.dqd_minus).norm();
    tr.reference_jumps.push_back(rj);
  }
}

// A state of the flow check: V, z'z and the kinetic part of V at t.
struct FlowPoint {
  double t, v, z2, kin;
  Vec s, z;  // s and z = s_eps (T3) or s (T1, T2)
};

// z: the error the proof damps, s_eps for T3, s for T1/T2.
FlowPoint flow_point(const LyapunovContext& c, double t, const Vec& q, const Vec& dq, const JointReference& r, const Vec& bhat) {
  Vec s = (dq - r.dq) + c.cp.gamma * (q - r.q);
  Vec z = (c.cp.type == ControllerType::robust_adaptive) ? boundary_layer_error(s, c.cp.epsilon) : s;
  const double kin = c.Vkin(q, dq, r);
  const double z2v = z.squaredNorm();
  return FlowPoint{t, kin + c.bound_term(bhat), z2v, kin, std::move(s), std::move(z)};
}

// 4a. One piece a -> b of the flow. What the flow checks judge: the flow share
// (Bhat held at Bhat_k) plus the adaptation step's per-joint shares that lower
// V (Bhat_k,i < B_i). The shares that raise V (Bhat_k,i >= B_i) are set apart
// and reported: in continuous time the flow's -Bhat o sgn(z) term cancels them
// exactly, the digital step overshoots that by (Bhat_k - B)(Ts |z_k| - int |z|
// dt) + eta/2 (Ts z_k)^2 = O(Ts) (issue 18). The lowering shares stay with the
// flow, where they always were: there the flow share alone may rise by up to
// (B_i - Bhat_i) int |z_i| dt (the constraint torque against an
// under-estimated bound), which Theorem 3 cancels with exactly them.
// `credit` is that sum (<= 0), nonzero only on the piece ending at t_k+1.
void check_flow_piece(const LyapunovContext& c, const FlowPoint& a, const FlowPoint& b, double credit, TrajectoryReport& tr) {
  const double dv = b.v - a.v;
  const double tl = c.tol(a.kin);
  const double judged = dv + credit;
  if (dv > tr.flow_max_rise) {
    tr.flow_max_rise = dv;
    tr.flow_max_rise_t = a.t;
  }
  if (judged > tr.flow_max_net_rise) {
    tr.flow_max_net_rise = judged;
    tr.flow_max_net_rise_t = a.t;
  }
  if (judged > tl) tr.flow_ok = false;
  tr.worst_excess = std::max(tr.worst_excess, judged - tl);
  // Vdot <= -kd z'z, integrated over the piece by the trapezoidal rule.
  const double excess = judged + c.cp.kd * (b.t - a.t) * 0.5 * (a.z2 + b.z2);
  if (excess > tr.vdot_max_excess) {
    tr.vdot_max_excess = excess;
    tr.vdot_max_excess_t = a.t;
  }
  if (excess > tl) tr.vdot_ok = false;
  tr.worst_excess = std::max(tr.worst_excess, excess - tl);
}

// 4b. The adaptation step Bhat_k -> Bhat_k+1 at t_k+1 = t1: exact (no
// integration error in the bound term), against its continuous-time
// counterpart over the interval (`int_abs_z`: the integral of |z_i| over it);
// `raising`: the step's per-joint shares that raise V, set apart.
void record_adaptation_step(const LyapunovContext& c, const Vec& bk, const Vec& bk1, const Vec& int_abs_z, double raising, double t1,
                            TrajectoryReport& tr) {
  const double dv_adapt = c.bound_term(bk1) - c.bound_term(bk);
  // Its continuous-time counterpart: (1/eta) sum (Bhat_i - B_i) dBhat_i/dt with
  // dBhat_i/dt = eta |z_i| (0 at the projection, Bhat_i = MB_i), integrated over
  // the interval with Bhat held at Bhat_k. Theorem 3's proof cancels it exactly
  // against the -Bhat o sgn(z) term of the flow; the digital law's step differs
  // from it by (Bhat_k - B) (Ts |z_k| - int |z| dt) + eta/2 (Ts z_k)^2 = O(Ts).
  double counterpart = 0.0;
  for (int i = 0; i < static_cast<int>(c.bound.size()); ++i)
    if (bk[i] < c.mb[i]) counterpart += (bk[i] - c.bound[i]) * int_abs_z[i];
  const double mismatch = dv_adapt - counterpart;
  ++tr.adapt_steps;
  tr.adapt_sum_dv += dv_adapt;
  tr.adapt_apart_sum_dv += raising;
  if (raising > tr.adapt_apart_max_dv) {
    tr.adapt_apart_max_dv = raising;
    tr.adapt_apart_max_dv_t = t1;
  }
  tr.adapt_sum_mismatch += mismatch;
  if (tr.adapt_steps == 1 || dv_adapt > tr.adapt_max_dv) {
    tr.adapt_max_dv = dv_adapt;
    tr.adapt_max_dv_t = t1;
  }
  if (tr.adapt_steps == 1 || mismatch > tr.adapt_max_mismatch) {
    tr.adapt_max_mismatch = mismatch;
    tr.adapt_max_mismatch_t = t1;
  }
}

// 4. The flow between events, piece by piece: every sample interval, and
// inside an interval that holds events, t_k -> t_e- and t_e+ -> t_k+1 from
// the states the events store (the jumps themselves are checked in 1 and 3).
// Bhat is held at Bhat_k over the whole interval (the controller applies
// Bhat_k on [t_k, t_k+1)); the digital adaptation step Bhat_k -> Bhat_k+1 at
// t_k+1 is a discrete update with its own Delta V share (SPEC section 6,
// item 2), checked apart from the flow: V_k+1 - V_k = [V(x_k+1, Bhat_k) -
// V(x_k, Bhat_k)] (flow) + [V(x_k+1, Bhat_k+1) - V(x_k+1, Bhat_k)] (adaptation).
void check_flow(const LyapunovContext& c, const Trace& trace, TrajectoryReport& tr) {
  const auto& events = trace.events;
  const int n = static_cast<int>(c.bound.size());
  const double z_eps = (c.cp.type == ControllerType::robust_adaptive) ? c.cp.epsilon : 0.0;
  const auto& smp = trace.samples;
  std::size_t ev = 0;
  FlowPoint next_start{};
  for (std::size_t k = 0; k + 1 < smp.size(); ++k) {
    const double t0 = smp[k].t, t1 = smp[k + 1].t;
    const Vec& bk = smp[k].bhat;
    while (ev < events.size() && events[ev].t <= t0) ++ev;
    if (k == 0) {
      const JointReference r0{smp[0].qd, smp[0].dqd, smp[0].ddqd, smp[0].pd, 0};
      next_start = flow_point(c, t0, smp[0].q, smp[0].dq, r0, bk);
    }
    FlowPoint a = std::move(next_start);
    Vec int_abs_z = Vec::Zero(n);  // integral of |z_i| over [t_k, t_k+1], piecewise
    auto piece = [&](const FlowPoint& from, const FlowPoint& to, double credit) {
      check_flow_piece(c, from, to, credit, tr);
      for (int i = 0; i < n; ++i) int_abs_z[i] += dead_zone_integral(from.s[i], to.s[i], z_eps, to.t - from.t);
    };
    bool had_event = false;
    for (; ev < events.size() && events[ev].t <= t1; ++ev) {
      const Event& e = events[ev];
      const JointReference rm = c.sys.reference.joint_left(e.t), rp = c.sys.reference.joint(e.t);
      // With Bhat_k: an event at t_k+1 emitted by the next sample step already holds Bhat_k+1.
      const FlowPoint em = flow_point(c, e.t, e.q, e.dq_minus, rm, bk);
      piece(a, em, 0.0);
      a = flow_point(c, e.t, e.q, e.dq_plus, rp, bk);
      had_event = true;
    }
    const JointReference r1{smp[k + 1].qd, smp[k + 1].dqd, smp[k + 1].ddqd, smp[k + 1].pd, 0};
    FlowPoint end = flow_point(c, t1, smp[k + 1].q, smp[k + 1].dq, r1, bk);
    // The adaptation step's share per joint (exact: the bound term carries no integration error).
    const Vec& bk1 = smp[k + 1].bhat;
    double lowering = 0.0, raising = 0.0;
    if (c.adaptive)
      for (int i = 0; i < n; ++i) {
        const double share =
            ((bk1[i] - c.bound[i]) * (bk1[i] - c.bound[i]) - (bk[i] - c.bound[i]) * (bk[i] - c.bound[i])) / (2.0 * c.cp.eta);
        (share < 0.0 ? lowering : raising) += share;
      }
    piece(a, end, lowering);
    if (had_event) ++tr.flow_event_intervals;
    // The next interval starts at the same state with Bhat_k+1.
    next_start = std::move(end);
    next_start.v = next_start.kin + c.bound_term(bk1);
    if (!c.adaptive || (bk1.array() == bk.array()).all()) continue;
    record_adaptation_step(c, bk, bk1, int_abs_z, raising, t1, tr);
  }
}

// 5. Ultimate bound of Theorem 3, from the run's metrics.
void check_ultimate_bound(TrajectoryReport& tr) {
  tr.ub_t_enter = tr.metrics.ub_t_enter;
  tr.ub_held_share = tr.metrics.ub_held_share;
  tr.ub_excess = tr.metrics.ub_excess;
  tr.ub_excess_t = tr.metrics.ub_excess_t;
  for (std::size_t i = 0; i < tr.ub_t_enter.size(); ++i)
    if (tr.ub_t_enter[i] < 0.0 || tr.ub_held_share[i] < 1.0) tr.ub_ok = false;
}

}  // namespace

TrajectoryReport check_lyapunov(const SystemModel& sys, const SimulationOptions& sim, const MetricsOptions& metrics,
                                Trace& trace, const VerifierOptions& opt) {
  TrajectoryReport tr;
  const ControllerParameters& cp = sys.law.parameters();
  const Vec run_b = run_bound(trace);
  const Vec bound = lyapunov_bound(trace, opt.bound);  // the one bound policy (lyapunov.hpp)
  tr.run_bound = to_std(run_b);
  tr.bound = to_std(bound);
  fill_lyapunov(sys, bound, trace);
  tr.metrics = compute_metrics(trace, cp.gamma, cp.epsilon, metrics, sim.control_rate_hz);
  tr.robust = robust_activity(trace, cp);
  const bool adaptive = cp.type == ControllerType::adaptive || cp.type == ControllerType::robust_adaptive;
  const Vec mb = adaptive ? Vec(Eigen::Map<const Eigen::VectorXd>(cp.mb.data(), static_cast<long>(cp.mb.size()))) : Vec();
  const LyapunovContext c{sys, cp, bound, opt, adaptive, mb};
  const double ts = 1.0 / sim.control_rate_hz;
  const double window = opt.group_window_s < 0.0 ? ts : opt.group_window_s;
  std::vector<char> grouped(trace.events.size(), 0);
  check_switches(c, trace.events, window, grouped, tr);  // 1 and 2
  check_reference_jumps(c, trace.events, grouped, tr);   // 3
  check_flow(c, trace, tr);                              // 4
  check_ultimate_bound(tr);                              // 5
  return tr;
}

TrajectoryReport check_trajectory(const Scenario& sc_in, const InitialCondition& ic, int index, const VerifierOptions& opt) {
  Scenario sc = with_initial(sc_in, ic);
  sc.simulation.integrator.kind = IntegratorKind::accurate;
  const SystemModel sys = build_system(sc);
  SimulationResult res;
  try {
    res = simulate(sys, sc.simulation, initial_state(sc));
  } catch (const InputError& e) {
    throw InputError(with_source(sc, e.what()));
  }
  TrajectoryReport tr;
  if (res.ok()) tr = check_lyapunov(sys, sc.simulation, sc.metrics, res.trace, opt);
  tr.index = index;
  tr.initial = ic;
  tr.status = res.status;
  tr.message = res.message;
  tr.t_fail = res.t_fail;
  return tr;
}

namespace {

// The steps of assess, in their order.

/// The assumptions over the checked trajectories (MB >= B, kd >= 0, the
/// ultimate bound, reference continuity, P1/P2), the robust term's activity
/// summed over them, and which trajectory first failed to simulate.
void assess_assumptions(const SystemModel& sys, const ControllerParameters& controller, VerificationReport& rep) {
  const int n = sys.plant.dof();
  rep.simulation_failed = false;
  rep.failed_trajectory = -1;
  rep.assumptions = AssumptionReport{};
  rep.robust = RobustActivity{};
  rep.robust_active_trajectories = 0;
  AssumptionReport& as = rep.assumptions;
  as.mb = controller.mb;
  as.bound_max.assign(n, 0.0);
  for (const TrajectoryReport& t : rep.trajectories) {
    if (t.status != SimulationStatus::ok) {
      if (!rep.simulation_failed) rep.failed_trajectory = t.index;
      rep.simulation_failed = true;
      continue;
    }
    for (int i = 0; i < n; ++i) as.bound_max[i] = std::max(as.bound_max[i], t.bound[i]);
    if (!t.ub_ok) as.ub_ok = false;
    add_activity(rep.robust, t.robust);
    if (t.robust.active) ++rep.robust_active_trajectories;
  }
  as.mb_margin.resize(n);
  for (int i = 0; i < n; ++i) {
    as.mb_margin[i] = as.mb[i] - as.bound_max[i];
    if (as.mb_margin[i] < 0.0) as.mb_ok = false;
  }
  as.kd_ok = controller.kd >= 0.0;
  for (const ReferenceJumpCheck& rj : rep.trajectories[0].reference_jumps)
    if (rj.dqd_jump > 1e-9) ++as.reference_velocity_jumps;
  for (const SwitchCheck& sw : rep.trajectories[0].switches) {
    if (sw.t_reference < 0.0) continue;
    const JointReference rm = sys.reference.joint_left(sw.t_reference), rp = sys.reference.joint(sw.t_reference);
    if ((rp.dq - rm.dq).norm() > 1e-9) ++as.reference_velocity_jumps;
  }
  as.reference_continuous = as.reference_velocity_jumps == 0;
  as.plant = check_model(sys.plant);
  as.controller_model = check_model(sys.law.model());
}

/// The checks that failed, on some simulated trajectory or among the assumptions.
std::vector<Check> violated_checks_of(const VerificationReport& rep) {
  auto any = [&](auto pred) {
    for (const TrajectoryReport& t : rep.trajectories)
      if (t.status == SimulationStatus::ok && pred(t)) return true;
    return false;
  };
  const AssumptionReport& as = rep.assumptions;
  std::vector<Check> v;
  if (any([](const TrajectoryReport& t) { return !t.switch_ok; })) v.push_back(Check::switch_delta_v);
  if (any([](const TrajectoryReport& t) { return !t.flow_ok; })) v.push_back(Check::flow_rise);
  if (any([](const TrajectoryReport& t) { return !t.vdot_ok; })) v.push_back(Check::vdot_bound);
  if (any([](const TrajectoryReport& t) { return !t.sequence_ok; })) v.push_back(Check::switch_sequence);
  if (!as.mb_ok) v.push_back(Check::mb_ge_bound);
  if (!as.kd_ok) v.push_back(Check::kd_nonnegative);
  if (!as.ub_ok) v.push_back(Check::ultimate_bound);
  if (!as.reference_continuous) v.push_back(Check::reference_continuity);
  if (!as.plant.p1_holds || !as.plant.p2_holds) v.push_back(Check::plant_model_p1_p2);
  if (!as.controller_model.p1_holds || !as.controller_model.p2_holds) v.push_back(Check::controller_model_p1_p2);
  return v;
}

/// The verdict: violated if a check failed, else inconclusive if a trajectory
/// did not simulate or none switched (with a note why), else verified.
void set_verdict(VerificationReport& rep) {
  int switches = 0;
  for (const TrajectoryReport& t : rep.trajectories) switches += static_cast<int>(t.switches.size());
  if (!rep.violated_checks.empty()) {
    rep.verdict = Verdict::violated;
  } else if (rep.simulation_failed) {
    rep.verdict = Verdict::inconclusive;
    rep.notes.push_back("trajectory " + std::to_string(rep.failed_trajectory) + " did not simulate");
  } else if (switches == 0) {
    rep.verdict = Verdict::inconclusive;
    rep.notes.push_back("no constraint switch happened on any trajectory: nothing to verify across switches");
  } else {
    rep.verdict = Verdict::verified;
  }
}

/// A verdict reached with the robust term silent judges only the kd part of
/// the proof (V is then the constant bound term): say so, whatever the verdict.
void add_robust_notes(VerificationReport& rep) {
  int simulated = 0;
  for (const TrajectoryReport& t : rep.trajectories) simulated += t.status == SimulationStatus::ok;
  if (simulated > 0 && !rep.robust.active)
    rep.notes.push_back(std::string(rep.verdict == Verdict::verified ? "vacuous: " : "") +
                        "the robust term never acted: s_eps = 0 on every sample of every trajectory and Bhat constant, "
                        "so V is the constant bound term and the adaptive part of Theorem 3's proof is not exercised");
  else if (simulated > 0 && rep.robust.true_active_share_any == 0.0)
    rep.notes.push_back("the robust term acted on sensor noise only: the true s_eps = 0 on every sample, so V's kinetic part "
                        "is 0 throughout and the flow checks judge the bound term alone");
  if (simulated > 0 && rep.robust.active && rep.robust_active_trajectories < simulated)
    rep.notes.push_back("the robust term acted on " + std::to_string(rep.robust_active_trajectories) + " of " +
                        std::to_string(simulated) + " trajectories only (on the others s_eps = 0 throughout)");
}

}  // namespace

void assess(const SystemModel& sys, const ControllerParameters& controller, VerificationReport& rep) {
  rep.notes.clear();
  assess_assumptions(sys, controller, rep);
  rep.violated_checks = violated_checks_of(rep);
  set_verdict(rep);
  add_robust_notes(rep);
}

VerificationReport verify(const Scenario& sc, const VerifierOptions& opt) {
  const auto wall0 = std::chrono::steady_clock::now();
  std::string why;
  if (!opt.IsValid(&why)) throw InputError(why);
  const SystemModel sys = build_system(sc);
  const int n = sys.plant.dof();
  if (opt.bound && static_cast<int>(opt.bound->size()) != n)
    throw InputError("--bound: needs " + std::to_string(n) + " entries (one per joint), got " + std::to_string(opt.bound->size()));
  const int hw = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const int nthreads = std::min<int>(opt.threads > 0 ? opt.threads : hw, opt.trajectories + 1);
  // Memory before any work (issue 10, class 3): each worker holds one trace at
  // a time; every trajectory's report keeps its switch and reference-jump
  // checks (about one switch per reference vertex, a guess stated as such).
  {
    const double samples = static_cast<double>(sc.simulation.last_sample() + 1);
    const double vertices = static_cast<double>(sampled_reference_events(sys.reference, sc.simulation).size());
    const double per_report = sizeof(TrajectoryReport) + vertices * (sizeof(SwitchCheck) + sizeof(ReferenceJumpCheck));
    const double bytes = nthreads * samples * kTraceBytesPerSample + (opt.trajectories + 1.0) * per_report;
    if (bytes > kMaxVerifierBytes) {
      std::ostringstream m;
      m << "--trajectories: " << opt.trajectories << ": " << opt.trajectories + 1 << " runs of " << samples << " samples and " << vertices
        << " reference events on " << nthreads << " threads would need about " << bytes / 1e9 << " GB (limit " << kMaxVerifierBytes / 1e9
        << " GB): use fewer trajectories or threads, or a shorter simulation.duration_s";
      throw InputError(m.str());
    }
  }
  VerificationReport rep;
  rep.options = opt;
  rep.tol_abs = opt.tol_abs;
  rep.tol_rel = opt.tol_rel;
  const std::vector<InitialCondition> ics = draw_initial_conditions(sc, opt);
  rep.trajectories.resize(ics.size());
  // Parallel over trajectories; each result lands at its own index, so the
  // report does not depend on the number of threads.
  std::atomic<std::size_t> next{0};
  std::vector<std::string> errors(ics.size());
  auto worker = [&] {
    for (std::size_t i; (i = next.fetch_add(1)) < ics.size();) {
      try {
        rep.trajectories[i] = check_trajectory(sc, ics[i], static_cast<int>(i), opt);
      } catch (const InputError& e) {
        errors[i] = e.what();
      } catch (const std::exception& e) {  // e.g. a SUNDIALS set-up failure: the simulation failed
        rep.trajectories[i].index = static_cast<int>(i);
        rep.trajectories[i].initial = ics[i];
        rep.trajectories[i].status = SimulationStatus::integrator_failure;
        rep.trajectories[i].message = e.what();
      }
    }
  };
  rep.threads_asked = nthreads;
  rep.threads_started = run_workers(nthreads, worker);
  for (std::size_t i = 0; i < errors.size(); ++i)
    if (!errors[i].empty()) throw InputError("trajectory " + std::to_string(i) + ": " + errors[i]);
  rep.simulations = static_cast<long>(ics.size());

  assess(sys, sc.controller, rep);
  rep.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return rep;
}

}  // namespace switchtune
