// The speed paths of issue 9 give the values of the general code they stand in
// for: the fixed-size control terms of a 2-link arm (control law) and the
// workspace's cache of the sampled joint reference (a tuner's evaluations
// share one path). Each test compares exactly: the fast path must not change a
// single bit of a run.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "nvector_kernels.hpp"
#include "switchtune/io/output.hpp"
#include "switchtune/io/scenario.hpp"
#include "switchtune/core/simulator.hpp"

namespace {

using namespace switchtune;

// ---------------------------------------------------------------------------
// PlanarArm::control_terms_2 against control_terms
// ---------------------------------------------------------------------------

TEST(FastPathTest, FixedSizeControlTermsEqualTheGeneralOnes) {
  std::mt19937_64 rng(20261215);
  std::uniform_real_distribution<double> angle(-7.0, 7.0), rate(-20.0, 20.0), length(0.1, 3.0), mass(0.0, 5.0);
  int cases = 0;
  for (CoriolisModel model : {CoriolisModel::christoffel, CoriolisModel::paper_eq61}) {
    for (int a = 0; a < 20; ++a) {
      ArmParameters p;
      p.link_length_m = {length(rng), length(rng)};
      p.mass_kg = {mass(rng) + 0.1, mass(rng)};
      p.coriolis = model;
      const PlanarArm arm(p);
      for (int i = 0; i < 50; ++i, ++cases) {
        Vec q(2), dq(2);
        q << angle(rng), angle(rng);
        dq << rate(rng), rate(rng);
        const ControlTerms t = arm.control_terms(q, dq);
        Eigen::Matrix2d m, c;
        Eigen::Vector2d g;
        arm.control_terms_2(q, dq, m, c, g);
        for (int r = 0; r < 2; ++r) {
          ASSERT_EQ(g[r], t.G[r]) << to_string(model) << " q = " << q.transpose();
          for (int k = 0; k < 2; ++k) {
            ASSERT_EQ(m(r, k), t.M(r, k)) << to_string(model) << " M(" << r << "," << k << ")";
            ASSERT_EQ(c(r, k), t.C(r, k)) << to_string(model) << " C(" << r << "," << k << ")";
          }
        }
      }
    }
  }
  EXPECT_EQ(cases, 2000);
}

// ---------------------------------------------------------------------------
// linear_combination_4 against N_VLinearCombination_Serial (the yardstick)
// ---------------------------------------------------------------------------

TEST(FastPathTest, SmallLinearCombinationIsBitForBitSundials) {
  SUNContext ctx = nullptr;
  ASSERT_EQ(SUNContext_Create(nullptr, &ctx), 0);
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_int_distribution<int> pick(0, 5);
  constexpr int kMax = 16;
  std::vector<N_Vector> mine(kMax), ref(kMax);
  for (int i = 0; i < kMax; ++i) mine[i] = N_VNew_Serial(4, ctx), ref[i] = N_VNew_Serial(4, ctx);
  N_Vector zm = N_VNew_Serial(4, ctx), zr = N_VNew_Serial(4, ctx);
  int cases = 0, in_place = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    const int nvec = 1 + trial % kMax;
    std::vector<double> c(nvec);
    for (int i = 0; i < nvec; ++i) {
      // Coefficients as ARKODE passes them: h a_ij of any size, exact 1 and equal pairs too.
      const int k = pick(rng);
      c[i] = k == 0 ? 1.0 : (k == 1 && i > 0 ? c[i - 1] : u(rng) * std::pow(10.0, 6.0 * u(rng)));
    }
    for (int i = 0; i < nvec; ++i)
      for (int j = 0; j < 4; ++j) NV_Ith_S(mine[i], j) = NV_Ith_S(ref[i], j) = u(rng) * std::pow(10.0, 4.0 * u(rng));
    const bool alias = trial % 3 == 0;  // z is X[0], as in ARKODE's in-place stage sums
    std::vector<N_Vector> xm(mine.begin(), mine.begin() + nvec), xr(ref.begin(), ref.begin() + nvec);
    N_Vector outm = alias ? xm[0] : zm, outr = alias ? xr[0] : zr;
    in_place += alias;
    ASSERT_EQ(linear_combination_4(nvec, c.data(), xm.data(), outm), N_VLinearCombination_Serial(nvec, c.data(), xr.data(), outr));
    for (int j = 0; j < 4; ++j)
      ASSERT_EQ(NV_Ith_S(outm, j), NV_Ith_S(outr, j)) << "nvec " << nvec << ", element " << j << (alias ? ", in place" : "");
    ++cases;
  }
  EXPECT_EQ(cases, 20000);
  EXPECT_GT(in_place, 6000);
  // Only length-4 vectors get the kernel; others keep SUNDIALS' own.
  N_Vector six = N_VNew_Serial(6, ctx);
  EXPECT_TRUE(use_small_vector_kernels(zm));
  EXPECT_EQ(zm->ops->nvlinearcombination, &linear_combination_4);
  EXPECT_FALSE(use_small_vector_kernels(six));
  EXPECT_NE(six->ops->nvlinearcombination, &linear_combination_4);
  N_VDestroy(six);
  for (int i = 0; i < kMax; ++i) N_VDestroy(mine[i]), N_VDestroy(ref[i]);
  N_VDestroy(zm), N_VDestroy(zr);
  SUNContext_Free(&ctx);
}

