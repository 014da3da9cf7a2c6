// RobotModel's dispatch to the implementation it holds: one std::visit per
// method, one branch per implementation (PlanarArm, KdlChain).
#include "switchtune/core/robot_model.hpp"

#include <cmath>
#include <charconv>
#include <string>
#include <stdexcept>

namespace switchtune {

namespace {
template <class... F>
struct Overloaded : F... {
  using F::operator()...;
};
template <class... F>
Overloaded(F...) -> Overloaded<F...>;

// A planar chain about the z axis: its tool point moves in a plane z = const
// and the task space is (x, y).
bool xy_planar(const KdlChain& k) {
  const Eigen::Vector3d& a = k.planar_axis();
  return k.planar() && std::abs(a.x()) <= 1e-12 && std::abs(a.y()) <= 1e-12;
}
int task_dim_of(const KdlChain& k) { return xy_planar(k) ? 2 : 3; }
TaskVec task_of(const KdlChain& k, const Eigen::Vector3d& v) { return TaskVec(v.head(task_dim_of(k))); }
TaskJac task_of(const KdlChain& k, const Jac3& j) { return TaskJac(j.topRows(task_dim_of(k))); }

std::string num(double v) {  // shortest text that reads back as v
  char buf[32];
  return std::string(buf, std::to_chars(buf, buf + sizeof buf, v).ptr);
}

const KdlChain& need_frame(const KdlChain* k) {
  if (!k) throw std::logic_error("RobotModel: the tool frame of a robot without one (a PlanarArm)");
  return *k;
}
}  // namespace

int RobotModel::dof() const {
  return std::visit([](const auto& r) { return r.dof(); }, impl_);
}

int RobotModel::task_dim() const {
  return std::visit(Overloaded{[](const PlanarArm&) { return 2; }, [](const KdlChain& k) { return task_dim_of(k); }}, impl_);
}

bool RobotModel::planar() const { return task_dim() == 2; }

Mat RobotModel::mass_matrix(const Vec& q) const {
  return std::visit(Overloaded{[&](const PlanarArm& a) { return a.mass_matrix(q); },
                               [&](const KdlChain& k) {
                                 Mat m;
                                 k.mass_matrix(q, m);
                                 return m;
                               }},
                    impl_);
}

bool RobotModel::has_analytic_mdot() const { return planar_arm() != nullptr; }

std::optional<Mat> RobotModel::mass_matrix_derivative(const Vec& q, const Vec& dq) const {
  if (const PlanarArm* a = planar_arm()) return a->mass_matrix_derivative(q, dq);
  return std::nullopt;
}

Vec RobotModel::gravity(const Vec& q) const {
  return std::visit(Overloaded{[&](const PlanarArm& a) { return a.gravity(q); },
                               [&](const KdlChain& k) {
                                 Vec g;
                                 k.gravity(q, g);
                                 return g;
                               }},
                    impl_);
}

Vec RobotModel::coriolis_vector(const Vec& q, const Vec& v) const {
  return std::visit(Overloaded{[&](const PlanarArm& a) { return Vec(a.coriolis_matrix(q, v) * v); },
                               [&](const KdlChain& k) {
                                 Vec c;
                                 k.coriolis_vector(q, v, c);
                                 return c;
                               }},
                    impl_);
}

Vec RobotModel::coriolis_times(const Vec& q, const Vec& dq, const Vec& w) const {
  return std::visit(Overloaded{[&](const PlanarArm& a) { return Vec(a.coriolis_matrix(q, dq) * w); },
                               [&](const KdlChain& k) {
                                 Vec c;
                                 k.coriolis_times(q, dq, w, c);
                                 return c;
                               }},
                    impl_);
}

Mat RobotModel::coriolis_matrix(const Vec& q, const Vec& dq) const {
  if (const PlanarArm* a = planar_arm()) return a->coriolis_matrix(q, dq);
  return coriolis_matrix_by_columns(*this, q, dq);
}

TaskVec RobotModel::tool_point(const Vec& q) const {
  return std::visit(Overloaded{[&](const PlanarArm& a) { return TaskVec(a.end_effector(q)); },
                               [&](const KdlChain& k) {
                                 Eigen::Vector3d p;
                                 k.tool_point(q, p);
                                 return task_of(k, p);
                               }},
                    impl_);
}

TaskJac RobotModel::tool_jacobian(const Vec& q) const {
  return std::visit(Overloaded{[&](const PlanarArm& a) { return TaskJac(a.jacobian(q)); },
                               [&](const KdlChain& k) {
                                 Jac3 j;
                                 k.tool_jacobian(q, j);
                                 return task_of(k, j);
                               }},
                    impl_);
}

TaskVec RobotModel::tool_jdot_qdot(const Vec& q, const Vec& dq) const {
  return std::visit(Overloaded{[&](const PlanarArm& a) { return TaskVec(a.jacobian_dot_times_dq(q, dq)); },
                               [&](const KdlChain& k) {
                                 Eigen::Vector3d a;
                                 k.tool_jdot_qdot(q, dq, a);
                                 return task_of(k, a);
                               }},
                    impl_);
}

double RobotModel::kinetic_energy(const Vec& q, const Vec& dq) const {
  return std::visit([&](const auto& r) { return r.kinetic_energy(q, dq); }, impl_);
}

double RobotModel::potential_energy(const Vec& q) const {
  return std::visit([&](const auto& r) { return r.potential_energy(q); }, impl_);
}

RobotTerms RobotModel::terms(const Vec& q, const Vec& dq) const {
  return std::visit(Overloaded{[&](const PlanarArm& a) {
                                 ArmTerms t = a.terms(q, dq);
                                 return RobotTerms{std::move(t.M), std::move(t.h), TaskJac(t.J), TaskVec(t.jdq),
                                                   TaskVec(t.p)};
                               },
                               [&](const KdlChain& k) {
                                 KdlTerms t;
                                 k.terms(q, dq, t);
                                 return RobotTerms{std::move(t.M), std::move(t.h), task_of(k, t.J), task_of(k, t.jdq),
                                                   task_of(k, t.p)};
                               }},
                    impl_);
}

RobotModel RobotModel::scaled(double mass_scale, double length_scale, CoriolisModel coriolis) const {
  return std::visit(
      Overloaded{[&](const PlanarArm& a) { return RobotModel(a.scaled(mass_scale, length_scale, coriolis)); },
                 [&](const KdlChain& k) {
                   if (length_scale != 1.0)
                     throw InputError("controller.model_length_scale: " + num(length_scale) +
                                      ": must be 1 for a URDF robot (its links are not scaled)");
                   if (coriolis != CoriolisModel::christoffel)
                     throw InputError("controller.model_coriolis: " + std::string(to_string(coriolis)) +
                                      ": a URDF robot has the Christoffel C only");
                   return RobotModel(k.scaled(mass_scale));
                 }},
      impl_);
}

double RobotModel::reach_m() const {
  return std::visit(Overloaded{[](const PlanarArm& a) {
                                 double reach = 0.0;
                                 for (double l : a.parameters().link_lengths_m) reach += l;
                                 return reach;
                               },
                               [](const KdlChain& k) { return k.reach_m(); }},
                    impl_);
}

Eigen::Isometry3d RobotModel::tool_frame(const Vec& q) const {
  Eigen::Isometry3d t;
  need_frame(kdl_chain()).pose(q, t);
  return t;
}

Jac6 RobotModel::tool_frame_jacobian(const Vec& q) const {
  Jac6 j;
  need_frame(kdl_chain()).jacobian6(q, j);
  return j;
}

Vec6 RobotModel::tool_frame_jdot_qdot(const Vec& q, const Vec& dq) const {
  Vec6 a;
  need_frame(kdl_chain()).jdot_qdot6(q, dq, a);
  return a;
}

int RobotModel::joint_outside_limits(const Vec& q, double* value, double* lower, double* upper) const {
  const KdlChain* k = kdl_chain();
  if (!k || !k->joint_limits()) return -1;
  const JointRange& r = *k->joint_limits();
  const bool absolute = k->coordinates() == JointCoordinates::absolute;
  for (int i = 0; i < q.size(); ++i) {
    const double rel = (absolute && i > 0) ? q[i] - q[i - 1] : q[i];
    if (rel < r.lower[i] || rel > r.upper[i] || !std::isfinite(rel)) {
      if (value) *value = rel;
      if (lower) *lower = r.lower[i];
      if (upper) *upper = r.upper[i];
      return i;
    }
  }
  return -1;
}

bool RobotModel::same_kinematics(const RobotModel& o) const {
  if (const PlanarArm* a = planar_arm(); a && o.planar_arm())
    return a->parameters().link_lengths_m == o.planar_arm()->parameters().link_lengths_m;
  if (const KdlChain* k = kdl_chain(); k && o.kdl_chain()) return k->same_chain(*o.kdl_chain());
  return false;
}

}  // namespace switchtune
