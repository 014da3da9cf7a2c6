#pragma once
/// @file tuner.hpp
/// The tuner's search (SPEC section 7): an evaluation engine with a cache and
/// enforced budgets over the in-process Evaluator, NLopt global and local
/// stages, a Ceres least-squares stage, epsilon-constraint runs for the
/// Pareto front, trade-off sweeps and a gamma-epsilon grid, the knee, the
/// sensitivity at the recommendation and where the paper's gains lie.
/// No files here: the `tuner` program writes the results (src/apps/tuner.cpp).

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <exception>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "switchtune/core/evaluation.hpp"
#include "switchtune/tuning/parameter_space.hpp"
#include "switchtune/tuning/objective.hpp"
#include "switchtune/tuning/pareto.hpp"
#include "switchtune/tuning/record_store.hpp"

namespace switchtune::tuning {

/// Names accepted by --algorithm (global stage) and for the local stage.
const std::vector<std::string>& global_algorithms();
const std::vector<std::string>& local_algorithms();

struct Progress {
  std::string stage;
  long stage_done = 0, stage_budget = 0;  ///< distinct evaluations in this stage / its budget
  long total = 0;                         ///< distinct evaluations so far
  double best = 0.0;                      ///< best objective so far (feasible or not)
  double elapsed_s = 0.0;
};

struct TunerOptions {
  ParameterSpace space = ParameterSpace::standard(Gains{}, false);
  ObjectiveSpec objective;
  bool user_weights = false;       ///< weights or a bound were given: recommend the best objective, not the knee
  std::string global_algorithm = "GN_DIRECT_L";
  std::string local_algorithm = "LN_BOBYQA";
  long max_evals = 600;            ///< search budget (global + local + ceres + moea + epsilon-constraint), distinct evaluations
  double time_limit_s = 0.0;       ///< 0 = none; wall time for the whole run (studies included)
  std::uint64_t seed = 1;
  int threads = 0;                 ///< 0 = all cores; results do not depend on it
  int phases = 1;                  ///< reference phase offsets averaged per evaluation
  bool use_ceres = true;
  int local_starts = 3;            ///< local runs from the best distinct points, in parallel (a fixed number: results do not depend on threads)
  int epsilon_constraint_runs = 4;
  /// The multi-objective stage (pagmo2, tuning/moea.hpp): nsga2 | moead | nspso | none.
  std::string moea_algorithm = "nsga2";
  int moea_population = 32;        ///< its population (NSGA-II: a multiple of 4, >= 8)
  // Trade-off studies over (gamma, epsilon), other gains at the scenario's values.
  bool studies = true;
  int grid_n = 20;                 ///< grid_n x grid_n, log-spaced over the space's gamma and epsilon bounds
  int sweep_n = 15;
  std::vector<double> sweep_epsilons{0.003, 0.01, 0.03};  ///< sweep_gamma at these epsilons
  std::vector<double> sweep_gammas{3.0, 10.0, 30.0};      ///< sweep_epsilon at these gammas
  Gains reference_gains;           ///< the scenario's own (paper) gains: normalisers, studies, paper point
  std::string sensors = "ideal";   ///< label of the sensor setting (ideal / encoder)
  /// Records of an earlier run, reused instead of simulated (shared, not
  /// copied, by every copy of the options: the private engines' included).
  std::shared_ptr<const std::vector<EvalRecord>> resume;
  std::string record_dir;          ///< folder of the record file (RecordStore; "" = $TMPDIR, else /tmp)
  int task_axes = 2;               ///< task-space axes of the robot (the per-axis metrics' columns)
  const std::atomic<bool>* stop = nullptr;  ///< set (e.g. by SIGINT) to stop cleanly
  std::function<void(const Progress&)> progress;
  /// Verdict of a gain set on the nominal trajectory of an in-process (fast) trace,
  /// for require_verified: fills verdict and failed_checks. Set by the caller
  /// (it needs the verifier); null = no verdict.
  std::function<void(const Evaluation&, const Gains&, EvalRecord&)> verdict;
  bool IsValid(std::string* why) const;
};

struct StageReport {
  std::string name, algorithm, termination;
  long evaluations = 0;
  double best_before = 0.0, best_after = 0.0;  ///< best feasible objective before and after the stage (NaN if none)
};

/// How each metric changes when one tuned parameter moves by a factor.
struct SensitivityRow {
  std::string parameter;
  double factor = 1.0;       ///< e.g. 0.9, 1.1 (or 0.5, 2 for the paper point's moves)
  double value = 0.0;        ///< the moved parameter's value (clamped to its bounds)
  double requested = 0.0;    ///< the value the factor asked for (before the clamp)
  bool clamped = false;      ///< the bound cut the move short (value != requested)
  std::size_t record = 0;    ///< its evaluation
  double d_track = 0.0, d_chatter = 0.0, d_tau_max = 0.0, d_f_max = 0.0;  ///< relative changes [-]
};

struct TuningRun {
  std::string sensors;
  RecordStore records;                    ///< every distinct evaluation, in order (read back from the record file)
  std::size_t reference = 0;              ///< the scenario's own (paper) gains
  std::vector<std::size_t> grid, sweep_gamma, sweep_epsilon;  ///< record of each study point, in order
  std::vector<double> sweep_epsilons, sweep_gammas;  ///< the curves' values, inside the space (empty: no sweep along a fixed parameter)
  /// Whether each record's gains lie in the search space (bounds and --fix):
  /// the front, knee, best and recommendation come from these only.
  std::vector<char> in_space;
  std::vector<std::size_t> front;         ///< Pareto front (feasible in-space records, after the last stage), by increasing track
  std::size_t knee = static_cast<std::size_t>(-1);  ///< npos if the front is empty
  std::string knee_space;                 ///< "log10" (knee and distances on log10 of the terms) or "linear"
  std::size_t best = 0;                   ///< lowest objective among feasible records (or among all if none)
  std::size_t recommended = 0;
  std::string recommendation_rule;        ///< "knee" or "best objective"
  bool any_feasible = false;
  std::vector<StageReport> stages;
  std::vector<SensitivityRow> sensitivity;   ///< at the recommendation, +/-10 %, clamped to the bounds
  int sensitivity_rounds = 0;                ///< how often the probes moved the recommendation (each a new probe)
  bool sensitivity_at_recommendation = false;  ///< the rows are at the final recommendation
  std::size_t sensitivity_record = static_cast<std::size_t>(-1);  ///< the record the rows are at
  std::vector<std::string> at_bound;         ///< free parameters of the recommendation at a bound: "kd=upper"
  std::vector<std::string> notes;
  std::vector<SensitivityRow> paper_moves;   ///< at the reference gains: gamma and epsilon x0.5 and x2
  bool reference_on_front = false;
  /// Front points that do at least as well as the reference gains in one term
  /// and best in the other: at the paper's tracking, the least chatter; at its
  /// chatter, the best tracking (npos if none).
  std::size_t same_track = static_cast<std::size_t>(-1), same_chatter = static_cast<std::size_t>(-1);
  double reference_to_knee = 0.0;         ///< distance in the knee's scaled coordinates (pareto.hpp: each axis over max(range, 1))
  double reference_knee_d_track = 0.0, reference_knee_d_chatter = 0.0;  ///< knee / reference - 1 in each term
  /// min over front points of max(track / track_ref, chatter / chatter_ref) - 1:
  /// < 0 when a front point beats the reference in both terms by that share.
  double reference_front_gap = 0.0;
  double on_front_tolerance = 0.0;        ///< gap >= -tolerance counts as "on the front within |gap|"
  bool reference_within_front_tolerance = false;
  bool interrupted = false, time_limited = false;
  /// Where a parallel part could start fewer threads than it asked for (a
  /// process thread limit): the worst case; 0 started = no shortfall. The
  /// results do not depend on it.
  int threads_asked = 0, threads_started = 0;
  long simulations = 0, reused = 0;       ///< evaluations simulated / taken from the resumed file
  double wall_s = 0.0;
};

/// What the engine evaluates: fills `r`'s status, reason, metrics, event-to-
/// sample distance (and verdict, if it computes one) for gain set `g`, and the
/// least-squares residuals if `residuals` is not null. Must be thread-safe and
/// deterministic. `evaluator_function` makes one from an Evaluator; tests use
/// synthetic ones with known optima.
using EvalFn = std::function<void(const Gains& g, EvalRecord& r, Residuals* residuals)>;
/// The fast-integrator evaluation of the tuner (phases, and the verdict hook
/// of `options` when a verdict is required).
EvalFn evaluator_function(const Evaluator& evaluator, const TunerOptions& options);

/// The whole search on one sensor setting. @throws InputError for invalid options.
TuningRun run_tuning(const Evaluator& evaluator, TunerOptions options);
TuningRun run_tuning(const EvalFn& evaluate, TunerOptions options);

/// The evaluation engine: a cache keyed on the exact gains, enforced budgets,
/// parallel batches whose results do not depend on the number of threads.
class Engine {
 public:
  Engine(EvalFn fn, const TunerOptions& opt);
  static constexpr std::size_t npos = static_cast<std::size_t>(-1);
  /// Start a stage with this many new evaluations allowed (< 0: unlimited).
  void begin_stage(const std::string& name, long budget);
  /// Index of the record of `g` (cached, resumed or simulated now); npos if
  /// the stage budget, the time limit or a stop request forbids a new one.
  std::size_t eval(const Gains& g);
  /// The record of `g` and its least-squares residuals (always simulated;
  /// counts against the stage budget); npos if not allowed.
  std::size_t eval_residuals(const Gains& g, Residuals& out);
  /// Make the records of `other` cache hits without adding them (for a private
  /// engine that continues from a snapshot of another one). Looks them up in
  /// `other`'s cache and store, copies nothing: `other` must not change while
  /// this engine evaluates (several private engines may share it). Its
  /// resumed records are looked up there too.
  void seed_cache(const Engine& other);
  /// Take over a record found by a private engine (if its gains are new here);
  /// `simulated` says whether it cost a simulation. @returns its index here.
  std::size_t adopt(const EvalRecord& r, bool simulated);
  /// Several gain sets, simulated in parallel; same order as `gs`.
  std::vector<std::size_t> eval_batch(const std::vector<Gains>& gs);
  bool stopped() const;                    ///< stop request, time limit or a record-file failure
  /// Rethrows the RecordFileError that made the engine refuse (a full disk):
  /// the stages never see it, the caller checks after each stage.
  void check() const;
  long stage_done() const { return stage_done_; }
  const RecordStore& records() const { return records_; }
  /// The records, taken out (the engine is done).
  RecordStore take_records() { return std::move(records_); }
  const ObjectiveSpec& spec() const { return spec_; }
  void set_spec(const ObjectiveSpec& s);
  long simulations() const { return sims_; }
  /// Whether record i was simulated by this engine (not resumed, seeded or adopted from a resume).
  bool simulated(std::size_t i) const { return i < simulated_.size() && simulated_[i]; }
  /// Whether record i's gains lie in the search space (ParameterSpace::contains):
  /// only those may be on the front, the knee, the best or the recommendation.
  bool in_space(std::size_t i) const { return i < in_space_.size() && in_space_[i]; }
  long reused() const { return reused_; }
  bool time_limited() const { return time_limited_.load(); }
  /// A parallel part asked for `asked` threads and `started` could be started
  /// (run_workers): the smallest shortfall is kept for the report.
  void note_threads(int asked, int started) {
    if (started < asked && (threads_started_ == 0 || started < threads_started_)) threads_asked_ = asked, threads_started_ = started;
  }
  int threads_asked() const { return threads_asked_; }
  int threads_started() const { return threads_started_; }  ///< 0: every thread asked for started
  bool interrupted() const;
  double elapsed_s() const;

