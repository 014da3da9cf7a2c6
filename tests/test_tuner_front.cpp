// The tuner's answer (issue 18, A1, A2, A5, A7): the front, knee and
// recommendation come from every in-space record after the last stage; the
// studies and the sensitivity stay inside the user's space; resume keeps
// failures byte for byte. Property tests over random --tune/--fix/--bounds
// configurations, in process (a synthetic trade-off) and through the CLI on
// the paper scenario.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <random>
#include <set>
#include <sstream>

#include "cli_support.hpp"
#include "switchtune/tuning/pareto.hpp"
#include "switchtune/tuning/tuner.hpp"

using namespace switchtune;
using namespace switchtune::tuning;
namespace fs = std::filesystem;
using switchtune_test::CliResult;
using switchtune_test::read_text;
using switchtune_test::run_command;
using switchtune_test::TempDir;

namespace {

const std::string kTuner = SWITCHTUNE_TUNER_EXE;

// A trade-off with a failing corner: tracking improves with gamma and kd and
// worsens with epsilon; chatter grows with gamma and kd and falls with
// epsilon; eta and MB shift both a little. gamma > 80 with epsilon < 3e-4 fails
// with a detailed message (as a simulation that went NaN would).
EvalFn tradeoff() {
  return [](const Gains& g, EvalRecord& r, Residuals* res) {
    if (g.gamma > 80.0 && g.epsilon < 3e-4) {
      r.status = "nan_state";
      r.reason = "state is NaN at t = 0.1234 s (joint 2), gamma " + num(g.gamma);
      return;
    }
    const double mb = g.mb.empty() ? 0.0 : g.mb[0];
    const double track = (1.0 + 30.0 * g.epsilon) / (g.gamma * std::pow(g.kd, 0.3)) * (1.0 + 0.01 * std::log1p(g.eta)) + 1e-4 * mb;
    const double chatter = std::sqrt(g.gamma) * std::pow(g.kd, 0.2) * (1.0 + 1e-3 / g.epsilon) * (1.0 + 0.002 * mb);
    r.status = "ok";
    r.metrics.e_rms_settled = {track, 0.5 * track};
    r.metrics.tv_tau = {chatter, 0.25 * chatter};
    r.metrics.hf_power_share = {0.0, 0.0};
    r.metrics.switch_rate = {0.0, 0.0};
    r.metrics.tau_max = {g.kd, 0.5 * g.kd};
    r.metrics.f_max = {1.0, 1.0};
    if (res) {
      res->tracking = {track, 0.5 * track};
      res->torque_increments = {chatter};
    }
  };
}

struct Config {
  std::vector<std::string> tune;                 // free parameters
  std::map<std::string, double> fixed;           // name -> value (every other parameter)
  std::map<std::string, std::pair<double, double>> bounds;  // free name -> [lo, hi]
  std::string text;                              // for messages
};

/// The default bounds (ParameterSpace::standard), restated here on purpose.
std::pair<double, double> default_bounds(const std::string& p) {
  if (p == "gamma") return {1.0, 100.0};
  if (p == "epsilon") return {1e-4, 0.1};
  if (p == "kd") return {1.0, 100.0};
  if (p == "eta") return {0.01, 100.0};
  return {0.0, 50.0};
}

/// A random configuration: which of gamma, epsilon, kd, eta, mb are tuned (at
/// least one), bounds narrowed at random, the rest fixed at a random value
/// inside the default range or at the paper's.
Config random_config(std::mt19937_64& rng) {
  const std::vector<std::string> names{"gamma", "epsilon", "kd", "eta", "mb"};
  const std::map<std::string, double> paper{{"gamma", 10.0}, {"epsilon", 0.01}, {"kd", 30.0}, {"eta", 1.0}, {"mb", 0.2}};
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Config c;
  while (c.tune.empty())
    for (const auto& n : names)
      if (u(rng) < 0.45) c.tune.push_back(n);
  for (const auto& n : names) {
    auto [lo, hi] = default_bounds(n);
    const bool log = n != "mb";
    auto at = [&](double f) { return log ? std::pow(10.0, std::log10(lo) + f * (std::log10(hi) - std::log10(lo))) : lo + f * (hi - lo); };
    const bool free = std::find(c.tune.begin(), c.tune.end(), n) != c.tune.end();
    if (free) {
      if (u(rng) < 0.6) {
        double a = u(rng), b = u(rng);
        if (a > b) std::swap(a, b);
        if (b - a < 0.1) b = std::min(1.0, a + 0.1), a = b - 0.1;
        c.bounds[n] = {at(a), at(b)};
      }
    } else {
      c.fixed[n] = u(rng) < 0.5 ? paper.at(n) : at(u(rng));
    }
  }
  std::ostringstream s;
  s << "--tune";
  for (const auto& t : c.tune) s << " " << t;
  for (const auto& [n, b] : c.bounds) s << " --bounds " << n << "=" << num(b.first) << ":" << num(b.second);
  for (const auto& [n, v] : c.fixed) s << " --fix " << n << "=" << num(v);
  c.text = s.str();
  return c;
}

ParameterSpace space_of(const Config& c) {
  ParameterSpace sp = ParameterSpace::standard(Gains{}, false);
  for (const auto& [n, b] : c.bounds) sp.set_bounds(n, b.first, b.second);
  for (const auto& [n, v] : c.fixed) sp.fix(n, v);
  return sp;
}

/// In the space of `c`: an independent statement of ParameterSpace::contains.
bool in_config(const Config& c, const Gains& g) {
  auto value = [&](const std::string& n) { return n == "gamma" ? g.gamma : n == "epsilon" ? g.epsilon : n == "kd" ? g.kd : n == "eta" ? g.eta : g.mb[0]; };
  if (g.mb.size() != 2 || g.mb[0] != g.mb[1]) return false;
  for (const std::string n : {"gamma", "epsilon", "kd", "eta", "mb"}) {
    if (auto f = c.fixed.find(n); f != c.fixed.end()) {
      if (value(n) != f->second) return false;
      continue;
    }
    const auto b = c.bounds.count(n) ? c.bounds.at(n) : default_bounds(n);
    if (!(value(n) >= b.first && value(n) <= b.second)) return false;
  }
  return true;
}

/// Indices of the non-dominated rows (finite track and chatter) among `ok`,
/// by brute force.
std::set<std::size_t> brute_front(const std::vector<Point2>& p, const std::vector<bool>& ok) {
  std::set<std::size_t> out;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (!ok[i] || !std::isfinite(p[i].track) || !std::isfinite(p[i].chatter)) continue;
    bool dom = false, dup = false;
    for (std::size_t j = 0; j < p.size() && !dom; ++j) {
      if (j == i || !ok[j] || !std::isfinite(p[j].track) || !std::isfinite(p[j].chatter)) continue;
      const bool le = p[j].track <= p[i].track && p[j].chatter <= p[i].chatter;
      dom = le && (p[j].track < p[i].track || p[j].chatter < p[i].chatter);
      dup = dup || (j < i && p[j].track == p[i].track && p[j].chatter == p[i].chatter);
    }
    if (!dom && !dup) out.insert(i);
  }
  return out;
}

