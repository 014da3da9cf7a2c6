#include "switchtune/core/simulator.hpp"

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
  // The sample count is duration_s x control_rate_hz: the message names both
  // and blames the rate when it is above 10 kHz (far above a manipulator's
  // usual 0.1-10 kHz), else the duration.
  const double samples = duration_s * control_rate_hz;
  if (std::lround(samples) < 1 || samples > static_cast<double>(kMaxControlSamples)) {
    const bool rate = control_rate_hz > 1e4;
    std::ostringstream r;
    r << "simulation." << (rate ? "control_rate_hz" : "duration_s") << ": " << (rate ? control_rate_hz : duration_s) << ": with "
      << (rate ? "duration_s = " : "control_rate_hz = ") << (rate ? duration_s : control_rate_hz) << " that is " << samples
      << " control samples (duration_s x control_rate_hz); ";
    if (std::lround(samples) < 1) {
      r << "a run needs at least 1";
    } else {
      // The recorded trace costs about kTraceBytesPerSample per sample (simulate keeps it in memory).
      r << "the limit is " << kMaxControlSamples << " (the trace would need about " << samples * kTraceBytesPerSample / 1e9 << " GB)";
    }
    if (why) *why = r.str();
    return false;
  }
  if (!(integrator.rtol >= 1e-14 && integrator.rtol < 1.0)) return bad("rtol", integrator.rtol, "must be in [1e-14, 1)");
  if (!(integrator.atol > 0.0) || !std::isfinite(integrator.atol)) return bad("atol", integrator.atol, "must be > 0 and finite");
  if (!(integrator.fast_step_s > 0.0) || !std::isfinite(integrator.fast_step_s))
    return bad("fast_step_s", integrator.fast_step_s, "must be > 0 and finite");
  if (integrator.fast_order < 2 || integrator.fast_order > 8) return bad("fast_order", integrator.fast_order, "must be in [2, 8]");
  if (max_events_per_instant < 2) return bad("max_events_per_instant", max_events_per_instant, "must be >= 2");
  return true;
}

long SimulationOptions::last_sample() const { return std::lround(duration_s * control_rate_hz); }

// ---------------------------------------------------------------------------
// Workspace
// ---------------------------------------------------------------------------

void SimulationWorkspace::set_integrator_factory(IntegratorFactory f) {
  factory_ = std::move(f);
  integ_.reset();
  integ_n_ = -1;
}

FlowIntegrator& SimulationWorkspace::integrator(const IntegratorOptions& opt, int n) {
  const bool same = integ_ && integ_n_ == n && integ_opt_.kind == opt.kind && integ_opt_.rtol == opt.rtol &&
                    integ_opt_.atol == opt.atol && integ_opt_.fast_step_s == opt.fast_step_s &&
                    integ_opt_.fast_order == opt.fast_order && integ_opt_.fast_backend == opt.fast_backend &&
                    integ_opt_.accurate_backend == opt.accurate_backend;
  if (!same) {
    integ_ = factory_ ? factory_(opt, n, &ctx_) : make_integrator(opt, n, &ctx_);
    integ_opt_ = opt;
    integ_n_ = n;
  }
  return *integ_;
}

SampledReference::SampledReference(int joints, int task_dim, std::size_t samples)
    : n_(joints),
      d_(task_dim),
      samples_(samples),
      stride_(3 * static_cast<std::size_t>(joints) + static_cast<std::size_t>(task_dim) + 1),
      data_(samples * stride_) {}

void SampledReference::set(std::size_t k, const JointReference& r) {
  double* d = data_.data() + k * stride_;
  for (int i = 0; i < n_; ++i) d[i] = r.q[i], d[n_ + i] = r.dq[i], d[2 * n_ + i] = r.ddq[i];
  for (int a = 0; a < d_; ++a) d[3 * n_ + a] = r.p[a];
  d[3 * n_ + d_] = static_cast<double>(r.leg);
}

