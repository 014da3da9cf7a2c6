#pragma once
/// @file robot_model.hpp
/// The robot as the rest of the core sees it (issue 19, docs/design/general-robots.md
/// section 2): an immutable value over the implementations of a serial chain
/// behind one interface (M, C, G, the tool point's kinematics, energies).
/// The implementations: PlanarArm (the paper's point-mass chain, closed forms,
/// the default) and KdlChain (any serial chain, e.g. from a URDF, evaluated
/// with KDL). The planar chain's closed-form pieces (the 2-link IK, the
/// paper's fixed-size kernels) stay reachable through planar_arm(), which is
/// null for any other robot.

#include <optional>
#include <variant>

#include "switchtune/core/arm.hpp"
#include "switchtune/core/kdl_chain.hpp"
#include "switchtune/core/types.hpp"

namespace switchtune {

/// M, h = C(q, dq) dq + G, J, Jdot dq and the tool point at one state (the
/// integrators' right-hand side). J has task_dim() rows, jdq and p task_dim()
/// entries.
struct RobotTerms {
  Mat M;        ///< mass matrix
  Vec h;        ///< C(q, dq) dq + G(q)
  TaskJac J;    ///< tool-point Jacobian, d x n
  TaskVec jdq;  ///< Jdot dq of the tool point
  TaskVec p;    ///< tool point [m]
};

/// Immutable robot model, a value: copying it copies the robot (SystemModel,
/// Reference and ControlLaw each hold one).
///
/// Every method dispatches to the implementation held in one place
/// (robot_model.cpp): a new implementation is one more alternative of the
/// variant and one more branch per method there.
class RobotModel {
 public:
  /// The paper's arm (PlanarArm's default).
  RobotModel() : RobotModel(PlanarArm{}) {}
  /// Implicit: a PlanarArm is a robot model, so call sites and aggregates
  /// given a PlanarArm (SystemModel{arm, ...}) take it as one.
  RobotModel(PlanarArm arm) : impl_(std::move(arm)) {}
  /// Implicit, as for PlanarArm. The task space: a chain that is planar
  /// (KdlChain::planar) about the z axis moves its tool point in the x-y plane,
  /// task_dim() = 2 (x, y); any other chain has task_dim() = 3 (x, y, z).
  RobotModel(KdlChain chain) : impl_(std::move(chain)) {}

  /// Number of joints n.
  int dof() const;
  /// Dimension d of the tool point: 2 for a planar robot.
  int task_dim() const;
  /// Whether the tool moves in the x-y plane (the planar guide applies);
  /// task_dim() == 2 exactly then.
  bool planar() const;

  Mat mass_matrix(const Vec& q) const;
  /// Whether mass_matrix_derivative has a closed form.
  bool has_analytic_mdot() const;
  /// dM/dt along dq in closed form; empty if the robot has none (the model
  /// check then differentiates M numerically).
  std::optional<Mat> mass_matrix_derivative(const Vec& q, const Vec& dq) const;
  Vec gravity(const Vec& q) const;
  /// c(q, v) = C(q, v) v, the velocity-product torque at velocity v.
  Vec coriolis_vector(const Vec& q, const Vec& v) const;
  /// C(q, dq) w with the robot's C (Christoffel unless a PlanarArm is built
  /// with the paper's eq. 61): PlanarArm's closed form; for a robot that only
  /// has c(q, v), coriolis_times_by_polarization. Not coriolis_vector(q, w) = C(q, w) w.
  Vec coriolis_times(const Vec& q, const Vec& dq, const Vec& w) const;
  /// The matrix C(q, dq): PlanarArm's closed form, else column j = C(q, dq) e_j.
  Mat coriolis_matrix(const Vec& q, const Vec& dq) const;

  /// Tool point p(q) [m], task_dim() entries (PlanarArm: the end effector,
  /// the same numbers as PlanarArm::end_effector).
  TaskVec tool_point(const Vec& q) const;
  /// dp/dq, task_dim() x n.
  TaskJac tool_jacobian(const Vec& q) const;
  /// Jdot(q, dq) dq of the tool point, task_dim() entries.
  TaskVec tool_jdot_qdot(const Vec& q, const Vec& dq) const;

