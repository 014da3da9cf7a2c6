#include "switchtune/tuning/tuner.hpp"

#include "switchtune/core/workers.hpp"

#include "switchtune/tuning/moea.hpp"

#include <ceres/ceres.h>
#include <nlopt.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <numeric>
#include <set>
#include <thread>

namespace switchtune::tuning {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
}

const std::vector<std::string>& global_algorithms() {
  static const std::vector<std::string> a{"GN_DIRECT_L", "GN_CRS2_LM", "GN_ISRES"};
  return a;
}
const std::vector<std::string>& local_algorithms() {
  static const std::vector<std::string> a{"LN_BOBYQA", "LN_SBPLX", "LN_COBYLA"};
  return a;
}

bool TunerOptions::IsValid(std::string* why) const {
  auto bad = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (!space.IsValid(why)) return false;
  if (!objective.IsValid(why)) return false;
  auto listed = [](const std::vector<std::string>& v) {
    std::string s;
    for (const auto& a : v) s += (s.empty() ? "" : ", ") + a;
    return s;
  };
  if (std::find(global_algorithms().begin(), global_algorithms().end(), global_algorithm) == global_algorithms().end())
    return bad("global_algorithm: " + global_algorithm + ": unknown global algorithm; choose one of " + listed(global_algorithms()));
  if (std::find(local_algorithms().begin(), local_algorithms().end(), local_algorithm) == local_algorithms().end())
    return bad("local_algorithm: " + local_algorithm + ": unknown local algorithm; choose one of " + listed(local_algorithms()));
  if (max_evals < 0 || max_evals > 10'000'000) return bad("max_evals: " + std::to_string(max_evals) + ": must be in [0, 10000000]");
  if (!(time_limit_s >= 0.0) || !std::isfinite(time_limit_s)) return bad("time_limit_s: " + num(time_limit_s) + ": must be >= 0 [s] (0 = none)");
  if (phases < 1 || phases > 64) return bad("phases: " + std::to_string(phases) + ": must be in [1, 64]");
  if (grid_n < 2 || grid_n > 200) return bad("grid_n: " + std::to_string(grid_n) + ": must be in [2, 200]");
  if (sweep_n < 2 || sweep_n > 1000) return bad("sweep_n: " + std::to_string(sweep_n) + ": must be in [2, 1000]");
  if (epsilon_constraint_runs < 0 || epsilon_constraint_runs > 100)
    return bad("epsilon_constraint_runs: " + std::to_string(epsilon_constraint_runs) + ": must be in [0, 100]");
  if (threads < 0 || threads > 1024) return bad("threads: " + std::to_string(threads) + ": must be in [0, 1024]");
  MoeaOptions mo;
  mo.algorithm = moea_algorithm;
  mo.population = moea_population;
  if (!mo.IsValid(why)) {  // its fields are ours with a moea_ prefix
    if (why) *why = "moea_" + *why;
    return false;
  }
  return gains_valid(reference_gains, static_cast<int>(reference_gains.mb.size()), why);
}

bool front_eligible(const ObjectiveSpec& spec, const RecordHead& r) {
  if (!r.ok || !std::isfinite(r.track) || !std::isfinite(r.chatter)) return false;
  if (spec.require_verified && !r.verified) return false;
  return !(spec.max_torque && r.tau_max > *spec.max_torque);  // some tau_i above the bound (the bound is > 0)
}

std::vector<double> gains_key(const Gains& g) {
  std::vector<double> k;
  for (const GainField& f : kGainFields) {
    if (f.per_joint()) k.insert(k.end(), g.mb.begin(), g.mb.end());
    else k.push_back(g.*(f.member));
  }
  return k;
}

// ----- engine -----

Engine::Engine(EvalFn fn, const TunerOptions& opt) : fn_(std::move(fn)), opt_(opt), spec_(opt.objective), records_(opt.record_dir, opt.task_axes) {
  t0_ = std::chrono::steady_clock::now();
  if (opt_.resume)
    for (const EvalRecord& r : *opt_.resume)
      if (r.sensors == opt_.sensors) resumed_.emplace(gains_key(r.gains), &r);
}

double Engine::elapsed_s() const { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count(); }
bool Engine::interrupted() const { return opt_.stop && opt_.stop->load(); }
bool Engine::stopped() const {
  if (interrupted() || failure_) return true;
  if (opt_.time_limit_s > 0.0 && elapsed_s() > opt_.time_limit_s) time_limited_ = true;
  return time_limited_.load();
}

void Engine::begin_stage(const std::string& name, long budget) {
  stage_ = name;
  stage_budget_ = budget;
  stage_done_ = 0;
}

void Engine::set_spec(const ObjectiveSpec& s) {
  spec_ = s;
  best_ = INFINITY;
  for (std::size_t i = 0; i < records_.size(); ++i) {
    EvalRecord r = records_[i];
    score(spec_, r);
    records_.replace(i, r);
    best_ = std::min(best_, r.objective);
  }
}

EvalRecord Engine::simulate_one(const Gains& g, Residuals* residuals) const {
  EvalRecord r;
  r.stage = stage_;
  r.sensors = opt_.sensors;
  r.gains = g;
  try {
    fn_(g, r, residuals);
  } catch (const InputError& err) {
    r.status = "invalid";
    r.reason = err.what();
  }
  score(spec_, r);  // a failure's message becomes "simulation STATUS: message"
  return r;
}

EvalFn evaluator_function(const Evaluator& ev, const TunerOptions& opt) {
  const bool trace = opt.objective.require_verified && opt.verdict != nullptr;
  return [&ev, phases = opt.phases, trace, verdict = opt.verdict](const Gains& g, EvalRecord& r, Residuals* residuals) {
    EvaluationOptions eo;
    eo.phases = phases;
    eo.integrator = IntegratorKind::fast;
    eo.residuals = residuals != nullptr;
    eo.keep_trace = trace;
    Evaluation e = ev.evaluate(g, eo);
    r.status = std::string(to_string(e.status));
    r.metrics = e.metrics;
    if (!e.ok()) r.reason = e.message;
    if (e.ok() && trace) verdict(e, g, r);
    if (residuals) *residuals = std::move(e.residuals);
  };
}

