// Per-call costs of the URDF robots (issue 19 "Speed"; docs/performance.md,
// "URDF robots (KDL)"): the UR5e (6 joints) and the Panda (7) of data/robots,
// loaded as tests/test_real_arms.cpp does and evaluated through RobotModel
// (KdlChain), on 64 random states within the joint and speed limits:
//   Terms, MassMatrix, Gravity, CoriolisTimes   the RobotModel calls;
//   ControlLaw                                  ControlLaw::compute (T3, the
//                                               general n-joint path);
//   KktSolve                                    the 1-row constrained solve of
//                                               constrained_dynamics on given terms
//                                               (a plane normal n: A = n' J);
//   ToolJdotQdot, ToolJacobian, ToolPoint, Bias the pieces of Terms (Bias: one RNE);
//   IkStep                                      NumericIk::solve warm-started one
//                                               sample (0.24 m/s * 1 ms) along a line
//                                               from the last, and rates (what the
//                                               reference costs per sample before it
//                                               is cached);
//   Sample                                      one control sample of the fast
//                                               integrator: 3 RHS evaluations (terms +
//                                               the KKT solve; Bogacki-Shampine with
//                                               FSAL) and one ControlLaw::compute.
// The 3-D constraint faces do not exist yet, so constrained_dynamics (2-D
// guide) cannot run on the UR5e: KktSolve writes its m = 1 branch out for a
// 3-D normal. Counter per_cycle_ms: Sample's time * 4167 samples (one 4.17 s
// cycle at 1 kHz); the target is <= 40 ms.
// And the paper-urdf scenario's cycle (the paper's arm through KDL) against
// the paper's (closed forms), fast and accurate, as bench_simulate.cpp runs them.
//
//   build/bin/bench_robot                                   # everything
//   build/bin/bench_robot --benchmark_filter='Ur5e|Panda'   # per call
//   build/bin/bench_robot --benchmark_filter=Cycle
//   build/bin/bench_robot --benchmark_filter='Ur5eSample/real_time'   # 1 and 2 threads
#include <benchmark/benchmark.h>

#include <Eigen/Cholesky>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "switchtune/core/controller.hpp"
#include "switchtune/core/reference.hpp"
#include "switchtune/core/robot_model.hpp"
#include "switchtune/core/simulator.hpp"
#include "switchtune/io/scenario.hpp"
#include "switchtune/io/urdf.hpp"

using namespace switchtune;

