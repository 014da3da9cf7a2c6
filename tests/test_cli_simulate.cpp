// The `simulate` command line (src/apps/simulate.cpp), run as a process: exit
// codes, the one-line error messages of bad input, result files and their
// columns, determinism of the written results, simulation failures, resource
// limits and SIGTERM while writing.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "switchtune/core/simulator.hpp"
#include "switchtune/io/output.hpp"
#include "switchtune/io/scenario.hpp"
#include "cli_support.hpp"
#include "scenario_bad_cases.hpp"
#include "test_support.hpp"

namespace {

using namespace switchtune;
using namespace switchtune_test;
namespace fs = std::filesystem;

const std::string kSourceDir = SWITCHTUNE_SOURCE_DIR;
const std::string kSimulate = SWITCHTUNE_SIMULATE_EXE;

/// Run `simulate` with the arguments; stdout/stderr go to files in `tmp`.
CliResult run_simulate(const TempDir& tmp, const std::vector<std::string>& args) { return run_command(kSimulate, tmp, args); }

std::vector<std::string> split(const std::string& line, char sep) {
  std::vector<std::string> out;
  std::string cur;
  std::istringstream in(line);
  while (std::getline(in, cur, sep)) out.push_back(cur);
  if (!line.empty() && line.back() == sep) out.emplace_back();
  return out;
}

bool dir_is_empty_or_missing(const fs::path& p) { return !fs::exists(p) || fs::is_empty(p); }

// ---------------------------------------------------------------------------
// The simulate CLI
// ---------------------------------------------------------------------------

class CliBadInputTest : public testing::TestWithParam<BadCase> {};

TEST_P(CliBadInputTest, ExitCode2OneLineMessageAndNoFiles) {
  const BadCase& c = GetParam();
  TempDir tmp;
  const auto [text, re] = bad_text(c);
  ASSERT_FALSE(text.empty());
  write_text(tmp / "bad.yaml", text);
  const fs::path out = tmp / "out";
  const CliResult r = run_simulate(tmp, {(tmp / "bad.yaml").string(), "--out", out.string(), "--quiet"});
  EXPECT_EQ(r.rc, 2) << r.err;
  const auto lines = lines_of(r.err);
  ASSERT_EQ(lines.size(), 1u) << "stderr: " << r.err;
  EXPECT_TRUE(matches(lines[0], "^error: " + std::regex_replace((tmp / "").string(), std::regex("[.^$|()\\[\\]{}*+?\\\\]"),
                                                                  "\\$&") +
                                    re));
  EXPECT_TRUE(dir_is_empty_or_missing(out)) << "bad input must not write results";
}

INSTANTIATE_TEST_SUITE_P(CliTest, CliBadInputTest, testing::ValuesIn(kBadCases),
                         [](const testing::TestParamInfo<BadCase>& i) { return std::string(i.param.name); });

TEST(CliTest, BadOverridesAndArgumentsGiveExitCode2) {
  TempDir tmp;
  const fs::path out = tmp / "out";
  struct Case {
    std::vector<std::string> args;
    const char* regex;
  };
  const std::vector<Case> cases{
      {{"--set", "controller.gamma=-1"}, "^error: --set: controller\\.gamma: -1: must be > 0$"},
      {{"--set", "controller.gama=3"}, "^error: --set: controller\\.gama: unknown field.*did you mean 'controller\\.gamma'"},
      {{"--set", "simulation.control_rate_hz=0"}, "^error: --set: simulation\\.control_rate_hz: 0: must be > 0$"},
      {{"--set", "environment.restitution=1.5"}, "^error: --set: environment\\.restitution: 1\\.5: must be 0 on the bilateral guide \\(e > 0 needs a unilateral contact model, SPEC section 2\\)$"},
      {{"--set", "simulation.rtol=1e-30"}, "^error: --set: simulation\\.rtol: 1e-30: must be in \\[1e-14, 1\\)$"},
      {{"--set", "initial.q_rad=[0.5,0.5]"}, "^error: --set: initial\\.q_rad: \\(0\\.5, 0\\.5\\): puts the end effector at .* m off the constraint of sigma = 1"},
      {{"--set", "initial.dq_rad_per_s=[1,0]"}, "^error: --set: initial\\.dq_rad_per_s: \\(1, 0\\): moves the end effector off the constraint"},
      {{"--set", "controller.type=pid"}, "^error: --set: controller\\.type: pid: unknown value"},
      {{(tmp / "missing.yaml").string()}, "missing\\.yaml: cannot open the scenario file"},
      {{"--bogus-option"}, "bogus-option"},
  };
  for (const Case& c : cases) {
    std::vector<std::string> args = c.args;
    args.insert(args.end(), {"--out", out.string(), "--quiet"});
    const CliResult r = run_simulate(tmp, args);
    SCOPED_TRACE(args.front() + " " + (args.size() > 1 ? args[1] : ""));
    EXPECT_EQ(r.rc, 2) << r.err;
    const auto lines = lines_of(r.err);
    if (args.front() == "--bogus-option") {
      EXPECT_TRUE(matches(r.err, c.regex));  // CLI11's own message (two lines, with a --help hint)
    } else {
      ASSERT_EQ(lines.size(), 1u) << r.err;
      EXPECT_TRUE(matches(lines[0], c.regex));
    }
    EXPECT_TRUE(dir_is_empty_or_missing(out));
  }
}

TEST(CliTest, OutputFilesHaveDocumentedColumnsAndSummary) {
  TempDir tmp;
  const fs::path out = tmp / "out";
  const CliResult r = run_simulate(tmp, {"--out", out.string(), "--quiet"});
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_TRUE(r.out.empty()) << "--quiet prints nothing: " << r.out;
  EXPECT_TRUE(r.err.empty()) << r.err;
  for (const char* f : {"trace.csv", "events.csv", "summary.json"}) EXPECT_TRUE(fs::is_regular_file(out / f)) << f;
  // No temporary files left behind by the atomic write: only the results-folder marker is hidden,
  // and no staging folder is left beside the results folder.
  for (const auto& e : fs::directory_iterator(out))
    if (e.path().filename() != switchtune::kResultsMarker) {
      EXPECT_NE(e.path().filename().string().front(), '.') << "left over: " << e.path();
    }
  EXPECT_TRUE(fs::is_regular_file(out / switchtune::kResultsMarker));
  for (const auto& e : fs::directory_iterator(tmp.path())) EXPECT_NE(e.path().filename().string().front(), '.') << "left over: " << e.path();

  // trace.csv
  const auto trace = lines_of(read_text(out / "trace.csv"));
  ASSERT_GE(trace.size(), 2u);
  EXPECT_EQ(trace[0].rfind("t,sigma,q1,q2,dq1,dq2,qd1", 0), 0u) << trace[0];
  const auto cols = split(trace[0], ',');
  for (const char* c : {"t", "sigma", "q1", "q2", "dq1", "dq2", "qd1", "qd2", "e1", "e2", "s1", "s2", "se1", "se2", "Bhat1",
                        "Bhat2", "tau1", "tau2", "f1", "f2", "lambda", "x", "y", "xd", "yd", "V"})
    EXPECT_NE(std::find(cols.begin(), cols.end(), c), cols.end()) << "trace.csv has no column " << c;
  // A planar robot's task-space columns are x, y (xd, yd) in this place, and no z.
  const std::string task_tail = ",sem1,sem2,lambda,lambda2,x,y,xd,yd,phi,V";
  ASSERT_GE(trace[0].size(), task_tail.size());
  EXPECT_EQ(trace[0].substr(trace[0].size() - task_tail.size()), task_tail) << trace[0];
  for (const char* c : {"z", "zd"}) EXPECT_EQ(std::find(cols.begin(), cols.end(), c), cols.end()) << c;
  EXPECT_EQ(trace.size(), 1u + 8334u) << "one row per control sample, t = 0 .. 8.333 s";
  for (std::size_t i = 1; i < trace.size(); ++i)
    ASSERT_EQ(split(trace[i], ',').size(), cols.size()) << "row " << i;
  EXPECT_EQ(std::stod(split(trace.back(), ',')[0]), 8.333);

  // events.csv
  const auto events = lines_of(read_text(out / "events.csv"));
  ASSERT_GE(events.size(), 1u);
  EXPECT_EQ(events[0].rfind("t,kind,from,to,dq1_minus,", 0), 0u) << events[0];
  const auto ecols = split(events[0], ',');
  for (const char* c : {"dq1_minus", "dq2_minus", "dq1_plus", "dq2_plus", "dqd1_minus", "dqd2_minus", "dqd1_plus", "dqd2_plus"})
    EXPECT_NE(std::find(ecols.begin(), ecols.end(), c), ecols.end()) << "events.csv has no column " << c;

  // summary.json
  nlohmann::json j;
  ASSERT_NO_THROW(j = nlohmann::json::parse(read_text(out / "summary.json")));
  ASSERT_TRUE(j.contains("scenario"));
  EXPECT_EQ(j["scenario"]["controller"]["gamma"].get<double>(), 10.0);
  EXPECT_EQ(j["scenario"]["controller"]["epsilon"].get<double>(), 0.01);
  EXPECT_EQ(j["scenario"]["controller"]["type"], "robust_adaptive");
  EXPECT_EQ(j["scenario"]["simulation"]["duration_s"].get<double>(), 8.3333);
  ASSERT_TRUE(j.contains("metrics"));
  const auto& m = j["metrics"];
  for (const char* k : {"e_rms", "e_max", "e_rms_settled", "ee_rms", "tv_tau", "hf_power_share", "switch_rate", "tau_rms",
                        "tau_max", "f_max"}) {
    ASSERT_TRUE(m.contains(k)) << "metrics." << k;
    EXPECT_TRUE(m[k].is_array()) << k;
    EXPECT_EQ(m[k].size(), 2u) << k;
  }
  // The end-effector metrics: one value per axis of the planar task space (x, y).
  for (const char* k : {"ee_rms", "ee_max", "ee_rms_settled"}) {
    ASSERT_TRUE(m.contains(k)) << "metrics." << k;
    EXPECT_EQ(m[k].size(), 2u) << k;
  }
  ASSERT_TRUE(m.contains("constraint_residual_max"));
  EXPECT_LE(m["constraint_residual_max"].get<double>(), 1e-8);
  // The paper run with ideal sensors does not chatter in its settled stretches: measured hf share
  // (8.7e-6, 2.1e-6), real power of the impact transients' tails at the start of the stretches
  // (it falls off as ~1/f with the cut-off, and to 1e-9 if the first 0.1 s of each stretch is
  // dropped). 1e-4 is ten times that and a hundredth of what the untapered FFT's edge leakage
  // reported (0.0128, 0.0166) before issue 18.
  for (double s : m["hf_power_share"].get<std::vector<double>>()) {
    EXPECT_GE(s, 0.0);
    EXPECT_LT(s, 1e-4);
  }
  ASSERT_TRUE(j.contains("events"));
  ASSERT_TRUE(j["events"].is_array());
  EXPECT_EQ(j["events"].size(), events.size() - 1) << "summary.json and events.csv list the same events";
  int n_switch = 0;
  for (const auto& e : j["events"]) n_switch += e["kind"] == "switch";
  EXPECT_EQ(n_switch, 4);
  ASSERT_TRUE(j.contains("integrator"));
  for (const char* k : {"steps", "rhs_evals", "wall_time_s"}) ASSERT_TRUE(j["integrator"].contains(k)) << k;
  EXPECT_GT(j["integrator"]["steps"].get<long>(), 0);
  EXPECT_GE(j["integrator"]["rhs_evals"].get<long>(), j["integrator"]["steps"].get<long>());
  EXPECT_GE(j["integrator"]["wall_time_s"].get<double>(), 0.0);
  EXPECT_EQ(j["status"], "ok");
}

TEST(CliTest, SetOverrideChangesResolvedScenario) {
  TempDir tmp;
  const fs::path out = tmp / "out";
  const CliResult r = run_simulate(
      tmp, {"--set", "controller.gamma=20", "--set", "simulation.duration_s=0.3", "--out", out.string(), "--quiet"});
  ASSERT_EQ(r.rc, 0) << r.err;
  const auto j = nlohmann::json::parse(read_text(out / "summary.json"));
  EXPECT_EQ(j["scenario"]["controller"]["gamma"].get<double>(), 20.0);
  EXPECT_EQ(j["scenario"]["simulation"]["duration_s"].get<double>(), 0.3);
  EXPECT_EQ(lines_of(read_text(out / "trace.csv")).size(), 1u + 301u);

  // Not quiet: a short report on stdout naming the folder.
  const CliResult loud = run_simulate(tmp, {"--set", "simulation.duration_s=0.1", "--out", (tmp / "loud").string()});
  ASSERT_EQ(loud.rc, 0) << loud.err;
  EXPECT_NE(loud.out.find((tmp / "loud").string()), std::string::npos) << loud.out;
}

TEST(CliTest, TwoRunsGiveByteIdenticalResults) {
  TempDir tmp;
  const fs::path a = tmp / "a", b = tmp / "b";
  ASSERT_EQ(run_simulate(tmp, {"--out", a.string(), "--quiet"}).rc, 0);
  ASSERT_EQ(run_simulate(tmp, {"--out", b.string(), "--quiet"}).rc, 0);
  for (const char* f : {"trace.csv", "events.csv"}) {
    const std::string ta = read_text(a / f), tb = read_text(b / f);
    EXPECT_FALSE(ta.empty()) << f;
    EXPECT_TRUE(ta == tb) << f << " differs between two runs";
  }
  auto ja = nlohmann::json::parse(read_text(a / "summary.json"));
  auto jb = nlohmann::json::parse(read_text(b / "summary.json"));
  ASSERT_TRUE(ja["integrator"].contains("wall_time_s"));
  ja["integrator"].erase("wall_time_s");
  jb["integrator"].erase("wall_time_s");
  EXPECT_EQ(ja.dump(), jb.dump());
}

// The paper's arm from its URDF through KDL, in absolute coordinates, with the
// numerical IK (data/scenarios/paper-urdf.yaml), against the analytic paper
// run: trace.csv's joint angles agree to 1e-9 rad in both integrator modes
// (issue 19), and the switches happen at the same samples.
TEST(CliTest, PaperOnItsUrdfAgreesWithTheAnalyticRunTo1e9Rad) {
  TempDir tmp;
  for (const char* mode : {"fast", "accurate"}) {
    SCOPED_TRACE(mode);
    const fs::path a = tmp / (std::string("analytic-") + mode), u = tmp / (std::string("urdf-") + mode);
    const std::string set = std::string("simulation.integrator=") + mode;
    ASSERT_EQ(run_simulate(tmp, {kSourceDir + "/data/scenarios/paper.yaml", "--set", set, "--out", a.string(), "--quiet"}).rc, 0);
    const CliResult r = run_simulate(tmp, {kSourceDir + "/data/scenarios/paper-urdf.yaml", "--set", set, "--out", u.string(), "--quiet"});
    ASSERT_EQ(r.rc, 0) << r.err;
    std::istringstream ta(read_text(a / "trace.csv")), tu(read_text(u / "trace.csv"));
    std::string la, lu;
    ASSERT_TRUE(std::getline(ta, la) && std::getline(tu, lu));
    ASSERT_EQ(la, lu) << "the same columns";
    const std::vector<std::string> cols = split(la, ',');
    const auto col = [&](const char* name) { return std::find(cols.begin(), cols.end(), name) - cols.begin(); };
    const std::size_t iq1 = col("q1"), iq2 = col("q2"), isig = col("sigma");
    ASSERT_LT(iq2, cols.size());
    double worst = 0.0;
    std::size_t rows = 0;
    while (std::getline(ta, la)) {
      ASSERT_TRUE(std::getline(tu, lu)) << "row " << rows;
      const auto ra = split(la, ','), ru = split(lu, ',');
      EXPECT_EQ(ra[isig], ru[isig]) << "row " << rows;
      for (std::size_t i : {iq1, iq2}) worst = std::max(worst, std::abs(std::stod(ra[i]) - std::stod(ru[i])));
      ++rows;
    }
    EXPECT_FALSE(std::getline(tu, lu)) << "the URDF trace is longer";
    EXPECT_GT(rows, 8000u);
    EXPECT_LE(worst, 1e-9) << "largest |q_urdf - q_analytic| over " << rows << " rows";
    RecordProperty(std::string("worst_q_difference_") + mode, std::to_string(worst));
  }
}

// The real arms on their table-wall tasks (issue 19): both integrator modes
// run the whole task, the tool stays on its face (constraint residual <= 1e-8 m
// on every face, summary.json), and the tool reaches the wall (a switch).
TEST(CliTest, RealArmsRunTheirTableWallTasksOnTheFaces) {
  TempDir tmp;
  for (const char* arm : {"ur5e", "panda"}) {
    for (const char* mode : {"fast", "accurate"}) {
      SCOPED_TRACE(std::string(arm) + " " + mode);
      const fs::path out = tmp / (std::string(arm) + "-" + mode);
      const CliResult r = run_simulate(tmp, {kSourceDir + "/data/scenarios/" + arm + "-table-wall.yaml", "--set",
                                             std::string("simulation.integrator=") + mode, "--set", "simulation.duration_s=4.2",
                                             "--out", out.string(), "--quiet"});
      ASSERT_EQ(r.rc, 0) << r.err;
      const auto j = nlohmann::json::parse(read_text(out / "summary.json"));
      ASSERT_TRUE(j["metrics"].contains("constraint_residual_max")) << j["metrics"].dump().substr(0, 300);
      EXPECT_LE(j["metrics"]["constraint_residual_max"].get<double>(), 1e-8);
      std::istringstream t(read_text(out / "trace.csv"));
      std::string line;
      std::getline(t, line);
      EXPECT_NE(line.find(",z,"), std::string::npos) << "3-D task columns";
      const auto cols = split(line, ',');
      const std::size_t is = std::find(cols.begin(), cols.end(), "sigma") - cols.begin();
      std::set<std::string> sigmas;
      while (std::getline(t, line)) sigmas.insert(split(line, ',')[is]);
      EXPECT_TRUE(sigmas.count("2")) << "never on the wall";
    }
  }
}

TEST(CliTest, ScenarioFileArgumentIsUsedAndNamedInResults) {
  TempDir tmp;
  const std::string path = kSourceDir + "/data/scenarios/paper-smoothed.yaml";
  const fs::path out = tmp / "out";
  const CliResult r = run_simulate(tmp, {path, "--set", "simulation.duration_s=0.5", "--out", out.string(), "--quiet"});
  ASSERT_EQ(r.rc, 0) << r.err;
  const auto j = nlohmann::json::parse(read_text(out / "summary.json"));
  EXPECT_EQ(j["scenario"]["name"], "paper-smoothed");
  EXPECT_EQ(j["scenario"]["reference"]["kind"], "smoothed");
  EXPECT_EQ(j["scenario_source"], path);
}

TEST(CliTest, UnwritableOutputGivesExitCode4) {
  TempDir tmp;
  write_text(tmp / "a_file", "x");
  const CliResult r = run_simulate(
      tmp, {"--set", "simulation.duration_s=0.05", "--out", (tmp / "a_file" / "sub").string(), "--quiet"});
  EXPECT_EQ(r.rc, 4) << r.err;
  EXPECT_TRUE(matches(r.err, "^error: .*a_file/sub"));
}

// Simulation failures: exit code 3 and a message saying what and when.
struct FailCase {
  const char* name;
  std::vector<std::string> sets;
  const char* regex;
};

void PrintTo(const FailCase& c, std::ostream* os) { *os << c.name; }

class CliSimulationFailureTest : public testing::TestWithParam<FailCase> {};

TEST_P(CliSimulationFailureTest, ExitCode3WithTimeAndNoFiles) {
  const FailCase& c = GetParam();
  TempDir tmp;
  const fs::path out = tmp / "out";
  std::vector<std::string> args;
  for (const auto& s : c.sets) args.insert(args.end(), {"--set", s});
  args.insert(args.end(), {"--set", "simulation.duration_s=0.5", "--out", out.string(), "--quiet"});
  const CliResult r = run_simulate(tmp, args);
  EXPECT_EQ(r.rc, 3) << "stderr (first 400 chars): " << r.err.substr(0, 400);
  // SUNDIALS may print its own diagnostics; our message is one line of them.
  bool found = false;
  for (const auto& l : lines_of(r.err)) found = found || matches(l, c.regex);
  EXPECT_TRUE(found) << "no line of stderr matches /" << c.regex << "/; stderr (first 400 chars): " << r.err.substr(0, 400);
  EXPECT_TRUE(dir_is_empty_or_missing(out)) << "a failed simulation must not write results";
}

const FailCase kFailCases[] = {
    // kd s overflows to inf at the first sample (s ~ 1e300): the torque is not finite.
    // (Initial velocities tangent to the guide at the paper's start: J^-1 (v, 0).)
    {"infinite_torque", {"controller.kd=1e9", "initial.dq_rad_per_s=[9.386354481796214e299, 6.299920028007711e299]"},
     "^error: .*simulation failed \\(nan_state\\): .*at t = 0(\\.0*)? s"},
    // C(q, dq) dq overflows in the first right-hand side evaluation.
    {"overflowing_velocity", {"initial.dq_rad_per_s=[9.386354481796214e199, 6.299920028007711e199]"},
     "^error: .*simulation failed \\(integrator_failure\\): .*at t = 0 s"},
    // kd = 1e9 (the largest gain accepted): the explicit method is unstable at 1 ms and the state overflows.
    {"absurd_gain_fast", {"controller.kd=1e9", "simulation.integrator=fast"},
     "^error: .*simulation failed \\(integrator_failure\\): .*at t = [0-9.e-]+ s"},
    // A tiny absolute tolerance is valid input; with atol = 1e-300 and rtol at its
    // lower limit CVODE still integrates, so tolerances below round-off are
    // rejected as bad input instead (simulation.rtol in [1e-14, 1), see CliBadInput).
    // Stretched arm on the guide (x = 1.6 on y = 1.2): J is singular at the start.
    {"singular_start", {"initial.q_rad=[0.927295218,0.927295218]"},
     "^error: .*simulation failed \\(singular_configuration\\): singular configuration reached at t = 0"},
    // Same with CVODE: its step size underflows to h = 0 and the state cannot advance.
    {"absurd_gain_accurate", {"controller.kd=1e9"}, "^error: .*simulation failed \\((integrator_failure|nan_state)\\): .*at t = "},
};

INSTANTIATE_TEST_SUITE_P(CliTest, CliSimulationFailureTest, testing::ValuesIn(kFailCases),
                         [](const testing::TestParamInfo<FailCase>& i) { return std::string(i.param.name); });

// ---------------------------------------------------------------------------
// Resource limits and signals
// ---------------------------------------------------------------------------

TEST(ResourceLimitTest, AbsurdReferenceSpeedIsRefusedBeforeRunning) {
  TempDir tmp;
  const CliResult r = run_command(kSimulate, tmp, {"--set", "reference.speed_m_per_s=1e6", "--set", "simulation.integrator=fast", "--out",
                                                   (tmp / "o").string()});
  EXPECT_EQ(r.rc, 2) << r.err;
  EXPECT_TRUE(matches(r.err, "^error: --set: reference\\.speed_m_per_s: 1e\\+06: the run would hold more than 1000000 reference vertex events"))
      << r.err;
  EXPECT_FALSE(fs::exists(tmp / "o"));
}

TEST(SignalTest, SigtermWhileWritingLeavesNoTemporaryAndExits143) {
  TempDir tmp;
  bool caught = false;
  for (int attempt = 0; attempt < 4 && !caught; ++attempt) {
    const fs::path out = tmp / ("o" + std::to_string(attempt));
    const std::string dur = std::to_string(150 * (attempt + 1));
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      const int devnull = ::open("/dev/null", O_WRONLY);
      dup2(devnull, 1), dup2(devnull, 2);
      execl(kSimulate.c_str(), kSimulate.c_str(), "--set", "simulation.integrator=fast", "--set", ("simulation.duration_s=" + dur).c_str(),
            "--out", out.c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
    // Wait for the staging folder of the write phase (beside the results folder), then SIGTERM.
    bool sent = false;
    const std::string staging_prefix = ".o" + std::to_string(attempt) + ".new.";
    for (int k = 0; k < 60000 && !sent; ++k) {
      int st = 0;
      if (waitpid(pid, &st, WNOHANG) == pid) break;  // finished before we saw it: try a longer run
      std::error_code ec;
      for (const auto& e : fs::directory_iterator(tmp.path(), ec))
        if (e.path().filename().string().rfind(staging_prefix, 0) == 0 && fs::exists(e.path() / "trace.csv", ec)) {
          kill(pid, SIGTERM);
          sent = true;
          int st2 = 0;
          waitpid(pid, &st2, 0);
          ASSERT_TRUE(WIFEXITED(st2));
          EXPECT_EQ(WEXITSTATUS(st2), 143);
          EXPECT_FALSE(fs::exists(out)) << "a results folder appeared";
          for (const auto& f : fs::directory_iterator(tmp.path()))
            if (f.path().filename().string().rfind(staging_prefix, 0) == 0) ADD_FAILURE() << "left behind: " << f.path();
          caught = true;
          break;
        }
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
    if (!sent) {
      kill(pid, SIGKILL);
      waitpid(pid, nullptr, 0);
    }
  }
  EXPECT_TRUE(caught) << "never caught the write phase";
}

}  // namespace
