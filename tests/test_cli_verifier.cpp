// The `verifier` command line (src/apps/verifier.cpp), run as a process:
// report files and replayable counterexamples, exit codes, bad input, SIGINT
// during falsification.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <thread>
#include <string>
#include <vector>

#include "cli_support.hpp"
#include "switchtune/core/evaluation.hpp"
#include "switchtune/verification/lyapunov.hpp"
#include "test_support.hpp"
#include "switchtune/core/metrics.hpp"
#include "switchtune/io/scenario.hpp"
#include "switchtune/core/simulator.hpp"
#include "switchtune/verification/falsify.hpp"
#include "switchtune/io/gains_file.hpp"
#include "switchtune/verification/verifier.hpp"

namespace {

using namespace switchtune;
using namespace switchtune_test;

const std::string kVerifier = SWITCHTUNE_VERIFIER_EXE;
const std::string kSourceDir = SWITCHTUNE_SOURCE_DIR;

// ---------------------------------------------------------------------------
// The command line
// ---------------------------------------------------------------------------

TEST(VerifierCliTest, PaperGainsViolatedWithReportFilesAndReplayableCounterexamples) {
  TempDir tmp;
  const std::string out = (tmp / "v").string();
  const CliResult r = run_command(kVerifier, tmp, {"--trajectories", "2", "--set", "simulation.duration_s=4.1667", "--out", out});
  EXPECT_EQ(r.rc, 1) << r.err;
  EXPECT_TRUE(matches(r.out, "^VIOLATED: .*switch_delta_v")) << r.out;
  const nlohmann::json j = nlohmann::json::parse(read_text(tmp / "v/report.json"));
  EXPECT_EQ(j["verdict"], "VIOLATED");
  EXPECT_EQ(j["trajectories"].size(), 3u);
  EXPECT_TRUE(j["tolerances"].contains("absolute_J"));
  EXPECT_EQ(j["scenario"]["controller"]["gamma"], 10);
  const std::string csv = read_text(tmp / "v/switches.csv");
  EXPECT_TRUE(matches(csv, "^trajectory,t,sigma_from,sigma_to,V_minus,V_impact,V_plus,dV,dV_impact,dV_reference"));
  // Each counterexample replays with simulate (exit 0) and verifier (same verdict).
  for (const auto& [check, info] : j["counterexamples"].items()) {
    const std::string file = (tmp / "v" / info["file"].get<std::string>()).string();
    ASSERT_TRUE(fs::exists(file)) << file;
    const CliResult s = run_command(SWITCHTUNE_SIMULATE_EXE, tmp, {file, "--quiet", "--out", (tmp / ("s-" + check)).string()});
    EXPECT_EQ(s.rc, 0) << check << ": " << s.err;
    const CliResult v = run_command(kVerifier, tmp, {"--scenario", file, "--trajectories", "0", "--quiet", "--out", (tmp / ("r-" + check)).string()});
    EXPECT_EQ(v.rc, 1) << check << ": " << v.out << v.err;
    const nlohmann::json jr = nlohmann::json::parse(read_text(tmp / ("r-" + check) / "report.json"));
    EXPECT_TRUE(std::find(jr["violated_checks"].begin(), jr["violated_checks"].end(), check) != jr["violated_checks"].end())
        << check << " does not replay";
  }
}

TEST(VerifierCliTest, VerifiedCaseExitsZero) {
  TempDir tmp;
  write_text(tmp / "g.yaml", gains_yaml("robust_adaptive", Gains{10, 0.05, 30, 1, {20, 20}}, "must-pass case"));
  const CliResult r = run_command(kVerifier, tmp,
                                  {"--scenario", kSourceDir + "/data/scenarios/paper-smoothed.yaml", "--gains", (tmp / "g.yaml").string(),
                                   "--trajectories", "0", "--quiet", "--out", (tmp / "v").string()});
  EXPECT_EQ(r.rc, 0) << r.out << r.err;
  EXPECT_TRUE(matches(r.out, "^VERIFIED")) << r.out;
  // The robust term never acts in this case: the verdict says it is vacuous (exit code unchanged).
  EXPECT_TRUE(matches(r.out, "^VERIFIED \\(vacuous: the robust term never acted\\)")) << r.out;
  const nlohmann::json j = nlohmann::json::parse(read_text(tmp / "v" / "report.json"));
  EXPECT_EQ(j.at("robust_term_active"), false);
}

TEST(VerifierCliTest, SimulationFailureExitsThreeAndSaysWhere) {
  TempDir tmp;
  const CliResult r = run_command(kVerifier, tmp, {"--set", "controller.kd=1e9", "--set", "simulation.duration_s=0.01",
                                                   "--trajectories", "1", "--quiet", "--out", (tmp / "v").string()});
  EXPECT_EQ(r.rc, 3) << r.out << r.err;
  EXPECT_TRUE(matches(r.err, "error: trajectory 0 failed: integrator failure at t = [0-9.e-]+ s: SUNDIALS flag")) << r.err;
  const nlohmann::json j = nlohmann::json::parse(read_text(tmp / "v/report.json"));
  EXPECT_EQ(j["trajectories"][0]["status"], "integrator_failure");
  EXPECT_TRUE(matches(j["trajectories"][0]["message"].get<std::string>(), "at t = .* SUNDIALS flag"));
}

struct VerifierBadCase {
  const char* name;
  std::vector<std::string> args;  // "{tmp}" is replaced by the temp folder
  const char* file_content;       // written to {tmp}/g.yaml if not null
  const char* error_regex;
};

void PrintTo(const VerifierBadCase& c, std::ostream* os) { *os << c.name; }

class VerifierBadInputTest : public testing::TestWithParam<VerifierBadCase> {};

TEST_P(VerifierBadInputTest, ExitCode2ClearMessageNoOutput) {
  const VerifierBadCase& c = GetParam();
  TempDir tmp;
  if (c.file_content) write_text(tmp / "g.yaml", c.file_content);
  std::vector<std::string> args;
  for (std::string a : c.args) {
    const auto p = a.find("{tmp}");
    if (p != std::string::npos) a.replace(p, 5, tmp.path().string());
    args.push_back(a);
  }
  args.push_back("--out");
  args.push_back((tmp / "out").string());
  const CliResult r = run_command(kVerifier, tmp, args);
  EXPECT_EQ(r.rc, 2) << r.out << r.err;
  EXPECT_TRUE(matches(r.err, c.error_regex)) << r.err;
  EXPECT_FALSE(fs::exists(tmp / "out")) << "bad input must not write results";
}

const VerifierBadCase kVerifierBad[] = {
    {"falsify_unbounded", {"--falsify", "2000000000"}, nullptr, "^error: --falsify: 2000000000: at most 1000000 simulations"},
    {"seed_negative", {"--seed", "-1"}, nullptr, "^error: --seed: -1: must be >= 0\n$"},  // wrapped to 2^64 - 1 before
    {"seed_beyond_2_64", {"--seed", "18446744073709551616"}, nullptr, "^error: --seed: 18446744073709551616: out of range \\[0, 18446744073709551615\\]\n$"},
    {"mismatch_without_falsify", {"--mismatch", "0.1"}, nullptr, "^error: --mismatch: only with --falsify"},
    {"missing_gains_file", {"--gains", "{tmp}/nope.yaml"}, nullptr, "^error: .*nope\\.yaml: cannot open the gains file"},
    {"garbled_gains_file", {"--gains", "{tmp}/g.yaml"}, "controller: [gamma: 1\n", "^error: .*g\\.yaml: line [0-9]+, column [0-9]+: malformed YAML"},
    {"gains_unknown_field", {"--gains", "{tmp}/g.yaml"}, "controller:\n  gama: 3\n", "^error: .*g\\.yaml: controller\\.gama: unknown field"},
    {"gains_bad_value", {"--gains", "{tmp}/g.yaml"}, "controller:\n  gamma: -1\n", "^error: .*g\\.yaml: controller\\.gamma: -1: must be > 0"},
    {"unknown_controller_type", {"--gains", "{tmp}/g.yaml"}, "controller:\n  type: pid\n",
     "^error: .*g\\.yaml: controller\\.type: pid: unknown value; choose one of"},
    {"negative_tolerance", {"--tol", "-1"}, nullptr, "^error: --tol: -1: must be >= 0"},
    {"negative_trajectories", {"--trajectories", "-3"}, nullptr, "^error: --trajectories: -3: must be in \\[0, 100000\\]"},
    {"absurd_trajectories", {"--trajectories", "2000000000"}, nullptr, "^error: --trajectories: 2000000000: must be in \\[0, 100000\\]"},
    {"bound_wrong_size", {"--bound", "1,2,3"}, nullptr, "^error: --bound: needs 2 entries"},
    // Issue 10: every class, through the gains file and the options.
    {"gains_non_string_key", {"--gains", "{tmp}/g.yaml"}, "controller:\n  ? [a, b]\n  : 1\n",
     "^error: .*g\\.yaml: controller: a key must be a plain string, not \\[a, b\\]"},
    {"gains_duplicate_key", {"--gains", "{tmp}/g.yaml"}, "controller:\n  gamma: 1\n  gamma: 2\n", "^error: .*g\\.yaml: controller\\.gamma: duplicate key"},
    {"gains_alias_cycle", {"--gains", "{tmp}/g.yaml"}, "controller:\n  mb: &m [0.2, *m]\n", "^error: .*g\\.yaml: controller\\.mb.*nested deeper than 64 levels"},
    {"gains_is_a_directory", {"--gains", "{tmp}"}, nullptr, "^error: .*: not a regular file"},
    {"gains_absurd_value", {"--gains", "{tmp}/g.yaml"}, "controller:\n  kd: 1e300\n", "^error: .*g\\.yaml: controller\\.kd: 1e\\+300: must be in \\[-1e9, 1e9\\]"},
    {"gains_infinite_value", {"--gains", "{tmp}/g.yaml"}, "controller:\n  eta: .inf\n", "^error: .*g\\.yaml: controller\\.eta: inf: must be <= 1e9"},
    {"memory_estimate", {"--set", "simulation.duration_s=3900", "--trajectories", "4", "--threads", "2"}, nullptr,
     "(^|\\n)error: --trajectories: 4: 5 runs of 3\\.9e\\+06 samples and [0-9]+ reference events on 2 threads would need about [0-9.]+ GB \\(limit 12 GB\\)"},
    {"set_list_element", {"--set", "controller.mb=[0.2,abc]"}, nullptr, "^error: --set: controller\\.mb\\[1\\]: abc: expected a number\\n"},
};

INSTANTIATE_TEST_SUITE_P(VerifierCliTest, VerifierBadInputTest, testing::ValuesIn(kVerifierBad),
                         [](const testing::TestParamInfo<VerifierBadCase>& i) { return std::string(i.param.name); });

TEST(FalsifyInterruptTest, SigintDuringFalsificationWritesWhatWasFoundAndExits130) {
  TempDir tmp;
  const fs::path out = tmp / "v", err = tmp / "err.txt";
  const int st = signal_when_stderr_shows(kVerifier,
                                          {"--trajectories", "0", "--falsify", "5000", "--set", "simulation.duration_s=1", "--threads", "1",
                                           "--out", out.string()},
                                          err, "falsify: ", SIGINT);
  ASSERT_NE(st, -1) << "never saw the falsification's progress: " << read_text(err);
  ASSERT_TRUE(WIFEXITED(st));
  EXPECT_EQ(WEXITSTATUS(st), 130) << read_text(err);
  const nlohmann::json j = nlohmann::json::parse(read_text(out / "report.json"));
  EXPECT_TRUE(j["falsification"]["interrupted"].get<bool>());
  EXPECT_LT(j["falsification"]["simulations"].get<long>(), 5000);
  EXPECT_GT(j["falsification"]["simulations"].get<long>(), 0);
  EXPECT_NO_THROW((void)load_scenario_file((out / "falsified.yaml").string())) << "what was found replays";
  EXPECT_TRUE(matches(read_text(err), "verifier: interrupted; the falsification's findings so far are written")) << read_text(err);
}

}  // namespace
