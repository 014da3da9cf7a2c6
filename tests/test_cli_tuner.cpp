// The `tuner` command line (src/apps/tuner.cpp), run as a process: the files
// of a quick run and a gains file the verifier reads, its replay command,
// --require verified, interrupt and resume, the robust set, refused
// objectives, the time limit, determinism across threads, bad input, a resume
// from another set-up, and pareto.csv as the front of evaluations.csv.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <random>
#include <set>
#include <sstream>
#include <thread>

#include "cli_support.hpp"
#include "switchtune/io/scenario.hpp"
#include "switchtune/tuning/pareto.hpp"
#include "switchtune/tuning/tuner.hpp"
#include "tuner_configs.hpp"

namespace {

using namespace switchtune;
using namespace switchtune::tuning;
using namespace switchtune_test;

const std::string kSourceDir = SWITCHTUNE_SOURCE_DIR;
const std::string kTuner = SWITCHTUNE_TUNER_EXE;

// ---------------------------------------------------------------------------
// The tuner CLI
// ---------------------------------------------------------------------------

TEST(TunerCliTest, QuickRunWritesEveryFileAndAVerifierReadableGainsFile) {
  TempDir tmp;
  const std::string out = (tmp / "t").string();
  const CliResult r = run_command(kTuner, tmp, {"--quick", "--out", out, "--max-evals", "20"});
  ASSERT_EQ(r.rc, 0) << r.err;
  for (const char* f : {"evaluations.csv", "pareto.csv", "sweep_gamma.csv", "sweep_epsilon.csv", "grid_gamma_epsilon.csv",
                        "recommended_gains.yaml", "summary.json", "pareto.png", "pareto.svg", "tradeoff_gamma.png"})
    EXPECT_TRUE(fs::exists(tmp / "t" / f)) << f;
  const nlohmann::json s = nlohmann::json::parse(read_text(tmp / "t/summary.json"));
  const auto& set = s.at("settings").at(0);
  // The paper scenario's reference has velocity jumps: no gain set can pass reference_continuity.
  EXPECT_EQ(set.at("recommendation").at("verifier").at("verdict"), "VIOLATED");
  const auto& failed = set.at("recommendation").at("verifier").at("failed_checks");
  EXPECT_NE(std::find(failed.begin(), failed.end(), "reference_continuity"), failed.end());
  EXPECT_EQ(set.at("paper_point").at("gains").at("gamma"), 10.0);
  EXPECT_EQ(set.at("paper_point").at("moves").size(), 4u);
  // 5 free parameters x 2 moves, less the one a bound cancels for each parameter at its bound.
  EXPECT_EQ(set.at("sensitivity").size() + set.at("recommendation").at("at_bound").size(), 10u);
  // The gains file is exactly what the verifier reads, and its replay command
  // gives the recorded verdict (GainsFileReplayGivesTheRecordedVerdict).
  EXPECT_TRUE(matches(r.out, "recommended +gamma"));
  EXPECT_TRUE(matches(r.out, "paper gains +gamma 10 "));
  EXPECT_TRUE(matches(r.out, "tau_max \\[[0-9.e+-]+, [0-9.e+-]+\\] N m  f_max \\["));
}

/// The words of a shell-quoted-free command line.
std::vector<std::string> words(const std::string& cmd) {
  std::istringstream in(cmd);
  std::vector<std::string> w;
  for (std::string x; in >> x;) w.push_back(x);
  return w;
}

// A9: the gains file states what was checked and the command that reproduces
// that verdict; running it gives the same verdict and failed checks. Once on
// a scenario whose recommendation verifies, once on one that does not.
TEST(TunerCliTest, GainsFileReplayGivesTheRecordedVerdict) {
  struct Case {
    std::vector<std::string> args;
  };
  const std::vector<Case> cases{
      {{"--quick", "--max-evals", "20"}},
      {{kSourceDir + "/data/scenarios/paper-smoothed.yaml", "--tune", "epsilon", "--bounds", "epsilon=0.03:0.1", "--fix", "mb=20",
        "--require", "verified", "--quick"}}};
  std::set<std::string> verdicts;
  for (const Case& c : cases) {
    TempDir tmp;
    std::vector<std::string> args = c.args;
    args.insert(args.end(), {"--no-plots", "--out", (tmp / "t").string()});
    const CliResult r = run_command(kTuner, tmp, args);
    ASSERT_EQ(r.rc, 0) << r.err;
    const nlohmann::json set = nlohmann::json::parse(read_text(tmp / "t/summary.json"))["settings"][0];
    const auto& ver = set["recommendation"]["verifier"];
    const std::string gains = read_text(tmp / "t/recommended_gains.yaml");
    EXPECT_NE(gains.find("# Checked: the verifier with the accurate integrator on the nominal trajectory only"), std::string::npos);
    const std::string replay = ver["replay"].get<std::string>();
    EXPECT_NE(gains.find("#   " + replay + "\n"), std::string::npos) << "the file gives the command";
    EXPECT_TRUE(fs::exists(tmp / "t/tuned_scenario.yaml"));
    std::vector<std::string> w = words(replay);
    ASSERT_EQ(w.at(0), "verifier");
    w.erase(w.begin());
    // The command's paths are inside the results folder.
    for (std::size_t k = 0; k + 1 < w.size(); ++k)
      if (w[k] == "--scenario" || w[k] == "--gains") w[k + 1] = (tmp / "t" / w[k + 1]).string();
    w.insert(w.end(), {"--quiet", "--out", (tmp / "v").string()});
    const CliResult v = run_command(SWITCHTUNE_VERIFIER_EXE, tmp, w);
    const nlohmann::json rep = nlohmann::json::parse(read_text(tmp / "v/report.json"));
    EXPECT_EQ(rep["verdict"], ver["verdict"]) << replay;
    EXPECT_EQ(rep["violated_checks"], ver["failed_checks"]) << replay;
    EXPECT_EQ(v.rc, ver["verdict"] == "VERIFIED" ? 0 : ver["verdict"] == "VIOLATED" ? 1 : 5) << v.err;
    verdicts.insert(ver["verdict"].get<std::string>());
  }
  EXPECT_EQ(verdicts, (std::set<std::string>{"VERIFIED", "VIOLATED"})) << "one case each way";
}

TEST(TunerCliTest, RequireVerifiedFindsAVerifiedSetWhereOneExists) {
  TempDir tmp;
  const CliResult r = run_command(kTuner, tmp, {kSourceDir + "/data/scenarios/paper-smoothed.yaml", "--tune", "epsilon", "--bounds",
                                                "epsilon=0.03:0.1", "--fix", "mb=20", "--require", "verified", "--quick", "--no-plots",
                                                "--out", (tmp / "t").string()});
  ASSERT_EQ(r.rc, 0) << r.err;
  const nlohmann::json s = nlohmann::json::parse(read_text(tmp / "t/summary.json"));
  EXPECT_EQ(s["settings"][0]["recommendation"]["verifier"]["verdict"], "VERIFIED");
  EXPECT_EQ(s["settings"][0]["no_verified_candidate"], false);
  EXPECT_NE(read_text(tmp / "t/recommended_gains.yaml").find("verifier VERIFIED"), std::string::npos);
  // On the nominal trajectory of this scenario s stays in the boundary layer:
  // the verdict is vacuous, and the tuner says so (issue 18, item 12).
  EXPECT_EQ(s["settings"][0]["recommendation"]["verifier"]["robust_term_active"], false);
  EXPECT_TRUE(matches(r.out, "recommended [^\n]*\n(?:[^\n]*\n){1,3}[^\n]*verifier \\(accurate, nominal\\): VERIFIED \\(vacuous: the robust term never acted\\)")) << r.out;
}

TEST(TunerCliTest, RequireVerifiedSaysSoWhenNothingCanVerify) {
  TempDir tmp;
  const CliResult r = run_command(kTuner, tmp, {"--require", "verified", "--quick", "--max-evals", "12", "--no-plots", "--out",
                                                (tmp / "t").string()});
  EXPECT_EQ(r.rc, 1) << r.err;
  EXPECT_TRUE(matches(r.out, "NO candidate within the bounds verified"));
  EXPECT_TRUE(matches(r.out, "reference_continuity +failed on (\\d+) of \\1 candidates"));
  const nlohmann::json s = nlohmann::json::parse(read_text(tmp / "t/summary.json"));
  EXPECT_EQ(s["settings"][0]["no_verified_candidate"], true);
  EXPECT_NE(s["settings"][0]["recommendation"]["verifier"]["verdict"], "VERIFIED");
  EXPECT_EQ(read_text(tmp / "t/recommended_gains.yaml").find("verifier VERIFIED"), std::string::npos);
}

// Every gain set of the search space fails to simulate (kd far beyond what the
// sampled loop takes): the tuner must not recommend a failed record. Exit 3,
// one error line, the evaluations written, no recommended_gains or
// tuned_scenario file, summary.json says so. (Before: exit 0 and a failed
// record's gains "recommended".)
TEST(TunerCliTest, NothingIsRecommendedWhenEveryEvaluationFailed) {
  TempDir tmp;
  const CliResult r = run_command(kTuner, tmp, {"--quick", "--max-evals", "12", "--bounds", "kd=1e8:1e9", "--no-plots", "--out",
                                                (tmp / "t").string()});
  EXPECT_EQ(r.rc, 3) << r.err;
  EXPECT_TRUE(matches(r.err, "no gain set in the search space simulated \\(\\d+ evaluations; e\\.g\\. simulation ")) << r.err;
  EXPECT_TRUE(fs::exists(tmp / "t/evaluations.csv"));
  EXPECT_FALSE(fs::exists(tmp / "t/recommended_gains.yaml"));
  EXPECT_FALSE(fs::exists(tmp / "t/tuned_scenario.yaml"));
  const nlohmann::json s = nlohmann::json::parse(read_text(tmp / "t/summary.json"));
  EXPECT_EQ(s["settings"][0]["recommendation"]["none_simulated"], true);
  EXPECT_TRUE(s["settings"][0]["recommendation"]["verifier"]["gains_file"].is_null());
}

/// summary.json without the one block that may differ between runs.
std::string summary_without_timing(const fs::path& p) {
  nlohmann::json j = nlohmann::json::parse(read_text(p));
  j.erase("timing");
  j.erase("interrupted");
  return j.dump(1);
}

// The budget of the interrupted tune: long enough to outlast its first
// progress line (printed after 1 s), short enough for the sanitizer suite,
// where the tuner runs about 15x slower (700 evaluations took 92-120 s of
// the 120 s test limit for the three runs below; 150 take > 3 s there).
#ifdef __SANITIZE_ADDRESS__
constexpr const char* kInterruptedBudget = "150";
#else
constexpr const char* kInterruptedBudget = "700";
#endif

TEST(TunerCliTest, InterruptWritesWhatWasFoundAndResumeCompletesToTheSameFiles) {
  TempDir tmp;
  const std::vector<std::string> args{"--quick", "--max-evals", kInterruptedBudget, "--no-plots", "--threads", "2"};
  auto with_out = [&](std::vector<std::string> a, const std::string& o) {
    a.push_back("--out");
    a.push_back((tmp / o).string());
    return a;
  };
  const CliResult full = run_command(kTuner, tmp, with_out(args, "full"));
  ASSERT_EQ(full.rc, 0) << full.err;
  // Interrupt a second run with SIGINT once it is under way: at its first
  // progress line (printed after 1 s without a terminal), well before the end
  // of 700 evaluations (2.1 s for 600 on 2 threads of the CI machine).
  const int status = signal_when_stderr_shows(kTuner, with_out(args, "cut"), tmp / "cut.err", "evaluations (total", SIGINT);
  ASSERT_TRUE(WIFEXITED(status)) << "status " << status;
  ASSERT_EQ(WEXITSTATUS(status), 130) << "the run finished before the interrupt (make it longer) or failed: " << read_text(tmp / "cut.err");
  const nlohmann::json cut = nlohmann::json::parse(read_text(tmp / "cut/summary.json"));
  EXPECT_EQ(cut["interrupted"], true);
  const CliResult res = run_command(kTuner, tmp, {"--quick", "--max-evals", kInterruptedBudget, "--no-plots", "--threads", "1", "--resume",
                                                  (tmp / "cut").string()});
  ASSERT_EQ(res.rc, 0) << res.err;
  for (const char* f : {"evaluations.csv", "pareto.csv", "sweep_gamma.csv", "sweep_epsilon.csv", "grid_gamma_epsilon.csv",
                        "recommended_gains.yaml"})
    EXPECT_EQ(read_text(tmp / "cut" / f), read_text(tmp / "full" / f)) << f;
  EXPECT_EQ(summary_without_timing(tmp / "cut/summary.json"), summary_without_timing(tmp / "full/summary.json"));
  const nlohmann::json after = nlohmann::json::parse(read_text(tmp / "cut/summary.json"));
  EXPECT_GT(after["timing"]["reused_from_resume"].get<long>(), 0);
}

/// The value of `column` in the row of evaluations.csv whose stage is "reference".
double reference_value(const std::string& csv, const std::string& column) {
  std::stringstream ss(csv);
  std::string head, line;
  std::getline(ss, head);
  std::vector<std::string> cols;
  std::stringstream hs(head);
  for (std::string c; std::getline(hs, c, ',');) cols.push_back(c);
  while (std::getline(ss, line)) {
    if (line.rfind("reference,", 0) != 0) continue;
    std::vector<std::string> f;
    std::stringstream ls(line);
    for (std::string c; std::getline(ls, c, ',');) f.push_back(c);
    for (std::size_t k = 0; k < cols.size(); ++k)
      if (cols[k] == column) return std::stod(f.at(k));
  }
  return NAN;
}

TEST(TunerCliTest, RobustWorstCaseIsTheWorstOfTheMembersRunAlone) {
  TempDir tmp;
  write_text(tmp / "set.yaml", "aggregate: worst\nmembers:\n  - name: nominal\n  - name: heavy\n    mass_scale: 1.25\n");
  const std::vector<std::string> small{"--max-evals", "0", "--grid", "2", "--sweep", "2", "--no-plots"};
  auto run = [&](const std::string& out, std::vector<std::string> extra) {
    std::vector<std::string> a = small;
    a.insert(a.end(), extra.begin(), extra.end());
    a.push_back("--out");
    a.push_back((tmp / out).string());
    const CliResult r = run_command(kTuner, tmp, a);
    EXPECT_EQ(r.rc, 0) << r.err;
    return read_text(tmp / out / "evaluations.csv");
  };
  const std::string robust = run("r", {"--robust", (tmp / "set.yaml").string()});
  const std::string nominal = run("n", {});
  // The heavy member alone: plant masses x1.25, the controller's model of the nominal plant.
  const std::string heavy = run("h", {"--set", "robot.masses_kg=[1.25,1.25]", "--set", "controller.model_mass_scale=0.8"});
  for (const char* c : {"e_rms_settled1", "e_rms_settled2", "tv_tau1", "tv_tau2", "tau_max1", "f_max2"}) {
    const double r = reference_value(robust, c), a = reference_value(nominal, c), b = reference_value(heavy, c);
    EXPECT_NEAR(r, std::max(a, b), 1e-9 * std::max(a, b)) << c;
    EXPECT_NE(a, b) << c << ": the members must differ for the test to mean anything";
  }
  const nlohmann::json s = nlohmann::json::parse(read_text(tmp / "r/summary.json"));
  EXPECT_EQ(s["settings"][0]["robust"]["aggregate"], "worst");
  EXPECT_EQ(s["settings"][0]["robust"]["members"].size(), 2u);
}

TEST(TunerCliTest, RobustSetBadInput) {
  TempDir tmp;
  const std::vector<std::pair<std::string, std::string>> cases{
      {"aggregate: median\nmembers: [{name: a}]\n", "aggregate: median: choose one of mean \\| worst"},
      {"members: [{name: a, mass_scale: 0}]\n", "members\\[0\\]\\.mass_scale: 0.*must be in \\(0, 100\\]"},
      {"members: [{name: a, massscale: 2}]\n", "members\\[0\\]\\.massscale: unknown field"},
      {"members: []\n", "members: expected a list of 1 to 64 members"},
      {"members: [{set: [\"controller.gama=3\"]}]\n", "controller\\.gama: unknown field \\(did you mean 'controller\\.gamma'\\?\\)"},
      {"members: [{initial_offset_m: 5}]\n", "initial_offset_m: 5.*out of reach"},
  };
  for (const auto& [text, re] : cases) {
    write_text(tmp / "bad.yaml", text);
    const CliResult r = run_command(kTuner, tmp, {"--robust", (tmp / "bad.yaml").string(), "--out", (tmp / "o").string()});
    EXPECT_EQ(r.rc, 2) << text << r.err;
    EXPECT_TRUE(matches(r.err, re)) << text;
    EXPECT_FALSE(fs::exists(tmp / "o"));
  }
}

TEST(TunerCliTest, SwitchRateIsRefusedAsAnObjective) {
  // Issue 18, item 14: the switching rate is a count of sign changes, piecewise
  // constant in the gains; SPEC section 5 asks for optimised metrics to be
  // continuous. Before the fix `--chatter-metric switch_rate` tuned on it.
  TempDir tmp;
  const CliResult r = run_command(kTuner, tmp, {"--quick", "--chatter-metric", "switch_rate", "--out", (tmp / "o").string()});
  EXPECT_EQ(r.rc, 2) << r.err;
  EXPECT_TRUE(matches(r.err, "--chatter-metric: switch_rate: not a tuning objective.*piecewise constant in the gains.*"
                             "choose one of tv_tau \\| hf_power_share"))
      << r.err;
  EXPECT_FALSE(fs::exists(tmp / "o"));
  const CliResult u = run_command(kTuner, tmp, {"--quick", "--chatter-metric", "tv_taux", "--out", (tmp / "o").string()});
  EXPECT_EQ(u.rc, 2) << u.err;
  EXPECT_TRUE(matches(u.err, "--chatter-metric: tv_taux: choose one of tv_tau \\| hf_power_share")) << u.err;
  // The library says the same: no ChatterMetric parses from "switch_rate".
  switchtune::tuning::ChatterMetric c = switchtune::tuning::ChatterMetric::tv_tau;
  std::string why;
  EXPECT_FALSE(switchtune::tuning::from_string("switch_rate", c, &why));
  EXPECT_NE(why.find("piecewise constant"), std::string::npos) << why;
  EXPECT_TRUE(switchtune::tuning::from_string("hf_power_share", c, &why));
  EXPECT_EQ(c, switchtune::tuning::ChatterMetric::hf_power_share);
}

TEST(TunerCliTest, TimeLimitStopsTheSearchAndSaysSo) {
  TempDir tmp;
  const auto t0 = std::chrono::steady_clock::now();
  const CliResult r = run_command(kTuner, tmp, {"--max-evals", "100000", "--grid", "2", "--sweep", "2", "--time-limit", "2",
                                                "--no-plots", "--out", (tmp / "t").string()});
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(r.rc, 0) << r.err;
  const nlohmann::json s = nlohmann::json::parse(read_text(tmp / "t/summary.json"));
  EXPECT_EQ(s["settings"][0]["time_limited"], true);
  EXPECT_LT(s["timing"]["evaluations"].get<long>(), 1000);
  EXPECT_LT(wall, 60.0) << "a 2 s limit plus the final verification";
  bool forced = false;
  for (const auto& st : s["settings"][0]["stages"]) forced |= st["termination"].get<std::string>().find("time limit") != std::string::npos;
  EXPECT_TRUE(forced) << s["settings"][0]["stages"].dump();
}

TEST(TunerCliTest, SameSeedByteIdenticalFilesOnOneAndTwoThreads) {
  TempDir tmp;
  for (const char* t : {"1", "2"}) {
    const CliResult r = run_command(kTuner, tmp, {"--quick", "--no-plots", "--threads", t, "--out", (tmp / t).string()});
    ASSERT_EQ(r.rc, 0) << r.err;
  }
  for (const char* f : {"evaluations.csv", "pareto.csv", "sweep_gamma.csv", "sweep_epsilon.csv", "grid_gamma_epsilon.csv",
                        "recommended_gains.yaml"})
    EXPECT_EQ(read_text(tmp / "1" / f), read_text(tmp / "2" / f)) << f;
  EXPECT_EQ(summary_without_timing(tmp / "1/summary.json"), summary_without_timing(tmp / "2/summary.json"));
}

struct TunerBadCase {
  const char* name;
  std::vector<std::string> args;
  const char* message_re;
};

const std::vector<TunerBadCase> kTunerBad{
    {"unknown_parameter", {"--tune", "gama,epsilon"}, "^error: --tune: gama: unknown parameter \\(did you mean 'gamma'\\?\\)"},
    // Issue 22: these ran silently (tune nothing; search a space of invalid gains; default weights).
    {"tune_empty", {"--tune", ""}, "^error: --tune: '': names no parameter; name some of gamma, epsilon, kd, eta, mb"},
    {"tune_only_commas", {"--tune", ",,,"}, "^error: --tune: ',,,': names no parameter"},
    {"bounds_beyond_gain_range", {"--bounds", "kd=1e10:1e12"}, "^error: --bounds: kd=1e10:1e12: 1e\\+10: must be in \\[-1e9, 1e9\\] \\(the gain's range\\)"},
    {"bounds_nan", {"--bounds", "gamma=nan:100"}, "^error: --bounds: gamma=nan:100: the bounds must be finite numbers"},
    {"bounds_breaking_the_rule", {"--bounds", "eta=0:5"}, "^error: --bounds: eta=0:5: 0: must be > 0 \\(the gain's range\\)"},
    {"weights_only_comma", {"--weights", ","}, "^error: --weights: ',': names no weight"},
    {"unknown_fixed_parameter", {"--fix", "kdd=3"}, "^error: --fix: kdd: unknown parameter \\(did you mean 'kd'\\?\\)"},
    {"inverted_bounds", {"--bounds", "gamma=100:1"}, "^error: --bounds: gamma=100:1: inverted range: lower > upper$"},
    {"empty_bounds", {"--bounds", "gamma=5:5"}, "^error: --bounds: gamma=5:5: empty range \\(to fix a parameter use --fix gamma=VALUE\\)$"},
    {"log_bound_not_positive", {"--bounds", "kd=-5:10"}, "^error: --bounds/--fix: kd: bounds \\[-5, 10\\]: log scaling needs lower > 0$"},  // gamma=0 is now refused by gamma's own rule (bounds_breaking_the_rule)
    {"fixed_outside_bound", {"--tune", "gamma", "--bounds", "epsilon=0.001:0.01", "--fix", "epsilon=0.5"},
     "^error: --fix: epsilon=0\\.5: outside the bounds \\[0\\.001, 0\\.01\\] of epsilon"},
    {"unknown_algorithm", {"--algorithm", "GN_FOO"}, "^error: --algorithm: GN_FOO: unknown global algorithm; choose one of GN_DIRECT_L, GN_CRS2_LM, GN_ISRES$"},
    {"unknown_moea", {"--moea", "spea2"}, "^error: --moea: spea2: unknown; choose one of nsga2, moead, nspso, none$"},
    {"moea_population_not_4n", {"--moea-population", "30"}, "^error: --moea-population: 30: NSGA-II needs a multiple of 4$"},
    {"robust_set_missing", {"--robust", "no-such-set.yaml"}, "^error: --robust: no-such-set\\.yaml: cannot open the scenario-set file$"},
    {"negative_budget", {"--max-evals", "-5"}, "^error: --max-evals: -5: must be in"},
    {"negative_time_limit", {"--time-limit", "-1"}, "^error: --time-limit: -1: must be >= 0"},
    {"bad_weights", {"--weights", "track=1,chat=2"}, "^error: --weights: chat=2: expected track=W or chatter=W$"},
    {"constrained_without_bound", {"--objective", "constrained"}, "^error: --objective: constrained: needs --max-track"},
    {"bad_require", {"--require", "stable"}, "^error: --require: stable: the only requirement is 'verified'$"},
    {"missing_scenario", {"/nonexistent/s.yaml"}, "^error: /nonexistent/s\\.yaml: cannot open the scenario file"},
    {"resume_missing", {"--resume", "/nonexistent/dir"}, "^error: --resume: /nonexistent/dir: no summary.json"},
    {"seed_beyond_2_64", {"--seed", "99999999999999999999"}, "^error: --seed: 99999999999999999999: out of range \\[0, 18446744073709551615\\]$"},
    {"seed_negative", {"--seed", "-3"}, "^error: --seed: -3: must be >= 0$"},
};

void PrintTo(const TunerBadCase& c, std::ostream* os) { *os << c.name; }

class TunerBadInputTest : public testing::TestWithParam<TunerBadCase> {};

TEST_P(TunerBadInputTest, ExitCode2OneLineMessageNoOutput) {
  TempDir tmp;
  std::vector<std::string> args = GetParam().args;
  args.push_back("--out");
  args.push_back((tmp / "out").string());
  const CliResult r = run_command(kTuner, tmp, args);
  EXPECT_EQ(r.rc, 2) << r.err;
  const std::string line = r.err.substr(0, r.err.find('\n'));
  EXPECT_TRUE(matches(line, GetParam().message_re)) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_FALSE(fs::exists(tmp / "out")) << "no output on bad input";
}

INSTANTIATE_TEST_SUITE_P(TunerCliTest, TunerBadInputTest, testing::ValuesIn(kTunerBad),
                         [](const auto& i) { return std::string(i.param.name); });

TEST(TunerCliTest, ResumeFromADifferentSetupSaysWhatDiffers) {
  TempDir tmp;
  const CliResult a = run_command(kTuner, tmp, {"--quick", "--max-evals", "6", "--no-plots", "--out", (tmp / "a").string()});
  ASSERT_EQ(a.rc, 0) << a.err;
  const std::string before = read_text(tmp / "a/evaluations.csv");
  const CliResult b = run_command(kTuner, tmp, {"--quick", "--seed", "2", "--resume", (tmp / "a").string()});
  EXPECT_EQ(b.rc, 2);
  EXPECT_TRUE(matches(b.err, "^error: --resume: .*: differs in seed: was 1, now 2\n$")) << b.err;
  const CliResult c = run_command(kTuner, tmp, {"--quick", "--tune", "gamma,epsilon", "--resume", (tmp / "a").string()});
  EXPECT_EQ(c.rc, 2);
  EXPECT_TRUE(matches(c.err, "differs in parameters")) << c.err;
  EXPECT_EQ(read_text(tmp / "a/evaluations.csv"), before) << "a refused resume changes nothing";
}

// Issue 22: the files --resume reads are untrusted input. A FIFO in place of
// either blocked forever in open(); /dev/zero or a huge file ran out of
// memory after 15-25 s. Each is now exit 2 within a few seconds (timeout(1)
// gives 124 if not), naming the file, and the folder is left as it was.
TEST(TunerCliTest, ResumeFilesAreUntrustedInput) {
  TempDir tmp;
  const CliResult a = run_command(kTuner, tmp, {"--quick", "--max-evals", "6", "--no-plots", "--out", (tmp / "a").string()});
  ASSERT_EQ(a.rc, 0) << a.err;
  struct Case {
    const char* name;
    const char* file;
    std::function<void(const fs::path&)> make;
    const char* message;
  };
  const std::vector<Case> cases{
      {"fifo_records", "evaluations.csv", [](const fs::path& p) { ASSERT_EQ(::mkfifo(p.c_str(), 0600), 0); },
       "evaluations\\.csv: not a regular file \\(a tuner record file must be a file, not a directory, a device or a FIFO\\)"},
      {"fifo_summary", "summary.json", [](const fs::path& p) { ASSERT_EQ(::mkfifo(p.c_str(), 0600), 0); },
       "summary\\.json: not a regular file \\(a tuner summary must be a file, not a directory, a device or a FIFO\\)"},
      {"dev_zero", "evaluations.csv", [](const fs::path& p) { fs::create_symlink("/dev/zero", p); },
       "evaluations\\.csv: a symbolic link \\(a tuner record file must be a file of its own\\)"},
      {"huge_records", "evaluations.csv",
       [](const fs::path& p) {
         write_text(p, "x");
         fs::resize_file(p, (std::uintmax_t{600} << 20));  // sparse: no disk used
       },
       "evaluations\\.csv: 629145600 bytes: larger than the limit of 536870912 bytes for a tuner record file"},
      {"directory", "summary.json", [](const fs::path& p) { fs::create_directory(p); },
       "summary\\.json: not a regular file \\(a tuner summary must be a file, not a directory, a device or a FIFO\\)"},
  };
  for (const Case& c : cases) {
    const fs::path dir = tmp / c.name;
    fs::copy(tmp / "a", dir, fs::copy_options::recursive);
    fs::remove(dir / c.file);
    c.make(dir / c.file);
    const auto listing = [&] {
      std::vector<std::string> names;
      for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
      std::sort(names.begin(), names.end());
      return names;
    };
    const std::vector<std::string> before = listing();
    const CliResult r = run_command("timeout", tmp, {"20", kTuner, "--quick", "--max-evals", "6", "--no-plots", "--resume", dir.string()});
    EXPECT_EQ(r.rc, 2) << c.name << ": " << r.err;
    EXPECT_TRUE(matches(r.err, std::string("^error: --resume: .*") + c.message + "\n$")) << c.name << ": " << r.err;
    EXPECT_EQ(listing(), before) << c.name << ": the folder is left as it was";
  }
}

// Issue 22: --resume trusted the record file: a foreign run's evaluations.csv,
// a tampered metric or reference row were used and changed every output.
// summary.json now holds the FNV-1a of evaluations.csv; any other file is
// exit 2 and the folder is left as it was.
TEST(TunerCliTest, ResumeRefusesARecordFileTheSummaryWasNotWrittenWith) {
  TempDir tmp;
  for (const char* seed : {"1", "2"}) {
    const CliResult r = run_command(kTuner, tmp, {"--quick", "--max-evals", "6", "--no-plots", "--seed", seed, "--out", (tmp / seed).string()});
    ASSERT_EQ(r.rc, 0) << r.err;
  }
  const std::string own = read_text(tmp / "1/evaluations.csv");
  std::string tampered = own;
  const std::size_t row = tampered.find('\n') + 1, cell = tampered.find(",ok,", row) + 4;
  ASSERT_NE(tampered.find(",ok,", row), std::string::npos);
  tampered[cell] = tampered[cell] == '1' ? '2' : '1';  // the first metric of the first row, one digit
  const std::vector<std::pair<std::string, std::string>> cases{{"foreign", read_text(tmp / "2/evaluations.csv")}, {"tampered", tampered}};
  for (const auto& [name, text] : cases) {
    fs::copy(tmp / "1", tmp / name, fs::copy_options::recursive);
    write_text(tmp / name / "evaluations.csv", text);
    const CliResult r = run_command(kTuner, tmp, {"--quick", "--max-evals", "6", "--no-plots", "--resume", (tmp / name).string()});
    EXPECT_EQ(r.rc, 2) << name << ": " << r.err;
    EXPECT_TRUE(matches(r.err, "^error: --resume: .*/evaluations\\.csv: changed since the tuner wrote it \\(FNV-1a [0-9a-f]{16}, "
                               "summary\\.json's evaluations_fnv1a \"[0-9a-f]{16}\"\\)"))
        << name << ": " << r.err;
    EXPECT_EQ(read_text(tmp / name / "evaluations.csv"), text) << name;
  }
  // A summary without the digest (an older tuner's) is not resumed from either.
  fs::copy(tmp / "1", tmp / "old", fs::copy_options::recursive);
  nlohmann::json summary = nlohmann::json::parse(read_text(tmp / "old/summary.json"));
  summary.erase("evaluations_fnv1a");
  write_text(tmp / "old/summary.json", summary.dump(2));
  const CliResult old = run_command(kTuner, tmp, {"--quick", "--max-evals", "6", "--no-plots", "--resume", (tmp / "old").string()});
  EXPECT_EQ(old.rc, 2) << old.err;
  EXPECT_TRUE(matches(old.err, "summary\\.json: not a tuner summary of this version")) << old.err;
  // The untouched folder resumes.
  const CliResult ok = run_command(kTuner, tmp, {"--quick", "--max-evals", "6", "--no-plots", "--resume", (tmp / "1").string()});
  EXPECT_EQ(ok.rc, 0) << ok.err;
  EXPECT_EQ(read_text(tmp / "1/evaluations.csv"), own);
}

}  // namespace

