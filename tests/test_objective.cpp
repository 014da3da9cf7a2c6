// The tuner's objective (tuning/objective.hpp): score() on random metrics
// against the formulas of the header (weighted and constrained, normalised by
// the paper's sums, a penalty per violated hard constraint, the verifier's
// verdict as a hard constraint with one penalty per failed check), and the
// rows of evaluations.csv read back: a cell that is not what its column holds
// (a number, 0/1, a verdict, check names) is refused naming the column.
#include <gtest/gtest.h>

#include <cmath>
#include <numeric>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "switchtune/core/types.hpp"
#include "switchtune/io/csv.hpp"
#include "switchtune/tuning/objective.hpp"

namespace {

using namespace switchtune;
using namespace switchtune::tuning;

EvalRecord random_record(std::mt19937_64& rng, int joints) {
  std::uniform_real_distribution<double> u(1e-4, 2.0);
  EvalRecord r;
  r.gains.mb.assign(joints, 1.0);
  Metrics& m = r.metrics;
  for (std::vector<double>* v : {&m.e_rms_settled, &m.tv_tau, &m.hf_power_share, &m.tau_max})
    for (int i = 0; i < joints; ++i) v->push_back(u(rng));
  return r;
}

double sum(const std::vector<double>& v) { return std::accumulate(v.begin(), v.end(), 0.0); }

TEST(ScoreTest, RandomMetricsGiveTheHeadersFormulasAndOnePenaltyPerViolatedConstraint) {
  std::mt19937_64 rng(20261218);
  for (int k = 0; k < 400; ++k) {
    const int joints = 1 + static_cast<int>(rng() % 4);
    EvalRecord r = random_record(rng, joints);
    ObjectiveSpec s;
    s.kind = rng() % 2 ? ObjectiveKind::weighted : ObjectiveKind::constrained;
    s.chatter = rng() % 2 ? ChatterMetric::tv_tau : ChatterMetric::hf_power_share;
    s.w_track = std::uniform_real_distribution<double>(0.0, 3.0)(rng);
    s.w_chatter = std::uniform_real_distribution<double>(0.1, 3.0)(rng);
    s.ref_track = std::uniform_real_distribution<double>(0.1, 5.0)(rng);
    s.ref_chatter = std::uniform_real_distribution<double>(0.1, 5.0)(rng);
    if (s.kind == ObjectiveKind::constrained || rng() % 2) s.max_track = std::uniform_real_distribution<double>(0.01, 2.0)(rng);
    if (rng() % 2) s.max_torque = std::uniform_real_distribution<double>(0.01, 2.0)(rng);
    s.require_verified = rng() % 2;
    r.verdict = std::vector<std::optional<Verdict>>{std::nullopt, Verdict::verified, Verdict::violated, Verdict::inconclusive}[rng() % 4];
    if (r.verdict == Verdict::violated)
      for (const Check c : kChecks)
        if (rng() % 3 == 0) r.failed_checks.push_back(c);
    score(s, r);
    const std::string what = "case " + std::to_string(k);

    const double track = sum(r.metrics.e_rms_settled) / s.ref_track;
    const double chatter = sum(s.chatter == ChatterMetric::tv_tau ? r.metrics.tv_tau : r.metrics.hf_power_share) / s.ref_chatter;
    EXPECT_DOUBLE_EQ(r.track, track) << what;
    EXPECT_DOUBLE_EQ(r.chatter, chatter) << what;
    double expected = s.kind == ObjectiveKind::weighted ? s.w_track * track + s.w_chatter * chatter : chatter;
    int violated = 0;
    const double mean_error = sum(r.metrics.e_rms_settled) / joints;
    if (s.max_track && mean_error > *s.max_track) ++violated, expected += s.penalty * (1.0 + (mean_error - *s.max_track) / *s.max_track);
    double tau = 0.0;
    for (double t : r.metrics.tau_max) tau = std::max(tau, t);
    if (s.max_torque && tau > *s.max_torque) ++violated, expected += s.penalty * (1.0 + (tau - *s.max_torque) / *s.max_torque);
    if (s.require_verified && r.verdict != Verdict::verified) {
      ++violated;
      expected += s.penalty * static_cast<double>(std::max<std::size_t>(1, r.failed_checks.size()));
      const std::string said = r.verdict ? std::string(to_string(*r.verdict)) : std::string("no verdict");
      EXPECT_NE(r.reason.find("not verified (" + said), std::string::npos) << what << ": " << r.reason;
      for (const Check c : r.failed_checks) EXPECT_NE(r.reason.find(std::string(to_string(c))), std::string::npos) << what;
    }
    EXPECT_NEAR(r.objective, expected, 1e-12 * std::abs(expected)) << what;
    EXPECT_EQ(r.feasible, violated == 0) << what << ": " << r.reason;
    EXPECT_EQ(r.reason.empty(), violated == 0) << what << ": " << r.reason;
  }
}

TEST(ScoreTest, AFailedRunIsInfeasibleAndKeepsItsMessageWhenScoredAgain) {
  EvalRecord r;
  r.status = "max_steps";
  r.reason = "step limit at t = 1.5 s";
  ObjectiveSpec s;
  score(s, r);
  EXPECT_FALSE(r.feasible);
  EXPECT_TRUE(std::isnan(r.track));
  EXPECT_EQ(r.objective, 1e6);
  EXPECT_EQ(r.reason, "simulation max_steps: step limit at t = 1.5 s");
  score(s, r);
  EXPECT_EQ(r.reason, "simulation max_steps: step limit at t = 1.5 s");
}

TEST(RecordShapeTest, PerAxisColumnsFollowTheRobotsTaskAxes) {
  // A 6-joint robot whose tool moves in 3-D: ee_* get _x, _y, _z columns and
  // read back exactly; the planar shape keeps the paper's _x, _y.
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(1e-4, 2.0);
  EvalRecord r = random_record(rng, 6);
  for (std::vector<double>* v : {&r.metrics.ee_rms, &r.metrics.ee_max, &r.metrics.ee_rms_settled})
    *v = {u(rng), u(rng), u(rng)};
  const RecordShape spatial{6, 3};
  const std::string csv = records_csv({r}, spatial);
  const std::vector<std::string> head = split_csv_line(csv.substr(0, csv.find('\n')));
  for (const char* c : {"ee_rms_x", "ee_rms_y", "ee_rms_z", "ee_max_z", "ee_rms_settled_z", "mb6", "e_rms_settled6"})
    EXPECT_NE(std::find(head.begin(), head.end(), c), head.end()) << c;
  const std::vector<EvalRecord> back = parse_records_csv(csv, "e.csv", spatial);
  ASSERT_EQ(back.size(), 1u);
  EXPECT_EQ(back[0].metrics.ee_rms, r.metrics.ee_rms);
  EXPECT_EQ(records_csv(back, spatial), csv);
  const std::string planar = records_csv({random_record(rng, 2)}, 2);
  EXPECT_EQ(planar.substr(0, planar.find('\n')).find("_z"), std::string::npos);
  // A 3-D file is not read as a planar one (the header names the difference).
  EXPECT_THROW((void)parse_records_csv(csv, "e.csv", RecordShape{6, 2}), InputError);
}

// ----- rows of evaluations.csv -----

class RecordRowTest : public testing::Test {
 protected:
  void SetUp() override {
    std::mt19937_64 rng(7);
    record_ = random_record(rng, 2);
    record_.verdict = Verdict::violated;
    record_.failed_checks = {Check::flow_rise, Check::mb_ge_bound};
    const std::string csv = records_csv({record_}, 2);
    header_ = split_csv_line(csv.substr(0, csv.find('\n')));
    row_ = record_row(record_, 2);
  }
  /// The record's row with column `name` holding `text`, parsed back.
  EvalRecord parse_with(const std::string& name, const std::string& text) const {
    std::vector<std::string> cells = split_csv_line(row_);
    const auto it = std::find(header_.begin(), header_.end(), name);
    EXPECT_NE(it, header_.end()) << name;
    cells[static_cast<std::size_t>(it - header_.begin())] = text;
    std::string line;
    for (std::size_t i = 0; i < cells.size(); ++i) line += (i ? "," : "") + csv_quote(cells[i]);
    return parse_record_row(line, 2, "f.csv: line 2");
  }
  std::string error_of(const std::string& name, const std::string& text) const {
    try {
      parse_with(name, text);
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  }
  EvalRecord record_;
  std::vector<std::string> header_;
  std::string row_;
};

TEST_F(RecordRowTest, VerdictAndChecksReadBackAsTheyWereWritten) {
  const EvalRecord back = parse_record_row(row_, 2, "f.csv: line 2");
  EXPECT_EQ(back.verdict, Verdict::violated);
  EXPECT_EQ(back.failed_checks, (std::vector<Check>{Check::flow_rise, Check::mb_ge_bound}));
  EXPECT_EQ(record_row(back, 2), row_);
  EXPECT_EQ(parse_with("verdict", "").verdict, std::nullopt);
  EXPECT_TRUE(parse_with("failed_checks", "").failed_checks.empty());
  for (const Check c : kChecks) EXPECT_EQ(parse_with("failed_checks", std::string(to_string(c))).failed_checks, std::vector<Check>{c});
}

TEST_F(RecordRowTest, ACellThatIsNotWhatItsColumnHoldsIsRefusedNamingTheColumn) {
  EXPECT_EQ(error_of("gamma", "ten"), "f.csv: line 2, column gamma: ten: not a number");
  EXPECT_EQ(error_of("feasible", "yes"), "f.csv: line 2, column feasible: yes: not 0 or 1");
  for (const std::string bad : {"verified", "VERIFIED ", "OK", "1"})
    EXPECT_EQ(error_of("verdict", bad), "f.csv: line 2, column verdict: " + bad + ": not VERIFIED, VIOLATED, INCONCLUSIVE or empty");
  for (const std::string bad : {"flow_rises", "flow_rise;", ";flow_rise", "flow_rise;;mb_ge_bound", "flow_rise,mb_ge_bound", " flow_rise"})
    EXPECT_EQ(error_of("failed_checks", bad), "f.csv: line 2, column failed_checks: " + bad + ": not the verifier's check names separated by ';'");
}

// --resume reads evaluations.csv back through parse_records_csv: a count that
// an int cannot hold (1e300 came back as -2147483648), a status or sensor
// setting the tuner never writes, a gain that breaks the gain table's rule
// is refused naming the line and the column.
TEST_F(RecordRowTest, AResumedRowHoldsOnlyWhatTheTunerWrites) {
  const std::string head = records_csv({}, 2);
  const auto error_of_file = [&](const std::string& name, const std::string& text) {
    std::vector<std::string> cells = split_csv_line(row_);
    cells[static_cast<std::size_t>(std::find(header_.begin(), header_.end(), name) - header_.begin())] = text;
    std::string line;
    for (std::size_t i = 0; i < cells.size(); ++i) line += (i ? "," : "") + csv_quote(cells[i]);
    try {
      parse_records_csv(head + line + "\n", "e.csv", 2);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(error_of_file("gamma", "10"), "");
  const std::string count = ": not a count (an integer in [0, 2147483647])";
  EXPECT_EQ(error_of_file("switch_count", "1e300"), "e.csv: line 2, column switch_count: 1e300" + count);
  EXPECT_EQ(error_of_file("switch_count", "-1"), "e.csv: line 2, column switch_count: -1" + count);
  EXPECT_EQ(error_of_file("switch_count", "2.5"), "e.csv: line 2, column switch_count: 2.5" + count);
  EXPECT_EQ(error_of_file("switch_count", "2147483648"), "e.csv: line 2, column switch_count: 2147483648" + count);
  EXPECT_EQ(error_of_file("switch_count", "2147483647"), "");
  EXPECT_EQ(error_of_file("status", "diverged"), "e.csv: line 2, column status: diverged: not a status the tuner writes");
  EXPECT_EQ(error_of_file("sensors", "perfect"), "e.csv: line 2, column sensors: perfect: not ideal or encoder");
  EXPECT_EQ(error_of_file("gamma", "-3"), "e.csv: line 2, column gamma: -3: must be > 0");
  EXPECT_EQ(error_of_file("mb2", "1e12"), "e.csv: line 2, column mb2: 1e+12: must be in [0, 1e9]");
}

}  // namespace
