// The real arms of issue 19 (design commits 9 and 10): data/robots/ur5e.urdf and
// data/robots/panda.urdf, whose numbers are those of docs/design/robot-parameters.md,
// loaded and evaluated by KdlChain. For each arm, on random states within its
// joint limits (position; speeds within its velocity limits):
//  * M symmetric positive definite, and not near singular;
//  * P2: Mdot - 2 C skew-symmetric, C column by column from coriolis_times, Mdot by
//    central differences of M along dq; and the misuse C(q, w) w (coriolis_vector)
//    for C(q, dq) w fails it;
//  * FK: the tool flange where the published DH product puts it (standard DH for
//    the UR5e, robot-parameters.md section 1.1; Craig's for the Panda, section 2.1),
//    the product written out here;
//  * J, Jdot dq (point and 6-D) and G against finite differences of the tool
//    point, the pose, J dq and the potential energy;
// and the UR5e in DH link frames gives the M of the same arm written in the ROS
// description's link frames (robot-parameters.md section 3).
//
// Finite differences are the 4th-order central ones, (8 (f(h) - f(-h)) - (f(2h) -
// f(-2h))) / (12 h): truncation ~ h^4 |f^(5)| / 30, round-off ~ 1.5 eps |f| / h.
// For M along dq (each |dq_i| up to its speed limit, 2-3 rad/s, so M varies at
// up to ~10 rad/s) h = 3e-4 s: the worst P2 error over 200 states is ~1e-11
// (2e-10 over 5000; with h = 1e-3 truncation gives 1.4e-9), far below 1e-8. For
// J, G and Jdot dq, h = 1e-4 (rad or s) gives ~1e-11, below their 1e-7.

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "switchtune/core/kdl_chain.hpp"
#include "switchtune/io/urdf.hpp"
#include "test_support.hpp"

