#include "switchtune/core/reference.hpp"

#include <algorithm>
#include <Eigen/Geometry>
#include <Eigen/LU>
#include <Eigen/SVD>

#include <cmath>
#include <sstream>

namespace switchtune {
namespace {
std::string fmt_point(const TaskVec& p) {
  std::ostringstream s;
  s << "(";
  for (int i = 0; i < p.size(); ++i) s << (i ? ", " : "") << p[i];
  s << ")";
  return s.str();
}
std::string num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}
// Minimal |det J| / (l1 l2) accepted along the path: sin(q1 - q2) bounded away from 0.
constexpr double kMinSingularity = 1e-3;
}  // namespace

bool ReferenceParameters::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (waypoints_m.size() < 2) return fail("reference.waypoints_m: needs at least 2 points");
  const auto d = waypoints_m.front().size();
  for (std::size_t j = 0; j < waypoints_m.size(); ++j) {
    const std::string f = "reference.waypoints_m[" + std::to_string(j) + "]";
    if (waypoints_m[j].size() != d || d < 2 || d > kMaxTaskDim)
      return fail(f + ": " + std::to_string(waypoints_m[j].size()) + " coordinates; every waypoint needs the same 2 or 3");
    if (!waypoints_m[j].allFinite()) return fail(f + ": " + fmt_point(waypoints_m[j]) + ": must be finite");
    if (j > 0 && (waypoints_m[j] - waypoints_m[j - 1]).norm() < 1e-9) return fail(f + ": repeats the previous waypoint");
  }
  if (!(speed_m_per_s > 0.0) || !std::isfinite(speed_m_per_s)) {
    std::ostringstream s;
    s << "reference.speed_m_per_s: " << speed_m_per_s << ": must be > 0";
    return fail(s.str());
  }
  if (!(max_accel_m_per_s2 > 0.0) || !std::isfinite(max_accel_m_per_s2)) {
    std::ostringstream s;
    s << "reference.max_accel_m_per_s2: " << max_accel_m_per_s2 << ": must be > 0";
    return fail(s.str());
  }
  if (!(time_offset_s >= 0.0) || !std::isfinite(time_offset_s)) {
    std::ostringstream s;
    s << "reference.time_offset_s: " << time_offset_s << ": must be >= 0";
    return fail(s.str());
  }
  for (std::size_t i = 0; i < q_seed_rad.size(); ++i)
    if (!std::isfinite(q_seed_rad[i]) || std::abs(q_seed_rad[i]) > 1e3)
      return fail("reference.q_seed_rad[" + std::to_string(i) + "]: " + num(q_seed_rad[i]) + ": must be finite, |q| <= 1000");
  if (!orientation_rpy_rad.empty() && orientation_rpy_rad.size() != 3)
    return fail("reference.orientation_rpy_rad: " + std::to_string(orientation_rpy_rad.size()) +
                " entries: needs 3 (roll, pitch, yaw) or none");
  for (std::size_t i = 0; i < orientation_rpy_rad.size(); ++i)
    if (!std::isfinite(orientation_rpy_rad[i]) || std::abs(orientation_rpy_rad[i]) > 1e3)
      return fail("reference.orientation_rpy_rad[" + std::to_string(i) + "]: " + num(orientation_rpy_rad[i]) + ": must be finite");
  return true;
}

bool ReferenceParameters::operator==(const ReferenceParameters& o) const {
  if (waypoints_m.size() != o.waypoints_m.size()) return false;
  for (std::size_t j = 0; j < waypoints_m.size(); ++j)
    if (waypoints_m[j].size() != o.waypoints_m[j].size() || waypoints_m[j] != o.waypoints_m[j]) return false;
  return kind == o.kind && speed_m_per_s == o.speed_m_per_s && max_accel_m_per_s2 == o.max_accel_m_per_s2 &&
         elbow == o.elbow && time_offset_s == o.time_offset_s && q_seed_rad == o.q_seed_rad &&
         orientation_rpy_rad == o.orientation_rpy_rad && posture_joints == o.posture_joints;
}

