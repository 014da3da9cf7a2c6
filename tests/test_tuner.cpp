// The tuner (tuning/): Pareto front and knee against hand-made sets, each
// search stage and the whole pipeline on synthetic objectives with known
// optima, the paper scenario with a small budget, determinism across thread
// counts, resume after an interrupt, --require verified, and the tuner CLI's
// bad input.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>
#include <set>
#include <sstream>
#include <thread>

#include "cli_support.hpp"
#include "switchtune/io/scenario.hpp"
#include "switchtune/tuning/tuner.hpp"

namespace {

using namespace switchtune;
using namespace switchtune::tuning;
using namespace switchtune_test;

const std::string kSourceDir = SWITCHTUNE_SOURCE_DIR;
const std::string kTuner = SWITCHTUNE_TUNER_EXE;

// ---------------------------------------------------------------------------
// Pareto front and knee
// ---------------------------------------------------------------------------

TEST(ParetoTest, HandMadeSetFrontAndKnee) {
  // An L-shaped front with a clear knee at (1, 1); dominated points, a duplicate and a NaN.
  const std::vector<Point2> p{{0.1, 10}, {1, 1}, {10, 0.1}, {2, 2}, {5, 5}, {1, 1}, {NAN, 0}, {0.5, 4}, {4, 0.5}, {10, 10}};
  const std::vector<std::size_t> f = pareto_front(p);
  EXPECT_EQ(f, (std::vector<std::size_t>{0, 7, 1, 8, 2}));
  EXPECT_EQ(knee(p, f), 1u);
  EXPECT_TRUE(dominated(p, {2, 2}));
  EXPECT_FALSE(dominated(p, {1, 1}));
  EXPECT_FALSE(dominated(p, {0.05, 20}));
  // One or two points: the smaller scaled sum.
  EXPECT_EQ(knee(p, {0}), 0u);
  const std::vector<Point2> two{{0, 1}, {0.5, 0.2}};
  EXPECT_EQ(knee(two, pareto_front(two)), 1u);
}

TEST(ParetoTest, RandomSetsFrontIsExactlyTheNonDominatedSet) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<Point2> p(1 + rng() % 60);
    for (auto& x : p) x = {std::round(u(rng) * 20) / 20, std::round(u(rng) * 20) / 20};  // ties on purpose
    const std::vector<std::size_t> f = pareto_front(p);
    std::vector<bool> on(p.size(), false);
    for (std::size_t i : f) on[i] = true;
    for (std::size_t i = 0; i < p.size(); ++i) {
      bool dup_earlier = false;
      for (std::size_t j = 0; j < i; ++j) dup_earlier |= p[j].track == p[i].track && p[j].chatter == p[i].chatter;
      EXPECT_EQ(on[i], !dominated(p, p[i]) && !dup_earlier) << "trial " << trial << " point " << i;
    }
    for (std::size_t k = 1; k < f.size(); ++k) {
      EXPECT_LT(p[f[k - 1]].track, p[f[k]].track);
      EXPECT_GT(p[f[k - 1]].chatter, p[f[k]].chatter);
    }
    const std::size_t kn = knee(p, f);
    EXPECT_TRUE(on[kn]);
  }
}

// ---------------------------------------------------------------------------
// Synthetic objectives with known optima
// ---------------------------------------------------------------------------

// track = 1 + (log10 gamma - log10 30)^2 + (log10 eps + 2.5)^2, chatter = 1: the
// weighted objective's minimum is at gamma = 30, eps = 10^-2.5. Residuals: the
// two log offsets (and a constant), so the least-squares minimum is the same point.
EvalFn bowl() {
  return [](const Gains& g, EvalRecord& r, Residuals* res) {
    const double a = std::log10(g.gamma) - std::log10(30.0), b = std::log10(g.epsilon) + 2.5;
    r.status = "ok";
    r.metrics.e_rms_settled = {1.0 + a * a + b * b, 0.0};
    r.metrics.tv_tau = {1.0, 0.0};
    r.metrics.hf_power_share = {0.0, 0.0};
    r.metrics.switch_rate = {0.0, 0.0};
    r.metrics.tau_max = {1.0, 1.0};
    r.metrics.f_max = {1.0, 1.0};
    if (res) {
      res->tracking = {a, b, 1.0};
      res->torque_increments = {1.0};
    }
  };
}

