#pragma once
// Helpers shared by the tests that run the command-line programs: temporary
// folders, file I/O, running a program with its output captured, regex match.
#include <gtest/gtest.h>
#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cctype>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace switchtune_test {

namespace fs = std::filesystem;

inline std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline void write_text(const fs::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << text;
}

inline testing::AssertionResult matches(const std::string& text, const std::string& re) {
  if (std::regex_search(text, std::regex(re))) return testing::AssertionSuccess();
  return testing::AssertionFailure() << "\"" << text << "\" does not match /" << re << "/";
}

/// A fresh temporary folder per test, removed at the end.
class TempDir {
 public:
  TempDir() {
    const auto* info = testing::UnitTest::GetInstance()->current_test_info();
    std::string name = std::string(info->test_suite_name()) + "-" + info->name();
    for (char& c : name)
      if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
    static int counter = 0;
    path_ = fs::temp_directory_path() /
            ("switchtune-" + name + "-" + std::to_string(::getpid()) + "-" + std::to_string(++counter));
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  const fs::path& path() const { return path_; }
  fs::path operator/(const std::string& s) const { return path_ / s; }

 private:
  fs::path path_;
};

struct CliResult {
  int rc = -1;
  std::string out, err;
};

inline std::string quoted(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += (c == '\'') ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

/// Run `exe` with the arguments; stdout/stderr go to files in `tmp`.
inline CliResult run_command(const std::string& exe, const TempDir& tmp, const std::vector<std::string>& args) {
  static int counter = 0;
  const std::string tag = std::to_string(++counter);
  // Built with append(): `"literal" + std::string&&` trips a GCC 12 -Wrestrict false positive.
  std::string out_name = "stdout", err_name = "stderr";
  out_name.append(tag).append(".txt");
  err_name.append(tag).append(".txt");
  const fs::path out = tmp / out_name, err = tmp / err_name;
  std::string cmd = quoted(exe);
  for (const auto& a : args) cmd.append(" ").append(quoted(a));
  cmd.append(" > ").append(quoted(out.string())).append(" 2> ").append(quoted(err.string()));
  const int status = std::system(cmd.c_str());
  CliResult r;
  r.rc = (status != -1 && WIFEXITED(status)) ? WEXITSTATUS(status) : -1;
  r.out = read_text(out);
  r.err = read_text(err);
  return r;
}

/// Starts `exe args` (stdout to /dev/null, stderr to the file `err`), sends it
/// `sig` as soon as its stderr contains `needle` (waiting up to 60 s) and waits
/// for it. @returns its wait status, or -1 if the text never appeared (the
/// program is then killed).
inline int signal_when_stderr_shows(const std::string& exe, const std::vector<std::string>& args, const fs::path& err,
                                    const std::string& needle, int sig) {
  const pid_t pid = fork();
  if (pid < 0) return -1;
  if (pid == 0) {
    const int devnull = ::open("/dev/null", O_WRONLY), e = ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(devnull, 1), dup2(e, 2);
    std::vector<char*> argv{const_cast<char*>(exe.c_str())};
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(exe.c_str(), argv.data());
    _exit(127);
  }
  bool sent = false;
  for (int k = 0; k < 3000 && !sent; ++k) {
    if (read_text(err).find(needle) != std::string::npos) {
      kill(pid, sig);
      sent = true;
    } else {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
  if (!sent) kill(pid, SIGKILL);
  int st = 0;
  waitpid(pid, &st, 0);
  return sent ? st : -1;
}

}  // namespace switchtune_test
