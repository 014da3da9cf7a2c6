// Results folders are whole or absent (issue 10, class 4): a run replaces its
// folder as a whole, never writes through a link, never replaces a folder it
// did not write, and of two concurrent writers one complete run remains.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <functional>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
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
using switchtune::ResultsFolder;
using switchtune::write_results_folder;

const std::string kSimulate = SWITCHTUNE_SIMULATE_EXE;
const std::string kVerifier = SWITCHTUNE_VERIFIER_EXE;

std::vector<std::string> names_in(const fs::path& dir) {
  std::vector<std::string> n;
  for (const auto& e : fs::directory_iterator(dir)) n.push_back(e.path().filename().string());
  std::sort(n.begin(), n.end());
  return n;
}

using switchtune::tuning::split_csv_line;

std::string thrown_by(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

TEST(ResultsFolderTest, ALaterRunReplacesTheWholeFolderStaleFilesGo) {
  TempDir tmp;
  const fs::path d = tmp / "r";
  write_results_folder(d.string(), {{"a.txt", "1"}, {"counterexample-x.yaml", "old"}});
  EXPECT_EQ(names_in(d), (std::vector<std::string>{kResultsMarker, "a.txt", "counterexample-x.yaml"}));
  write_results_folder(d.string(), {{"a.txt", "2"}});
  EXPECT_EQ(names_in(d), (std::vector<std::string>{kResultsMarker, "a.txt"})) << "the stale file of the earlier run is gone";
  EXPECT_EQ(read_text(d / "a.txt"), "2");
  EXPECT_EQ(names_in(tmp.path()), std::vector<std::string>{"r"}) << "no staging folder left beside it";
}

TEST(ResultsFolderTest, NeverReplacesAFolderItDidNotWriteNorWritesThroughALink) {
  TempDir tmp;
  // A folder holding someone's files is refused, untouched.
  fs::create_directories(tmp / "mine");
  { std::ofstream(tmp / "mine" / "precious.txt") << "keep"; }
  EXPECT_TRUE(matches(thrown_by([&] { write_results_folder((tmp / "mine").string(), {{"a", "b"}}); }),
                      "mine: the output folder exists and holds files that switchtune did not write"));
  EXPECT_EQ(names_in(tmp / "mine"), std::vector<std::string>{"precious.txt"});
  // The results folder itself a symbolic link: refused.
  fs::create_directories(tmp / "elsewhere");
  fs::create_directory_symlink(tmp / "elsewhere", tmp / "link");
  EXPECT_TRUE(matches(thrown_by([&] { write_results_folder((tmp / "link").string(), {{"a", "b"}}); }), "symbolic link"));
  EXPECT_TRUE(fs::is_empty(tmp / "elsewhere"));
  // A link planted inside an earlier results folder is never written through.
  write_results_folder((tmp / "r").string(), {{"trace.csv", "old"}});
  { std::ofstream(tmp / "victim.txt") << "victim"; }
  fs::remove(tmp / "r" / "trace.csv");
  fs::create_symlink(tmp / "victim.txt", tmp / "r" / "trace.csv");
  write_results_folder((tmp / "r").string(), {{"trace.csv", "new"}});
  EXPECT_EQ(read_text(tmp / "victim.txt"), "victim");
  EXPECT_FALSE(fs::is_symlink(tmp / "r" / "trace.csv"));
  EXPECT_EQ(read_text(tmp / "r" / "trace.csv"), "new");
  // A file where the folder should be.
  { std::ofstream(tmp / "file") << "x"; }
  EXPECT_TRUE(matches(thrown_by([&] { write_results_folder((tmp / "file").string(), {{"a", "b"}}); }), "file: exists and is not a folder"));
  // Names that are not plain file names.
  EXPECT_TRUE(matches(thrown_by([&] { write_results_folder((tmp / "s").string(), {{"../x", "b"}}); }), "not a plain file name"));
  EXPECT_FALSE(fs::exists(tmp / "x"));
  EXPECT_FALSE(fs::exists(tmp / "s"));
}

TEST(ResultsFolderTest, UncommittedFolderLeavesNothing) {
  TempDir tmp;
  {
    ResultsFolder f((tmp / "r").string());
    f.write("a", "1");
    EXPECT_TRUE(fs::exists(f.staging() + "/a"));
  }
  EXPECT_TRUE(fs::is_empty(tmp.path()));
}

// A streamed file is its pieces in order; a producer that throws leaves no
// file and, the folder not committed, nothing at all.
TEST(ResultsFolderTest, StreamedFileIsItsPiecesAndAFailingProducerLeavesNothing) {
  TempDir tmp;
  {
    ResultsFolder f((tmp / "r").string());
    f.write_streamed("a.csv", [](const ResultsFolder::PieceWriter& put) {
      put("t,x\n");
      put("");
      for (int k = 0; k < 3; ++k) put(std::to_string(k) + "," + std::to_string(k * k) + "\n");
    });
    f.commit();
  }
  std::ifstream in(tmp / "r" / "a.csv");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(text, "t,x\n0,0\n1,1\n2,4\n");
  TempDir tmp2;
  const std::string why = thrown_by([&] {
    ResultsFolder f((tmp2 / "r").string());
    f.write("before.csv", "1\n");
    f.write_streamed("a.csv", [](const ResultsFolder::PieceWriter& put) {
      put("half a row,");
      throw std::runtime_error("the producer failed");
    });
    f.commit();
  });
  EXPECT_EQ(why, "the producer failed");
  EXPECT_TRUE(fs::is_empty(tmp2.path())) << "no staging folder, no results folder";
  EXPECT_NE(thrown_by([&] {
              ResultsFolder f((tmp2 / "r").string());
              f.write_streamed("../escape", [](const ResultsFolder::PieceWriter& put) { put("x"); });
            }).find("not a plain file name"),
            std::string::npos);
  EXPECT_TRUE(fs::is_empty(tmp2.path()));
}

// Two writers and a reader on one folder: the reader, opening the folder once
// and both files inside it, never sees files of two runs.
TEST(ResultsFolderTest, ConcurrentWritersAReaderSeesOneCompleteSetAlways) {
  TempDir tmp;
  const std::string d = (tmp / "r").string();
  std::atomic<bool> stop{false};
  std::atomic<long> reads{0}, mixed{0}, failures{0};
  std::thread reader([&] {
    while (!stop.load()) {
      const int fd = ::open(d.c_str(), O_RDONLY | O_DIRECTORY);
      if (fd < 0) continue;
      auto read_at = [&](const char* name) {
        std::string s;
        const int f = ::openat(fd, name, O_RDONLY);
        if (f < 0) return std::string("(missing)");
        char buf[256];
        for (ssize_t n; (n = ::read(f, buf, sizeof buf)) > 0;) s.append(buf, static_cast<std::size_t>(n));
        ::close(f);
        return s;
      };
      const std::string a = read_at("a"), b = read_at("b");
      ::close(fd);
      ++reads;
      // A reader still inside the old folder while it is being removed can find a
      // file gone; it never finds a file of another run.
      if (a != b && a != "(missing)" && b != "(missing)") ++mixed;
    }
  });
  auto writer = [&](const std::string& tag) {
    for (int k = 0; k < 60; ++k) {
      const std::string v = tag + std::to_string(k);
      try {
        write_results_folder(d, {{"a", v}, {"b", v}});
      } catch (const std::exception&) {
        ++failures;
      }
    }
  };
  std::thread w1(writer, "one-"), w2(writer, "two-");
  w1.join(), w2.join();
  stop = true;
  reader.join();
  EXPECT_EQ(failures.load(), 0);
  EXPECT_GT(reads.load(), 0);
  EXPECT_EQ(mixed.load(), 0) << "of " << reads.load() << " reads";
  EXPECT_EQ(read_text(fs::path(d) / "a"), read_text(fs::path(d) / "b"));
  EXPECT_EQ(names_in(tmp.path()), std::vector<std::string>{"r"});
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

}  // namespace

// Issue 22: `--out ''` is bad input (exit 2, naming the option), not a run
// into the default results folder.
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
