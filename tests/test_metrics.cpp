// What the chattering and ultimate-bound metrics measure (metrics.cpp), on
// synthetic traces whose answer is known in closed form.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <iostream>
#include <limits>
#include <random>
#include <set>
#include <string_view>
#include <vector>

#include "switchtune/core/metrics.hpp"
#include "switchtune/core/trace.hpp"
#include "switchtune/core/evaluation.hpp"
#include "test_support.hpp"

namespace {

using namespace switchtune;

const double kPi = std::acos(-1.0);

using switchtune_test::reference_event;
using switchtune_test::torque_trace;

double hf_share(const Trace& tr, double cutoff_hz = 50.0) {
  MetricsOptions mo;
  mo.hf_cutoff_hz = cutoff_hz;
  return compute_metrics(tr, 10.0, 0.01, mo, 1000.0).hf_power_share[0];
}

// ---------------------------------------------------------------------------
// hf_power_share: detrended, Hann-tapered, one-sided weights
// ---------------------------------------------------------------------------

TEST(MetricHfShareTest, SmoothTorqueNotPeriodicOverTheStretchHasNoHighFrequencyPower) {
  // A slow ramp plus a 1.3 Hz sine over one settled stretch [0.1, 1.5] s:
  // nothing above 50 Hz. With the rectangular window of the old code the jump
  // between the stretch's ends leaked 2.5e-3 of the power above 50 Hz
  // (measured); detrended and tapered: 6.0e-13.
  const Trace tr = torque_trace(1.5, [](long, double t) { return 2.0 + 0.8 * t + 0.3 * std::sin(2.0 * kPi * 1.3 * t); });
  const double share = hf_share(tr);
  std::cout << "[ measured ] ramp + 1.3 Hz sine: hf share " << share << "\n";
  EXPECT_LT(share, 1e-9);
}

TEST(MetricHfShareTest, HighFrequencyComponentIsFoundAtItsPowerFraction) {
  // Ramp + 7.3 Hz sine of amplitude 1 (power 1/2) + 137 Hz sine of amplitude
  // 0.5 (power 1/8): the share above 50 Hz is 0.125 / 0.625 = 0.2; the ramp
  // is trend, not power. The old code counted the ramp's power: 0.133 (measured).
  const Trace tr = torque_trace(1.5, [](long, double t) {
    return 1.0 + 1.5 * t + std::sin(2.0 * kPi * 7.3 * t) + 0.5 * std::sin(2.0 * kPi * 137.0 * t + 0.4);
  });
  const double share = hf_share(tr);
  std::cout << "[ measured ] ramp + 7.3 Hz + 137 Hz: hf share " << share << " (expected 0.2)\n";
  EXPECT_NEAR(share, 0.2, 0.005);
}

TEST(MetricHfShareTest, NyquistBinIsCountedOnce) {
  // A 5 Hz sine of amplitude 1 (power 1/2) and an alternation +-1/sqrt(2)
  // at the Nyquist frequency (power 1/2, all in the single bin N/2): share
  // 0.5. The old code weighted every bin 1..N/2 alike, so the Nyquist bin
  // counted twice relative to the others: 0.664 (measured).
  const Trace tr = torque_trace(1.1, [](long k, double t) {
    return std::sin(2.0 * kPi * 5.0 * t) + (k % 2 ? 1.0 : -1.0) / std::sqrt(2.0);
  });
  const double share = hf_share(tr);
  std::cout << "[ measured ] 5 Hz + Nyquist alternation: hf share " << share << " (expected 0.5)\n";
  EXPECT_NEAR(share, 0.5, 0.005);
}

TEST(MetricHfShareTest, StretchTooShortToResolveTheCutoffIsLeftOut) {
  // Two settled stretches: [0.1, 1.0) with a 3 Hz sine and, after a
  // reference vertex at 1.0 s, [1.1, 1.16] (61 samples) with a 200 Hz sine.
  // The cut-off at 50 Hz is 3 bins of the short stretch above DC, inside the
  // reach of the Hann window's main lobe and first side lobes: the short
  // stretch is left out and the share is the long stretch's alone. (The old
  // code took every stretch of 4 samples or more: 0.066 against 0.0021.)
  auto tau = [](long, double t) { return t < 1.05 ? std::sin(2.0 * kPi * 3.0 * t) : std::sin(2.0 * kPi * 200.0 * t); };
  Trace both = torque_trace(1.16, tau);
  both.events.push_back(reference_event(1.0));
  const Trace first = torque_trace(0.999, tau);
  const double s_both = hf_share(both), s_first = hf_share(first);
  std::cout << "[ measured ] short stretch: share with it " << s_both << ", long stretch alone " << s_first << "\n";
  EXPECT_EQ(s_both, s_first);
  EXPECT_LT(s_first, 1e-9);
  // A cut-off of 140 Hz lies 8.5 bins above DC in the short stretch: it counts.
  EXPECT_GT(hf_share(both, 140.0), hf_share(first, 140.0) + 0.01);
}

// ---------------------------------------------------------------------------
// Ultimate bound of Theorem 3: the envelope, not the limit
// ---------------------------------------------------------------------------

constexpr double kGamma = 10.0, kEps = 0.01;

/// One joint at 1 kHz over [0, duration] whose s is given per control
/// interval (s_of_t at t_k, or, where `hidden` says so, something else in the
/// middle half of the interval, which the samples do not show); q~ is the
/// exact solution of q~' = -gamma q~ + s from q~(0) = e0 (piecewise constant s
/// on 8 sub-steps per interval), dq~ = s - gamma q~ at each sample.
Trace error_trace(double duration, double e0, const std::function<double(double)>& s_of_t,
                  const std::function<double(double)>& hidden = nullptr) {
  Trace tr = torque_trace(duration, [](long, double) { return 0.0; });
  double e = e0;
  const double h = 1e-3 / 8.0, decay = std::exp(-kGamma * h);
  for (std::size_t k = 0; k < tr.samples.size(); ++k) {
    Sample& smp = tr.samples[k];
    const double sk = s_of_t(smp.t);
    smp.e = Vec::Constant(1, e);
    smp.s = Vec::Constant(1, sk);
    smp.de = Vec::Constant(1, sk - kGamma * e);
    for (int j = 0; j < 8; ++j) {
      const double sj = (hidden && j >= 2 && j < 6) ? hidden(smp.t) : sk;
      e = e * decay + sj / kGamma * (1.0 - decay);
    }
  }
  return tr;
}

Metrics ub_metrics(const Trace& tr) { return compute_metrics(tr, kGamma, kEps, MetricsOptions{}, 1000.0); }

TEST(MetricUltimateBoundTest, DecayFromALargeErrorInsideTheLayerHolds) {
  // s inside the layer from t = 0.03 s on while q~ starts at 0.05 rad, 50x
  // eps/gamma, and decays: Theorem 3's envelope holds at every sample. The
  // old check asked |q~| <= eps/gamma (and |dq~| <= 2 eps) at every settled
  // sample from the entry on, which fails until q~ has decayed (measured:
  // held share 0.880, so the check failed).
  const Trace tr = error_trace(3.0, 0.05, [](double t) { return t < 0.03 ? 5.0 * kEps : 0.9 * kEps * std::cos(3.0 * t); });
  const Metrics m = ub_metrics(tr);
  std::cout << "[ measured ] decay inside the layer: entered " << m.ub_t_enter[0] << " s, held " << m.ub_held_share[0]
            << ", largest excess " << m.ub_excess[0] << " rad at " << m.ub_excess_t[0] << " s\n";
  EXPECT_EQ(m.ub_t_enter[0], 0.03);
  EXPECT_EQ(m.ub_held_share[0], 1.0);
  // The first sample of the run inside the layer has the envelope's full margin eps/gamma.
  EXPECT_LT(m.ub_excess[0], 0.0);
  EXPECT_GE(m.ub_excess[0], -kEps / kGamma);
}

TEST(MetricUltimateBoundTest, LeavingTheLayerStartsANewEnvelope) {
  // s leaves the layer for 0.2 s at t = 1 s (q~ grows to 3 eps/gamma), then
  // comes back and stays inside: a new t_e at 1.2 s, from whose |q~(t_e)| the
  // envelope decays. Both runs inside the layer hold. (The old check: held
  // 0.880, failed, since q~ > eps/gamma after the excursion.)
  const Trace tr = error_trace(3.0, 0.0, [](double t) { return (t >= 1.0 && t < 1.2) ? 3.0 * kEps : 0.5 * kEps; });
  const Metrics m = ub_metrics(tr);
  std::cout << "[ measured ] excursion out of the layer: held " << m.ub_held_share[0] << ", largest excess " << m.ub_excess[0]
            << " rad at " << m.ub_excess_t[0] << " s\n";
  EXPECT_EQ(m.ub_t_enter[0], 0.0);
  EXPECT_EQ(m.ub_held_share[0], 1.0);
  EXPECT_LT(m.ub_excess[0], 0.0);
}

TEST(MetricUltimateBoundTest, ErrorLeavingTheEnvelopeInsideTheLayerFails) {
  // Over [2.0, 2.05) s goes to 12 eps in the middle half of every control
  // interval while every sample shows s = 0.5 eps: the samples say "inside
  // the layer" and q~ climbs from 0.5 to ~2.8 eps/gamma, out of the envelope
  // (a real escape; the check must see it).
  const Trace tr = error_trace(3.0, 0.0, [](double) { return 0.5 * kEps; },
                               [](double t) { return (t >= 2.0 && t < 2.05) ? 12.0 * kEps : 0.5 * kEps; });
  const Metrics m = ub_metrics(tr);
  std::cout << "[ measured ] escape inside the layer: held " << m.ub_held_share[0] << ", largest excess " << m.ub_excess[0]
            << " rad at " << m.ub_excess_t[0] << " s\n";
  EXPECT_LT(m.ub_held_share[0], 1.0);
  EXPECT_GT(m.ub_excess[0], kEps / kGamma);
  EXPECT_GT(m.ub_excess_t[0], 2.0);
  EXPECT_LT(m.ub_excess_t[0], 2.1);
}

TEST(MetricUltimateBoundTest, AnEventBetweenSamplesStartsANewEnvelope) {
  // A hidden excursion of s to 200 eps for half of [2.0, 2.001) (q~ jumps by
  // 1 eps/gamma to 1.5 eps/gamma): out of the envelope, as in the test above.
  // With a reference vertex at 2.0005 s (where s jumps, unseen) the sample
  // after it starts a new run, so the interval holding the event is not held
  // against the envelope from before it.
  Trace tr = error_trace(3.0, 0.0, [](double) { return 0.5 * kEps; },
                         [](double t) { return (t >= 2.0 && t < 2.001) ? 200.0 * kEps : 0.5 * kEps; });
  const Metrics without = ub_metrics(tr);
  tr.events.push_back(reference_event(2.0005));
  const Metrics with = ub_metrics(tr);
  std::cout << "[ measured ] hidden jump at 2.0005 s: largest excess without the event " << without.ub_excess[0] << ", with "
            << with.ub_excess[0] << " rad\n";
  EXPECT_GT(without.ub_excess[0], 0.0);
  EXPECT_LT(without.ub_held_share[0], 1.0);
  EXPECT_EQ(with.ub_held_share[0], 1.0);
  EXPECT_LT(with.ub_excess[0], 0.0);
}

TEST(MetricUltimateBoundTest, NeverInsideTheLayer) {
  const Trace tr = error_trace(1.0, 0.0, [](double) { return 2.0 * kEps; });
  const Metrics m = ub_metrics(tr);
  EXPECT_EQ(m.ub_t_enter[0], -1.0);
  EXPECT_EQ(m.ub_held_share[0], 0.0);
  EXPECT_TRUE(std::isnan(m.ub_excess[0]));
  EXPECT_EQ(m.ub_excess_t[0], -1.0);
}

// The phase rules, one by one, over random runs: the oracle names each field
// and its rule by hand (independent of kMetricFields, which drives the code).
Metrics random_run(std::mt19937_64& rng, int joints) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  auto vec = [&](int n, bool nans, bool never) {
    std::vector<double> v(static_cast<std::size_t>(n));
    for (double& x : v) x = nans && u(rng) < 0.3 ? nan : never && u(rng) < 0.2 ? -1.0 : u(rng) - (nans ? 0.5 : 0.0);
    return v;
  };
  Metrics m;
  for (auto* v : {&m.e_rms, &m.e_max, &m.e_rms_settled, &m.e_max_settled, &m.tv_tau, &m.hf_power_share, &m.switch_rate,
                  &m.tv_tau_events, &m.tv_tau_event_share, &m.switch_rate_events, &m.tv_tau_total, &m.tau_rms, &m.tau_max,
                  &m.f_max, &m.ub_held_share, &m.ub_excess_t})
    *v = vec(joints, false, false);
  m.ub_t_enter = vec(joints, false, true);
  m.ub_excess = vec(joints, true, false);
  for (auto* v : {&m.ee_rms, &m.ee_max, &m.ee_rms_settled}) *v = vec(2, false, false);
  m.constraint_residual_max = u(rng), m.settled_share = u(rng), m.duration_s = 7.5;
  m.min_switch_sample_distance_s = u(rng) < 0.3 ? nan : u(rng);
  m.switch_count = static_cast<int>(rng() % 50), m.reference_event_count = 11, m.phases = 1;
  return m;
}

