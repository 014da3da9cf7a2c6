// The multi-objective stage (tuning/moea.hpp): pagmo's NSGA-II, MOEA/D and
// NSPSO on a synthetic objective whose Pareto front and hypervolume are known
// in closed form; the hypervolume utility on hand-made sets; the penalties of
// points the front may not hold; the budget; and the same records at one and
// two threads (the stage alone and the whole tuner).
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "switchtune/tuning/moea.hpp"
#include "switchtune/tuning/options.hpp"
#include "switchtune/tuning/tuner.hpp"
#include "test_support.hpp"

namespace {

using namespace switchtune;
using namespace switchtune::tuning;

using switchtune_test::two_d_options;

// In the unit cube (x, y) of (log gamma, log epsilon), with (xr, yr) the
// reference gains' point and c = 4 (yr - 0.3)^2:
//   log10 track   = F1 = x - xr
//   log10 chatter = F2 = (sqrt(xr) - sqrt(x)) + 4 (y - 0.3)^2 - c
// so both normalised terms are 1 at the reference gains (F = 0 there) and the
// front is y = 0.3: F2 = sqrt(xr) - sqrt(F1 + xr) - c for F1 in [-xr, 1 - xr].
// Its hypervolume from the reference point (1, 1) in the log10 axes:
//   HV = int_{-xr}^{1-xr} (1 - F2) dF1 + (1 - (1 - xr)) (1 - F2(1 - xr))
//      = (1 + c - sqrt(xr)) + 2/3 + xr (1 + c + 1 - sqrt(xr)).
struct Synthetic {
  ParameterSpace space;
  double xr = 0, yr = 0, c = 0;
  explicit Synthetic(const TunerOptions& o) : space(o.space) {
    const std::vector<double> u = space.to_unit(space.from_gains(o.reference_gains));
    xr = u[0], yr = u[1], c = 4 * (yr - 0.3) * (yr - 0.3);
  }
  double hypervolume() const { return (1 + c - std::sqrt(xr)) + 2.0 / 3.0 + xr * (2 + c - std::sqrt(xr)); }
  EvalFn fn() const {
    return [s = *this](const Gains& g, EvalRecord& r, Residuals*) {
      const std::vector<double> u = s.space.to_unit(s.space.from_gains(g));
      const double f1 = u[0] - s.xr, f2 = std::sqrt(s.xr) - std::sqrt(u[0]) + 4 * (u[1] - 0.3) * (u[1] - 0.3) - s.c;
      r.status = "ok";
      r.metrics.e_rms_settled = {std::pow(10.0, f1), 0.0};
      r.metrics.tv_tau = {std::pow(10.0, f2), 0.0};
      r.metrics.hf_power_share = {0.0, 0.0};
      r.metrics.switch_rate = {0.0, 0.0};
      r.metrics.tau_max = {1.0, 1.0};
      r.metrics.f_max = {1.0, 1.0};
    };
  }
};

/// An engine with the reference gains evaluated and the objective normalised by them (as run_tuning does).
void normalise(Engine& E, const Gains& ref) {
  E.begin_stage("reference", -1);
  const EvalRecord r = E.records()[E.eval(ref)];
  ObjectiveSpec s = E.spec();
  s.ref_track = track_sum(r.metrics);
  s.ref_chatter = chatter_sum(r.metrics, s.chatter);
  E.set_spec(s);
}

double front_hypervolume(const RecordStore& rs) {
  std::vector<Point2> pts;
  for (std::size_t i = 0; i < rs.size(); ++i) pts.push_back({rs.head(i).track, rs.head(i).chatter});
  std::vector<Point2> front;
  for (std::size_t k : pareto_front(pts)) front.push_back(pts[k]);
  return hypervolume_log10(front).value;
}

TEST(HypervolumeTest, HandMadeSetsInLog10Axes) {
  // (0.1, 1) and (1, 0.1) are (-1, 0) and (0, -1) in log10 axes; from (1, 1): 2 + 2 - 1 = 3.
  Hypervolume h = hypervolume_log10({{0.1, 1.0}, {1.0, 0.1}});
  EXPECT_NEAR(h.value, 3.0, 1e-12);
  EXPECT_EQ(h.points, 2u);
  EXPECT_EQ(h.axes, "log10");
  EXPECT_NEAR(h.reference_point.track, 1.0, 1e-15);
  EXPECT_NEAR(h.reference_point.chatter, 1.0, 1e-15);
  // A dominated point adds nothing; points outside the reference box, NaN and non-positive terms are left out.
  h = hypervolume_log10({{0.1, 1.0}, {1.0, 0.1}, {2.0, 2.0}, {20.0, 0.01}, {NAN, 1.0}, {0.0, 1.0}, {0.5, -1.0}});
  EXPECT_NEAR(h.value, 3.0, 1e-12);
  EXPECT_EQ(h.points, 3u);
  EXPECT_EQ(hypervolume_log10({}).value, 0.0);
  // Another reference point: (100, 10) is (2, 1).
  EXPECT_NEAR(hypervolume_log10({{1.0, 1.0}}, {100.0, 10.0}).value, 2.0, 1e-12);
}

TEST(MoeaObjectivesTest, PenaltiesFollowFrontEligibility) {
  ObjectiveSpec spec;
  RecordHead r;
  r.ok = true, r.track = 0.1, r.chatter = 100.0, r.tau_max = 5.0;
  std::array<double, 2> f = moea_objectives(spec, r);
  EXPECT_NEAR(f[0], -1.0, 1e-15);
  EXPECT_NEAR(f[1], 2.0, 1e-15);
  spec.max_torque = 4.0;  // 25 % over the torque bound
  f = moea_objectives(spec, r);
  EXPECT_DOUBLE_EQ(f[0], 1e3 + 0.25);
  EXPECT_EQ(f[0], f[1]);
  spec.require_verified = true;
  EXPECT_DOUBLE_EQ(moea_objectives(spec, r)[0], 1e3 + 1.25);
  r.verified = true, r.tau_max = 3.0;
  EXPECT_NEAR(moea_objectives(spec, r)[0], -1.0, 1e-15);
  r.ok = false;
  EXPECT_EQ(moea_objectives(spec, r)[0], 1e6);
  r.ok = true, r.chatter = NAN;
  EXPECT_EQ(moea_objectives(spec, r)[1], 1e6);
  // The tracking bound does not make a point ineligible (the front shows what lies beyond it).
  ObjectiveSpec bound;
  bound.max_track = 1e-9;
  r.chatter = 1.0;
  EXPECT_NEAR(moea_objectives(bound, r)[0], -1.0, 1e-15);
}

struct MoeaCase {
  const char* algorithm;
  int population;
  long budget;
  double min_ratio;  // HV(found front) / HV(analytic front)
};
void PrintTo(const MoeaCase& c, std::ostream* os) { *os << c.algorithm; }

class MoeaStageTest : public testing::TestWithParam<MoeaCase> {};

TEST_P(MoeaStageTest, ReachesTheKnownFrontsHypervolumeWithinItsBudget) {
  const MoeaCase c = GetParam();
  TunerOptions o = two_d_options();
  const Synthetic syn(o);
  Engine E(syn.fn(), o);
  normalise(E, o.reference_gains);
  MoeaOptions mo;
  mo.algorithm = c.algorithm;
  mo.population = c.population;
  mo.budget = c.budget;
  mo.seed = 3;
  const StageReport rep = moea_stage(E, o.space, mo);
  EXPECT_EQ(rep.name, "moea");
  EXPECT_LE(E.stage_done(), c.budget) << "the engine enforces the budget";
  EXPECT_GE(E.stage_done(), c.budget - c.population) << rep.termination;
  EXPECT_EQ(rep.evaluations, static_cast<long>(E.records().size()) - 1);
  const double ratio = front_hypervolume(E.records()) / syn.hypervolume();
  EXPECT_GE(ratio, c.min_ratio) << c.algorithm << ": " << rep.algorithm << ", " << rep.termination;
  EXPECT_LE(ratio, 1.0 + 1e-9) << "no point set dominates more than the true front";
}

INSTANTIATE_TEST_SUITE_P(Algorithms, MoeaStageTest,
                         testing::Values(MoeaCase{"nsga2", 32, 400, 0.99}, MoeaCase{"moead", 32, 400, 0.99},
                                         MoeaCase{"nspso", 32, 400, 0.99}),
                         [](const auto& i) { return std::string(i.param.algorithm); });

TEST(MoeaStageTest, BudgetCutsAGenerationShort) {
  TunerOptions o = two_d_options();
  const Synthetic syn(o);
  Engine E(syn.fn(), o);
  normalise(E, o.reference_gains);
  MoeaOptions mo;
  mo.budget = 50;  // the first population (32) and 18 of the next generation's 32
  const StageReport rep = moea_stage(E, o.space, mo);
  EXPECT_EQ(E.stage_done(), 50);
  EXPECT_EQ(E.records().size(), 51u);
  EXPECT_EQ(rep.termination, "evaluation budget");
  mo.budget = 0;
  EXPECT_EQ(moea_stage(E, o.space, mo).termination, "skipped (no budget)");
  EXPECT_EQ(E.records().size(), 51u);
}

TEST(MoeaStageTest, StartsFromTheRecordsAlreadyInTheSpace) {
  // A grid of 8 x 8 already evaluated: the first population is its best 32, so
  // the stage spends its whole budget on offspring (two generations, more if an
  // offspring repeats a known point), all inside the box.
  TunerOptions o = two_d_options();
  const Synthetic syn(o);
  Engine E(syn.fn(), o);
  normalise(E, o.reference_gains);
  std::vector<Gains> grid;
  for (int i = 0; i < 8; ++i)
    for (int k = 0; k < 8; ++k) grid.push_back(o.space.to_gains(o.space.from_unit({i / 7.0, k / 7.0})));
  E.begin_stage("grid", -1);
  E.eval_batch(grid);
  const std::size_t before = E.records().size();
  MoeaOptions mo;
  mo.budget = 64;
  const StageReport rep = moea_stage(E, o.space, mo);
  EXPECT_EQ(rep.algorithm.rfind("pagmo nsga2 (population 32), ", 0), 0u) << rep.algorithm;
  const int generations = std::stoi(rep.algorithm.substr(rep.algorithm.rfind(", ") + 2));
  EXPECT_GE(generations, 2) << rep.algorithm;
  EXPECT_LE(generations, 3) << rep.algorithm;
  EXPECT_EQ(E.records().size(), before + 64);
  for (std::size_t i = before; i < E.records().size(); ++i) {
    const std::vector<double> u = o.space.to_unit(o.space.from_gains(E.records()[i].gains));
    EXPECT_TRUE(u[0] >= 0 && u[0] <= 1 && u[1] >= 0 && u[1] <= 1);
  }
}

TEST(MoeaStageTest, SameRecordsAtOneAndTwoThreads) {
  for (const char* alg : {"nsga2", "nspso", "moead"}) {
    std::string csv[2];
    for (int t : {1, 2}) {
      TunerOptions o = two_d_options();
      o.threads = t;
      const Synthetic syn(o);
      Engine E(syn.fn(), o);
      normalise(E, o.reference_gains);
      MoeaOptions mo;
      mo.algorithm = alg;
      mo.budget = 150;
      mo.seed = 11;
      moea_stage(E, o.space, mo);
      csv[t - 1] = records_csv(E.records().all(), 2);
    }
    EXPECT_EQ(csv[0], csv[1]) << alg;
  }
}

TEST(MoeaPipelineTest, TheTunersFrontReachesTheKnownHypervolumeAndDoesNotDependOnThreads) {
  TunerOptions o = two_d_options();
  o.studies = true;
  o.grid_n = 8;
  o.sweep_n = 5;
  o.max_evals = 400;
  o.use_ceres = false;  // the synthetic objective has no residuals
  const Synthetic syn(o);
  const TuningRun a = run_tuning(syn.fn(), o);
  o.threads = 2;
  const TuningRun b = run_tuning(syn.fn(), o);
  EXPECT_EQ(records_csv(a.records.all(), 2), records_csv(b.records.all(), 2));
  bool has_moea = false;
  for (const StageReport& s : a.stages) has_moea |= s.name == "moea" && s.evaluations > 0;
  EXPECT_TRUE(has_moea);
  std::vector<Point2> front;
  for (std::size_t i : a.front) front.push_back({a.records.head(i).track, a.records.head(i).chatter});
  const double ratio = hypervolume_log10(front).value / syn.hypervolume();
  EXPECT_GE(ratio, 0.995);
  EXPECT_LE(ratio, 1.0 + 1e-9);
  std::set<std::vector<double>> keys;
  for (const EvalRecord& r : a.records) EXPECT_TRUE(keys.insert(gains_key(r.gains)).second);
}

TEST(MoeaOptionsTest, InvalidOptionsNameTheOption) {
  MoeaOptions mo;
  std::string why;
  EXPECT_TRUE(mo.IsValid(&why)) << why;
  mo.algorithm = "spea2";
  EXPECT_FALSE(mo.IsValid(&why));
  EXPECT_EQ(why, "algorithm: spea2: unknown; choose one of nsga2, moead, nspso, none");
  mo.algorithm = "nsga2";
  mo.population = 30;
  EXPECT_FALSE(mo.IsValid(&why));
  EXPECT_NE(why.find("multiple of 4"), std::string::npos) << why;
  mo.algorithm = "nspso";
  EXPECT_TRUE(mo.IsValid(&why)) << why;
  TunerOptions o;
  o.moea_algorithm = "nope";
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_EQ(why, "moea_algorithm: nope: unknown; choose one of nsga2, moead, nspso, none");  // the field; the tuner adds its flag
  EXPECT_EQ(with_flag(why), "--moea: nope: unknown; choose one of nsga2, moead, nspso, none");
  o.moea_algorithm = "nsga2";
  o.moea_population = 30;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_EQ(with_flag(why), "--moea-population: 30: NSGA-II needs a multiple of 4");
}

}  // namespace