// ---------------------------------------------------------------------------
// The sampled-reference cache of SimulationWorkspace
// ---------------------------------------------------------------------------

void ExpectSameRun(const SimulationResult& fresh, const SimulationResult& reused, const std::string& what) {
  ASSERT_TRUE(fresh.ok()) << what << ": " << fresh.message;
  ASSERT_TRUE(reused.ok()) << what << ": " << reused.message;
  ASSERT_EQ(fresh.trace.samples.size(), reused.trace.samples.size()) << what;
  for (std::size_t k = 0; k < fresh.trace.samples.size(); ++k) {
    const Sample& a = fresh.trace.samples[k];
    const Sample& b = reused.trace.samples[k];
    ASSERT_EQ(a.qd, b.qd) << what << ", k = " << k;
    ASSERT_EQ(a.dqd, b.dqd) << what << ", k = " << k;
    ASSERT_EQ(a.ddqd, b.ddqd) << what << ", k = " << k;
    ASSERT_EQ(a.pd, b.pd) << what << ", k = " << k;
    ASSERT_EQ(a.tau, b.tau) << what << ", k = " << k;
    ASSERT_EQ(a.q, b.q) << what << ", k = " << k;
  }
  ASSERT_EQ(fresh.trace.events.size(), reused.trace.events.size()) << what;
}

struct Variant {
  std::string name;
  std::vector<std::string> overrides;
};

TEST(FastPathTest, AReusedWorkspaceFollowsEveryPathRateAndLength) {
  // Each variant changes one thing joint() or the sample grid depends on; one
  // workspace runs them in turn (and again), each must equal a fresh run.
  const std::vector<Variant> variants = {
      {"paper", {}},
      {"offset 0.4 ms", {"reference.time_offset_s=0.0004"}},
      {"offset 0.7 ms", {"reference.time_offset_s=0.0007"}},
      {"slower", {"reference.speed_m_per_s=0.2"}},
      {"500 Hz", {"simulation.control_rate_hz=500"}},
      {"shorter", {"simulation.duration_s=2.5"}},
      {"smoothed", {"reference.kind=smoothed"}},
  };
  std::vector<SimulationResult> fresh;
  std::vector<SystemModel> systems;
  std::vector<Scenario> scenarios;
  for (const Variant& v : variants) {
    std::vector<std::string> o = {"simulation.integrator=fast", "simulation.duration_s=4.1667"};
    o.insert(o.end(), v.overrides.begin(), v.overrides.end());
    scenarios.push_back(load_default_scenario(o));
  }
  for (const Scenario& sc : scenarios) systems.push_back(build_system(sc));
  for (std::size_t i = 0; i < variants.size(); ++i) {
    SimulationWorkspace uncached;  // the baseline computes the reference at every sample
    uncached.set_reference_cache_capacity(0);
    fresh.push_back(simulate(systems[i], scenarios[i].simulation, initial_state(scenarios[i]), uncached, nullptr, true));
  }
  SimulationWorkspace ws;
  for (int pass = 0; pass < 2; ++pass)
    for (std::size_t i = 0; i < variants.size(); ++i) {
      const SimulationResult r = simulate(systems[i], scenarios[i].simulation, initial_state(scenarios[i]), ws, nullptr, true);
      ExpectSameRun(fresh[i], r, variants[i].name + ", pass " + std::to_string(pass));
    }
  // The variants really differ (else the test could not catch a cache that ignores them).
  for (std::size_t i = 1; i < variants.size(); ++i)
    EXPECT_TRUE(fresh[0].trace.samples.size() != fresh[i].trace.samples.size() ||
                fresh[0].trace.samples[100].qd != fresh[i].trace.samples[100].qd)
        << variants[i].name;
}