// ---------------------------------------------------------------------------
// Through the CLI, on the paper scenario: pareto.csv is the non-dominated set
// of the in-space rows of evaluations.csv, and the recommendation one of them.
// ---------------------------------------------------------------------------

namespace {
struct CsvTable {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::size_t col(const std::string& n) const {
    const auto it = std::find(header.begin(), header.end(), n);
    EXPECT_NE(it, header.end()) << n;
    return static_cast<std::size_t>(it - header.begin());
  }
};
CsvTable read_csv(const fs::path& p) {
  std::istringstream in(read_text(p));
  CsvTable t;
  std::string line;
  std::getline(in, line);
  t.header = split_csv_line(line);
  while (std::getline(in, line))
    if (!line.empty()) t.rows.push_back(split_csv_line(line));
  return t;
}
double as_num(const std::string& s) { return s == "nan" ? NAN : std::stod(s); }
}  // namespace

TEST(TunerFrontCli, ParetoCsvIsTheFrontOfTheInSpaceRowsOfEvaluationsCsv) {
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 4; ++trial) {
    const Config c = random_config(rng);
    TempDir tmp;
    std::vector<std::string> args{"--quick", "--no-plots", "--max-evals", "30", "--threads", "2", "--out", (tmp / "t").string()};
    std::string tune;
    for (const auto& t : c.tune) tune += (tune.empty() ? "" : ",") + t;
    args.insert(args.end(), {"--tune", tune});
    for (const auto& [n, b] : c.bounds) args.insert(args.end(), {"--bounds", n + "=" + num(b.first) + ":" + num(b.second)});
    for (const auto& [n, v] : c.fixed)
      if (std::find(c.tune.begin(), c.tune.end(), n) == c.tune.end()) args.insert(args.end(), {"--fix", n + "=" + num(v)});
    const CliResult r = run_command(kTuner, tmp, args);
    ASSERT_TRUE(r.rc == 0 || r.rc == 1) << c.text << "\n" << r.err;
    const CsvTable ev = read_csv(tmp / "t/evaluations.csv"), pa = read_csv(tmp / "t/pareto.csv");
    const std::size_t cg = ev.col("gamma"), ce = ev.col("epsilon"), ck = ev.col("kd"), cn = ev.col("eta"), c1 = ev.col("mb1"),
                      c2 = ev.col("mb2"), ct = ev.col("track"), cc = ev.col("chatter"), cs = ev.col("status");
    std::vector<Point2> pts;
    std::vector<bool> ok;
    for (const auto& row : ev.rows) {
      Gains g;
      g.gamma = as_num(row[cg]), g.epsilon = as_num(row[ce]), g.kd = as_num(row[ck]), g.eta = as_num(row[cn]);
      g.mb = {as_num(row[c1]), as_num(row[c2])};
      pts.push_back({as_num(row[ct]), as_num(row[cc])});
      ok.push_back(row[cs] == "ok" && in_config(c, g));
    }
    const std::set<std::size_t> want = brute_front(pts, ok);
    std::set<std::string> want_rows, got_rows;
    for (std::size_t i : want) {
      std::string k;
      for (std::size_t j = 0; j < ev.header.size(); ++j) k += ev.rows[i][j] + ",";
      want_rows.insert(k);
    }
    ASSERT_EQ(pa.header.size(), ev.header.size() + 3) << "pareto.csv: evaluations.csv's columns + knee, recommended, paper";
    int recommended = 0;
    for (const auto& row : pa.rows) {
      std::string k;
      for (std::size_t j = 0; j < ev.header.size(); ++j) k += row[j] + ",";
      got_rows.insert(k);
      recommended += row[pa.col("recommended")] == "1";
    }
    EXPECT_EQ(got_rows, want_rows) << c.text;
    EXPECT_EQ(recommended, 1) << c.text << ": the recommendation is one of the front's rows";
  }
}