TunerOptions options_of(const Config& c, std::uint64_t seed) {
  TunerOptions o;
  o.space = space_of(c);
  Gains paper;  // the scenario's own gains: the normalisers (may be outside the space)
  o.reference_gains = paper;
  o.max_evals = 60;
  o.grid_n = 5;
  o.sweep_n = 4;
  o.seed = seed;
  o.threads = 2;
  o.local_starts = 2;
  o.epsilon_constraint_runs = 2;
  return o;
}

}  // namespace

// A1 + A2: for random configurations, the front is the non-dominated set of
// the in-space feasible records (every record, sensitivity included), the
// knee and the recommendation are on it, and no study or sensitivity record
// lies outside the space.
TEST(TunerFrontProperty, FrontIsTheNonDominatedSetOfTheInSpaceRecords) {
  std::mt19937_64 rng(20261217);
  int with_fixed_gamma = 0, reference_outside = 0, clamped = 0, at_rec = 0, moved = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const Config c = random_config(rng);
    TunerOptions o = options_of(c, 1 + trial);
    const TuningRun run = run_tuning(tradeoff(), o);
    const std::vector<EvalRecord> recs = run.records.all();
    ASSERT_EQ(run.in_space.size(), recs.size()) << c.text;
    std::vector<Point2> pts;
    std::vector<bool> ok;
    for (std::size_t i = 0; i < recs.size(); ++i) {
      const bool in = in_config(c, recs[i].gains);
      EXPECT_EQ(static_cast<bool>(run.in_space[i]), in) << c.text << ": record " << i << " (" << recs[i].stage << ")";
      pts.push_back({recs[i].track, recs[i].chatter});
      ok.push_back(in && recs[i].ok());
      if (recs[i].stage == "grid" || recs[i].stage == "sweep_gamma" || recs[i].stage == "sweep_epsilon" ||
          recs[i].stage == "sensitivity" || recs[i].stage == "global" || recs[i].stage == "local") {
        EXPECT_TRUE(in) << c.text << ": a " << recs[i].stage << " record outside the space: gamma " << recs[i].gains.gamma << " eps "
                        << recs[i].gains.epsilon << " kd " << recs[i].gains.kd;
      }
    }
    const std::set<std::size_t> want = brute_front(pts, ok);
    const std::set<std::size_t> got(run.front.begin(), run.front.end());
    EXPECT_EQ(got, want) << c.text;
    ASSERT_FALSE(run.front.empty()) << c.text;
    EXPECT_TRUE(got.count(run.knee)) << c.text;
    EXPECT_TRUE(got.count(run.recommended)) << c.text << ": the recommendation is on the front";
    // The rows are at the recommendation, or at the previous one when the
    // recommendation moved by < 0.1 % in both terms (or the rounds ran out).
    if (!run.sensitivity_at_recommendation) {
      ASSERT_LT(run.sensitivity_record, recs.size()) << c.text;
      const EvalRecord &now = recs[run.recommended], &was = recs[run.sensitivity_record];
      const bool close = std::abs(now.track / was.track - 1.0) < 1e-3 && std::abs(now.chatter / was.chatter - 1.0) < 1e-3;
      EXPECT_TRUE(close || run.sensitivity_rounds == 8) << c.text;
      EXPECT_FALSE(run.notes.empty()) << c.text;
      ++moved;
    } else {
      ++at_rec;
    }
    for (const SensitivityRow& s : run.sensitivity) {
      const auto b = c.bounds.count(s.parameter) ? c.bounds.at(s.parameter) : default_bounds(s.parameter);
      EXPECT_GE(s.value, b.first) << c.text;
      EXPECT_LE(s.value, b.second) << c.text;
      EXPECT_EQ(s.clamped, s.value != s.requested) << c.text;
      clamped += s.clamped;
    }
    with_fixed_gamma += c.fixed.count("gamma") ? 1 : 0;
    reference_outside += run.in_space[run.reference] ? 0 : 1;
  }
  // The battery covered what it is for.
  EXPECT_GT(with_fixed_gamma, 5);
  EXPECT_GT(reference_outside, 5);
  EXPECT_GT(clamped, 0);
  EXPECT_GE(at_rec, 10) << "often the rows are at the recommendation itself (" << moved << " not)";
}

