#pragma once
/// @file metrics.hpp
/// Metrics of SPEC section 5, per joint: tracking, chattering, effort, the
/// constraint-torque bound and Theorem 3's ultimate bound.
///
/// Windows come from the reference, not from the run: the "settled" set
/// leaves out [t_v, t_v + settle_window_s) after every reference vertex time
/// t_v (and after the start, t = 0, where the arm starts at rest while the
/// reference already moves), so it is the same set of samples for every gain
/// set of a scenario. Chattering (total variation, high-frequency share,
/// switching rate) is measured on the settled set; the event windows' share
/// is reported under its own names (`*_events`).

#include <string>
#include <string_view>
#include <vector>

#include "switchtune/core/trace.hpp"

namespace switchtune {

/// Tolerance of the ultimate-bound check, relative to the bound's own scale
/// (eps/gamma for |q~|, eps for |dq~|). Both bounds follow from s = dq~ + gamma q~
/// alone while |s| <= eps holds throughout, so no tolerance is owed to the
/// dynamics; what the sampled trace adds is round-off in q~ = q - qd, dq~ and s
/// (~1e-16 of |q| ~ 1 rad), the integrator's consistency of q with the
/// integral of dq (rtol 1e-10 in the accurate setting) and excursions of s out
/// of the layer between two samples inside it, which are real departures from
/// the theorem's premise and not excused. 1e-6 of eps/gamma (1e-9 rad at the
/// paper's gains) is far above the first two; the smallest margin seen on a
/// real run is 0.33 eps/gamma (paper-smoothed, gamma 95, eps 0.07, perturbed
/// starts: test_verifier's UltimateBoundIsTheEnvelopeOnPerturbedTrajectories).
inline constexpr double kUltimateBoundTolerance = 1e-6;

struct MetricsOptions {
  double settle_window_s = 0.1;  ///< samples within this time after a reference vertex are left out of "settled" metrics [s], >= 0
  double hf_cutoff_hz = 50.0;    ///< torque power above this frequency counts as high-frequency [Hz], > 0
  bool IsValid(std::string* why) const;
};

struct Metrics {
  // Tracking (true joint error q~ [rad]; end-effector error [m]), whole run and settled windows.
  std::vector<double> e_rms, e_max, e_rms_settled, e_max_settled;
  std::vector<double> ee_rms, ee_max, ee_rms_settled;  ///< per task-space axis (x, y; z for a spatial robot)
  // Chattering on the settled window.
  std::vector<double> tv_tau;          ///< sum |tau_k+1 - tau_k| over settled sample pairs / settled time [N m/s]
  /// Share of tau's power above hf_cutoff_hz over the settled stretches, in [0, 1]: each stretch detrended
  /// (mean and least-squares line removed), Hann-tapered, one-sided spectrum; stretches shorter than
  /// 8 fs / hf_cutoff_hz samples (cut-off under 8 bins above DC) are left out; 0 if no stretch is left.
  std::vector<double> hf_power_share;
  std::vector<double> switch_rate;     ///< changes of sgn(s_eps) (as the controller saw it) per settled second [1/s]
  // The event windows (transients after impacts and reference jumps), apart.
  std::vector<double> tv_tau_events;       ///< total variation of tau per second inside the event windows [N m/s]
  std::vector<double> tv_tau_event_share;  ///< share of the run's total variation of tau inside the event windows, in [0, 1]
  std::vector<double> switch_rate_events;  ///< sgn(s_eps) changes per second inside the event windows [1/s]
  std::vector<double> tv_tau_total;        ///< total variation of tau per second over the whole run [N m/s]
  // Effort and bound.
  std::vector<double> tau_rms, tau_max;  ///< [N m]
  std::vector<double> f_max;             ///< max |f_sigma,i|: the run's bound B_i [N m] (reported, never optimised)
  double constraint_residual_max = 0.0;  ///< max |phi| over the samples [m]
  // Theorem 3 ultimate bound (SPEC section 5), checked at every sample inside the layer |s_i| <= eps:
  // from t_e, the first sample of each run of samples inside the layer (a sample outside it or any
  // event between two samples starts a new run), |q~_i(t)| <= |q~_i(t_e)| exp(-gamma (t - t_e)) + eps/gamma
  // (the envelope) and |dq~_i| <= gamma |q~_i| + eps, each up to kUltimateBoundTolerance of its limit.
  std::vector<double> ub_t_enter;        ///< first time |s_i| <= eps [s]; -1 if never
  std::vector<double> ub_held_share;     ///< share of the samples inside the layer where both bounds hold; 0 if none
  std::vector<double> ub_excess;         ///< largest |q~_i| - envelope over the samples inside the layer [rad] (< 0: the smallest margin); NaN if none
  std::vector<double> ub_excess_t;       ///< time of that sample [s]; -1 if none
  int switch_count = 0;
  int reference_event_count = 0;
  double settled_share = 0.0;            ///< share of samples inside settled windows
  double duration_s = 0.0;
  /// Smallest distance of a constraint switch from its nearest control sample
  /// [s]; NaN if no switch happened. A switch within a few us of a sample makes
  /// the closed loop depend on which side of the sample the impact lands.
  double min_switch_sample_distance_s = 0.0;
  int phases = 1;                        ///< number of reference phase offsets these metrics combine
};

/// What a metric holds.
enum class MetricShape {
  per_joint,  ///< one value per joint (CSV columns name1, name2, ...)
  per_axis,   ///< one value per end-effector axis (CSV columns name_x, name_y)
  real,       ///< one number
  count,      ///< one integer
};

/// How the runs at several reference phase offsets combine (combine_phases).
enum class MetricCombine {
  mean,            ///< the mean over the runs (RMS values, rates, shares)
  largest,         ///< the largest run's (maxima, bounds, counts)
  first,           ///< the first run's: the same in every run (the scenario's duration, its reference events)
  smallest_known,  ///< the smallest non-NaN value; NaN if NaN in every run
  latest_entry,    ///< the latest time, and -1 (never) if -1 in any run
  largest_excess,  ///< the largest non-NaN value, carrying its time (the next field); NaN if NaN in every run
  excess_time,     ///< the time of the largest excess: follows the field before it
  run_count,       ///< the number of runs
};

/// Which way a metric is better: a robust set's worst case (tuning's
/// worst_case) takes, of every metric the phases average, its worst member.
enum class MetricBetter { lower, higher, neither };

/// One metric of the table: exactly one of `vec`, `real`, `count` is set, as `shape` says.
struct MetricField {
  std::string_view name;  ///< CSV column stem and JSON key (summary.json's `metrics`)
  MetricShape shape;
  MetricCombine combine;
  MetricBetter better;
  std::vector<double> Metrics::*vec = nullptr;
  double Metrics::*real = nullptr;
  int Metrics::*count = nullptr;
  /// JSON: the object the key sits in ("" for `metrics` itself) and the key there ("": `name`).
  std::string_view json_group = {}, json_key = {};
  constexpr bool is_vector() const { return vec != nullptr; }
};

/// The metrics, in the order of every list of them (evaluations.csv's columns,
/// the record store's empty-vector mask). combine_phases, metrics_json, the
/// tuner's CSV columns and its robust sets' worst case are driven by it;
/// metrics.cpp checks at compile time that it names every member of Metrics.
inline constexpr MetricField kMetricFields[] = {
    {.name = "e_rms", .shape = MetricShape::per_joint, .combine = MetricCombine::mean, .better = MetricBetter::lower, .vec = &Metrics::e_rms},
    {.name = "e_max", .shape = MetricShape::per_joint, .combine = MetricCombine::largest, .better = MetricBetter::lower, .vec = &Metrics::e_max},
    {.name = "e_rms_settled", .shape = MetricShape::per_joint, .combine = MetricCombine::mean, .better = MetricBetter::lower,
     .vec = &Metrics::e_rms_settled},
    {.name = "e_max_settled", .shape = MetricShape::per_joint, .combine = MetricCombine::largest, .better = MetricBetter::lower,
     .vec = &Metrics::e_max_settled},
    {.name = "tv_tau", .shape = MetricShape::per_joint, .combine = MetricCombine::mean, .better = MetricBetter::lower, .vec = &Metrics::tv_tau},
    {.name = "hf_power_share", .shape = MetricShape::per_joint, .combine = MetricCombine::mean, .better = MetricBetter::lower,
     .vec = &Metrics::hf_power_share},
    {.name = "switch_rate", .shape = MetricShape::per_joint, .combine = MetricCombine::mean, .better = MetricBetter::lower,
     .vec = &Metrics::switch_rate},
    {.name = "tv_tau_events", .shape = MetricShape::per_joint, .combine = MetricCombine::mean, .better = MetricBetter::lower,
     .vec = &Metrics::tv_tau_events},
    {.name = "tv_tau_event_share", .shape = MetricShape::per_joint, .combine = MetricCombine::mean, .better = MetricBetter::lower,
     .vec = &Metrics::tv_tau_event_share},
    {.name = "switch_rate_events", .shape = MetricShape::per_joint, .combine = MetricCombine::mean, .better = MetricBetter::lower,
     .vec = &Metrics::switch_rate_events},
    {.name = "tv_tau_total", .shape = MetricShape::per_joint, .combine = MetricCombine::mean, .better = MetricBetter::lower,
     .vec = &Metrics::tv_tau_total},
    {.name = "tau_rms", .shape = MetricShape::per_joint, .combine = MetricCombine::mean, .better = MetricBetter::lower, .vec = &Metrics::tau_rms},
    {.name = "tau_max", .shape = MetricShape::per_joint, .combine = MetricCombine::largest, .better = MetricBetter::lower,
     .vec = &Metrics::tau_max},
    {.name = "f_max", .shape = MetricShape::per_joint, .combine = MetricCombine::largest, .better = MetricBetter::neither, .vec = &Metrics::f_max},
    {.name = "ub_t_enter", .shape = MetricShape::per_joint, .combine = MetricCombine::latest_entry, .better = MetricBetter::lower,
     .vec = &Metrics::ub_t_enter, .json_group = "ultimate_bound", .json_key = "t_enter"},
    {.name = "ub_held_share", .shape = MetricShape::per_joint, .combine = MetricCombine::mean, .better = MetricBetter::higher,
     .vec = &Metrics::ub_held_share, .json_group = "ultimate_bound", .json_key = "held_share"},
    {.name = "ub_excess", .shape = MetricShape::per_joint, .combine = MetricCombine::largest_excess, .better = MetricBetter::lower,
     .vec = &Metrics::ub_excess, .json_group = "ultimate_bound", .json_key = "excess_max"},
    {.name = "ub_excess_t", .shape = MetricShape::per_joint, .combine = MetricCombine::excess_time, .better = MetricBetter::neither,
     .vec = &Metrics::ub_excess_t, .json_group = "ultimate_bound", .json_key = "excess_max_t"},
    {.name = "ee_rms", .shape = MetricShape::per_axis, .combine = MetricCombine::mean, .better = MetricBetter::lower, .vec = &Metrics::ee_rms},
    {.name = "ee_max", .shape = MetricShape::per_axis, .combine = MetricCombine::largest, .better = MetricBetter::lower, .vec = &Metrics::ee_max},
    {.name = "ee_rms_settled", .shape = MetricShape::per_axis, .combine = MetricCombine::mean, .better = MetricBetter::lower,
     .vec = &Metrics::ee_rms_settled},
    {.name = "constraint_residual_max", .shape = MetricShape::real, .combine = MetricCombine::largest, .better = MetricBetter::lower,
     .real = &Metrics::constraint_residual_max},
    {.name = "switch_count", .shape = MetricShape::count, .combine = MetricCombine::largest, .better = MetricBetter::neither,
     .count = &Metrics::switch_count},
    {.name = "reference_event_count", .shape = MetricShape::count, .combine = MetricCombine::first, .better = MetricBetter::neither,
     .count = &Metrics::reference_event_count},
    {.name = "settled_share", .shape = MetricShape::real, .combine = MetricCombine::mean, .better = MetricBetter::neither,
     .real = &Metrics::settled_share},
    {.name = "duration_s", .shape = MetricShape::real, .combine = MetricCombine::first, .better = MetricBetter::neither,
     .real = &Metrics::duration_s},
    {.name = "min_switch_sample_distance_s", .shape = MetricShape::real, .combine = MetricCombine::smallest_known,
     .better = MetricBetter::higher, .real = &Metrics::min_switch_sample_distance_s},
    {.name = "phases", .shape = MetricShape::count, .combine = MetricCombine::run_count, .better = MetricBetter::neither,
     .count = &Metrics::phases},
};

/// The run's constraint-torque bound B_i = max |f_i| over the samples and just
/// after every event (the torque peaks right after an impact, between samples).
Vec run_bound(const Trace& trace);

/// Streaming metrics: fed the samples (in time order) and the events of one
/// run; nothing but tau's settled stretches is stored. The settled windows are
/// fixed up front from the reference's vertex times.
class MetricsAccumulator {
 public:
  /// @param window_starts reference vertex times [s] (t = 0 is always added);
  /// @param control_rate_hz sample rate, for the event-to-sample distance.
  /// @param n joints; @param task_dim axes of the end-effector metrics (2 or 3).
  MetricsAccumulator(int n, int task_dim, double gamma, double epsilon, double control_rate_hz, const MetricsOptions& opt,
                     std::vector<double> window_starts);
  /// Samples and events in time order: an event at t_k < t <= t_k+1 before sample k+1.
  void add_sample(const Sample& s);
  void add_event(const Event& e);
  Metrics finish() const;
  /// Whether a sample at time t lies in a settled window.
  bool settled(double t) const;