TunerOptions two_d_options() {
  TunerOptions o;
  o.space = ParameterSpace::standard(Gains{}, false);
  for (const char* p : {"kd", "eta", "mb"}) o.space.fix(p, o.space.spec(p).value);
  o.reference_gains = Gains{};
  o.studies = false;
  o.threads = 1;
  return o;
}

struct StageCase {
  const char* algorithm;
  bool local;
  long budget;
  double tol_log10;  // accepted distance from the optimum in log10 units
};

void PrintTo(const StageCase& c, std::ostream* os) { *os << c.algorithm; }

class SyntheticStageTest : public testing::TestWithParam<StageCase> {};

TEST_P(SyntheticStageTest, FindsTheKnownOptimum) {
  const StageCase c = GetParam();
  TunerOptions o = two_d_options();
  Engine E(bowl(), o);
  const ParameterSpace& sp = o.space;
  const RecordFn f = [](const RecordHead& r) { return r.objective; };
  // Local stages start away from the optimum: gamma = 5, eps = 0.03.
  Gains start;
  start.gamma = 5.0;
  start.epsilon = 0.03;
  const std::vector<double> u0 = c.local ? sp.to_unit(sp.from_gains(start)) : sp.to_unit(sp.start());
  const StageReport rep = std::string(c.algorithm) == "ceres"
                              ? ceres_stage(E, sp, Gains{}, u0, c.budget)
                              : nlopt_stage(E, sp, "s", c.algorithm, u0, c.budget, 3, f, nullptr, c.local ? 0.1 : 0.0);
  ASSERT_FALSE(E.records().empty()) << rep.termination;
  std::size_t best = 0;
  for (std::size_t i = 1; i < E.records().size(); ++i)
    if (E.records()[i].objective < E.records()[best].objective) best = i;
  const Gains g = E.records()[best].gains;
  EXPECT_NEAR(std::log10(g.gamma), std::log10(30.0), c.tol_log10) << c.algorithm << ": " << rep.termination;
  EXPECT_NEAR(std::log10(g.epsilon), -2.5, c.tol_log10) << c.algorithm << ": " << rep.termination;
  EXPECT_LE(E.stage_done(), c.budget) << "the engine enforces the budget";
}

INSTANTIATE_TEST_SUITE_P(Stages, SyntheticStageTest,
                         testing::Values(StageCase{"GN_DIRECT_L", false, 300, 0.05}, StageCase{"GN_CRS2_LM", false, 400, 0.05},
                                         StageCase{"GN_ISRES", false, 1500, 0.1}, StageCase{"LN_BOBYQA", true, 200, 0.01},
                                         StageCase{"LN_SBPLX", true, 300, 0.01}, StageCase{"LN_COBYLA", true, 300, 0.01},
                                         StageCase{"ceres", true, 200, 0.01}),
                         [](const auto& i) { return std::string(i.param.algorithm); });

TEST(SyntheticStageTest, BudgetIsEnforcedEvenWhenTheAlgorithmWouldOverrun) {
  TunerOptions o = two_d_options();
  Engine E(bowl(), o);
  const RecordFn f = [](const RecordHead& r) { return r.objective; };
  const StageReport rep = nlopt_stage(E, o.space, "s", "LN_COBYLA", {0.1, 0.9}, 7, 1, f, nullptr, 0.1);
  EXPECT_EQ(E.records().size(), 7u);
  EXPECT_EQ(rep.termination, "forced_stop (evaluation budget)");
}

TEST(SyntheticStageTest, ProgressReportsTheBestObjectiveSoFar) {
  TunerOptions o = two_d_options();
  std::vector<std::pair<long, double>> seen;  // (records so far, best reported)
  o.progress = [&](const Progress& p) { seen.emplace_back(p.total, p.best); };
  Engine E(bowl(), o);
  const RecordFn f = [](const RecordHead& r) { return r.objective; };
  nlopt_stage(E, o.space, "s", "GN_DIRECT_L", o.space.to_unit(o.space.start()), 60, 1, f);
  ASSERT_EQ(seen.size(), E.records().size());
  double best = INFINITY;
  for (std::size_t i = 0; i < seen.size(); ++i) {
    best = std::min(best, E.records()[i].objective);
    EXPECT_EQ(seen[i].first, static_cast<long>(i + 1));
    EXPECT_EQ(seen[i].second, best) << "after record " << i;
  }
  EXPECT_LT(best, E.records().front().objective) << "the search improved on its first point";
}

