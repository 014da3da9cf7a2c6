#pragma once
// The summaries reproduce reads from its sub-runs: simulate's summary.json,
// the verifier's report.json and the tuner's summary.json, each as a struct of
// the fields the report prints. A file that is not there is a sub-run that
// wrote nothing (the run table says why); a file that is there but lacks a
// key the report reads fails loudly (SummaryError), so that a renamed key is
// an error naming the file and the key, not a silent "n/a".
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "switchtune/core/gains.hpp"
#include "switchtune/core/verdict.hpp"

namespace switchtune::reproduce {

/// A summary file that is there but unreadable: not JSON, a key missing, or a
/// value of another type. what() names the file and the key.
class SummaryError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Numbers the programs write as null where they are not finite (a failed
// evaluation, no knee) are read as NaN; the report prints them "n/a".

/// simulate's summary.json.
struct SimulationSummary {
  std::string controller_type;
  Gains gains;  ///< the scenario's controller gains, by the gain table's keys
  std::vector<double> e_rms_settled, e_max, tv_tau, switch_rate, tau_max, f_max;  ///< per joint
};

/// A reference event of the nominal trajectory that is not a switch.
struct ReferenceEventRow {
  double t = 0.0;
  int from_leg = 0, to_leg = 0;
  double v_minus = 0.0, v_plus = 0.0, dv = 0.0, dqd_jump = 0.0;
};

/// The verifier's report.json.
struct VerifierSummary {
  double seed = 0.0;
  Verdict verdict = Verdict::inconclusive;
  std::vector<Check> violated_checks;
  bool mb_ge_bound_holds = false;
  std::vector<double> mb, bound_max;  ///< MB_i and the largest B_i
  /// trajectories[0].reference_events; nullopt if the report holds no trajectory.
  std::optional<std::vector<ReferenceEventRow>> nominal_reference_events;
};

/// An evaluation of the tuner's summary (the paper's point, the recommendation).
struct TunerPoint {
  double gamma = 0.0, epsilon = 0.0, track = 0.0, chatter = 0.0;
  std::vector<double> e_rms_settled, tv_tau, tau_max, f_max;
  Verdict verdict = Verdict::inconclusive;  ///< the verifier's (accurate integrator, nominal trajectory)
};

/// The best front point at no worse tracking (or chatter) than the paper's.
struct TunerNeighbour {
  double track = 0.0, chatter = 0.0, gamma = 0.0, epsilon = 0.0;
};

/// One move of the paper's point (a gain times a factor) and its effect.
struct TunerMove {
  std::string parameter;
  double factor = 0.0, value = 0.0, d_track = 0.0, d_chatter = 0.0;
};

/// One setting (sensor model) of the tuner's summary.json.
struct TunerSetting {
  std::string sensors, scenario_name;
  TunerPoint paper, recommended;
  std::string rule;                   ///< the recommendation's rule (knee, lowest objective)
  std::vector<std::string> at_bound;  ///< the recommendation's gains at a bound
  std::string wording;                ///< the tuner's sentence on the paper's point
  double knee_d_track = 0.0, knee_d_chatter = 0.0, scaled_distance_to_knee = 0.0;
  std::optional<TunerNeighbour> best_at_its_tracking, best_at_its_chatter;
  std::vector<TunerMove> moves;
};

/// The tuner's summary.json.
struct TunerSummary {
  double seed = 0.0;
  std::vector<TunerSetting> settings;
};

/// Parse `text`, the contents of `file` (named in the errors).
/// @throws SummaryError naming `file` and the missing or mistyped key.
SimulationSummary parse_simulation_summary(const std::string& text, const std::string& file);
VerifierSummary parse_verifier_report(const std::string& text, const std::string& file);
TunerSummary parse_tuner_summary(const std::string& text, const std::string& file);

/// The summary at `path`, or nullopt if there is no file (the sub-run wrote
/// nothing). `file` names it in the errors. @throws SummaryError as above.
std::optional<SimulationSummary> read_simulation_summary(const std::string& path, const std::string& file);
std::optional<VerifierSummary> read_verifier_report(const std::string& path, const std::string& file);
std::optional<TunerSummary> read_tuner_summary(const std::string& path, const std::string& file);

}  // namespace switchtune::reproduce