bool Engine::may_add() { return !stopped() && (stage_budget_ < 0 || stage_done_ < stage_budget_); }

void Engine::check() const {
  if (failure_) std::rethrow_exception(failure_);
}

std::size_t Engine::add(EvalRecord r, const std::vector<double>& key, bool simulated) {
  std::size_t i = npos;
  try {
    i = records_.push(r);
  } catch (const RecordFileError&) {
    // Not thrown through NLopt or Ceres (or out of a worker thread): the engine
    // refuses from now on, and check() rethrows once the stage has returned.
    failure_ = std::current_exception();
    return npos;
  }
  best_ = std::min(best_, r.objective);  // a running best: report() must not rescan every record
  simulated_.push_back(simulated);
  in_space_.push_back(opt_.space.contains(r.gains));
  cache_.emplace(key, i);
  report();
  return i;
}

void Engine::report() const {
  if (!opt_.progress) return;
  Progress p;
  p.stage = stage_;
  p.stage_done = stage_done_;
  p.stage_budget = stage_budget_;
  p.total = static_cast<long>(records_.size());
  p.best = best_;
  p.elapsed_s = elapsed_s();
  opt_.progress(p);
}

void Engine::seed_cache(const Engine& other) {
  seed_ = &other;
  resumed_.clear();  // the same records: looked up in the other engine's map (resumed_record)
}

const EvalRecord* Engine::resumed_record(const std::vector<double>& key) const {
  const auto& m = seed_ ? seed_->resumed_ : resumed_;
  const auto it = m.find(key);
  return it == m.end() ? nullptr : it->second;
}

std::size_t Engine::adopt(const EvalRecord& r, bool simulated) {
  const std::vector<double> key = gains_key(r.gains);
  if (auto it = cache_.find(key); it != cache_.end()) return it->second;
  ++stage_done_;
  if (simulated) ++sims_;
  else ++reused_;
  EvalRecord c = r;
  c.stage = stage_;
  return add(std::move(c), key, simulated);
}

std::size_t Engine::eval(const Gains& g) {
  const std::vector<double> key = gains_key(g);
  if (auto it = cache_.find(key); it != cache_.end()) return it->second;
  if (failure_) return npos;
  if (seed_)
    if (auto it = seed_->cache_.find(key); it != seed_->cache_.end()) {
      // Known to the engine this one continues from: a cache hit, stored here as a
      // copy (index stable for the caller), not counted as an evaluation.
      try {
        EvalRecord r = seed_->records_[it->second];
        r.stage = "(seeded)";
        const std::size_t i = records_.push(r);
        simulated_.push_back(false);
        in_space_.push_back(seed_->in_space(it->second));
        cache_.emplace(key, i);
        return i;
      } catch (const RecordFileError&) {
        failure_ = std::current_exception();
        return npos;
      }
    }
  if (!may_add()) return npos;
  ++stage_done_;
  if (const EvalRecord* resumed = resumed_record(key)) {
    EvalRecord r = *resumed;
    r.stage = stage_;
    score(spec_, r);
    ++reused_;
    return add(std::move(r), key, false);
  }
  ++sims_;
  return add(simulate_one(g), key, true);
}

std::size_t Engine::eval_residuals(const Gains& g, Residuals& out) {
  if (!may_add()) return npos;
  ++stage_done_;
  ++sims_;
  EvalRecord r = simulate_one(g, &out);
  const std::vector<double> key = gains_key(g);
  if (auto it = cache_.find(key); it != cache_.end()) return it->second;
  return add(std::move(r), key, true);
}

std::vector<std::size_t> Engine::eval_batch(const std::vector<Gains>& gs) {
  std::vector<std::size_t> out(gs.size(), npos);
  // Serial pass: cache hits, duplicates within the batch, resumed records, budget.
  std::map<std::vector<double>, std::size_t> pending;  // key -> slot in todo
  std::vector<std::size_t> todo;                        // indices into gs to simulate, in order
  std::vector<std::size_t> slot_of(gs.size(), npos);
  for (std::size_t i = 0; i < gs.size(); ++i) {
    const std::vector<double> key = gains_key(gs[i]);
    if (auto it = cache_.find(key); it != cache_.end()) {
      out[i] = it->second;
      continue;
    }
    if (auto it = pending.find(key); it != pending.end()) {
      slot_of[i] = it->second;
      continue;
    }
    if (stage_budget_ >= 0 && stage_done_ + static_cast<long>(todo.size()) >= stage_budget_) continue;
    pending.emplace(key, todo.size());
    slot_of[i] = todo.size();
    todo.push_back(i);
  }
  // Parallel simulation into fixed slots (the results do not depend on the thread count).
  std::vector<std::optional<EvalRecord>> done(todo.size());
  std::vector<const EvalRecord*> from_resume(todo.size(), nullptr);
  for (std::size_t s = 0; s < todo.size(); ++s)
    from_resume[s] = resumed_record(gains_key(gs[todo[s]]));
  std::atomic<std::size_t> next{0};
  auto worker = [&] {
    for (std::size_t s; (s = next.fetch_add(1)) < todo.size();) {
      if (from_resume[s] || stopped()) continue;
      done[s] = simulate_one(gs[todo[s]]);
    }
  };
  const int hw = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const int nt = std::max(1, std::min<int>(opt_.threads > 0 ? opt_.threads : hw, static_cast<int>(todo.size())));
  note_threads(nt, run_workers(nt, worker));
  // Append in batch order.
  std::vector<std::size_t> rec_of_slot(todo.size(), npos);
  for (std::size_t s = 0; s < todo.size(); ++s) {
    const std::vector<double> key = gains_key(gs[todo[s]]);
    if (from_resume[s]) {
      EvalRecord r = *from_resume[s];
      r.stage = stage_;
      score(spec_, r);
      ++reused_, ++stage_done_;
      rec_of_slot[s] = add(std::move(r), key, false);
    } else if (done[s]) {
      ++sims_, ++stage_done_;
      rec_of_slot[s] = add(std::move(*done[s]), key, true);
    }
  }
  for (std::size_t i = 0; i < gs.size(); ++i)
    if (out[i] == npos && slot_of[i] != npos) out[i] = rec_of_slot[slot_of[i]];
  return out;
}