 private:
  int n_, d_;
  double gamma_, eps_, rate_;
  MetricsOptions opt_;
  std::vector<double> starts_;   // sorted window starts
  mutable std::size_t cursor_ = 0;
  // running sums
  std::size_t K_ = 0, nset_ = 0, pairs_set_ = 0, pairs_ev_ = 0;
  double t_first_ = 0.0, t_last_ = 0.0;
  bool have_prev_ = false, prev_settled_ = false;
  Vec prev_tau_, prev_se_;
  std::vector<double> e2_, e2s_, emax_, emaxs_, tv_set_, tv_ev_, sw_set_, sw_ev_, tau2_, taumax_, fmax_;
  // Ultimate bound: first entry, t_e (-1: outside the layer) and |q~(t_e)| of the current run inside the layer.
  std::vector<double> ub_enter_, ub_te_, ub_e0_, ub_excess_, ub_excess_t_;
  std::vector<std::size_t> ub_count_, ub_ok_;
  bool event_since_sample_ = false;
  void ultimate_bound(int i, double t, double e, double de, double s_abs);
  double ee2_[kMaxTaskDim] = {}, ee2s_[kMaxTaskDim] = {}, eemax_[kMaxTaskDim] = {};
  double phi_max_ = 0.0;
  int switches_ = 0, ref_events_ = 0;
  double min_dist_;
  std::vector<std::vector<double>> tau_settled_;  // per joint, settled samples in time order
  std::vector<std::size_t> stretch_start_;        // index of the first sample of each settled stretch
};

/// Metrics of a recorded trace: the settled windows start at t = 0 and at the
/// trace's reference events. `control_rate_hz` <= 0: taken from the samples.
/// @param gamma, epsilon controller gains for the ultimate-bound check.
Metrics compute_metrics(const Trace& trace, double gamma, double epsilon, const MetricsOptions& opt,
                        double control_rate_hz = 0.0);

/// Combine the metrics of runs at several reference phase offsets, each field
/// as kMetricFields says: means of the RMS, rate and share metrics, maxima of
/// the maxima, the smallest event-to-sample distance, the latest
/// ultimate-bound entry, the largest envelope excess (with its time). @pre
/// non-empty, all runs of one system (same vector sizes).
Metrics combine_phases(const std::vector<Metrics>& runs);

}  // namespace switchtune