namespace switchtune {
namespace {

using switchtune_test::property_count;
using switchtune_test::property_seed;

constexpr double kPi = std::numbers::pi;
constexpr double kExact = 1e-12;  // both sides closed-form products of O(1) numbers
constexpr double kFdTol = 1e-7;   // relative, finite differences with h = 1e-4
constexpr double kP2Tol = 1e-8;   // relative, Mdot by finite differences with h = kHm
constexpr double kHm = 3e-4;      // step of M along dq [s]
constexpr double kH = 1e-4;       // step of the other differences [rad or s]

double max_abs(const Eigen::Ref<const Eigen::MatrixXd>& m) { return m.size() ? m.cwiseAbs().maxCoeff() : 0.0; }

// 4th-order central difference of t -> f(t) at 0.
template <class F>
auto central_difference(const F& f, double h) {
  using R = decltype(f(0.0));
  const R d = (8.0 * (f(h) - f(-h)) - (f(2.0 * h) - f(-2.0 * h))) / (12.0 * h);
  return d;
}

// ---------------------------------------------------------------------------
// The two arms and their random states
// ---------------------------------------------------------------------------

struct Arm {
  const char* name;
  const char* file;  // in data/robots
  const char* base;
  int dof;
};
const Arm kUr5e{"UR5e", "ur5e.urdf", "base", 6};
const Arm kPanda{"Panda", "panda.urdf", "panda_link0", 7};
const std::vector<Arm> kArms{kUr5e, kPanda};

std::string robot_file(const Arm& a) { return std::string(SWITCHTUNE_SOURCE_DIR) + "/data/robots/" + a.file; }

UrdfChainOptions flange_options(const std::string& base, const std::string& tip = "flange") {
  UrdfChainOptions o;
  o.base_link = base;
  o.tip_link = tip;
  o.gravity_m_per_s2 = {0.0, 0.0, -9.81};
  return o;
}

KdlChain load(const Arm& a) { return KdlChain(load_urdf_file(robot_file(a), flange_options(a.base))); }

// q uniform within the position limits, dq within the velocity limits.
struct State {
  Vec q, dq;
};
State random_state(const KdlChain& k, std::mt19937& rng) {
  const JointRange& r = *k.joint_limits();
  State s{Vec(k.dof()), Vec(k.dof())};
  int i = 0;
  for (const ChainJoint& j : k.description().joints) {
    if (j.type == ChainJointType::fixed) continue;
    s.q[i] = std::uniform_real_distribution<double>(r.lower[i], r.upper[i])(rng);
    s.dq[i] = std::uniform_real_distribution<double>(-j.limits->velocity, j.limits->velocity)(rng);
    ++i;
  }
  return s;
}

std::mt19937 rng_for(const Arm& a, unsigned salt) {
  return std::mt19937(static_cast<std::mt19937::result_type>(property_seed() + salt + static_cast<unsigned>(a.dof)));
}

// body(arm, chain, rng) once per arm, rng seeded for this arm and `salt` (one per test).
template <class F>
void for_each_arm(unsigned salt, const F& body) {
  for (const Arm& a : kArms) {
    SCOPED_TRACE(a.name);
    const KdlChain k = load(a);
    std::mt19937 rng = rng_for(a, salt);
    body(a, k, rng);
  }
}

TEST(RealArmTest, FilesLoadWithTheirPublishedLimits) {
  for (const Arm& a : kArms) {
    SCOPED_TRACE(a.name);
    const KdlChain k = load(a);
    ASSERT_EQ(k.dof(), a.dof);
    EXPECT_FALSE(k.planar());
    ASSERT_TRUE(k.joint_limits().has_value());
  }
  // robot-parameters.md section 1.3 (degrees there) and section 2.2.
  const JointRange ur = *load(kUr5e).joint_limits();
  for (int i = 0; i < 6; ++i) EXPECT_EQ(ur.upper[i], i == 2 ? kPi : 2.0 * kPi) << i;
  EXPECT_EQ(ur.lower, -ur.upper);
  const JointRange pa = *load(kPanda).joint_limits();
  Vec lo(7), hi(7);
  lo << -2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973;
  hi << 2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973;
  EXPECT_EQ(pa.lower, lo);
  EXPECT_EQ(pa.upper, hi);
}

// ---------------------------------------------------------------------------
// M symmetric positive definite
// ---------------------------------------------------------------------------

// The smallest eigenvalue is a wrist's inertia about its own axis (UR5e wrist 3:
// izz 2.6e-4 kg m^2), the largest that of the whole arm about the base axis
// (about 5 kg m^2): ratios 5e-5 (UR5e) and 1e-3 (Panda). The bound 1e-7 is over
// two decades below them and fails for a wrist tensor 1e4 too small (kg cm^2
// written as kg m^2), which KdlChain's own check (M singular: lambda_min <=
// 1e-9 max |M| at one configuration) lets through.
TEST(RealArmTest, MassMatrixIsSymmetricPositiveDefinite) {
  for_each_arm(101, [](const Arm& a, const KdlChain& k, std::mt19937& rng) {
    double asym = 0.0, lo = std::numeric_limits<double>::infinity(), hi = 0.0, worst_ratio = lo;
    Vec worst_q;
    for (int it = 0; it < property_count(200); ++it) {
      const State s = random_state(k, rng);
      Mat M;
      k.mass_matrix(s.q, M);
      asym = std::max(asym, max_abs(M - M.transpose()) / max_abs(M));
      const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(M, Eigen::EigenvaluesOnly);
      const double l0 = es.eigenvalues()(0), l1 = es.eigenvalues()(a.dof - 1);
      lo = std::min(lo, l0);
      hi = std::max(hi, l1);
      if (l0 / l1 < worst_ratio) worst_ratio = l0 / l1, worst_q = s.q;
    }
    std::printf("[ M ] %s: eigenvalues in [%.6g, %.6g] kg m^2, worst lambda_min / lambda_max %.3g, asymmetry %.3g\n", a.name,
                lo, hi, worst_ratio, asym);
    EXPECT_LE(asym, 1e-15);
    EXPECT_GT(worst_ratio, 1e-7) << "worst lambda_min / lambda_max " << worst_ratio << " at q = " << worst_q.transpose();
  });
}

// ---------------------------------------------------------------------------
// P2: Mdot - 2 C skew-symmetric
// ---------------------------------------------------------------------------

// How C(q, dq) w is obtained.
using CTimes = std::function<void(const KdlChain&, const Vec& q, const Vec& dq, const Vec& w, Vec& out)>;

// max |N + N'| / max |Mdot| with N = Mdot - 2 C, C's column j = C(q, dq) e_j.
double p2_error(const KdlChain& k, const State& s, const CTimes& c_times) {
  const int n = k.dof();
  const Mat mdot = central_difference(
      [&](double t) {
        Mat m;
        k.mass_matrix(s.q + t * s.dq, m);
        return m;
      },
      kHm);
  Mat C(n, n);
  for (int j = 0; j < n; ++j) {
    Vec col;
    c_times(k, s.q, s.dq, Vec::Unit(n, j), col);
    C.col(j) = col;
  }
  const Mat N = mdot - 2.0 * C;
  return max_abs(N + N.transpose()) / max_abs(mdot);
}

const CTimes kChristoffel = [](const KdlChain& k, const Vec& q, const Vec& dq, const Vec& w, Vec& out) {
  k.coriolis_times(q, dq, w, out);
};
// The misuse of design/general-robots.md section 10 risk 1: c(q, w) = C(q, w) w for C(q, dq) w.
const CTimes kMisuse = [](const KdlChain& k, const Vec& q, const Vec&, const Vec& w, Vec& out) { k.coriolis_vector(q, w, out); };

TEST(RealArmTest, PolarizedCoriolisSatisfiesP2) {
  for_each_arm(102, [](const Arm& a, const KdlChain& k, std::mt19937& rng) {
    double worst = 0.0, consistency = 0.0;
    for (int it = 0; it < property_count(200); ++it) {
      const State s = random_state(k, rng);
      worst = std::max(worst, p2_error(k, s, kChristoffel));
      // C(q, dq) dq = c(q, dq).
      Vec cdq, c;
      k.coriolis_times(s.q, s.dq, s.dq, cdq);
      k.coriolis_vector(s.q, s.dq, c);
      consistency = std::max(consistency, max_abs(cdq - c) / std::max(1.0, max_abs(c)));
    }
    std::printf("[ P2 ] %s: worst relative |(Mdot - 2C) + (Mdot - 2C)'| %.3g; C(q,dq)dq - c(q,dq) %.3g\n", a.name, worst,
                consistency);
    EXPECT_LE(worst, kP2Tol);
    EXPECT_LE(consistency, kExact);
  });
}

TEST(RealArmTest, CoriolisVectorInPlaceOfCTimesFailsP2) {
  for_each_arm(103, [](const Arm& a, const KdlChain& k, std::mt19937& rng) {
    double best = std::numeric_limits<double>::infinity();
    for (int it = 0; it < property_count(50); ++it) best = std::min(best, p2_error(k, random_state(k, rng), kMisuse));
    std::printf("[ P2 misuse ] %s: smallest relative error with c(q, e_j) as C's columns %.3g\n", a.name, best);
    EXPECT_GT(best, 1e-3) << "c(q, w) passed P2 somewhere: the check would not see the misuse";
  });
}

// ---------------------------------------------------------------------------
// Forward kinematics against the published DH products
// ---------------------------------------------------------------------------

Eigen::Isometry3d rz(double t) { return Eigen::Isometry3d(Eigen::AngleAxisd(t, Eigen::Vector3d::UnitZ())); }
Eigen::Isometry3d rx(double t) { return Eigen::Isometry3d(Eigen::AngleAxisd(t, Eigen::Vector3d::UnitX())); }
Eigen::Isometry3d tz(double d) { return Eigen::Isometry3d(Eigen::Translation3d(0.0, 0.0, d)); }
Eigen::Isometry3d tx(double a) { return Eigen::Isometry3d(Eigen::Translation3d(a, 0.0, 0.0)); }

// UR5e, standard DH, robot-parameters.md section 1.1: prod Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i).
Eigen::Isometry3d ur5e_dh(const Vec& q) {
  const double d[6] = {0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996};
  const double a[6] = {0.0, -0.425, -0.3922, 0.0, 0.0, 0.0};
  const double alpha[6] = {kPi / 2.0, 0.0, 0.0, kPi / 2.0, -kPi / 2.0, 0.0};
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int i = 0; i < 6; ++i) T = T * rz(q[i]) * tz(d[i]) * tx(a[i]) * rx(alpha[i]);
  return T;
}

// Panda, Craig's modified DH, robot-parameters.md section 2.1 (a, alpha of row i):
// prod Rx(alpha_i) Tx(a_i) Rz(q_i) Tz(d_i), then the flange Tz(0.107).
Eigen::Isometry3d panda_dh(const Vec& q) {
  const double a[7] = {0.0, 0.0, 0.0, 0.0825, -0.0825, 0.0, 0.088};
  const double d[7] = {0.333, 0.0, 0.316, 0.0, 0.384, 0.0, 0.0};
  const double alpha[7] = {0.0, -kPi / 2.0, kPi / 2.0, kPi / 2.0, -kPi / 2.0, kPi / 2.0, kPi / 2.0};
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int i = 0; i < 7; ++i) T = T * rx(alpha[i]) * tx(a[i]) * rz(q[i]) * tz(d[i]);
  return T * tz(0.107);
}

