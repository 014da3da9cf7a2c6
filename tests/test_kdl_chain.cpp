// Unit tests of KdlChain (core/kdl_chain.hpp): the paper arm read from
// data/robots/paper_2link.urdf and mapped to absolute angles against the
// analytic PlanarArm; a spatial RRR elbow arm against its closed-form M, C, G
// written out below; the polarized Coriolis product against P2 on a random
// 6-joint chain; zero heap allocations after warm-up (a global operator new
// hook in this file); two threads against one; planarity, mass scaling,
// limits and the description checks.
//
// Tolerances:
//  * 1e-12 absolute where both sides evaluate closed forms of O(1..20)
//    quantities (KDL's recursions and the formulas round differently, a few ulps).
//  * Central differences with step h = 1e-6 along dq: truncation h^2 |f'''| / 6
//    ~ 1e-12, round-off eps |f| / h ~ 1e-9 for |f| ~ 5, so 1e-7 (and 1e-8
//    relative for P2, whose terms are of size |Mdot| |x|^2).

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <new>
#include <numbers>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "switchtune/core/arm.hpp"
#include "switchtune/core/kdl_chain.hpp"
#include "switchtune/io/urdf.hpp"
#include "test_support.hpp"

// ---------------------------------------------------------------------------
// Allocation counter: every operator new of this test binary goes through
// here; it counts only on a thread that switched counting on.
// ---------------------------------------------------------------------------
namespace {
thread_local bool t_counting = false;
thread_local long t_allocations = 0;

void* counted_alloc(std::size_t n) {
  if (t_counting) ++t_allocations;
  return std::malloc(n ? n : 1);
}
void* counted_aligned_alloc(std::size_t n, std::size_t align) {
  if (t_counting) ++t_allocations;
  const std::size_t size = (n + align - 1) / align * align;  // aligned_alloc wants a multiple
  return std::aligned_alloc(align, size ? size : align);
}
}  // namespace

// GCC, having inlined these, sees free() on memory from operator new and
// warns; here that pairing is the point (operator new is malloc).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void* operator new(std::size_t n) {
  if (void* p = counted_alloc(n)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) {
  if (void* p = counted_alloc(n)) return p;
  throw std::bad_alloc();
}
void* operator new(std::size_t n, const std::nothrow_t&) noexcept { return counted_alloc(n); }
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept { return counted_alloc(n); }
void* operator new(std::size_t n, std::align_val_t a) {
  if (void* p = counted_aligned_alloc(n, static_cast<std::size_t>(a))) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n, std::align_val_t a) {
  if (void* p = counted_aligned_alloc(n, static_cast<std::size_t>(a))) return p;
  throw std::bad_alloc();
}
void* operator new(std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  return counted_aligned_alloc(n, static_cast<std::size_t>(a));
}
void* operator new[](std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  return counted_aligned_alloc(n, static_cast<std::size_t>(a));
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }
#pragma GCC diagnostic pop

