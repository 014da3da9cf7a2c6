#pragma once
/// @file integrator.hpp
/// SUNDIALS wrappers for the continuous flow between events: CVODE (Adams,
/// fixed-point iteration, tight tolerances) for the accurate mode, ARKODE
/// ERKStep with a fixed step for the fast mode. Both locate guard crossings
/// with SUNDIALS' root finding.

#include <memory>
#include <string>

#include "switchtune/arm.hpp"
#include "switchtune/dynamics.hpp"
#include "switchtune/guide.hpp"
#include "switchtune/types.hpp"

namespace switchtune {

/// What the flow needs to evaluate its right-hand side: the (const) plant and
/// guide, and the current mode and held torque.
struct FlowContext {
  const PlanarArm* arm = nullptr;
  const Guide* guide = nullptr;
  Mode mode;
  Vec tau;
  long rhs_evals = 0;
  long guard_evals = 0;
};

struct IntegratorOptions {
  IntegratorKind kind = IntegratorKind::accurate;
  double rtol = 1e-10;       ///< accurate mode: relative tolerance
  double atol = 1e-12;       ///< accurate mode: absolute tolerance
  double fast_step_s = 1e-3; ///< fast mode: fixed step [s] (shortened to land on sample instants and events)
  int fast_order = 3;        ///< fast mode: ERK order (2..8; SUNDIALS default table of that order; 3 = Bogacki-Shampine, 4 stages)
};

enum class AdvanceStatus { reached, root, failure };

struct AdvanceResult {
  AdvanceStatus status = AdvanceStatus::reached;
  double t = 0.0;                     ///< time reached
  int roots[kGuardCount] = {0, 0};    ///< nonzero where a guard crossed
  int flag = 0;                       ///< SUNDIALS return flag on failure
  std::string flag_name;              ///< SUNDIALS' name for it
};

/// The flow integrator. The state is y = [q; dq]. Numerical outcomes,
/// set-up failures included, are statuses: nothing here throws.
class FlowIntegrator {
 public:
  virtual ~FlowIntegrator() = default;
  /// Set-up outcome: status `failure` (with SUNDIALS' flag and message) if the
  /// integrator could not be created; then every call fails the same way.
  virtual AdvanceResult setup_status() const = 0;
  /// Restart the integration at (t, y) (after a torque update or an impact).
  virtual AdvanceResult reset(double t, const Vec& y) = 0;
  /// Integrate until t_stop or the first guard crossing; y receives the state there.
  virtual AdvanceResult advance(double t_stop, Vec& y) = 0;
  /// Steps taken since construction (all runs).
  virtual long steps() = 0;
};

/// Creates the integrator of `opt.kind` for a state of size 2n. Never throws
/// for a SUNDIALS failure: see FlowIntegrator::setup_status().
/// The context must outlive the integrator.
std::unique_ptr<FlowIntegrator> make_integrator(const IntegratorOptions& opt, int n, FlowContext* ctx);

}  // namespace switchtune
