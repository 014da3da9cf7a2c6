// The tuner's record store (tuning/record_store.hpp): random records with
// awkward numbers (NaN, infinities, -0, subnormals, extremes) and awkward text
// (commas, quotes, newlines), 1 to 5 joints, failed runs with no metrics:
// each row is the record's row, each record read back formats to it and keeps
// every number bit for bit and every vector's length (empty stays empty), each head is what the search would have read of
// the whole record; replace, concurrent reads, moves, nothing left on disk,
// and the errors (a missing folder, a record of another joint count).
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "cli_support.hpp"
#include "switchtune/tuning/record_store.hpp"

namespace {

using namespace switchtune;
using namespace switchtune::tuning;
using switchtune_test::TempDir;

double nasty(std::mt19937_64& rng) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  switch (std::uniform_int_distribution<int>(0, 11)(rng)) {
    case 0: return std::nan("");
    case 1: return kInf;
    case 2: return -kInf;
    case 3: return -0.0;
    case 4: return 0.0;
    case 5: return std::numeric_limits<double>::denorm_min() * std::uniform_int_distribution<int>(1, 1000)(rng);
    case 6: return std::numeric_limits<double>::max() * std::uniform_real_distribution<double>(-1.0, 1.0)(rng);
    case 7: return std::bit_cast<double>(rng() & 0x7fefffffffffffffULL);  // any finite positive bit pattern
    case 8: return static_cast<double>(std::uniform_int_distribution<int>(-1000, 1000)(rng));
    default: return std::uniform_real_distribution<double>(-1e3, 1e3)(rng);
  }
}

std::string awkward_text(std::mt19937_64& rng) {
  static const std::vector<std::string> parts{"", "ok", "a,b", "\"q\"", "line\nbreak", "cr\r", ",", "\"", "x;y", " spaced ", "é"};
  std::string s;
  const int n = std::uniform_int_distribution<int>(0, 3)(rng);
  for (int k = 0; k < n; ++k) s += parts[std::uniform_int_distribution<std::size_t>(0, parts.size() - 1)(rng)];
  return s;
}

// Every metric vector of a record: per joint, then per axis (x, y).
std::vector<std::vector<double>*> per_joint_vectors(Metrics& m) {
  return {&m.e_rms, &m.e_max, &m.e_rms_settled, &m.e_max_settled, &m.tv_tau, &m.hf_power_share, &m.switch_rate,
          &m.tv_tau_events, &m.tv_tau_event_share, &m.switch_rate_events, &m.tv_tau_total, &m.tau_rms, &m.tau_max,
          &m.f_max, &m.ub_t_enter, &m.ub_held_share, &m.ub_excess, &m.ub_excess_t};
}
std::vector<std::vector<double>*> per_axis_vectors(Metrics& m) { return {&m.ee_rms, &m.ee_max, &m.ee_rms_settled}; }

EvalRecord random_record(std::mt19937_64& rng, int joints) {
  EvalRecord r;
  const bool ok = std::uniform_int_distribution<int>(0, 4)(rng) != 0;
  r.stage = std::uniform_int_distribution<int>(0, 3)(rng) == 0 ? std::string("(seeded)") : awkward_text(rng);
  r.sensors = awkward_text(rng);
  r.gains.gamma = nasty(rng), r.gains.epsilon = nasty(rng), r.gains.kd = nasty(rng), r.gains.eta = nasty(rng);
  r.gains.mb.resize(joints);
  for (double& m : r.gains.mb) m = nasty(rng);
  r.status = ok ? "ok" : (rng() % 2 ? "diverged" : "integrator_failure");
  r.reason = awkward_text(rng);
  auto fill = [&](std::vector<double>& v, int n) {
    v.clear();
    if (ok || rng() % 2)
      for (int i = 0; i < n; ++i) v.push_back(nasty(rng));
  };
  Metrics& m = r.metrics;
  for (auto* v : per_joint_vectors(m)) fill(*v, joints);
  for (auto* v : per_axis_vectors(m)) fill(*v, 2);
  m.constraint_residual_max = nasty(rng);
  m.switch_count = std::uniform_int_distribution<int>(0, 100000)(rng);
  m.reference_event_count = std::uniform_int_distribution<int>(0, 1000)(rng);
  m.settled_share = nasty(rng), m.duration_s = nasty(rng);
  m.phases = std::uniform_int_distribution<int>(1, 64)(rng);
  m.min_switch_sample_distance_s = nasty(rng);
  r.track = nasty(rng), r.chatter = nasty(rng), r.objective = nasty(rng);
  r.feasible = rng() % 2;
  r.verdict = std::vector<std::optional<Verdict>>{std::nullopt, Verdict::verified, Verdict::violated, Verdict::inconclusive}[rng() % 4];
  r.failed_checks.clear();
  for (const Check c : kChecks)  // any subset, in any order
    if (rng() % 3 == 0) r.failed_checks.insert(r.failed_checks.begin() + static_cast<long>(rng() % (r.failed_checks.size() + 1)), c);
  return r;
}