namespace switchtune {
namespace {

using switchtune_test::input_error_of;
using switchtune_test::property_count;
using switchtune_test::property_seed;

constexpr double kExact = 1e-12;
constexpr double kFd = 1e-7;
constexpr double kH = 1e-6;

const std::string kPaperUrdf = std::string(SWITCHTUNE_SOURCE_DIR) + "/data/robots/paper_2link.urdf";

// The paper arm from its URDF (design/general-robots.md section 7): tool at the
// second mass, gravity -9.8 along y, absolute angles from +y.
KdlChain paper_urdf_chain(JointCoordinates c = JointCoordinates::absolute) {
  UrdfChainOptions o;
  o.base_link = "base";
  o.tip_link = "link2";
  o.tool_offset_m = {0.0, 1.0, 0.0};
  o.gravity_m_per_s2 = {0.0, -9.8, 0.0};
  return KdlChain(load_urdf_file(kPaperUrdf, o), c);
}

Vec random_vec(std::mt19937_64& rng, int n, double lo, double hi) {
  std::uniform_real_distribution<double> u(lo, hi);
  Vec v(n);
  for (int i = 0; i < n; ++i) v[i] = u(rng);
  return v;
}

double max_abs(const Eigen::Ref<const Eigen::MatrixXd>& m) { return m.size() ? m.cwiseAbs().maxCoeff() : 0.0; }

// The largest difference of each quantity over a property test, printed at the end.
struct MaxDiff {
  std::vector<std::pair<std::string, double>> d;
  void add(const std::string& what, double v) {
    for (auto& [k, x] : d)
      if (k == what) {
        x = std::max(x, v);
        return;
      }
    d.emplace_back(what, v);
  }
  void print(const char* title) const {
    std::string s = title;
    for (const auto& [k, x] : d) {
      char b[64];
      std::snprintf(b, sizeof b, " %s %.3g", k.c_str(), x);
      s += b;
    }
    std::printf("[ max |diff| ] %s\n", s.c_str());
    testing::Test::RecordProperty("max_abs_diff", s);
  }
};

// Every separate evaluation of a chain at one state.
struct Evaluated {
  Mat M;
  Vec G, c, cw, h;  // c = c(q, dq), cw = C(q, dq) w
  Eigen::Vector3d p, a;
  Jac3 J;
};
Evaluated evaluate(const KdlChain& k, const Vec& q, const Vec& dq, const Vec& w) {
  Evaluated e;
  k.mass_matrix(q, e.M);
  k.gravity(q, e.G);
  k.coriolis_vector(q, dq, e.c);
  k.coriolis_times(q, dq, w, e.cw);
  k.bias(q, dq, e.h);
  k.tool_point(q, e.p);
  k.tool_jacobian(q, e.J);
  k.tool_jdot_qdot(q, dq, e.a);
  return e;
}

// ---------------------------------------------------------------------------
// The paper arm as a URDF = the analytic PlanarArm
// ---------------------------------------------------------------------------

TEST(KdlChainTest, PaperUrdfInAbsoluteCoordinatesIsThePlanarArm) {
  const KdlChain k = paper_urdf_chain();
  const PlanarArm arm{ArmParameters{}};
  ASSERT_EQ(k.dof(), 2);
  ASSERT_TRUE(k.planar());
  std::mt19937_64 rng(property_seed() + 19);
  MaxDiff md;
  const int count = property_count(500);
  for (int it = 0; it < count; ++it) {
    const Vec q = random_vec(rng, 2, -std::numbers::pi, std::numbers::pi);
    const Vec dq = random_vec(rng, 2, -5.0, 5.0);
    const Vec w = random_vec(rng, 2, -5.0, 5.0);
    const Evaluated e = evaluate(k, q, dq, w);
    const Mat C = arm.coriolis_matrix(q, dq);
    md.add("M", max_abs(e.M - arm.mass_matrix(q)));
    md.add("G", max_abs(e.G - arm.gravity(q)));
    md.add("c", max_abs(e.c - C * dq));
    md.add("Cw", max_abs(e.cw - C * w));
    md.add("h", max_abs(e.h - (C * dq + arm.gravity(q))));
    md.add("p", max_abs(e.p.head<2>() - arm.end_effector(q)));
    md.add("J", max_abs(e.J.topRows<2>() - arm.jacobian(q)));
    md.add("Jdq", max_abs(e.a.head<2>() - arm.jacobian_dot_times_dq(q, dq)));
    // The plane z = 0: nothing leaves it.
    md.add("z", std::max({std::abs(e.p.z()), max_abs(e.J.row(2)), std::abs(e.a.z())}));
    md.add("T", std::abs(k.kinetic_energy(q, dq) - arm.kinetic_energy(q, dq)));
    md.add("U", std::abs(k.potential_energy(q) - arm.potential_energy(q)));
    KdlTerms t;
    k.terms(q, dq, t);
    // terms = the separate calls, bit for bit.
    EXPECT_EQ(t.M, e.M);
    EXPECT_EQ(t.h, e.h);
    EXPECT_EQ(t.J, e.J);
    EXPECT_EQ(t.jdq, e.a);
    EXPECT_EQ(t.p, e.p);
  }
  md.print("paper_2link.urdf (absolute) vs PlanarArm:");
  for (const auto& [what, v] : md.d) EXPECT_LE(v, kExact) << what;
}

// In the URDF's own relative coordinates the chain is the analytic arm seen
// through q_abs = T q_rel: M_rel = T' M T, c_rel = T' C(q, dq) dq, G_rel = T' G,
// J_rel = J T at q = T q_rel, dq = T dq_rel (the map written out here, not KdlChain's).
TEST(KdlChainTest, PaperUrdfInRelativeCoordinatesIsThePlanarArmMappedByT) {
  const KdlChain k = paper_urdf_chain(JointCoordinates::relative);
  EXPECT_EQ(k.coordinates(), JointCoordinates::relative);
  const PlanarArm arm{ArmParameters{}};
  Mat T(2, 2);
  T << 1.0, 0.0, 1.0, 1.0;
  std::mt19937_64 rng(property_seed() + 20);
  MaxDiff md;
  for (int it = 0; it < property_count(200); ++it) {
    const Vec qr = random_vec(rng, 2, -3.0, 3.0), vr = random_vec(rng, 2, -4.0, 4.0), wr = random_vec(rng, 2, -4.0, 4.0);
    const Vec q = T * qr, dq = T * vr;
    const Evaluated e = evaluate(k, qr, vr, wr);
    const Mat C = arm.coriolis_matrix(q, dq);
    md.add("M", max_abs(e.M - T.transpose() * arm.mass_matrix(q) * T));
    md.add("G", max_abs(e.G - T.transpose() * arm.gravity(q)));
    md.add("c", max_abs(e.c - T.transpose() * (C * dq)));
    md.add("Cw", max_abs(e.cw - T.transpose() * (C * (T * wr))));
    md.add("p", max_abs(e.p.head<2>() - arm.end_effector(q)));
    md.add("J", max_abs(e.J.topRows<2>() - arm.jacobian(q) * T));
    md.add("Jdq", max_abs(e.a.head<2>() - arm.jacobian_dot_times_dq(q, dq)));
    KdlTerms t;
    k.terms(qr, vr, t);
    EXPECT_TRUE(t.M == e.M && t.h == e.h && t.J == e.J && t.jdq == e.a && t.p == e.p) << "terms differs from the separate calls";
  }
  md.print("paper_2link.urdf (relative) vs T-mapped PlanarArm:");
  for (const auto& [what, v] : md.d) EXPECT_LE(v, kExact) << what;
}

// Three links of other lengths and masses (point masses, as PlanarArm's),
// written as a description: the absolute map with n = 3 (the paper's n = 2
// leaves the middle rows of D' M D untested), also in a mass-scaled copy.
TEST(KdlChainTest, ThreeLinkPlanarChainInAbsoluteCoordinatesIsThePlanarArm) {
  const std::vector<double> l{1.0, 0.8, 0.6}, m{1.0, 2.0, 0.5};
  ArmParameters ap;
  ap.link_lengths_m = l;
  ap.masses_kg = m;
  ap.gravity_m_per_s2 = 9.81;
  const PlanarArm arm(ap);
  ChainDescription d;
  d.base_link = "base";
  for (int i = 0; i < 3; ++i) {
    ChainJoint j;
    j.name = 'j' + std::to_string(i + 1);
    j.type = ChainJointType::continuous;
    j.origin_xyz_m = {0.0, i == 0 ? 0.0 : l[i - 1], 0.0};
    j.axis = {0.0, 0.0, -1.0};
    j.child.name = 'l' + std::to_string(i + 1);
    j.child.mass_kg = m[i];
    j.child.com_xyz_m = {0.0, l[i], 0.0};
    d.joints.push_back(j);
  }
  d.tool_offset_m = {0.0, l[2], 0.0};
  d.gravity_m_per_s2 = {0.0, -9.81, 0.0};
  const KdlChain k = KdlChain(d, JointCoordinates::absolute).scaled(1.25);
  const PlanarArm arm_s = arm.scaled(1.25, 1.0, CoriolisModel::christoffel);
  std::mt19937_64 rng(property_seed() + 26);
  MaxDiff md;
  for (int it = 0; it < property_count(200); ++it) {
    const Vec q = random_vec(rng, 3, -3.0, 3.0), dq = random_vec(rng, 3, -4.0, 4.0), w = random_vec(rng, 3, -4.0, 4.0);
    const Evaluated e = evaluate(k, q, dq, w);
    const Mat C = arm_s.coriolis_matrix(q, dq);
    md.add("M", max_abs(e.M - arm_s.mass_matrix(q)));
    md.add("G", max_abs(e.G - arm_s.gravity(q)));
    md.add("c", max_abs(e.c - C * dq));
    md.add("Cw", max_abs(e.cw - C * w));
    md.add("p", max_abs(e.p.head<2>() - arm_s.end_effector(q)));
    md.add("J", max_abs(e.J.topRows<2>() - arm_s.jacobian(q)));
    md.add("Jdq", max_abs(e.a.head<2>() - arm_s.jacobian_dot_times_dq(q, dq)));
    md.add("U", std::abs(k.potential_energy(q) - arm_s.potential_energy(q)));
  }
  md.print("3-link planar (absolute, mass x1.25) vs PlanarArm:");
  for (const auto& [what, v] : md.d) EXPECT_LE(v, kExact) << what;
}

TEST(KdlChainTest, PaperChainIsPlanarAboutMinusZ) {
  const KdlChain k = paper_urdf_chain();
  EXPECT_TRUE(k.planar());
  EXPECT_EQ(k.planar_axis(), Eigen::Vector3d(0.0, 0.0, -1.0));
  EXPECT_FALSE(k.joint_limits().has_value());  // continuous joints
  EXPECT_EQ(k.description().robot_name, "paper_2link");
}

// ---------------------------------------------------------------------------
// A spatial RRR elbow arm against its closed form
// ---------------------------------------------------------------------------

// Joint 1 turns about the vertical z (yaw), joints 2 and 3 about the
// horizontal axis y of the turned frame (pitch). At q = 0 link 2 (length l2)
// and link 3 (tool at l3) point along +x, joint 2 at height d1. With
// c2 = cos q2, c23 = cos(q2 + q3), R_y(q) taking x to (cos q, 0, -sin q):
//   tool p = R_z(q1) (rho, 0, z),  rho = l2 c2 + l3 c23,  z = d1 - l2 s2 - l3 s23.
// Centres of mass: link 1 on the z axis (lc1), link 2 at lc2 and link 3 at lc3
// along their links; inertia tensors about them diagonal in the natural link
// frames (x along the link, y the pitch axis): (I_ix, I_iy, I_iz). Kinetic
// energy (link 2: omega = (-s2 dq1, dq2, c2 dq1) in its frame; v^2 =
// lc2^2 (dq2^2 + c2^2 dq1^2); link 3 likewise with q2 + q3) gives
//   M11 = I1z + I2x s2^2 + I2z c2^2 + m2 lc2^2 c2^2 + I3x s23^2 + I3z c23^2 + m3 (l2 c2 + lc3 c23)^2
//   M22 = I2y + m2 lc2^2 + I3y + m3 (l2^2 + lc3^2 + 2 l2 lc3 c3)
//   M23 = I3y + m3 (lc3^2 + l2 lc3 c3),   M33 = I3y + m3 lc3^2,   M12 = M13 = 0,
// U = g (m2 (d1 - lc2 s2) + m3 (d1 - l2 s2 - lc3 s23)), G = dU/dq:
//   G1 = 0,  G2 = -g (m2 lc2 c2 + m3 (l2 c2 + lc3 c23)),  G3 = -g m3 lc3 c23,
// and C from the Christoffel symbols of M (dM/dq2, dM/dq3 below).
// This is the elbow manipulator of Spong, Hutchinson & Vidyasagar (Robot
// Modeling and Control) with general diagonal link inertias, derived here.
struct Rrr {
  double d1 = 0.4, l2 = 0.5, l3 = 0.45;
  double lc1 = 0.2, lc2 = 0.22, lc3 = 0.18;
  double m1 = 3.0, m2 = 2.0, m3 = 1.5;
  Eigen::Vector3d I1{0.02, 0.025, 0.03}, I2{0.004, 0.05, 0.048}, I3{0.003, 0.03, 0.029};
  double g = 9.81;

