#pragma once
/// @file controller.hpp
/// The three control laws of the paper (Theorems 1-3, SPEC section 4) as an
/// immutable law; the adaptive bound Bhat is state held by the caller.

#include <string>
#include <vector>

#include "switchtune/core/reference.hpp"
#include "switchtune/core/robot_model.hpp"
#include "switchtune/core/types.hpp"

namespace switchtune {

/// Largest magnitude of a gain (gamma, epsilon, kd, eta, mb, torque_limit_nm):
/// far beyond any physical setting, below where the arithmetic overflows.
inline constexpr double kMaxGain = 1e9;

struct ControllerParameters {
  ControllerType type = ControllerType::robust_adaptive;
  double gamma = 10.0;     ///< gamma > 0 [1/s]: s = de + gamma e
  double epsilon = 0.01;   ///< epsilon > 0 [rad/s]: boundary-layer width (T3)
  double kd = 30.0;        ///< [N m s/rad]; the theorems need kd >= 0, negative values are accepted (verifier studies)
  double eta = 1.0;        ///< eta > 0: adaptation gain (T2, T3)
  std::vector<double> mb{0.2, 0.2};     ///< MB_i >= 0 [N m]: projection bound of Bhat_i; for T1 the known bound B
  std::vector<double> bhat0{0.0, 0.0};  ///< Bhat_i(0) in [0, MB_i] [N m]
  double torque_limit_nm = 0.0;         ///< |tau_i| clipped to this [N m]; 0 = no limit
  // The controller's own model (mismatch studies). Default: equal to the plant.
  double model_mass_scale = 1.0;        ///< > 0
  double model_length_scale = 1.0;      ///< > 0
  CoriolisModel model_coriolis = CoriolisModel::christoffel;
  /// Checks ranges; `n` is the number of joints (mb and bhat0 must match).
  bool IsValid(int n, std::string* why) const;
};

/// What the law computes at one sample.
struct ControlOutput {
  Vec tau;  ///< torque to hold over the next sample [N m]
  Vec e;    ///< q~ = q - qd [rad]
  Vec de;   ///< dq~ [rad/s]
  Vec s;    ///< s = dq~ + gamma q~
  Vec se;   ///< s_epsilon = s - eps sat(s/eps) (T3); equals s for T1/T2
};

/// Elementwise helpers of SPEC section 4 (sgn(0) = 0).
double sgn(double x);
double sat(double x);
/// Dead zone of eq. (45), s_eps = s - eps sat(s / eps), computed branch-wise:
/// exactly 0 for |s| <= eps, s - eps sgn(s) outside (SPEC section 4).
double boundary_layer_error(double s, double eps);
/// Elementwise boundary_layer_error.
Vec boundary_layer_error(const Vec& s, double eps);

/// Immutable control law with its own robot model.
class ControlLaw {
 public:
  /// @throws InputError if the parameters are invalid for `plant`'s number of joints.
  ControlLaw(ControllerParameters p, const RobotModel& plant);
  const ControllerParameters& parameters() const { return p_; }
  const RobotModel& model() const { return model_; }
  /// Control at one sample from the measured state (q, dq), the reference and Bhat.
  ControlOutput compute(const Vec& q, const Vec& dq, const JointReference& ref, const Vec& bhat) const;
  /// Bhat_{k+1} = min(MB, Bhat_k + Ts eta |s_eps|) (T3; |s| for T2; unchanged for T1/none).
  Vec update_bound(const Vec& bhat, const ControlOutput& out, double ts) const;
  /// Initial Bhat: bhat0 for T2/T3, mb for T1 (its known bound), zeros for none.
  Vec initial_bound() const;
  /// The MB vector.
  const Vec& mb() const { return mb_; }

 private:
  ControllerParameters p_;
  RobotModel model_;
  Vec mb_, bhat0_;
};

}  // namespace switchtune
