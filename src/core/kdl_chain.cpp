/// @file kdl_chain.cpp
/// KdlChain: a ChainDescription mapped to a KDL::Chain (plus one fixed "tool"
/// segment), evaluated by KDL's recursive solvers through per-thread solver
/// bundles; the absolute-coordinate map of planar chains; validation of
/// descriptions (design/general-robots.md sections 2.3-2.5 and 5).

#include "switchtune/core/kdl_chain.hpp"

#include <kdl/chain.hpp>
#include <kdl/chaindynparam.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainidsolver_recursive_newton_euler.hpp>
#include <kdl/chainjnttojacdotsolver.hpp>
#include <kdl/chainjnttojacsolver.hpp>
#include <kdl/jntarray.hpp>
#include <kdl/jntarrayvel.hpp>
#include <kdl/jntspaceinertiamatrix.hpp>

#include <Eigen/Eigenvalues>

#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include "switchtune/core/arm.hpp"  // kMaxMass_kg, kMaxLinkLength_m, kMaxGravity_m_per_s2
#include "switchtune/core/robot_model.hpp"  // coriolis_times_by_polarization

namespace switchtune {

std::string_view to_string(ChainJointType t) {
  switch (t) {
    case ChainJointType::revolute: return "revolute";
    case ChainJointType::continuous: return "continuous";
    case ChainJointType::prismatic: return "prismatic";
    case ChainJointType::fixed: return "fixed";
  }
  return "?";
}

std::string_view to_string(JointCoordinates c) { return c == JointCoordinates::absolute ? "absolute" : "relative"; }

namespace {

// Numbers in messages: 10 significant digits, enough to tell a rounded
// published tensor from one that is really off.
std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.10g", v);
  return b;
}
std::string vec3(const Eigen::Vector3d& v) {
  char b[96];
  std::snprintf(b, sizeof b, "(%.10g, %.10g, %.10g)", v.x(), v.y(), v.z());
  return b;
}
std::string quoted(const std::string& s) { return "'" + s + "'"; }
std::string with_source(const std::string& source, const std::string& msg) { return source.empty() ? msg : source + ": " + msg; }

bool fail(std::string* why, const std::string& m) {
  if (why) *why = m;
  return false;
}

// URDF rpy: fixed-axis X, then Y, then Z (R = Rz(yaw) Ry(pitch) Rx(roll)), as KDL::Rotation::RPY.
Eigen::Matrix3d rpy_matrix(const Eigen::Vector3d& rpy) {
  return (Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(rpy.x(), Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

Eigen::Matrix3d tensor_of(const ChainLink& l) {
  Eigen::Matrix3d i;
  i << l.ixx, l.ixy, l.ixz, l.ixy, l.iyy, l.iyz, l.ixz, l.iyz, l.izz;
  return i;
}

bool finite_within(const Eigen::Vector3d& v, double limit) { return v.allFinite() && v.cwiseAbs().maxCoeff() <= limit; }

}  // namespace

bool inertia_is_physical(const ChainLink& l, std::string* why) {
  const Eigen::Matrix3d i = tensor_of(l);
  const std::string what = "inertia (ixx " + num(l.ixx) + ", ixy " + num(l.ixy) + ", ixz " + num(l.ixz) + ", iyy " + num(l.iyy) +
                           ", iyz " + num(l.iyz) + ", izz " + num(l.izz) + ")";
  if (!i.allFinite()) return fail(why, what + ": not finite");
  const Eigen::Vector3d lam = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(i, Eigen::EigenvaluesOnly).eigenvalues();  // ascending
  // Published tensors are rounded to about 8 digits; a thin rod (I1 ~ 0,
  // I2 = I3) may then miss the triangle inequality by a rounding unit.
  const double tol = 1e-9 * lam.cwiseAbs().maxCoeff();
  if (lam[0] < -tol)
    return fail(why, what + ": not positive semidefinite (principal moment " + num(lam[0]) + " < 0)");
  if (lam[0] + lam[1] < lam[2] - tol)
    return fail(why, what + ": principal moments " + num(lam[0]) + ", " + num(lam[1]) + ", " + num(lam[2]) +
                         " break the triangle inequality I1 + I2 >= I3 (no rigid body has them)");
  return true;
}

int ChainDescription::dof() const {
  int n = 0;
  for (const ChainJoint& j : joints) n += j.type != ChainJointType::fixed;
  return n;
}

bool ChainDescription::IsValid(std::string* why) const {
  const int n = dof();
  if (n < 1 || n > kMaxJoints)
    return fail(why, "the chain from base_link " + quoted(base_link) + " has " + std::to_string(n) +
                         " moving joints: needs 1.." + std::to_string(kMaxJoints));
  for (const ChainJoint& j : joints) {
    const std::string jn = "joint " + quoted(j.name);
    if (!finite_within(j.origin_xyz_m, kMaxLinkLength_m))
      return fail(why, jn + ": origin xyz " + vec3(j.origin_xyz_m) + ": must be finite, each entry within " + num(kMaxLinkLength_m) + " m");
    if (!j.origin_rpy_rad.allFinite()) return fail(why, jn + ": origin rpy " + vec3(j.origin_rpy_rad) + ": must be finite");
    if (j.type != ChainJointType::fixed && !(j.axis.allFinite() && j.axis.norm() > 0.0))
      return fail(why, jn + ": axis " + vec3(j.axis) + ": must be a finite nonzero vector");
    if (j.limits && j.type != ChainJointType::fixed) {
      const ChainJointLimits& lim = *j.limits;
      if (std::isnan(lim.lower) || std::isnan(lim.upper) || !(lim.lower <= lim.upper))
        return fail(why, jn + ": limit lower " + num(lim.lower) + ", upper " + num(lim.upper) + ": needs lower <= upper");
      if (!(lim.velocity >= 0.0) || !(lim.effort >= 0.0))
        return fail(why, jn + ": limit velocity " + num(lim.velocity) + ", effort " + num(lim.effort) + ": must be >= 0");
    }
    const ChainLink& l = j.child;
    const std::string ln = "link " + quoted(l.name);
    if (!(l.mass_kg >= 0.0 && l.mass_kg <= kMaxMass_kg))
      return fail(why, ln + ": mass " + num(l.mass_kg) + ": must be in [0, " + num(kMaxMass_kg) + "] kg");
    if (!finite_within(l.com_xyz_m, kMaxLinkLength_m))
      return fail(why, ln + ": inertial origin xyz " + vec3(l.com_xyz_m) + ": must be finite, each entry within " + num(kMaxLinkLength_m) + " m");
    if (!l.com_rpy_rad.allFinite()) return fail(why, ln + ": inertial origin rpy " + vec3(l.com_rpy_rad) + ": must be finite");
    std::string w;
    if (!inertia_is_physical(l, &w)) return fail(why, ln + ": " + w);
  }
  if (!finite_within(tool_offset_m, kMaxLinkLength_m))
    return fail(why, "robot.tool_offset_m: " + vec3(tool_offset_m) + ": must be finite, each entry within " + num(kMaxLinkLength_m) + " m");
  if (!finite_within(gravity_m_per_s2, kMaxGravity_m_per_s2))
    return fail(why, "robot.gravity_vector_m_per_s2: " + vec3(gravity_m_per_s2) + ": each entry must be in [-" +
                         num(kMaxGravity_m_per_s2) + ", " + num(kMaxGravity_m_per_s2) + "] m/s^2");
  return true;
}

// ---------------------------------------------------------------------------
// Shared, immutable data
// ---------------------------------------------------------------------------

struct KdlChainData {
  // A process-wide serial number: the solver bundles are looked up by it, not
  // by this object's address, which a later chain may reuse after this one is gone.
  std::uint64_t id = 0;
  ChainDescription description;
  int n = 0;
  // The chain as built; never evaluated itself, only copied into the solver
  // bundles (KDL's Joint::pose writes a cache, see Bundle).
  KDL::Chain chain;
  KDL::Vector gravity;
  std::optional<JointRange> limits;
  bool planar = false;
  Eigen::Vector3d planar_axis = Eigen::Vector3d::Zero();
  std::string not_planar_why;  // why planar is false
  double reach_m = 0.0;        // sum of the distances between consecutive joint origins and the tool point at q = 0
  // Per segment of `chain` (the joints' links, then the massless tool): the
  // link's mass, centre of mass and inertia about it in the link frame's axes
  // (the numbers inertia_of gives KDL), for the chain's own recursions.
  struct LinkInertia {
    double m = 0.0;
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    Eigen::Matrix3d ic = Eigen::Matrix3d::Zero();
  };
  std::vector<LinkInertia> links;
  Eigen::Vector3d gravity_e = Eigen::Vector3d::Zero();
};

namespace {

std::atomic<std::uint64_t> next_chain_id{1};

KDL::Vector kdl(const Eigen::Vector3d& v) { return KDL::Vector(v.x(), v.y(), v.z()); }
Eigen::Vector3d eig(const KDL::Vector& v) { return Eigen::Vector3d(v.x(), v.y(), v.z()); }

KDL::Frame frame_of(const Eigen::Vector3d& xyz, const Eigen::Vector3d& rpy) {
  return KDL::Frame(KDL::Rotation::RPY(rpy.x(), rpy.y(), rpy.z()), kdl(xyz));
}

// The link's inertia as KDL wants it: about the centre of mass, but in the
// link frame's axes (URDF gives it in the inertial frame, rotated by its rpy).
KDL::RigidBodyInertia inertia_of(const ChainLink& l) {
  const Eigen::Matrix3d r = rpy_matrix(l.com_rpy_rad);
  const Eigen::Matrix3d ic = r * tensor_of(l) * r.transpose();
  return KDL::RigidBodyInertia(l.mass_kg, kdl(l.com_xyz_m),
                               KDL::RotationalInertia(ic(0, 0), ic(1, 1), ic(2, 2), ic(0, 1), ic(0, 2), ic(1, 2)));
}

// Segment i = joint i and the link it moves, as kdl_parser maps a URDF joint:
// the KDL joint's origin and axis in the parent frame, the segment's tip frame
// the joint frame at q = 0 (so the link's inertia is in the link frame).
KDL::Segment segment_of(const ChainJoint& j) {
  const KDL::Frame f = frame_of(j.origin_xyz_m, j.origin_rpy_rad);
  const KDL::Vector axis = f.M * kdl(j.axis.normalized());
  KDL::Joint joint(j.name, KDL::Joint::Fixed);
  switch (j.type) {
    case ChainJointType::revolute:
    case ChainJointType::continuous: joint = KDL::Joint(j.name, f.p, axis, KDL::Joint::RotAxis); break;
    case ChainJointType::prismatic: joint = KDL::Joint(j.name, f.p, axis, KDL::Joint::TransAxis); break;
    case ChainJointType::fixed: break;
  }
  return KDL::Segment(j.child.name, joint, f, inertia_of(j.child));
}

// Planar: every moving joint revolute, all axes parallel with one sense, and
// joint origins and tool point in one plane normal to them, at q = 0 (then at
// every q: rotations about that axis keep it and the plane). One sense because
// the absolute angles are the sums of the relative ones only then.
void find_planarity(KdlChainData& d, KDL::Chain chain /* a copy: pose() writes Joint's cache */) {
  KDL::Frame acc = KDL::Frame::Identity();
  std::vector<Eigen::Vector3d> points;  // moving joints' origins, then the tool point
  std::vector<std::string> names;
  Eigen::Vector3d axis0 = Eigen::Vector3d::Zero();
  std::string first;
  auto not_planar = [&](const std::string& why) {
    d.planar = false;
    d.planar_axis.setZero();
    d.not_planar_why = why;
  };
  for (unsigned i = 0; i < chain.getNrOfSegments(); ++i) {
    const KDL::Segment& s = chain.getSegment(i);
    const KDL::Joint& j = s.getJoint();
    if (j.getType() != KDL::Joint::Fixed) {
      if (j.getType() != KDL::Joint::RotAxis) return not_planar("joint " + quoted(j.getName()) + " is prismatic");
      const Eigen::Vector3d a = eig(acc.M * j.JointAxis()).normalized();
      points.push_back(eig(acc * j.JointOrigin()));
      names.push_back("joint " + quoted(j.getName()) + "'s origin");
      if (first.empty()) {
        axis0 = a;
        first = j.getName();
      } else if (a.cross(axis0).norm() > 1e-12 || a.dot(axis0) < 0.0) {
        return not_planar("joint " + quoted(j.getName()) + "'s axis " + vec3(a) + " in the base frame is not joint " +
                          quoted(first) + "'s " + vec3(axis0));
      }
    }
    acc = acc * s.pose(0.0);
  }
  points.push_back(eig(acc.p));
  names.push_back("the tool point");
  double reach = 1.0;
  for (const auto& p : points) reach = std::max(reach, (p - points.front()).norm());
  for (std::size_t k = 1; k < points.size(); ++k) {
    const double off = axis0.dot(points[k] - points.front());
    if (std::abs(off) > 1e-12 * reach)
      return not_planar(names[k] + " lies " + num(off) + " m off the plane of joint " + quoted(first) + " normal to its axis");
  }
  d.planar = true;
  d.planar_axis = axis0;
}

// An upper bound of the tool point's distance from the first moving joint:
// the polygon through the moving joints' origins and the tool point at q = 0
// (rotations keep its sides' lengths), plus each prismatic joint's travel.
double chain_reach(const ChainDescription& desc, KDL::Chain chain /* a copy, as find_planarity */) {
  KDL::Frame acc = KDL::Frame::Identity();
  std::vector<Eigen::Vector3d> points;
  for (unsigned i = 0; i < chain.getNrOfSegments(); ++i) {
    const KDL::Segment& s = chain.getSegment(i);
    if (s.getJoint().getType() != KDL::Joint::Fixed) points.push_back(eig(acc * s.getJoint().JointOrigin()));
    acc = acc * s.pose(0.0);
  }
  points.push_back(eig(acc.p));
  double reach = 0.0;
  for (std::size_t k = 1; k < points.size(); ++k) reach += (points[k] - points[k - 1]).norm();
  for (const ChainJoint& j : desc.joints)
    if (j.type == ChainJointType::prismatic && j.limits)
      reach += std::max(std::abs(j.limits->lower), std::abs(j.limits->upper));
  return reach;
}

void check(int rc, const KDL::SolverI& solver, const char* what) {
  // E_NOERROR is 0; anything else (E_SIZE_MISMATCH, E_NOT_UP_TO_DATE) is a
  // programming error here, never bad input: the sizes are fixed at construction.
  if (rc != KDL::SolverI::E_NOERROR)
    throw std::logic_error(std::string("KDL ") + what + " failed: " + solver.strError(rc));
}

// ---------------------------------------------------------------------------
// Per-thread solver bundles
// ---------------------------------------------------------------------------

// A rigid body's spatial inertia about the base origin, in base axes: mass m,
// first moment h = m c (c the centre of mass) and the rotational inertia about
// the origin Ib = Ic + m (|c|^2 1 - c c'). Additive over bodies.
struct SpatialInertia {
  double m = 0.0;
  Eigen::Vector3d h = Eigen::Vector3d::Zero();
  Eigen::Matrix3d ib = Eigen::Matrix3d::Zero();
  SpatialInertia& operator+=(const SpatialInertia& o) {
    m += o.m;
    h += o.h;
    ib += o.ib;
    return *this;
  }
  // Momentum of spatial velocity (w, v) (Plucker, at the base origin): angular n, linear l.
  void times(const Eigen::Vector3d& w, const Eigen::Vector3d& v, Eigen::Vector3d& n, Eigen::Vector3d& l) const {
    n = ib * w + h.cross(v);
    l = m * v + w.cross(h);
  }
};

// KDL's solvers keep a `const Chain&` and work in member buffers (non-const
// methods), and KDL's Joint::pose (RotAxis) caches its last angle and
// rotation in `mutable` members (joint.hpp, v1.5.1): even a const KDL::Chain
// is not safe to evaluate from two threads. So each thread gets its own copy
// of the chain, with the solvers bound to it and every buffer preallocated;
// the bundle sits behind a unique_ptr, so the chain keeps its address.
struct Bundle {
  explicit Bundle(const KdlChainData& d)
      : id(d.id),
        chain(d.chain),
        dyn(chain, d.gravity),
        rne(chain, d.gravity),
        fk(chain),
        jac(chain),
        jacdot(chain),
        qv(static_cast<unsigned>(d.n)),
        zero(static_cast<unsigned>(d.n)),
        out(static_cast<unsigned>(d.n)),
        J(static_cast<unsigned>(d.n)),
        M(static_cast<unsigned>(d.n)),
        fext(chain.getNrOfSegments(), KDL::Wrench::Zero()) {
    SetToZero(zero);
  }
  std::uint64_t id;
  KDL::Chain chain;  // first: the solvers below refer to it
  KDL::ChainDynParam dyn;         // JntToMass, JntToCoriolis (RNE, g = 0, ddq = 0), JntToGravity
  KDL::ChainIdSolver_RNE rne;     // with gravity: c + G in one pass
  KDL::ChainFkSolverPos_recursive fk;
  KDL::ChainJntToJacSolver jac;
  KDL::ChainJntToJacDotSolver jacdot;  // HYBRID (base axes, tool point) by default
  KDL::JntArrayVel qv;  // qv.q: the relative joint positions of every call; qv.qdot the velocities
  KDL::JntArray zero, out;
  KDL::Jacobian J;
  KDL::JntSpaceInertiaMatrix M;
  KDL::Wrenches fext;
  KDL::Frame F;
  KDL::Twist tw;
  // The chain's own recursions (own_kinematics, own_rne, own_crba): the
  // state of the last kinematics pass, kept while q (relative) is unchanged.
  bool kin_valid = false;
  std::array<double, kMaxJoints> kin_q{};
  std::array<Eigen::Vector3d, kMaxJoints> sw, sv;  // joint motion axes (spatial, at the base origin)
  std::array<SpatialInertia, kMaxJoints> body;    // each moving body with its fixed followers
  Eigen::Vector3d tool_p = Eigen::Vector3d::Zero();
  std::array<Eigen::Vector3d, kMaxJoints> fn, fl;  // RNE's body forces
};

// A few chains per thread (the plant, a controller's model of another robot,
// a test's): found by id, the oldest replaced. Built on a thread's first call
// with a chain (allocates), then reused (does not).
constexpr std::size_t kBundleSlots = 4;
Bundle& bundle_for(const KdlChainData& d) {
  thread_local std::array<std::unique_ptr<Bundle>, kBundleSlots> slots;
  thread_local std::size_t next = 0;
  for (auto& b : slots)
    if (b && b->id == d.id) return *b;
  std::unique_ptr<Bundle>& s = slots[next];
  next = (next + 1) % kBundleSlots;
  s = std::make_unique<Bundle>(d);
  return *s;
}

}  // namespace

// ---------------------------------------------------------------------------
// KdlChain
// ---------------------------------------------------------------------------

namespace {

std::shared_ptr<const KdlChainData> make_data(const ChainDescription& desc) {
  std::string why;
  if (!desc.IsValid(&why)) throw InputError(with_source(desc.source, why));
  auto d = std::make_shared<KdlChainData>();
  d->id = next_chain_id.fetch_add(1);
  d->description = desc;
  d->n = desc.dof();
  for (const ChainJoint& j : desc.joints) d->chain.addSegment(segment_of(j));
  d->chain.addSegment(KDL::Segment("tool", KDL::Joint("tool", KDL::Joint::Fixed), KDL::Frame(kdl(desc.tool_offset_m))));
  d->gravity = kdl(desc.gravity_m_per_s2);

  bool any_limit = false;
  JointRange r{Vec::Constant(d->n, -std::numeric_limits<double>::infinity()),
               Vec::Constant(d->n, std::numeric_limits<double>::infinity())};
  int k = 0;
  for (const ChainJoint& j : desc.joints) {
    if (j.type == ChainJointType::fixed) continue;
    if (j.limits && j.type != ChainJointType::continuous) {
      r.lower[k] = j.limits->lower;
      r.upper[k] = j.limits->upper;
      any_limit = true;
    }
    ++k;
  }
  if (any_limit) d->limits = r;
  for (const ChainJoint& j : desc.joints) {
    const Eigen::Matrix3d r = rpy_matrix(j.child.com_rpy_rad);
    d->links.push_back({j.child.mass_kg, j.child.com_xyz_m, r * tensor_of(j.child) * r.transpose()});
  }
  d->links.push_back({});  // the tool segment
  d->gravity_e = desc.gravity_m_per_s2;
  find_planarity(*d, d->chain);
  d->reach_m = chain_reach(desc, d->chain);

  // M positive definite at a generic configuration (all joints at different
  // values), as ArmParameters::IsValid: else some joint moves no mass.
  KDL::Chain c = d->chain;
  KDL::ChainDynParam dyn(c, d->gravity);
  KDL::JntArray q(static_cast<unsigned>(d->n));
  for (int i = 0; i < d->n; ++i) q(i) = 0.3 + 0.7 * i;
  KDL::JntSpaceInertiaMatrix m(static_cast<unsigned>(d->n));
  check(dyn.JntToMass(q, m), dyn, "ChainDynParam::JntToMass");
  const double lmin = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(m.data, Eigen::EigenvaluesOnly).eigenvalues().minCoeff();
  if (!(lmin > 1e-9 * m.data.cwiseAbs().maxCoeff())) {
    std::string which;
    k = 0;
    for (const ChainJoint& j : desc.joints) {
      if (j.type == ChainJointType::fixed) continue;
      if (!(m.data(k, k) > 1e-9 * m.data.cwiseAbs().maxCoeff())) which = " (joint " + quoted(j.name) + " moves no mass)";
      ++k;
    }
    throw InputError(with_source(desc.source, "the links' masses and inertias make the mass matrix M singular" + which));
  }
  return d;
}

}  // namespace

KdlChain::KdlChain(const ChainDescription& d, JointCoordinates c) : KdlChain(make_data(d), JointCoordinates::relative, 1.0) {
  if (c == JointCoordinates::absolute) *this = with_coordinates(c);
}

KdlChain::KdlChain(std::shared_ptr<const KdlChainData> d, JointCoordinates c, double mass_scale)
    : d_(std::move(d)), coordinates_(c), mass_scale_(mass_scale) {}

int KdlChain::dof() const { return d_->n; }
const ChainDescription& KdlChain::description() const { return d_->description; }
bool KdlChain::planar() const { return d_->planar; }
const Eigen::Vector3d& KdlChain::planar_axis() const { return d_->planar_axis; }
const std::optional<JointRange>& KdlChain::joint_limits() const { return d_->limits; }
double KdlChain::reach_m() const { return d_->reach_m; }
bool KdlChain::same_chain(const KdlChain& o) const { return d_ == o.d_ && coordinates_ == o.coordinates_; }

KdlChain KdlChain::scaled(double mass_scale) const {
  if (!(std::isfinite(mass_scale) && mass_scale > 0.0))
    throw InputError("controller.model_mass_scale: " + num(mass_scale) + ": must be finite and > 0");
  return KdlChain(d_, coordinates_, mass_scale_ * mass_scale);
}

KdlChain KdlChain::with_coordinates(JointCoordinates c) const {
  if (c == JointCoordinates::absolute && !d_->planar)
    throw InputError(with_source(d_->description.source,
                                 "robot.coordinates: absolute: needs a planar chain (all joints revolute about parallel axes); here " +
                                     d_->not_planar_why));
  return KdlChain(d_, c, mass_scale_);
}

namespace {

// The caller's coordinates -> KDL's relative ones: x_rel = D x (D = T^-1: differences).
void to_relative(const Vec& x, int n, JointCoordinates c, KDL::JntArray& out) {
  if (x.size() != n) throw std::invalid_argument("KdlChain: a joint vector of size " + std::to_string(x.size()) + " for " + std::to_string(n) + " joints");
  out(0) = x[0];
  for (int i = 1; i < n; ++i) out(i) = c == JointCoordinates::absolute ? x[i] - x[i - 1] : x[i];
}

// A joint-space force from KDL's relative coordinates to the caller's, times
// the mass scale: y = s D' f ((D' f)_i = f_i - f_{i+1}).
void from_relative(const KDL::JntArray& f, int n, JointCoordinates c, double s, Vec& y) {
  y.resize(n);
  for (int i = 0; i < n; ++i) y[i] = (c == JointCoordinates::absolute && i + 1 < n) ? f(i) - f(i + 1) : f(i);
  y *= s;
}

// M in the caller's coordinates: s D' M D (columns, then rows, each minus its successor).
void mass_from_relative(const Eigen::MatrixXd& m_rel, int n, JointCoordinates c, double s, Mat& M) {
  M = m_rel;
  if (c == JointCoordinates::absolute) {
    for (int j = 0; j + 1 < n; ++j) M.col(j) -= M.col(j + 1);
    for (int i = 0; i + 1 < n; ++i) M.row(i) -= M.row(i + 1);
  }
  M *= s;
}

// Columns of a Jacobian: J D (column j minus column j + 1, in increasing j so
// that column j + 1 is still the original).
template <class J>
void columns_from_relative(J& jac, int n, JointCoordinates c) {
  if (c != JointCoordinates::absolute) return;
  for (int j = 0; j + 1 < n; ++j) jac.col(j) -= jac.col(j + 1);
}

}  // namespace


// ---------------------------------------------------------------------------
// The chain's own recursions (issue 19, Speed): KDL's solvers each redo the
// forward kinematics (a sine, a cosine and a frame product per segment) and
// the tool point's Jdot dq costs KDL O(n^2) twists. Here one kinematics pass
// (the segment poses as KDL's FK takes them) leaves every joint's motion axis
// and every moving body's spatial inertia in base coordinates, kept in the
// thread's bundle while q stays the same; recursive Newton-Euler, the
// composite-rigid-body M and the tool point's J and Jdot dq work on it
// (Featherstone, Rigid Body Dynamics Algorithms, chapters 5-6, in base
// coordinates: no transforms between link frames). KDL's solvers remain the
// yardstick (kdl_terms; tests/test_kdl_chain.cpp, to 1e-12).
// ---------------------------------------------------------------------------

namespace {

// Joint axes, body inertias and the tool point at the relative q in b.qv.q.
void own_kinematics(const KdlChainData& d, Bundle& b) {
  const int n = d.n;
  bool same = b.kin_valid;
  for (int i = 0; i < n && same; ++i) same = b.kin_q[i] == b.qv.q(i);
  if (same) return;
  KDL::Frame f = KDL::Frame::Identity();
  int j = -1;  // the moving body the segment belongs to (-1: the base)
  for (unsigned i = 0; i < b.chain.getNrOfSegments(); ++i) {
    const KDL::Segment& s = b.chain.getSegment(i);
    const KDL::Joint& jt = s.getJoint();
    if (jt.getType() != KDL::Joint::Fixed) {
      ++j;
      const Eigen::Vector3d z = eig(f.M * jt.JointAxis());
      const bool prismatic = jt.getType() >= KDL::Joint::TransAxis;  // TransAxis, TransX, TransY, TransZ
      if (prismatic) {
        b.sw[j].setZero();
        b.sv[j] = z;
      } else {
        b.sw[j] = z;
        b.sv[j] = eig(f * jt.JointOrigin()).cross(z);
      }
      b.body[j] = SpatialInertia{};
      f = f * s.pose(b.qv.q(j));
    } else {
      f = f * s.pose(0.0);
    }
    const KdlChainData::LinkInertia& li = d.links[i];
    if (j < 0 || (li.m == 0.0 && li.ic.isZero(0.0))) continue;
    Eigen::Matrix3d r;
    for (int a = 0; a < 3; ++a)
      for (int c = 0; c < 3; ++c) r(a, c) = f.M(a, c);
    const Eigen::Vector3d c = r * li.c + eig(f.p);
    SpatialInertia si;
    si.m = li.m;
    si.h = li.m * c;
    si.ib = r * li.ic * r.transpose() + li.m * (c.squaredNorm() * Eigen::Matrix3d::Identity() - c * c.transpose());
    b.body[j] += si;
  }
  b.tool_p = eig(f.p);
  for (int i = 0; i < n; ++i) b.kin_q[i] = b.qv.q(i);
  b.kin_valid = true;
}

// Recursive Newton-Euler at the kinematics of own_kinematics, joint speeds v
// (relative), ddq = 0: tau = c(q, v) (+ G(q) with gravity) into `tau`; and the
// last body's spatial velocity (w, vo) and acceleration (aw, av) without gravity.
void own_rne(const KdlChainData& d, Bundle& b, const KDL::JntArray& v, bool with_gravity, KDL::JntArray& tau,
             Eigen::Vector3d* w_out = nullptr, Eigen::Vector3d* vo_out = nullptr, Eigen::Vector3d* aw_out = nullptr,
             Eigen::Vector3d* av_out = nullptr) {
  const int n = d.n;
  Eigen::Vector3d w = Eigen::Vector3d::Zero(), vo = Eigen::Vector3d::Zero();
  Eigen::Vector3d aw = Eigen::Vector3d::Zero(), av = Eigen::Vector3d::Zero();
  const Eigen::Vector3d g = with_gravity ? d.gravity_e : Eigen::Vector3d::Zero();
  for (int j = 0; j < n; ++j) {
    const Eigen::Vector3d jw = b.sw[j] * v(j), jv = b.sv[j] * v(j);
    w += jw;
    vo += jv;
    // a_j = a_{j-1} + v_j x S_j v_j (motion cross product; ddq = 0).
    aw += w.cross(jw);
    av += w.cross(jv) + vo.cross(jw);
    // f_j = I_j (a_j - [0; g]) + v_j x* (I_j v_j) (force cross product).
    Eigen::Vector3d in, il, an, al;
    b.body[j].times(w, vo, in, il);
    b.body[j].times(aw, av - g, an, al);
    b.fn[j] = an + w.cross(in) + vo.cross(il);
    b.fl[j] = al + w.cross(il);
  }
  Eigen::Vector3d fn = Eigen::Vector3d::Zero(), fl = Eigen::Vector3d::Zero();
  for (int j = n - 1; j >= 0; --j) {
    fn += b.fn[j];
    fl += b.fl[j];
    tau(j) = b.sw[j].dot(fn) + b.sv[j].dot(fl);
  }
  if (w_out) *w_out = w;
  if (vo_out) *vo_out = vo;
  if (aw_out) *aw_out = aw;
  if (av_out) *av_out = av;
}

// Composite-rigid-body M (relative coordinates) at the kinematics of own_kinematics.
void own_crba(const KdlChainData& d, Bundle& b, Eigen::MatrixXd& m) {
  const int n = d.n;
  SpatialInertia ic;
  for (int j = n - 1; j >= 0; --j) {
    ic += b.body[j];
    Eigen::Vector3d fn, fl;
    ic.times(b.sw[j], b.sv[j], fn, fl);
    for (int i = 0; i <= j; ++i) m(i, j) = m(j, i) = b.sw[i].dot(fn) + b.sv[i].dot(fl);
  }
}

// The tool point's Jacobian (relative coordinates): column j the velocity of
// the tool point under S_j, Sv_j + Sw_j x p.
void own_tool_jacobian(const KdlChainData& d, const Bundle& b, Jac3& J) {
  J.resize(3, d.n);
  for (int j = 0; j < d.n; ++j) J.col(j) = b.sv[j] + b.sw[j].cross(b.tool_p);
}

// The tool point's acceleration at ddq = 0 (Jdot dq) from the last body's
// spatial velocity and acceleration: av + aw x p + w x pdot, pdot = vo + w x p.
Eigen::Vector3d tool_acceleration(const Eigen::Vector3d& p, const Eigen::Vector3d& w, const Eigen::Vector3d& vo,
                                  const Eigen::Vector3d& aw, const Eigen::Vector3d& av) {
  return av + aw.cross(p) + w.cross(vo + w.cross(p));
}

}  // namespace

void KdlChain::mass_matrix(const Vec& q, Mat& M) const {
  Bundle& b = bundle_for(*d_);
  const int n = d_->n;
  to_relative(q, n, coordinates_, b.qv.q);
  own_kinematics(*d_, b);
  own_crba(*d_, b, b.M.data);
  mass_from_relative(b.M.data, n, coordinates_, mass_scale_, M);
}

void KdlChain::gravity(const Vec& q, Vec& G) const {
  Bundle& b = bundle_for(*d_);
  to_relative(q, d_->n, coordinates_, b.qv.q);
  own_kinematics(*d_, b);
  own_rne(*d_, b, b.zero, true, b.out);
  from_relative(b.out, d_->n, coordinates_, mass_scale_, G);
}

void KdlChain::coriolis_vector(const Vec& q, const Vec& v, Vec& c) const {
  Bundle& b = bundle_for(*d_);
  to_relative(q, d_->n, coordinates_, b.qv.q);
  to_relative(v, d_->n, coordinates_, b.qv.qdot);
  own_kinematics(*d_, b);
  own_rne(*d_, b, b.qv.qdot, false, b.out);
  from_relative(b.out, d_->n, coordinates_, mass_scale_, c);
}

void KdlChain::bias(const Vec& q, const Vec& v, Vec& h) const {
  Bundle& b = bundle_for(*d_);
  to_relative(q, d_->n, coordinates_, b.qv.q);
  to_relative(v, d_->n, coordinates_, b.qv.qdot);
  own_kinematics(*d_, b);
  own_rne(*d_, b, b.qv.qdot, true, b.out);
  from_relative(b.out, d_->n, coordinates_, mass_scale_, h);
}

void KdlChain::coriolis_times(const Vec& q, const Vec& dq, const Vec& w, Vec& out) const {
  // core's polarization (robot_model.hpp) over this chain's c(q, v).
  struct Products {
    const KdlChain& chain;
    Vec coriolis_vector(const Vec& q, const Vec& v) const {
      Vec c;
      chain.coriolis_vector(q, v, c);
      return c;
    }
  };
  out = coriolis_times_by_polarization(Products{*this}, q, dq, w);
}

void KdlChain::tool_point(const Vec& q, Eigen::Vector3d& p) const {
  Bundle& b = bundle_for(*d_);
  to_relative(q, d_->n, coordinates_, b.qv.q);
  own_kinematics(*d_, b);
  p = b.tool_p;
}

void KdlChain::pose(const Vec& q, Eigen::Isometry3d& T) const {
  Bundle& b = bundle_for(*d_);
  to_relative(q, d_->n, coordinates_, b.qv.q);
  check(b.fk.JntToCart(b.qv.q, b.F), b.fk, "ChainFkSolverPos_recursive::JntToCart");
  T.setIdentity();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) T.linear()(i, j) = b.F.M(i, j);
  T.translation() = eig(b.F.p);
}

void KdlChain::tool_jacobian(const Vec& q, Jac3& J) const {
  Bundle& b = bundle_for(*d_);
  to_relative(q, d_->n, coordinates_, b.qv.q);
  own_kinematics(*d_, b);
  own_tool_jacobian(*d_, b, J);
  columns_from_relative(J, d_->n, coordinates_);
}

void KdlChain::jacobian6(const Vec& q, Jac6& J) const {
  Bundle& b = bundle_for(*d_);
  to_relative(q, d_->n, coordinates_, b.qv.q);
  check(b.jac.JntToJac(b.qv.q, b.J), b.jac, "ChainJntToJacSolver::JntToJac");
  J = b.J.data;
  columns_from_relative(J, d_->n, coordinates_);
}

void KdlChain::tool_jdot_qdot(const Vec& q, const Vec& dq, Eigen::Vector3d& a) const {
  Bundle& b = bundle_for(*d_);
  to_relative(q, d_->n, coordinates_, b.qv.q);
  to_relative(dq, d_->n, coordinates_, b.qv.qdot);
  own_kinematics(*d_, b);
  Eigen::Vector3d w, vo, aw, av;
  own_rne(*d_, b, b.qv.qdot, false, b.out, &w, &vo, &aw, &av);
  a = tool_acceleration(b.tool_p, w, vo, aw, av);
}

void KdlChain::jdot_qdot6(const Vec& q, const Vec& dq, Vec6& a) const {
  Bundle& b = bundle_for(*d_);
  to_relative(q, d_->n, coordinates_, b.qv.q);
  to_relative(dq, d_->n, coordinates_, b.qv.qdot);
  check(b.jacdot.JntToJacDot(b.qv, b.tw), b.jacdot, "ChainJntToJacDotSolver::JntToJacDot");
  a << eig(b.tw.vel), eig(b.tw.rot);
}

double KdlChain::kinetic_energy(const Vec& q, const Vec& dq) const {
  Mat m;
  mass_matrix(q, m);
  return 0.5 * dq.dot(m * dq);
}

double KdlChain::potential_energy(const Vec& q) const {
  Bundle& b = bundle_for(*d_);
  to_relative(q, d_->n, coordinates_, b.qv.q);
  KDL::Frame acc = KDL::Frame::Identity();
  double u = 0.0;
  unsigned j = 0;
  for (unsigned i = 0; i < b.chain.getNrOfSegments(); ++i) {
    const KDL::Segment& s = b.chain.getSegment(i);
    acc = acc * s.pose(s.getJoint().getType() != KDL::Joint::Fixed ? b.qv.q(j++) : 0.0);
    const KDL::RigidBodyInertia& in = s.getInertia();
    if (in.getMass() > 0.0) u -= in.getMass() * KDL::dot(d_->gravity, acc * in.getCOG());
  }
  return mass_scale_ * u;
}

void KdlChain::terms(const Vec& q, const Vec& dq, KdlTerms& t) const {
  Bundle& b = bundle_for(*d_);
  const int n = d_->n;
  to_relative(q, n, coordinates_, b.qv.q);
  to_relative(dq, n, coordinates_, b.qv.qdot);
  own_kinematics(*d_, b);
  own_crba(*d_, b, b.M.data);
  Eigen::Vector3d w, vo, aw, av;
  own_rne(*d_, b, b.qv.qdot, true, b.out, &w, &vo, &aw, &av);
  mass_from_relative(b.M.data, n, coordinates_, mass_scale_, t.M);
  from_relative(b.out, n, coordinates_, mass_scale_, t.h);
  own_tool_jacobian(*d_, b, t.J);
  columns_from_relative(t.J, n, coordinates_);
  t.jdq = tool_acceleration(b.tool_p, w, vo, aw, av);
  t.p = b.tool_p;
}

void KdlChain::kdl_terms(const Vec& q, const Vec& dq, KdlTerms& t) const {
  Bundle& b = bundle_for(*d_);
  const int n = d_->n;
  to_relative(q, n, coordinates_, b.qv.q);
  to_relative(dq, n, coordinates_, b.qv.qdot);
  check(b.dyn.JntToMass(b.qv.q, b.M), b.dyn, "ChainDynParam::JntToMass");
  check(b.rne.CartToJnt(b.qv.q, b.qv.qdot, b.zero, b.fext, b.out), b.rne, "ChainIdSolver_RNE::CartToJnt");
  check(b.jac.JntToJac(b.qv.q, b.J), b.jac, "ChainJntToJacSolver::JntToJac");
  check(b.fk.JntToCart(b.qv.q, b.F), b.fk, "ChainFkSolverPos_recursive::JntToCart");
  check(b.jacdot.JntToJacDot(b.qv, b.tw), b.jacdot, "ChainJntToJacDotSolver::JntToJacDot");
  mass_from_relative(b.M.data, n, coordinates_, mass_scale_, t.M);
  from_relative(b.out, n, coordinates_, mass_scale_, t.h);
  t.J = b.J.data.topRows<3>();
  columns_from_relative(t.J, n, coordinates_);
  t.jdq = eig(b.tw.vel);
  t.p = eig(b.F.p);
}

}  // namespace switchtune