TEST(RealArmTest, FlangeIsWhereTheDhProductPutsIt) {
  struct Case {
    const Arm& arm;
    Eigen::Isometry3d (*dh)(const Vec&);
    Eigen::Vector3d at_zero;  // by hand from the tables
  };
  // UR5e at q = 0: (a2 + a3, -(d4 + d6), d1 - d5); Panda: (a4 + a5 + a7, 0, d1 + d3 + d5 - d_flange).
  const std::vector<Case> cases{{kUr5e, ur5e_dh, {-0.8172, -0.2329, 0.0628}}, {kPanda, panda_dh, {0.088, 0.0, 0.926}}};
  for (const Case& c : cases) {
    SCOPED_TRACE(c.arm.name);
    const KdlChain k = load(c.arm);
    std::mt19937 rng = rng_for(c.arm, 104);
    double worst_p = 0.0, worst_r = 0.0;
    for (int it = 0; it <= property_count(200); ++it) {
      const Vec q = it == 0 ? Vec(Vec::Zero(c.arm.dof)) : random_state(k, rng).q;
      const Eigen::Isometry3d want = c.dh(q);
      Eigen::Vector3d p;
      Eigen::Isometry3d T;
      k.tool_point(q, p);
      k.pose(q, T);
      worst_p = std::max(worst_p, max_abs(p - want.translation()));
      worst_p = std::max(worst_p, max_abs(T.translation() - want.translation()));
      worst_r = std::max(worst_r, max_abs(T.linear() - want.linear()));
      if (it == 0) {
        EXPECT_LE(max_abs(p - c.at_zero), kExact) << "flange at q = 0: " << p.transpose();
      }
    }
    std::printf("[ FK ] %s: worst |flange - DH product| %.3g m, rotation %.3g\n", c.arm.name, worst_p, worst_r);
    EXPECT_LE(worst_p, kExact);
    EXPECT_LE(worst_r, kExact);
  }
}