  Mat M(const Vec& q) const {
    const double s2 = std::sin(q[1]), c2 = std::cos(q[1]), s23 = std::sin(q[1] + q[2]), c23 = std::cos(q[1] + q[2]),
                 c3 = std::cos(q[2]);
    Mat m = Mat::Zero(3, 3);
    const double r = l2 * c2 + lc3 * c23;
    m(0, 0) = I1.z() + I2.x() * s2 * s2 + I2.z() * c2 * c2 + m2 * lc2 * lc2 * c2 * c2 + I3.x() * s23 * s23 + I3.z() * c23 * c23 + m3 * r * r;
    m(1, 1) = I2.y() + m2 * lc2 * lc2 + I3.y() + m3 * (l2 * l2 + lc3 * lc3 + 2.0 * l2 * lc3 * c3);
    m(1, 2) = m(2, 1) = I3.y() + m3 * (lc3 * lc3 + l2 * lc3 * c3);
    m(2, 2) = I3.y() + m3 * lc3 * lc3;
    return m;
  }
  // dM/dq_k (k = 0, 1, 2; M does not depend on q1).
  Mat dM(const Vec& q, int k) const {
    const double s2 = std::sin(q[1]), c2 = std::cos(q[1]), s23 = std::sin(q[1] + q[2]), c23 = std::cos(q[1] + q[2]),
                 s3 = std::sin(q[2]);
    Mat d = Mat::Zero(3, 3);
    const double r = l2 * c2 + lc3 * c23;
    if (k == 1) {
      d(0, 0) = 2.0 * s2 * c2 * (I2.x() - I2.z() - m2 * lc2 * lc2) + 2.0 * s23 * c23 * (I3.x() - I3.z()) +
                2.0 * m3 * r * (-l2 * s2 - lc3 * s23);
    } else if (k == 2) {
      d(0, 0) = 2.0 * s23 * c23 * (I3.x() - I3.z()) + 2.0 * m3 * r * (-lc3 * s23);
      d(1, 1) = -2.0 * m3 * l2 * lc3 * s3;
      d(1, 2) = d(2, 1) = -m3 * l2 * lc3 * s3;
    }
    return d;
  }
  // C_ij = sum_k 1/2 (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i) dq_k.
  Mat C(const Vec& q, const Vec& dq) const {
    const Mat d[3] = {dM(q, 0), dM(q, 1), dM(q, 2)};
    Mat c = Mat::Zero(3, 3);
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        for (int k = 0; k < 3; ++k) c(i, j) += 0.5 * (d[k](i, j) + d[j](i, k) - d[i](j, k)) * dq[k];
    return c;
  }
  Vec G(const Vec& q) const {
    const double c2 = std::cos(q[1]), c23 = std::cos(q[1] + q[2]);
    Vec v(3);
    v << 0.0, -g * (m2 * lc2 * c2 + m3 * (l2 * c2 + lc3 * c23)), -g * m3 * lc3 * c23;
    return v;
  }
  Eigen::Vector3d p(const Vec& q) const {
    const double rho = l2 * std::cos(q[1]) + l3 * std::cos(q[1] + q[2]);
    const double z = d1 - l2 * std::sin(q[1]) - l3 * std::sin(q[1] + q[2]);
    return {rho * std::cos(q[0]), rho * std::sin(q[0]), z};
  }
  Jac3 J(const Vec& q) const {
    const double s1 = std::sin(q[0]), c1 = std::cos(q[0]), s2 = std::sin(q[1]), c2 = std::cos(q[1]);
    const double s23 = std::sin(q[1] + q[2]), c23 = std::cos(q[1] + q[2]);
    const double rho = l2 * c2 + l3 * c23;
    const double rho2 = -l2 * s2 - l3 * s23, rho3 = -l3 * s23, z2 = -l2 * c2 - l3 * c23, z3 = -l3 * c23;
    Jac3 j(3, 3);
    j << -rho * s1, rho2 * c1, rho3 * c1, rho * c1, rho2 * s1, rho3 * s1, 0.0, z2, z3;
    return j;
  }