// ----- stages -----

double best_feasible(const Engine& E) {
  const RecordStore& rs = E.records();
  double b = kNaN;
  for (std::size_t i = 0; i < rs.size(); ++i)
    if (const RecordHead& r = rs.head(i); E.in_space(i) && r.feasible && !(r.objective >= b)) b = r.objective;
  return b;
}

namespace {

/// Index of the lowest objective among the in-space records (feasible first);
/// npos if there is none.
std::size_t best_index(const Engine& E) {
  const RecordStore& rs = E.records();
  std::size_t b = Engine::npos;
  for (std::size_t i = 0; i < rs.size(); ++i) {
    if (!E.in_space(i)) continue;
    if (b == Engine::npos) {
      b = i;
      continue;
    }
    const RecordHead &x = rs.head(i), &y = rs.head(b);
    if ((x.feasible && !y.feasible) || (x.feasible == y.feasible && x.objective < y.objective)) b = i;
  }
  return b;
}

std::string result_name(nlopt::result r) { return nlopt_result_to_string(static_cast<nlopt_result>(r)); }

struct NloptCtx {
  Engine* E;
  const ParameterSpace* sp;
  const RecordFn* f;
  const RecordFn* g;
  nlopt::opt* o;
};
/// The record at a point of the unit cube; null (and NLopt told to stop) when
/// the engine refuses a new evaluation (budget, time limit, interrupt).
const RecordHead* eval_unit(NloptCtx& c, const std::vector<double>& x) {
  std::vector<double> xc(x);
  for (double& v : xc) v = std::clamp(v, 0.0, 1.0);
  const std::size_t i = c.E->eval(c.sp->to_gains(c.sp->from_unit(xc)));
  if (i == Engine::npos) {
    c.o->force_stop();
    return nullptr;
  }
  return &c.E->records().head(i);
}

}  // namespace

StageReport nlopt_stage(Engine& E, const ParameterSpace& sp, const std::string& name, const std::string& alg,
                        std::vector<double> u, long budget, std::uint64_t seed, const RecordFn& f,
                        const RecordFn* constraint, double initial_step) {
  StageReport rep;
  rep.name = name;
  rep.algorithm = alg;
  rep.best_before = best_feasible(E);
  const std::size_t before = E.records().size();
  E.begin_stage(name, budget);
  const unsigned d = static_cast<unsigned>(u.size());
  if (d == 0 || budget <= 0) {
    rep.termination = d == 0 ? "skipped (no free parameter)" : "skipped (no budget)";
    rep.best_after = rep.best_before;
    return rep;
  }
  nlopt::srand(seed);
  nlopt::opt o(alg.c_str(), d);
  o.set_lower_bounds(std::vector<double>(d, 0.0));
  o.set_upper_bounds(std::vector<double>(d, 1.0));
  o.set_maxeval(static_cast<int>(std::min<long>(budget * 4 + 10, std::numeric_limits<int>::max())));  // the engine enforces `budget`
  o.set_xtol_rel(1e-6);
  o.set_ftol_rel(1e-9);
  if (initial_step > 0.0) o.set_initial_step(initial_step);
  NloptCtx ctx{&E, &sp, &f, constraint, &o};
  o.set_min_objective(
      [](const std::vector<double>& x, std::vector<double>&, void* data) -> double {
        NloptCtx& c = *static_cast<NloptCtx*>(data);
        const RecordHead* r = eval_unit(c, x);
        return r ? (*c.f)(*r) : 1e9;
      },
      &ctx);
  if (constraint)
    o.add_inequality_constraint(
        [](const std::vector<double>& x, std::vector<double>&, void* data) -> double {
          NloptCtx& c = *static_cast<NloptCtx*>(data);
          const RecordHead* r = eval_unit(c, x);
          return r ? (*c.g)(*r) : 0.0;
        },
        &ctx, 1e-9);
  double fval = 0.0;
  try {
    rep.termination = result_name(o.optimize(u, fval));
  } catch (const nlopt::forced_stop&) {
    rep.termination = E.interrupted() ? "forced_stop (interrupted)"
                      : E.time_limited() ? "forced_stop (time limit)"
                                         : "forced_stop (evaluation budget)";
  } catch (const nlopt::roundoff_limited&) {
    rep.termination = "roundoff_limited";
  } catch (const std::exception& e) {
    rep.termination = std::string("failure: ") + e.what();
  }
  rep.evaluations = static_cast<long>(E.records().size() - before);
  rep.best_after = best_feasible(E);
  return rep;
}

namespace {
/// Ceres least-squares stage on the evaluator's residuals (tracking and torque
/// increments over the settled window), bounded to the unit cube, with a hinge
/// residual per hard bound (max_track, max_torque): sqrt(penalty) times the
/// relative excess, zero inside the bound, so that the least-squares optimum
/// respects them as the scalar objective's penalty does.
class LsFunctor {
 public:
  LsFunctor(Engine& E, const ParameterSpace& sp, double st, double si, std::size_t nt, std::size_t ni)
      : E_(E), sp_(sp), st_(st), si_(si), nt_(nt), ni_(ni) {}
  std::size_t residuals() const { return nt_ + ni_ + (E_.spec().max_track ? 1 : 0) + (E_.spec().max_torque ? 1 : 0); }
  bool operator()(double const* const* params, double* res) const {  // NOLINT: Ceres' interface
    std::vector<double> u(params[0], params[0] + sp_.dimension());
    for (double& v : u) v = std::clamp(v, 0.0, 1.0);
    Residuals r;
    const std::size_t i = E_.eval_residuals(sp_.to_gains(sp_.from_unit(u)), r);
    if (i == Engine::npos) refused_ = true;
    if (i == Engine::npos || !E_.records().head(i).ok || r.tracking.size() != nt_ || r.torque_increments.size() != ni_) return false;
    for (std::size_t k = 0; k < nt_; ++k) res[k] = st_ * r.tracking[k];
    for (std::size_t k = 0; k < ni_; ++k) res[nt_ + k] = si_ * r.torque_increments[k];
    const ObjectiveSpec& spec = E_.spec();
    const RecordHead& h = E_.records().head(i);
    const double w = std::sqrt(spec.penalty);
    std::size_t k = nt_ + ni_;
    if (spec.max_track) {
      const double n = static_cast<double>(sp_.joints());
      res[k++] = w * std::max(0.0, h.track_sum / n - *spec.max_track) / *spec.max_track;
    }
    if (spec.max_torque) res[k++] = w * std::max(0.0, h.tau_max - *spec.max_torque) / *spec.max_torque;
    return true;
  }

