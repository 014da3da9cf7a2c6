#pragma once
/// @file dynamics.hpp
/// Constrained forward dynamics (index-1 form with Baumgarte stabilisation),
/// the impact map and the switching guards (SPEC section 2).

#include "switchtune/core/guide.hpp"
#include "switchtune/core/robot_model.hpp"
#include "switchtune/core/types.hpp"

namespace switchtune {

/// Result of the constrained dynamics at one state.
struct ConstrainedAcceleration {
  Vec ddq;                ///< joint accelerations [rad/s^2]
  ConstraintVec lambda;   ///< Lagrange multipliers of the active rows [N]
  Vec f;                  ///< f_sigma = J' D' lambda, the constraint torque [N m]
};

/// Active constraint rows A = D_sigma J(q), one per active face normal (m x n,
/// m = 0 in free motion).
ConstraintMat constraint_rows(const RobotModel& robot, const FaceChain& guide, const Mode& mode, const Vec& q);

/// Solves [M -A'; A 0][ddq; lambda] = [tau - C dq - G; -D Jdot dq - 2 wb A dq - wb^2 phi]
/// (free motion: M ddq = tau - C dq - G, lambda empty, f = 0).
ConstrainedAcceleration constrained_dynamics(const RobotModel& robot, const FaceChain& guide, const Mode& mode, const Vec& q,
                                             const Vec& dq, const Vec& tau);

/// The joint accelerations of constrained_dynamics only, on raw arrays of
/// size n (the integrators' right-hand side): the same formulas, with a
/// fixed-size, allocation-free kernel for the paper's case (a 2-link PlanarArm,
/// one active row, Christoffel C) and constrained_dynamics otherwise. Returns whether
/// every ddq is finite.
bool constrained_acceleration(const RobotModel& robot, const FaceChain& guide, const Mode& mode, const double* q, const double* dq,
                              const double* tau, double* ddq);

/// Impact map of a switch into `mode`: dq+ = dq- - (1+e) M^-1 A' (A M^-1 A')^-1 A dq-
/// (dq- itself in free motion).
Vec impact(const RobotModel& robot, const FaceChain& guide, const Mode& mode, const Vec& q, const Vec& dq, double restitution);

/// A corner is left only once the released constraint pulls harder than this [N].
inline constexpr double kCornerReleaseForce = 1e-6;

/// Number of guard functions evaluated in every mode (unused ones are constant 1).
inline constexpr int kGuardCount = 2;

/// Guard values; an event is a crossing from positive to negative.
///  - on face k: g[0] = h_f - e_f . (p - o_k) (forward edge), g[1] = h_b - e_b . (p - o_k)
///    (backward edge), 1 where the face has no such edge (planar: L_k - arc, arc);
///  - in free motion: both 1;
///  - in a corner between k and k+1: g[0] = F . d_out for leaving onto k,
///    g[1] = F . d_out for leaving onto k+1, F the force of the released row
///    (negative when the constraint holds the end effector back from leaving),
///    plus kCornerReleaseForce.
void guards(const RobotModel& robot, const FaceChain& guide, const Mode& mode, const Vec& q, const Vec& dq, const Vec& tau,
            double g[kGuardCount]);

}  // namespace switchtune