// The same double, bit for bit (any NaN equals any NaN: the text has no payload).
bool same(double a, double b) { return (std::isnan(a) && std::isnan(b)) || std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b); }

// The same length (a failed run's empty vectors stay empty) and the same numbers.
void expect_same_vector(const std::vector<double>& orig, const std::vector<double>& back, const std::string& what) {
  ASSERT_EQ(back.size(), orig.size()) << what;
  for (std::size_t i = 0; i < orig.size(); ++i) EXPECT_TRUE(same(orig[i], back[i])) << what << "[" << i << "]: " << back[i];
}

void expect_same_head(const RecordHead& a, const RecordHead& b, const std::string& what) {
  EXPECT_TRUE(same(a.objective, b.objective)) << what;
  EXPECT_TRUE(same(a.track, b.track)) << what;
  EXPECT_TRUE(same(a.chatter, b.chatter)) << what;
  EXPECT_TRUE(same(a.track_sum, b.track_sum)) << what;
  EXPECT_TRUE(same(a.tau_max, b.tau_max)) << what;
  EXPECT_EQ(a.ok, b.ok) << what;
  EXPECT_EQ(a.feasible, b.feasible) << what;
  EXPECT_EQ(a.verified, b.verified) << what;
  EXPECT_EQ(a.seeded, b.seeded) << what;
}

TEST(RecordStoreTest, RandomRecordsReadBackExactlyWithTheirRowsAndHeads) {
  std::mt19937_64 rng(20261215);
  for (int joints : {1, 2, 3, 5}) {
    TempDir tmp;
    RecordStore store(tmp.path().string());
    std::vector<EvalRecord> orig;
    for (int k = 0; k < 150; ++k) {
      orig.push_back(random_record(rng, joints));
      ASSERT_EQ(store.push(orig.back()), orig.size() - 1);
    }
    ASSERT_EQ(store.size(), orig.size());
    EXPECT_EQ(store.joints(), joints);
    for (std::size_t i = 0; i < orig.size(); ++i) {
      const std::string what = std::to_string(joints) + " joints, record " + std::to_string(i);
      const EvalRecord& o = orig[i];
      const std::string row = record_row(o, joints);
      EXPECT_EQ(store.row(i), row) << what;
      const EvalRecord b = store[i];
      EXPECT_EQ(record_row(b, joints), row) << what;
      EXPECT_EQ(b.stage, o.stage) << what;
      EXPECT_EQ(b.sensors, o.sensors) << what;
      EXPECT_EQ(b.status, o.status) << what;
      EXPECT_EQ(b.reason, o.reason) << what;
      EXPECT_EQ(b.verdict, o.verdict) << what;
      EXPECT_EQ(b.failed_checks, o.failed_checks) << what;
      EXPECT_EQ(b.feasible, o.feasible) << what;
      for (const auto& [x, y] : {std::pair{o.gains.gamma, b.gains.gamma}, {o.gains.epsilon, b.gains.epsilon}, {o.gains.kd, b.gains.kd},
                                 {o.gains.eta, b.gains.eta}, {o.track, b.track}, {o.chatter, b.chatter}, {o.objective, b.objective},
                                 {o.metrics.min_switch_sample_distance_s, b.metrics.min_switch_sample_distance_s},
                                 {o.metrics.constraint_residual_max, b.metrics.constraint_residual_max},
                                 {o.metrics.settled_share, b.metrics.settled_share}, {o.metrics.duration_s, b.metrics.duration_s}})
        EXPECT_TRUE(same(x, y)) << what << ": " << x << " read back as " << y;
      expect_same_vector(o.gains.mb, b.gains.mb, what + " mb");
      EvalRecord oc = o, bc = b;
      for (int axis = 0; axis < 2; ++axis) {
        const auto ov = axis ? per_axis_vectors(oc.metrics) : per_joint_vectors(oc.metrics);
        const auto bv = axis ? per_axis_vectors(bc.metrics) : per_joint_vectors(bc.metrics);
        for (std::size_t k = 0; k < ov.size(); ++k)
          expect_same_vector(*ov[k], *bv[k], what + (axis ? " per-axis metric " : " per-joint metric ") + std::to_string(k));
      }
      EXPECT_EQ(b.metrics.switch_count, o.metrics.switch_count) << what;
      EXPECT_EQ(b.metrics.phases, o.metrics.phases) << what;
      expect_same_head(store.head(i), RecordHead::of(o), what);
      expect_same_head(RecordHead::of(b), RecordHead::of(o), what + " (read back)");
    }
    // The record file has no name: nothing in the folder, whatever ends the process.
    EXPECT_TRUE(std::filesystem::is_empty(tmp.path())) << "the record file must be unlinked";
  }
}

