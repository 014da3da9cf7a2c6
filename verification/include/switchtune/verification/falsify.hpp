#pragma once
/// @file falsify.hpp
/// Falsification: an NLopt global search (CRS2 with local mutation), then a
/// local derivative-free one (BOBYQA), over the initial state in the
/// verifier's box, Bhat(0) in [0, MB], optionally a plant mass mismatch and
/// the sensor-noise seed, maximising the worst excess over tolerance of the
/// Lyapunov checks (Delta V at a switch, rise between switches, Vdot excess,
/// rise along the switching sequence).

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>

#include "switchtune/verification/verifier.hpp"

namespace switchtune {

/// The largest --falsify budget (a bound, so that a typo cannot start a run of weeks).
inline constexpr int kMaxFalsifyEvaluations = 1'000'000;

struct FalsifyOptions {
  int evaluations = 200;       ///< simulation budget, in [10, kMaxFalsifyEvaluations]
  std::uint64_t seed = 1;      ///< NLopt's random seed (CRS2 is randomised): same seed, same search
  double mismatch = 0.0;       ///< plant masses scaled by (1 + d), |d| <= mismatch; the controller keeps the nominal model
  double local_share = 0.3;    ///< share of the budget for the local refinement
  /// Called after every simulation with (done, budget, worst score so far); may be empty.
  std::function<void(long, long, double)> progress;
  /// Set (by a signal handler) to stop the search at the next simulation; the
  /// result then holds what was found so far, marked interrupted. May be null.
  const std::atomic<bool>* stop = nullptr;
  bool IsValid(std::string* why) const;
};

struct FalsifyResult {
  /// The largest excess over the verifier's tolerance found (TrajectoryReport::violation_score) [J];
  /// > 0: a violation. A candidate that fails to simulate scores 1e6.
  double worst_score = 0.0;
  InitialCondition worst;      ///< its initial condition
  double mass_scale = 1.0;     ///< plant mass factor of the worst case
  std::uint64_t noise_seed = 0;
  TrajectoryReport worst_report;
  Scenario worst_scenario;     ///< replayable: simulate/verifier accept it as it is
  long simulations = 0;
  int simulation_failures = 0;
  double score_nominal = 0.0;  ///< the nominal trajectory's score (usually < 0: its margin), for comparison
  std::string global_algorithm, local_algorithm, termination;
  double wall_time_s = 0.0;
  bool interrupted = false;    ///< stopped by FalsifyOptions::stop before the budget was used
};

/// @throws InputError on invalid options or scenario. Numerical failures of a
/// candidate are scored as violations, never thrown.
FalsifyResult falsify(const Scenario& sc, const VerifierOptions& vopt, const FalsifyOptions& fopt);

}  // namespace switchtune
