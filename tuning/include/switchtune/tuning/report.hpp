#pragma once
/// @file report.hpp
/// The tuner's report (as verification/report.cpp is the verifier's): the
/// per-setting results, summary.json, the result CSVs, the gains and tuned
/// scenario files, and the printed table. No search here, no verifier: the
/// program runs those and hands the results in.

#include <cstdint>
#include <cstdio>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "switchtune/core/verdict.hpp"
#include "switchtune/io/scenario.hpp"
#include "switchtune/tuning/plots.hpp"
#include "switchtune/tuning/robust_set.hpp"
#include "switchtune/tuning/tuner.hpp"

namespace switchtune::tuning {

/// The verifier's verdict on one gain set (accurate integrator, nominal trajectory).
struct VerifierCheck {
  Verdict verdict = Verdict::inconclusive;
  std::vector<Check> failed;
  std::string error;
  bool robust_active = false;  ///< the robust term acted on the checked trajectory (false: a VERIFIED is vacuous)
  /// The verdict as printed: a VERIFIED with the robust term silent is marked vacuous.
  std::string label() const {
    return std::string(to_string(verdict)) + (verdict == Verdict::verified && !robust_active ? " (vacuous: the robust term never acted)" : "");
  }
};

/// One sensor setting of a tuner run (ideal, encoder) and what came of it.
struct TuningSetting {
  double eval_duration_s = 0.0, cycles = 0.0;
  Scenario scenario;
  std::optional<RobustSet> robust;
  std::string label;  ///< ideal | encoder
  TuningRun run;
  VerifierCheck rec_check, ref_check;
  std::size_t recommended = 0;  ///< after the verifier's veto under --require verified
  bool verified_found = false;
};

/// What the report says about the run as a whole.
struct ReportInputs {
  std::string version;                   ///< the tuner's version
  std::string objective, chatter_metric;  ///< as given on the command line
  ObjectiveSpec spec;
  std::uint64_t seed = 1;
  int phases = 1, threads = 0;
  std::string resume_key;  ///< JSON text (resume_key_json)
  bool interrupted = false;
  double wall_s = 0.0;
};

/// The files of a tuner run but evaluations.csv (streamed from the record
/// files) and the figures, in the order they are written.
struct TuningReport {
  std::vector<std::pair<std::string, std::string>> files;  ///< pareto.csv, sweeps, grid, summary.json, then per setting the gains file and the tuned scenario
  std::vector<std::string> gains_files;                    ///< the names of the per-setting files among them
  std::vector<std::pair<std::string, std::string>> replays;  ///< per setting: label, the verifier command of the recorded verdict
};
TuningReport tuning_report(const std::vector<TuningSetting>& settings, const ReportInputs& in);

/// evaluations.csv of the settings' records (every setting's, in order),
/// streamed from the record files to `put` in pieces. summary.json holds the
/// FNV-1a of this text ("evaluations_fnv1a"), which --resume checks.
void stream_evaluations_csv(const std::vector<TuningSetting>& settings, const std::function<void(std::string_view)>& put);

/// Where the paper gains lie against the front, in words (docs/tuning.md).
std::string paper_point_wording(const TuningRun& run);
/// The printed table of one setting (recommendation, paper gains, moves,
/// sensitivity) on `out`.
void print_table(std::FILE* out, const TuningSetting& s, bool require_verified);

/// Progress on `out`: one line per stage change or every 2 s (0.2 s on a
/// terminal, `tty`, rewritten in place), with the stage's ETA where it has a budget.
std::function<void(const Progress&)> progress_printer(std::FILE* out, const std::string& label, bool tty);
/// The candidates the verifier tries when the recommendation does not verify
/// (--require verified): the feasible in-space records but `recommended`, by
/// objective, at most `most`.
std::vector<std::size_t> next_candidates(const TuningRun& run, std::size_t recommended, std::size_t most);
/// The figures' inputs: the settings that ran and the sweep curves.
PlotSpec plot_spec(const std::vector<TuningSetting>& settings);
/// What the tuner prints at the end, on `out`: each setting's table, the
/// files written to `out_dir`, the commands that give the recorded verdicts again.
void print_results(std::FILE* out, const std::vector<TuningSetting>& settings, const TuningReport& report, const std::string& out_dir,
                   bool require_verified, bool no_plots);

}  // namespace switchtune::tuning