// ---------------------------------------------------------------------------
// J, Jdot dq, G against finite differences
// ---------------------------------------------------------------------------

// Angular velocity of R(t) at 0 from dR/dt R'.
Eigen::Vector3d omega_of(const Eigen::Matrix3d& rdot, const Eigen::Matrix3d& r) {
  const Eigen::Matrix3d w = rdot * r.transpose();
  return {0.5 * (w(2, 1) - w(1, 2)), 0.5 * (w(0, 2) - w(2, 0)), 0.5 * (w(1, 0) - w(0, 1))};
}

TEST(RealArmTest, JacobiansAndJdotQdotMatchFiniteDifferences) {
  for_each_arm(105, [](const Arm& a, const KdlChain& k, std::mt19937& rng) {
    double e_j = 0.0, e_j6 = 0.0, e_jdq = 0.0, e_jdq6 = 0.0, e_rows = 0.0;
    for (int it = 0; it < property_count(200); ++it) {
      const State s = random_state(k, rng);
      const int n = a.dof;
      Jac3 J;
      Jac6 J6;
      k.tool_jacobian(s.q, J);
      k.jacobian6(s.q, J6);
      Jac6 J6_fd(6, n);
      for (int j = 0; j < n; ++j) {
        auto pose_at = [&](double t) {
          Eigen::Isometry3d T;
          k.pose(s.q + t * Vec::Unit(n, j), T);
          return T.matrix();
        };
        const Eigen::Matrix4d d = central_difference(pose_at, kH);
        Eigen::Isometry3d T;
        k.pose(s.q, T);
        J6_fd.col(j).head<3>() = central_difference(
            [&](double t) {
              Eigen::Vector3d p;
              k.tool_point(s.q + t * Vec::Unit(n, j), p);
              return p;
            },
            kH);
        J6_fd.col(j).tail<3>() = omega_of(d.topLeftCorner<3, 3>(), T.linear());
      }
      e_j = std::max(e_j, max_abs(J - J6_fd.topRows<3>()) / max_abs(J));
      e_j6 = std::max(e_j6, max_abs(J6 - J6_fd) / max_abs(J6));
      e_rows = std::max(e_rows, max_abs(J6.topRows<3>() - J));
      // Jdot dq = d/dt (J(q + t dq)) dq.
      const Eigen::Vector3d jdq_fd = central_difference(
          [&](double t) {
            Jac3 Jt;
            k.tool_jacobian(s.q + t * s.dq, Jt);
            return Eigen::Vector3d(Jt * s.dq);
          },
          kH);
      const Vec6 jdq6_fd = central_difference(
          [&](double t) {
            Jac6 Jt;
            k.jacobian6(s.q + t * s.dq, Jt);
            return Vec6(Jt * s.dq);
          },
          kH);
      Eigen::Vector3d jdq;
      Vec6 jdq6;
      k.tool_jdot_qdot(s.q, s.dq, jdq);
      k.jdot_qdot6(s.q, s.dq, jdq6);
      e_jdq = std::max(e_jdq, max_abs(jdq - jdq_fd) / std::max(1.0, max_abs(jdq_fd)));
      e_jdq6 = std::max(e_jdq6, max_abs(jdq6 - jdq6_fd) / std::max(1.0, max_abs(jdq6_fd)));
    }
    std::printf("[ J ] %s: relative J %.3g, J6 %.3g, Jdot dq %.3g, Jdot dq (6) %.3g; |J6 linear rows - J| %.3g\n", a.name, e_j,
                e_j6, e_jdq, e_jdq6, e_rows);
    EXPECT_LE(e_j, kFdTol);
    EXPECT_LE(e_j6, kFdTol);
    EXPECT_LE(e_jdq, kFdTol);
    EXPECT_LE(e_jdq6, kFdTol);
    EXPECT_LE(e_rows, kExact);
  });
}