 public:
  bool refused() const { return refused_; }

 private:
  Engine& E_;
  const ParameterSpace& sp_;
  double st_, si_;
  std::size_t nt_, ni_;
  mutable bool refused_ = false;
};

}  // namespace

StageReport ceres_stage(Engine& E, const ParameterSpace& sp, const Gains& reference, std::vector<double> u, long budget) {
  StageReport rep;
  rep.name = "ceres";
  rep.algorithm = "ceres LM (central differences), bounded";
  rep.best_before = best_feasible(E);
  const std::size_t before = E.records().size();
  E.begin_stage("ceres", budget);
  const int d = static_cast<int>(u.size());
  if (d == 0 || budget <= 2 * d + 2) {
    rep.termination = d == 0 ? "skipped (no free parameter)" : "skipped (budget below one Jacobian)";
    rep.best_after = rep.best_before;
    return rep;
  }
  if (E.spec().require_verified) {
    rep.termination = "skipped (the verifier's verdict is a hard constraint that least squares cannot respect)";
    rep.best_after = rep.best_before;
    return rep;
  }
  // Normalise by the reference gains' residual norms, weighted as the objective.
  Residuals r0;
  const std::size_t i0 = E.eval_residuals(reference, r0);
  if (i0 == Engine::npos || !E.records().head(i0).ok) {
    rep.termination = "skipped (reference gains did not simulate)";
    rep.best_after = rep.best_before;
    return rep;
  }
  auto norm = [](const std::vector<double>& v) {
    double s = 0.0;
    for (double x : v) s += x * x;
    return std::sqrt(s);
  };
  const double nt = norm(r0.tracking), ni = norm(r0.torque_increments);
  const double wt = E.spec().kind == ObjectiveKind::weighted ? E.spec().w_track : 0.0;
  const double wc = E.spec().kind == ObjectiveKind::weighted ? E.spec().w_chatter : 1.0;
  const double st = nt > 0 ? std::sqrt(wt) / nt : 0.0, si = ni > 0 ? std::sqrt(wc) / ni : 0.0;
  // Its residual sizes are fixed by the scenario (the settled set comes from the reference).
  ceres::NumericDiffOptions nd;
  nd.relative_step_size = 1e-2;
  auto* functor = new LsFunctor(E, sp, st, si, r0.tracking.size(), r0.torque_increments.size());
  auto* cf = new ceres::DynamicNumericDiffCostFunction<LsFunctor, ceres::CENTRAL>(functor, ceres::TAKE_OWNERSHIP, nd);
  cf->AddParameterBlock(d);
  cf->SetNumResiduals(static_cast<int>(functor->residuals()));
  ceres::Problem problem;
  problem.AddResidualBlock(cf, nullptr, u.data());
  for (int k = 0; k < d; ++k) {
    problem.SetParameterLowerBound(u.data(), k, 0.0);
    problem.SetParameterUpperBound(u.data(), k, 1.0);
  }
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.num_threads = 1;  // the engine is serial here; results do not depend on threads
  so.logging_type = ceres::SILENT;
  so.minimizer_progress_to_stdout = false;
  so.max_num_iterations = 50;
  so.function_tolerance = 1e-8;
  ceres::Solver::Summary sum;
  ceres::Solve(so, &problem, &sum);
  // Refused evaluations look like failed steps to Ceres, which then reports
  // CONVERGENCE of a shrunken trust region: say what really stopped it.
  const std::string ceres_said = std::string(ceres::TerminationTypeToString(sum.termination_type)) + ": " + sum.message;
  rep.termination = functor->refused() ? std::string(E.interrupted() ? "stopped (interrupted)"
                                                     : E.time_limited() ? "stopped (time limit)"
                                                                        : "stopped (evaluation budget exhausted)") +
                                             " after " + std::to_string(sum.iterations.size()) + " iterations; Ceres then said " + ceres_said
                                       : ceres_said;
  rep.evaluations = static_cast<long>(E.records().size() - before);
  rep.best_after = best_feasible(E);
  return rep;
}

