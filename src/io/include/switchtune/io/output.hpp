#pragma once
/// @file output.hpp
/// Result files. Every file is written atomically: to a temporary file in the
/// same folder, then renamed, so a failed or interrupted run leaves no
/// half-written file.

#include <nlohmann/json.hpp>

#include <atomic>
#include <functional>

#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "switchtune/core/gains.hpp"
#include "switchtune/core/metrics.hpp"
#include "switchtune/io/scenario.hpp"
#include "switchtune/core/trace.hpp"

namespace switchtune {

/// Appends `v` as the shortest decimal that reads back (std::from_chars,
/// strtod, std::stod) as the identical double (std::to_chars); integers print
/// as integers ("1", "-0"), non-finite values as "nan", "-nan" (sign bit
/// set), "inf", "-inf" — the spellings printf used. The number format of
/// trace.csv and events.csv.
void append_number(std::string& out, double v);

/// Threads stream_trace_csv uses by default: the machine's hardware threads.
std::size_t trace_csv_threads();
/// Rows per piece of stream_trace_csv by default (about 0.3 MB for 2 joints).
inline constexpr std::size_t kTraceCsvChunkRows = 256;
/// Header and rows of trace.csv (one row per control sample), handed to `put`
/// in order in pieces of `chunk_rows` rows (the first with the header),
/// formatted on up to `threads` threads with at most `threads` pieces in
/// flight: the memory is a few pieces whatever the trace's length, and the
/// writing overlaps the formatting. The pieces joined are the same text for
/// any arguments.
void stream_trace_csv(const Trace& trace, const std::function<void(std::string_view)>& put,
                      std::size_t threads = trace_csv_threads(), std::size_t chunk_rows = kTraceCsvChunkRows);
/// The whole text of trace.csv: stream_trace_csv's pieces joined.
std::string trace_csv(const Trace& trace, std::size_t threads = trace_csv_threads());
/// events.csv: t,kind,from,to,dq{i}_minus,dq{i}_plus,dqd{i}_minus,dqd{i}_plus.
std::string events_csv(const Trace& trace);
nlohmann::json metrics_json(const Metrics& m);
/// The gains as a JSON object, one key per gain of the gain table (gains.hpp).
nlohmann::json gains_json(const Gains& g);
/// summary.json of a simulate run.
nlohmann::json summary_json(const Scenario& sc, const SimulationResult& res, const Metrics& m, const Vec& bound);

/// Write several files so that either all of them appear or none: each goes
/// to a temporary name first; only when all are written are they renamed.
/// Creates `dir` if needed. @throws std::runtime_error naming the path on I/O failure.
/// Each file gets a fresh temporary name (mkstemp), is fsync'ed, then renamed;
/// failures name the file and the operating system's reason.
void write_files_atomically(const std::string& dir, const std::vector<std::pair<std::string, std::string>>& files);
/// SIGINT/SIGTERM: remove the temporary files and the unfinished results
/// folder being written and exit 130/143 (for programs with no search to
/// save; the tuner and the falsification stop their search instead).
void install_termination_cleanup();
/// While `flag` is non-null, SIGINT/SIGTERM set *flag and *signal instead of
/// exiting (for a search that stops at its next safe point and writes what it
/// found); null restores the clean-up-and-exit behaviour.
void defer_termination(std::atomic<bool>* flag, std::atomic<int>* signal);

/// Exit code of an unexpected internal error (an exception no input can cause
/// by design, out of memory): one line "error: PROGRAM: internal error: ..." on stderr.
inline constexpr int kExitInternalError = 70;
/// Runs a program's body so that no exception leaves main: anything that
/// escapes it is reported on one line and exits kExitInternalError. Ignores
/// SIGXFSZ: a write past a file-size limit fails (EFBIG) and is reported as an
/// I/O error instead of killing the program mid-write.
int guarded_main(const char* program, int argc, char** argv, int (*body)(int, char**));

/// The file every results folder holds: it marks a folder that a later run may
/// replace as a whole (see ResultsFolder).
inline constexpr const char* kResultsMarker = ".switchtune-results";

/// A results folder that is whole or absent. The run's files go into a fresh
/// private folder created beside the target (mkdtemp: mode 0700, new, so no
/// planted file or link can be in it); commit() fsyncs them and replaces the
/// target as a whole with one rename (renameat2 RENAME_EXCHANGE when the target
/// exists; the old folder is then removed). A reader sees the old complete set
/// or the new complete set, nothing else; of two concurrent writers the last
/// commit wins whole. Nothing is ever followed through a link inside the folder.
///
/// The target must be absent, an empty folder, or an earlier results folder
/// (holding kResultsMarker): a tool never replaces a folder it did not write.
/// Checked by the constructor, before any work. The staging folder is removed
/// if the object dies uncommitted and on SIGINT/SIGTERM (install_termination_cleanup).
/// @throws std::runtime_error naming the folder and the operating system's reason.
class ResultsFolder {
 public:
  explicit ResultsFolder(std::string dir);
  ~ResultsFolder();
  ResultsFolder(const ResultsFolder&) = delete;
  ResultsFolder& operator=(const ResultsFolder&) = delete;
  /// The private folder the run writes into (other programs may write there too).
  const std::string& staging() const { return staging_; }
  const std::string& target() const { return dir_; }
  /// One file into the staging folder (new name only; fsync'ed).
  void write(const std::string& name, const std::string& content);
  /// Receives the pieces of a streamed file, in order.
  using PieceWriter = std::function<void(std::string_view)>;
  /// One file whose text `produce` hands over piece by piece through its
  /// argument (new name only; fsync'ed). A failed write throws from the
  /// PieceWriter, naming the file; if `produce` throws, the partial file stays
  /// in the staging folder, which is discarded unless committed.
  void write_streamed(const std::string& name, const std::function<void(const PieceWriter&)>& produce);
  void commit();
  /// Remove the staging folder now (idempotent).
  void discard();

 private:
  std::string dir_, staging_;
  bool done_ = false;
  int slot_ = -1;  ///< where the signal handler finds the staging folder
};

/// Checks that `dir` could be a results folder (see ResultsFolder) without
/// creating anything. @returns the nearest existing folder above it (where
/// the missing folders and the staging folder will be created), checked
/// writable. @throws std::runtime_error naming the folder and reason.
std::string check_results_folder(const std::string& dir);

/// Write `files` as the whole content of the results folder `dir`.
void write_results_folder(const std::string& dir, const std::vector<std::pair<std::string, std::string>>& files);

}  // namespace switchtune