TEST(SyntheticPipelineTest, WholePipelineFindsTheOptimumAndRecommendsIt) {
  TunerOptions o = two_d_options();
  o.user_weights = true;  // recommend the best objective
  o.max_evals = 300;
  o.studies = true;
  o.grid_n = 5;
  o.sweep_n = 4;
  const TuningRun run = run_tuning(bowl(), o);
  const Gains g = run.records[run.recommended].gains;
  EXPECT_EQ(run.recommendation_rule, "best objective");
  EXPECT_NEAR(std::log10(g.gamma), std::log10(30.0), 0.01);
  EXPECT_NEAR(std::log10(g.epsilon), -2.5, 0.01);
  EXPECT_EQ(run.grid.size(), 25u);
  EXPECT_EQ(run.sweep_gamma.size(), 3u * 4u);
  // Identical gain sets are never evaluated twice.
  std::set<std::vector<double>> keys;
  for (const EvalRecord& r : run.records) EXPECT_TRUE(keys.insert(gains_key(r.gains)).second);
  ASSERT_FALSE(run.stages.empty());
  EXPECT_EQ(run.stages[0].name, "global");
}

// A trade-off: track falls and chatter rises with gamma; the knee is at gamma = 10
// (track = 1 + (10/gamma)^4, chatter = 1 + (gamma/10)^4 on log axes bends at 10).
TEST(SyntheticPipelineTest, KneeOfASymmetricTradeOff) {
  TunerOptions o = two_d_options();
  o.space.fix("epsilon", 0.01);
  o.max_evals = 120;
  o.studies = true;
  o.grid_n = 41;
  const EvalFn fn = [](const Gains& g, EvalRecord& r, Residuals*) {
    const double x = g.gamma / 10.0;
    r.status = "ok";
    r.metrics.e_rms_settled = {1.0 + std::pow(x, -4.0), 0.0};
    r.metrics.tv_tau = {1.0 + std::pow(x, 4.0), 0.0};
    r.metrics.tau_max = {1, 1};
    r.metrics.f_max = {1, 1};
  };
  o.use_ceres = false;
  const TuningRun run = run_tuning(fn, o);
  EXPECT_EQ(run.recommendation_rule, "knee");
  EXPECT_NEAR(std::log10(run.records[run.knee].gains.gamma), 1.0, 0.06);
  EXPECT_GT(run.front.size(), 10u);
}

TEST(SyntheticPipelineTest, FailedCandidatesAreInfeasibleRecordsNeverCrashes) {
  TunerOptions o = two_d_options();
  o.user_weights = true;
  o.max_evals = 120;
  o.studies = true;
  o.grid_n = 6;
  // Every gamma above 20 "fails to simulate"; the unconstrained optimum (30) is out of reach.
  const EvalFn base = bowl();
  const EvalFn fn = [base](const Gains& g, EvalRecord& r, Residuals* res) {
    if (g.gamma > 20.0) {
      r.status = "integrator_failure";
      r.reason = "synthetic failure at gamma " + num(g.gamma);
      return;
    }
    if (g.gamma > 19.0) throw InputError("gamma: " + num(g.gamma) + ": synthetic invalid gain");
    base(g, r, res);
  };
  const TuningRun run = run_tuning(fn, o);
  long failed = 0, invalid = 0;
  for (const EvalRecord& r : run.records) {
    if (r.status == "integrator_failure") {
      ++failed;
      EXPECT_FALSE(r.feasible);
      EXPECT_EQ(r.objective, 1e6);
      EXPECT_NE(r.reason.find("synthetic failure"), std::string::npos) << r.reason;
    }
    if (r.status == "invalid") {
      ++invalid;
      EXPECT_FALSE(r.feasible);
      EXPECT_NE(r.reason.find("synthetic invalid gain"), std::string::npos) << r.reason;
    }
  }
  EXPECT_GT(failed, 0);
  EXPECT_GT(invalid, 0);
  const EvalRecord& rec = run.records[run.recommended];
  EXPECT_TRUE(rec.feasible);
  EXPECT_LE(rec.gains.gamma, 19.0);
  EXPECT_GT(rec.gains.gamma, 15.0) << "the best feasible gamma lies just below the failing region";
}

// ---------------------------------------------------------------------------
// The paper scenario (small budgets)
// ---------------------------------------------------------------------------