namespace {
std::vector<double> logspace(double a, double b, int n) {
  std::vector<double> v(n);
  for (int i = 0; i < n; ++i)
    v[i] = n == 1 ? a : std::pow(10.0, std::log10(a) + (std::log10(b) - std::log10(a)) * i / (n - 1));
  if (n >= 1) v.front() = a;  // the exact bounds (pow's round-off could put an end outside the space)
  if (n >= 2) v.back() = b;
  return v;
}

/// (track, chatter) of every record, NaN for those the front may not hold
/// (outside the search space, failed, or against a hard constraint).
std::vector<Point2> front_points(const Engine& E) {
  std::vector<Point2> pts;
  pts.reserve(E.records().size());
  for (std::size_t i = 0; i < E.records().size(); ++i) {
    const RecordHead& r = E.records().head(i);
    pts.push_back(E.in_space(i) && front_eligible(E.spec(), r) ? Point2{r.track, r.chatter} : Point2{kNaN, kNaN});
  }
  return pts;
}

double rel(double a, double b) { return b != 0.0 ? a / b - 1.0 : kNaN; }
double vmax(const std::vector<double>& v) { return v.empty() ? kNaN : *std::max_element(v.begin(), v.end()); }

SensitivityRow move_row(const EvalRecord& base, const EvalRecord& moved, const std::string& p, double f, double value,
                        std::size_t idx) {
  SensitivityRow s;
  s.parameter = p;
  s.factor = f;
  s.value = value;
  s.record = idx;
  s.d_track = rel(moved.track, base.track);
  s.d_chatter = rel(moved.chatter, base.chatter);
  s.d_tau_max = rel(vmax(moved.metrics.tau_max), vmax(base.metrics.tau_max));
  s.d_f_max = rel(vmax(moved.metrics.f_max), vmax(base.metrics.f_max));
  return s;
}

/// The named parameter of the gain table (an unknown name is a programming error here:
/// the names come from the parameter space).
GainParameter parameter_named(const std::string& p, const Gains& g) {
  const std::optional<GainParameter> gp = gain_parameter(p, static_cast<int>(g.mb.size()));
  if (!gp) throw std::logic_error("tuner: " + p + ": not a gain of " + std::to_string(g.mb.size()) + " joints");
  return *gp;
}
/// g with the named parameter set to v (mb: every joint; mb1, mb2, ...: one).
Gains with_value(Gains g, const std::string& p, double v) {
  parameter_named(p, g).set(g, v);
  return g;
}
/// The named parameter of g (mb: the largest joint's).
double value_of(const Gains& g, const std::string& p) { return parameter_named(p, g).get(g); }

/// g with the named parameter scaled by f (mb: every joint's).
Gains scaled(Gains g, const std::string& p, double f, double* value) {
  if (p == "mb") {
    for (double& m : g.mb) m *= f;
    *value = g.mb.empty() ? kNaN : g.mb[0];
    return g;
  }
  *value = value_of(g, p) * f;
  return with_value(g, p, *value);
}

/// How many times the front may move under the sensitivity probes before the
/// tuner stops probing (the rows then say they are at an earlier point).
constexpr int kSensitivityRounds = 8;
/// A recommendation that moved by less than this (relative, in both terms)
/// from the last probed one ends the probing.
constexpr double kSensitivitySame = 1e-3;
/// A front point this close (relative, in both terms) to a point still counts
/// it as "on the front within" the gap.
constexpr double kOnFrontTolerance = 0.01;

/// +/-10 % of each free parameter at record `at`, clamped to the bounds
/// (a move that the bound cancels is left out: the parameter is at its bound).
std::vector<SensitivityRow> sensitivity(Engine& E, const ParameterSpace& sp, std::size_t at) {
  const Gains rec = E.records()[at].gains;
  struct Move {
    std::string p;
    double f, requested, value;
  };
  std::vector<Move> moves;
  std::vector<Gains> gs;
  for (const std::string& p : sp.free_names()) {
    const ParameterSpec& ps = sp.spec(p);
    const double v0 = value_of(rec, p);
    for (double f : {0.9, 1.1}) {
      const double want = v0 * f, v = std::clamp(want, ps.lower, ps.upper);
      if (v == v0) continue;  // at the bound: nothing to move
      moves.push_back({p, f, want, v});
      gs.push_back(with_value(rec, p, v));
    }
  }
  E.begin_stage("sensitivity", -1);
  const std::vector<std::size_t> idx = E.eval_batch(gs);
  const EvalRecord base = E.records()[at];
  std::vector<SensitivityRow> rows;
  for (std::size_t k = 0; k < moves.size(); ++k) {
    if (idx[k] == Engine::npos) continue;
    SensitivityRow r = move_row(base, E.records()[idx[k]], moves[k].p, moves[k].f, moves[k].value, idx[k]);
    r.requested = moves[k].requested;
    r.clamped = moves[k].requested != moves[k].value;
    rows.push_back(r);
  }
  return rows;
}

/// The front, best, knee and recommendation of the records so far (in-space
/// records only), and where the reference gains lie against them.
void decide(const Engine& E, const TunerOptions& opt, TuningRun& run) {
  const ParameterSpace& sp = opt.space;
  const std::vector<Point2> pts = front_points(E);
  run.front = pareto_front(pts);
  run.best = best_index(E);
  run.any_feasible = run.best != Engine::npos && E.records().head(run.best).feasible;
  // The knee and distances in log10 coordinates (the terms are ratios that span
  // decades), unless some front coordinate is not positive.
  bool positive = true;
  for (std::size_t i : run.front) positive = positive && pts[i].track > 0.0 && pts[i].chatter > 0.0;
  auto to_log = [positive](Point2 p) {
    return positive && p.track > 0.0 && p.chatter > 0.0 ? Point2{std::log10(p.track), std::log10(p.chatter)}
           : positive ? Point2{kNaN, kNaN} : p;
  };
  std::vector<Point2> kpts;
  for (const Point2& p : pts) kpts.push_back(to_log(p));
  run.knee_space = positive ? "log10" : "linear";
  run.knee = run.front.empty() ? Engine::npos : knee(kpts, run.front);
  if (opt.user_weights || run.front.empty()) {
    run.recommended = run.best;
    run.recommendation_rule = "best objective";
  } else {
    run.recommended = run.knee;
    run.recommendation_rule = "knee";
  }
  run.at_bound.clear();
  if (run.recommended != Engine::npos) {
    const Gains g = E.records()[run.recommended].gains;
    const std::vector<std::string> names = sp.free_names();
    const std::vector<double> x = sp.from_gains(g);
    for (std::size_t k = 0; k < names.size(); ++k) {
      const ParameterSpec& ps = sp.spec(names[k]);
      if (x[k] <= ps.lower) run.at_bound.push_back(names[k] + "=lower");
      else if (x[k] >= ps.upper) run.at_bound.push_back(names[k] + "=upper");
    }
  }
  const RecordHead& ref = E.records().head(run.reference);
  run.reference_on_front = std::find(run.front.begin(), run.front.end(), run.reference) != run.front.end();
  run.same_track = run.same_chatter = Engine::npos;
  run.reference_front_gap = kNaN;
  run.reference_within_front_tolerance = false;
  for (std::size_t i : run.front) {
    const RecordHead& r = E.records().head(i);
    if (r.track <= ref.track && (run.same_track == Engine::npos || r.chatter < E.records().head(run.same_track).chatter)) run.same_track = i;
    if (r.chatter <= ref.chatter && (run.same_chatter == Engine::npos || r.track < E.records().head(run.same_chatter).track)) run.same_chatter = i;
    // The front's gap to the reference: min over front points of the larger of
    // the two ratios, minus 1 (< 0: some front point is better in both terms by that much).
    if (ref.ok && ref.track > 0.0 && ref.chatter > 0.0) {
      const double g = std::max(r.track / ref.track, r.chatter / ref.chatter) - 1.0;
      if (!(g >= run.reference_front_gap)) run.reference_front_gap = g;
    }
  }
  run.reference_within_front_tolerance =
      run.reference_on_front || (std::isfinite(run.reference_front_gap) && run.reference_front_gap >= -kOnFrontTolerance);
  run.on_front_tolerance = kOnFrontTolerance;
  run.reference_to_knee = kNaN;
  run.reference_knee_d_track = run.reference_knee_d_chatter = kNaN;
  if (run.knee != Engine::npos && std::isfinite(ref.track) && std::isfinite(ref.chatter)) {
    run.reference_to_knee = scaled_distance(kpts, run.front, to_log({ref.track, ref.chatter}), kpts[run.knee]);
    const RecordHead& k = E.records().head(run.knee);
    run.reference_knee_d_track = rel(k.track, ref.track);
    run.reference_knee_d_chatter = rel(k.chatter, ref.chatter);
  }
}

}  // namespace

