#pragma once
/// @file kdl_chain.hpp
/// A serial robot chain of any geometry (issue 19, docs/design/general-robots.md
/// sections 2 and 5), evaluated with KDL (Orocos Kinematics and Dynamics
/// Library): M, c, G, the tool point with its Jacobian and Jdot*qdot, energies
/// and joint limits. `ChainDescription` is the neutral input: core reads no
/// files, io/urdf.hpp fills it from a URDF, a test may write one by hand.
/// KDL stays out of this header (the data sits behind a pointer), so users of
/// core need neither KDL's headers nor its include path.

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "switchtune/core/types.hpp"

namespace switchtune {

/// Joint types a chain may have: those of a URDF without floating, planar and
/// mimic joints (those couple or add several coordinates).
enum class ChainJointType { revolute, continuous, prismatic, fixed };
std::string_view to_string(ChainJointType t);

/// A joint's URDF <limit>: position range [rad or m], speed and effort bounds.
/// A continuous joint has lower = -inf, upper = +inf.
struct ChainJointLimits {
  double lower = 0.0, upper = 0.0;  ///< [rad] (revolute) or [m] (prismatic)
  double velocity = 0.0;            ///< [rad/s] or [m/s], >= 0
  double effort = 0.0;              ///< [N m] or [N], >= 0
};

/// The rigid body that follows a joint, in the joint's (child) frame.
struct ChainLink {
  std::string name;
  double mass_kg = 0.0;                                    ///< >= 0; 0 = massless
  Eigen::Vector3d com_xyz_m = Eigen::Vector3d::Zero();     ///< centre of mass in the link frame
  Eigen::Vector3d com_rpy_rad = Eigen::Vector3d::Zero();   ///< orientation of the inertia frame (URDF rpy)
  /// Inertia tensor about the centre of mass, in the inertia frame [kg m^2]
  /// (tensor entries, as URDF writes them). All zero is a point mass.
  double ixx = 0.0, ixy = 0.0, ixz = 0.0, iyy = 0.0, iyz = 0.0, izz = 0.0;
};

/// One joint of the chain and the link it moves.
struct ChainJoint {
  std::string name;
  ChainJointType type = ChainJointType::revolute;
  /// The joint (= child link) frame in the parent link's frame at q = 0 (URDF <origin>, rpy fixed-axis XYZ).
  Eigen::Vector3d origin_xyz_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d origin_rpy_rad = Eigen::Vector3d::Zero();
  /// Rotation or translation axis in the joint frame; nonzero (normalised here).
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();
  std::optional<ChainJointLimits> limits;  ///< none: no position limits
  ChainLink child;
};

/// A chain from a fixed base link to a tip link, in order, plus the tool point
/// and gravity. Everything is expressed in the base link's frame.
struct ChainDescription {
  std::string source;     ///< where it came from (a file), prefixed to messages; may be empty
  std::string robot_name; ///< URDF <robot name>
  std::string base_link;  ///< name of the fixed base link (its own inertia never moves)
  std::vector<ChainJoint> joints;  ///< base to tip; fixed joints included
  /// The tool point in the last link's frame [m]: FK, J and Jdot*qdot refer to it.
  Eigen::Vector3d tool_offset_m = Eigen::Vector3d::Zero();
  /// Gravitational acceleration in the base frame [m/s^2] (a URDF has none).
  Eigen::Vector3d gravity_m_per_s2{0.0, 0.0, -9.81};

  /// Number of moving (non-fixed) joints.
  int dof() const;
  /// True if the description is usable; otherwise `why` names the joint or
  /// link, the value and the rule (without `source`; KdlChain and the URDF
  /// loader prefix it). Checks: 1..kMaxJoints moving joints, finite numbers,
  /// nonzero axes, masses >= 0, inertia tensors positive semidefinite with
  /// the triangle inequalities of their principal moments, limits ordered,
  /// |gravity| entries <= kMaxGravity_m_per_s2 (arm.hpp).
  bool IsValid(std::string* why) const;
};

/// The inertia tensor of `l` is physical: finite, symmetric positive
/// semidefinite, principal moments with I1 + I2 >= I3 (zero allowed: a point
/// mass). Otherwise `why` says "inertia (ixx .., ..): ..." (the caller names the link).
bool inertia_is_physical(const ChainLink& l, std::string* why);

/// Joint coordinates of a KdlChain. `absolute` is the paper's convention for a
/// planar chain: q_abs = T q_rel with T lower-triangular ones (each angle from
/// the base's zero direction, not from the previous link).
enum class JointCoordinates { relative, absolute };
std::string_view to_string(JointCoordinates c);

/// 3 x n Jacobian of the tool point, 6 x n of the tool frame (linear rows first, then angular).
using Jac3 = Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, kMaxJoints>;
using Jac6 = Eigen::Matrix<double, 6, Eigen::Dynamic, 0, 6, kMaxJoints>;
using Vec6 = Eigen::Matrix<double, 6, 1>;

/// Everything the constrained dynamics needs at one state (the integrator's right-hand side).
struct KdlTerms {
  Mat M;               ///< mass matrix
  Vec h;               ///< c(q, dq) + G(q)
  Jac3 J;              ///< tool point Jacobian
  Eigen::Vector3d jdq; ///< Jdot dq of the tool point
  Eigen::Vector3d p;   ///< tool point
};

/// Position limits per joint, in the chain's relative joint coordinates.
struct JointRange {
  Vec lower, upper;
};

struct KdlChainData;  // kdl_chain.cpp: the KDL::Chain, gravity, limits, planarity

/// Immutable robot model from a ChainDescription. Cheap to copy (shared data).
/// M, c, G, the tool point, J and Jdot dq come from the chain's own recursions
/// (one kinematics pass per q, kept per thread while q is unchanged; recursive
/// Newton-Euler, composite rigid bodies), KDL's solvers are their yardstick
/// (kdl_terms) and give the tool frame (pose, jacobian6, jdot_qdot6).
/// Thread-safe: every const method may run on any number of threads at once.
/// After the first call on a thread, no method allocates (except
/// description() users copying strings).
///
/// In absolute coordinates (planar chains only), with D = T^-1 (q_rel = D q_abs):
///   M_abs = D' M D,  c_abs = D' c,  G_abs = D' G,  J_abs = J D,  Jdot dq unchanged,
/// and a torque tau_abs acts as tau_rel = T' tau_abs.
class KdlChain {
 public:
  /// @throws InputError (prefixed with `d.source`) if `d` is not valid, if M is
  /// singular at a generic configuration, or if `c` is absolute and the chain
  /// is not planar ("robot.coordinates: absolute: ...").
  explicit KdlChain(const ChainDescription& d, JointCoordinates c = JointCoordinates::relative);

