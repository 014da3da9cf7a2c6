// Whole-program benchmarks: start a program as a child process (posix_spawn,
// stdin and stdout /dev/null, stderr to a file), wait for it (wait4); with
// run_program_measured, through the child_rusage helper, to learn the
// program's own peak resident set size (see bench/child_rusage.cpp for why a
// child's ru_maxrss read directly would include the benchmark process's).
#pragma once

#include <fcntl.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

extern char** environ;

namespace switchtune::bench {

struct ChildResult {
  bool exited = false;       // it ran and exited normally (code = its exit status)
  int code = -1;             // exit status, or the signal that ended it
  double peak_rss_mib = 0;   // run_program_measured: the program's own ru_maxrss
  std::string error;         // could not be started or measured
  std::string stderr_head;   // first line of its stderr

  bool ok(int also_ok = 0) const { return error.empty() && exited && (code == 0 || code == also_ok); }
  std::string describe() const {
    if (!error.empty()) return error;
    std::string s = exited ? "exit status " + std::to_string(code) : "killed by signal " + std::to_string(code);
    return stderr_head.empty() ? s : s + ": " + stderr_head;
  }
};

inline std::string first_line(const std::filesystem::path& file) {
  std::ifstream in(file);
  std::string line;
  std::getline(in, line);
  return line;
}

/// Run argv[0] (a path) with argv; wait for it.
inline ChildResult run_program(const std::vector<std::string>& argv, const std::filesystem::path& stderr_file) {
  ChildResult r;
  std::vector<char*> cargv;
  for (const std::string& a : argv) cargv.push_back(const_cast<char*>(a.c_str()));
  cargv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&fa, STDERR_FILENO, stderr_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, cargv[0], &fa, nullptr, cargv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) {
    r.error = "cannot start " + argv[0] + ": " + std::strerror(rc);
    return r;
  }
  int status = 0;
  rusage ru{};
  pid_t w;
  while ((w = wait4(pid, &status, 0, &ru)) < 0 && errno == EINTR) {
  }
  if (w < 0) {
    r.error = "wait4: " + std::string(std::strerror(errno));
    return r;
  }
  r.exited = WIFEXITED(status);
  r.code = r.exited ? WEXITSTATUS(status) : WTERMSIG(status);
  r.stderr_head = first_line(stderr_file);
  return r;
}

/// The same through the child_rusage helper (`helper`): also the program's peak RSS.
inline ChildResult run_program_measured(const std::string& helper, const std::vector<std::string>& argv,
                                        const std::filesystem::path& stderr_file) {
  const std::filesystem::path result_file = stderr_file.string() + ".rusage";
  std::filesystem::remove(result_file);
  std::vector<std::string> hargv{helper, result_file.string()};
  hargv.insert(hargv.end(), argv.begin(), argv.end());
  ChildResult h = run_program(hargv, stderr_file);
  if (!h.error.empty()) return h;
  ChildResult r;
  r.stderr_head = h.stderr_head;
  std::ifstream in(result_file);
  int exited = 0;
  long maxrss_kib = 0;
  if (!h.ok() || !(in >> exited >> r.code >> maxrss_kib)) {
    r.error = "child_rusage failed (" + h.describe() + ")";
    return r;
  }
  r.exited = exited == 1;
  r.peak_rss_mib = static_cast<double>(maxrss_kib) / 1024.0;  // Linux: KiB
  std::filesystem::remove(result_file);
  return r;
}

}  // namespace switchtune::bench