bool Reference::inverse_kinematics(const PlanarArm& arm, const Vec2& p, ElbowBranch elbow, Vec& q) {
  const double l1 = arm.parameters().link_lengths_m[0], l2 = arm.parameters().link_lengths_m[1];
  const double r2 = p.squaredNorm();
  const double c = (r2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2);
  if (!(c >= -1.0 && c <= 1.0)) return false;
  const double beta = (elbow == ElbowBranch::positive ? 1.0 : -1.0) * std::acos(c);  // q2 - q1
  const double psi = std::atan2(p.x(), p.y());  // direction of p measured from +y towards +x
  q.resize(2);
  q[0] = psi - std::atan2(l2 * std::sin(beta), l1 + l2 * std::cos(beta));
  q[1] = q[0] + beta;
  return true;
}

// ----- NumericIk -----

NumericIk::NumericIk(const RobotModel& robot, const ReferenceParameters& p) : robot_(robot) {
  const int n = robot_.dof(), d = robot_.task_dim();
  scale_ = 1.0 / std::max(robot_.reach_m(), 1e-9);
  orient_ = robot_.has_tool_frame() && d == 3 && n >= 6;
  task_rows_ = d + (orient_ ? 3 : 0);
  if (n < task_rows_)
    throw InputError("robot: " + std::to_string(n) + " joints cannot follow a " + std::to_string(d) +
                     "-D path (the reference needs at least " + std::to_string(task_rows_) + ")");
  if (!p.q_seed_rad.empty() && static_cast<int>(p.q_seed_rad.size()) != n)
    throw InputError("reference.q_seed_rad: " + std::to_string(p.q_seed_rad.size()) + " entries for a robot with " +
                     std::to_string(n) + " joints");
  seed_ = Vec::Zero(n);
  for (int i = 0; i < static_cast<int>(p.q_seed_rad.size()); ++i) seed_[i] = p.q_seed_rad[i];
  if (!p.orientation_rpy_rad.empty() && !orient_)
    throw InputError("reference.orientation_rpy_rad: the tool orientation is held only for a robot with a tool frame, "
                     "n >= 6 joints and a 3-D path; this one has " + std::to_string(n) + " joints and a " +
                     std::to_string(d) + "-D path");
  if (orient_) {
    if (p.orientation_rpy_rad.empty()) {
      rd_ = robot_.tool_frame(seed_).linear();
    } else {
      const auto& r = p.orientation_rpy_rad;  // URDF convention: R = Rz(yaw) Ry(pitch) Rx(roll)
      rd_ = (Eigen::AngleAxisd(r[2], Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(r[1], Eigen::Vector3d::UnitY()) *
             Eigen::AngleAxisd(r[0], Eigen::Vector3d::UnitX()))
                .toRotationMatrix();
    }
  }
  const int extra = n - task_rows_;
  if (!p.posture_joints.empty()) {
    if (static_cast<int>(p.posture_joints.size()) != extra)
      throw InputError("reference.posture_joints: " + std::to_string(p.posture_joints.size()) + " joints given; this robot has " +
                       std::to_string(extra) + " beyond the path's " + std::to_string(task_rows_) + " rows");
    for (std::size_t i = 0; i < p.posture_joints.size(); ++i) {
      const int j = p.posture_joints[i];
      if (j < 0 || j >= n || std::count(p.posture_joints.begin(), p.posture_joints.end(), j) > 1)
        throw InputError("reference.posture_joints[" + std::to_string(i) + "]: " + std::to_string(j) +
                         ": must be a distinct joint index in [0, " + std::to_string(n - 1) + "]");
    }
    posture_ = p.posture_joints;
  } else {
    // Greedy: add the joint that keeps the square Jacobian best conditioned at the seed.
    for (int k = 0; k < extra; ++k) {
      int best = -1;
      double best_sigma = -1.0;
      for (int j = 0; j < n; ++j) {
        if (std::find(posture_.begin(), posture_.end(), j) != posture_.end()) continue;
        posture_.push_back(j);
        Mat jx = jacobian(seed_);
        const auto rows = task_rows_ + static_cast<int>(posture_.size());
        const double sigma = Eigen::JacobiSVD<Eigen::MatrixXd>(jx.topRows(rows)).singularValues().minCoeff();
        posture_.pop_back();
        if (sigma > best_sigma + 1e-12) best = j, best_sigma = sigma;
      }
      posture_.push_back(best);
    }
  }
}

Mat NumericIk::jacobian(const Vec& q) const {
  const int n = robot_.dof(), d = robot_.task_dim();
  Mat jx = Mat::Zero(n, n);
  jx.topRows(d) = robot_.tool_jacobian(q) * scale_;
  if (orient_) jx.middleRows(d, 3) = robot_.tool_frame_jacobian(q).bottomRows<3>();
  for (std::size_t k = 0; k < posture_.size(); ++k) jx(task_rows_ + static_cast<int>(k), posture_[k]) = 1.0;
  return jx;
}

Vec NumericIk::residual(const TaskVec& p, const Vec& q) const {
  const int n = robot_.dof(), d = robot_.task_dim();
  Vec r = Vec::Zero(n);
  r.head(d) = (p - robot_.tool_point(q)) * scale_;
  if (orient_) {
    const Eigen::AngleAxisd e(rd_ * robot_.tool_frame(q).linear().transpose());
    r.segment<3>(d) = e.angle() * e.axis();
  }
  for (std::size_t k = 0; k < posture_.size(); ++k) r[task_rows_ + static_cast<int>(k)] = seed_[posture_[k]] - q[posture_[k]];
  return r;
}

double NumericIk::solve(const TaskVec& p, Vec& q, int max_iterations) const {
  // Levenberg-Marquardt with an adaptive damping, which becomes undamped
  // Newton once the residual is small; stops when a step no longer reduces
  // the residual (round-off) or it is zero.
  const int n = robot_.dof();
  Vec r = residual(p, q);
  double rn = r.norm();
  double lambda = 1e-3;
  for (int it = 0; it < max_iterations && rn > 0.0; ++it) {
    const Mat jx = jacobian(q);
    Vec step;
    if (rn < 1e-8) {
      step = jx.fullPivLu().solve(r);
    } else {
      const Mat a = jx.transpose() * jx + lambda * Mat::Identity(n, n);
      step = a.ldlt().solve(jx.transpose() * r);
    }
    const Vec qn = q + step;
    const Vec rr = residual(p, qn);
    const double rnn = rr.norm();
    if (rnn < rn) {
      q = qn, r = rr, rn = rnn;
      lambda = std::max(lambda * 0.1, 1e-12);
    } else if (rn < 1e-8) {
      break;  // Newton at round-off: no further progress
    } else {
      lambda *= 10.0;
      if (lambda > 1e12) break;
    }
  }
  return rn;
}

void NumericIk::rates(const Vec& q, const TaskVec& v, const TaskVec& a, Vec& dq, Vec& ddq) const {
  const int n = robot_.dof(), d = robot_.task_dim();
  const auto lu = jacobian(q).fullPivLu();
  Vec rhs = Vec::Zero(n);
  rhs.head(d) = v * scale_;
  dq = lu.solve(rhs);
  rhs.setZero();
  rhs.head(d) = (a - robot_.tool_jdot_qdot(q, dq)) * scale_;
  if (orient_) rhs.segment<3>(d) = -robot_.tool_frame_jdot_qdot(q, dq).tail<3>();
  ddq = lu.solve(rhs);
}

double NumericIk::sigma_min(const Vec& q) const {
  return Eigen::JacobiSVD<Eigen::MatrixXd>(Eigen::MatrixXd(jacobian(q))).singularValues().minCoeff();
}

// ----- Reference -----

// NumericIk and its solutions at 201 points per leg, continued from the seed.
struct Reference::IkPath {
  static constexpr int kSamples = 200;  // intervals per leg
  NumericIk ik;
  std::vector<std::vector<Vec>> q;  // q[leg][i], i = 0..kSamples
};

Reference::Reference(ReferenceParameters p, const RobotModel& robot) : p_(std::move(p)), robot_(robot) {
  std::string why;
  if (!p_.IsValid(&why)) throw InputError(why);
  const int d = robot_.task_dim();
  for (std::size_t j = 0; j < p_.waypoints_m.size(); ++j)
    if (p_.waypoints_m[j].size() != d)
      throw InputError("reference.waypoints_m[" + std::to_string(j) + "]: " + fmt_point(p_.waypoints_m[j]) + ": " +
                       std::to_string(p_.waypoints_m[j].size()) + " coordinates; this robot's tool moves in " +
                       std::to_string(d) + "-D");
  closed_ = (p_.waypoints_m.front() - p_.waypoints_m.back()).norm() < 1e-12;
  leg_start_.push_back(0.0);
  const double v = p_.speed_m_per_s, a = p_.max_accel_m_per_s2;
  for (std::size_t j = 0; j + 1 < p_.waypoints_m.size(); ++j) {
    const double len = (p_.waypoints_m[j + 1] - p_.waypoints_m[j]).norm();
    leg_length_.push_back(len);
    double dur = len / v;
    if (p_.kind == ReferenceKind::smoothed) {
      // Trapezoidal speed profile (zero speed at both vertices), triangular if the leg is short.
      dur = (len >= v * v / a) ? len / v + v / a : 2.0 * std::sqrt(len / a);
    }
    leg_start_.push_back(leg_start_.back() + dur);
  }
  if (robot_.planar_arm() && robot_.dof() == 2) {
    if (!p_.q_seed_rad.empty() || !p_.orientation_rpy_rad.empty() || !p_.posture_joints.empty())
      throw InputError("reference.q_seed_rad, orientation_rpy_rad, posture_joints: only for a robot with numerical IK; "
                       "the 2-link arm uses the closed form and reference.elbow");
    check_closed_form_path();
  } else {
    if (p_.elbow != ElbowBranch::positive)
      throw InputError("reference.elbow: " + std::string(to_string(p_.elbow)) +
                       ": the numerical inverse kinematics takes its branch from reference.q_seed_rad");
    build_numeric_path();
  }
}

void Reference::check_closed_form_path() const {
  // Reachability and distance from singularity: check every waypoint, then
  // sample every leg densely (the path is a straight line between them).
  const double l1 = arm().parameters().link_lengths_m[0], l2 = arm().parameters().link_lengths_m[1];
  for (std::size_t j = 0; j < p_.waypoints_m.size(); ++j) {
    Vec q;
    const Vec2 w = planar_point(p_.waypoints_m[j]);
    if (!inverse_kinematics(arm(), w, p_.elbow, q)) {
      std::ostringstream s;
      s << "reference.waypoints_m[" << j << "]: " << fmt_point(w) << ": out of reach (|p| = " << w.norm()
        << " m, reach [" << std::abs(l1 - l2) << ", " << l1 + l2 << "] m)";
      throw InputError(s.str());
    }
  }
  for (int k = 0; k < leg_count(); ++k) {
    const Vec2 w0 = planar_point(p_.waypoints_m[k]), w1 = planar_point(p_.waypoints_m[k + 1]);
    for (int i = 0; i <= 200; ++i) {
      const Vec2 w = w0 + (w1 - w0) * (i / 200.0);
      Vec q;
      if (!inverse_kinematics(arm(), w, p_.elbow, q)) {
        std::ostringstream s;
        s << "reference.waypoints_m: leg " << k << " passes through " << fmt_point(w) << ", out of reach";
        throw InputError(s.str());
      }
      if (std::abs(std::sin(q[0] - q[1])) < kMinSingularity) {
        std::ostringstream s;
        s << "reference.waypoints_m: leg " << k << " passes through " << fmt_point(w)
          << ", a singular configuration of the arm (|sin(q1 - q2)| < " << kMinSingularity << ")";
        throw InputError(s.str());
      }
    }
  }
}

void Reference::build_numeric_path() {
  auto path = std::make_shared<IkPath>(IkPath{NumericIk(robot_, p_), {}});
  const NumericIk& ik = path->ik;
  Vec q = ik.seed();
  auto where = [&](int k, int i) {
    if (i == 0) return "reference.waypoints_m[" + std::to_string(k) + "]: " + fmt_point(p_.waypoints_m[k]);
    if (i == IkPath::kSamples) return "reference.waypoints_m[" + std::to_string(k + 1) + "]: " + fmt_point(p_.waypoints_m[k + 1]);
    const TaskVec w = p_.waypoints_m[k] + (p_.waypoints_m[k + 1] - p_.waypoints_m[k]) * (double(i) / IkPath::kSamples);
    return "reference.waypoints_m: leg " + std::to_string(k) + " at " + fmt_point(w);
  };
  for (int k = 0; k < leg_count(); ++k) {
    std::vector<Vec> qs;
    for (int i = 0; i <= IkPath::kSamples; ++i) {
      const TaskVec w = p_.waypoints_m[k] + (p_.waypoints_m[k + 1] - p_.waypoints_m[k]) * (double(i) / IkPath::kSamples);
      const double res = ik.solve(w, q, (k == 0 && i == 0) ? 1000 : 100);
      if (!(res <= NumericIk::kTolerance))
        throw InputError(where(k, i) + ": unreachable from reference.q_seed_rad (inverse kinematics residual " +
                         num(res / 1.0) + " of the robot's reach)");
      double value = 0, lo = 0, hi = 0;
      if (const int j = robot_.joint_outside_limits(q, &value, &lo, &hi); j >= 0)
        throw InputError(where(k, i) + ": needs joint " + std::to_string(j + 1) + " = " + num(value) +
                         " rad, beyond its limit [" + num(lo) + ", " + num(hi) + "]");
      if (const double sm = ik.sigma_min(q); !(sm >= kMinSigma))
        throw InputError(where(k, i) + ": a singular configuration of the robot (smallest singular value of the "
                         "scaled Jacobian " + num(sm) + " < " + num(kMinSigma) + ")");
      qs.push_back(q);
    }
    path->q.push_back(std::move(qs));
  }
  if (closed_) {
    const Vec gap = path->q.back().back() - path->q.front().front();
    int j = 0;
    if (gap.cwiseAbs().maxCoeff(&j) > 1e-6)
      throw InputError("reference.waypoints_m: the path is closed but its joint path is not: after one cycle joint " +
                       std::to_string(j + 1) + " is " + num(gap[j]) + " rad from where it started (the inverse "
                       "kinematics changed branch; choose reference.q_seed_rad or the waypoints)");
  }
  ik_ = std::move(path);
}

bool Reference::same_joint_path(const Reference& o) const {
  // joint() depends on the parameters (every field) and the robot's
  // kinematics; the rest of the object is derived from them.
  return p_ == o.p_ && robot_.same_kinematics(o.robot_);
}

TaskReference Reference::eval_leg(int leg_abs, double tau) const {
  const int n = leg_count();
  const int k = leg_abs % n;
  const TaskVec& a0 = p_.waypoints_m[k];
  const TaskVec dir = (p_.waypoints_m[k + 1] - a0) / leg_length_[k];
  const double len = leg_length_[k];
  const double dur = leg_start_[k + 1] - leg_start_[k];
  tau = std::clamp(tau, 0.0, dur);
  double s = 0, sd = 0, sdd = 0;
  if (p_.kind == ReferenceKind::paper) {
    s = p_.speed_m_per_s * tau;
    sd = p_.speed_m_per_s;
  } else {
    const double a = p_.max_accel_m_per_s2;
    const double vpk = std::min(p_.speed_m_per_s, std::sqrt(len * a));
    const double ta = vpk / a;
    if (tau < ta) {
      s = 0.5 * a * tau * tau;
      sd = a * tau;
      sdd = a;
    } else if (tau <= dur - ta) {
      s = 0.5 * a * ta * ta + vpk * (tau - ta);
      sd = vpk;
    } else {
      const double r = dur - tau;
      s = len - 0.5 * a * r * r;
      sd = a * r;
      sdd = -a;
    }
  }
  TaskReference tr;
  tr.p = a0 + dir * s;
  tr.v = dir * sd;
  tr.a = dir * sdd;
  tr.leg = leg_abs;
  return tr;
}

// Locate t on the path: absolute leg index and time into that leg. Times
// within 1e-9 s of a vertex are snapped to it (vertex times are sums of
// leg durations, sample times are k / rate: they must compare equal when
// they mean the same instant). right = true: at a vertex, the leg that
// starts there; false: the leg that ends there.
std::pair<int, double> Reference::locate(double t, bool right) const {
  const double T = cycle_duration_s();
  const int n = leg_count();
  constexpr double kSnap = kSnap_s;
  if (t <= 0.0) return {0, 0.0};
  if (!closed_ && t >= T - kSnap) {
    if (right || t > T + kSnap) return {n - 1, leg_start_[n] - leg_start_[n - 1]};
  }
  int cycle = static_cast<int>(std::floor(t / T));
  double tl = t - cycle * T;
  if (tl > T - kSnap) {  // at (or within round-off of) the end of a cycle
    ++cycle;
    tl = 0.0;
  }
  if (tl < kSnap) tl = 0.0;
  int k = static_cast<int>(std::upper_bound(leg_start_.begin(), leg_start_.end(), tl + kSnap) - leg_start_.begin()) - 1;
  k = std::clamp(k, 0, n - 1);
  double tau = tl - leg_start_[k];
  if (std::abs(tau) <= kSnap) tau = 0.0;
  if (!right && tau == 0.0 && (cycle > 0 || k > 0)) {  // at a vertex: the leg that ends here
    if (k == 0) {
      --cycle;
      k = n - 1;
    } else {
      --k;
    }
    tau = leg_start_[k + 1] - leg_start_[k];
  }
  if (!closed_) cycle = 0;
  return {cycle * n + k, tau};
}

TaskReference Reference::task(double t_sim) const {
  const double t = t_sim + p_.time_offset_s;
  const auto [leg, tau] = locate(t, true);
  TaskReference tr = eval_leg(leg, tau);
  if (!closed_ && t >= cycle_duration_s()) tr.v.setZero(), tr.a.setZero();
  return tr;
}

TaskReference Reference::task_left(double t_sim) const {
  const auto [leg, tau] = locate(t_sim + p_.time_offset_s, false);
  return eval_leg(leg, tau);
}

Vec Reference::joint_position(const TaskVec& p, int leg) const {
  const int k = leg % leg_count();
  const TaskVec& a0 = p_.waypoints_m[k];
  const double s = (p_.waypoints_m[k + 1] - a0).dot(p - a0) / (leg_length_[k] * leg_length_[k]);
  const int i = std::clamp(static_cast<int>(std::lround(s * IkPath::kSamples)), 0, IkPath::kSamples);
  Vec q = ik_->q[k][i];
  const double res = ik_->ik.solve(p, q);
  if (!(res <= NumericIk::kTolerance))
    throw InputError("reference: point " + fmt_point(p) + " on leg " + std::to_string(k) +
                     ": the inverse kinematics did not converge (residual " + num(res) + ")");
  return q;
}

JointReference Reference::to_joint(const TaskReference& tr) const {
  JointReference jr;
  jr.leg = tr.leg;
  jr.p = tr.p;
  if (ik_) {
    jr.q = joint_position(tr.p, tr.leg);
    ik_->ik.rates(jr.q, tr.v, tr.a, jr.dq, jr.ddq);
    return jr;
  }
  const Vec2 p = planar_point(tr.p), v = planar_point(tr.v), a = planar_point(tr.a);
  if (!inverse_kinematics(arm(), p, p_.elbow, jr.q))
    throw InputError("reference: point " + fmt_point(p) + " out of reach");  // excluded by the constructor
  // J and Jdot dq of the 2-link arm from one sin/cos per joint.
  const double l1 = arm().parameters().link_lengths_m[0], l2 = arm().parameters().link_lengths_m[1];
  const double s1 = std::sin(jr.q[0]), c1 = std::cos(jr.q[0]), s2 = std::sin(jr.q[1]), c2 = std::cos(jr.q[1]);
  Eigen::Matrix2d j2;
  j2 << l1 * c1, l2 * c2, -l1 * s1, -l2 * s2;
  const Eigen::Matrix2d jinv = j2.inverse();
  jr.dq = jinv * v;
  const double w1 = jr.dq[0] * jr.dq[0], w2 = jr.dq[1] * jr.dq[1];
  const Eigen::Vector2d jdq(-l1 * w1 * s1 - l2 * w2 * s2, -l1 * w1 * c1 - l2 * w2 * c2);
  jr.ddq = jinv * (a - jdq);
  return jr;
}

JointReference Reference::joint(double t) const { return to_joint(task(t)); }
JointReference Reference::joint_left(double t) const { return to_joint(task_left(t)); }

std::vector<ReferenceEvent> Reference::events(double t_end) const {
  std::vector<ReferenceEvent> out;
  const int n = leg_count();
  const double T = cycle_duration_s();
  const double off = p_.time_offset_s;
  // Start at the cycle the offset reaches (a large offset must not loop over skipped cycles),
  // and bound the count: every event costs a restart of the integrator.
  long first = 0;
  if (closed_ && T > 0.0 && off > T) first = static_cast<long>(std::floor(off / T) - 1.0) * n;
  for (long leg = std::max(0L, first);; ++leg) {
    if (out.size() >= kMaxReferenceEvents)
      throw InputError("reference.speed_m_per_s: " + (std::ostringstream() << p_.speed_m_per_s).str() + ": the run would hold more than " +
                       std::to_string(kMaxReferenceEvents) + " reference vertex events (lower the speed or simulation.duration_s)");
    const long cycle = leg / n, k = leg % n;
    const double t = cycle * T + leg_start_[k + 1];  // end of this leg, on the path's own clock
    if (t - off > t_end + 1e-9) break;
    if (t - off <= kSnap_s) {  // passed before the simulation clock starts
      if (!closed_ && k == n - 1) break;
      continue;
    }
    ReferenceEvent ev;
    ev.t = t - off;
    ev.from_leg = leg;
    const double dur = leg_start_[k + 1] - leg_start_[k];
    ev.dqd_minus = to_joint(eval_leg(leg, dur)).dq;
    if (!closed_ && k == n - 1) {  // end of an open path: the reference stops there
      ev.to_leg = leg;
      ev.dqd_plus = Vec::Zero(robot_.dof());
      out.push_back(ev);
      break;
    }
    ev.to_leg = leg + 1;
    ev.dqd_plus = to_joint(eval_leg(leg + 1, 0.0)).dq;
    out.push_back(ev);
  }
  return out;
}

}  // namespace switchtune