// A2: a fixed gamma is held by every study point; the sweep along gamma is
// not run; the sweeps' epsilons are clipped into the bounds.
TEST(TunerFrontProperty, StudiesStayInsideTheSpace) {
  Config c;
  c.tune = {"epsilon"};
  c.fixed = {{"gamma", 10.0}, {"kd", 5.0}, {"eta", 1.0}, {"mb", 0.2}};
  c.bounds = {{"epsilon", {0.03, 0.1}}};
  TunerOptions o = options_of(c, 1);
  const TuningRun run = run_tuning(tradeoff(), o);
  EXPECT_TRUE(run.sweep_gamma.empty()) << "no sweep along a fixed gamma";
  EXPECT_TRUE(run.sweep_epsilons.empty());
  ASSERT_EQ(run.sweep_gammas, std::vector<double>{10.0});
  for (std::size_t i : run.grid) {
    const EvalRecord r = run.records[i];
    EXPECT_EQ(r.gains.gamma, 10.0);
    EXPECT_EQ(r.gains.kd, 5.0);
    EXPECT_GE(r.gains.epsilon, 0.03);
    EXPECT_LE(r.gains.epsilon, 0.1);
  }
  const EvalRecord rec = run.records[run.recommended];
  EXPECT_EQ(rec.gains.gamma, 10.0);
  EXPECT_EQ(rec.gains.kd, 5.0);
  // The sweep of epsilon at gamma 3, 10, 30 becomes one curve at the fixed 10;
  // at the default bounds the requested epsilons 0.003 and 0.01 are clipped.
  c.tune = {"gamma", "epsilon"};
  c.fixed.erase("gamma");
  c.bounds = {{"epsilon", {0.005, 0.1}}, {"gamma", {5.0, 20.0}}};
  const TuningRun b = run_tuning(tradeoff(), options_of(c, 1));
  EXPECT_EQ(b.sweep_epsilons, (std::vector<double>{0.005, 0.01, 0.03}));
  EXPECT_EQ(b.sweep_gammas, (std::vector<double>{5.0, 10.0, 20.0}));
}

