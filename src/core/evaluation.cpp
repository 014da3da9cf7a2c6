#include "switchtune/core/evaluation.hpp"

#include <cmath>
#include <limits>
#include <memory>
#include <mutex>
#include <vector>
#include <sstream>

namespace switchtune {

bool EvaluationOptions::IsValid(std::string* why) const {
  if (phases < 1 || phases > 64) {
    if (why) *why = "evaluation.phases: " + std::to_string(phases) + ": must be in [1, 64]";
    return false;
  }
  return true;
}

Evaluator::Evaluator(SystemModel system, SimulationOptions simulation, InitialState initial, MetricsOptions metrics)
    : sys_(std::move(system)), sim_(std::move(simulation)), init_(std::move(initial)), met_(metrics) {
  std::string why;
  if (!sim_.IsValid(&why)) throw InputError(why);
  if (!met_.IsValid(&why)) throw InputError(why);
}

SystemModel Evaluator::system_with(const Gains& gains, double phase_offset_s) const {
  // ControlLaw validates the gains and names the bad one ("controller.gamma: -1: must be > 0").
  ControlLaw law(gains.apply_to(sys_.law.parameters()), sys_.plant);
  const double off = sys_.reference.parameters().time_offset_s + phase_offset_s;
  return SystemModel{sys_.plant, sys_.guide, sys_.reference.with_time_offset(off), std::move(law), sys_.sensors};
}

namespace {

/// Streams one run into the metrics and, if asked, the residuals.
class EvaluationSink final : public SampleSink {
 public:
  EvaluationSink(MetricsAccumulator& acc, bool residuals) : acc_(acc), residuals_(residuals) {}
  void on_sample(const Sample& s) override {
    acc_.add_sample(s);
    if (!residuals_) return;
    const bool set = acc_.settled(s.t);
    if (set) {
      ++n_set_;
      for (int i = 0; i < s.e.size(); ++i) tracking_.push_back(s.e[i]);
    }
    if (set && prev_set_) {
      ++n_pairs_;
      for (int i = 0; i < s.tau.size(); ++i) increments_.push_back(s.tau[i] - prev_tau_[i]);
    }
    prev_set_ = set;
    prev_tau_ = s.tau;
  }
  void on_event(const Event& e) override { acc_.add_event(e); }
  void append_residuals(Residuals& r, int phases) const {
    const double wt = 1.0 / std::sqrt(std::max<double>(1.0, static_cast<double>(n_set_)) * phases);
    const double wi = 1.0 / std::sqrt(std::max<double>(1.0, static_cast<double>(n_pairs_)) * phases);
    for (double e : tracking_) r.tracking.push_back(e * wt);
    for (double d : increments_) r.torque_increments.push_back(d * wi);
  }

 private:
  MetricsAccumulator& acc_;
  bool residuals_;
  bool prev_set_ = false;
  Vec prev_tau_;
  std::size_t n_set_ = 0, n_pairs_ = 0;
  std::vector<double> tracking_, increments_;
};

}  // namespace

namespace {
/// Workspaces shared by every thread: an evaluation takes one and gives it
/// back, so threads that come and go (the tuner starts its workers per batch)
/// keep finding warm integrators and sampled references. At most
/// kMaxIdle are kept. Results never depend on which workspace a run gets
/// (runs are bit-identical fresh or reused: tests).
class WorkspacePool {
 public:
  std::unique_ptr<SimulationWorkspace> take() {
    {
      std::lock_guard<std::mutex> lock(m_);
      if (!idle_.empty()) {
        std::unique_ptr<SimulationWorkspace> w = std::move(idle_.back());
        idle_.pop_back();
        return w;
      }
    }
    return std::make_unique<SimulationWorkspace>();
  }
  void give(std::unique_ptr<SimulationWorkspace> w) {
    std::lock_guard<std::mutex> lock(m_);
    if (idle_.size() < kMaxIdle) idle_.push_back(std::move(w));
  }

 private:
  static constexpr std::size_t kMaxIdle = 16;
  std::mutex m_;
  std::vector<std::unique_ptr<SimulationWorkspace>> idle_;
};
}  // namespace

Evaluation Evaluator::evaluate(const Gains& gains, const EvaluationOptions& options) const {
  static WorkspacePool pool;
  std::unique_ptr<SimulationWorkspace> ws = pool.take();
  Evaluation ev = evaluate(gains, options, *ws);
  pool.give(std::move(ws));
  return ev;
}

Evaluation Evaluator::evaluate(const Gains& gains, const EvaluationOptions& options, SimulationWorkspace& ws) const {
  std::string why;
  if (!options.IsValid(&why)) throw InputError(why);
  SimulationOptions sim = sim_;
  if (options.integrator) sim.integrator.kind = *options.integrator;
  const double ts = 1.0 / sim.control_rate_hz;
  Evaluation ev;
  std::vector<Metrics> per_phase;
  for (int j = 0; j < options.phases; ++j) {
    const double phase = ts * static_cast<double>(j) / static_cast<double>(options.phases);
    const SystemModel sys = system_with(gains, phase);
    std::vector<double> starts;
    for (const ReferenceEvent& re : sampled_reference_events(sys.reference, sim)) starts.push_back(re.t);
    MetricsAccumulator acc(sys.plant.dof(), sys.plant.task_dim(), gains.gamma, gains.epsilon, sim.control_rate_hz, met_, std::move(starts));
    EvaluationSink sink(acc, options.residuals);
    SimulationResult res = simulate(sys, sim, init_, ws, &sink, options.keep_trace && j == 0);
    ev.stats.steps += res.stats.steps;
    ev.stats.rhs_evals += res.stats.rhs_evals;
    ev.stats.guard_evals += res.stats.guard_evals;
    ev.stats.resets += res.stats.resets;
    ev.stats.wall_time_s += res.stats.wall_time_s;
    if (options.keep_trace && j == 0) ev.trace = std::move(res.trace);
    if (!res.ok()) {
      ev.status = res.status;
      std::ostringstream s;
      s << (options.phases > 1 ? "phase offset " + std::to_string(phase) + " s: " : std::string()) << res.message;
      ev.message = s.str();
      return ev;
    }
    per_phase.push_back(acc.finish());
    if (options.residuals) sink.append_residuals(ev.residuals, options.phases);
  }
  ev.metrics = combine_phases(per_phase);
  return ev;
}

}  // namespace switchtune
