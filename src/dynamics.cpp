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
  const int n = arm.dof();
  const int m = guide.rows(mode);
  const double wb = guide.parameters().baumgarte_rate_per_s;
  const Mat mm = arm.mass_matrix(q);
  const Vec rhs1 = tau - arm.coriolis_matrix(q, dq) * dq - arm.gravity(q);
  const ConstraintMat a = constraint_rows(arm, guide, mode, q);
  const Vec2 p = arm.end_effector(q);
  const Vec2 jdq = arm.jacobian_dot_times_dq(q, dq);
  ConstraintVec rhs2(m);
  const ConstraintVec adq = a * dq;
  for (int r = 0; r < m; ++r)
    rhs2[r] = -guide.row_normal(mode, r).dot(jdq) - 2.0 * wb * adq[r] - wb * wb * guide.row_phi(mode, r, p);
  Eigen::LLT<Mat> llt(mm);
  const Vec minv_rhs1 = llt.solve(rhs1);
  const Mat minv_at = llt.solve(Mat(a.transpose()));
  const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxConstraints, kMaxConstraints> s = a * minv_at;
  ConstrainedAcceleration out;
  out.lambda = s.partialPivLu().solve(ConstraintVec(rhs2 - a * minv_rhs1));
  out.ddq = minv_rhs1 + minv_at * out.lambda;
  out.f = a.transpose() * out.lambda;
  (void)n;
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
  g[0] = ca.lambda[1] * guide.normal(k + 1).dot(-guide.tangent(k));
  // Leave onto segment k+1: release row 0 (segment k), move along +t_{k+1}.
  g[1] = ca.lambda[0] * guide.normal(k).dot(guide.tangent(k + 1));
}

}  // namespace switchtune
