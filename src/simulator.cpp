#include "switchtune/simulator.hpp"

#include <chrono>
#include <Eigen/LU>

#include <cmath>
#include <sstream>

namespace switchtune {

std::string_view to_string(EventKind k) { return k == EventKind::reference ? "reference" : "switch"; }

std::string_view to_string(SimulationStatus s) {
  switch (s) {
    case SimulationStatus::ok: return "ok";
    case SimulationStatus::integrator_failure: return "integrator_failure";
    case SimulationStatus::nan_state: return "nan_state";
    case SimulationStatus::singular_configuration: return "singular_configuration";
    case SimulationStatus::event_storm: return "event_storm";
  }
  return "?";
}

bool SimulationOptions::IsValid(std::string* why) const {
  auto bad = [&](const char* field, double v, const char* rule) {
    if (why) {
      std::ostringstream s;
      s << "simulation." << field << ": " << v << ": " << rule;
      *why = s.str();
    }
    return false;
  };
  if (!(control_rate_hz > 0.0) || !std::isfinite(control_rate_hz)) return bad("control_rate_hz", control_rate_hz, "must be > 0");
  if (!(duration_s > 0.0) || !std::isfinite(duration_s)) return bad("duration_s", duration_s, "must be > 0");
  if (duration_s * control_rate_hz > 1e8) return bad("duration_s", duration_s, "too many control samples (> 1e8)");
  if (!(integrator.rtol >= 1e-14 && integrator.rtol < 1.0)) return bad("rtol", integrator.rtol, "must be in [1e-14, 1)");
  if (!(integrator.atol > 0.0)) return bad("atol", integrator.atol, "must be > 0");
  if (!(integrator.fast_step_s > 0.0)) return bad("fast_step_s", integrator.fast_step_s, "must be > 0");
  if (integrator.fast_order < 2 || integrator.fast_order > 8) return bad("fast_order", integrator.fast_order, "must be in [2, 8]");
  if (max_events_per_instant < 2) return bad("max_events_per_instant", max_events_per_instant, "must be >= 2");
  return true;
}

namespace {

std::string vec_str(const Vec& v) {
  std::ostringstream s;
  s.precision(6);
  s << "(";
  for (int i = 0; i < v.size(); ++i) s << (i ? ", " : "") << v[i];
  s << ")";
  return s.str();
}

double max_abs_phi(const Guide& guide, const Mode& mode, const Vec2& p) {
  double m = 0.0;
  for (int r = 0; r < guide.rows(mode); ++r) m = std::max(m, std::abs(guide.row_phi(mode, r, p)));
  return m;
}

// sigma_min(J)^2 relative to the arm's size: small near a kinematic singularity.
double singularity_measure(const Jac& j, double reach4) {
  const Eigen::Matrix2d jjt = j * j.transpose();
  return jjt.determinant() / reach4;
}
constexpr double kSingularThreshold = 1e-10;

}  // namespace

SimulationResult simulate(const SystemModel& sys, const SimulationOptions& opt, const InitialState& init) {
  const auto wall0 = std::chrono::steady_clock::now();
  std::string why;
  if (!opt.IsValid(&why)) throw InputError(why);
  const PlanarArm& arm = sys.plant;
  const Guide& guide = sys.guide;
  const int n = arm.dof();
  const double rate = opt.control_rate_hz;
  const double ts = 1.0 / rate;
  const long K = std::lround(opt.duration_s * rate);

  SimulationResult res;
  Trace& tr = res.trace;
  tr.n = n;
  tr.samples.reserve(K + 1);

  // --- initial state ---
  const JointReference ref0 = sys.reference.joint(0.0);
  Vec y(2 * n);
  const Vec q0 = init.q ? *init.q : ref0.q;
  const Vec dq0 = init.dq.size() ? init.dq : Vec(Vec::Zero(n));
  if (q0.size() != n || dq0.size() != n) throw InputError("initial: q_rad and dq_rad_per_s need " + std::to_string(n) + " entries");
  if (init.mode.segment < 0 || init.mode.segment >= guide.segment_count() ||
      (init.mode.corner && init.mode.segment + 1 >= guide.segment_count()))
    throw InputError("initial.sigma: " + std::to_string(init.mode.sigma()) + ": no such contact mode");
  // The initial state must be consistent with the active constraint(s).
  {
    const Vec2 p0 = arm.end_effector(q0);
    const double phi0 = max_abs_phi(guide, init.mode, p0);
    if (phi0 > 1e-6) {
      std::ostringstream s;
      s << "initial.q_rad: " << vec_str(q0) << ": puts the end effector at (" << p0.x() << ", " << p0.y() << "), "
        << phi0 << " m off the constraint of sigma = " << init.mode.sigma() << " (at most 1e-6 m)";
      throw InputError(s.str());
    }
    const double v0 = (constraint_rows(arm, guide, init.mode, q0) * dq0).cwiseAbs().maxCoeff();
    const double speed = (arm.jacobian(q0) * dq0).norm();
    if (v0 > 1e-6 + 1e-9 * speed) {
      std::ostringstream s;
      s << "initial.dq_rad_per_s: " << vec_str(dq0) << ": moves the end effector off the constraint of sigma = "
        << init.mode.sigma() << " at " << v0 << " m/s (at most 1e-6 m/s + 1e-9 of the speed; give a velocity tangent to it)";
      throw InputError(s.str());
    }
  }
  y << q0, dq0;
  Mode mode = init.mode;
  Vec bhat = sys.law.initial_bound();

  FlowContext ctx;
  ctx.arm = &arm;
  ctx.guide = &guide;
  ctx.mode = mode;
  ctx.tau = Vec::Zero(n);
  std::unique_ptr<FlowIntegrator> integ = make_integrator(opt.integrator, n, &ctx);
  SensorState sst = sys.sensors.initial_state();

  // Reference vertices within Reference::kSnap_s of a sample instant are that
  // instant (vertex times are sums of leg durations, samples are k / rate).
  std::vector<ReferenceEvent> ref_events = sys.reference.events(K * ts);
  for (ReferenceEvent& re : ref_events) {
    const double tk = std::round(re.t * rate) / rate;
    if (std::abs(re.t - tk) <= Reference::kSnap_s) re.t = tk;
  }
  std::size_t ref_idx = 0;
  const double restitution = guide.parameters().restitution;
  const double gamma = sys.law.parameters().gamma, eps = sys.law.parameters().epsilon;
  const bool t3 = sys.law.parameters().type == ControllerType::robust_adaptive;
  double reach = 0.0;
  for (double l : arm.parameters().link_length_m) reach += l;
  const double reach4 = std::pow(reach, 4);

  auto fail = [&](SimulationStatus st, double t, const std::string& msg) {
    res.status = st;
    res.t_fail = t;
    res.message = msg;
  };
  double last_event_t = -1.0;
  int events_same_instant = 0;
  auto note_event = [&](double t) {
    if (std::abs(t - last_event_t) <= 1e-9) {
      ++events_same_instant;
    } else {
      events_same_instant = 1;
      last_event_t = t;
    }
    return events_same_instant <= opt.max_events_per_instant;
  };
  auto switch_event = [&](double t, const Mode& from, const Mode& to, const Vec& dqm, const Vec& dqp) {
    Event ev;
    ev.t = t;
    ev.kind = EventKind::constraint_switch;
    ev.from = from.sigma();
    ev.to = to.sigma();
    ev.q = y.head(n);
    ev.dq_minus = dqm;
    ev.dq_plus = dqp;
    const JointReference rl = sys.reference.joint_left(t), rr = sys.reference.joint(t);
    ev.dqd_minus = rl.dq;
    ev.dqd_plus = rr.dq;
    ev.bhat = bhat;
    // The constraint torque peaks right after an impact, usually between two
    // samples: keep it so that the run's bound B does not depend on sampling.
    ev.f_plus = constrained_dynamics(arm, guide, to, ev.q, dqp, ctx.tau).f;
    tr.events.push_back(ev);
  };
  // Leave a corner if a released constraint would be pulling (guard < 0 now).
  auto corner_exit_now = [&](double t) {
    if (!mode.corner) return;
    double g[kGuardCount];
    guards(arm, guide, mode, y.head(n), y.tail(n), ctx.tau, g);
    const int which = (g[0] <= g[1]) ? 0 : 1;
    if (g[which] >= 0.0) return;
    const Mode from = mode;
    mode = Mode{which == 0 ? from.segment : from.segment + 1, false};
    switch_event(t, from, mode, y.tail(n), y.tail(n));
    ctx.mode = mode;
  };

  Vec qm, dqm, prev_tau;
  for (long k = 0; k <= K; ++k) {
    const double tk = static_cast<double>(k) / rate;
    const JointReference ref = sys.reference.joint(tk);
    const Vec q = y.head(n), dq = y.tail(n);
    sys.sensors.measure(q, dq, ts, sst, qm, dqm);
    const ControlOutput out = sys.law.compute(qm, dqm, ref, bhat);
    ctx.tau = out.tau;
    if (!out.tau.allFinite()) {
      fail(SimulationStatus::nan_state, tk, "torque is NaN/Inf at t = " + std::to_string(tk) + " s, q = " + vec_str(q));
      break;
    }
    if (singularity_measure(arm.jacobian(q), reach4) < kSingularThreshold) {
      fail(SimulationStatus::singular_configuration, tk,
           "singular configuration reached at t = " + std::to_string(tk) + " s, q = " + vec_str(q) + " rad");
      break;
    }
    const Mode mode_before = mode;
    corner_exit_now(tk);

    // --- trace row k ---
    const ConstrainedAcceleration ca = constrained_dynamics(arm, guide, mode, q, dq, out.tau);
    Sample smp;
    smp.t = tk;
    smp.sigma = mode.sigma();
    smp.q = q;
    smp.dq = dq;
    smp.qm = qm;
    smp.dqm = dqm;
    smp.qd = ref.q;
    smp.dqd = ref.dq;
    smp.ddqd = ref.ddq;
    smp.e = q - ref.q;
    smp.de = dq - ref.dq;
    smp.s = smp.de + gamma * smp.e;
    smp.se = t3 ? boundary_layer_error(smp.s, eps) : smp.s;
    smp.se_meas = out.se;
    smp.bhat = bhat;
    smp.tau = out.tau;
    smp.f = ca.f;
    for (int r = 0; r < ca.lambda.size(); ++r) smp.lambda[r] = ca.lambda[r];
    smp.p = arm.end_effector(q);
    smp.pd = ref.p;
    smp.phi = max_abs_phi(guide, mode, smp.p);
    tr.samples.push_back(smp);
    if (k == K) break;

    // SPEC section 4: Bhat_k holds over [t_k, t_k+1); Bhat_k+1 takes effect at the next sample.
    const Vec bhat_next = sys.law.update_bound(bhat, out, ts);

    // --- flow over [t_k, t_k+1) with tau_k held ---
    const double tnext = static_cast<double>(k + 1) / rate;
    // Restart the integrator only where the right-hand side changed (new tau or
    // mode): each restart costs accuracy (CVODE begins again at order 1).
    if (k == 0 || mode != mode_before || !(out.tau.array() == prev_tau.array()).all()) {
      integ->reset(tk, y);
      ++res.stats.resets;
    }
    prev_tau = out.tau;
    double t = tk;
    bool failed = false;
    while (true) {
      const bool ref_stop = ref_idx < ref_events.size() && ref_events[ref_idx].t <= tnext;
      const double stop = ref_stop ? ref_events[ref_idx].t : tnext;
      // A stop within round-off of where we are (a reference vertex that falls
      // on a sample instant): nothing to integrate, the state is already there.
      const bool at_stop = stop - t <= 1e-12 * std::max(1.0, std::abs(t));
      const Vec y_start = y;
      const double t_start = t;
      AdvanceResult r = at_stop ? AdvanceResult{AdvanceStatus::reached, stop, {0, 0}, 0, {}} : integ->advance(stop, y);
      if (!at_stop && r.status == AdvanceStatus::reached && r.t > t_start && (y.array() == y_start.array()).all()) {
        // SUNDIALS can report success without moving (step-size underflow on absurd
        // accelerations). A state that should have changed and did not is a failure.
        const ConstrainedAcceleration c0 = constrained_dynamics(arm, guide, mode, y.head(n), y.tail(n), ctx.tau);
        const double rate_norm = std::sqrt(y.tail(n).squaredNorm() + c0.ddq.squaredNorm());
        if (!(rate_norm * (r.t - t_start) <= 1e-14 * (1.0 + y.norm()))) {
          r.status = AdvanceStatus::failure;
          r.flag_name = "no progress: the integrator returned success but the state did not change (|ydot| = " +
                        std::to_string(rate_norm) + ")";
        }
      }
      t = r.t;
      if (r.status == AdvanceStatus::failure) {
        std::ostringstream s;
        s << "integrator failure at t = " << t << " s: SUNDIALS flag " << r.flag << " (" << r.flag_name << ")";
        fail(SimulationStatus::integrator_failure, t, s.str());
        res.sundials_flag = r.flag;
        failed = true;
        break;
      }
      if (!y.allFinite()) {
        fail(SimulationStatus::nan_state, t, "state is NaN/Inf at t = " + std::to_string(t) + " s in mode sigma = " +
                                                 std::to_string(mode.sigma()));
        failed = true;
        break;
      }
      if (r.status == AdvanceStatus::root) {
        const Vec qe = y.head(n), dqe = y.tail(n);
        const Mode from = mode;
        Vec dqp = dqe;
        // Guards in index order: forward (or leave-onto-k) before backward.
        const int which = r.roots[0] ? 0 : 1;
        if (!mode.corner) {
          const int k0 = mode.segment;
          const int target = (which == 0) ? k0 + 1 : k0 - 1;
          Mode to{target, false};
          dqp = impact(arm, guide, to, qe, dqe, restitution);
          // Outward direction on the new segment, away from the vertex.
          const Vec2 out_dir = (which == 0) ? guide.tangent(target) : Vec2(-guide.tangent(target));
          const double v_out = out_dir.dot(arm.jacobian(qe) * dqp);
          if (!(v_out > 0.0)) {
            // Pushed back into the segment it came from: held in the corner.
            // Held in the corner by definition: plastic, whatever the restitution
            // (on a 2-link arm both rows fix q, and e > 0 would mean dq+ = -e dq-).
            to = Mode{std::min(k0, target), true};
            dqp = impact(arm, guide, to, qe, dqe, 0.0);
          }
          mode = to;
        } else {
          mode = Mode{which == 0 ? mode.segment : mode.segment + 1, false};
        }
        y.tail(n) = dqp;
        ctx.mode = mode;
        switch_event(t, from, mode, dqe, dqp);
        if (!note_event(t)) {
          std::ostringstream s;
          s << "event storm: more than " << opt.max_events_per_instant << " switches within 1e-9 s at t = " << t
            << " s, q = " << vec_str(qe) << " rad, dq = " << vec_str(dqe) << " rad/s";
          fail(SimulationStatus::event_storm, t, s.str());
          failed = true;
          break;
        }
        integ->reset(t, y);
        ++res.stats.resets;
        continue;
      }
      if (ref_stop && t >= stop) {
        const ReferenceEvent& re = ref_events[ref_idx++];
        Event ev;
        ev.t = re.t;
        ev.kind = EventKind::reference;
        ev.from = re.from_leg;
        ev.to = re.to_leg;
        ev.q = y.head(n);
        ev.dq_minus = y.tail(n);
        ev.dq_plus = y.tail(n);
        ev.dqd_minus = re.dqd_minus;
        ev.dqd_plus = re.dqd_plus;
        ev.bhat = bhat;
        ev.f_plus = constrained_dynamics(arm, guide, mode, ev.q, ev.dq_plus, ctx.tau).f;
        tr.events.push_back(ev);
        if (stop < tnext) continue;
      }
      break;
    }
    if (failed) break;
    bhat = bhat_next;
  }
  res.stats.steps = integ->steps();
  res.stats.rhs_evals = ctx.rhs_evals;
  res.stats.guard_evals = ctx.guard_evals;
  res.stats.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return res;
}


double lyapunov_value(const SystemModel& sys, const Vec& q, const Vec& dq, const Vec& qd, const Vec& dqd, const Vec& bhat,
                      const Vec& bound) {
  const ControllerParameters& cp = sys.law.parameters();
  const Vec s = (dq - dqd) + cp.gamma * (q - qd);
  const Vec z = (cp.type == ControllerType::robust_adaptive) ? boundary_layer_error(s, cp.epsilon) : s;
  double v = 0.5 * z.dot(sys.plant.mass_matrix(q) * z);
  if (cp.type == ControllerType::adaptive || cp.type == ControllerType::robust_adaptive)
    v += (bhat - bound).squaredNorm() / (2.0 * cp.eta);
  return v;
}

void fill_lyapunov(const SystemModel& sys, const Vec& bound, Trace& trace) {
  for (Sample& s : trace.samples) s.V = lyapunov_value(sys, s.q, s.dq, s.qd, s.dqd, s.bhat, bound);
}

}  // namespace switchtune