 private:
  EvalRecord simulate_one(const Gains& g, Residuals* residuals = nullptr) const;
  bool may_add();
  const EvalRecord* resumed_record(const std::vector<double>& key) const;  ///< of opt_.resume, this setting's; null if none
  std::size_t add(EvalRecord r, const std::vector<double>& key, bool simulated);
  void report() const;
  EvalFn fn_;
  const TunerOptions& opt_;
  ObjectiveSpec spec_;
  RecordStore records_;
  std::map<std::vector<double>, std::size_t> cache_;
  const Engine* seed_ = nullptr;  ///< the engine this one continues from (seed_cache)
  std::vector<bool> simulated_;
  std::vector<bool> in_space_;
  std::map<std::vector<double>, const EvalRecord*> resumed_;
  std::string stage_;
  long stage_budget_ = -1, stage_done_ = 0, sims_ = 0, reused_ = 0;
  double best_ = INFINITY;  ///< smallest objective of records_ (for progress)
  std::exception_ptr failure_;  ///< the record file failed: no further evaluation
  mutable std::atomic<bool> time_limited_{false};  ///< set by stopped(), which the batch workers call
  int threads_asked_ = 0, threads_started_ = 0;
  std::chrono::steady_clock::time_point t0_;
};

/// A function of an evaluation record (its head) that a stage minimises (or constrains, <= 0).
using RecordFn = std::function<double(const RecordHead&)>;
/// One NLopt run (algorithm by name) in the unit cube of the free parameters
/// from `u0`, with at most `budget` new evaluations; `constraint` (<= 0) for
/// algorithms that support it. NLopt's roundoff_limited and forced_stop are
/// terminations, not errors.
StageReport nlopt_stage(Engine& engine, const ParameterSpace& space, const std::string& name, const std::string& algorithm,
                        std::vector<double> u0, long budget, std::uint64_t seed, const RecordFn& f,
                        const RecordFn* constraint = nullptr, double initial_step = 0.0);
/// Ceres' bounded Levenberg-Marquardt on the least-squares residuals
/// (normalised by those of `reference`, weighted as the objective) from `u0`.
StageReport ceres_stage(Engine& engine, const ParameterSpace& space, const Gains& reference, std::vector<double> u0, long budget);

/// Whether the front may hold a record: simulated, finite terms, within the
/// torque bound, verified if the objective requires it (the tracking bound
/// does not count: the front shows what lies beyond it).
bool front_eligible(const ObjectiveSpec& spec, const RecordHead& r);
/// The lowest objective of the engine's feasible in-space records (NaN if none).
double best_feasible(const Engine& E);

/// The key of a gain set: gamma, epsilon, kd, eta, mb... (exact doubles).
std::vector<double> gains_key(const Gains& g);

}  // namespace switchtune::tuning
