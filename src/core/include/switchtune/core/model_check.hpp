#pragma once
/// @file model_check.hpp
/// Property check of a robot model over sampled states (SPEC section 1):
/// P1: M(q) symmetric positive definite; P2: x'(Mdot - 2C)x = 0.

#include <cstdint>
#include <string>

#include "switchtune/core/robot_model.hpp"

namespace switchtune {

struct ModelCheckOptions {
  int samples = 2000;            ///< number of random (q, dq, x) states
  double q_range_rad = 3.14159;  ///< q_i uniform in [-range, range]
  double dq_range_rad_per_s = 5.0;
  std::uint64_t seed = 7;
  /// Mdot from central finite differences of M along dq (independent of the
  /// analytic derivative) instead of the analytic one. Always so for a robot
  /// without an analytic Mdot (RobotModel::has_analytic_mdot).
  bool numeric_mdot = false;
  double p2_tolerance = 1e-9;    ///< relative tolerance for P2
};

struct ModelCheckResult {
  bool p1_holds = true;
  bool p2_holds = true;
  double min_eigenvalue = 0.0;   ///< smallest eigenvalue of M over the samples (P1 needs > 0)
  double max_asymmetry = 0.0;    ///< max |M - M'|
  double max_p2_violation = 0.0; ///< max |x'(Mdot - 2C)x| / (|x|^2 |dq| max|a_ij|)
  Vec worst_q, worst_dq;         ///< where the P2 violation is largest
  std::string message;           ///< one-line verdict
};

/// C is RobotModel::coriolis_matrix (PlanarArm's closed form; else built
/// column by column from C(q, dq) e_j).
ModelCheckResult check_model(const RobotModel& robot, const ModelCheckOptions& opt = {});

}  // namespace switchtune
