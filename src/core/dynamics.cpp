#include "switchtune/core/dynamics.hpp"

#include <Eigen/Cholesky>
#include <Eigen/LU>

#include <cmath>

namespace switchtune {

namespace {
/// The active rows n_k' J of a mode, with the face normals and the tool
/// Jacobian in the fixed-size types of the task dimension D (D = 2: Vec2 and
/// Jac, the fixed-size product the paper's outputs were computed with).
template <int D>
ConstraintMat rows_of(const FaceChain& faces, const Mode& mode, const TaskJac& j, int n) {
  const FixedTaskJac<D> jac = fixed_jacobian<D>(j);
  const int m = faces.rows(mode);
  ConstraintMat a(m, n);
  for (int r = 0; r < m; ++r) a.row(r) = faces.face<D>(mode.segment + r).normal.transpose() * jac;
  return a;
}
}  // namespace

ConstraintMat constraint_rows(const RobotModel& robot, const FaceChain& faces, const Mode& mode, const Vec& q) {
  if (faces.rows(mode) == 0) return ConstraintMat(0, robot.dof());
  if (faces.dim() == 2) return rows_of<2>(faces, mode, robot.tool_jacobian(q), robot.dof());
  return rows_of<3>(faces, mode, robot.tool_jacobian(q), robot.dof());
}

namespace {
/// The paper's case of constrained_dynamics written out for fixed sizes: a
/// 2-link PlanarArm with Christoffel C, one active row of a planar chain (not
/// a corner, not free motion). Returns the arm in that case, else null.
const PlanarArm* fixed_size_case(const RobotModel& robot, const FaceChain& faces, const Mode& mode) {
  const PlanarArm* arm = robot.planar_arm();
  return (arm && arm->dof() == 2 && faces.dim() == 2 && faces.rows(mode) == 1 &&
          arm->parameters().coriolis == CoriolisModel::christoffel)
             ? arm
             : nullptr;
}
/// Rows A and right-hand sides -n' Jdot dq - 2 wb A dq - wb^2 phi of the
/// active faces, in the fixed-size types of the task dimension D (exact
/// copies of the terms).
template <int D>
void active_rows(const FaceChain& faces, const Mode& mode, const RobotTerms& t, const Vec& dq, double wb,
                 ConstraintMat& a, ConstraintVec& rhs2) {
  const FixedTaskJac<D> jac = fixed_jacobian<D>(t.J);
  const FixedTaskVec<D> jdq = fixed_point<D>(t.jdq), p = fixed_point<D>(t.p);
  for (int r = 0; r < a.rows(); ++r) {
    const Face<D>& face = faces.face<D>(mode.segment + r);
    const FixedTaskVec<D>& nr = face.normal;
    a.row(r) = nr.transpose() * jac;
    rhs2[r] = -nr.dot(jdq) - 2.0 * wb * a.row(r).dot(dq) - wb * wb * face.phi(p);
  }
}
/// PlanarArm::terms and the m = 1 solve of constrained_dynamics for n = 2:
/// ddq, the multiplier and the row a0 = (n' J)'.
void constrained_dynamics_2(const PlanarArm& arm, const FaceChain& guide, const Mode& mode, const double* q, const double* dq,
                          const double* tau, double* ddq, double& lam, Eigen::Vector2d& a0) {
  // PlanarArm::terms and the m = 1 branch of constrained_dynamics, written out for n = 2.
  const double l1 = arm.parameters().link_lengths_m[0], l2 = arm.parameters().link_lengths_m[1];
  double s1, c1, s2, c2;
  joint_sincos(0, q[0], s1, c1);
  joint_sincos(1, q[1], s2, c2);
  const double a12 = arm.inertia_coefficient(0, 1);
  const double m12 = a12 * (c1 * c2 + s1 * s2);
  const double s12 = s1 * c2 - c1 * s2;  // sin(q1 - q2)
  const double h1 = -arm.gravity_coefficient(0) * s1 + a12 * s12 * dq[1] * dq[1];
  const double h2 = -arm.gravity_coefficient(1) * s2 - a12 * s12 * dq[0] * dq[0];
  Eigen::Matrix2d mm;
  mm << arm.inertia_coefficient(0, 0), m12, m12, arm.inertia_coefficient(1, 1);
  Eigen::Matrix2d jac;
  jac << l1 * c1, l2 * c2, -l1 * s1, -l2 * s2;
  const Vec2 p(l1 * s1 + l2 * s2, l1 * c1 + l2 * c2);
  const Vec2 jdq(-(l1 * dq[0] * dq[0] * s1 + l2 * dq[1] * dq[1] * s2), -(l1 * dq[0] * dq[0] * c1 + l2 * dq[1] * dq[1] * c2));
  const double wb = guide.baumgarte_rate_per_s();
  const Vec2& nr = guide.row_normal(mode, 0);
  a0 = jac.transpose() * nr;
  const Eigen::Vector2d dqv(dq[0], dq[1]);
  const double rhs2 = -nr.dot(jdq) - 2.0 * wb * a0.dot(dqv) - wb * wb * guide.row_phi(mode, 0, p);
  const Eigen::Matrix2d minv = mm.inverse();
  const Eigen::Vector2d mr = minv * Eigen::Vector2d(tau[0] - h1, tau[1] - h2);
  const Eigen::Vector2d ma = minv * a0;
  lam = (rhs2 - a0.dot(mr)) / a0.dot(ma);
  ddq[0] = mr[0] + ma[0] * lam;
  ddq[1] = mr[1] + ma[1] * lam;
}
}  // namespace

ConstrainedAcceleration constrained_dynamics(const RobotModel& robot, const FaceChain& guide, const Mode& mode, const Vec& q,
                                             const Vec& dq, const Vec& tau) {
  if (const PlanarArm* arm = fixed_size_case(robot, guide, mode); arm && q.size() == 2 && dq.size() == 2 && tau.size() == 2) {
    ConstrainedAcceleration out;
    out.ddq.resize(2);
    double lam;
    Eigen::Vector2d a0;
    constrained_dynamics_2(*arm, guide, mode, q.data(), dq.data(), tau.data(), out.ddq.data(), lam, a0);
    out.lambda = ConstraintVec::Constant(1, lam);
    out.f = a0 * lam;
    return out;
  }
  const int m = guide.rows(mode);
  const double wb = guide.baumgarte_rate_per_s();
  const RobotTerms t = robot.terms(q, dq);
  const Vec rhs1 = tau - t.h;
  ConstrainedAcceleration out;
  if (m == 0) {
    // Free motion: no constraint, M ddq = tau - C dq - G.
    out.ddq = Eigen::LLT<Mat>(t.M).solve(rhs1);
    out.lambda = ConstraintVec(0);
    out.f = Vec::Zero(robot.dof());
    return out;
  }
  ConstraintMat a(m, robot.dof());
  ConstraintVec rhs2(m);
  if (guide.dim() == 2) {
    active_rows<2>(guide, mode, t, dq, wb, a, rhs2);
  } else {
    active_rows<3>(guide, mode, t, dq, wb, a, rhs2);
  }
  if (robot.dof() == 2 && m == 1) {
    // Fixed-size fast path for the paper's arm (the tuner's hot loop).
    const Eigen::Matrix2d minv = Eigen::Matrix2d(t.M).inverse();
    const Eigen::Vector2d a0 = a.row(0).transpose();
    const Eigen::Vector2d mr = minv * Eigen::Vector2d(rhs1);
    const Eigen::Vector2d ma = minv * a0;
    const double lam = (rhs2[0] - a0.dot(mr)) / a0.dot(ma);
    out.lambda = ConstraintVec::Constant(1, lam);
    out.ddq = mr + ma * lam;
    out.f = a0 * lam;
    return out;
  }
  Eigen::LLT<Mat> llt(t.M);
  const Vec minv_rhs1 = llt.solve(rhs1);
  Mat minv_at(robot.dof(), m);
  for (int r = 0; r < m; ++r) minv_at.col(r) = llt.solve(Vec(a.row(r).transpose()));
  const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxConstraints, kMaxConstraints> s = a * minv_at;
  if (m == 1) {
    out.lambda = ConstraintVec::Constant(1, (rhs2[0] - a.row(0).dot(minv_rhs1)) / s(0, 0));
  } else {
    out.lambda = s.partialPivLu().solve(ConstraintVec(rhs2 - a * minv_rhs1));
  }
  out.ddq = minv_rhs1 + minv_at * out.lambda;
  out.f = a.transpose() * out.lambda;
  return out;
}

bool constrained_acceleration(const RobotModel& robot, const FaceChain& guide, const Mode& mode, const double* q, const double* dq,
                              const double* tau, double* ddq) {
  const int n = robot.dof();
  if (const PlanarArm* arm = fixed_size_case(robot, guide, mode)) {
    double lam;
    Eigen::Vector2d a0;
    constrained_dynamics_2(*arm, guide, mode, q, dq, tau, ddq, lam, a0);
    return std::isfinite(ddq[0]) && std::isfinite(ddq[1]);
  }
  const Vec qv = Eigen::Map<const Eigen::VectorXd>(q, n);
  const Vec dqv = Eigen::Map<const Eigen::VectorXd>(dq, n);
  const Vec tv = Eigen::Map<const Eigen::VectorXd>(tau, n);
  const ConstrainedAcceleration ca = constrained_dynamics(robot, guide, mode, qv, dqv, tv);
  bool finite = true;
  for (int i = 0; i < n; ++i) {
    ddq[i] = ca.ddq[i];
    finite = finite && std::isfinite(ddq[i]);
  }
  return finite;
}

Vec impact(const RobotModel& robot, const FaceChain& guide, const Mode& mode, const Vec& q, const Vec& dq, double e) {
  if (guide.rows(mode) == 0) return dq;  // free motion: nothing to hit
  const Mat mm = robot.mass_matrix(q);
  const ConstraintMat a = constraint_rows(robot, guide, mode, q);
  Eigen::LLT<Mat> llt(mm);
  const Mat minv_at = llt.solve(Mat(a.transpose()));
  const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxConstraints, kMaxConstraints> s = a * minv_at;
  const ConstraintVec impulse = s.partialPivLu().solve(ConstraintVec(a * dq));
  return dq - (1.0 + e) * minv_at * impulse;
}

namespace {
/// The edge guards of face k at the tool point p (1 where the face has no such edge).
template <int D>
void edge_guards(const Face<D>& face, const TaskVec& tool, double g[kGuardCount]) {
  const FixedTaskVec<D> p = fixed_point<D>(tool);
  g[0] = face.has_forward ? face.forward_guard(p) : 1.0;
  g[1] = face.has_backward ? face.backward_guard(p) : 1.0;
}
/// The corner's release guards from the multipliers of its two rows.
template <int D>
void corner_guards(const FaceChain& faces, int k, const ConstraintVec& lambda, double g[kGuardCount]) {
  const Face<D>& f0 = faces.face<D>(k);
  const Face<D>& f1 = faces.face<D>(k + 1);
  // Leave onto face k: release row 1 (face k+1), move along -t_k (away from
  // the edge). kCornerReleaseForce keeps round-off-sized forces (Baumgarte
  // terms of an arm at rest in the corner) from toggling the mode.
  g[0] = lambda[1] * f1.normal.dot(-f0.tangent) + kCornerReleaseForce;
  // Leave onto face k+1: release row 0 (face k), move away from the edge on
  // face k+1 (its entry tangent; planar: +t_{k+1}).
  g[1] = lambda[0] * f0.normal.dot(f1.entry_tangent) + kCornerReleaseForce;
}
}  // namespace

void guards(const RobotModel& robot, const FaceChain& guide, const Mode& mode, const Vec& q, const Vec& dq, const Vec& tau,
            double g[kGuardCount]) {
  const int k = mode.segment;
  if (guide.face_count() == 0) {  // free motion: no edge to cross
    g[0] = g[1] = 1.0;
    return;
  }
  if (!mode.corner) {
    if (guide.dim() == 2) {
      edge_guards<2>(guide.face<2>(k), robot.tool_point(q), g);
    } else {
      edge_guards<3>(guide.face<3>(k), robot.tool_point(q), g);
    }
    return;
  }
  const ConstrainedAcceleration ca = constrained_dynamics(robot, guide, mode, q, dq, tau);
  if (guide.dim() == 2) {
    corner_guards<2>(guide, k, ca.lambda, g);
  } else {
    corner_guards<3>(guide, k, ca.lambda, g);
  }
}

}  // namespace switchtune