Evaluator paper_evaluator(const std::string& name = "paper") {
  Scenario sc = parse_scenario(embedded_scenario_yaml(name), name);
  sc.simulation.integrator.kind = IntegratorKind::fast;
  return Evaluator(build_system(sc), sc.simulation, initial_state(sc), sc.metrics);
}

TunerOptions paper_options() {
  TunerOptions o;
  o.reference_gains = Gains{};
  o.space = ParameterSpace::standard(o.reference_gains, false);
  o.max_evals = 40;
  o.grid_n = 3;
  o.sweep_n = 3;
  o.epsilon_constraint_runs = 1;
  return o;
}

TEST(PaperTuningTest, SearchBeatsThePaperGainsOnTheChosenObjective) {
  const Evaluator ev = paper_evaluator();
  TunerOptions o = paper_options();
  o.user_weights = true;
  o.studies = false;
  const TuningRun run = run_tuning(ev, o);
  const EvalRecord &rec = run.records[run.recommended], &ref = run.records[run.reference];
  EXPECT_EQ(ref.stage, "reference");
  EXPECT_NE(rec.stage, "reference") << "a search stage found the recommendation";
  EXPECT_TRUE(rec.feasible);
  EXPECT_LT(rec.objective, ref.objective);
  // The terms are normalised by an independent evaluation of the paper's gains.
  EvaluationOptions eo;
  eo.integrator = IntegratorKind::fast;
  const Evaluation paper = ev.evaluate(Gains{}, eo);
  ASSERT_TRUE(paper.ok());
  EXPECT_DOUBLE_EQ(rec.track, track_sum(rec.metrics) / track_sum(paper.metrics));
  EXPECT_DOUBLE_EQ(rec.chatter, chatter_sum(rec.metrics, ChatterMetric::tv_tau) / chatter_sum(paper.metrics, ChatterMetric::tv_tau));
}

TEST(PaperTuningTest, SameSeedSameRecordsWhateverTheThreadCount) {
  const Evaluator ev = paper_evaluator();
  TunerOptions o = paper_options();
  o.threads = 1;
  const TuningRun a = run_tuning(ev, o);
  o.threads = 2;
  const TuningRun b = run_tuning(ev, o);
  EXPECT_EQ(records_csv(a.records.all(), 2), records_csv(b.records.all(), 2));
  EXPECT_EQ(a.recommended, b.recommended);
}

TEST(PaperTuningTest, ResumeAfterAnInterruptGivesTheSameRecords) {
  const Evaluator ev = paper_evaluator();
  TunerOptions o = paper_options();
  const TuningRun full = run_tuning(ev, o);
  // Interrupt inside the grid batch, inside the global stage and inside the parallel local starts.
  for (const std::string at : {"grid", "global", "local"}) {
    // The stop request comes from inside the evaluations (as a SIGINT would), so it
    // also reaches the private engines of the parallel local starts.
    std::atomic<bool> stop{false};
    std::atomic<long> calls{0};
    TunerOptions oi = o;
    oi.stop = &stop;
    const EvalFn inner = evaluator_function(ev, oi);
    const EvalFn counting = [&](const Gains& g, EvalRecord& r, Residuals* res) {
      if (r.stage == at && ++calls >= 2) stop = true;  // the second simulation of that stage
      inner(g, r, res);
    };
    const TuningRun cut = run_tuning(counting, oi);
    std::string stage_at_stop;
    for (const EvalRecord& r : cut.records) stage_at_stop = r.stage;
    EXPECT_EQ(stage_at_stop, at) << "the last record comes from the interrupted stage";
    EXPECT_TRUE(cut.interrupted) << at;
    ASSERT_LT(cut.records.size(), full.records.size()) << at;
    // Resume from the written file (round trip through evaluations.csv).
    TunerOptions orr = o;
    orr.resume = std::make_shared<const std::vector<EvalRecord>>(parse_records_csv(records_csv(cut.records.all(), 2), "evaluations.csv", 2));
    const TuningRun resumed = run_tuning(ev, orr);
    EXPECT_EQ(records_csv(resumed.records.all(), 2), records_csv(full.records.all(), 2)) << "cut at " << at << " in " << stage_at_stop;
    EXPECT_EQ(resumed.reused, static_cast<long>(cut.records.size())) << at;
    EXPECT_EQ(resumed.simulations + resumed.reused, full.simulations) << at;
  }

}

