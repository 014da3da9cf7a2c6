#include "switchtune/core/reference.hpp"

#include <algorithm>
#include <Eigen/LU>

#include <cmath>
#include <sstream>

namespace switchtune {
namespace {
std::string fmt_point(const Vec2& p) {
  std::ostringstream s;
  s << "(" << p.x() << ", " << p.y() << ")";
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
  for (std::size_t j = 1; j < waypoints_m.size(); ++j)
    if ((waypoints_m[j] - waypoints_m[j - 1]).norm() < 1e-9)
      return fail("reference.waypoints_m[" + std::to_string(j) + "]: repeats the previous waypoint");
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
  return true;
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

Reference::Reference(ReferenceParameters p, const RobotModel& robot) : p_(std::move(p)), robot_(robot) {
  std::string why;
  if (!p_.IsValid(&why)) throw InputError(why);
  if (!robot_.planar_arm())
    throw InputError("robot: the closed-form inverse kinematics of the reference needs a planar arm (robot.link_lengths_m)");
  if (robot_.dof() != 2)
    throw InputError("robot.link_lengths_m: the closed-form inverse kinematics of the reference needs a 2-link arm, got " +
                     std::to_string(robot_.dof()) + " links");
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
  // Reachability and distance from singularity: check every waypoint, then
  // sample every leg densely (the path is a straight line between them).
  const double l1 = arm().parameters().link_lengths_m[0], l2 = arm().parameters().link_lengths_m[1];
  for (std::size_t j = 0; j < p_.waypoints_m.size(); ++j) {
    Vec q;
    const Vec2& w = p_.waypoints_m[j];
    if (!inverse_kinematics(arm(), w, p_.elbow, q)) {
      std::ostringstream s;
      s << "reference.waypoints_m[" << j << "]: " << fmt_point(w) << ": out of reach (|p| = " << w.norm()
        << " m, reach [" << std::abs(l1 - l2) << ", " << l1 + l2 << "] m)";
      throw InputError(s.str());
    }
  }
  for (int k = 0; k < leg_count(); ++k) {
    for (int i = 0; i <= 200; ++i) {
      const Vec2 w = p_.waypoints_m[k] + (p_.waypoints_m[k + 1] - p_.waypoints_m[k]) * (i / 200.0);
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

bool Reference::same_joint_path(const Reference& o) const {
  // joint() depends on the parameters (every field) and the link lengths; the
  // rest of the object is derived from them.
  return p_ == o.p_ && arm().parameters().link_lengths_m == o.arm().parameters().link_lengths_m;
}

TaskReference Reference::eval_leg(int leg_abs, double tau) const {
  const int n = leg_count();
  const int k = leg_abs % n;
  const Vec2& a0 = p_.waypoints_m[k];
  const Vec2 dir = (p_.waypoints_m[k + 1] - a0) / leg_length_[k];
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

JointReference Reference::to_joint(const TaskReference& tr) const {
  JointReference jr;
  jr.leg = tr.leg;
  jr.p = tr.p;
  if (!inverse_kinematics(arm(), tr.p, p_.elbow, jr.q))
    throw InputError("reference: point " + fmt_point(tr.p) + " out of reach");  // excluded by the constructor
  // J and Jdot dq of the 2-link arm from one sin/cos per joint.
  const double l1 = arm().parameters().link_lengths_m[0], l2 = arm().parameters().link_lengths_m[1];
  const double s1 = std::sin(jr.q[0]), c1 = std::cos(jr.q[0]), s2 = std::sin(jr.q[1]), c2 = std::cos(jr.q[1]);
  Eigen::Matrix2d j2;
  j2 << l1 * c1, l2 * c2, -l1 * s1, -l2 * s2;
  const Eigen::Matrix2d jinv = j2.inverse();
  jr.dq = jinv * tr.v;
  const double w1 = jr.dq[0] * jr.dq[0], w2 = jr.dq[1] * jr.dq[1];
  const Eigen::Vector2d jdq(-l1 * w1 * s1 - l2 * w2 * s2, -l1 * w1 * c1 - l2 * w2 * c2);
  jr.ddq = jinv * (tr.a - jdq);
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
      ev.dqd_plus = Vec::Zero(2);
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