TEST(FastPathTest, TheReferenceCacheKeyHoldsEveryInputOfTheJointReference) {
  // References that differ in one input each of Reference::joint() (path kind,
  // waypoints, speed, acceleration bound, elbow, time offset, link lengths):
  // one workspace serves them in turn, and every entry of every sample equals
  // the reference's own joint() (a key that left one out would serve another's).
  ArmParameters longer;
  longer.link_length_m = {1.05, 0.95};
  const PlanarArm arm0, arm1(longer);
  std::vector<ReferenceParameters> ps(8);
  ps[1].kind = ReferenceKind::smoothed;
  ps[2].waypoints_m[2] = Vec2(0.5, 1.45);
  ps[3].speed_m_per_s = 0.2;
  ps[4] = ps[1], ps[4].max_accel_m_per_s2 = 1.2;
  ps[5].elbow = ElbowBranch::negative;
  ps[6].time_offset_s = 0.0004;
  std::vector<Reference> refs;
  for (std::size_t i = 0; i < ps.size(); ++i) refs.emplace_back(ps[i], i == 7 ? arm1 : arm0);
  SimulationWorkspace ws;
  const double rate = 1000.0;
  const long last = 4167;
  for (int pass = 0; pass < 2; ++pass)
    for (std::size_t i = 0; i < refs.size(); ++i) {
      const SampledReference* c = ws.sampled_reference(refs[i], rate, last);
      ASSERT_NE(c, nullptr);
      ASSERT_EQ(c->size(), static_cast<std::size_t>(last + 1));
      for (long k = 0; k <= last; ++k) {
        const JointReference d = refs[i].joint(static_cast<double>(k) / rate);
        const JointReference e = c->at(static_cast<std::size_t>(k));
        ASSERT_TRUE(e.q == d.q && e.dq == d.dq && e.ddq == d.ddq && e.p == d.p && e.leg == d.leg)
            << "reference " << i << ", pass " << pass << ", k = " << k;
      }
    }
  for (std::size_t i = 1; i < refs.size(); ++i) EXPECT_FALSE(refs[i].same_joint_path(refs[0])) << i;
  EXPECT_TRUE(Reference(ps[0], arm0).same_joint_path(refs[0]));
}

TEST(FastPathTest, TheReferenceCacheStaysBoundedAndALongerRunIsNotCached) {
  // A cache of 10000 samples: three one-cycle runs (4168 samples each) of
  // different phases fill more than it holds, so the oldest is dropped and
  // computed again when it comes back; a two-cycle run (8334 samples) joins
  // only after dropping the others, a 2.5-cycle run (10418) is not cached at
  // all. Every run equals a fresh one.
  EXPECT_EQ(SimulationWorkspace().reference_cache_capacity(), SimulationWorkspace::kReferenceCacheSamples);
  SimulationWorkspace ws;
  ws.set_reference_cache_capacity(10000);
  auto run = [&](const std::vector<std::string>& o, const std::string& what) {
    std::vector<std::string> all = {"simulation.integrator=fast"};
    all.insert(all.end(), o.begin(), o.end());
    const Scenario sc = load_default_scenario(all);
    const SystemModel sys = build_system(sc);
    ExpectSameRun(simulate(sys, sc.simulation, initial_state(sc)),
                  simulate(sys, sc.simulation, initial_state(sc), ws, nullptr, true), what);
    EXPECT_LE(ws.reference_cache_size(), 10000) << what;
    return ws.sampled_reference(sys.reference, sc.simulation.control_rate_hz, sc.simulation.last_sample());
  };
  for (const char* off : {"0", "0.0003", "0.0006", "0"}) {
    const SampledReference* c =
        run({"simulation.duration_s=4.1667", std::string("reference.time_offset_s=") + off}, std::string("offset ") + off);
    ASSERT_NE(c, nullptr) << off;
    EXPECT_EQ(c->size(), 4168u);
  }
  const SampledReference* two = run({"simulation.duration_s=8.3333"}, "two cycles");
  ASSERT_NE(two, nullptr);
  EXPECT_EQ(two->size(), 8334u);
  EXPECT_EQ(ws.reference_cache_size(), 8334) << "the one-cycle entries were dropped for it";
  EXPECT_EQ(run({"simulation.duration_s=10.417"}, "2.5 cycles"), nullptr) << "10418 samples are more than the cache holds";
  // What the cache holds is the reference itself.
  const Scenario sc = load_default_scenario({"simulation.duration_s=8.3333"});
  const SystemModel sys = build_system(sc);
  const SampledReference* cached = ws.sampled_reference(sys.reference, 1000.0, 8333);
  ASSERT_EQ(cached, two) << "the two-cycle entry is still there";
  for (long k : {0L, 1L, 4167L, 5000L, 8333L}) {
    const JointReference direct = sys.reference.joint(static_cast<double>(k) / 1000.0);
    EXPECT_EQ(cached->at(k).q, direct.q) << "k = " << k;
    EXPECT_EQ(cached->at(k).dq, direct.dq) << "k = " << k;
    EXPECT_EQ(cached->at(k).ddq, direct.ddq) << "k = " << k;
  }
  ws.set_reference_cache_capacity(0);
  EXPECT_EQ(ws.sampled_reference(sys.reference, 1000.0, 8333), nullptr) << "capacity 0: no cache";
}