JointReference SampledReference::at(std::size_t k) const {
  const double* d = data_.data() + k * stride_;
  JointReference r;
  r.q = Eigen::Map<const Eigen::VectorXd>(d, n_);
  r.dq = Eigen::Map<const Eigen::VectorXd>(d + n_, n_);
  r.ddq = Eigen::Map<const Eigen::VectorXd>(d + 2 * n_, n_);
  r.p = Eigen::Map<const TaskVec>(d + 3 * n_, d_);
  r.leg = static_cast<int>(d[3 * n_ + d_]);
  return r;
}

const SampledReference* SimulationWorkspace::sampled_reference(const Reference& ref, double rate_hz, long last_sample) {
  for (const CachedReference& c : refs_)
    if (c.rate_hz == rate_hz && c.last_sample == last_sample && c.ref.same_joint_path(ref)) return &c.joint;
  const long n = last_sample + 1;
  if (n > ref_capacity_) return nullptr;
  while (!refs_.empty() && cached_samples_ + n > ref_capacity_) {
    cached_samples_ -= refs_.front().last_sample + 1;
    refs_.erase(refs_.begin());
  }
  // The same instants as ClosedLoop::sample_step: t_k = k / rate.
  const JointReference first = ref.joint(0.0);
  SampledReference joint(static_cast<int>(first.q.size()), static_cast<int>(first.p.size()), static_cast<std::size_t>(n));
  joint.set(0, first);
  for (long k = 1; k < n; ++k) joint.set(static_cast<std::size_t>(k), ref.joint(static_cast<double>(k) / rate_hz));
  refs_.push_back(CachedReference{ref, rate_hz, last_sample, std::move(joint)});
  cached_samples_ += n;
  return &refs_.back().joint;
}

void SimulationWorkspace::set_reference_cache_capacity(long samples) {
  ref_capacity_ = std::max(0L, samples);
  refs_.clear();
  cached_samples_ = 0;
}