TEST(PhaseTest, CombinePhasesAppliesEachFieldsRuleOnRandomRuns) {
  std::mt19937_64 rng(20261218);
  for (int trial = 0; trial < 300; ++trial) {
    const int joints = 1 + static_cast<int>(rng() % 4), P = 1 + static_cast<int>(rng() % 5);
    std::vector<Metrics> runs;
    for (int j = 0; j < P; ++j) runs.push_back(random_run(rng, joints));
    const Metrics m = combine_phases(runs);
    auto each = [&](auto member, auto fold, double init) {
      std::vector<double> want((m.*member).size(), init);
      for (std::size_t i = 0; i < want.size(); ++i)
        for (const Metrics& r : runs) want[i] = fold(want[i], (r.*member)[i]);
      return want;
    };
    const auto sum = [](double a, double b) { return a + b; };
    const auto larger = [](double a, double b) { return std::max(a, b); };
    for (auto f : {&Metrics::e_rms, &Metrics::e_rms_settled, &Metrics::tv_tau, &Metrics::hf_power_share, &Metrics::switch_rate,
                   &Metrics::tv_tau_events, &Metrics::tv_tau_event_share, &Metrics::switch_rate_events, &Metrics::tv_tau_total,
                   &Metrics::tau_rms, &Metrics::ub_held_share, &Metrics::ee_rms, &Metrics::ee_rms_settled}) {
      const std::vector<double> s = each(f, sum, 0.0);
      for (std::size_t i = 0; i < s.size(); ++i) EXPECT_DOUBLE_EQ((m.*f)[i], s[i] / P) << "mean, trial " << trial;
    }
    for (auto f : {&Metrics::e_max, &Metrics::e_max_settled, &Metrics::tau_max, &Metrics::f_max, &Metrics::ee_max})
      EXPECT_EQ(m.*f, each(f, larger, -1e300)) << "largest, trial " << trial;
    for (std::size_t i = 0; i < m.ub_t_enter.size(); ++i) {
      bool never = false;
      double latest = -1e300;
      for (const Metrics& r : runs) never = never || r.ub_t_enter[i] < 0.0, latest = std::max(latest, r.ub_t_enter[i]);
      EXPECT_EQ(m.ub_t_enter[i], never ? -1.0 : latest) << "latest entry, -1 wins, trial " << trial;
      double excess = std::numeric_limits<double>::quiet_NaN(), at = runs.front().ub_excess_t[i];
      for (const Metrics& r : runs)
        if (!std::isnan(r.ub_excess[i]) && !(r.ub_excess[i] <= excess)) excess = r.ub_excess[i], at = r.ub_excess_t[i];
      if (std::isnan(excess)) EXPECT_TRUE(std::isnan(m.ub_excess[i])) << trial;
      else EXPECT_EQ(m.ub_excess[i], excess) << "largest excess, trial " << trial;
      EXPECT_EQ(m.ub_excess_t[i], at) << "the excess's time, trial " << trial;
    }
    double residual = 0.0, share = 0.0, dmin = std::numeric_limits<double>::quiet_NaN();
    int switches = 0;
    for (const Metrics& r : runs) {
      residual = std::max(residual, r.constraint_residual_max), share += r.settled_share, switches = std::max(switches, r.switch_count);
      if (!(r.min_switch_sample_distance_s >= dmin)) dmin = std::isnan(r.min_switch_sample_distance_s) ? dmin : r.min_switch_sample_distance_s;
    }
    EXPECT_EQ(m.constraint_residual_max, residual);
    EXPECT_DOUBLE_EQ(m.settled_share, share / P);
    EXPECT_EQ(m.switch_count, switches);
    if (std::isnan(dmin)) EXPECT_TRUE(std::isnan(m.min_switch_sample_distance_s)) << trial;
    else EXPECT_EQ(m.min_switch_sample_distance_s, dmin) << trial;
    EXPECT_EQ(m.duration_s, 7.5);
    EXPECT_EQ(m.reference_event_count, 11);
    EXPECT_EQ(m.phases, P);
  }
}