// A7: a resumed run is byte-identical, failed records and their messages included.
TEST(TunerFrontProperty, ResumeKeepsFailuresByteForByte) {
  Config c;
  c.tune = {"gamma", "epsilon"};
  c.fixed = {{"kd", 30.0}, {"eta", 1.0}, {"mb", 0.2}};
  TunerOptions o = options_of(c, 3);
  const TuningRun full = run_tuning(tradeoff(), o);
  const std::string text = records_csv(full.records.all(), 2);
  int failed = 0;
  for (const EvalRecord& r : full.records)
    if (!r.ok()) {
      ++failed;
      EXPECT_NE(r.reason.find("state is NaN at t = 0.1234 s (joint 2)"), std::string::npos) << r.reason;
    }
  ASSERT_GT(failed, 0) << "the configuration must hold failures";
  TunerOptions orr = o;
  orr.resume = std::make_shared<const std::vector<EvalRecord>>(parse_records_csv(text, "evaluations.csv", 2));
  const TuningRun resumed = run_tuning(tradeoff(), orr);
  EXPECT_EQ(records_csv(resumed.records.all(), 2), text);
  // Only the Ceres stage simulates again (it needs residuals, which no file holds).
  EXPECT_EQ(resumed.reused + resumed.simulations, full.simulations);
  EXPECT_GT(resumed.reused, failed);
}

// A5: the distance to the knee has a floor on each axis' scale: a front
// spanning 1.4 % of chatter (log10 range 0.0137, as the ideal paper front) does
// not turn a 25 % chatter difference into 7 scaled units.
TEST(TunerFrontProperty, KneeDistanceScaleHasAFloor) {
  const std::vector<Point2> p{{-1.0, 0.0137}, {-0.5, 0.005}, {-0.187, 0.0}};  // log10 (track, chatter)
  const std::vector<std::size_t> f = pareto_front(p);
  ASSERT_EQ(f.size(), 3u);
  const Point2 ref{-0.5, 0.005 + std::log10(1.25)};  // 25 % more chatter than the middle point
  EXPECT_NEAR(scaled_distance(p, f, ref, p[1]), std::log10(1.25), 1e-12) << "was log10(1.25) / 0.0137 = 7.07";
  // A range above the floor still scales: 3 decades of tracking count as 1.
  const std::vector<Point2> q{{-3.0, 0.5}, {-1.0, 0.2}, {0.0, 0.0}};
  EXPECT_NEAR(scaled_distance(q, pareto_front(q), {-1.5, 0.2}, q[1]), 0.5 / 3.0, 1e-12);
}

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