std::vector<ReferenceEvent> sampled_reference_events(const Reference& ref, const SimulationOptions& opt) {
  const double rate = opt.control_rate_hz;
  const long K = opt.last_sample();
  // Reference vertices within Reference::kSnap_s of a sample instant are that
  // instant (vertex times are sums of leg durations, samples are k / rate).
  std::vector<ReferenceEvent> ev = ref.events(static_cast<double>(K) / rate);
  for (ReferenceEvent& re : ev) {
    const double tk = std::round(re.t * rate) / rate;
    if (std::abs(re.t - tk) <= Reference::kSnap_s) re.t = tk;
  }
  return ev;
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

template <int D>
double max_abs_phi_d(const FaceChain& faces, const Mode& mode, const TaskVec& tool) {
  const FixedTaskVec<D> p = fixed_point<D>(tool);
  double m = 0.0;
  for (int r = 0; r < faces.rows(mode); ++r) m = std::max(m, std::abs(faces.face<D>(mode.segment + r).phi(p)));
  return m;
}
// max |phi| over the active rows (0 in free motion), in the fixed-size types of the faces' dimension.
double max_abs_phi(const FaceChain& faces, const Mode& mode, const TaskVec& p) {
  if (faces.rows(mode) == 0) return 0.0;
  return faces.dim() == 2 ? max_abs_phi_d<2>(faces, mode, p) : max_abs_phi_d<3>(faces, mode, p);
}

// The tool's speed along the direction a switch into face `target` leaves
// the edge with (forward: the target's entry tangent; backward: -t_target),
// in the fixed-size types of the faces' dimension.
template <int D>
double outward_speed_d(const FaceChain& faces, int target, bool forward, const TaskJac& j, const Vec& dq) {
  const Face<D>& f = faces.face<D>(target);
  const FixedTaskVec<D> out_dir = forward ? f.entry_tangent : FixedTaskVec<D>(-f.tangent);
  const FixedTaskJac<D> je = fixed_jacobian<D>(j);
  return out_dir.dot(je * dq);
}
double outward_speed(const FaceChain& faces, int target, bool forward, const TaskJac& j, const Vec& dq) {
  return faces.dim() == 2 ? outward_speed_d<2>(faces, target, forward, j, dq) : outward_speed_d<3>(faces, target, forward, j, dq);
}

// det(J J') relative to the arm's size, reach_2d = reach^(2d): small near a
// kinematic singularity (d = 2: sigma_min(J)^2 sigma_max(J)^2 / reach^4). The
// 2-D case in the fixed-size types the paper's outputs were computed with.
double singularity_measure(const TaskJac& j, double reach_2d) {
  if (j.rows() == 2) {
    const Jac j2 = planar_jacobian(j);
    const Eigen::Matrix2d jjt = j2 * j2.transpose();
    return jjt.determinant() / reach_2d;
  }
  const Eigen::Matrix3d jjt = j * j.transpose();
  return jjt.determinant() / reach_2d;
}
// |J dq|, the tool point's speed; 2-D in the fixed-size types (as above).
double tool_speed(const TaskJac& j, const Vec& dq) {
  if (j.rows() == 2) return (planar_jacobian(j) * dq).norm();
  return (j * dq).norm();
}
constexpr double kSingularThreshold = 1e-10;
// Relative outward speed below which an impact at a corner holds the end effector there.
constexpr double kCornerOutwardSpeedRel = 1e-9;

/// One run of the closed loop, split into its parts: the sample step
/// (measure, control, record), the flow over one control period, and the
/// handling of each kind of event. All state of the run lives here.
class ClosedLoop {
 public:
  ClosedLoop(const SystemModel& sys, const SimulationOptions& opt, SimulationWorkspace& ws, SimulationResult& res,
             SampleSink* sink, Trace* record)
      : sys_(sys), opt_(opt), robot_(sys.plant), guide_(sys.guide), n_(robot_.dof()), rate_(opt.control_rate_hz),
        ts_(1.0 / rate_), K_(opt.last_sample()), ws_(ws), ctx_(ws.context()), res_(res), sink_(sink), rec_(record) {
    gamma_ = sys.law.parameters().gamma;
    eps_ = sys.law.parameters().epsilon;
    t3_ = sys.law.parameters().type == ControllerType::robust_adaptive;
    reach_2d_ = std::pow(robot_.reach_m(), 2 * robot_.task_dim());
    ref_events_ = sampled_reference_events(sys.reference, opt);
    sampled_ref_ = ws.sampled_reference(sys.reference, rate_, K_);
  }

  /// @throws InputError if the initial state is inconsistent.
  void start(const InitialState& init);
  void run();

 private:
  // --- parts of a run ---
  bool sample_step(long k, ControlOutput& out);           ///< measure, control, record row k; false on failure
  bool flow(long k, bool restart);  ///< integrate over [t_k, t_k+1) with tau_k held (in the flow context)
  bool on_root(const AdvanceResult& r);                   ///< a guard crossed: impact, corner entry or exit
  void on_reference_vertex(const ReferenceEvent& re);
  bool leave_corner_if_pulled(double t, bool at_root, const int* roots);  ///< one release rule, the stronger pull
  bool note_event(double t);                              ///< event-storm guard
  void emit_switch(double t, const Mode& from, const Mode& to, const Vec& dqm, const Vec& dqp);
  void emit(const Event& e) {
    if (sink_) sink_->on_event(e);
    if (rec_) rec_->events.push_back(e);
  }
  void fail(SimulationStatus st, double t, const std::string& msg) {
    res_.status = st;
    res_.t_fail = t;
    res_.message = msg;
  }
  bool reset_integrator(double t);

  const SystemModel& sys_;
  const SimulationOptions& opt_;
  const RobotModel& robot_;
  const FaceChain& guide_;
  const int n_;
  const double rate_, ts_;
  const long K_;
  SimulationWorkspace& ws_;
  FlowContext& ctx_;
  SimulationResult& res_;
  SampleSink* sink_;
  Trace* rec_;  ///< the trace being recorded, or null
  StateVec f_sample_;  ///< [dq; ddq] at the last sample, with its tau and mode
  FlowIntegrator* integ_ = nullptr;
  long steps0_ = 0;
  double gamma_ = 0.0, eps_ = 0.0, reach_2d_ = 1.0;
  bool t3_ = false;
  std::vector<ReferenceEvent> ref_events_;
  std::size_t ref_idx_ = 0;
  const SampledReference* sampled_ref_ = nullptr;  // joint reference at every sample, or null
  // state of the run
  StateVec y_;
  Vec bhat_, qm_, dqm_, prev_tau_;
  Mode mode_;
  SensorState sensor_;
  double last_event_t_ = -1.0;
  int events_same_instant_ = 0;
};

void ClosedLoop::start(const InitialState& init) {
  const JointReference ref0 = sys_.reference.joint(0.0);
  const Vec q0 = init.q ? *init.q : ref0.q;
  const Vec dq0 = init.dq.size() ? init.dq : Vec(Vec::Zero(n_));
  if (q0.size() != n_ || dq0.size() != n_)
    throw InputError("initial: q_rad and dq_rad_per_s need " + std::to_string(n_) + " entries");
  // Free motion has the one mode sigma = 1 (no face).
  const int faces = std::max(guide_.face_count(), 1);
  if (init.mode.segment < 0 || init.mode.segment >= faces || (init.mode.corner && init.mode.segment + 1 >= guide_.face_count()))
    throw InputError("initial.sigma: " + std::to_string(init.mode.sigma()) + ": no such contact mode");
  if (guide_.face_count() > 0 && guide_.dim() != robot_.task_dim())
    throw InputError("environment: faces in " + std::to_string(guide_.dim()) + "-D task space for a robot whose tool point is " +
                     std::to_string(robot_.task_dim()) + "-D");
  // The initial state must be consistent with the active constraint(s).
  const TaskVec p0 = robot_.tool_point(q0);
  const double phi0 = max_abs_phi(guide_, init.mode, p0);
  if (phi0 > 1e-6) {
    std::ostringstream s;
    s << "initial.q_rad: " << vec_str(q0) << ": puts the end effector at (";
    for (int i = 0; i < p0.size(); ++i) s << (i ? ", " : "") << p0[i];
    s << "), " << phi0 << " m off the constraint of sigma = " << init.mode.sigma() << " (at most 1e-6 m)";
    throw InputError(s.str());
  }
  const ConstraintMat a0 = constraint_rows(robot_, guide_, init.mode, q0);
  const double v0 = a0.rows() ? (a0 * dq0).cwiseAbs().maxCoeff() : 0.0;
  const double speed = tool_speed(robot_.tool_jacobian(q0), dq0);
  if (v0 > 1e-6 + 1e-9 * speed) {
    std::ostringstream s;
    s << "initial.dq_rad_per_s: " << vec_str(dq0) << ": moves the end effector off the constraint of sigma = "
      << init.mode.sigma() << " at " << v0 << " m/s (at most 1e-6 m/s + 1e-9 of the speed; give a velocity tangent to it)";
    throw InputError(s.str());
  }
  y_.resize(2 * n_);
  y_ << q0, dq0;
  mode_ = init.mode;
  bhat_ = sys_.law.initial_bound();
  ctx_.robot = &robot_;
  ctx_.guide = &guide_;
  ctx_.mode = mode_;
  ctx_.tau = Vec::Zero(n_);
  ctx_.rhs_evals = 0;
  ctx_.guard_evals = 0;
  sensor_ = sys_.sensors.initial_state();
  integ_ = &ws_.integrator(opt_.integrator, n_);
  steps0_ = integ_->steps();
}

bool ClosedLoop::note_event(double t) {
  if (std::abs(t - last_event_t_) <= 1e-9) {
    ++events_same_instant_;
  } else {
    events_same_instant_ = 1;
    last_event_t_ = t;
  }
  if (events_same_instant_ <= opt_.max_events_per_instant) return true;
  std::ostringstream s;
  s << "event storm: more than " << opt_.max_events_per_instant << " switches within 1e-9 s at t = " << t
    << " s, q = " << vec_str(y_.head(n_)) << " rad, dq = " << vec_str(y_.tail(n_)) << " rad/s";
  fail(SimulationStatus::event_storm, t, s.str());
  return false;
}

void ClosedLoop::emit_switch(double t, const Mode& from, const Mode& to, const Vec& dqm, const Vec& dqp) {
  Event ev;
  ev.t = t;
  ev.kind = EventKind::constraint_switch;
  ev.from = from.sigma();
  ev.to = to.sigma();
  ev.q = y_.head(n_);
  ev.dq_minus = dqm;
  ev.dq_plus = dqp;
  ev.dqd_minus = sys_.reference.joint_left(t).dq;
  ev.dqd_plus = sys_.reference.joint(t).dq;
  ev.bhat = bhat_;
  // The constraint torque peaks right after an impact, usually between two
  // samples: keep it so that the run's bound B does not depend on sampling.
  ev.f_plus = constrained_dynamics(robot_, guide_, to, ev.q, dqp, ctx_.tau).f;
  emit(ev);
}

bool ClosedLoop::reset_integrator(double t) {
  const AdvanceResult r = integ_->reset(t, y_);
  ++res_.stats.resets;
  if (r.status != AdvanceStatus::failure) return true;
  std::ostringstream s;
  s << "integrator failure at t = " << t << " s: SUNDIALS flag " << r.flag << " (" << r.flag_name << ")";
  fail(SimulationStatus::integrator_failure, t, s.str());
  res_.sundials_flag = r.flag;
  return false;
}

// Leave a corner along the constraint whose released multiplier pulls the
// harder (the smaller guard value; guards.hpp: negative = pulling out by more
// than kCornerReleaseForce). At a root the crossing guard is zero up to the
// root finder's tolerance and the crossing itself decides; elsewhere (right
// after a mode change, after a torque update) only a guard below zero does.
bool ClosedLoop::leave_corner_if_pulled(double t, bool at_root, const int* roots) {
  if (!mode_.corner) return true;
  double g[kGuardCount];
  guards(robot_, guide_, mode_, y_.head(n_), y_.tail(n_), ctx_.tau, g);
  int which = (g[0] <= g[1]) ? 0 : 1;
  if (at_root && !(g[which] < 0.0)) {
    // The crossing guard is at +round-off: it is the one that fired.
    which = (roots[0] && (!roots[1] || g[0] <= g[1])) ? 0 : 1;
  } else if (!(g[which] < 0.0)) {
    return true;
  }
  const Mode from = mode_;
  mode_ = Mode{which == 0 ? from.segment : from.segment + 1, false};
  ctx_.mode = mode_;
  emit_switch(t, from, mode_, y_.tail(n_), y_.tail(n_));
  return note_event(t);
}

bool ClosedLoop::on_root(const AdvanceResult& r) {
  const double t = r.t;
  if (mode_.corner) {
    if (!leave_corner_if_pulled(t, true, r.roots)) return false;
    return reset_integrator(t);
  }
  const Vec qe = y_.head(n_), dqe = y_.tail(n_);
  const Mode from = mode_;
  // Guards on a segment: forward corner (0) before backward (1).
  const int which = r.roots[0] ? 0 : 1;
  const int k0 = mode_.segment;
  const int target = (which == 0) ? k0 + 1 : k0 - 1;
  Mode to{target, false};
  Vec dqp = impact(robot_, guide_, to, qe, dqe, guide_.restitution());
  // Tool speed along the new face, away from the edge.
  const double v_out = outward_speed(guide_, target, which == 0, robot_.tool_jacobian(qe), dqp);
  const double v_in = tool_speed(robot_.tool_jacobian(qe), dqe);
  // A round-off-sized outward speed (a head-on approach leaves exactly 0 in
  // exact arithmetic) must not decide the mode: below 1e-9 of the approach
  // speed it counts as none.
  if (!(v_out > kCornerOutwardSpeedRel * v_in)) {
    // Pushed back into the segment it came from (or not moving out of the
    // corner): held in the corner, with a plastic impact on both rows.
    to = Mode{std::min(k0, target), true};
    dqp = impact(robot_, guide_, to, qe, dqe, 0.0);
  }
  mode_ = to;
  y_.tail(n_) = dqp;
  ctx_.mode = mode_;
  emit_switch(t, from, mode_, dqe, dqp);
  if (!note_event(t)) return false;
  // A corner entered during the flow is left at once if the held torque
  // already pulls the end effector out (never held until the next sample).
  if (mode_.corner && !leave_corner_if_pulled(t, false, nullptr)) return false;
  return reset_integrator(t);
}

void ClosedLoop::on_reference_vertex(const ReferenceEvent& re) {
  Event ev;
  ev.t = re.t;
  ev.kind = EventKind::reference;
  ev.from = re.from_leg;
  ev.to = re.to_leg;
  ev.q = y_.head(n_);
  ev.dq_minus = y_.tail(n_);
  ev.dq_plus = y_.tail(n_);
  ev.dqd_minus = re.dqd_minus;
  ev.dqd_plus = re.dqd_plus;
  ev.bhat = bhat_;
  ev.f_plus = constrained_dynamics(robot_, guide_, mode_, ev.q, ev.dq_plus, ctx_.tau).f;
  emit(ev);
}

bool ClosedLoop::sample_step(long k, ControlOutput& out) {
  const double tk = static_cast<double>(k) / rate_;
  const JointReference ref = sampled_ref_ ? sampled_ref_->at(static_cast<std::size_t>(k)) : sys_.reference.joint(tk);
  const Vec q = y_.head(n_), dq = y_.tail(n_);
  sys_.sensors.measure(q, dq, ts_, sensor_, qm_, dqm_);
  out = sys_.law.compute(qm_, dqm_, ref, bhat_);
  ctx_.tau = out.tau;
  if (!out.tau.allFinite()) {
    fail(SimulationStatus::nan_state, tk, "torque is NaN/Inf at t = " + std::to_string(tk) + " s, q = " + vec_str(q));
    return false;
  }
  if (singularity_measure(robot_.tool_jacobian(q), reach_2d_) < kSingularThreshold) {
    fail(SimulationStatus::singular_configuration, tk,
         "singular configuration reached at t = " + std::to_string(tk) + " s, q = " + vec_str(q) + " rad");
    return false;
  }
  // tau jumps at a sample: a corner may release now.
  if (!leave_corner_if_pulled(tk, false, nullptr)) return false;

  const ConstrainedAcceleration ca = constrained_dynamics(robot_, guide_, mode_, q, dq, out.tau);
  f_sample_.resize(2 * n_);
  f_sample_ << dq, ca.ddq;  // the flow's first stage (ClosedLoop::flow)
  // Built in place: in the trace if one is recorded (no 1.2 kB copy per sample).
  Sample local;
  Sample& smp = rec_ ? rec_->samples.emplace_back() : local;
  smp.t = tk;
  smp.sigma = mode_.sigma();
  smp.q = q;
  smp.dq = dq;
  smp.qm = qm_;
  smp.dqm = dqm_;
  smp.qd = ref.q;
  smp.dqd = ref.dq;
  smp.ddqd = ref.ddq;
  smp.e = q - ref.q;
  smp.de = dq - ref.dq;
  smp.s = smp.de + gamma_ * smp.e;
  smp.se = t3_ ? boundary_layer_error(smp.s, eps_) : smp.s;
  smp.se_meas = out.se;
  smp.bhat = bhat_;
  smp.tau = out.tau;
  smp.f = ca.f;
  for (int r = 0; r < ca.lambda.size(); ++r) smp.lambda[r] = ca.lambda[r];
  smp.p = robot_.tool_point(q);
  smp.pd = ref.p;
  smp.phi = max_abs_phi(guide_, mode_, smp.p);
  if (sink_) sink_->on_sample(smp);
  return true;
}

bool ClosedLoop::flow(long k, bool restart) {
  const double tk = static_cast<double>(k) / rate_;
  const double tnext = static_cast<double>(k + 1) / rate_;
  if (restart && !reset_integrator(tk)) return false;
  // The sample step computed f(y_k) with tau_k in this mode: the first stage.
  integ_->known_derivative(f_sample_);
  double t = tk;
  while (true) {
    const bool ref_stop = ref_idx_ < ref_events_.size() && ref_events_[ref_idx_].t <= tnext;
    const double stop = ref_stop ? ref_events_[ref_idx_].t : tnext;
    // A stop within round-off of where we are (a reference vertex that falls
    // on a sample instant): nothing to integrate, the state is already there.
    const bool at_stop = stop - t <= 1e-12 * std::max(1.0, std::abs(t));
    const StateVec y_start = y_;
    const double t_start = t;
    AdvanceResult r = at_stop ? AdvanceResult{AdvanceStatus::reached, stop, {0, 0}, 0, {}} : integ_->advance(stop, y_);
    if (!at_stop && r.status == AdvanceStatus::reached && r.t > t_start && (y_.array() == y_start.array()).all()) {
      // SUNDIALS can report success without moving (step-size underflow on absurd
      // accelerations). A state that should have changed and did not is a failure.
      const ConstrainedAcceleration c0 = constrained_dynamics(robot_, guide_, mode_, y_.head(n_), y_.tail(n_), ctx_.tau);
      const double rate_norm = std::sqrt(y_.tail(n_).squaredNorm() + c0.ddq.squaredNorm());
      if (!(rate_norm * (r.t - t_start) <= 1e-14 * (1.0 + y_.norm()))) {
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
      res_.sundials_flag = r.flag;
      return false;
    }
    if (!y_.allFinite()) {
      fail(SimulationStatus::nan_state, t,
           "state is NaN/Inf at t = " + std::to_string(t) + " s in mode sigma = " + std::to_string(mode_.sigma()));
      return false;
    }
    if (r.status == AdvanceStatus::root) {
      if (!on_root(r)) return false;
      continue;
    }
    if (ref_stop && t >= stop) {
      on_reference_vertex(ref_events_[ref_idx_++]);
      if (stop < tnext) continue;
    }
    return true;
  }
}

void ClosedLoop::run() {
  ControlOutput out;
  for (long k = 0; k <= K_; ++k) {
    const Mode mode_before = mode_;
    if (!sample_step(k, out)) break;
    if (k == K_) break;
    // SPEC section 4: Bhat_k holds over [t_k, t_k+1); Bhat_k+1 takes effect at the next sample.
    const Vec bhat_next = sys_.law.update_bound(bhat_, out, ts_);
    // Restart the integrator only where the right-hand side changed (new tau or
    // mode): each restart costs accuracy (CVODE begins again at order 1).
    const bool restart = k == 0 || mode_ != mode_before || !(out.tau.array() == prev_tau_.array()).all();
    prev_tau_ = out.tau;
    if (!flow(k, restart)) break;
    bhat_ = bhat_next;
  }
  res_.stats.steps = integ_->steps() - steps0_;
  res_.stats.rhs_evals = ctx_.rhs_evals;
  res_.stats.guard_evals = ctx_.guard_evals;
}

}  // namespace

SimulationResult simulate(const SystemModel& sys, const SimulationOptions& opt, const InitialState& init,
                          SimulationWorkspace& ws, SampleSink* sink, bool record_trace) {
  const auto wall0 = std::chrono::steady_clock::now();
  std::string why;
  if (!opt.IsValid(&why)) throw InputError(why);
  SimulationResult res;
  res.trace.n = sys.plant.dof();
  res.trace.d = sys.plant.task_dim();
  if (record_trace) res.trace.samples.reserve(opt.last_sample() + 1);
  ClosedLoop loop(sys, opt, ws, res, sink, record_trace ? &res.trace : nullptr);
  loop.start(init);
  const AdvanceResult setup = ws.integrator(opt.integrator, sys.plant.dof()).setup_status();
  if (setup.status == AdvanceStatus::failure) {
    res.status = SimulationStatus::integrator_failure;
    res.sundials_flag = setup.flag;
    res.message = "integrator failure at t = 0 s: " + setup.flag_name;
  } else {
    loop.run();
  }
  res.stats.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return res;
}

SimulationResult simulate(const SystemModel& sys, const SimulationOptions& opt, const InitialState& init) {
  SimulationWorkspace ws;
  ws.set_reference_cache_capacity(0);  // one run: a cache would only cost its memory
  return simulate(sys, opt, init, ws, nullptr, true);
}

}  // namespace switchtune
