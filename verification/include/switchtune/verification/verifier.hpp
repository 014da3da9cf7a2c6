#pragma once
/// @file verifier.hpp
/// Switch-by-switch verification of the paper's common Lyapunov function
/// (SPEC section 6) along simulated trajectories of the switched closed loop.

#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "switchtune/core/model_check.hpp"
#include "switchtune/io/initial_condition.hpp"
#include "switchtune/io/scenario.hpp"
#include "switchtune/core/simulator.hpp"
#include "switchtune/core/verdict.hpp"
#include "switchtune/verification/lyapunov.hpp"

namespace switchtune {

struct VerifierOptions {
  int trajectories = 32;              ///< perturbed trajectories besides the nominal one, >= 0
  std::uint64_t seed = 1;             ///< seed of the initial-state draws
  double tol_abs = 1e-6;              ///< absolute tolerance on V [J]
  double tol_rel = 1e-6;              ///< relative tolerance, times the kinetic part 1/2 z'Mz of V (not the bound term)
  std::optional<std::vector<double>> bound;  ///< B per joint; default: each run's max |f_i|
  double box_position_m = 0.02;       ///< initial end-effector offset along the start segment, +/- [m]
  double box_velocity_m_per_s = 0.05; ///< initial end-effector speed along the start segment, +/- [m/s]
  double group_window_s = -1.0;       ///< reference events within this time of a switch count as simultaneous; < 0: one control period
  int threads = 0;                    ///< worker threads; 0 = all cores. Results do not depend on it.
  bool IsValid(std::string* why) const;
};

/// A constraint switch with the attribution of its Delta V.
/// The reference vertex the end effector's corner passage belongs to is
/// grouped with the switch when they are at most `group_window_s` apart (the
/// paper treats them as one instant; in the simulation the end effector
/// reaches the corner a few microseconds before or after its reference).
/// Every V is evaluated at a state the system was in: V- just before the
/// earlier of the two events, V+ just after the later one, each jump at its
/// own event's state; what the flow between them changed is dv_flow.
struct SwitchCheck {
  double t = 0.0;
  double sigma_from = 0.0, sigma_to = 0.0;
  double v_minus = 0.0;    ///< before the impact and the grouped reference event [J]
  double v_impact = 0.0;   ///< v_minus + dv_impact: only the impact's velocity jump applied [J]
  double v_plus = 0.0;     ///< after both [J]
  double dv = 0.0;            ///< v_plus - v_minus
  double dv_impact = 0.0;     ///< jump of V across the impact, at the switch's state
  double dv_reference = 0.0;  ///< jump of V across the reference vertex, at its state (0 if none grouped)
  double dv_flow = 0.0;       ///< dv - dv_impact - dv_reference: the flow between the two events
  double t_reference = -1.0;  ///< time of the grouped reference event, -1 if none
  double tolerance = 0.0;     ///< tol_abs + tol_rel * (1/2 z'Mz before the switch) [J]
  bool violated = false;
};

/// A reference event (velocity jump of qd) not grouped with a switch.
struct ReferenceJumpCheck {
  double t = 0.0;
  int from_leg = 0, to_leg = 0;
  double v_minus = 0.0, v_plus = 0.0, dv = 0.0;
  double dqd_jump = 0.0;  ///< |dqd+ - dqd-| [rad/s]
};

/// The most memory a verification may need by its estimate before it starts
/// (traces held by the workers plus the reports kept): beyond it, an input error.
inline constexpr double kMaxVerifierBytes = 12e9;

/// How much the robust term Bhat o sgn(s_eps) acted along a run (issue 18,
/// item 12). A verdict reached while it never acted (s_eps = 0 on every
/// sample, Bhat constant) checks only the kd part of Theorem 3's proof: V is
/// then the constant bound term, and every check passes trivially.
/// For T1/T2 the switching variable is s (there is no boundary layer).
struct RobustActivity {
  long samples = 0;                        ///< samples looked at
  std::vector<double> max_abs_s;           ///< max |s_i| over the samples (true state) [rad/s]
  std::vector<double> max_s_over_epsilon;  ///< max |s_i| / epsilon (T3; > 1: s left the boundary layer)
  std::vector<double> active_share;        ///< share of samples with s_eps_i != 0 as the controller computed it (its sgn is applied)
  double active_share_any = 0.0;           ///< share of samples with s_eps_i != 0 on some joint
  /// Share of samples whose true-state s_eps != 0 on some joint (V's kinetic part > 0).
  /// Below active_share_any when the term acts on sensor noise alone.
  double true_active_share_any = 0.0;
  std::vector<double> bhat_min, bhat_max;  ///< range of Bhat_i over the samples [N m]
  bool active = false;                     ///< some sample had s_eps != 0
  bool adapted = false;                    ///< Bhat changed on some joint
};

struct TrajectoryReport {
  int index = 0;  ///< 0 = nominal
  InitialCondition initial;
  SimulationStatus status = SimulationStatus::ok;
  std::string message;
  double t_fail = 0.0;
  std::vector<double> bound;   ///< B used in V
  std::vector<double> run_bound;  ///< max |f_i| of this run
  std::vector<SwitchCheck> switches;
  std::vector<ReferenceJumpCheck> reference_jumps;
  // Flow between events (control-sample resolution).
  // The flow share of V_k+1 - V_k: V(x_k+1, Bhat_k) - V(x_k, Bhat_k), Bhat held at Bhat_k (the
  // adaptation step is apart, below); piecewise (t_k -> t_e-, t_e+ -> t_k+1) over intervals holding events.
  double flow_max_rise = 0.0, flow_max_rise_t = 0.0;       ///< largest rise of the flow share [J], [s] (reported)
  /// What flow_ok judges: the flow share plus the adaptation step's per-joint shares that
  /// lower V (joints with Bhat_k,i < B_i, where Theorem 3 needs them to cancel what the
  /// constraint torque may add); the shares that raise V are set apart (adapt_apart_*). Largest [J], [s].
  double flow_max_net_rise = 0.0, flow_max_net_rise_t = 0.0;
  double vdot_max_excess = 0.0, vdot_max_excess_t = 0.0;   ///< largest of that + kd int z'z dt (trapezoidal) [J]
  double sequence_max_rise = 0.0, sequence_max_rise_t = 0.0; ///< largest V+(switch j+1) - V+(switch j)
  double switch_max_dv = 0.0, switch_max_dv_t = 0.0;
  int flow_event_intervals = 0;  ///< sample intervals holding events whose flow was checked piecewise
  // The digital adaptation steps Bhat_k -> Bhat_k+1 = min(MB, Bhat_k + Ts eta |s_eps_k|),
  // apart from the flow (SPEC section 6, item 2): V_k+1 - V_k = flow share (Bhat held
  // at Bhat_k) + adaptation share. The flow checks judge the flow share plus the step's
  // shares that lower V; the shares that raise V are reported, not judged.
  int adapt_steps = 0;                                  ///< samples at which Bhat changed
  double adapt_max_dv = 0.0, adapt_max_dv_t = 0.0;      ///< largest Delta V of one step [J] and when (t_k+1) [s]
  double adapt_sum_dv = 0.0;                            ///< sum over the run [J]
  /// The shares that raise V (joints with Bhat_k,i >= B_i), set apart from the flow checks:
  /// largest per step, when (t_k+1), sum [J], [s], [J].
  double adapt_apart_max_dv = 0.0, adapt_apart_max_dv_t = 0.0, adapt_apart_sum_dv = 0.0;
  /// Step minus its continuous-time counterpart sum_i (Bhat_k,i - B_i) int |s_eps_i| dt over
  /// the interval (what Theorem 3's proof cancels against the flow's -Bhat o sgn(s_eps) term):
  /// the O(Ts) surplus of the digital law [J]; largest, when, and summed.
  double adapt_max_mismatch = 0.0, adapt_max_mismatch_t = 0.0, adapt_sum_mismatch = 0.0;
  RobustActivity robust;
  bool switch_ok = true, flow_ok = true, vdot_ok = true, sequence_ok = true;
  // Assumptions along this run.
  // Theorem 3's envelope (Metrics::ub_*): entered at ub_t_enter, both bounds held at a share ub_held_share
  // of the samples inside the layer; the largest |q~_i| - envelope [rad] and where [s].
  std::vector<double> ub_t_enter, ub_held_share, ub_excess, ub_excess_t;
  bool ub_ok = true;
  Metrics metrics;
  /// Largest excess over its tolerance (value - tol_abs - tol_rel * 1/2 z'Mz) of any
  /// Lyapunov check: switch Delta V, flow rise, Vdot excess, sequence rise [J].
  /// > 0 means a violation; -inf if the run had nothing to check.
  double worst_excess = -std::numeric_limits<double>::infinity();
  double violation_score() const { return worst_excess; }
};

struct AssumptionReport {
  std::vector<double> mb, bound_max, mb_margin;  ///< MB_i, max over trajectories of B_i, MB_i - B_i
  bool mb_ok = true;
  bool kd_ok = true;
  int reference_velocity_jumps = 0;  ///< in the nominal run
  bool reference_continuous = true;
  bool ub_ok = true;
  ModelCheckResult plant, controller_model;
};

struct VerificationReport {
  Verdict verdict = Verdict::inconclusive;
  std::vector<Check> violated_checks;         ///< in kChecks order
  std::vector<std::string> notes;             ///< why inconclusive, etc.
  std::vector<TrajectoryReport> trajectories; ///< [0] = nominal
  AssumptionReport assumptions;
  VerifierOptions options;
  double tol_abs = 0.0, tol_rel = 0.0;
  long simulations = 0;
  double wall_time_s = 0.0;
  /// Over every simulated trajectory: max of the maxima, sample-weighted shares, the
  /// widest Bhat range; `robust.active` false: the verdict is vacuous (a note says so).
  RobustActivity robust;
  int robust_active_trajectories = 0;        ///< trajectories on which the robust term acted
  bool simulation_failed = false;            ///< some trajectory did not simulate (exit 3)
  int threads_asked = 0, threads_started = 0;  ///< worker threads (fewer started under a process thread limit; same results)
  int failed_trajectory = -1;
};

/// Initial conditions: [0] nominal (the scenario's own), then `n` seeded draws
/// from the box (positions on the start segment, velocities tangent to it,
/// Bhat(0) uniform in [0, MB]). @throws InputError if a draw is out of reach.
std::vector<InitialCondition> draw_initial_conditions(const Scenario& sc, const VerifierOptions& opt);

/// The Lyapunov checks of SPEC section 6 on an existing trace (e.g. an
/// Evaluation's): fills V in `trace` and the switch, reference-jump, flow,
/// sequence and ultimate-bound results (index, initial and status are the caller's).
TrajectoryReport check_lyapunov(const SystemModel& sys, const SimulationOptions& sim, const MetricsOptions& metrics,
                                Trace& trace, const VerifierOptions& opt);

/// Check one trajectory (accurate integrator). Never throws for numerical failures.
TrajectoryReport check_trajectory(const Scenario& sc, const InitialCondition& ic, int index, const VerifierOptions& opt);

/// The assumptions (MB >= B, kd >= 0, ultimate bound, reference continuity,
/// P1/P2) and the verdict of `rep.trajectories` (already checked), written into
/// `rep`. `verify` ends with it; the tuner calls it on an in-process trace.
void assess(const SystemModel& sys, const ControllerParameters& controller, VerificationReport& rep);
/// The whole verification. @throws InputError on invalid options or scenario.
VerificationReport verify(const Scenario& sc, const VerifierOptions& opt);

/// The machine-readable report (report.json) is report_json (report_json.hpp).
/// One row per switch per trajectory.
std::string switches_csv(const VerificationReport& r);
/// Human-readable report, verdict first.
std::string report_text(const Scenario& sc, const VerificationReport& r, bool all_trajectories);

}  // namespace switchtune