TEST(RecordStoreTest, HeadsAreWhatTheSearchReadOfTheWholeRecord) {
  // The search's torque bound on heads must agree with the loop over every
  // joint it replaced, NaN included (a NaN never exceeds the bound); the
  // tracking sum is the metrics' sum; the flags are the strings they stand for.
  std::mt19937_64 rng(99);
  for (int k = 0; k < 3000; ++k) {
    const int joints = 1 + static_cast<int>(rng() % 4);
    const EvalRecord r = random_record(rng, joints);
    const RecordHead h = RecordHead::of(r);
    const double bound = std::exp(std::uniform_real_distribution<double>(-5.0, 5.0)(rng));
    bool above = false;
    for (double t : r.metrics.tau_max) above = above || t > bound;
    EXPECT_EQ(h.tau_max > bound, above) << "record " << k << ", bound " << bound;
    EXPECT_TRUE(same(h.track_sum, track_sum(r.metrics))) << k;
    EXPECT_EQ(h.ok, r.ok()) << k;
    EXPECT_EQ(h.verified, r.verdict == Verdict::verified) << k;
    EXPECT_EQ(h.seeded, r.stage == "(seeded)") << k;
  }
}

TEST(RecordStoreTest, ReplaceChangesOneRecordOnly) {
  std::mt19937_64 rng(5);
  TempDir tmp;
  RecordStore store(tmp.path().string());
  std::vector<EvalRecord> orig;
  for (int k = 0; k < 40; ++k) store.push(orig.emplace_back(random_record(rng, 2)));
  for (std::size_t i : {0u, 17u, 39u, 17u}) {
    orig[i] = random_record(rng, 2);
    store.replace(i, orig[i]);
    ASSERT_EQ(store.size(), 40u);
    for (std::size_t j = 0; j < orig.size(); ++j) {
      EXPECT_EQ(store.row(j), record_row(orig[j], 2)) << "after replacing " << i << ", record " << j;
      expect_same_head(store.head(j), RecordHead::of(orig[j]), "record " + std::to_string(j));
    }
  }
}

TEST(RecordStoreTest, ConcurrentReadsAndMovesKeepEveryRecord) {
  std::mt19937_64 rng(11);
  TempDir tmp;
  RecordStore store(tmp.path().string());
  std::vector<std::string> rows;
  for (int k = 0; k < 300; ++k) {
    const EvalRecord r = random_record(rng, 2);
    store.push(r);
    rows.push_back(record_row(r, 2));
  }
  std::vector<int> bad(4, 0);
  std::vector<std::thread> pool;
  for (int t = 0; t < 4; ++t)
    pool.emplace_back([&, t] {
      for (int pass = 0; pass < 3; ++pass)
        for (std::size_t i = t; i < rows.size(); i += 1 + t)
          if (record_row(store[i], 2) != rows[i] || store.row(i) != rows[i]) ++bad[t];
    });
  for (auto& th : pool) th.join();
  for (int t = 0; t < 4; ++t) EXPECT_EQ(bad[t], 0) << "thread " << t;

  RecordStore moved(std::move(store));
  EXPECT_TRUE(store.empty());  // NOLINT(bugprone-use-after-move): a moved-from store is empty
  ASSERT_EQ(moved.size(), rows.size());
  RecordStore assigned;
  assigned.push(random_record(rng, 2));
  assigned = std::move(moved);
  ASSERT_EQ(assigned.size(), rows.size());
  for (std::size_t i = 0; i < rows.size(); ++i) EXPECT_EQ(assigned.row(i), rows[i]) << i;
  std::size_t n = 0;
  for (const EvalRecord& r : assigned) EXPECT_EQ(record_row(r, 2), rows[n++]);
  EXPECT_EQ(n, rows.size());
}

TEST(RecordStoreTest, ErrorsNameTheFolderAndTheRecord) {
  RecordStore nowhere("/nonexistent-switchtune-folder/x");  // nothing is created before the first record
  EXPECT_TRUE(nowhere.empty());
  EvalRecord r;
  try {
    nowhere.push(r);
    FAIL() << "push into a missing folder succeeded";
  } catch (const RecordFileError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent-switchtune-folder/x: cannot create the tuner's record file"), std::string::npos)
        << e.what();
  }
  TempDir tmp;
  RecordStore store(tmp.path().string());
  store.push(r);  // 2 joints (the default gains)
  EvalRecord three = r;
  three.gains.mb = {0.1, 0.2, 0.3};
  EXPECT_THROW(store.push(three), std::invalid_argument);
  EXPECT_THROW(store.replace(0, three), std::invalid_argument);
  EXPECT_EQ(store.size(), 1u);
  EXPECT_THROW(store.row(1), std::out_of_range);
}

}  // namespace
