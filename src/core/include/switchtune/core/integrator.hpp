#pragma once
/// @file integrator.hpp
/// The continuous flow between events: for the accurate mode ARKODE ERKStep,
/// adaptive, order 8 (Fehlberg 13-7-8), with rtol/atol (or, selectable, CVODE
/// Adams with fixed-point iteration, the accurate mode before issue 9); for the fast mode a native
/// fixed-step explicit Runge-Kutta stepper (src/core/rk_integrator.cpp: ARKODE's
/// default table of the order, Hermite dense output, guard crossings located
/// with Boost.Math's TOMS 748) or, as its yardstick, ARKODE ERKStep with the
/// same fixed step and SUNDIALS' root finding.

#include <memory>
#include <string>

#include "switchtune/core/dynamics.hpp"
#include "switchtune/core/guide.hpp"
#include "switchtune/core/robot_model.hpp"
#include "switchtune/core/types.hpp"

namespace switchtune {

/// What the flow needs to evaluate its right-hand side: the (const) robot and
/// face chain, and the current mode and held torque.
struct FlowContext {
  const RobotModel* robot = nullptr;
  const FaceChain* guide = nullptr;
  Mode mode;
  Vec tau;
  long rhs_evals = 0;
  long guard_evals = 0;
};

/// Who integrates the fast mode. Not a scenario field: the SUNDIALS ERK is the
/// yardstick the native stepper is tested and benchmarked against.
enum class FastBackend { native, sundials };

/// Who integrates the accurate mode (issue 9: ARKODE's adaptive order-8 ERK,
/// measured 2.4x faster than CVODE Adams and closer to a tight reference at the
/// same rtol, because CVODE restarts at order 1 at every control sample).
enum class AccurateBackend { arkode_erk8, cvode };

struct IntegratorOptions {
  IntegratorKind kind = IntegratorKind::accurate;
  AccurateBackend accurate_backend = AccurateBackend::arkode_erk8;  ///< accurate mode: ERK order 8 or CVODE
  double rtol = 1e-10;       ///< accurate mode: relative tolerance
  double atol = 1e-12;       ///< accurate mode: absolute tolerance
  double fast_step_s = 1e-3; ///< fast mode: fixed step [s] (shortened to land on sample instants and events)
  int fast_order = 3;        ///< fast mode: ERK order (2..8; SUNDIALS default table of that order; 3 = Bogacki-Shampine, 4 stages)
  FastBackend fast_backend = FastBackend::native;  ///< fast mode: native stepper or ARKODE ERKStep
};

enum class AdvanceStatus { reached, root, failure };

struct AdvanceResult {
  AdvanceStatus status = AdvanceStatus::reached;
  double t = 0.0;                     ///< time reached
  int roots[kGuardCount] = {0, 0};    ///< nonzero where a guard crossed
  int flag = 0;                       ///< SUNDIALS return flag on failure (the native stepper uses ARKODE's flag of the same meaning)
  std::string flag_name;              ///< SUNDIALS' name for it, and what happened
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
  virtual AdvanceResult reset(double t, const StateVec& y) = 0;
  /// Integrate until t_stop or the first guard crossing; y receives the state there.
  virtual AdvanceResult advance(double t_stop, StateVec& y) = 0;
  /// The right-hand side f = [dq; ddq] at the current state with the
  /// context's mode and tau, already computed by the caller (the sample step's
  /// constrained dynamics, the same function): an integrator may take it as
  /// its next step's first stage instead of evaluating it again. Valid until
  /// the next reset or advance. Default: ignored.
  virtual void known_derivative(const StateVec& /*f*/) {}
  /// Steps taken since construction (all runs).
  virtual long steps() = 0;
};

/// Creates the integrator of `opt.kind` for a state of size 2n. Never throws
/// for a SUNDIALS failure: see FlowIntegrator::setup_status().
/// The context must outlive the integrator.
std::unique_ptr<FlowIntegrator> make_integrator(const IntegratorOptions& opt, int n, FlowContext* ctx);

/// The native fixed-step explicit RK stepper (what make_integrator returns for
/// kind fast, backend native). Same semantics as the ARKODE ERKStep one: fixed
/// step fast_step_s, shortened to land exactly on t_stop; a guard crossing
/// from > 0 to <= 0 within a step is located on the step's cubic Hermite
/// interpolant to ~100 u (|t| + |h|) and the state there is that of an RK step
/// from the step's start to the root. Failures (bad options, a non-finite
/// right-hand side or state) are statuses with ARKODE's flag of the same meaning.
std::unique_ptr<FlowIntegrator> make_native_rk_integrator(const IntegratorOptions& opt, int n, FlowContext* ctx);

}  // namespace switchtune