namespace {

constexpr double kSamplesPerCycle = 4167.0;  // 4.1667 s at 1 kHz

struct Arm {
  const char* file;
  const char* base;
};
const Arm kUr5e{"ur5e.urdf", "base"};
const Arm kPanda{"panda.urdf", "panda_link0"};

RobotModel load(const Arm& a) {
  UrdfChainOptions o;
  o.base_link = a.base;
  o.tip_link = "flange";
  o.gravity_m_per_s2 = {0.0, 0.0, -9.81};
  return RobotModel(KdlChain(load_urdf_file(std::string(SWITCHTUNE_SOURCE_DIR) + "/data/robots/" + a.file, o)));
}

struct States {
  std::vector<Vec> q, dq, w;
};
// q within the position limits (the Panda's are narrow), dq and w within +-2 rad/s.
States random_states(const RobotModel& r, int count) {
  std::mt19937_64 rng(19);
  const JointRange& lim = *r.kdl_chain()->joint_limits();
  States s;
  for (int k = 0; k < count; ++k) {
    Vec q(r.dof()), dq(r.dof()), w(r.dof());
    for (int i = 0; i < r.dof(); ++i) {
      const double lo = std::max(lim.lower[i], -3.0), hi = std::min(lim.upper[i], 3.0);
      q[i] = std::uniform_real_distribution<double>(lo, hi)(rng);
      dq[i] = std::uniform_real_distribution<double>(-2.0, 2.0)(rng);
      w[i] = std::uniform_real_distribution<double>(-2.0, 2.0)(rng);
    }
    s.q.push_back(q);
    s.dq.push_back(dq);
    s.w.push_back(w);
  }
  return s;
}

ControlLaw control_law(const RobotModel& r) {
  ControllerParameters p;
  p.mb.assign(r.dof(), 0.2);
  p.bhat0.assign(r.dof(), 0.1);
  return ControlLaw(p, r);
}

JointReference reference_at(const Vec& q, const Vec& dq) {
  JointReference ref;
  ref.q = q + Vec::Constant(q.size(), 0.003);
  ref.dq = dq * 0.9;
  ref.ddq = Vec::Constant(q.size(), 0.5);
  return ref;
}

// The m = 1 branch of constrained_dynamics for a 3-D row n' J (wall normal n,
// Baumgarte rate wb, the plane through the tool point's current x).
Vec kkt_1row(const RobotTerms& t, const Vec& dq, const Vec& tau, double& lambda) {
  const Eigen::Vector3d n(0.0, 0.0, 1.0);
  constexpr double wb = 50.0;
  const Vec rhs1 = tau - t.h;
  const Vec a = t.J.transpose() * n;
  const double phi = n.dot(Eigen::Vector3d(t.p)) - 0.1;
  const double rhs2 = -n.dot(Eigen::Vector3d(t.jdq)) - 2.0 * wb * a.dot(dq) - wb * wb * phi;
  const Eigen::LLT<Mat> llt(t.M);
  const Vec minv_rhs1 = llt.solve(rhs1);
  const Vec minv_a = llt.solve(a);
  lambda = (rhs2 - a.dot(minv_rhs1)) / a.dot(minv_a);
  return minv_rhs1 + minv_a * lambda;
}

template <class F>
void per_state(benchmark::State& state, const States& s, F&& f) {
  std::size_t i = 0;
  for (auto _ : state) {
    f(s.q[i], s.dq[i], s.w[i]);
    i = (i + 1) % s.q.size();
  }
}

void robot_call(benchmark::State& state, const Arm& arm, int which) {
  const RobotModel r = load(arm);
  const States s = random_states(r, 64);
  const ControlLaw law = control_law(r);
  const Vec bhat = Vec::Constant(r.dof(), 0.1);
  const Vec tau = Vec::Constant(r.dof(), 1.0);
  switch (which) {
    case 0: per_state(state, s, [&](const Vec& q, const Vec& dq, const Vec&) { benchmark::DoNotOptimize(r.terms(q, dq)); }); break;
    case 1: per_state(state, s, [&](const Vec& q, const Vec&, const Vec&) { benchmark::DoNotOptimize(r.mass_matrix(q)); }); break;
    case 2: per_state(state, s, [&](const Vec& q, const Vec&, const Vec&) { benchmark::DoNotOptimize(r.gravity(q)); }); break;
    case 3:
      per_state(state, s, [&](const Vec& q, const Vec& dq, const Vec& w) { benchmark::DoNotOptimize(r.coriolis_times(q, dq, w)); });
      break;
    case 4:
      per_state(state, s, [&](const Vec& q, const Vec& dq, const Vec&) {
        benchmark::DoNotOptimize(law.compute(q, dq, reference_at(q, dq), bhat));
      });
      break;
    case 5: {
      std::vector<RobotTerms> terms;
      for (std::size_t k = 0; k < s.q.size(); ++k) terms.push_back(r.terms(s.q[k], s.dq[k]));
      std::size_t k = 0;
      for (auto _ : state) {
        double lam;
        benchmark::DoNotOptimize(kkt_1row(terms[k], s.dq[k], tau, lam));
        benchmark::DoNotOptimize(lam);
        k = (k + 1) % terms.size();
      }
      break;
    }
    case 6: {
      // One fast-mode sample: 3 RHS evaluations (Bogacki-Shampine, FSAL) and one control law.
      per_state(state, s, [&](const Vec& q, const Vec& dq, const Vec&) {
        const ControlOutput o = law.compute(q, dq, reference_at(q, dq), bhat);
        Vec qs = q, dqs = dq;
        for (int stage = 0; stage < 3; ++stage) {
          double lam;
          const Vec ddq = kkt_1row(r.terms(qs, dqs), dqs, o.tau, lam);
          qs += 1e-3 / 3.0 * dqs;
          dqs += 1e-3 / 3.0 * ddq;
        }
        benchmark::DoNotOptimize(dqs);
      });
      // seconds / (iterations / (4167 * 1e3)) = CPU ms per 4167 samples.
      state.counters["per_cycle_ms"] =
          benchmark::Counter(1.0 / (kSamplesPerCycle * 1e3), benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
      break;
    }
    case 8:
      per_state(state, s, [&](const Vec& q, const Vec& dq, const Vec&) { benchmark::DoNotOptimize(r.tool_jdot_qdot(q, dq)); });
      break;
    case 9: per_state(state, s, [&](const Vec& q, const Vec&, const Vec&) { benchmark::DoNotOptimize(r.tool_jacobian(q)); }); break;
    case 10: per_state(state, s, [&](const Vec& q, const Vec&, const Vec&) { benchmark::DoNotOptimize(r.tool_point(q)); }); break;
    case 11: {
      Vec h;
      per_state(state, s, [&](const Vec& q, const Vec& dq, const Vec&) {
        r.kdl_chain()->bias(q, dq, h);
        benchmark::DoNotOptimize(h);
      });
      break;
    }
    case 7: {
      // The reference's IK per sample (before caching), as along a path: from
      // s.q[0], targets 0.24 mm apart (0.24 m/s for 1 ms) along a line, each
      // solve warm-started from the last solution, and the rates there. The
      // orientation is the seed's (NumericIk's default).
      ReferenceParameters p;
      p.q_seed_rad.assign(s.q[0].data(), s.q[0].data() + r.dof());
      const NumericIk ik(r, p);
      const TaskVec p0 = r.tool_point(s.q[0]);
      const TaskVec step = TaskVec::Constant(3, 0.24e-3 / std::sqrt(3.0));
      const TaskVec v = step * 1e3, a = TaskVec::Zero(3);
      Vec q = s.q[0], dq, ddq;
      int k = 0;
      for (auto _ : state) {
        if (++k == 200) k = 0, q = s.q[0];  // back to the start every 200 samples (48 mm)
        benchmark::DoNotOptimize(ik.solve(p0 + k * step, q));
        ik.rates(q, v, a, dq, ddq);
        benchmark::DoNotOptimize(ddq);
      }
      break;
    }
  }
}

/// One 4.1667 s cycle of `file` (data/scenarios) without trace on a reused workspace (as the evaluator runs it).
void run_cycle(benchmark::State& state, const char* file, const char* integrator) {
  Scenario sc = load_scenario_file(std::string(SWITCHTUNE_SOURCE_DIR) + "/data/scenarios/" + file,
                                   {std::string("simulation.integrator=") + integrator, "simulation.duration_s=4.1667",
                                    "simulation.rtol=1e-10", "simulation.fast_order=3"});
  const SystemModel sys = build_system(sc);
  const InitialState init = initial_state(sc);
  SimulationStats stats;
  SimulationWorkspace ws;
  for (auto _ : state) {
    SimulationResult r = simulate(sys, sc.simulation, init, ws, nullptr, false);
    if (!r.ok()) state.SkipWithError(r.message.c_str());
    stats = r.stats;
    benchmark::DoNotOptimize(r.trace.samples.data());
  }
  state.counters["rhs_evals"] = static_cast<double>(stats.rhs_evals);
  state.counters["steps"] = static_cast<double>(stats.steps);
}

}  // namespace

#define ROBOT_BENCH(NAME, WHICH)                                                            \
  static void BM_Ur5e##NAME(benchmark::State& s) { robot_call(s, kUr5e, WHICH); }           \
  static void BM_Panda##NAME(benchmark::State& s) { robot_call(s, kPanda, WHICH); }         \
  BENCHMARK(BM_Ur5e##NAME)->Unit(benchmark::kMicrosecond);                                   \
  BENCHMARK(BM_Panda##NAME)->Unit(benchmark::kMicrosecond);

ROBOT_BENCH(Terms, 0)
ROBOT_BENCH(MassMatrix, 1)
ROBOT_BENCH(Gravity, 2)
ROBOT_BENCH(CoriolisTimes, 3)
ROBOT_BENCH(ControlLaw, 4)
ROBOT_BENCH(KktSolve, 5)
ROBOT_BENCH(Sample, 6)
ROBOT_BENCH(IkStep, 7)
ROBOT_BENCH(ToolJdotQdot, 8)
ROBOT_BENCH(ToolJacobian, 9)
ROBOT_BENCH(ToolPoint, 10)
ROBOT_BENCH(Bias, 11)
// The sample on 2 threads at once (each its own solver bundle): wall time per
// sample and thread; 2 threads scale perfectly if it equals the 1-thread time.
BENCHMARK(BM_Ur5eSample)->Threads(1)->Threads(2)->UseRealTime()->Unit(benchmark::kMicrosecond);

static void BM_PaperCycleFast(benchmark::State& s) { run_cycle(s, "paper.yaml", "fast"); }
static void BM_PaperUrdfCycleFast(benchmark::State& s) { run_cycle(s, "paper-urdf.yaml", "fast"); }
static void BM_PaperCycleAccurate(benchmark::State& s) { run_cycle(s, "paper.yaml", "accurate"); }
static void BM_PaperUrdfCycleAccurate(benchmark::State& s) { run_cycle(s, "paper-urdf.yaml", "accurate"); }
BENCHMARK(BM_PaperCycleFast)->Unit(benchmark::kMillisecond)->Repetitions(3)->ReportAggregatesOnly(true);
BENCHMARK(BM_PaperUrdfCycleFast)->Unit(benchmark::kMillisecond)->Repetitions(3)->ReportAggregatesOnly(true);
BENCHMARK(BM_PaperCycleAccurate)->Unit(benchmark::kMillisecond)->Repetitions(3)->ReportAggregatesOnly(true);
BENCHMARK(BM_PaperUrdfCycleAccurate)->Unit(benchmark::kMillisecond)->Repetitions(3)->ReportAggregatesOnly(true);

BENCHMARK_MAIN();
