#pragma once
/// @file reference.hpp
/// End-effector reference along a closed polyline of waypoints (SPEC section 3)
/// and its joint-space image by closed-form inverse kinematics.

#include <string>
#include <utility>
#include <vector>

#include "switchtune/core/arm.hpp"
#include "switchtune/core/robot_model.hpp"
#include "switchtune/core/types.hpp"

namespace switchtune {

struct ReferenceParameters {
  ReferenceKind kind = ReferenceKind::paper;
  /// Waypoints [m]; the paper's path. If the last equals the first the path repeats.
  std::vector<Vec2> waypoints_m{Vec2(0.3, 1.2), Vec2(0.5, 1.2), Vec2(0.5, 1.5), Vec2(0.5, 1.2), Vec2(0.3, 1.2)};
  double speed_m_per_s = 0.24;        ///< cruise speed on every leg [m/s], > 0
  double max_accel_m_per_s2 = 2.4;    ///< smoothed only: acceleration bound [m/s^2], > 0
  ElbowBranch elbow = ElbowBranch::positive;  ///< sign of q2 - q1
  /// The reference runs this far ahead of the simulation clock: qd(t) is the
  /// path at t + time_offset_s [s], >= 0. A phase offset in [0, T_s) moves the
  /// vertices off the control-sample grid (SPEC section 5, phase averaging).
  double time_offset_s = 0.0;
  bool IsValid(std::string* why) const;
  /// Every field, exactly (Reference::same_joint_path).
  bool operator==(const ReferenceParameters&) const = default;
};

/// Task-space reference at one instant.
struct TaskReference {
  Vec2 p, v, a;  ///< position [m], velocity [m/s], acceleration [m/s^2]
  int leg = 0;   ///< index of the leg (cumulative over repetitions)
};

/// Joint-space reference at one instant.
struct JointReference {
  Vec q, dq, ddq;  ///< qd [rad], dqd [rad/s], ddqd [rad/s^2]
  TaskVec p = TaskVec::Zero(2);  ///< the task-space point it is the image of [m]
  int leg = 0;
};

/// A vertex of the reference path reached at time t (a "reference event").
struct ReferenceEvent {
  double t = 0.0;
  int from_leg = 0, to_leg = 0;
  Vec dqd_minus, dqd_plus;  ///< joint reference velocity just before / after
};

/// Immutable reference: time -> (p, v, a) -> (qd, dqd, ddqd).
class Reference {
 public:
  /// Times within this of a vertex are at the vertex [s].
  static constexpr double kSnap_s = 1e-9;

  /// @throws InputError if invalid, if the robot is not a 2-link PlanarArm
  /// (closed-form IK), or if any point of the path is out of reach or at a
  /// singular configuration (the message names the waypoint or leg).
  Reference(ReferenceParameters p, const RobotModel& robot);

  const ReferenceParameters& parameters() const { return p_; }
  /// Whether `o` gives the same joint reference at every instant: the same
  /// parameters and link lengths (what joint() depends on), compared exactly.
  bool same_joint_path(const Reference& o) const;
  /// The same path with another time offset (reachability does not depend on it).
  /// @pre offset_s >= 0 and finite.
  Reference with_time_offset(double offset_s) const {
    Reference r = *this;
    r.p_.time_offset_s = offset_s;
    return r;
  }
  /// Duration of one pass along the waypoints [s].
  double cycle_duration_s() const { return leg_start_.back(); }
  /// Whether the path repeats (last waypoint = first).
  bool closed() const { return closed_; }
  /// Right-continuous task reference at t (at a vertex: the new leg).
  TaskReference task(double t) const;
  /// Left limit of the task reference at t.
  TaskReference task_left(double t) const;
  JointReference joint(double t) const;
  JointReference joint_left(double t) const;
  /// Vertices reached in (0, t_end] with their joint velocity jumps.
  /// @throws InputError if there would be more than kMaxReferenceEvents.
  std::vector<ReferenceEvent> events(double t_end) const;
  static constexpr std::size_t kMaxReferenceEvents = 1'000'000;
  /// Joint-space image of a task reference.
  JointReference to_joint(const TaskReference& tr) const;

  /// Closed-form IK of the 2-link arm with absolute angles from +y.
  /// @returns false if p is out of reach.
  static bool inverse_kinematics(const PlanarArm& arm, const Vec2& p, ElbowBranch elbow, Vec& q);

 private:
  TaskReference eval_leg(int leg_abs, double tau) const;
  std::pair<int, double> locate(double t, bool right) const;
  int leg_count() const { return static_cast<int>(leg_start_.size()) - 1; }
  // The planar chain of robot_ (the constructor checks there is one).
  const PlanarArm& arm() const { return *robot_.planar_arm(); }
  ReferenceParameters p_;
  RobotModel robot_;
  bool closed_ = false;
  std::vector<double> leg_start_;  // leg_start_[k]: start time of leg k within a cycle; back() = cycle
  std::vector<double> leg_length_;
};

}  // namespace switchtune