TEST(RealArmTest, GravityIsTheGradientOfThePotentialEnergy) {
  for_each_arm(106, [](const Arm& a, const KdlChain& k, std::mt19937& rng) {
    double worst = 0.0, kinetic = 0.0;
    for (int it = 0; it < property_count(200); ++it) {
      const State s = random_state(k, rng);
      Vec G, G_fd(a.dof);
      k.gravity(s.q, G);
      for (int j = 0; j < a.dof; ++j)
        G_fd[j] = central_difference([&](double t) { return k.potential_energy(s.q + t * Vec::Unit(a.dof, j)); }, kH);
      worst = std::max(worst, max_abs(G - G_fd) / max_abs(G));
      Mat M;
      k.mass_matrix(s.q, M);
      const double T = 0.5 * s.dq.dot(M * s.dq);
      kinetic = std::max(kinetic, std::abs(k.kinetic_energy(s.q, s.dq) - T) / T);
    }
    std::printf("[ G ] %s: relative |G - dU/dq| %.3g; |T - dq'M dq / 2| / T %.3g\n", a.name, worst, kinetic);
    EXPECT_LE(worst, kFdTol);
    EXPECT_LE(kinetic, kExact);
  });
}

// ---------------------------------------------------------------------------
// UR5e: DH link frames = the ROS description's link frames
// ---------------------------------------------------------------------------

