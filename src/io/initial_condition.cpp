#include "switchtune/io/initial_condition.hpp"

#include <Eigen/LU>
#include <Eigen/QR>

#include "switchtune/core/reference.hpp"

namespace switchtune {

namespace {
std::vector<double> to_std(const Vec& v) { return std::vector<double>(v.data(), v.data() + v.size()); }
}  // namespace

bool initial_condition_in_box(const Scenario& sc, const SystemModel& sys, double du, double v,
                              const std::vector<double>& bhat_share, InitialCondition& out) {
  const int n = sys.plant.dof();
  const int seg = sc.initial_sigma - 1;
  const Vec2 p0 = sys.reference.task(0.0).p;
  const Vec2 t = sys.guide.tangent(seg);
  // The reference start projected onto the segment, so that the draws are on the constraint.
  const Vec2 base = p0 - sys.guide.phi(seg, p0) * sys.guide.normal(seg);
  Vec q, dq;
  if (const PlanarArm* arm = sys.plant.planar_arm(); arm && !sys.reference.numeric()) {
    // The closed-form IK of the 2-link planar arm.
    if (!Reference::inverse_kinematics(*arm, base + du * t, sc.reference.elbow, q)) return false;
    const Eigen::Matrix2d j2 = planar_jacobian(sys.plant.tool_jacobian(q));
    dq = j2.inverse() * (v * t);  // tangent to the constraint
  } else {
    // Numerical IK warm-started from the reference's first leg; the
    // least-norm joint velocity that moves the tool along the tangent.
    try {
      q = sys.reference.joint_position(TaskVec(base + du * t), 0);
    } catch (const InputError&) {
      return false;
    }
    const TaskJac j = sys.plant.tool_jacobian(q);
    dq = j.completeOrthogonalDecomposition().solve(TaskVec(v * t));
  }
  out.q_rad = to_std(q);
  out.dq_rad_per_s = to_std(dq);
  out.bhat0.resize(n);
  for (int i = 0; i < n; ++i) out.bhat0[i] = sc.controller.mb[i] * bhat_share[i];
  return true;
}

Scenario with_initial(const Scenario& sc, const InitialCondition& ic) {
  Scenario s = sc;
  s.initial_q_rad = ic.q_rad;
  s.initial_dq_rad_per_s = ic.dq_rad_per_s;
  s.controller.bhat0 = ic.bhat0;
  return s;
}

}  // namespace switchtune