  // The same arm as a chain description, written the way a URDF would have
  // it and not the simplest way: joint 2's frame is turned by roll pi/2, so
  // its axis is (0, 0, -1) in its own frame, as is joint 3's, and the link
  // frames are the natural ones times Rx(pi/2): CoMs stay (lc, 0, 0) and the
  // tensors become Rx' D Rx; link 2's tensor is given in an inertial frame
  // turned by rpy (0.3, -0.2, 0.5), i.e. R' (Rx' D Rx) R.
  ChainDescription description() const {
    const Eigen::Matrix3d rx = Eigen::AngleAxisd(std::numbers::pi / 2.0, Eigen::Vector3d::UnitX()).toRotationMatrix();
    const Eigen::Vector3d rpy2(0.3, -0.2, 0.5);
    const Eigen::Matrix3d r2 = (Eigen::AngleAxisd(rpy2.z(), Eigen::Vector3d::UnitZ()) *
                                Eigen::AngleAxisd(rpy2.y(), Eigen::Vector3d::UnitY()) *
                                Eigen::AngleAxisd(rpy2.x(), Eigen::Vector3d::UnitX()))
                                   .toRotationMatrix();
    auto set_tensor = [](ChainLink& l, const Eigen::Matrix3d& t) {
      l.ixx = t(0, 0), l.ixy = t(0, 1), l.ixz = t(0, 2), l.iyy = t(1, 1), l.iyz = t(1, 2), l.izz = t(2, 2);
    };
    ChainDescription d;
    d.robot_name = "rrr";
    d.base_link = "base";
    ChainJoint j1;
    j1.name = "yaw";
    j1.axis = {0.0, 0.0, 1.0};
    j1.child.name = "link1";
    j1.child.mass_kg = m1;
    j1.child.com_xyz_m = {0.0, 0.0, lc1};
    set_tensor(j1.child, Eigen::Matrix3d(I1.asDiagonal()));
    ChainJoint j2;
    j2.name = "shoulder";
    j2.origin_xyz_m = {0.0, 0.0, d1};
    j2.origin_rpy_rad = {std::numbers::pi / 2.0, 0.0, 0.0};
    j2.axis = {0.0, 0.0, -1.0};
    j2.child.name = "link2";
    j2.child.mass_kg = m2;
    j2.child.com_xyz_m = {lc2, 0.0, 0.0};
    j2.child.com_rpy_rad = rpy2;
    set_tensor(j2.child, r2.transpose() * rx.transpose() * Eigen::Matrix3d(I2.asDiagonal()) * rx * r2);
    ChainJoint j3;
    j3.name = "elbow";
    j3.origin_xyz_m = {l2, 0.0, 0.0};
    j3.axis = {0.0, 0.0, -1.0};
    j3.child.name = "link3";
    j3.child.mass_kg = m3;
    j3.child.com_xyz_m = {lc3, 0.0, 0.0};
    set_tensor(j3.child, rx.transpose() * Eigen::Matrix3d(I3.asDiagonal()) * rx);
    d.joints = {j1, j2, j3};
    d.tool_offset_m = {l3, 0.0, 0.0};
    d.gravity_m_per_s2 = {0.0, 0.0, -g};
    return d;
  }
};

TEST(KdlChainTest, SpatialRrrElbowArmMatchesItsClosedForm) {
  const Rrr rrr;
  const KdlChain k(rrr.description());
  ASSERT_EQ(k.dof(), 3);
  EXPECT_FALSE(k.planar());
  std::mt19937_64 rng(property_seed() + 21);
  MaxDiff md;
  for (int it = 0; it < property_count(300); ++it) {
    const Vec q = random_vec(rng, 3, -std::numbers::pi, std::numbers::pi);
    const Vec dq = random_vec(rng, 3, -4.0, 4.0), w = random_vec(rng, 3, -4.0, 4.0);
    const Evaluated e = evaluate(k, q, dq, w);
    const Mat C = rrr.C(q, dq);
    md.add("M", max_abs(e.M - rrr.M(q)));
    md.add("G", max_abs(e.G - rrr.G(q)));
    md.add("c", max_abs(e.c - C * dq));
    md.add("Cw", max_abs(e.cw - C * w));
    md.add("h", max_abs(e.h - (C * dq + rrr.G(q))));
    md.add("p", max_abs(e.p - rrr.p(q)));
    md.add("J", max_abs(e.J - rrr.J(q)));
    // Jdot dq = d/dt (J) dq by central differences along dq.
    const Vec qp = q + kH * dq, qm = q - kH * dq;
    const Eigen::Vector3d a_fd = (rrr.J(qp) - rrr.J(qm)) * dq / (2.0 * kH);
    md.add("Jdq_fd", max_abs(e.a - a_fd));
    md.add("T", std::abs(k.kinetic_energy(q, dq) - 0.5 * dq.dot(rrr.M(q) * dq)));
    // Potential energy: U = g (m1 lc1 + m2 (d1 - lc2 s2) + m3 (d1 - l2 s2 - lc3 s23)).
    const double u = rrr.g * (rrr.m1 * rrr.lc1 + rrr.m2 * (rrr.d1 - rrr.lc2 * std::sin(q[1])) +
                              rrr.m3 * (rrr.d1 - rrr.l2 * std::sin(q[1]) - rrr.lc3 * std::sin(q[1] + q[2])));
    md.add("U", std::abs(k.potential_energy(q) - u));
  }
  md.print("RRR elbow vs closed form:");
  for (const auto& [what, v] : md.d) EXPECT_LE(v, what == "Jdq_fd" ? kFd : kExact) << what;
}

TEST(KdlChainTest, AbsoluteCoordinatesNeedAPlanarChain) {
  const Rrr rrr;
  const std::string msg = input_error_of([&] { KdlChain(rrr.description(), JointCoordinates::absolute); });
  EXPECT_NE(msg.find("robot.coordinates: absolute: needs a planar chain"), std::string::npos) << msg;
  EXPECT_NE(msg.find("joint 'shoulder'"), std::string::npos) << msg;
  EXPECT_NE(input_error_of([&] { KdlChain(rrr.description()).with_coordinates(JointCoordinates::absolute); }).find("planar"),
            std::string::npos);
}

// ---------------------------------------------------------------------------
// P2 on a random 6-joint chain
// ---------------------------------------------------------------------------

// Six revolute joints with random origins, orientations and axes, random
// masses, centres of mass and inertia tensors (R diag(b + c, a + c, a + b) R'
// with a, b, c >= 0: the second moments of some mass distribution, so the
// triangle inequalities hold).
ChainDescription random_chain(std::mt19937_64& rng, int n) {
  std::uniform_real_distribution<double> u(-1.0, 1.0), pos(0.05, 1.0);
  auto rpy = [&] { return Eigen::Vector3d(std::numbers::pi * u(rng), std::numbers::pi * u(rng), std::numbers::pi * u(rng)); };
  ChainDescription d;
  d.base_link = "base";
  for (int i = 0; i < n; ++i) {
    ChainJoint j;
    const std::string k = std::to_string(i + 1);
    j.name = 'j' + k;
    j.origin_xyz_m = 0.3 * Eigen::Vector3d(u(rng), u(rng), u(rng));
    j.origin_rpy_rad = rpy();
    j.axis = Eigen::Vector3d(u(rng), u(rng), u(rng));
    j.limits = ChainJointLimits{-3.0, 3.0, 2.0, 100.0};
    j.child.name = 'l' + k;
    j.child.mass_kg = 0.5 + 2.5 * pos(rng);
    j.child.com_xyz_m = 0.2 * Eigen::Vector3d(u(rng), u(rng), u(rng));
    j.child.com_rpy_rad = rpy();
    const double a = 0.02 * pos(rng), b = 0.02 * pos(rng), c = 0.02 * pos(rng);
    const Eigen::Vector3d rv = rpy();
    const Eigen::Matrix3d r = (Eigen::AngleAxisd(rv.z(), Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(rv.y(), Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(rv.x(), Eigen::Vector3d::UnitX()))
                                  .toRotationMatrix();
    const Eigen::Matrix3d t = r * Eigen::Vector3d(b + c, a + c, a + b).asDiagonal() * r.transpose();
    j.child.ixx = t(0, 0), j.child.ixy = t(0, 1), j.child.ixz = t(0, 2), j.child.iyy = t(1, 1), j.child.iyz = t(1, 2), j.child.izz = t(2, 2);
    d.joints.push_back(j);
  }
  d.tool_offset_m = 0.2 * Eigen::Vector3d(u(rng), u(rng), u(rng));
  return d;
}

TEST(KdlChainTest, PolarizedCoriolisSatisfiesP2OnARandomSixJointChain) {
  std::mt19937_64 rng(property_seed() + 22);
  const KdlChain k(random_chain(rng, 6));
  ASSERT_EQ(k.dof(), 6);
  double worst = 0.0, naive_best = std::numeric_limits<double>::infinity(), consistency = 0.0;
  for (int it = 0; it < property_count(200); ++it) {
    const Vec q = random_vec(rng, 6, -3.0, 3.0), dq = random_vec(rng, 6, -2.0, 2.0), x = random_vec(rng, 6, -2.0, 2.0);
    Mat mp, mm;
    k.mass_matrix(q + kH * dq, mp);
    k.mass_matrix(q - kH * dq, mm);
    const Mat mdot = (mp - mm) / (2.0 * kH);
    Vec cx, naive, cdq, c;
    k.coriolis_times(q, dq, x, cx);
    k.coriolis_vector(q, x, naive);  // C(q, x) x: the common misuse for C(q, dq) x
    const double scale = max_abs(mdot) * x.squaredNorm();
    worst = std::max(worst, std::abs(x.dot(mdot * x) - 2.0 * x.dot(cx)) / scale);
    naive_best = std::min(naive_best, std::abs(x.dot(mdot * x) - 2.0 * x.dot(naive)) / scale);
    // C(q, dq) dq = c(q, dq).
    k.coriolis_times(q, dq, dq, cdq);
    k.coriolis_vector(q, dq, c);
    consistency = std::max(consistency, max_abs(cdq - c) / std::max(1.0, max_abs(c)));
  }
  std::printf("[ max |diff| ] P2 relative %.3g; naive c(q, x) relative, smallest %.3g; C(q,dq)dq - c(q,dq) %.3g\n", worst,
              naive_best, consistency);
  EXPECT_LE(worst, 1e-8);
  EXPECT_LE(consistency, kExact);
  EXPECT_GT(naive_best, 1e-6) << "c(q, x) passed P2 somewhere: the check would not see the misuse";
}

// ---------------------------------------------------------------------------
// The chain's own recursions against KDL's solvers
// ---------------------------------------------------------------------------

// M, c, G, h, the tool point, J and Jdot dq come from KdlChain's own
// kinematics pass, Newton-Euler and composite-rigid-body recursions; KDL's
// solvers (kdl_terms) are their yardstick: within 1e-12 relative to each
// quantity's size (at least 1), on the UR5e and the Panda (data/robots), the
// paper arm (absolute and relative, mass-scaled), and random chains of 1 to 8
// joints with prismatic joints, fixed joints (a massive one among them), a
// massless link and a fixed joint before the first moving one.
ChainDescription mixed_chain(std::mt19937_64& rng, int n) {
  ChainDescription d = random_chain(rng, n);
  std::uniform_int_distribution<int> pick(0, 3);
  for (ChainJoint& j : d.joints)
    if (pick(rng) == 0) j.type = ChainJointType::prismatic;
  if (n >= 3) d.joints[1].child.mass_kg = 0.0, d.joints[1].child.ixx = d.joints[1].child.iyy = d.joints[1].child.izz = 0.0,
              d.joints[1].child.ixy = d.joints[1].child.ixz = d.joints[1].child.iyz = 0.0;
  ChainJoint fixed = d.joints.back();
  fixed.name = "fixed_mid";
  fixed.child.name = "fixed_mid_link";
  fixed.type = ChainJointType::fixed;
  d.joints.insert(d.joints.begin() + n / 2, fixed);  // a massive link rigidly on a moving one
  ChainJoint before = fixed;
  before.name = "fixed_base";
  before.child.name = "fixed_base_link";
  d.joints.insert(d.joints.begin(), before);  // moves with the base: its mass never counts
  d.gravity_m_per_s2 = {0.3, -2.0, -9.81};
  return d;
}

TEST(KdlChainTest, OwnRecursionsAgreeWithKdlsSolversTo1e12) {
  std::mt19937_64 rng(property_seed() + 25);
  std::vector<std::pair<std::string, KdlChain>> chains;
  auto arm = [](const char* file, const char* base) {
    UrdfChainOptions o;
    o.base_link = base;
    o.tip_link = "flange";
    return KdlChain(load_urdf_file(std::string(SWITCHTUNE_SOURCE_DIR) + "/data/robots/" + file, o));
  };
  chains.emplace_back("UR5e", arm("ur5e.urdf", "base"));
  chains.emplace_back("Panda", arm("panda.urdf", "panda_link0"));
  chains.emplace_back("paper (absolute, x1.3)", paper_urdf_chain().scaled(1.3));
  chains.emplace_back("paper (relative)", paper_urdf_chain(JointCoordinates::relative));
  for (int n = 1; n <= kMaxJoints; ++n) chains.emplace_back("random " + std::to_string(n), KdlChain(mixed_chain(rng, n)));
  double worst = 0.0;
  for (const auto& [name, k] : chains) {
    MaxDiff md;
    const int n = k.dof();
    for (int it = 0; it < property_count(100); ++it) {
      const Vec q = random_vec(rng, n, -3.0, 3.0), dq = random_vec(rng, n, -3.0, 3.0);
      KdlTerms own, ref, ref0;
      k.terms(q, dq, own);
      k.kdl_terms(q, dq, ref);
      k.kdl_terms(q, Vec::Zero(n), ref0);  // h at dq = 0 is G
      auto rel = [](const auto& a, const auto& b) { return max_abs(a - b) / std::max(1.0, max_abs(b)); };
      md.add("M", rel(own.M, ref.M));
      md.add("h", rel(own.h, ref.h));
      md.add("J", rel(own.J, ref.J));
      md.add("Jdq", rel(own.jdq, ref.jdq));
      md.add("p", rel(own.p, ref.p));
      Vec g, c, h;
      k.gravity(q, g);
      k.coriolis_vector(q, dq, c);
      k.bias(q, dq, h);
      md.add("G", rel(g, ref0.h));
      md.add("c", rel(c, Vec(ref.h - ref0.h)));
      md.add("bias", rel(h, ref.h));
    }
    md.print(("own recursions vs KDL, " + name + ":").c_str());
    for (const auto& [what, v] : md.d) {
      EXPECT_LE(v, kExact) << name << ": " << what;
      worst = std::max(worst, v);
    }
  }
  std::printf("[ own vs KDL ] worst relative difference %.3g\n", worst);
}

// ---------------------------------------------------------------------------
// No heap allocation on the hot path
// ---------------------------------------------------------------------------

TEST(KdlChainTest, NoHeapAllocationAfterWarmUp) {
  std::mt19937_64 rng(property_seed() + 23);
  const KdlChain paper = paper_urdf_chain();
  const KdlChain six(random_chain(rng, 6));
  const KdlChain six_scaled = six.scaled(1.2);
  std::vector<Vec> qs, dqs;
  for (int i = 0; i < 16; ++i) {
    qs.push_back(random_vec(rng, 6, -3.0, 3.0));
    dqs.push_back(random_vec(rng, 6, -2.0, 2.0));
  }
  KdlTerms t;
  Vec out;
  Mat M;
  Eigen::Vector3d p;
  Jac6 J6;
  Vec6 a6;
  Eigen::Isometry3d pose;
  double sink = 0.0;
  auto run = [&](int calls) {
    for (int i = 0; i < calls; ++i) {
      const Vec& q = qs[i % qs.size()];
      const Vec& dq = dqs[i % dqs.size()];
      six.terms(q, dq, t);
      six.coriolis_times(q, dq, dqs[(i + 1) % dqs.size()], out);
      six_scaled.bias(q, dq, out);
      six.gravity(q, out);
      six.mass_matrix(q, M);
      six.jacobian6(q, J6);
      six.jdot_qdot6(q, dq, a6);
      six.pose(q, pose);
      sink += six.potential_energy(q) + six.kinetic_energy(q, dq);
      paper.terms(q.head(2), dq.head(2), t);
      paper.coriolis_times(q.head(2), dq.head(2), dq.tail(2), out);
      paper.tool_point(q.head(2), p);
      sink += t.h[0] + out[0] + p.x();
    }
  };
  run(2);  // warm-up: the thread's solver bundles are built here
  t_allocations = 0;
  t_counting = true;
  run(1000);
  t_counting = false;
  EXPECT_EQ(t_allocations, 0) << "heap allocations in 1000 rounds of KdlChain calls";
  EXPECT_TRUE(std::isfinite(sink));
  // The counter works: building a chain allocates.
  t_allocations = 0;
  t_counting = true;
  { const KdlChain again(random_chain(rng, 3)); }
  t_counting = false;
  EXPECT_GT(t_allocations, 0);
}

// ---------------------------------------------------------------------------
// Threads
// ---------------------------------------------------------------------------

TEST(KdlChainTest, TwoThreadsGiveTheResultsOfOne) {
  std::mt19937_64 rng(property_seed() + 24);
  const KdlChain k(random_chain(rng, 6));
  const int count = 3000;
  std::vector<Vec> qs[2], dqs[2];
  for (int t = 0; t < 2; ++t)
    for (int i = 0; i < count; ++i) {
      qs[t].push_back(random_vec(rng, 6, -3.0, 3.0));
      dqs[t].push_back(random_vec(rng, 6, -2.0, 2.0));
    }
  auto evaluate = [&](int t, std::vector<KdlTerms>& out, std::vector<Vec>& cw) {
    out.resize(count);
    cw.resize(count);
    for (int i = 0; i < count; ++i) {
      k.terms(qs[t][i], dqs[t][i], out[i]);
      k.coriolis_times(qs[t][i], dqs[t][i], qs[t][(i + 1) % count], cw[i]);
    }
  };
  std::vector<KdlTerms> one[2], two[2];
  std::vector<Vec> one_c[2], two_c[2];
  evaluate(0, one[0], one_c[0]);
  evaluate(1, one[1], one_c[1]);
  // Both threads start together and run the whole list several times, so
  // that they overlap even on a loaded machine.
  std::atomic<int> ready{0};
  int differ = 0;
  auto on_thread = [&](int t) {
    ready.fetch_add(1);
    while (ready.load() < 2) {
    }
    evaluate(t, two[t], two_c[t]);
  };
  for (int round = 0; round < 4; ++round) {
    ready = 0;
    std::thread a(on_thread, 0);
    std::thread b(on_thread, 1);
    a.join();
    b.join();
    for (int t = 0; t < 2; ++t)
      for (int i = 0; i < count; ++i)
        differ += !(one[t][i].M == two[t][i].M && one[t][i].h == two[t][i].h && one[t][i].J == two[t][i].J &&
                    one[t][i].jdq == two[t][i].jdq && one[t][i].p == two[t][i].p && one_c[t][i] == two_c[t][i]);
  }
  EXPECT_EQ(differ, 0) << "states whose results on two threads differ from one thread's";
}

// ---------------------------------------------------------------------------
// Scaling, limits, checks
// ---------------------------------------------------------------------------

TEST(KdlChainTest, MassScaledCopyScalesMcAndGExactly) {
  std::mt19937_64 rng(property_seed() + 25);
  const KdlChain k(random_chain(rng, 4));
  const KdlChain s = k.scaled(1.5);
  EXPECT_EQ(s.mass_scale(), 1.5);
  EXPECT_EQ(s.scaled(2.0).mass_scale(), 3.0);
  const Vec q = random_vec(rng, 4, -2.0, 2.0), dq = random_vec(rng, 4, -2.0, 2.0);
  Mat M1, M2;
  Vec a1, a2;
  k.mass_matrix(q, M1);
  s.mass_matrix(q, M2);
  EXPECT_EQ(M2, 1.5 * M1);
  k.bias(q, dq, a1);
  s.bias(q, dq, a2);
  EXPECT_EQ(a2, 1.5 * a1);
  k.gravity(q, a1);
  s.gravity(q, a2);
  EXPECT_EQ(a2, 1.5 * a1);
  Eigen::Vector3d p1, p2;
  k.tool_point(q, p1);
  s.tool_point(q, p2);
  EXPECT_EQ(p1, p2);  // kinematics unchanged
  EXPECT_NE(input_error_of([&] { (void)k.scaled(0.0); }).find("must be finite and > 0"), std::string::npos);
}

TEST(KdlChainTest, JointLimitsComeFromTheDescription) {
  const Rrr rrr;
  ChainDescription d = rrr.description();
  d.joints[1].limits = ChainJointLimits{-1.0, 2.0, 3.0, 50.0};
  d.joints[2].type = ChainJointType::continuous;
  d.joints[2].limits = ChainJointLimits{-std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(), 3.0, 50.0};
  const KdlChain k(d);
  ASSERT_TRUE(k.joint_limits().has_value());
  const JointRange& r = *k.joint_limits();
  EXPECT_EQ(r.lower[0], -std::numeric_limits<double>::infinity());
  EXPECT_EQ(r.upper[0], std::numeric_limits<double>::infinity());
  EXPECT_EQ(r.lower[1], -1.0);
  EXPECT_EQ(r.upper[1], 2.0);
  EXPECT_EQ(r.lower[2], -std::numeric_limits<double>::infinity());
  EXPECT_FALSE(KdlChain(rrr.description()).joint_limits().has_value());
}

TEST(KdlChainTest, FixedJointsAndPrismaticJointsAreEvaluated) {
  // A prismatic joint along z carrying the RRR's shoulder: M grows by the
  // carried mass in the prismatic row; a fixed joint with an offset in front
  // moves everything, masses included, and changes nothing else.
  const Rrr rrr;
  ChainDescription d = rrr.description();
  ChainJoint fixed;
  fixed.name = "mount";
  fixed.type = ChainJointType::fixed;
  fixed.origin_xyz_m = {0.1, -0.2, 0.3};
  fixed.child.name = "plate";
  fixed.child.mass_kg = 5.0;  // never moves: no effect on M
  d.joints.insert(d.joints.begin(), fixed);
  const KdlChain k(d);
  ASSERT_EQ(k.dof(), 3);
  const Vec q = switchtune_test::V3(0.3, -0.4, 0.9), dq = switchtune_test::V3(0.5, 1.0, -2.0);
  Mat M;
  Vec G, c;
  Eigen::Vector3d p;
  k.mass_matrix(q, M);
  k.gravity(q, G);
  k.coriolis_vector(q, dq, c);
  k.tool_point(q, p);
  EXPECT_LE(max_abs(M - rrr.M(q)), kExact);
  EXPECT_LE(max_abs(c - rrr.C(q, dq) * dq), kExact);
  EXPECT_LE(max_abs(G - rrr.G(q)), kExact);
  EXPECT_LE(max_abs(p - (rrr.p(q) + Eigen::Vector3d(0.1, -0.2, 0.3))), kExact);

  ChainDescription slide;
  slide.base_link = "base";
  ChainJoint pj;
  pj.name = "slide";
  pj.type = ChainJointType::prismatic;
  pj.axis = {0.0, 0.0, 2.0};  // normalised
  pj.child.name = "carriage";
  pj.child.mass_kg = 4.0;
  slide.joints = {pj};
  slide.gravity_m_per_s2 = {0.0, 0.0, -9.81};
  const KdlChain ks(slide);
  EXPECT_FALSE(ks.planar());
  Vec q1(1), g1;
  q1 << 0.25;
  Mat m1;
  ks.mass_matrix(q1, m1);
  ks.gravity(q1, g1);
  EXPECT_NEAR(m1(0, 0), 4.0, kExact);
  EXPECT_NEAR(g1[0], 4.0 * 9.81, kExact);
  EXPECT_NEAR(ks.potential_energy(q1), 4.0 * 9.81 * 0.25, kExact);
}

TEST(KdlChainTest, InvalidDescriptionsAreInputErrorsNamingJointLinkAndValue) {
  const Rrr rrr;
  struct Case {
    const char* name;
    std::function<void(ChainDescription&)> edit;
    std::vector<std::string> expect;
  };
  const std::vector<Case> cases = {
      {"zero axis", [](ChainDescription& d) { d.joints[1].axis.setZero(); }, {"model.urdf: joint 'shoulder': axis (0, 0, 0)", "nonzero"}},
      {"NaN origin", [](ChainDescription& d) { d.joints[2].origin_xyz_m.x() = std::nan(""); }, {"joint 'elbow': origin xyz (nan", "finite"}},
      {"negative mass", [](ChainDescription& d) { d.joints[0].child.mass_kg = -1.0; }, {"link 'link1': mass -1", "[0, 1000000] kg"}},
      {"NaN mass", [](ChainDescription& d) { d.joints[0].child.mass_kg = std::nan(""); }, {"link 'link1': mass nan"}},
      {"not PSD", [](ChainDescription& d) { d.joints[2].child.ixy = 1.0; }, {"link 'link3': inertia (", "ixy 1,", "not positive semidefinite"}},
      {"triangle", [](ChainDescription& d) {
         auto& l = d.joints[2].child;
         l.ixx = 1.0, l.iyy = 1.0, l.izz = 3.0, l.ixy = l.ixz = l.iyz = 0.0;
       }, {"link 'link3': inertia (ixx 1, ixy 0, ixz 0, iyy 1, iyz 0, izz 3)", "triangle inequality"}},
      {"NaN inertia", [](ChainDescription& d) { d.joints[1].child.iyz = std::nan(""); }, {"link 'link2': inertia", "iyz nan", "not finite"}},
      {"limits", [](ChainDescription& d) { d.joints[1].limits = ChainJointLimits{1.0, -1.0, 1.0, 1.0}; }, {"joint 'shoulder': limit lower 1, upper -1"}},
      {"gravity", [](ChainDescription& d) { d.gravity_m_per_s2.z() = -2e3; }, {"robot.gravity_vector_m_per_s2: (0, 0, -2000)"}},
      {"tool", [](ChainDescription& d) { d.tool_offset_m.y() = INFINITY; }, {"robot.tool_offset_m: (0.45, inf, 0)"}},
      {"no joints", [](ChainDescription& d) { d.joints.clear(); }, {"base_link 'base' has 0 moving joints: needs 1..8"}},
      {"massless", [](ChainDescription& d) {
         for (auto& j : d.joints) j.child.mass_kg = 0.0, j.child.ixx = j.child.iyy = j.child.izz = j.child.ixy = j.child.ixz = j.child.iyz = 0.0;
       }, {"model.urdf: the links' masses and inertias make the mass matrix M singular", "moves no mass"}},
  };
  for (const Case& c : cases) {
    ChainDescription d = rrr.description();
    d.source = "model.urdf";
    c.edit(d);
    const std::string msg = input_error_of([&] { KdlChain k(d); });
    for (const std::string& e : c.expect) EXPECT_NE(msg.find(e), std::string::npos) << c.name << ": " << msg;
    EXPECT_EQ(msg.rfind("model.urdf: ", 0), 0u) << c.name << ": " << msg;
  }
  // Nine moving joints.
  std::mt19937_64 rng(1);
  const std::string msg = input_error_of([&] { KdlChain k(random_chain(rng, kMaxJoints + 1)); });
  EXPECT_NE(msg.find("has 9 moving joints: needs 1..8"), std::string::npos) << msg;
}

TEST(KdlChainTest, JointVectorsOfTheWrongSizeAreProgrammingErrors) {
  const KdlChain k = paper_urdf_chain();
  Mat M;
  EXPECT_THROW(k.mass_matrix(switchtune_test::V3(0, 0, 0), M), std::invalid_argument);
}

}  // namespace
}  // namespace switchtune