// The UR5e written in the link frames of Universal_Robots_ROS2_Description
// (urdf/ur_macro.xacro, read at e08e81aba13a27ab55d5bd20954583c291260822:
// base_link_inertia, the UR controller's base frame, then shoulder_link, ...,
// wrist_3_link, each inertial at origin xyz = cog, rpy = inertia_rotation), with
// the CoMs and the inertial rpy of its physical_parameters.yaml (robot-parameters.md
// section 1.2, inertial table) and joint origins of the form of its
// default_kinematics.yaml (section 1.2, kinematics table). `k` holds those origins'
// numbers: nominal (the DH numbers of section 1.1, pi/2 in full) or the yaml's own.
struct RosKinematics {
  std::string half_pi = "1.5707963267948966";  // upper_arm and wrist_2 roll
  std::string wrist_2_z = "0", wrist_3_y = "0.0996", wrist_3_z = "0";
  std::string wrist_3_roll = "1.5707963267948966", pi = "3.141592653589793";
};
std::string ur5e_in_ros_frames(const RosKinematics& k) {
  auto link = [](const std::string& name, const std::string& mass, const std::string& com, const std::string& rpy,
                 const std::string& tensor) {
    return "<link name=\"" + name + "\"><inertial><origin xyz=\"" + com + "\" rpy=\"" + rpy + "\"/><mass value=\"" + mass +
           "\"/><inertia " + tensor + "/></inertial></link>\n";
  };
  auto joint = [](const std::string& name, const std::string& parent, const std::string& child, const std::string& xyz,
                  const std::string& rpy) {
    return "<joint name=\"" + name + "\" type=\"continuous\"><parent link=\"" + parent + "\"/><child link=\"" + child +
           "\"/><origin xyz=\"" + xyz + "\" rpy=\"" + rpy + "\"/><axis xyz=\"0 0 1\"/></joint>\n";
  };
  const std::string r90 = "1.570796326794897 0 0", rm90 = "-1.570796326794897 0 0";  // the yaml's inertial rpy
  return "<?xml version=\"1.0\"?>\n<robot name=\"ur5e_ros_frames\">\n<link name=\"base_link_inertia\"/>\n" +
         joint("shoulder_pan_joint", "base_link_inertia", "shoulder_link", "0 0 0.1625", "0 0 0") +
         link("shoulder_link", "3.761", "0.0 -0.00193 -0.02561", r90,
              "ixx=\"0.00700210\" ixy=\"0.00000073\" ixz=\"-0.00001053\" iyy=\"0.00648091\" iyz=\"0.00049994\" izz=\"0.00657286\"") +
         joint("shoulder_lift_joint", "shoulder_link", "upper_arm_link", "0 0 0", k.half_pi + " 0 0") +
         link("upper_arm_link", "8.058", "-0.2125 0.0 0.11336", "0 0 0",
              "ixx=\"0.01505885\" ixy=\"-0.00005400\" ixz=\"0.00000563\" iyy=\"0.33388086\" iyz=\"-0.00000181\" izz=\"0.33247207\"") +
         joint("elbow_joint", "upper_arm_link", "forearm_link", "-0.425 0 0", "0 0 0") +
         link("forearm_link", "2.846", "-0.2422 0.0 0.0265", "0 0 0",
              "ixx=\"0.00399632\" ixy=\"-0.00001365\" ixz=\"0.00137272\" iyy=\"0.07879254\" iyz=\"-0.00000660\" izz=\"0.07848510\"") +
         joint("wrist_1_joint", "forearm_link", "wrist_1_link", "-0.3922 0 0.1333", "0 0 0") +
         link("wrist_1_link", "1.37", "0.0 -0.01634 -0.0018", r90,
              "ixx=\"0.00165491\" ixy=\"-0.00000282\" ixz=\"-0.00000438\" iyy=\"0.00135962\" iyz=\"0.00010157\" izz=\"0.00126279\"") +
         joint("wrist_2_joint", "wrist_1_link", "wrist_2_link", "0 -0.0997 " + k.wrist_2_z, k.half_pi + " 0 0") +
         link("wrist_2_link", "1.3", "0.0 0.01634 -0.0018", rm90,
              "ixx=\"0.00135617\" ixy=\"-0.00000274\" ixz=\"0.00000444\" iyy=\"0.00127827\" iyz=\"-0.00005048\" izz=\"0.00096614\"") +
         joint("wrist_3_joint", "wrist_2_link", "wrist_3_link", "0 " + k.wrist_3_y + " " + k.wrist_3_z,
               k.wrist_3_roll + " " + k.pi + " " + k.pi) +
         link("wrist_3_link", "0.365", "0.0 0.0 -0.001159", "0 0 0",
              "ixx=\"0.00018694\" ixy=\"0.00000006\" ixz=\"-0.00000017\" iyy=\"0.00018908\" iyz=\"-0.00000092\" izz=\"0.00025756\"") +
         "</robot>\n";
}

