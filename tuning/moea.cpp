#include "switchtune/tuning/moea.hpp"

#include <pagmo/algorithms/moead.hpp>
#include <pagmo/algorithms/nsga2.hpp>
#include <pagmo/algorithms/nspso.hpp>
#include <pagmo/bfe.hpp>
#include <pagmo/population.hpp>
#include <pagmo/problem.hpp>
#include <pagmo/types.hpp>
#include <pagmo/utils/hypervolume.hpp>
#include <pagmo/utils/multi_objective.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <utility>

namespace switchtune::tuning {

namespace {
constexpr double kRefused = 1e9;  ///< a gain set the engine would not evaluate

double log_term(double v) { return std::log10(std::max(v, 1e-300)); }

/// What the pagmo problem and batch evaluator share: the engine and the space.
struct Context {
  Engine* engine = nullptr;
  const ParameterSpace* space = nullptr;
  Gains gains(const pagmo::vector_double& u) const {
    std::vector<double> c(u);
    for (double& v : c) v = std::clamp(v, 0.0, 1.0);
    return space->to_gains(space->from_unit(c));
  }
  pagmo::vector_double fitness_of(std::size_t i) const {
    if (i == Engine::npos) return {kRefused, kRefused};
    const std::array<double, 2> f = moea_objectives(engine->spec(), engine->records().head(i));
    return {f[0], f[1]};
  }
};

/// The user-defined problem: two objectives over [0, 1]^d. pagmo wants it
/// default-constructible; a default one has no engine and is never evaluated.
struct FrontProblem {
  const Context* ctx = nullptr;
  unsigned dim = 1;
  pagmo::vector_double fitness(const pagmo::vector_double& u) const { return ctx->fitness_of(ctx->engine->eval(ctx->gains(u))); }
  std::pair<pagmo::vector_double, pagmo::vector_double> get_bounds() const {
    return {pagmo::vector_double(dim, 0.0), pagmo::vector_double(dim, 1.0)};
  }
  pagmo::vector_double::size_type get_nobj() const { return 2; }
  std::string get_name() const { return "switchtune front (log10 track, log10 chatter)"; }
};

/// The user-defined batch evaluator: a whole population through
/// Engine::eval_batch (parallel, cached, budgeted; results in batch order,
/// so they do not depend on the number of threads).
struct EngineBatch {
  const Context* ctx = nullptr;
  pagmo::vector_double operator()(const pagmo::problem& p, const pagmo::vector_double& dvs) const {
    const std::size_t d = p.get_nx(), n = d ? dvs.size() / d : 0;
    std::vector<Gains> gs;
    gs.reserve(n);
    for (std::size_t k = 0; k < n; ++k) gs.push_back(ctx->gains(pagmo::vector_double(dvs.begin() + k * d, dvs.begin() + (k + 1) * d)));
    const std::vector<std::size_t> idx = ctx->engine->eval_batch(gs);
    pagmo::vector_double out;
    out.reserve(2 * n);
    for (std::size_t i : idx) {
      const pagmo::vector_double f = ctx->fitness_of(i);
      out.insert(out.end(), f.begin(), f.end());
    }
    return out;
  }
  std::string get_name() const { return "switchtune engine batch"; }
};

/// pagmo's seeds are 32-bit: fold the tuner's 64-bit seed.
unsigned seed32(std::uint64_t s) { return static_cast<unsigned>((s ^ (s >> 32)) & 0xffffffffu); }

}  // namespace

const std::vector<std::string>& moea_algorithms() {
  static const std::vector<std::string> a{"nsga2", "moead", "nspso", "none"};
  return a;
}

bool MoeaOptions::IsValid(std::string* why) const {
  auto bad = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (std::find(moea_algorithms().begin(), moea_algorithms().end(), algorithm) == moea_algorithms().end())
    return bad("algorithm: " + algorithm + ": unknown; choose one of nsga2, moead, nspso, none");
  if (population < 8 || population > 10000) return bad("population: " + std::to_string(population) + ": must be in [8, 10000]");
  if (algorithm == "nsga2" && population % 4 != 0)
    return bad("population: " + std::to_string(population) + ": NSGA-II needs a multiple of 4");
  if (budget < 0) return bad("budget: " + std::to_string(budget) + ": must be >= 0");
  return true;
}

std::array<double, 2> moea_objectives(const ObjectiveSpec& spec, const RecordHead& r) {
  if (front_eligible(spec, r)) return {log_term(r.track), log_term(r.chatter)};
  if (!r.ok || !std::isfinite(r.track) || !std::isfinite(r.chatter)) return {1e6, 1e6};
  double p = 1e3;
  if (spec.max_torque && r.tau_max > *spec.max_torque) p += r.tau_max / *spec.max_torque - 1.0;
  if (spec.require_verified && !r.verified) p += 1.0;
  return {p, p};
}

namespace {

/// m points of a Latin hypercube in [0, 1]^d (seeded, portable), point after point.
pagmo::vector_double latin_hypercube(std::size_t m, unsigned d, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::vector<std::vector<double>> cols(d, std::vector<double>(m));
  for (unsigned j = 0; j < d; ++j) {
    std::vector<std::size_t> perm(m);
    for (std::size_t k = 0; k < m; ++k) perm[k] = k;
    for (std::size_t k = m; k > 1; --k) std::swap(perm[k - 1], perm[static_cast<std::size_t>(rng() % k)]);  // Fisher-Yates, portable
    for (std::size_t k = 0; k < m; ++k) cols[j][k] = (static_cast<double>(perm[k]) + U(rng)) / static_cast<double>(m);
  }
  pagmo::vector_double dvs;
  for (std::size_t k = 0; k < m; ++k)
    for (unsigned j = 0; j < d; ++j) dvs.push_back(cols[j][k]);
  return dvs;
}

/// The first population: the best of the records already in the space (the
/// studies' grid and sweeps, earlier stages), in record order for ties,
/// topped up with a Latin hypercube sample evaluated as one batch.
void seed_population(const Context& ctx, const pagmo::problem& prob, const MoeaOptions& mo, pagmo::population& pop) {
  const Engine& E = *ctx.engine;
  const ParameterSpace& sp = *ctx.space;
  std::vector<pagmo::vector_double> xs, fs;
  for (std::size_t i = 0; i < E.records().size(); ++i) {
    if (E.records().head(i).seeded || !E.in_space(i)) continue;
    std::vector<double> u = sp.to_unit(sp.from_gains(E.records()[i].gains));
    for (double& v : u) v = std::clamp(v, 0.0, 1.0);  // log10 round-off at a bound
    xs.push_back(u);
    fs.push_back(ctx.fitness_of(i));
  }
  const std::size_t N = static_cast<std::size_t>(mo.population);
  std::vector<std::size_t> pick;
  if (xs.size() > N) {
    for (auto k : pagmo::select_best_N_mo(fs, N)) pick.push_back(static_cast<std::size_t>(k));
    std::sort(pick.begin(), pick.end());
  } else {
    for (std::size_t k = 0; k < xs.size(); ++k) pick.push_back(k);
  }
  for (std::size_t k : pick) pop.push_back(xs[k], fs[k]);
  if (pop.size() >= N) return;
  const std::size_t m = N - pop.size();
  const unsigned d = static_cast<unsigned>(sp.dimension());
  const pagmo::vector_double dvs = latin_hypercube(m, d, mo.seed);
  const pagmo::vector_double f = EngineBatch{&ctx}(prob, dvs);
  for (std::size_t k = 0; k < m; ++k)
    pop.push_back(pagmo::vector_double(dvs.begin() + k * d, dvs.begin() + (k + 1) * d), {f[2 * k], f[2 * k + 1]});
}

/// Evolve `pop` one generation per evolve() call with one algorithm object
/// for the whole stage (its random engine carries on between calls), until
/// the budget, a stop, or 3 generations without a new gain set. Returns why
/// it ended; counts the generations.
std::string evolve(const Context& ctx, const MoeaOptions& mo, unsigned d, pagmo::population& pop, long& generations) {
  Engine& E = *ctx.engine;
  const pagmo::bfe bfe{EngineBatch{&ctx}};
  const unsigned s = seed32(mo.seed + 1);
  const std::size_t N = static_cast<std::size_t>(mo.population);
  long stall = 0;
  auto run = [&](const auto& algo) {
    while (E.stage_done() < mo.budget && !E.stopped() && stall < 3) {
      const long done = E.stage_done();
      pop = algo.evolve(pop);
      ++generations;
      stall = E.stage_done() == done ? stall + 1 : 0;
    }
  };
  try {
    if (mo.algorithm == "nsga2") {
      // Mutation probability 1/d per variable (Deb's choice); the others pagmo's defaults.
      pagmo::nsga2 a(1u, 0.95, 10.0, 1.0 / d, 50.0, s);
      a.set_bfe(bfe);
      run(a);
    } else if (mo.algorithm == "nspso") {
      pagmo::nspso a(1u, 0.6, 2.0, 2.0, 1.0, 0.5, 60u, "crowding distance", true, s);  // memory: velocities carry on between calls
      a.set_bfe(bfe);
      run(a);
    } else {
      // MOEA/D (pagmo 2.18) evaluates one individual at a time: serial, through Engine::eval.
      const auto nb = static_cast<pagmo::population::size_type>(std::min<std::size_t>(20, N - 1));
      pagmo::moead a(1u, "grid", "tchebycheff", nb, 1.0, 0.5, 20.0, 0.9, 2u, true, s);
      run(a);
    }
    return E.interrupted()     ? "stopped (interrupted)"
           : E.time_limited()  ? "stopped (time limit)"
           : stall >= 3        ? "converged (3 generations without a new gain set)"
                               : "evaluation budget";
  } catch (const std::exception& e) {
    return std::string("failure: ") + e.what();
  }
}

}  // namespace

StageReport moea_stage(Engine& E, const ParameterSpace& sp, const MoeaOptions& mo) {
  StageReport rep;
  rep.name = "moea";
  rep.algorithm = "pagmo " + mo.algorithm + " (population " + std::to_string(mo.population) + ")";
  rep.best_before = best_feasible(E);
  const std::size_t before = E.records().size();
  E.begin_stage("moea", mo.budget);
  const unsigned d = static_cast<unsigned>(sp.dimension());
  std::string why;
  if (!mo.IsValid(&why)) throw InputError(why);
  if (d == 0 || mo.budget <= 0 || mo.algorithm == "none") {
    rep.termination = d == 0 ? "skipped (no free parameter)" : mo.algorithm == "none" ? "skipped (--moea none)" : "skipped (no budget)";
    rep.best_after = rep.best_before;
    return rep;
  }
  const Context ctx{&E, &sp};
  pagmo::problem prob{FrontProblem{&ctx, d}};
  pagmo::population pop(prob, 0u, seed32(mo.seed));
  seed_population(ctx, prob, mo, pop);
  long generations = 0;
  rep.termination = evolve(ctx, mo, d, pop, generations);
  rep.algorithm += ", " + std::to_string(generations) + " generations";
  rep.evaluations = static_cast<long>(E.records().size() - before);
  rep.best_after = best_feasible(E);
  return rep;
}

Hypervolume hypervolume_log10(const std::vector<Point2>& points, Point2 reference) {
  Hypervolume h;
  h.reference_point = {std::log10(reference.track), std::log10(reference.chatter)};
  std::vector<pagmo::vector_double> in;
  for (const Point2& p : points) {
    if (!(std::isfinite(p.track) && std::isfinite(p.chatter) && p.track > 0.0 && p.chatter > 0.0)) continue;
    const double x = std::log10(p.track), y = std::log10(p.chatter);
    if (x < h.reference_point.track && y < h.reference_point.chatter) in.push_back({x, y});
  }
  h.points = in.size();
  if (in.empty()) return h;
  // pagmo's hypervolume wants non-dominated points only for speed, not for
  // correctness: it accepts dominated ones, which add nothing.
  const pagmo::hypervolume hv(in, true);
  h.value = hv.compute({h.reference_point.track, h.reference_point.chatter});
  return h;
}

}  // namespace switchtune::tuning