TuningRun run_tuning(const Evaluator& evaluator, TunerOptions opt) {
  const EvalFn fn = evaluator_function(evaluator, opt);
  return run_tuning(fn, std::move(opt));
}

namespace {

// The phases of run_tuning, in their order.

/// The reference (paper) gains: the normalisers of the objective. The
/// reference moved into the space (itself, when it is inside) is evaluated
/// too: an in-space record whatever the budget.
void reference_phase(Engine& E, const TunerOptions& opt, TuningRun& run) {
  E.begin_stage("reference", -1);
  run.reference = E.eval(opt.reference_gains);
  E.check();
  if (run.reference == Engine::npos) throw InputError("tuner: stopped before the reference gains were evaluated");
  E.begin_stage("reference_in_space", -1);
  E.eval(opt.space.project(opt.reference_gains));
  E.check();
  ObjectiveSpec s = E.spec();
  const EvalRecord r = E.records()[run.reference];
  const double ts = r.ok() ? track_sum(r.metrics) : kNaN, cs = r.ok() ? chatter_sum(r.metrics, s.chatter) : kNaN;
  s.ref_track = std::isfinite(ts) && ts > 0 ? ts : 1.0;
  s.ref_chatter = std::isfinite(cs) && cs > 0 ? cs : 1.0;
  E.set_spec(s);
}

/// Trade-off studies over (gamma, epsilon), inside the search space: the
/// other gains at the reference's values moved into the space (fixed values
/// held, bounds clipped); a fixed gamma or epsilon is one value, not a range.
void studies_phase(Engine& E, const TunerOptions& opt, TuningRun& run) {
  const ParameterSpace& sp = opt.space;
  const Gains base = sp.project(opt.reference_gains);
  const ParameterSpec &G = sp.spec("gamma"), &Ep = sp.spec("epsilon");
  const std::vector<double> gammas = G.fixed ? std::vector<double>{G.value} : logspace(G.lower, G.upper, opt.grid_n);
  const std::vector<double> epsilons = Ep.fixed ? std::vector<double>{Ep.value} : logspace(Ep.lower, Ep.upper, opt.grid_n);
  auto at = [&](double g, double e) {
    Gains x = base;
    x.gamma = g;
    x.epsilon = e;
    return x;
  };
  std::vector<Gains> grid;
  for (double g : gammas)
    for (double e : epsilons) grid.push_back(at(g, e));
  E.begin_stage("grid", -1);
  run.grid = E.eval_batch(grid);
  // The sweeps: along a free parameter only, at the requested values of the
  // other clipped into its bounds (or at its fixed value), each value once.
  auto curve_values = [](const ParameterSpec& p, const std::vector<double>& wanted) {
    std::vector<double> v;
    for (double w : p.fixed ? std::vector<double>{p.value} : wanted) {
      const double c = p.fixed ? w : std::clamp(w, p.lower, p.upper);
      if (std::find(v.begin(), v.end(), c) == v.end()) v.push_back(c);
    }
    return v;
  };
  std::vector<Gains> sg, se;
  if (!G.fixed) run.sweep_epsilons = curve_values(Ep, opt.sweep_epsilons);
  if (!Ep.fixed) run.sweep_gammas = curve_values(G, opt.sweep_gammas);
  for (double e : run.sweep_epsilons)
    for (double g : logspace(G.lower, G.upper, opt.sweep_n)) sg.push_back(at(g, e));
  for (double g : run.sweep_gammas)
    for (double e : logspace(Ep.lower, Ep.upper, opt.sweep_n)) se.push_back(at(g, e));
  E.begin_stage("sweep_gamma", -1);
  run.sweep_gamma = E.eval_batch(sg);
  E.begin_stage("sweep_epsilon", -1);
  run.sweep_epsilon = E.eval_batch(se);
  E.check();
}

/// The search's budget B = max_evals in shares of its stages.
/// Without the MOEA: global 40 %, local 20 %, Ceres 10-20 %, the epsilon-constraint runs the rest (at least 20 %).
/// With it: global 15 %, local 10 %, Ceres 5-10 %, the epsilon-constraint runs 15-20 %, the MOEA the rest (at least 50 %).
/// Ceres gets at least a few central-difference Jacobians (2d + 1 evaluations each).
struct StageBudgets {
  long global = 0, local = 0, ceres = 0, moea = 0;
};

StageBudgets stage_budgets(const TunerOptions& opt) {
  const long B = opt.max_evals;
  const long d = static_cast<long>(opt.space.dimension());
  const bool moea = opt.moea_algorithm != "none";
  StageBudgets b;
  b.global = moea ? B * 3 / 20 : B * 2 / 5, b.local = moea ? B / 10 : B / 5;
  b.ceres = B <= 0 ? 0 : moea ? std::min(B / 10, std::max(B / 20, 6 * (2 * d + 1))) : std::min(B / 5, std::max(B / 10, 6 * (2 * d + 1)));
  b.moea = moea ? B / 2 : 0;
  return b;
}

const RecordFn kObjective = [](const RecordHead& r) { return r.objective; };

std::vector<double> unit_of(const ParameterSpace& sp, const Gains& g) { return sp.to_unit(sp.from_gains(g)); }

/// The starts of the multi-start local search: the best distinct in-space
/// points (at least 0.05 apart in the unit cube), at most opt.local_starts.
std::vector<std::vector<double>> local_starts(const Engine& E, const TunerOptions& opt) {
  std::vector<std::size_t> order(E.records().size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    const RecordHead &x = E.records().head(a), &y = E.records().head(b);
    if (x.feasible != y.feasible) return x.feasible;
    return x.objective < y.objective;
  });
  std::vector<std::vector<double>> starts;
  for (std::size_t i : order) {
    if (static_cast<int>(starts.size()) >= std::max(1, opt.local_starts)) break;
    if (!E.in_space(i)) continue;
    const std::vector<double> u = unit_of(opt.space, E.records()[i].gains);
    bool far = true;
    for (const auto& v : starts) {
      double d2 = 0.0;
      for (std::size_t k = 0; k < u.size(); ++k) d2 += (u[k] - v[k]) * (u[k] - v[k]);
      far = far && std::sqrt(d2) > 0.05;
    }
    if (far) starts.push_back(u);
  }
  return starts;
}