// ---------------------------------------------------------------------------
// trace.csv formatted on several threads
// ---------------------------------------------------------------------------

TEST(FastPathTest, TraceCsvIsTheSameTextOnAnyNumberOfThreads) {
  const Scenario sc = load_default_scenario({"simulation.integrator=fast", "simulation.duration_s=4.1667"});
  SimulationResult r = simulate(build_system(sc), sc.simulation, initial_state(sc));
  ASSERT_TRUE(r.ok()) << r.message;
  const std::string one = trace_csv(r.trace, 1);
  EXPECT_EQ(std::count(one.begin(), one.end(), '\n'), 4169) << "header + 4168 rows";
  EXPECT_EQ(one.substr(0, 8), "t,sigma,");
  for (std::size_t t : {2u, 3u, 4u, 7u, 64u, 100000u}) EXPECT_EQ(trace_csv(r.trace, t), one) << t << " threads";
  EXPECT_EQ(trace_csv(r.trace), one) << "the default threads";
  // Fewer rows than a piece, and no rows at all.
  r.trace.samples.resize(3);
  const std::string three = trace_csv(r.trace, 7);
  EXPECT_EQ(three, trace_csv(r.trace, 1));
  EXPECT_EQ(std::count(three.begin(), three.end(), '\n'), 4);
  r.trace.samples.clear();
  EXPECT_EQ(trace_csv(r.trace, 4), trace_csv(r.trace, 1));
  const std::string header_only = trace_csv(r.trace, 4);
  EXPECT_EQ(std::count(header_only.begin(), header_only.end(), '\n'), 1) << "the header only";
}

// The streamed trace.csv is trace_csv's text for any number of threads and
// piece size, the first piece carrying the header, none empty but a trace's
// without rows.
TEST(FastPathTest, StreamedTraceCsvIsTraceCsvForAnyThreadsAndPieceSize) {
  const Scenario sc = load_default_scenario({"simulation.integrator=fast", "simulation.duration_s=1.5"});
  SimulationResult r = simulate(build_system(sc), sc.simulation, initial_state(sc));
  ASSERT_TRUE(r.ok()) << r.message;
  for (std::size_t rows : {1501u, 3u, 1u, 0u}) {
    r.trace.samples.resize(rows);
    const std::string one = trace_csv(r.trace, 1);
    for (std::size_t threads : {1u, 2u, 3u, 8u})
      for (std::size_t chunk : {0u, 1u, 7u, 256u, 1500u, 1501u, 100000u}) {
        std::string joined;
        std::size_t pieces = 0;
        bool empty_piece = false;
        stream_trace_csv(r.trace, [&](std::string_view p) { joined += p, ++pieces, empty_piece |= p.empty(); }, threads, chunk);
        const std::size_t per = std::max<std::size_t>(chunk, 1);
        EXPECT_EQ(joined, one) << rows << " rows, " << threads << " threads, " << chunk << " rows per piece";
        EXPECT_EQ(pieces, std::max<std::size_t>(1, (rows + per - 1) / per)) << rows << " rows, " << chunk << " per piece";
        EXPECT_FALSE(empty_piece);
      }
  }
  // A failing writer stops the stream with its error.
  r.trace.samples.resize(0);
  SimulationResult r2 = simulate(build_system(sc), sc.simulation, initial_state(sc));
  std::size_t calls = 0;
  EXPECT_THROW(stream_trace_csv(r2.trace, [&](std::string_view) { if (++calls == 2) throw std::runtime_error("disk full"); }, 2, 100),
               std::runtime_error);
  EXPECT_EQ(calls, 2u) << "no piece handed over after the failure";
}

// ---------------------------------------------------------------------------
// Samples built in place: what a sink sees without a trace is what the trace records
// ---------------------------------------------------------------------------

class CopySink final : public SampleSink {
 public:
  void on_sample(const Sample& s) override { samples.push_back(s); }
  void on_event(const Event&) override {}
  std::vector<Sample> samples;
};

