#include "cli.hpp"

#include <csignal>
#include <cstdio>
#include <iostream>
#include <new>
#include <sstream>

#include "switchtune/io/integer_text.hpp"
#include "switchtune/io/strings.hpp"

namespace switchtune {

int guarded_main(const char* program, int argc, char** argv, int (*body)(int, char**)) {
  // Past a file-size limit (ulimit -f) a write then fails with EFBIG, reported
  // with the file's name and the program's I/O exit code, instead of SIGXFSZ
  // killing the process in the middle of a write with its staging folder left.
  std::signal(SIGXFSZ, SIG_IGN);
  try {
    return body(argc, argv);
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "error: %s: internal error: out of memory\n", program);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s: internal error: %s (please report it with the command line)\n", program, printable(e.what()).c_str());
  } catch (...) {
    std::fprintf(stderr, "error: %s: internal error: unknown exception (please report it with the command line)\n", program);
  }
  return kExitInternalError;
}

}  // namespace switchtune

namespace switchtune::cli {

int fail(ExitCode c, const std::string& message) {
  std::cerr << "error: " << printable(message) << "\n";
  return code(c);
}

std::optional<int> parse_seed(const std::string& flag, const std::string& text, std::uint64_t& out) {
  if (const auto why = parse_integer(text, out)) return fail(ExitCode::bad_input, flag + ": " + text + ": " + *why);
  return std::nullopt;
}

std::optional<int> parse(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // CLI11's message echoes the arguments: printed line by line, made printable.
    std::ostringstream out, err;
    const int rc = app.exit(e, out, err);
    std::cout << out.str();
    std::istringstream lines(err.str());
    for (std::string line; std::getline(lines, line);) std::cerr << printable(line) << "\n";
    return rc == 0 ? code(ExitCode::ok) : code(ExitCode::bad_input);
  }
  return std::nullopt;
}

std::optional<int> check_out_not_empty(const CLI::App& app, const std::string& out_dir, const std::string& default_folder) {
  if (app.count("--out") && out_dir.empty())
    return fail(ExitCode::bad_input, "--out: empty path: name a folder, or leave --out out for the default " + default_folder);
  return std::nullopt;
}

std::optional<int> check_output_folder(const std::string& dir) {
  try {
    check_results_folder(dir);
  } catch (const std::exception& e) {
    return fail(ExitCode::cannot_write, std::string("--out: ") + e.what());
  }
  return std::nullopt;
}

}  // namespace switchtune::cli