/// Multi-start local search: one private engine per start, in parallel. Each
/// continues from a snapshot of the records; their finds are merged in start
/// order, so the result does not depend on the number of threads.
void local_phase(Engine& E, const EvalFn& evaluate, const TunerOptions& opt, long budget, TuningRun& run) {
  const std::vector<std::vector<double>> starts = local_starts(E, opt);
  const long per = starts.empty() ? 0 : budget / static_cast<long>(starts.size());
  TunerOptions sub = opt;
  sub.progress = nullptr;  // the private engines are quiet; the main one reports after the merge
  std::vector<std::unique_ptr<Engine>> engines;
  std::vector<StageReport> reps(starts.size());
  for (std::size_t k = 0; k < starts.size(); ++k) {
    engines.push_back(std::make_unique<Engine>(evaluate, sub));
    engines.back()->set_spec(E.spec());
    engines.back()->seed_cache(E);
  }
  std::atomic<std::size_t> next{0};
  auto worker = [&] {
    for (std::size_t k; (k = next.fetch_add(1)) < starts.size();)
      reps[k] = nlopt_stage(*engines[k], opt.space, "local", opt.local_algorithm, starts[k], per, opt.seed + 1, kObjective, nullptr, 0.05);
  };
  const int hw = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const int nt = std::max(1, std::min<int>(opt.threads > 0 ? opt.threads : hw, static_cast<int>(starts.size())));
  E.note_threads(nt, run_workers(nt, worker));
  for (const auto& e : engines) e->check();
  for (std::size_t k = 0; k < starts.size(); ++k) {
    StageReport rep = reps[k];
    rep.name = "local";
    rep.algorithm += " (start " + std::to_string(k + 1) + " of " + std::to_string(starts.size()) + ")";
    rep.best_before = best_feasible(E);
    E.begin_stage("local", -1);
    long added = 0;
    for (std::size_t i = 0; i < engines[k]->records().size(); ++i)
      if (!engines[k]->records().head(i).seeded) {
        const std::size_t before = E.records().size();
        E.adopt(engines[k]->records()[i], engines[k]->simulated(i));
        added += static_cast<long>(E.records().size() - before);
      }
    rep.evaluations = added;
    rep.best_after = best_feasible(E);
    run.stages.push_back(rep);
  }
  E.check();
}

long spent_evaluations(const TuningRun& run) {
  return std::accumulate(run.stages.begin(), run.stages.end(), 0L, [](long a, const StageReport& s) { return a + s.evaluations; });
}

/// epsilon-constraint: minimise chatter subject to mean settled RMS error <= b, for
/// bounds spread over the current front's tracking range (log-spaced: the range spans decades).
void epsilon_constraint_phase(Engine& E, const TunerOptions& opt, long moea_budget, TuningRun& run) {
  const long left = std::max(0L, opt.max_evals - spent_evaluations(run) - moea_budget);
  const std::vector<std::size_t> fr = pareto_front(front_points(E));
  const int runs = (fr.size() >= 2 && left > 0) ? opt.epsilon_constraint_runs : 0;
  const double n = static_cast<double>(opt.reference_gains.mb.size());
  for (int k = 0; k < runs; ++k) {
    const double t0 = E.records().head(fr.front()).track, t1 = E.records().head(fr.back()).track;
    const double at = (k + 1.0) / (runs + 1.0);
    const double tb = t0 > 0.0 ? t0 * std::pow(t1 / t0, at) : t0 + (t1 - t0) * at;  // normalised track bound
    const double bound_rad = tb * E.spec().ref_track / n;                     // as mean settled RMS [rad]
    // Start from the front point with the largest track still inside the bound.
    std::size_t s = fr.front();
    for (std::size_t i : fr)
      if (E.records().head(i).track <= tb) s = i;
    // Points the front may not hold (over the torque bound, unverified when required) are penalised as failures.
    const RecordFn chatter = [spec = E.spec()](const RecordHead& r) { return front_eligible(spec, r) ? r.chatter : 1e6; };
    const RecordFn cons = [bound_rad, n](const RecordHead& r) { return r.ok ? r.track_sum / n - bound_rad : 1e3; };
    StageReport rep = nlopt_stage(E, opt.space, "epsilon_constraint", "LN_COBYLA", unit_of(opt.space, E.records()[s].gains), left / runs,
                                  opt.seed + 10 + k, chatter, &cons, 0.05);
    rep.algorithm += " (mean settled RMS error <= " + num(bound_rad) + " rad)";
    run.stages.push_back(rep);
    E.check();
  }
}

