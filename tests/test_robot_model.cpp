// RobotModel (robot_model.hpp) over a PlanarArm: every method gives the
// PlanarArm's value bit for bit, on random arms of 1..6 links (both Coriolis
// variants) and random states; copies and assignments evaluate the same; the
// C matrix built column by column from C(q, dq) e_j equals the closed form.
// The polarization C(q, dq) w = |dq||w| 1/4 [c(q, u + v) - c(q, u - v)]
// against PlanarArm's analytic Christoffel C w, also for |w| << |dq| and the
// reverse, and the misuse c(q, w) = C(q, w) w shown to be something else.
//
// Tolerance of the polarization: |C(q, dq) w|_inf <= a |dq| |w| with
// a = max_ij |a_ij| = max |M(0)| (|C_ij| <= a_ij |dq_j|, Cauchy-Schwarz), and
// the two c evaluations are O(4 a) each, so round-off is a few eps of
// a |dq| |w|: the tests allow 1e-12 of that scale, whatever the ratio |w|/|dq|.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <iostream>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "switchtune/core/arm.hpp"
#include "switchtune/core/robot_model.hpp"
#include "switchtune/core/types.hpp"
#include "test_support.hpp"

namespace switchtune {
namespace {

using switchtune_test::property_count;
using switchtune_test::property_seed;

// Same size and the same bits in every entry (NaN patterns and the sign of zero included).
template <class A, class B>
bool same_bits(const Eigen::DenseBase<A>& a, const Eigen::DenseBase<B>& b) {
  if (a.rows() != b.rows() || a.cols() != b.cols()) return false;
  for (Eigen::Index i = 0; i < a.rows(); ++i)
    for (Eigen::Index j = 0; j < a.cols(); ++j) {
      const double x = a(i, j), y = b(i, j);
      if (std::memcmp(&x, &y, sizeof x) != 0) return false;
    }
  return true;
}
bool same_bits(double x, double y) { return std::memcmp(&x, &y, sizeof x) == 0; }

// A random arm of n links: lengths in [0.2, 1.5] m, masses in [0, 3] kg (the
// tip's in [0.2, 3]), gravity in [-20, 20] m/s^2.
PlanarArm random_arm(std::mt19937_64& rng, int n, CoriolisModel coriolis) {
  std::uniform_real_distribution<double> length(0.2, 1.5), mass(0.0, 3.0), tip_mass(0.2, 3.0), g(-20.0, 20.0);
  ArmParameters p;
  p.link_lengths_m.clear();
  p.masses_kg.clear();
  for (int i = 0; i < n; ++i) {
    p.link_lengths_m.push_back(length(rng));
    p.masses_kg.push_back(i + 1 < n ? mass(rng) : tip_mass(rng));
  }
  p.gravity_m_per_s2 = g(rng);
  p.coriolis = coriolis;
  return PlanarArm(p);
}

Vec random_vec(std::mt19937_64& rng, int n, double range) {
  std::uniform_real_distribution<double> u(-range, range);
  Vec v(n);
  for (int i = 0; i < n; ++i) v[i] = u(rng);
  return v;
}

// Every method of `robot` against the PlanarArm `arm` at (q, dq) with a third vector w.
void expect_same_as_arm(const RobotModel& robot, const PlanarArm& arm, const Vec& q, const Vec& dq, const Vec& w) {
  EXPECT_EQ(robot.dof(), arm.dof());
  EXPECT_EQ(robot.task_dim(), 2);
  EXPECT_TRUE(robot.planar());
  EXPECT_TRUE(robot.has_analytic_mdot());
  EXPECT_TRUE(same_bits(robot.mass_matrix(q), arm.mass_matrix(q))) << "M";
  const std::optional<Mat> md = robot.mass_matrix_derivative(q, dq);
  ASSERT_TRUE(md.has_value());
  EXPECT_TRUE(same_bits(*md, arm.mass_matrix_derivative(q, dq))) << "Mdot";
  EXPECT_TRUE(same_bits(robot.gravity(q), arm.gravity(q))) << "G";
  EXPECT_TRUE(same_bits(robot.coriolis_matrix(q, dq), arm.coriolis_matrix(q, dq))) << "C";
  EXPECT_TRUE(same_bits(robot.coriolis_vector(q, dq), Vec(arm.coriolis_matrix(q, dq) * dq))) << "c(q, dq)";
  EXPECT_TRUE(same_bits(robot.coriolis_vector(q, w), Vec(arm.coriolis_matrix(q, w) * w))) << "c(q, w)";
  EXPECT_TRUE(same_bits(robot.coriolis_times(q, dq, w), Vec(arm.coriolis_matrix(q, dq) * w))) << "C(q, dq) w";
  EXPECT_TRUE(same_bits(robot.tool_point(q), arm.end_effector(q))) << "p";
  EXPECT_TRUE(same_bits(robot.tool_jacobian(q), arm.jacobian(q))) << "J";
  EXPECT_TRUE(same_bits(robot.tool_jdot_qdot(q, dq), arm.jacobian_dot_times_dq(q, dq))) << "Jdot dq";
  // The task-space outputs are d = task_dim() = 2 long (TaskVec, TaskJac), and
  // their 2-D views (what the guide and the fixed-size 2-D arithmetic use)
  // are the PlanarArm's Vec2 and Jac.
  EXPECT_EQ(robot.tool_point(q).size(), robot.task_dim());
  EXPECT_EQ(robot.tool_jacobian(q).rows(), robot.task_dim());
  EXPECT_EQ(robot.tool_jacobian(q).cols(), robot.dof());
  EXPECT_EQ(robot.tool_jdot_qdot(q, dq).size(), robot.task_dim());
  EXPECT_TRUE(same_bits(planar_point(robot.tool_point(q)), arm.end_effector(q))) << "planar p";
  EXPECT_TRUE(same_bits(planar_point(robot.tool_jdot_qdot(q, dq)), arm.jacobian_dot_times_dq(q, dq))) << "planar Jdot dq";
  const Jac j2 = planar_jacobian(robot.tool_jacobian(q));
  EXPECT_TRUE(same_bits(j2, arm.jacobian(q))) << "planar J";
  EXPECT_TRUE(same_bits(Vec2(j2 * dq), Vec2(arm.jacobian(q) * dq))) << "J dq";
  EXPECT_TRUE(same_bits((j2 * dq).norm(), (arm.jacobian(q) * dq).norm())) << "|J dq|";
  const Vec2 nrm(w[0], dq[0]);
  EXPECT_TRUE(same_bits(Vec(nrm.transpose() * j2), Vec(nrm.transpose() * arm.jacobian(q)))) << "n' J";
  EXPECT_TRUE(same_bits(robot.kinetic_energy(q, dq), arm.kinetic_energy(q, dq))) << "T";
  EXPECT_TRUE(same_bits(robot.potential_energy(q), arm.potential_energy(q))) << "U";
  const RobotTerms t = robot.terms(q, dq);
  const ArmTerms a = arm.terms(q, dq);
  EXPECT_TRUE(same_bits(t.M, a.M) && same_bits(t.h, a.h) && same_bits(t.J, a.J) && same_bits(t.jdq, a.jdq) &&
              same_bits(t.p, a.p))
      << "terms";
  EXPECT_TRUE(same_bits(planar_jacobian(t.J), a.J) && same_bits(planar_point(t.jdq), a.jdq) &&
              same_bits(planar_point(t.p), a.p))
      << "planar terms";
  double reach = 0.0;
  for (double l : arm.parameters().link_lengths_m) reach += l;
  EXPECT_TRUE(same_bits(robot.reach_m(), reach)) << "reach";
}

TEST(RobotModelTest, PlanarArmMethodsBitForBit) {
  std::mt19937_64 rng(property_seed() + 19);
  const int arms = property_count(20);
  for (int n = 1; n <= 6; ++n)
    for (CoriolisModel cm : {CoriolisModel::christoffel, CoriolisModel::paper_eq61})
      for (int k = 0; k < arms; ++k) {
        const PlanarArm arm = random_arm(rng, n, cm);
        const RobotModel robot(arm);
        ASSERT_NE(robot.planar_arm(), nullptr);
        EXPECT_EQ(robot.planar_arm()->parameters().link_lengths_m, arm.parameters().link_lengths_m);
        EXPECT_EQ(robot.planar_arm()->parameters().masses_kg, arm.parameters().masses_kg);
        for (int s = 0; s < 10; ++s) {
          SCOPED_TRACE(testing::Message() << "n = " << n << ", " << to_string(cm) << ", arm " << k << ", state " << s);
          expect_same_as_arm(robot, arm, random_vec(rng, n, 3.2), random_vec(rng, n, 5.0), random_vec(rng, n, 5.0));
          if (testing::Test::HasFailure()) return;
        }
      }
}

// TaskVec and TaskJac live on the stack (fixed capacity 3, 3 x kMaxJoints),
// and the 2-D views refuse anything that is not 2-D.
TEST(RobotModelTest, TaskSpaceTypesHaveFixedCapacityAndPlanarViewsNeedTwoRows) {
  static_assert(TaskVec::MaxSizeAtCompileTime == 3 && TaskVec::SizeAtCompileTime == Eigen::Dynamic);
  static_assert(TaskJac::MaxRowsAtCompileTime == 3 && TaskJac::MaxColsAtCompileTime == kMaxJoints);
  TaskVec p3(3);
  p3 << 1.0, 2.0, 3.0;
  EXPECT_THROW((void)planar_point(p3), std::logic_error);
  EXPECT_THROW((void)planar_jacobian(TaskJac::Zero(3, 2)), std::logic_error);
  EXPECT_THROW((void)planar_jacobian(TaskJac::Zero(1, 2)), std::logic_error);
  TaskVec p2(2);
  p2 << -0.0, 5e-324;
  EXPECT_TRUE(same_bits(planar_point(p2), p2));
}

TEST(RobotModelTest, ScaledIsTheScaledPlanarArm) {
  std::mt19937_64 rng(property_seed() + 20);
  for (int n = 1; n <= 6; ++n) {
    const PlanarArm arm = random_arm(rng, n, CoriolisModel::christoffel);
    for (CoriolisModel cm : {CoriolisModel::christoffel, CoriolisModel::paper_eq61}) {
      const RobotModel scaled = RobotModel(arm).scaled(1.7, 0.8, cm);
      const PlanarArm expected = arm.scaled(1.7, 0.8, cm);
      ASSERT_NE(scaled.planar_arm(), nullptr);
      EXPECT_EQ(scaled.planar_arm()->parameters().coriolis, cm);
      SCOPED_TRACE(testing::Message() << "n = " << n << ", " << to_string(cm));
      expect_same_as_arm(scaled, expected, random_vec(rng, n, 3.2), random_vec(rng, n, 5.0), random_vec(rng, n, 5.0));
    }
  }
}

TEST(RobotModelTest, CopiesEvaluateTheSame) {
  std::mt19937_64 rng(property_seed() + 21);
  const PlanarArm arm = random_arm(rng, 4, CoriolisModel::christoffel);
  const RobotModel original(arm);
  const RobotModel copy = original;
  RobotModel assigned;  // the paper's arm, then overwritten
  EXPECT_EQ(assigned.dof(), 2);
  assigned = original;
  EXPECT_NE(copy.planar_arm(), original.planar_arm());  // a copy holds its own arm
  for (int s = 0; s < 20; ++s) {
    const Vec q = random_vec(rng, 4, 3.2), dq = random_vec(rng, 4, 5.0), w = random_vec(rng, 4, 5.0);
    expect_same_as_arm(copy, arm, q, dq, w);
    expect_same_as_arm(assigned, arm, q, dq, w);
  }
}

TEST(RobotModelTest, DefaultIsThePaperArm) {
  const RobotModel robot;
  ASSERT_NE(robot.planar_arm(), nullptr);
  const ArmParameters paper;
  EXPECT_EQ(robot.planar_arm()->parameters().link_lengths_m, paper.link_lengths_m);
  EXPECT_EQ(robot.planar_arm()->parameters().masses_kg, paper.masses_kg);
  EXPECT_EQ(robot.planar_arm()->parameters().gravity_m_per_s2, paper.gravity_m_per_s2);
  EXPECT_EQ(robot.planar_arm()->parameters().coriolis, paper.coriolis);
  EXPECT_EQ(robot.reach_m(), 2.0);
}

// The model check's C for a robot without a closed form: column j = C(q, dq) e_j.
// On the PlanarArm the products are sums with exact zeros, so the values are
// those of the closed form exactly (zeros may differ in sign only).
TEST(RobotModelTest, CoriolisMatrixByColumnsEqualsTheClosedForm) {
  std::mt19937_64 rng(property_seed() + 22);
  for (int n = 1; n <= 6; ++n)
    for (CoriolisModel cm : {CoriolisModel::christoffel, CoriolisModel::paper_eq61})
      for (int k = 0; k < 5; ++k) {
        const RobotModel robot(random_arm(rng, n, cm));
        const Vec q = random_vec(rng, n, 3.2), dq = random_vec(rng, n, 5.0);
        const Mat by_columns = coriolis_matrix_by_columns(robot, q, dq);
        const Mat closed = robot.coriolis_matrix(q, dq);
        ASSERT_EQ(by_columns.rows(), n);
        ASSERT_EQ(by_columns.cols(), n);
        for (int i = 0; i < n; ++i)
          for (int j = 0; j < n; ++j)
            EXPECT_EQ(by_columns(i, j), closed(i, j)) << "n = " << n << ", " << to_string(cm) << ", entry (" << i << "," << j << ")";
      }
}

// The scale of C(q, dq) w: max |a_ij| |dq| |w| (see the header comment).
double coriolis_scale(const RobotModel& robot, const Vec& dq, const Vec& w) {
  return robot.mass_matrix(Vec::Zero(robot.dof())).cwiseAbs().maxCoeff() * dq.norm() * w.norm();
}

TEST(PolarizationTest, EqualsTheAnalyticChristoffelProduct) {
  std::mt19937_64 rng(property_seed() + 23);
  std::uniform_real_distribution<double> log_size(-3.0, 2.0);
  const int arms = property_count(20);
  double worst = 0.0;
  for (int n = 1; n <= 6; ++n)
    for (int k = 0; k < arms; ++k) {
      const RobotModel robot(random_arm(rng, n, CoriolisModel::christoffel));
      for (int s = 0; s < 20; ++s) {
        const Vec q = random_vec(rng, n, 3.2);
        const Vec dq = std::pow(10.0, log_size(rng)) * random_vec(rng, n, 1.0);
        const Vec w = std::pow(10.0, log_size(rng)) * random_vec(rng, n, 1.0);
        const Vec pol = coriolis_times_by_polarization(robot, q, dq, w);
        const Vec exact = robot.planar_arm()->coriolis_matrix(q, dq) * w;  // the analytic Christoffel C
        const double err = (pol - exact).cwiseAbs().maxCoeff() / coriolis_scale(robot, dq, w);
        worst = std::max(worst, err);
        ASSERT_LE(err, 1e-12) << "n = " << n << ", arm " << k << ", state " << s << ": |dq| = " << dq.norm()
                              << ", |w| = " << w.norm();
      }
    }
  std::cout << "[ measured ] largest polarization error / (a |dq| |w|): " << worst << "\n";
}

// |w| = 1e-8 |dq| and the reverse: the unit-vector form keeps 1e-12 of the
// scale (the plain 1/4 [c(dq + w) - c(dq - w)] loses about eps / 1e-8 = 2e-8).
TEST(PolarizationTest, HoldsWhenOneVectorIsTinyAgainstTheOther) {
  std::mt19937_64 rng(property_seed() + 24);
  for (int n = 1; n <= 6; ++n)
    for (int k = 0; k < 10; ++k) {
      const RobotModel robot(random_arm(rng, n, CoriolisModel::christoffel));
      const Vec q = random_vec(rng, n, 3.2);
      const Vec big = random_vec(rng, n, 5.0), tiny = 1e-8 * random_vec(rng, n, 5.0);
      for (bool tiny_w : {true, false}) {
        const Vec& dq = tiny_w ? big : tiny;
        const Vec& w = tiny_w ? tiny : big;
        const Vec exact = robot.planar_arm()->coriolis_matrix(q, dq) * w;
        const double err =
            (coriolis_times_by_polarization(robot, q, dq, w) - exact).cwiseAbs().maxCoeff() / coriolis_scale(robot, dq, w);
        EXPECT_LE(err, 1e-12) << "n = " << n << ", arm " << k << (tiny_w ? ", |w| = 1e-8 |dq|" : ", |dq| = 1e-8 |w|");
      }
    }
}

TEST(PolarizationTest, IsZeroWhenEitherVectorIsZero) {
  std::mt19937_64 rng(property_seed() + 25);
  const RobotModel robot(random_arm(rng, 3, CoriolisModel::christoffel));
  const Vec q = random_vec(rng, 3, 3.2), v = random_vec(rng, 3, 5.0);
  EXPECT_EQ(coriolis_times_by_polarization(robot, q, Vec::Zero(3), v), Vec::Zero(3));
  EXPECT_EQ(coriolis_times_by_polarization(robot, q, v, Vec::Zero(3)), Vec::Zero(3));
}

// The known misuse: c(q, w) = C(q, w) w (what a library's "Coriolis" call
// returns when given w) is not C(q, dq) w. For n >= 2 and independent dq, w
// they differ at the scale of the term itself (n = 1 has C = 0): never by as
// little as 1e-6 of it, by more than 0.1 of it somewhere.
TEST(PolarizationTest, TheVelocityProductAtWIsNotTheProductWithW) {
  std::mt19937_64 rng(property_seed() + 26);
  double smallest = std::numeric_limits<double>::infinity(), largest = 0.0;
  for (int n = 2; n <= 6; ++n)
    for (int k = 0; k < 20; ++k) {
      const RobotModel robot(random_arm(rng, n, CoriolisModel::christoffel));
      const Vec q = random_vec(rng, n, 3.2), dq = random_vec(rng, n, 5.0), w = random_vec(rng, n, 5.0);
      const Vec exact = robot.planar_arm()->coriolis_matrix(q, dq) * w;  // the analytic Christoffel C
      const double misuse = (robot.coriolis_vector(q, w) - exact).cwiseAbs().maxCoeff() / coriolis_scale(robot, dq, w);
      smallest = std::min(smallest, misuse);
      largest = std::max(largest, misuse);
      EXPECT_GT(misuse, 1e-6) << "n = " << n << ", arm " << k;
      // The polarization of the same c is C(q, dq) w.
      EXPECT_LE((coriolis_times_by_polarization(robot, q, dq, w) - exact).cwiseAbs().maxCoeff() /
                    coriolis_scale(robot, dq, w),
                1e-12);
    }
  EXPECT_GT(largest, 0.1);
  std::cout << "[ measured ] |c(q, w) - C(q, dq) w| / (a |dq| |w|) from " << smallest << " to " << largest << "\n";
}

}  // namespace
}  // namespace switchtune
