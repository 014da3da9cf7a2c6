#pragma once
/// @file reference.hpp
/// End-effector reference along a closed polyline of waypoints (SPEC section 3)
/// and its joint-space image: the closed-form inverse kinematics of the
/// paper's 2-link PlanarArm, or NumericIk (damped Newton) for any other robot
/// (SPEC section 8; docs/design/general-robots.md section 4).

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "switchtune/core/arm.hpp"
#include "switchtune/core/robot_model.hpp"
#include "switchtune/core/types.hpp"

namespace switchtune {

struct ReferenceParameters {
  ReferenceKind kind = ReferenceKind::paper;
  /// Waypoints [m], each of the robot's task dimension (2 or 3); the paper's
  /// path. If the last equals the first the path repeats.
  std::vector<TaskVec> waypoints_m{Vec2(0.3, 1.2), Vec2(0.5, 1.2), Vec2(0.5, 1.5), Vec2(0.5, 1.2), Vec2(0.3, 1.2)};
  double speed_m_per_s = 0.24;        ///< cruise speed on every leg [m/s], > 0
  double max_accel_m_per_s2 = 2.4;    ///< smoothed only: acceleration bound [m/s^2], > 0
  ElbowBranch elbow = ElbowBranch::positive;  ///< sign of q2 - q1
  /// The reference runs this far ahead of the simulation clock: qd(t) is the
  /// path at t + time_offset_s [s], >= 0. A phase offset in [0, T_s) moves the
  /// vertices off the control-sample grid (SPEC section 5, phase averaging).
  double time_offset_s = 0.0;
  /// NumericIk only (every robot but the 2-link PlanarArm). The joint
  /// configuration the IK starts the path from; it picks the IK branch [rad].
  /// Empty: all zeros.
  std::vector<double> q_seed_rad;
  /// NumericIk with a tool frame and n >= 6 on a 3-D task: the tool's fixed
  /// orientation (roll, pitch, yaw about the base's x, y, z) [rad]. Empty: the
  /// orientation at q_seed_rad.
  std::vector<double> orientation_rpy_rad;
  /// NumericIk: joints (0-based) held at their q_seed_rad value, one per joint
  /// beyond the task's rows (redundant arms). Empty: chosen automatically.
  std::vector<int> posture_joints;
  bool IsValid(std::string* why) const;
  /// Every field, exactly (Reference::same_joint_path).
  bool operator==(const ReferenceParameters& o) const;
};

/// Task-space reference at one instant.
struct TaskReference {
  TaskVec p, v, a;  ///< position [m], velocity [m/s], acceleration [m/s^2]; d entries
  int leg = 0;      ///< index of the leg (cumulative over repetitions)
};

/// Inverse kinematics of any robot by damped Newton (Levenberg-Marquardt,
/// then undamped Newton to round-off) on a square task: the tool point
/// (task_dim() rows, scaled by 1/reach), the tool orientation if the robot has
/// a tool frame, a 3-D task and n >= 6 (3 rows: the rotation vector of
/// R_d R(q)'), and one row per posture joint held at its seed value for the
/// joints left over. Immutable; every method is a pure function of its
/// arguments (deterministic whatever the caller or the thread).
class NumericIk {
 public:
  /// Residual (scaled, dimensionless) below which a solve counts as converged.
  static constexpr double kTolerance = 1e-12;
  /// @throws InputError (naming the reference.* field) if the seed, the
  /// orientation or the posture joints do not fit the robot, or the robot
  /// has fewer joints than the task has rows.
  NumericIk(const RobotModel& robot, const ReferenceParameters& p);
  /// Rows of the task without the posture rows: d, or d + 3 with orientation.
  int task_rows() const { return task_rows_; }
  bool uses_orientation() const { return orient_; }
  const std::vector<int>& posture_joints() const { return posture_; }
  const Vec& seed() const { return seed_; }
  /// Solves p(q) = p (and the orientation and posture rows), starting from q.
  /// @returns the final residual's norm (scaled); converged iff <= kTolerance.
  double solve(const TaskVec& p, Vec& q, int max_iterations = 100) const;
  /// dq = Jx^-1 [v; 0], ddq = Jx^-1 ([a; 0] - Jxdot dq) at q (Jx the task's square Jacobian).
  void rates(const Vec& q, const TaskVec& v, const TaskVec& a, Vec& dq, Vec& ddq) const;
  /// Smallest singular value of the scaled square Jacobian at q.
  double sigma_min(const Vec& q) const;

 private:
  Mat jacobian(const Vec& q) const;  // R x n, R = n
  Vec residual(const TaskVec& p, const Vec& q) const;
  RobotModel robot_;
  double scale_ = 1.0;  // 1 / reach
  bool orient_ = false;
  int task_rows_ = 0;
  Vec seed_;
  Eigen::Matrix3d rd_ = Eigen::Matrix3d::Identity();
  std::vector<int> posture_;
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

  /// Smallest singular value of NumericIk's scaled Jacobian accepted along the path.
  static constexpr double kMinSigma = 1e-3;

  /// The 2-link PlanarArm uses the closed-form IK, every other robot NumericIk,
  /// solved once here on 201 points per leg (continued from q_seed_rad) and
  /// stored: joint(t) starts Newton from the nearest stored point.
  /// @throws InputError if invalid, or if any point of the path is out of
  /// reach, at a singular configuration or beyond a joint limit, or if the
  /// joint path of a closed path does not close (the message names the
  /// waypoint or leg and the value).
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
  /// Whether joint() uses NumericIk (any robot but the 2-link PlanarArm).
  bool numeric() const { return ik_ != nullptr; }
  /// The joint configuration at task point p on leg `leg` (a joint-space
  /// inverse kinematics, with the warm start of joint()).
  /// @throws InputError if it does not converge.
  Vec joint_position(const TaskVec& p, int leg) const;

 private:
  struct IkPath;  // NumericIk and its stored solutions (reference.cpp)
  void check_closed_form_path() const;
  void build_numeric_path();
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
  std::shared_ptr<const IkPath> ik_;  // null: closed form
};

}  // namespace switchtune
