// RobotModel's dispatch to the implementation it holds: one std::visit per
// method, one branch per implementation (today PlanarArm only).
#include "switchtune/core/robot_model.hpp"

namespace switchtune {

namespace {
template <class... F>
struct Overloaded : F... {
  using F::operator()...;
};
template <class... F>
Overloaded(F...) -> Overloaded<F...>;
}  // namespace

int RobotModel::dof() const {
  return std::visit(Overloaded{[](const PlanarArm& a) { return a.dof(); }}, impl_);
}

int RobotModel::task_dim() const {
  return std::visit(Overloaded{[](const PlanarArm&) { return 2; }}, impl_);
}

bool RobotModel::planar() const {
  return std::visit(Overloaded{[](const PlanarArm&) { return true; }}, impl_);
}

Mat RobotModel::mass_matrix(const Vec& q) const {
  return std::visit(Overloaded{[&](const PlanarArm& a) { return a.mass_matrix(q); }}, impl_);
}

bool RobotModel::has_analytic_mdot() const {
  return std::visit(Overloaded{[](const PlanarArm&) { return true; }}, impl_);
}

std::optional<Mat> RobotModel::mass_matrix_derivative(const Vec& q, const Vec& dq) const {
  return std::visit(Overloaded{[&](const PlanarArm& a) { return std::optional<Mat>(a.mass_matrix_derivative(q, dq)); }},
                    impl_);
}

Vec RobotModel::gravity(const Vec& q) const {
  return std::visit(Overloaded{[&](const PlanarArm& a) { return a.gravity(q); }}, impl_);
}

Vec RobotModel::coriolis_vector(const Vec& q, const Vec& v) const {
  return std::visit(Overloaded{[&](const PlanarArm& a) { return Vec(a.coriolis_matrix(q, v) * v); }}, impl_);
}

Vec RobotModel::coriolis_times(const Vec& q, const Vec& dq, const Vec& w) const {
  return std::visit(Overloaded{[&](const PlanarArm& a) { return Vec(a.coriolis_matrix(q, dq) * w); }}, impl_);
}

Mat RobotModel::coriolis_matrix(const Vec& q, const Vec& dq) const {
  return std::visit(Overloaded{[&](const PlanarArm& a) { return a.coriolis_matrix(q, dq); }}, impl_);
}

TaskVec RobotModel::tool_point(const Vec& q) const {
  return std::visit(Overloaded{[&](const PlanarArm& a) { return TaskVec(a.end_effector(q)); }}, impl_);
}

TaskJac RobotModel::tool_jacobian(const Vec& q) const {
  return std::visit(Overloaded{[&](const PlanarArm& a) { return TaskJac(a.jacobian(q)); }}, impl_);
}

TaskVec RobotModel::tool_jdot_qdot(const Vec& q, const Vec& dq) const {
  return std::visit(Overloaded{[&](const PlanarArm& a) { return TaskVec(a.jacobian_dot_times_dq(q, dq)); }}, impl_);
}

double RobotModel::kinetic_energy(const Vec& q, const Vec& dq) const {
  return std::visit(Overloaded{[&](const PlanarArm& a) { return a.kinetic_energy(q, dq); }}, impl_);
}

double RobotModel::potential_energy(const Vec& q) const {
  return std::visit(Overloaded{[&](const PlanarArm& a) { return a.potential_energy(q); }}, impl_);
}

RobotTerms RobotModel::terms(const Vec& q, const Vec& dq) const {
  return std::visit(Overloaded{[&](const PlanarArm& a) {
                      ArmTerms t = a.terms(q, dq);
                      return RobotTerms{std::move(t.M), std::move(t.h), TaskJac(t.J), TaskVec(t.jdq), TaskVec(t.p)};
                    }},
                    impl_);
}

RobotModel RobotModel::scaled(double mass_scale, double length_scale, CoriolisModel coriolis) const {
  return std::visit(
      Overloaded{[&](const PlanarArm& a) { return RobotModel(a.scaled(mass_scale, length_scale, coriolis)); }}, impl_);
}

double RobotModel::reach_m() const {
  return std::visit(Overloaded{[](const PlanarArm& a) {
                      double reach = 0.0;
                      for (double l : a.parameters().link_lengths_m) reach += l;
                      return reach;
                    }},
                    impl_);
}

}  // namespace switchtune