// The table names every metric once, and each vector field's shape is the size the accumulator gives it.
TEST(MetricTableTest, NamesAreUniqueAndShapesMatchTheAccumulator) {
  std::set<std::string_view> names;
  for (const MetricField& f : kMetricFields) {
    EXPECT_TRUE(names.insert(f.name).second) << f.name;
    EXPECT_EQ(f.is_vector(), f.shape == MetricShape::per_joint || f.shape == MetricShape::per_axis) << f.name;
    EXPECT_EQ(f.real != nullptr, f.shape == MetricShape::real) << f.name;
    EXPECT_EQ(f.count != nullptr, f.shape == MetricShape::count) << f.name;
    EXPECT_EQ(f.json_group.empty(), f.json_key.empty()) << f.name;
  }
  const Trace tr = torque_trace(3.0, [](long, double t) { return std::sin(t); });
  Metrics m = compute_metrics(tr, 10.0, 0.01, MetricsOptions{}, 1000.0);
  for (const MetricField& f : kMetricFields) {
    if (!f.is_vector()) continue;
    EXPECT_EQ((m.*f.vec).size(), f.shape == MetricShape::per_joint ? tr.samples.front().q.size() : 2u) << f.name;
  }
}

}  // namespace

namespace {

using namespace switchtune;
using namespace switchtune_test;

// ---------------------------------------------------------------------------
// The settled window: reference vertices open the event windows, switches do not
// ---------------------------------------------------------------------------

TEST(MetricsWindowTest, TransientAfterAReferenceVertexIsNotChatter) {
  // Before the fix tv_tau counted the whole run: the 50 ms oscillation after
  // the vertex at 1 s gave tv_tau = 24 N m/s with tau constant elsewhere.
  Trace tr = synthetic_trace(4.0, 1.0, 0.05, 1.0);
  tr.events.push_back(synthetic_event(1.0, EventKind::reference));
  MetricsOptions mo;
  const Metrics m = compute_metrics(tr, 10.0, 0.01, mo, 1000.0);
  EXPECT_EQ(m.tv_tau[0], 0.0) << "the settled window holds no torque change";
  EXPECT_EQ(m.switch_rate[0], 0.0);
  EXPECT_EQ(m.hf_power_share[0], 0.0);
  EXPECT_GT(m.tv_tau_events[0], 100.0);
  EXPECT_EQ(m.tv_tau_event_share[0], 1.0);
  EXPECT_GT(m.switch_rate_events[0], 100.0);
  EXPECT_NEAR(m.tv_tau_total[0], 2.0 * 50.0 / 4.0, 1.0);  // ~50 changes of 2 N m over 4 s
  // Without the vertex, the same oscillation is settled chatter.
  Trace tr2 = synthetic_trace(4.0, 1.0, 0.05, 1.0);
  const Metrics m2 = compute_metrics(tr2, 10.0, 0.01, mo, 1000.0);
  EXPECT_GT(m2.tv_tau[0], 20.0);
  EXPECT_GT(m2.hf_power_share[0], 0.5);
}

TEST(MetricsWindowTest, SettledSetDoesNotDependOnTheRunsOwnSwitches) {
  // Before the fix every event (switches included) opened a window: an extra
  // bounce of one gain set removed samples from its settled set.
  Trace a = synthetic_trace(3.0, 10.0, 0.0, 0.0);
  a.events.push_back(synthetic_event(1.0, EventKind::reference));
  Trace b = a;
  b.events.insert(b.events.begin(), synthetic_event(0.5, EventKind::constraint_switch));
  b.events.push_back(synthetic_event(2.2, EventKind::constraint_switch));
  MetricsOptions mo;
  const Metrics ma = compute_metrics(a, 10.0, 0.01, mo, 1000.0), mb = compute_metrics(b, 10.0, 0.01, mo, 1000.0);
  EXPECT_EQ(ma.settled_share, mb.settled_share);
  EXPECT_EQ(ma.e_rms_settled, mb.e_rms_settled);
  // Windows: [0, 0.1) after the start and [1.0, 1.1) after the vertex.
  EXPECT_NEAR(ma.settled_share, 1.0 - 200.0 / 3001.0, 1e-12);
  EXPECT_EQ(mb.switch_count, 2);
}

TEST(MetricsWindowTest, PaperSettledSetIsTheSameForEveryGainSet) {
  const Evaluator& ev = paper_evaluator();
  const Gains g0 = Gains::of(ev.system().law.parameters());
  std::vector<Gains> sets(3, g0);
  sets[1].gamma = 30.0;
  sets[2].kd = 5.0;
  sets[2].epsilon = 0.001;
  double share = -1.0;
  for (const Gains& g : sets) {
    const Evaluation e = ev.evaluate(g, EvaluationOptions{1, false, false, IntegratorKind::fast});
    ASSERT_TRUE(e.ok()) << e.message;
    if (share < 0.0) share = e.metrics.settled_share;
    EXPECT_EQ(e.metrics.settled_share, share) << "gamma " << g.gamma << ", kd " << g.kd;
  }
}

TEST(MetricsWindowTest, PaperRunChatterIsMostlyInTheEventWindows) {
  // The review's finding, kept as a measured property of the paper run:
  // ~8-10 % of the samples hold most of tau's total variation.
  const Evaluation e = paper_evaluator().evaluate(Gains::of(paper_evaluator().system().law.parameters()));
  ASSERT_TRUE(e.ok()) << e.message;
  const Metrics& m = e.metrics;
  std::cout << "[ measured ] paper run: settled share " << m.settled_share << ", event windows hold ("
            << m.tv_tau_event_share[0] << ", " << m.tv_tau_event_share[1] << ") of tau's total variation\n";
  EXPECT_GT(1.0 - m.settled_share, 0.05);
  EXPECT_LT(1.0 - m.settled_share, 0.15);
  for (int i = 0; i < 2; ++i) {
    EXPECT_GT(m.tv_tau_event_share[i], 0.5);
    EXPECT_LT(m.tv_tau[i], m.tv_tau_total[i]);
  }
}

// ---------------------------------------------------------------------------
// Combining the phases
// ---------------------------------------------------------------------------

// Defect 4: the phase-combined distance is the smallest over ALL phases, not phase 0's.
TEST(PhaseTest, CombinedSwitchSampleDistanceIsTheSmallestOverAllPhases) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<Metrics> runs(4);
  const double d[4] = {3e-5, nan, 1e-5, 2e-5};
  for (int j = 0; j < 4; ++j) runs[j].min_switch_sample_distance_s = d[j];
  EXPECT_EQ(combine_phases(runs).min_switch_sample_distance_s, 1e-5);
  runs[0].min_switch_sample_distance_s = nan;  // phase 0 without a switch
  EXPECT_EQ(combine_phases(runs).min_switch_sample_distance_s, 1e-5);
  for (Metrics& m : runs) m.min_switch_sample_distance_s = nan;
  EXPECT_TRUE(std::isnan(combine_phases(runs).min_switch_sample_distance_s));
}

}  // namespace