  int dof() const;
  JointCoordinates coordinates() const { return coordinates_; }
  double mass_scale() const { return mass_scale_; }
  const ChainDescription& description() const;
  /// All moving joints revolute with parallel axes of the same sense, and the
  /// joint origins and the tool point in one plane normal to them (at q = 0):
  /// the tool moves in that plane. Only then can the coordinates be absolute.
  bool planar() const;
  /// The common joint axis of a planar chain, in the base frame (unit); zero if not planar.
  const Eigen::Vector3d& planar_axis() const;

  void mass_matrix(const Vec& q, Mat& M) const;
  void gravity(const Vec& q, Vec& G) const;
  /// c(q, v) = C(q, v) v (velocity-product torques; not C(q, dq) w for w != dq).
  void coriolis_vector(const Vec& q, const Vec& v, Vec& c) const;
  /// h = c(q, v) + G(q), one recursive Newton-Euler pass.
  void bias(const Vec& q, const Vec& v, Vec& h) const;
  /// C(q, dq) w with the Christoffel C (SPEC section 8), from c alone by polarization:
  /// |dq||w| / 4 [c(q, dq^ + w^) - c(q, dq^ - w^)] with unit vectors; 0 if either is 0.
  void coriolis_times(const Vec& q, const Vec& dq, const Vec& w, Vec& out) const;
  /// The tool point in the base frame [m].
  void tool_point(const Vec& q, Eigen::Vector3d& p) const;
  /// d(tool point)/dq, 3 x n.
  void tool_jacobian(const Vec& q, Jac3& J) const;
  /// Jdot(q, dq) dq of the tool point (its acceleration at ddq = 0).
  void tool_jdot_qdot(const Vec& q, const Vec& dq, Eigen::Vector3d& a) const;
  /// The tool frame in the base frame (orientation of the last link).
  void pose(const Vec& q, Eigen::Isometry3d& T) const;
  /// Tool frame Jacobian: rows 0-2 the tool point's velocity, rows 3-5 the angular velocity.
  void jacobian6(const Vec& q, Jac6& J) const;
  /// Jdot dq of jacobian6 (linear rows: the tool point's, as tool_jdot_qdot).
  void jdot_qdot6(const Vec& q, const Vec& dq, Vec6& a) const;
  /// 1/2 dq' M dq [J].
  double kinetic_energy(const Vec& q, const Vec& dq) const;
  /// -sum_i m_i g . c_i(q) over the links' centres of mass [J] (0 with every link at the base origin).
  double potential_energy(const Vec& q) const;
  /// Position limits of the joints that have them (URDF <limit>; -inf/+inf for
  /// the others), in relative joint coordinates also when coordinates() is
  /// absolute; none if no joint has limits.
  const std::optional<JointRange>& joint_limits() const;
  /// An upper bound of the tool point's distance from the first moving joint
  /// [m]: the lengths of the polygon through the moving joints' origins and the
  /// tool point, plus every prismatic joint's largest |limit|.
  double reach_m() const;
  /// Whether `o` is this chain (the same description, built once) in the same
  /// coordinates: then its kinematics are the same (masses may be scaled).
  bool same_chain(const KdlChain& o) const;
  /// M, h, J, Jdot dq and p together (same values as the separate calls).
  void terms(const Vec& q, const Vec& dq, KdlTerms& t) const;
  /// terms() from KDL's own solvers (ChainDynParam::JntToMass, ChainIdSolver_RNE,
  /// ChainJntToJacSolver, ChainFkSolverPos_recursive, ChainJntToJacDotSolver):
  /// the yardstick of the chain's own recursions, which M, c, G, h, the tool
  /// point, J and Jdot dq come from (tests/test_kdl_chain.cpp: within 1e-12).
  /// pose, jacobian6, jdot_qdot6 and potential_energy stay KDL's.
  void kdl_terms(const Vec& q, const Vec& dq, KdlTerms& t) const;

  /// A copy whose M, c and G (and energies) are multiplied by `mass_scale`
  /// (controller-model mismatch: all masses and inertias scaled; exact, nothing
  /// rebuilt). @throws InputError if `mass_scale` is not finite and > 0.
  KdlChain scaled(double mass_scale) const;
  /// The same chain in other coordinates. @throws InputError as the constructor.
  KdlChain with_coordinates(JointCoordinates c) const;

 private:
  KdlChain(std::shared_ptr<const KdlChainData> d, JointCoordinates c, double mass_scale);
  std::shared_ptr<const KdlChainData> d_;
  JointCoordinates coordinates_ = JointCoordinates::relative;
  double mass_scale_ = 1.0;
};

}  // namespace switchtune
