#pragma once
/// @file simulator.hpp
/// The switched closed loop: digital controller with zero-order hold, sensor
/// model, constrained plant integrated by SUNDIALS between events, impacts at
/// constraint switches (SPEC sections 2-4).

#include <optional>
#include <string>

#include "switchtune/arm.hpp"
#include "switchtune/controller.hpp"
#include "switchtune/guide.hpp"
#include "switchtune/integrator.hpp"
#include "switchtune/reference.hpp"
#include "switchtune/sensors.hpp"
#include "switchtune/trace.hpp"

namespace switchtune {

struct SimulationOptions {
  double control_rate_hz = 1000.0;  ///< controller sample rate [Hz], > 0
  double duration_s = 8.3333;       ///< simulated time [s], > 0
  IntegratorOptions integrator;
  int max_events_per_instant = 16;  ///< more switches than this within 1e-9 s is an "event storm"
  bool IsValid(std::string* why) const;
};

struct InitialState {
  std::optional<Vec> q;  ///< default: qd(0)
  Vec dq;                ///< default: 0
  Mode mode;             ///< default: segment 0 (sigma = 1)
};

enum class SimulationStatus { ok, integrator_failure, nan_state, singular_configuration, event_storm };
std::string_view to_string(SimulationStatus s);

struct SimulationStats {
  long steps = 0;
  long rhs_evals = 0;
  long guard_evals = 0;
  long resets = 0;
  double wall_time_s = 0.0;
};

struct SimulationResult {
  SimulationStatus status = SimulationStatus::ok;
  std::string message;  ///< empty if ok; otherwise says what, when and where
  double t_fail = 0.0;
  int sundials_flag = 0;
  Trace trace;
  SimulationStats stats;
  bool ok() const { return status == SimulationStatus::ok; }
};

/// Everything a run needs. Immutable once built; `simulate` owns all state.
struct SystemModel {
  PlanarArm plant;
  Guide guide;
  Reference reference;
  ControlLaw law;
  SensorModel sensors;
};

/// Run the closed loop. Numerical failures are reported in the result, never thrown.
/// @throws InputError if the initial state is inconsistent (wrong size).
SimulationResult simulate(const SystemModel& sys, const SimulationOptions& opt, const InitialState& init = {});

/// The Lyapunov function of SPEC section 6 at one state:
/// V = 1/2 z' M(q) z + 1/(2 eta) sum (Bhat - B)^2 with z = s_eps (T3) or s (T1, T2; T1 has no bound term),
/// s = (dq - dqd) + gamma (q - qd), M of the plant.
double lyapunov_value(const SystemModel& sys, const Vec& q, const Vec& dq, const Vec& qd, const Vec& dqd, const Vec& bhat,
                      const Vec& bound);

/// Fill Sample::V: V = 1/2 se' M se + 1/(2 eta) sum (Bhat - B)^2 (T3; s for T2;
/// no bound term for T1), with B the given per-joint bound.
void fill_lyapunov(const SystemModel& sys, const Vec& bound, Trace& trace);


}  // namespace switchtune
