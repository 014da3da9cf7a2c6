#include "switchtune/io/initial_condition.hpp"

#include <Eigen/LU>
#include <Eigen/QR>

#include "switchtune/core/reference.hpp"

namespace switchtune {

namespace {
std::vector<double> to_std(const Vec& v) { return std::vector<double>(v.data(), v.data() + v.size()); }

// The reference start p0 projected onto face `seg` (so that the draws are on
// the constraint) and the face's tangent, in the fixed-size types of the
// faces' dimension D.
template <int D>
void start_on_face(const FaceChain& faces, int seg, const TaskVec& p0v, TaskVec& base, TaskVec& t) {
  const Face<D>& f = faces.face<D>(seg);
  const FixedTaskVec<D> p0 = fixed_point<D>(p0v);
  base = FixedTaskVec<D>(p0 - f.phi(p0) * f.normal);
  t = f.tangent;
}
}  // namespace

bool initial_condition_in_box(const Scenario& sc, const SystemModel& sys, double du, double v,
                              const std::vector<double>& bhat_share, InitialCondition& out) {
  const int n = sys.plant.dof();
  const int seg = sc.initial_sigma - 1;
  if (seg < 0 || seg >= sys.guide.face_count())
    throw InputError("initial.sigma: " + std::to_string(sc.initial_sigma) + ": initial states are drawn on a face; there is no such face");
  TaskVec base_d, t_d;
  if (sys.guide.dim() == 2) {
    start_on_face<2>(sys.guide, seg, sys.reference.task(0.0).p, base_d, t_d);
  } else {
    start_on_face<3>(sys.guide, seg, sys.reference.task(0.0).p, base_d, t_d);
  }
  Vec q, dq;
  if (const PlanarArm* arm = sys.plant.planar_arm(); arm && !sys.reference.numeric()) {
    // The closed-form IK of the 2-link planar arm.
    const Vec2 base = planar_point(base_d), t = planar_point(t_d);
    if (!Reference::inverse_kinematics(*arm, base + du * t, sc.reference.elbow, q)) return false;
    const Eigen::Matrix2d j2 = planar_jacobian(sys.plant.tool_jacobian(q));
    dq = j2.inverse() * (v * t);  // tangent to the constraint
  } else {
    // Numerical IK warm-started from the reference's first leg; the
    // least-norm joint velocity that moves the tool along the tangent. The
    // target and the velocity in the faces' dimension (2-D: in Vec2, as above).
    TaskVec target, vel;
    if (sys.guide.dim() == 2) {
      const Vec2 base = planar_point(base_d), t = planar_point(t_d);
      target = TaskVec(base + du * t);
      vel = TaskVec(v * t);
    } else {
      target = base_d + du * t_d;
      vel = v * t_d;
    }
    try {
      q = sys.reference.joint_position(target, 0);
    } catch (const InputError&) {
      return false;
    }
    const TaskJac j = sys.plant.tool_jacobian(q);
    dq = j.completeOrthogonalDecomposition().solve(vel);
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