TEST(PaperTuningTest, RecordsRoundTripThroughTheCsvExactly) {
  const Evaluator ev = paper_evaluator("paper-encoder");
  TunerOptions o = paper_options();
  o.max_evals = 6;
  o.studies = false;
  o.use_ceres = false;
  o.sensors = "encoder";
  const TuningRun run = run_tuning(ev, o);
  const std::string csv = records_csv(run.records.all(), 2);
  EXPECT_EQ(records_csv(parse_records_csv(csv, "e.csv", 2), 2), csv);
  EXPECT_NE(csv.find("e_rms_settled1,e_rms_settled2"), std::string::npos);
  EXPECT_NE(csv.find("\nreference,encoder,10,0.01,30,1,0.2,0.2,ok,"), std::string::npos) << csv.substr(0, 2000);

  // Streamed in pieces from the record file's rows (as the tuner writes
  // evaluations.csv): the same text, with and without extra columns, for any piece size.
  const auto row = [&](std::size_t k, std::string& out) { out += run.records.row(k); };
  std::vector<std::vector<std::string>> extra;
  for (std::size_t k = 0; k < run.records.size(); ++k) extra.push_back({std::to_string(k), k % 2 ? "a,b" : ""});
  const std::string with_extra = records_csv(run.records.all(), 2, {"x", "y"}, extra);
  for (std::size_t per : {0u, 1u, 2u, 5u, 6u, 256u}) {
    std::string joined, joined_extra;
    std::size_t pieces = 0;
    stream_rows_csv(run.records.size(), 2, row, [&](std::string_view p) { joined += p, ++pieces; }, {}, {}, per);
    stream_rows_csv(run.records.size(), 2, row, [&](std::string_view p) { joined_extra += p; }, {"x", "y"}, extra, per);
    EXPECT_EQ(joined, csv) << per << " rows per piece";
    EXPECT_EQ(joined_extra, with_extra) << per << " rows per piece";
    const std::size_t rows = run.records.size(), p = std::max<std::size_t>(per, 1);
    EXPECT_EQ(pieces, std::max<std::size_t>(1, (rows + p - 1) / p)) << per;
  }
  std::string header_only;
  stream_rows_csv(0, 2, row, [&](std::string_view p) { header_only += p; });
  EXPECT_EQ(header_only, records_csv({}, 2));
  EXPECT_EQ(std::count(header_only.begin(), header_only.end(), '\n'), 1);
}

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
    {"unknown_fixed_parameter", {"--fix", "kdd=3"}, "^error: --fix: kdd: unknown parameter \\(did you mean 'kd'\\?\\)"},
    {"inverted_bounds", {"--bounds", "gamma=100:1"}, "^error: --bounds: gamma=100:1: inverted range: lower > upper$"},
    {"empty_bounds", {"--bounds", "gamma=5:5"}, "^error: --bounds: gamma=5:5: empty range \\(to fix a parameter use --fix gamma=VALUE\\)$"},
    {"log_bound_not_positive", {"--bounds", "gamma=0:10"}, "^error: --bounds/--fix: gamma: bounds \\[0, 10\\]: log scaling needs lower > 0$"},
    {"fixed_outside_bound", {"--tune", "gamma", "--bounds", "epsilon=0.001:0.01", "--fix", "epsilon=0.5"},
     "^error: --fix: epsilon=0\\.5: outside the bounds \\[0\\.001, 0\\.01\\] of epsilon"},
    {"unknown_algorithm", {"--algorithm", "GN_FOO"}, "^error: --algorithm: GN_FOO: unknown global algorithm; choose one of GN_DIRECT_L, GN_CRS2_LM, GN_ISRES$"},
    {"negative_budget", {"--max-evals", "-5"}, "^error: --max-evals: -5: must be in"},
    {"negative_time_limit", {"--time-limit", "-1"}, "^error: --time-limit: -1: must be >= 0"},
    {"bad_weights", {"--weights", "track=1,chat=2"}, "^error: --weights: chat=2: expected track=W or chatter=W$"},
    {"constrained_without_bound", {"--objective", "constrained"}, "^error: --objective: constrained: needs --max-track"},
    {"bad_require", {"--require", "stable"}, "^error: --require: stable: the only requirement is 'verified'$"},
    {"missing_scenario", {"/nonexistent/s.yaml"}, "^error: /nonexistent/s\\.yaml: cannot open the scenario file"},
    {"resume_missing", {"--resume", "/nonexistent/dir"}, "^error: --resume: /nonexistent/dir: no summary.json"},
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

}  // namespace