namespace switchtune {
namespace {
// The end-effector metrics have one value per task-space axis: 2 (x, y) for
// a planar trace, 3 (x, y, z) for a spatial one, each from that axis of p - pd.
TEST(MetricEndEffectorTest, OneValuePerTaskSpaceAxis) {
  for (int d : {2, 3}) {
    SCOPED_TRACE(testing::Message() << "d = " << d);
    Trace tr = switchtune_test::torque_trace(1.0, [](long, double) { return 1.0; });
    tr.d = d;
    for (std::size_t k = 0; k < tr.samples.size(); ++k) {
      Sample& s = tr.samples[k];
      s.p = TaskVec::Zero(d);
      s.pd = TaskVec::Zero(d);
      for (int a = 0; a < d; ++a) s.p[a] = (a + 1) * 1e-3 * (k % 2 ? 1.0 : -1.0);
    }
    const Metrics m = compute_metrics(tr, 10.0, 0.01, MetricsOptions{}, 1000.0);
    ASSERT_EQ(m.ee_rms.size(), static_cast<std::size_t>(d));
    ASSERT_EQ(m.ee_max.size(), static_cast<std::size_t>(d));
    ASSERT_EQ(m.ee_rms_settled.size(), static_cast<std::size_t>(d));
    for (int a = 0; a < d; ++a) {
      // |p_a - pd_a| = (a + 1) 1e-3 at every sample: the rms is that up to the round-off of 1001 summed squares.
      EXPECT_NEAR(m.ee_rms[a], (a + 1) * 1e-3, 1e-12 * (a + 1) * 1e-3) << a;
      EXPECT_EQ(m.ee_max[a], (a + 1) * 1e-3) << a;
    }
  }
}
}  // namespace
}  // namespace switchtune