// Largest differences of M, G and the flange over random states.
struct FrameDiff {
  double M = 0.0, G = 0.0, p = 0.0;
};
FrameDiff compare(const KdlChain& dh, const KdlChain& ros, std::mt19937& rng) {
  FrameDiff d;
  for (int it = 0; it < property_count(200); ++it) {
    const State s = random_state(dh, rng);
    Mat m1, m2;
    Vec g1, g2;
    Eigen::Vector3d p1, p2;
    dh.mass_matrix(s.q, m1);
    ros.mass_matrix(s.q, m2);
    dh.gravity(s.q, g1);
    ros.gravity(s.q, g2);
    dh.tool_point(s.q, p1);
    ros.tool_point(s.q, p2);
    d.M = std::max(d.M, max_abs(m1 - m2));
    d.G = std::max(d.G, max_abs(g1 - g2));
    d.p = std::max(d.p, max_abs(p1 - p2));
  }
  return d;
}

TEST(RealArmTest, Ur5eInDhFramesIsTheUr5eInRosFrames) {
  const KdlChain dh = load(kUr5e);
  const KdlChain ros(parse_urdf(ur5e_in_ros_frames({}), "ur5e_ros_frames", flange_options("base_link_inertia", "wrist_3_link")));
  ASSERT_EQ(ros.dof(), 6);
  std::mt19937 rng = rng_for(kUr5e, 107);
  const FrameDiff d = compare(dh, ros, rng);
  std::printf("[ frames ] UR5e DH vs ROS frames (nominal): |M| %.3g, |G| %.3g, |flange| %.3g\n", d.M, d.G, d.p);
  EXPECT_LE(d.M, kExact);
  EXPECT_LE(d.G, kExact);
  EXPECT_LE(d.p, kExact);

  // default_kinematics.yaml's own numbers (pi/2 as 1.570796327, z offsets of
  // -2e-11 m): the same arm up to that rounding (2e-10 rad, 2e-11 m).
  RosKinematics yaml;
  yaml.half_pi = "1.570796327";
  yaml.wrist_2_z = "-2.044881182297852e-11";
  yaml.wrist_3_y = "0.09959999999999999";
  yaml.wrist_3_z = "-2.042830148012698e-11";
  yaml.wrist_3_roll = "1.570796326589793";
  const KdlChain ros_yaml(parse_urdf(ur5e_in_ros_frames(yaml), "ur5e_ros_yaml", flange_options("base_link_inertia", "wrist_3_link")));
  const FrameDiff y = compare(dh, ros_yaml, rng);
  std::printf("[ frames ] UR5e DH vs ROS frames (default_kinematics.yaml numbers): |M| %.3g, |G| %.3g, |flange| %.3g\n", y.M,
              y.G, y.p);
  EXPECT_LE(std::max({y.M, y.G, y.p}), 1e-8);
}

}  // namespace
}  // namespace switchtune
