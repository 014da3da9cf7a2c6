#pragma once
/// @file simulator.hpp
/// The switched closed loop: digital controller with zero-order hold, sensor
/// model, constrained plant integrated by SUNDIALS between events, impacts at
/// constraint switches (SPEC sections 2-4).

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "switchtune/core/controller.hpp"
#include "switchtune/core/guide.hpp"
#include "switchtune/core/integrator.hpp"
#include "switchtune/core/reference.hpp"
#include "switchtune/core/robot_model.hpp"
#include "switchtune/core/sensors.hpp"
#include "switchtune/core/trace.hpp"

namespace switchtune {

/// Most control samples of one run, and the approximate memory a recorded
/// trace needs per sample (what the limit is derived from: 4e6 samples, about
/// 9 GB of trace, on a 24 GB machine).
inline constexpr long kMaxControlSamples = 4'000'000;
inline constexpr double kTraceBytesPerSample = 2200.0;

struct SimulationOptions {
  double control_rate_hz = 1000.0;  ///< controller sample rate [Hz], > 0
  double duration_s = 8.3333;       ///< simulated time [s], > 0
  IntegratorOptions integrator;
  int max_events_per_instant = 16;  ///< more switches than this within 1e-9 s is an "event storm"
  bool IsValid(std::string* why) const;
  /// Index of the last control sample: samples are k / control_rate_hz, k = 0..K.
  long last_sample() const;
};

struct InitialState {
  std::optional<Vec> q;  ///< default: qd(0)
  Vec dq;                ///< default: 0
  Mode mode;             ///< default: segment 0 (sigma = 1)
};

enum class SimulationStatus { ok, integrator_failure, nan_state, singular_configuration, event_storm };
std::string_view to_string(SimulationStatus s);

struct SimulationStats {
  long steps = 0;
  long rhs_evals = 0;
  long guard_evals = 0;
  long resets = 0;
  double wall_time_s = 0.0;
};

struct SimulationResult {
  SimulationStatus status = SimulationStatus::ok;
  std::string message;  ///< empty if ok; otherwise says what, when and where
  double t_fail = 0.0;
  int sundials_flag = 0;
  Trace trace;          ///< samples and events (empty if the run was not asked to record them)
  SimulationStats stats;
  bool ok() const { return status == SimulationStatus::ok; }
};

/// Everything a run needs. Immutable once built; `simulate` owns all state.
struct SystemModel {
  RobotModel plant;
  FaceChain guide;  ///< the constraint faces (a planar guide, spatial planes or free motion)
  Reference reference;
  ControlLaw law;
  SensorModel sensors;
};

/// Receives a run as it happens: every control sample (row k: the state at
/// t_k, tau_k, Bhat_k) and every event, in time order.
class SampleSink {
 public:
  virtual ~SampleSink() = default;
  virtual void on_sample(const Sample& s) = 0;
  virtual void on_event(const Event& e) = 0;
};

/// The joint reference at the sample instants of a run, packed: per sample
/// q, dq, ddq (n each), the task-space point (d) and the leg, 3n + d + 1 doubles
/// (72 bytes for 2 joints instead of JointReference's 240 with its
/// fixed-capacity vectors), so that the caches of two threads' workspaces
/// fit the processor's caches. at(k) gives back the JointReference bit for bit.
class SampledReference {
 public:
  SampledReference(int joints, int task_dim, std::size_t samples);
  void set(std::size_t k, const JointReference& r);
  JointReference at(std::size_t k) const;
  std::size_t size() const { return samples_; }
  int joints() const { return n_; }

 private:
  int n_, d_;
  std::size_t samples_, stride_;
  std::vector<double> data_;
};

/// Reusable memory of runs on one thread: the SUNDIALS integrators (context,
/// memory, vectors) and the flow context. Not thread-safe: one per thread.
class SimulationWorkspace {
 public:
  using IntegratorFactory = std::function<std::unique_ptr<FlowIntegrator>(const IntegratorOptions&, int, FlowContext*)>;
  SimulationWorkspace() = default;
  SimulationWorkspace(const SimulationWorkspace&) = delete;
  SimulationWorkspace& operator=(const SimulationWorkspace&) = delete;
  /// The integrator for these options and size, created on first use and then reused.
  FlowIntegrator& integrator(const IntegratorOptions& opt, int n);
  FlowContext& context() { return ctx_; }
  /// Replaces how integrators are made (tests inject failures through it).
  void set_integrator_factory(IntegratorFactory f);

  /// The joint reference at the sample instants k / rate_hz, k = 0..last_sample,
  /// computed once per path (Reference::same_joint_path), rate and length and
  /// then reused: a tuner's evaluations all follow one path, and the inverse
  /// kinematics is a fifth of a fast run. Entries are kept first in, first out
  /// within reference_cache_capacity() samples; a longer run gets nullptr (no cache).
  const SampledReference* sampled_reference(const Reference& ref, double rate_hz, long last_sample);
  /// Samples ((3n + 3) doubles each: 72 bytes for 2 joints) the reference
  /// cache holds at most: by default kReferenceCacheSamples (19 MB for 2
  /// joints), 0 turns the cache off.
  void set_reference_cache_capacity(long samples);
  long reference_cache_capacity() const { return ref_capacity_; }
  /// Samples the reference cache holds now.
  long reference_cache_size() const { return cached_samples_; }
  static constexpr long kReferenceCacheSamples = 1L << 18;

 private:
  struct CachedReference {
    Reference ref;
    double rate_hz;
    long last_sample;
    SampledReference joint;
  };
  std::vector<CachedReference> refs_;
  long cached_samples_ = 0;
  long ref_capacity_ = kReferenceCacheSamples;
  FlowContext ctx_;
  IntegratorFactory factory_;
  std::unique_ptr<FlowIntegrator> integ_;
  IntegratorOptions integ_opt_;
  int integ_n_ = -1;
};

/// The reference vertices a run of `opt` stops at, with times within
/// Reference::kSnap_s of a sample instant moved onto it. Depends on the
/// reference and the sample grid only, never on the gains.
std::vector<ReferenceEvent> sampled_reference_events(const Reference& ref, const SimulationOptions& opt);

/// Run the closed loop, recording the whole trace. Numerical failures are
/// reported in the result, never thrown.
/// @throws InputError if the options or the initial state are invalid.
SimulationResult simulate(const SystemModel& sys, const SimulationOptions& opt, const InitialState& init = {});

/// Run the closed loop with a reused workspace, streaming every sample and
/// event to `sink` (may be null); the trace is recorded only if `record_trace`.
/// @throws InputError if the options or the initial state are invalid.
SimulationResult simulate(const SystemModel& sys, const SimulationOptions& opt, const InitialState& init,
                          SimulationWorkspace& ws, SampleSink* sink, bool record_trace);

}  // namespace switchtune
