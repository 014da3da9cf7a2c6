#pragma once
/// @file cli.hpp
/// The programs' shared command-line layer: one set of exit codes (README,
/// "Exit codes"), guarded_main (no exception leaves main), parse-or-exit,
/// and the checks every program makes on its output folder before any work. Only the programs include it; the libraries
/// report through exceptions and options' IsValid and never name a flag.

#include <CLI/CLI.hpp>

#include <cstdint>
#include <optional>
#include <string>

#include "switchtune/io/results_folder.hpp"

namespace switchtune {

/// Exit code of an unexpected internal error (an exception no input can cause
/// by design, out of memory): one line "error: PROGRAM: internal error: ..." on stderr.
inline constexpr int kExitInternalError = 70;
/// Runs a program's body so that no exception leaves main: anything that
/// escapes it is reported on one line and exits kExitInternalError. Ignores
/// SIGXFSZ: a write past a file-size limit fails (EFBIG) and is reported as an
/// I/O error instead of killing the program mid-write.
int guarded_main(const char* program, int argc, char** argv, int (*body)(int, char**));

}  // namespace switchtune

namespace switchtune::cli {

/// Exit codes of simulate, verifier, tuner and reproduce (one table in the README).
enum class ExitCode : int {
  ok = 0,
  negative_verdict = 1,   ///< verifier VIOLATED / a falsified run; tuner --require verified and nothing verified
  bad_input = 2,          ///< a bad option, scenario, gains or set file: one line on stderr, nothing written
  simulation_failed = 3,  ///< an integrator failure, NaN, singular configuration, event storm
  cannot_write = 4,       ///< the results folder cannot be written or replaced
  incomplete = 5,         ///< verifier INCONCLUSIVE; reproduce: a sub-run or a figure failed
  tool_missing = 6,       ///< reproduce: gnuplot missing
  internal_error = kExitInternalError,  ///< an exception no input should cause (guarded_main)
};
constexpr int code(ExitCode c) { return static_cast<int>(c); }
/// 128 + the signal number (130 SIGINT, 143 SIGTERM), the shell's convention.
constexpr int signal_code(int signal) { return 128 + signal; }

/// Prints "error: MESSAGE" on stderr, MESSAGE made printable (control
/// characters escaped: a value from a file cannot drive the terminal); @returns code(c).
int fail(ExitCode c, const std::string& message);

/// A seed given on the command line as `text` (option `flag`): a decimal
/// integer in [0, 2^64 - 1], nothing wrapped or clamped. @returns bad_input
/// with "FLAG: TEXT: why" printed, or nullopt with `out` set.
std::optional<int> parse_seed(const std::string& flag, const std::string& text, std::uint64_t& out);

/// Parses the command line. @returns the exit code if the program should stop
/// here (--help: ok, a parse error: bad_input, with CLI11's message), or
/// nullopt to go on.
std::optional<int> parse(CLI::App& app, int argc, char** argv);

/// `--out ''`: a given but empty folder is bad input (naming the option), not
/// a run into the default folder `default_folder`. @returns the exit code, or
/// nullopt if fine.
std::optional<int> check_out_not_empty(const CLI::App& app, const std::string& out_dir,
                                       const std::string& default_folder = "results/<scenario name>/...");

/// The results folder `dir` can be created or replaced (check_results_folder),
/// checked before any work. @returns cannot_write with the reason, or nullopt.
std::optional<int> check_output_folder(const std::string& dir);

}  // namespace switchtune::cli
