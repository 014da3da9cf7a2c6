#pragma once
/// @file types.hpp
/// Small shared vocabulary of the core: fixed-capacity Eigen vectors (no heap
/// allocation in the simulation step), the project exception type and the
/// enum <-> string tables used by scenario files and reports.

#include <Eigen/Core>
#include <stdexcept>
#include <string>
#include <string_view>

namespace switchtune {

/// Largest number of joints a planar chain may have. Vectors and matrices are
/// dynamically sized up to this capacity and live on the stack.
inline constexpr int kMaxJoints = 8;
/// Largest number of simultaneously active constraint rows (a corner: 2).
inline constexpr int kMaxConstraints = 2;

using Vec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxJoints, 1>;
using Mat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxJoints, kMaxJoints>;
/// The integrator's state y = [q; dq] (or its derivative [dq; ddq]): 2n entries.
using StateVec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 2 * kMaxJoints, 1>;
using Vec2 = Eigen::Vector2d;
/// Jacobian of the planar end-effector position: 2 x n.
using Jac = Eigen::Matrix<double, 2, Eigen::Dynamic, 0, 2, kMaxJoints>;
/// Largest dimension d of the task space (the tool point): 2 for a planar
/// robot, 3 for a spatial one.
inline constexpr int kMaxTaskDim = 3;
/// A task-space point, velocity or acceleration: d entries, d = 2 or 3.
using TaskVec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxTaskDim, 1>;
/// Jacobian of the tool point: d x n.
using TaskJac = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxTaskDim, kMaxJoints>;

/// A 2-D task-space point as a Vec2 (an exact copy), for the planar guide and
/// the fixed-size 2-D arithmetic the paper's outputs are computed with.
/// @throws std::logic_error if p is not 2-D.
inline Vec2 planar_point(const TaskVec& p) {
  if (p.size() != 2) throw std::logic_error("planar_point: a " + std::to_string(p.size()) + "-D task-space point");
  return Vec2(p[0], p[1]);
}
/// A 2 x n task Jacobian as a Jac (an exact copy), as planar_point.
/// @throws std::logic_error if j does not have 2 rows.
inline Jac planar_jacobian(const TaskJac& j) {
  if (j.rows() != 2) throw std::logic_error("planar_jacobian: a " + std::to_string(j.rows()) + "-row task Jacobian");
  return Jac(j);
}

/// A D-dimensional point or direction and a D x n Jacobian in fixed-size
/// types (D = 2: Vec2 and Jac), for code written once for both task
/// dimensions (the face chain's rows and guards).
template <int D>
using FixedTaskVec = Eigen::Matrix<double, D, 1>;
template <int D>
using FixedTaskJac = Eigen::Matrix<double, D, Eigen::Dynamic, 0, D, kMaxJoints>;
/// An exact copy of p as a FixedTaskVec<D> (D = 2: planar_point).
/// @throws std::logic_error if p does not have D entries.
template <int D>
FixedTaskVec<D> fixed_point(const TaskVec& p) {
  if constexpr (D == 2) {
    return planar_point(p);
  } else {
    if (p.size() != D) throw std::logic_error("fixed_point: a " + std::to_string(p.size()) + "-D task-space point");
    return FixedTaskVec<D>(p);
  }
}
/// An exact copy of j as a FixedTaskJac<D> (D = 2: planar_jacobian).
/// @throws std::logic_error if j does not have D rows.
template <int D>
FixedTaskJac<D> fixed_jacobian(const TaskJac& j) {
  if constexpr (D == 2) {
    return planar_jacobian(j);
  } else {
    if (j.rows() != D) throw std::logic_error("fixed_jacobian: a " + std::to_string(j.rows()) + "-row task Jacobian");
    return FixedTaskJac<D>(j);
  }
}

/// Active constraint rows A = D_sigma J: m x n, m <= kMaxConstraints.
using ConstraintMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxConstraints, kMaxJoints>;
using ConstraintVec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxConstraints, 1>;

/// The one exception type for invalid input at the API boundary. The message
/// names the source (file or "--set"), the field, the value and the broken
/// limit, e.g. `paper.yaml: controller.gamma: -1: must be > 0`.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Coriolis matrix variant of a robot model.
enum class CoriolisModel {
  christoffel,  ///< Christoffel-symbol C of M: satisfies P2 exactly.
  paper_eq61,   ///< As printed in the paper's eq. (61): wrong sign of the (2,1) entry; fails P2.
};

/// Controller law (SPEC section 4).
enum class ControllerType {
  none,             ///< tau = 0: passive plant (tests, energy checks).
  sliding_mode,     ///< Theorem 1 (T1), known bound B = mb.
  adaptive,         ///< Theorem 2 (T2), adaptive bound on s.
  robust_adaptive,  ///< Theorem 3 (T3), adaptive bound on s_epsilon: the paper's choice.
};

enum class ReferenceKind { paper, smoothed };
enum class ElbowBranch { positive, negative };  ///< sign of q2 - q1 (relative elbow angle)
enum class IntegratorKind { accurate, fast };
enum class VelocityEstimate { ideal, difference };

/// Levenshtein distance, for did-you-mean suggestions on unknown names.
std::size_t edit_distance(const std::string& a, const std::string& b);

std::string_view to_string(CoriolisModel v);
std::string_view to_string(ControllerType v);
std::string_view to_string(ReferenceKind v);
std::string_view to_string(ElbowBranch v);
std::string_view to_string(IntegratorKind v);
std::string_view to_string(VelocityEstimate v);

/// Parse an enum from its string; returns false if unknown. `choices` receives
/// the list of valid names (for error messages).
bool from_string(std::string_view s, CoriolisModel& out, std::string* choices = nullptr);
bool from_string(std::string_view s, ControllerType& out, std::string* choices = nullptr);
bool from_string(std::string_view s, ReferenceKind& out, std::string* choices = nullptr);
bool from_string(std::string_view s, ElbowBranch& out, std::string* choices = nullptr);
bool from_string(std::string_view s, IntegratorKind& out, std::string* choices = nullptr);
bool from_string(std::string_view s, VelocityEstimate& out, std::string* choices = nullptr);

}  // namespace switchtune