TEST(FastPathTest, ASinkWithoutATraceSeesTheSamplesATraceRecords) {
  for (const char* file : {"paper", "paper-smoothed"}) {
    const Scenario sc = load_scenario_file(std::string(SWITCHTUNE_SOURCE_DIR) + "/data/scenarios/" + file + ".yaml",
                                           {"simulation.integrator=fast"});
    const SystemModel sys = build_system(sc);
    SimulationWorkspace ws;
    CopySink sink;
    const SimulationResult traced = simulate(sys, sc.simulation, initial_state(sc), ws, nullptr, true);
    const SimulationResult bare = simulate(sys, sc.simulation, initial_state(sc), ws, &sink, false);
    ASSERT_TRUE(traced.ok() && bare.ok());
    EXPECT_TRUE(bare.trace.samples.empty());
    ASSERT_EQ(sink.samples.size(), traced.trace.samples.size()) << file;
    for (std::size_t k = 0; k < sink.samples.size(); ++k) {
      const Sample& a = sink.samples[k];
      const Sample& b = traced.trace.samples[k];
      ASSERT_EQ(a.sigma, b.sigma) << file << " k = " << k;
      ASSERT_EQ(a.lambda[0], b.lambda[0]) << file << " k = " << k;
      ASSERT_EQ(a.lambda[1], b.lambda[1]) << file << " k = " << k << ", sigma " << a.sigma;
      ASSERT_EQ(a.f, b.f) << file << " k = " << k;
      ASSERT_EQ(a.tau, b.tau) << file << " k = " << k;
      ASSERT_EQ(a.se, b.se) << file << " k = " << k;
      ASSERT_EQ(a.p, b.p) << file << " k = " << k;
      ASSERT_EQ(a.phi, b.phi) << file << " k = " << k;
    }
  }
}

// ---------------------------------------------------------------------------
// The sample step's f(y_k) as the flow's first stage (known_derivative)
// ---------------------------------------------------------------------------

/// Forwards everything but known_derivative: the integrator evaluates every stage itself.
class IgnoresKnownDerivative final : public FlowIntegrator {
 public:
  explicit IgnoresKnownDerivative(std::unique_ptr<FlowIntegrator> in) : in_(std::move(in)) {}
  AdvanceResult setup_status() const override { return in_->setup_status(); }
  AdvanceResult reset(double t, const Vec& y) override { return in_->reset(t, y); }
  AdvanceResult advance(double t_stop, Vec& y) override { return in_->advance(t_stop, y); }
  long steps() override { return in_->steps(); }

 private:
  std::unique_ptr<FlowIntegrator> in_;
};

TEST(FastPathTest, TheSampleStepsDerivativeAsFirstStageChangesNoBit) {
  for (const char* file : {"paper", "paper-smoothed", "paper-encoder"}) {
    const Scenario sc = load_scenario_file(std::string(SWITCHTUNE_SOURCE_DIR) + "/data/scenarios/" + file + ".yaml",
                                           {"simulation.integrator=fast"});
    const SystemModel sys = build_system(sc);
    SimulationWorkspace plain;
    plain.set_integrator_factory([](const IntegratorOptions& o, int n, FlowContext* ctx) {
      return std::unique_ptr<FlowIntegrator>(new IgnoresKnownDerivative(make_integrator(o, n, ctx)));
    });
    SimulationWorkspace hinted;
    const SimulationResult a = simulate(sys, sc.simulation, initial_state(sc), plain, nullptr, true);
    const SimulationResult b = simulate(sys, sc.simulation, initial_state(sc), hinted, nullptr, true);
    ASSERT_TRUE(a.ok() && b.ok()) << file;
    ASSERT_EQ(a.trace.samples.size(), b.trace.samples.size());
    for (std::size_t k = 0; k < a.trace.samples.size(); ++k) {
      ASSERT_EQ(a.trace.samples[k].q, b.trace.samples[k].q) << file << " k = " << k;
      ASSERT_EQ(a.trace.samples[k].dq, b.trace.samples[k].dq) << file << " k = " << k;
      ASSERT_EQ(a.trace.samples[k].tau, b.trace.samples[k].tau) << file << " k = " << k;
    }
    ASSERT_EQ(a.trace.events.size(), b.trace.events.size()) << file;
    for (std::size_t i = 0; i < a.trace.events.size(); ++i) ASSERT_EQ(a.trace.events[i].t, b.trace.events[i].t) << file;
    // One stage fewer per sample.
    EXPECT_LT(b.stats.rhs_evals, a.stats.rhs_evals - static_cast<long>(a.trace.samples.size()) / 2) << file;
    std::cout << "[ measured ] " << file << ": RHS evaluations " << a.stats.rhs_evals << " -> " << b.stats.rhs_evals << "\n";
  }
}

}  // namespace