/// The front over the whole space, with the rest of the budget (what the stages before left unspent
/// included), seeded with the best records so far (the studies' grid and sweeps included).
void moea_phase(Engine& E, const TunerOptions& opt, TuningRun& run) {
  MoeaOptions mo;
  mo.algorithm = opt.moea_algorithm;
  mo.population = opt.moea_population;
  mo.budget = std::max(0L, opt.max_evals - spent_evaluations(run));
  mo.seed = opt.seed + 20;
  run.stages.push_back(moea_stage(E, opt.space, mo));
  E.check();
}

/// The paper point's moves (x0.5, x2 of gamma and epsilon): where the
/// scenario's own gains lie. Out of the space they stay off the front.
void paper_moves_phase(Engine& E, const TunerOptions& opt, TuningRun& run) {
  std::vector<std::pair<std::string, double>> pm{{"gamma", 0.5}, {"gamma", 2.0}, {"epsilon", 0.5}, {"epsilon", 2.0}};
  std::vector<Gains> gs;
  std::vector<double> vals;
  for (const auto& [p, f] : pm) {
    double v = 0.0;
    gs.push_back(scaled(opt.reference_gains, p, f, &v));
    vals.push_back(v);
  }
  E.begin_stage("paper_moves", -1);
  const std::vector<std::size_t> pidx = E.eval_batch(gs);
  const EvalRecord at_ref = E.records()[run.reference];
  for (std::size_t k = 0; k < pm.size(); ++k)
    if (pidx[k] != Engine::npos)
      run.paper_moves.push_back(move_row(at_ref, E.records()[pidx[k]], pm[k].first, pm[k].second, vals[k], pidx[k]));
  E.check();
}

/// Front, knee and recommendation from every in-space record, after the last
/// stage; the sensitivity at the recommendation adds records that may move
/// them, so: decide, probe the recommendation's neighbours, decide again,
/// until the recommendation is a point already probed (a few rounds).
/// The probes walk along flat directions (a move of epsilon or eta that
/// changes both terms by 1e-6 can dominate the knee), so the loop also stops
/// when the recommendation moved by less than kSensitivitySame in both terms:
/// the rows are then at that neighbour, and say so.
void decide_phase(Engine& E, const TunerOptions& opt, TuningRun& run) {
  std::vector<std::size_t> probed;
  for (int round = 0;; ++round) {
    decide(E, opt, run);
    if (run.recommended == Engine::npos) break;
    if (std::find(probed.begin(), probed.end(), run.recommended) != probed.end()) break;
    if (!probed.empty()) {
      const RecordHead &now = E.records().head(run.recommended), &was = E.records().head(probed.back());
      if (std::abs(now.track / was.track - 1.0) < kSensitivitySame && std::abs(now.chatter / was.chatter - 1.0) < kSensitivitySame) break;
    }
    if (round == kSensitivityRounds || E.stopped()) break;
    probed.push_back(run.recommended);
    run.sensitivity = sensitivity(E, opt.space, run.recommended);
    run.sensitivity_record = run.recommended;
    run.sensitivity_rounds = round + 1;
    E.check();
  }
  run.sensitivity_at_recommendation = !probed.empty() && run.sensitivity_record == run.recommended;
  if (!probed.empty() && !run.sensitivity_at_recommendation) {
    const RecordHead &now = E.records().head(run.recommended), &was = E.records().head(run.sensitivity_record);
    run.notes.push_back("the sensitivity rows are at record " + std::to_string(run.sensitivity_record) +
                        ", the recommendation before its own probes moved the front (after " + std::to_string(run.sensitivity_rounds) +
                        " rounds); the recommendation differs from it by " + num(100.0 * (now.track / was.track - 1.0)) + " % in track and " +
                        num(100.0 * (now.chatter / was.chatter - 1.0)) + " % in chatter");
  }
  E.check();
}

/// The engine's records and counters into `run`.
void finish_run(Engine& E, TuningRun& run) {
  run.in_space.resize(E.records().size());
  for (std::size_t i = 0; i < E.records().size(); ++i) run.in_space[i] = E.in_space(i);
  run.threads_asked = E.threads_asked();
  run.threads_started = E.threads_started();
  run.interrupted = E.interrupted();
  run.time_limited = E.time_limited();
  run.simulations = E.simulations();
  run.reused = E.reused();
  run.wall_s = E.elapsed_s();
  run.records = E.take_records();
}

}  // namespace

TuningRun run_tuning(const EvalFn& evaluate, TunerOptions opt) {
  std::string why;
  if (!opt.IsValid(&why)) throw InputError(why);
  TuningRun run;
  run.sensors = opt.sensors;
  Engine E(evaluate, opt);
  const ParameterSpace& sp = opt.space;
  reference_phase(E, opt, run);
  if (opt.studies) studies_phase(E, opt, run);
  // Search: global -> local -> Ceres -> epsilon-constraint runs -> multi-objective (MOEA).
  const StageBudgets b = stage_budgets(opt);
  // The global stage searches the whole box: its start is the box's own start point.
  run.stages.push_back(nlopt_stage(E, sp, "global", opt.global_algorithm, sp.to_unit(sp.start()), b.global, opt.seed, kObjective));
  E.check();
  local_phase(E, evaluate, opt, b.local, run);
  if (opt.use_ceres) run.stages.push_back(ceres_stage(E, sp, opt.reference_gains, unit_of(sp, E.records()[best_index(E)].gains), b.ceres));
  E.check();
  epsilon_constraint_phase(E, opt, b.moea, run);
  if (opt.moea_algorithm != "none") moea_phase(E, opt, run);
  paper_moves_phase(E, opt, run);
  decide_phase(E, opt, run);
  finish_run(E, run);
  return run;
}

}  // namespace switchtune::tuning
