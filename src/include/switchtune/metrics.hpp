#pragma once
/// @file metrics.hpp
/// Metrics of SPEC section 5, per joint: tracking, chattering, effort, the
/// constraint-torque bound and Theorem 3's ultimate bound.

#include <string>
#include <vector>

#include "switchtune/trace.hpp"

namespace switchtune {

struct MetricsOptions {
  double settle_window_s = 0.1;  ///< samples within this time after any event are left out of "settled" metrics [s], >= 0
  double hf_cutoff_hz = 50.0;    ///< torque power above this frequency counts as high-frequency [Hz], > 0
  bool IsValid(std::string* why) const;
};

struct Metrics {
  // Tracking (true joint error q~ [rad]; end-effector error [m]), whole run and settled windows.
  std::vector<double> e_rms, e_max, e_rms_settled, e_max_settled;
  std::vector<double> ee_rms, ee_max, ee_rms_settled;  ///< per axis (x, y)
  // Chattering.
  std::vector<double> tv_tau;          ///< (1/T) sum |tau_k+1 - tau_k| [N m/s]
  std::vector<double> hf_power_share;  ///< share of tau's power (mean removed) above hf_cutoff_hz, in [0, 1]
  std::vector<double> switch_rate;     ///< changes of sgn(s_eps) (as the controller saw it) per second [1/s]
  // Effort and bound.
  std::vector<double> tau_rms, tau_max;  ///< [N m]
  std::vector<double> f_max;             ///< max |f_sigma,i|: the run's bound B_i [N m]
  double constraint_residual_max = 0.0;  ///< max |phi| over the samples [m]
  // Theorem 3 ultimate bound: once |s_i| <= eps, |q~_i| <= eps/gamma and |dq~_i| <= 2 eps.
  std::vector<double> ub_t_enter;        ///< first time |s_i| <= eps [s]; -1 if never
  std::vector<double> ub_held_share;     ///< share of settled samples after entry where both bounds hold
  int switch_count = 0;
  int reference_event_count = 0;
  double settled_share = 0.0;            ///< share of samples inside settled windows
  double duration_s = 0.0;
};

/// The run's constraint-torque bound B_i = max |f_i| over the samples and just
/// after every event (the torque peaks right after an impact, between samples).
Vec run_bound(const Trace& trace);

/// @param gamma, epsilon controller gains for the ultimate-bound check.
Metrics compute_metrics(const Trace& trace, double gamma, double epsilon, const MetricsOptions& opt);

}  // namespace switchtune
