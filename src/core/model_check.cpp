#include "switchtune/core/model_check.hpp"

#include <Eigen/Eigenvalues>

#include <cmath>
#include <random>
#include <sstream>

namespace switchtune {

namespace {
// Smallest eigenvalue of the symmetric M: Eigen's closed form for n = 2 (the
// iterative solver on the dynamic-size type took 7 % of a simulate process),
// the iterative one otherwise.
double min_eigenvalue(const Mat& m) {
  if (m.rows() == 2) {
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es;
    es.computeDirect(Eigen::Matrix2d(m), Eigen::EigenvaluesOnly);
    return es.eigenvalues().minCoeff();
  }
  return Eigen::SelfAdjointEigenSolver<Mat>(m, Eigen::EigenvaluesOnly).eigenvalues().minCoeff();
}
}  // namespace

ModelCheckResult check_model(const RobotModel& robot, const ModelCheckOptions& opt) {
  const int n = robot.dof();
  // Mdot from central differences if asked, or if the robot has no closed form.
  const bool numeric_mdot = opt.numeric_mdot || !robot.has_analytic_mdot();
  std::mt19937_64 rng(opt.seed);
  std::uniform_real_distribution<double> uq(-opt.q_range_rad, opt.q_range_rad), udq(-opt.dq_range_rad_per_s, opt.dq_range_rad_per_s),
      ux(-1.0, 1.0);
  ModelCheckResult r;
  r.min_eigenvalue = std::numeric_limits<double>::infinity();
  const double scale = robot.mass_matrix(Vec::Zero(n)).cwiseAbs().maxCoeff();
  for (int k = 0; k < opt.samples; ++k) {
    Vec q(n), dq(n), x(n);
    for (int i = 0; i < n; ++i) q[i] = uq(rng), dq[i] = udq(rng), x[i] = ux(rng);
    const Mat m = robot.mass_matrix(q);
    r.max_asymmetry = std::max(r.max_asymmetry, (m - m.transpose()).cwiseAbs().maxCoeff());
    r.min_eigenvalue = std::min(r.min_eigenvalue, min_eigenvalue(m));
    Mat md;
    if (numeric_mdot) {
      const double h = 1e-6;
      md = (robot.mass_matrix(q + h * dq) - robot.mass_matrix(q - h * dq)) / (2 * h);
    } else {
      md = *robot.mass_matrix_derivative(q, dq);
    }
    const Mat c = robot.coriolis_matrix(q, dq);
    const double v = std::abs(x.dot((md - 2.0 * c) * x)) / (x.squaredNorm() * std::max(dq.norm(), 1e-12) * scale);
    if (v > r.max_p2_violation) {
      r.max_p2_violation = v;
      r.worst_q = q;
      r.worst_dq = dq;
    }
  }
  // Relative threshold: a singular M must not pass on the sign of round-off.
  r.p1_holds = r.min_eigenvalue > 1e-12 * scale && r.max_asymmetry <= 1e-12 * scale;
  const double tol = numeric_mdot ? std::max(opt.p2_tolerance, 1e-6) : opt.p2_tolerance;
  r.p2_holds = r.max_p2_violation <= tol;
  std::ostringstream s;
  s << "P1 (M > 0): " << (r.p1_holds ? "holds" : "FAILS") << " (min eigenvalue " << r.min_eigenvalue
    << "); P2 (x'(Mdot-2C)x = 0): " << (r.p2_holds ? "holds" : "FAILS") << " (worst relative violation "
    << r.max_p2_violation << ", tolerance " << tol << ", " << opt.samples << " samples)";
  r.message = s.str();
  return r;
}

}  // namespace switchtune