  /// 1/2 dq' M dq [J].
  double kinetic_energy(const Vec& q, const Vec& dq) const;
  /// Potential energy of gravity [J].
  double potential_energy(const Vec& q) const;
  /// M, C dq + G, J, Jdot dq and p together (same values as the separate calls).
  RobotTerms terms(const Vec& q, const Vec& dq) const;

  /// A copy with masses and lengths scaled and the given C variant (the
  /// controller's model in mismatch studies).
  /// @throws InputError if this robot cannot be scaled so.
  RobotModel scaled(double mass_scale, double length_scale, CoriolisModel coriolis) const;

  /// Size of the robot [m]: the longest distance of the tool point from the
  /// first joint (PlanarArm: the sum of the link lengths; KdlChain: its reach_m()).
  double reach_m() const;

  /// Whether the tool frame's orientation is part of the model (KdlChain):
  /// tool_frame, tool_frame_jacobian and tool_frame_jdot_qdot exist.
  bool has_tool_frame() const { return kdl_chain() != nullptr; }
  /// The tool frame in the base frame (3-D even when task_dim() is 2).
  /// @throws std::logic_error unless has_tool_frame().
  Eigen::Isometry3d tool_frame(const Vec& q) const;
  /// 6 x n: the tool point's velocity (rows 0-2) and the angular velocity (3-5).
  /// @throws std::logic_error unless has_tool_frame().
  Jac6 tool_frame_jacobian(const Vec& q) const;
  /// Jdot dq of tool_frame_jacobian. @throws std::logic_error unless has_tool_frame().
  Vec6 tool_frame_jdot_qdot(const Vec& q, const Vec& dq) const;
  /// The joints' position limits in this model's coordinates, as a test:
  /// the index of the first joint outside its range at q (and `value`, `lower`,
  /// `upper` of it, in the chain's relative coordinates), or -1 (PlanarArm: no limits).
  int joint_outside_limits(const Vec& q, double* value = nullptr, double* lower = nullptr, double* upper = nullptr) const;
  /// Whether `o` has the same kinematics (tool point as a function of q):
  /// PlanarArm: the same link lengths; KdlChain: the same chain and coordinates.
  bool same_kinematics(const RobotModel& o) const;

  /// The planar chain, for its closed-form pieces; null for any other robot.
  const PlanarArm* planar_arm() const { return std::get_if<PlanarArm>(&impl_); }
  /// The KDL chain; null for any other robot.
  const KdlChain* kdl_chain() const { return std::get_if<KdlChain>(&impl_); }

 private:
  std::variant<PlanarArm, KdlChain> impl_;
};

/// C(q, dq) w from the velocity-product torque c(q, v) = C(q, v) v alone, by
/// polarization (SPEC section 8; docs/design/general-robots.md 2.3): c is the
/// quadratic form of the symmetric bilinear form B(q; u, w) = C(q, u) w of the
/// Christoffel C, so C(q, dq) w = 1/4 [c(q, dq + w) - c(q, dq - w)]. Evaluated
/// with unit vectors, |dq| |w| 1/4 [c(q, u + v) - c(q, u - v)] with u = dq/|dq|
/// and v = w/|w|, so that neither vector's size drowns the other's in round-off;
/// zero if either is zero. Works for anything with coriolis_vector(q, v). The
/// C it gives is the Christoffel one: for a C that is not (the paper's eq. 61)
/// it is not that C. Not coriolis_vector(q, w) = C(q, w) w.
template <class Robot>
Vec coriolis_times_by_polarization(const Robot& robot, const Vec& q, const Vec& dq, const Vec& w) {
  const double ndq = dq.norm(), nw = w.norm();
  if (ndq == 0.0 || nw == 0.0) return Vec::Zero(dq.size());
  const Vec u = dq / ndq, v = w / nw;
  return (ndq * nw * 0.25) * (robot.coriolis_vector(q, u + v) - robot.coriolis_vector(q, u - v));
}

/// The matrix C(q, dq) from products C(q, dq) e_j, column by column (for a
/// robot whose C exists only as products, e.g. by polarization).
template <class Robot>
Mat coriolis_matrix_by_columns(const Robot& robot, const Vec& q, const Vec& dq) {
  const int n = static_cast<int>(dq.size());
  Mat c(n, n);
  for (int j = 0; j < n; ++j) c.col(j) = robot.coriolis_times(q, dq, Vec::Unit(n, j));
  return c;
}

}  // namespace switchtune