// A4: the Ceres stage respects the hard bounds (hinge residuals). A synthetic
// least-squares problem whose unconstrained optimum (gamma = 1: chatter
// residual log10 gamma = 0) breaks the tracking bound 10-fold: with the
// hinge, Ceres stays near the bound (gamma = 10); without it, it runs to 1.
TEST(PaperTuningTest, CeresStageRespectsTheTrackingBound) {
  const EvalFn fn = [](const Gains& g, EvalRecord& r, Residuals* res) {
    const double x = std::log10(g.gamma);
    r.status = "ok";
    r.metrics.e_rms_settled = {1.0 / g.gamma, 0.0};  // mean settled RMS = 0.5 / gamma
    r.metrics.tv_tau = {x * x + 1e-3, 0.0};
    r.metrics.hf_power_share = {0.0, 0.0};
    r.metrics.switch_rate = {0.0, 0.0};
    r.metrics.tau_max = {1.0, 1.0};
    r.metrics.f_max = {1.0, 1.0};
    if (res) {
      res->tracking = {1.0 / g.gamma};
      res->torque_increments = {x};
    }
  };
  TunerOptions o = two_d_options();
  o.space.fix("epsilon", 0.01);
  o.objective.kind = ObjectiveKind::constrained;
  o.objective.max_track = 0.05;  // 0.5 / gamma <= 0.05: gamma >= 10
  Engine E(fn, o);
  Gains start;
  start.gamma = 30.0;
  // Normalised at the start (not at gamma = 10, which would be a feasible record on the bound from the outset).
  const StageReport rep = ceres_stage(E, o.space, start, o.space.to_unit(o.space.from_gains(start)), 200);
  // The best feasible point the stage found (trial steps it rejected are records too).
  double best_obj = INFINITY, best_gamma = NAN;
  long ceres = 0, infeasible = 0;
  for (const EvalRecord& r : E.records().all()) {
    if (r.stage != "ceres") continue;
    ++ceres;
    infeasible += !r.feasible;
    if (r.feasible && r.objective < best_obj) best_obj = r.objective, best_gamma = r.gains.gamma;
  }
  std::cout << "[ measured ] synthetic constrained Ceres: best feasible gamma " << best_gamma << ", " << infeasible << " of " << ceres
            << " records infeasible; " << rep.termination << "\n";
  ASSERT_GT(ceres, 3);
  EXPECT_GE(best_gamma, 10.0);
  EXPECT_LT(best_gamma, 11.0) << "the hinge leads Ceres to the bound gamma = 10 (without it, to gamma = 1 and no feasible point near 10)";
  EXPECT_TRUE(std::isfinite(rep.best_after));
}

// On the paper scenario (--objective constrained --max-track 2e-4): the stage
// starts on the bound, where half of its central differences fall outside;
// measured 24 of 42 infeasible with the hinges, 27 of 34 without.
TEST(PaperTuningTest, CeresStageOnThePaperScenarioRespectsTheBound) {
  const Evaluator ev = paper_evaluator();
  TunerOptions o = paper_options();
  o.objective.kind = ObjectiveKind::constrained;
  o.objective.max_track = 2e-4;
  o.user_weights = true;
  o.studies = false;
  o.max_evals = 250;
  o.epsilon_constraint_runs = 0;
  o.moea_algorithm = "none";  // Ceres' share without the multi-objective stage: 50 evaluations
  const TuningRun run = run_tuning(ev, o);
  long ceres = 0, infeasible = 0;
  for (const EvalRecord& r : run.records.all())
    if (r.stage == "ceres") ++ceres, infeasible += !r.feasible;
  std::cout << "[ measured ] Ceres stage, constrained, max_track 2e-4: " << infeasible << " of " << ceres << " records infeasible\n";
  ASSERT_GT(ceres, 20);
  EXPECT_LT(infeasible * 10, ceres * 7) << "fewer than 70 % (79 % without the hinges)";
  EXPECT_TRUE(run.records[run.recommended].feasible);
}

TEST(PaperTuningTest, CeresStageIsSkippedUnderRequireVerified) {
  TunerOptions o = two_d_options();
  o.objective.require_verified = true;
  Engine E(bowl(), o);
  const StageReport rep = ceres_stage(E, o.space, Gains{}, o.space.to_unit(o.space.start()), 50);
  EXPECT_EQ(rep.termination, "skipped (the verifier's verdict is a hard constraint that least squares cannot respect)");
  EXPECT_EQ(rep.evaluations, 0);
}
