#include "switchtune/dynamics.hpp"

#include <Eigen/Cholesky>
#include <Eigen/LU>

namespace switchtune {

ConstraintMat constraint_rows(const PlanarArm& arm, const Guide& guide, const Mode& mode, const Vec& q) {
  const Jac jac = arm.jacobian(q);
  const int m = guide.rows(mode);
  ConstraintMat a(m, arm.dof());
  for (int r = 0; r < m; ++r) a.row(r) = guide.row_normal(mode, r).transpose() * jac;
  return a;
}

ConstrainedAcceleration constrained_dynamics(const PlanarArm& arm, const Guide& guide, const Mode& mode, const Vec& q,
                                             const Vec& dq, const Vec& tau) {
  const int m = guide.rows(mode);
  const double wb = guide.parameters().baumgarte_rate_per_s;
  const ArmTerms t = arm.terms(q, dq);
  const Vec rhs1 = tau - t.h;
  ConstraintMat a(m, arm.dof());
  ConstraintVec rhs2(m);
  for (int r = 0; r < m; ++r) {
    const Vec2& nr = guide.row_normal(mode, r);
    a.row(r) = nr.transpose() * t.J;
    rhs2[r] = -nr.dot(t.jdq) - 2.0 * wb * a.row(r).dot(dq) - wb * wb * guide.row_phi(mode, r, t.p);
  }
  ConstrainedAcceleration out;
  if (arm.dof() == 2 && m == 1) {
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
  Mat minv_at(arm.dof(), m);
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

Vec impact(const PlanarArm& arm, const Guide& guide, const Mode& mode, const Vec& q, const Vec& dq, double e) {
  const Mat mm = arm.mass_matrix(q);
  const ConstraintMat a = constraint_rows(arm, guide, mode, q);
  Eigen::LLT<Mat> llt(mm);
  const Mat minv_at = llt.solve(Mat(a.transpose()));
  const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxConstraints, kMaxConstraints> s = a * minv_at;
  const ConstraintVec impulse = s.partialPivLu().solve(ConstraintVec(a * dq));
  return dq - (1.0 + e) * minv_at * impulse;
}

void guards(const PlanarArm& arm, const Guide& guide, const Mode& mode, const Vec& q, const Vec& dq, const Vec& tau,
            double g[kGuardCount]) {
  const int k = mode.segment;
  if (!mode.corner) {
    const Vec2 p = arm.end_effector(q);
    const double u = guide.arc(k, p);
    g[0] = (k + 1 < guide.segment_count()) ? guide.length(k) - u : 1.0;
    g[1] = (k > 0) ? u : 1.0;
    return;
  }
  const ConstrainedAcceleration ca = constrained_dynamics(arm, guide, mode, q, dq, tau);
  // Leave onto segment k: release row 1 (segment k+1), move along -t_k.
  // kCornerReleaseForce keeps round-off-sized forces (Baumgarte terms of an arm
  // at rest in the corner) from toggling the mode.
  g[0] = ca.lambda[1] * guide.normal(k + 1).dot(-guide.tangent(k)) + kCornerReleaseForce;
  // Leave onto segment k+1: release row 0 (segment k), move along +t_{k+1}.
  g[1] = ca.lambda[0] * guide.normal(k).dot(guide.tangent(k + 1)) + kCornerReleaseForce;
}

}  // namespace switchtune
