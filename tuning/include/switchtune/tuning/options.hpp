#pragma once
/// @file options.hpp
/// The tuner's command line as data, and what it asks for: the scenarios
/// (one per sensor setting), the parameter space (--tune, --fix, --bounds),
/// the objective, the search options, and the resume key (what must match
/// for --resume). The messages name the option a value came from: this is
/// the model of the `tuner` command line, which the program fills with CLI11.

#include <cstdint>
#include <atomic>
#include <cstddef>
#include <string>
#include <vector>

#include "switchtune/tuning/report.hpp"
#include "switchtune/tuning/tuner.hpp"

namespace switchtune::tuning {

/// The tuner's options as given (defaults as `tuner --help` shows them).
struct TunerRequest {
  std::string scenario_path, tune_list = "gamma,epsilon,kd,eta,mb", objective = "weighted", weights, algorithm = "GN_DIRECT_L",
              local_alg = "LN_BOBYQA", chatter_metric = "tv_tau", require, robust, resume_dir, out_dir, moea = "nsga2";
  std::vector<std::string> fixes, bounds, sets;
  double max_track = 0.0;   ///< --max-track: mean settled RMS joint error bound [rad]
  double max_torque = 0.0;  ///< --max-torque: bound on max |tau_i| [N m]
  double time_limit = 0.0;  ///< --time-limit: wall time of the whole run [s] (0 = none)
  long max_evals = 600;
  std::uint64_t seed = 1;
  std::string seed_text = "1";  ///< --seed as given (the program reads it into seed)
  int threads = 0, phases = 1, grid_n = 20, sweep_n = 15, moea_population = 32;
  bool paper_study = false, quick = false, no_plots = false;
  /// Which options were given (a default that --paper-study or --quick changes, or an optional bound).
  bool given_tune = false, given_max_evals = false, given_grid = false, given_sweep = false, given_max_track = false,
       given_max_torque = false, given_out = false;
};

/// A tuner run ready to start: its settings (scenario, label, robust set),
/// the options of every setting's search, the resume key and the output folder.
struct TunerSetup {
  std::vector<TuningSetting> settings;
  TunerOptions base;
  std::string resume_key;  ///< JSON text
  std::string out_dir;
};

/// Checks the request and builds the run; `stop` is the search's stop flag.
/// Reads --resume's summary.json and evaluations.csv. Does not check the
/// output folder. @throws InputError naming the option and the value.
TunerSetup prepare_tuning(const TunerRequest& req, const std::atomic<bool>* stop);

/// The search of one setting on whole reference cycles (SPEC section 7): the
/// fast integrator, on the scenario or on each member of its robust set.
/// Sets `s.eval_duration_s` and `s.cycles`.
TuningRun run_setting(TuningSetting& s, const TunerOptions& o);

/// Largest evaluations.csv that --resume reads [bytes] (a row of a 2-joint
/// arm is about 1.8 kB: some 290 000 evaluations); its summary.json is held
/// to kMaxInputFileBytes.
inline constexpr std::size_t kMaxResumeRecordBytes = std::size_t{512} << 20;

/// A library message that opens with an option's field name ("max_evals: -5:
/// must be in [0, 10000000]", TunerOptions::IsValid, ObjectiveSpec::IsValid)
/// with the tuner's flag in its place ("--max-evals: -5: ..."); any other
/// message as it is.
std::string with_flag(const std::string& message);

/// "ideal" for exact sensors, else "encoder".
std::string sensors_label(const Scenario& sc);

}  // namespace switchtune::tuning
