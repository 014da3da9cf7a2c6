// The results folder as the programs use it, run as processes: two simulate
// runs on one --out leave one complete run, a foreign folder is refused before
// any work, relative and default output folders are created in the working
// folder, a file-size limit is an I/O error with nothing left behind, and an
// empty --out is bad input. The folder itself: test_results_folder.cpp.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli_support.hpp"
#include "switchtune/io/output.hpp"
#include "switchtune/tuning/objective.hpp"
#include "test_support.hpp"

namespace {

using namespace switchtune_test;
namespace fs = std::filesystem;
using switchtune::kResultsMarker;
using switchtune::split_csv_line;

const std::string kSimulate = SWITCHTUNE_SIMULATE_EXE;
const std::string kVerifier = SWITCHTUNE_VERIFIER_EXE;

std::vector<std::string> names_in(const fs::path& dir) {
  std::vector<std::string> n;
  for (const auto& e : fs::directory_iterator(dir)) n.push_back(e.path().filename().string());
  std::sort(n.begin(), n.end());
  return n;
}

// Two simulate processes with different gains, one --out: the folder holds one
// complete run (trace.csv's gamma column matches summary.json's gamma).
TEST(ResultsFolderTest, TwoSimulateProcessesOneFolderHoldsOneCompleteRun) {
  TempDir tmp;
  const fs::path out = tmp / "o";
  for (int trial = 0; trial < 6; ++trial) {
    std::vector<pid_t> pids;
    for (const char* gamma : {"7", "13"}) {
      const pid_t pid = fork();
      ASSERT_GE(pid, 0);
      if (pid == 0) {
        const int devnull = ::open("/dev/null", O_WRONLY);
        dup2(devnull, 1), dup2(devnull, 2);
        execl(kSimulate.c_str(), kSimulate.c_str(), "--quiet", "--set", "simulation.integrator=fast", "--set", "simulation.duration_s=0.3",
              "--set", (std::string("controller.gamma=") + gamma).c_str(), "--out", out.c_str(), static_cast<char*>(nullptr));
        _exit(127);
      }
      pids.push_back(pid);
    }
    for (pid_t p : pids) {
      int st = 0;
      waitpid(p, &st, 0);
      ASSERT_TRUE(WIFEXITED(st));
      EXPECT_EQ(WEXITSTATUS(st), 0) << "trial " << trial;
    }
    const nlohmann::json s = nlohmann::json::parse(read_text(out / "summary.json"));
    const double gamma = s["scenario"]["controller"]["gamma"].get<double>();
    // s1 = de1 + gamma * e1 in every row of trace.csv: recover gamma from a row with e1 != 0.
    const auto lines = lines_of(read_text(out / "trace.csv"));
    ASSERT_GE(lines.size(), 3u);
    const std::vector<std::string> head = split_csv_line(lines[0]);
    auto col = [&](const std::string& n) { return static_cast<std::size_t>(std::find(head.begin(), head.end(), n) - head.begin()); };
    bool checked = false;
    for (std::size_t i = 1; i < lines.size() && !checked; ++i) {
      const std::vector<std::string> f = split_csv_line(lines[i]);
      const double e1 = std::stod(f[col("e1")]), de1 = std::stod(f[col("dq1")]) - std::stod(f[col("dqd1")]), s1 = std::stod(f[col("s1")]);
      if (std::abs(e1) < 1e-5) continue;
      EXPECT_NEAR((s1 - de1) / e1, gamma, 1e-3 * gamma) << "trial " << trial << ": trace.csv and summary.json are from different runs";
      checked = true;
    }
    EXPECT_TRUE(checked);
    EXPECT_EQ(names_in(tmp.path()).front(), "o") << "no staging folder left";
  }
}

TEST(ResultsFolderTest, CommandsRefuseAForeignFolderBeforeAnyWork) {
  TempDir tmp;
  fs::create_directories(tmp / "mine");
  { std::ofstream(tmp / "mine" / "notes.txt") << "keep"; }
  for (const std::string& exe : {kSimulate, kVerifier}) {
    const CliResult r = run_command(exe, tmp, {"--set", "simulation.duration_s=1000", "--out", (tmp / "mine").string()});
    EXPECT_EQ(r.rc, 4) << exe << ": " << r.err;
    EXPECT_TRUE(matches(r.err, "^error: --out: .*mine: the output folder exists and holds files that switchtune did not write")) << r.err;
    EXPECT_EQ(names_in(tmp / "mine"), std::vector<std::string>{"notes.txt"});
  }
}

// From an empty working folder, a relative --out whose folders do not exist
// yet ("a/b/out"), and the default results/<scenario>/... folder, are created
// there (they used to exit 4 with "a is not a folder": the nearest existing
// folder was looked for among the path's own ancestors only).
TEST(ResultsFolderTest, ARelativeOutputFolderIsCreatedInTheWorkingFolder) {
  const std::vector<std::pair<std::string, std::string>> runs{
      {SWITCHTUNE_SIMULATE_EXE, "--quiet --set simulation.integrator=fast --set simulation.duration_s=0.3"},
      {SWITCHTUNE_VERIFIER_EXE, "--quiet --trajectories 0 --set simulation.duration_s=0.5"},
      {SWITCHTUNE_TUNER_EXE, "--quick --no-plots --max-evals 5 --grid 2 --sweep 2"}};
  for (const auto& [exe, args] : runs) {
    for (const std::string out : {" --out a/b/out", ""}) {
      TempDir tmp;
      fs::create_directories(tmp / "work");
      const CliResult r = run_command("/bin/bash", tmp, {"-c", "cd " + quoted((tmp / "work").string()) + " && exec " + quoted(exe) + " " + args + out});
      EXPECT_TRUE(r.rc == 0 || r.rc == 1) << exe << out << ": " << r.err;  // 1: a verdict or requirement, not an I/O error
      const std::vector<std::string> top = names_in(tmp / "work");
      EXPECT_EQ(top, std::vector<std::string>{out.empty() ? "results" : "a"}) << exe << out;
      if (!out.empty()) {
        EXPECT_TRUE(fs::exists(tmp / "work/a/b/out" / kResultsMarker)) << exe;
      }
    }
  }
}

// A file-size limit (ulimit -f, as a quota would) makes a write fail: each
// program reports the file and exits 4 (cannot write results), with neither
// the results folder nor its staging folder left; SIGXFSZ does not kill it
// mid-write. The tuner meets the limit first in its record file (the
// evaluations it keeps on disk), the others in their results.
TEST(ResultsFolderTest, AFileSizeLimitIsAnIoErrorWithNothingLeftBehind) {
  const std::vector<std::pair<std::string, std::string>> runs{
      {SWITCHTUNE_SIMULATE_EXE, "--quiet --set simulation.integrator=fast"},
      {SWITCHTUNE_VERIFIER_EXE, "--quiet"},
      {SWITCHTUNE_TUNER_EXE, "--quick --no-plots"}};
  for (const auto& [exe, args] : runs) {
    TempDir tmp;
    fs::create_directories(tmp / "work");
    const std::string out = (tmp / "work" / "out").string();
    // 64 KiB: under a paper cycle's trace, the verifier's report and 100 evaluations.
    const CliResult r = run_command("/bin/bash", tmp, {"-c", "ulimit -f 64; exec " + quoted(exe) + " " + args + " --out " + quoted(out)});
    EXPECT_EQ(r.rc, 4) << exe << ": " << r.err;
    EXPECT_TRUE(matches(r.err, "(^|\n)error: [^\n]*File too large")) << exe << ": " << r.err;  // after any progress lines
    EXPECT_EQ(names_in(tmp / "work"), std::vector<std::string>{}) << exe << ": the results or their staging folder were left";
  }
}

// `--out ''` is bad input (exit 2, naming the option), not a run into the
// default results folder.
TEST(ResultsFolderTest, EmptyOutIsBadInputForEveryProgram) {
  for (const std::string& exe : {std::string(SWITCHTUNE_SIMULATE_EXE), std::string(SWITCHTUNE_VERIFIER_EXE), std::string(SWITCHTUNE_TUNER_EXE)}) {
    TempDir tmp;
    const std::string cmd = "cd " + quoted(tmp.path().string()) + " && " + quoted(exe) + " --out '' > out.txt 2> err.txt";
    const int status = std::system(cmd.c_str());
    ASSERT_TRUE(status != -1 && WIFEXITED(status)) << exe;
    EXPECT_EQ(WEXITSTATUS(status), 2) << exe;
    const std::string err = read_text(tmp / "err.txt");
    EXPECT_TRUE(matches(err, "^error: --out: empty path")) << exe << ": " << err;
    EXPECT_FALSE(fs::exists(tmp / "results")) << exe << ": wrote into the default folder";
  }
}

}  // namespace
