#pragma once
/// @file output.hpp
/// Result files. Every file is written atomically: to a temporary file in the
/// same folder, then renamed, so a failed or interrupted run leaves no
/// half-written file.

#include <nlohmann/json.hpp>

#include <string>
#include <utility>
#include <vector>

#include "switchtune/metrics.hpp"
#include "switchtune/scenario.hpp"
#include "switchtune/trace.hpp"

namespace switchtune {

/// Header and rows of trace.csv (one row per control sample).
std::string trace_csv(const Trace& trace);
/// events.csv: t,kind,from,to,dq{i}_minus,dq{i}_plus,dqd{i}_minus,dqd{i}_plus.
std::string events_csv(const Trace& trace);
nlohmann::json metrics_json(const Metrics& m);
/// summary.json of a simulate run.
nlohmann::json summary_json(const Scenario& sc, const SimulationResult& res, const Metrics& m, const Vec& bound);

/// Write several files so that either all of them appear or none: each goes
/// to a temporary name first; only when all are written are they renamed.
/// Creates `dir` if needed. @throws std::runtime_error naming the path on I/O failure.
/// Each file gets a fresh temporary name (mkstemp), is fsync'ed, then renamed;
/// failures name the file and the operating system's reason.
void write_files_atomically(const std::string& dir, const std::vector<std::pair<std::string, std::string>>& files);
/// SIGINT/SIGTERM: remove the temporary files being written and exit 130/143
/// (for programs with no search to save; the tuner stops its search instead).
void install_termination_cleanup();

}  // namespace switchtune
