#include "switchtune/core/integrator.hpp"
#include "nvector_kernels.hpp"

#include <cstdlib>
#include <arkode/arkode_erkstep.h>
#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunnonlinsol/sunnonlinsol_fixedpoint.h>

#include <cmath>

namespace switchtune {

int linear_combination_4(int nvec, sunrealtype* c, N_Vector* x, N_Vector z) {
  if (nvec <= 2 || NV_LENGTH_S(z) != 4) return N_VLinearCombination_Serial(nvec, c, x, z);
  for (int i = 1; i < nvec; ++i)
    if (x[i] == z) return N_VLinearCombination_Serial(nvec, c, x, z);
  // As N_VLinearCombination_Serial: z = c0 X0 (z += ... when X0 is z and c0 = 1),
  // then z += c_i X_i for i = 1, 2, ... in that order.
  double* zd = NV_DATA_S(z);
  const double* x0 = NV_DATA_S(x[0]);
  double a0, a1, a2, a3;
  if (x[0] == z && c[0] == 1.0) {
    a0 = zd[0], a1 = zd[1], a2 = zd[2], a3 = zd[3];
  } else {
    a0 = c[0] * x0[0], a1 = c[0] * x0[1], a2 = c[0] * x0[2], a3 = c[0] * x0[3];
  }
  for (int i = 1; i < nvec; ++i) {
    const double* xd = NV_DATA_S(x[i]);
    const double ci = c[i];
    a0 += ci * xd[0];
    a1 += ci * xd[1];
    a2 += ci * xd[2];
    a3 += ci * xd[3];
  }
  zd[0] = a0, zd[1] = a1, zd[2] = a2, zd[3] = a3;
  return 0;
}

bool use_small_vector_kernels(N_Vector v) {
  if (!v || NV_LENGTH_S(v) != 4) return false;
  v->ops->nvlinearcombination = linear_combination_4;
  return true;
}

namespace {
/// SUNDIALS' *GetReturnFlagName returns a malloc'd string the caller must free.
std::string take_flag_name(char* name) {
  std::string s = name ? name : "unknown flag";
  std::free(name);
  return s;
}
}  // namespace

namespace {

int rhs(sunrealtype /*t*/, N_Vector y, N_Vector ydot, void* user) {
  auto* ctx = static_cast<FlowContext*>(user);
  const int n = ctx->robot->dof();
  const double* yy = N_VGetArrayPointer(y);
  double* yd = N_VGetArrayPointer(ydot);
  ++ctx->rhs_evals;
  for (int i = 0; i < n; ++i) yd[i] = yy[n + i];
  const bool finite = constrained_acceleration(*ctx->robot, *ctx->guide, ctx->mode, yy, yy + n, ctx->tau.data(), yd + n);
  return finite ? 0 : 1;  // recoverable: lets SUNDIALS cut the step
}

int root_fn(sunrealtype /*t*/, N_Vector y, sunrealtype* gout, void* user) {
  auto* ctx = static_cast<FlowContext*>(user);
  const int n = ctx->robot->dof();
  const double* yy = N_VGetArrayPointer(y);
  const Vec q = Eigen::Map<const Eigen::VectorXd>(yy, n);
  const Vec dq = Eigen::Map<const Eigen::VectorXd>(yy + n, n);
  ++ctx->guard_evals;
  guards(*ctx->robot, *ctx->guide, ctx->mode, q, dq, ctx->tau, gout);
  return 0;
}

// SUNDIALS' messages go into the result (the last one is kept), not to stderr.
void record_message(int /*code*/, const char* module, const char* function, char* msg, void* data) {
  auto* last = static_cast<std::string*>(data);
  *last = std::string(module) + " " + function + ": " + msg;
}

// The common part of both SUNDIALS integrators; the subclasses supply the
// package-specific calls.
class SundialsBase : public FlowIntegrator {
 public:
  AdvanceResult setup_status() const final { return setup_; }
  AdvanceResult reset(double t, const StateVec& y) final {
    if (setup_.status == AdvanceStatus::failure) return setup_;
    load(y);
    count_steps(num_steps());
    AdvanceResult r;
    r.t = t;
    const int flag = reinit(t);
    if (flag < 0) {
      r.status = AdvanceStatus::failure;
      r.flag = flag;
      r.flag_name = "re-initialisation failed: " + flag_name(flag) + (last_message_.empty() ? "" : "; " + last_message_);
    }
    last_nst_ = num_steps();
    return r;
  }
  AdvanceResult advance(double t_stop, StateVec& y) final {
    if (setup_.status == AdvanceStatus::failure) return setup_;
    AdvanceResult r;
    sunrealtype t = 0;
    const int flag = evolve(t_stop, &t);
    count_steps(num_steps());
    r.t = t;
    store(y);
    if (flag >= 0 && flag != root_return() && t < t_stop - 1e-12 * std::max(1.0, std::abs(t_stop))) {
      // "Success" short of the stop time: the step size underflowed (t + h == t).
      r.status = AdvanceStatus::failure;
      r.flag = flag;
      r.flag_name = "no progress (step size underflow)" + (last_message_.empty() ? std::string() : "; " + last_message_);
    } else if (flag == root_return()) {
      r.status = AdvanceStatus::root;
      root_info(r.roots);
    } else if (flag < 0) {
      r.status = AdvanceStatus::failure;
      r.flag = flag;
      r.flag_name = flag_name(flag);
      if (!last_message_.empty()) r.flag_name += "; " + last_message_;
    }
    return r;
  }
  long steps() final { return steps_; }

 protected:
  SundialsBase(int n, FlowContext* ctx) : n_(n), ctx_(ctx) {
    if (!check(SUNContext_Create(nullptr, &sunctx_), "SUNContext_Create")) return;
    y_ = N_VNew_Serial(2 * n, sunctx_);
    if (!y_) {
      check(-1, "N_VNew_Serial");
      return;
    }
    N_VEnableFusedOps_Serial(y_, SUNTRUE);  // fused vector kernels: fewer calls per RK stage
    use_small_vector_kernels(y_);           // n = 2: the stage sums in registers (nvector_kernels.hpp)
    N_VConst(0.0, y_);
  }
  ~SundialsBase() override {
    if (y_) N_VDestroy(y_);
    if (sunctx_) SUNContext_Free(&sunctx_);
  }
  /// Records the first set-up failure (flag < 0); returns whether all is well so far.
  bool check(int flag, const char* what) {
    if (flag < 0 && setup_.status != AdvanceStatus::failure) {
      setup_.status = AdvanceStatus::failure;
      setup_.flag = flag;
      setup_.flag_name = std::string("SUNDIALS set-up failed in ") + what + " (flag " + std::to_string(flag) + ")" +
                         (last_message_.empty() ? "" : "; " + last_message_);
    }
    return setup_.status != AdvanceStatus::failure;
  }
  bool ok() const { return setup_.status != AdvanceStatus::failure; }
  virtual long num_steps() = 0;
  virtual int reinit(double t) = 0;                  ///< restart at (t, y_)
  virtual int evolve(double t_stop, sunrealtype* t) = 0;  ///< integrate into y_ up to t_stop or a root
  virtual void root_info(int* roots) = 0;
  virtual std::string flag_name(int flag) = 0;
  virtual int root_return() const = 0;

  void load(const StateVec& y) {
    double* p = N_VGetArrayPointer(y_);
    for (int i = 0; i < 2 * n_; ++i) p[i] = y[i];
  }
  void store(StateVec& y) const {
    const double* p = N_VGetArrayPointer(y_);
    y.resize(2 * n_);
    for (int i = 0; i < 2 * n_; ++i) y[i] = p[i];
  }
  void count_steps(long nst) {
    // Some SUNDIALS re-initialisations zero the counters, others keep them.
    steps_ += (nst >= last_nst_) ? nst - last_nst_ : nst;
    last_nst_ = nst;
  }
  int n_;
  FlowContext* ctx_;
  SUNContext sunctx_ = nullptr;
  N_Vector y_ = nullptr;
  long steps_ = 0, last_nst_ = 0;
  int dir_[kGuardCount] = {-1, -1};
  std::string last_message_;
  AdvanceResult setup_;
};

class CvodeIntegrator final : public SundialsBase {
 public:
  CvodeIntegrator(const IntegratorOptions& opt, int n, FlowContext* ctx) : SundialsBase(n, ctx) {
    if (!ok()) return;
    mem_ = CVodeCreate(CV_ADAMS, sunctx_);
    if (!mem_) {
      check(-1, "CVodeCreate");
      return;
    }
    check(CVodeSetErrHandlerFn(mem_, record_message, &last_message_), "CVodeSetErrHandlerFn");
    check(CVodeInit(mem_, rhs, 0.0, y_), "CVodeInit");
    check(CVodeSStolerances(mem_, opt.rtol, opt.atol), "CVodeSStolerances");
    check(CVodeSetUserData(mem_, ctx_), "CVodeSetUserData");
    nls_ = SUNNonlinSol_FixedPoint(y_, 0, sunctx_);
    check(CVodeSetNonlinearSolver(mem_, nls_), "CVodeSetNonlinearSolver");
    check(CVodeSetMaxNumSteps(mem_, 200000), "CVodeSetMaxNumSteps");
    check(CVodeRootInit(mem_, kGuardCount, root_fn), "CVodeRootInit");
    check(CVodeSetRootDirection(mem_, dir_), "CVodeSetRootDirection");
    check(CVodeSetNoInactiveRootWarn(mem_), "CVodeSetNoInactiveRootWarn");
  }
  ~CvodeIntegrator() override {
    if (mem_) CVodeFree(&mem_);
    if (nls_) SUNNonlinSolFree(nls_);
  }

 private:
  long num_steps() override {
    long nst = 0;
    if (mem_) CVodeGetNumSteps(mem_, &nst);
    return nst;
  }
  int reinit(double t) override { return CVodeReInit(mem_, t, y_); }
  int evolve(double t_stop, sunrealtype* t) override {
    CVodeSetStopTime(mem_, t_stop);  // SUNDIALS 6 disables the stop time once reached
    return CVode(mem_, t_stop, y_, t, CV_NORMAL);
  }
  void root_info(int* roots) override { CVodeGetRootInfo(mem_, roots); }
  std::string flag_name(int flag) override { return take_flag_name(CVodeGetReturnFlagName(flag)); }
  int root_return() const override { return CV_ROOT_RETURN; }
  void* mem_ = nullptr;
  SUNNonlinearSolver nls_ = nullptr;
};

class ErkIntegrator final : public SundialsBase {
 public:
  ErkIntegrator(const IntegratorOptions& opt, int n, FlowContext* ctx)
      : SundialsBase(n, ctx), adaptive_(opt.kind == IntegratorKind::accurate) {
    if (!ok()) return;
    mem_ = ERKStepCreate(rhs, 0.0, y_, sunctx_);
    if (!mem_) {
      check(-1, "ERKStepCreate");
      return;
    }
    check(ERKStepSetErrHandlerFn(mem_, record_message, &last_message_), "ERKStepSetErrHandlerFn");
    check(ERKStepSetUserData(mem_, ctx_), "ERKStepSetUserData");
    if (opt.kind == IntegratorKind::accurate) {
      // The accurate mode: adaptive, ARKODE's order-8 table (Fehlberg 13-7-8).
      check(ERKStepSetOrder(mem_, 8), "ERKStepSetOrder");
      check(ERKStepSStolerances(mem_, opt.rtol, opt.atol), "ERKStepSStolerances");
      // A cubic Hermite dense output (root location, the state at a root): the
      // default (degree 5 for order 8) costs 4 more RHS evaluations per step
      // (71271 vs 54535 on a paper cycle) for no measured gain: the state stays
      // within 1.3e-11 relative of CVODE at rtol 1e-13 and the event times
      // within 1.2e-10 s either way (AccurateModeTest).
      check(ERKStepSetInterpolantDegree(mem_, 3), "ERKStepSetInterpolantDegree");
    } else {
      check(ERKStepSetOrder(mem_, opt.fast_order), "ERKStepSetOrder");
      check(ERKStepSetFixedStep(mem_, opt.fast_step_s), "ERKStepSetFixedStep");
    }
    check(ERKStepSetMaxNumSteps(mem_, 200000), "ERKStepSetMaxNumSteps");
    check(ERKStepRootInit(mem_, kGuardCount, root_fn), "ERKStepRootInit");
    check(ERKStepSetRootDirection(mem_, dir_), "ERKStepSetRootDirection");
    check(ERKStepSetNoInactiveRootWarn(mem_), "ERKStepSetNoInactiveRootWarn");
  }
  ~ErkIntegrator() override {
    if (mem_) ERKStepFree(&mem_);
  }

 private:
  long num_steps() override {
    long nst = 0;
    if (mem_) ERKStepGetNumSteps(mem_, &nst);
    return nst;
  }
  // ERKStepReset keeps the options and forces a fresh RHS evaluation (the
  // method is FSAL: without it the first stage would reuse the old torque).
  // Adaptive (accurate mode): Reset also keeps the step size, so there is no
  // new initial-step estimate at every sample (ReInit at every sample measured
  // 3.4x the RHS count); a run starts at t = 0 or before the last reset, and
  // there a full ReInit, so that no step-size or error history carries over
  // from an earlier run in a reused workspace (bit-identical runs).
  int reinit(double t) override {
    const bool new_run = adaptive_ && (t <= 0.0 || t < last_reset_t_);
    last_reset_t_ = t;
    return new_run ? ERKStepReInit(mem_, rhs, t, y_) : ERKStepReset(mem_, t, y_);
  }
  int evolve(double t_stop, sunrealtype* t) override {
    ERKStepSetStopTime(mem_, t_stop);
    return ERKStepEvolve(mem_, t_stop, y_, t, ARK_NORMAL);
  }
  void root_info(int* roots) override { ERKStepGetRootInfo(mem_, roots); }
  std::string flag_name(int flag) override { return take_flag_name(ERKStepGetReturnFlagName(flag)); }
  int root_return() const override { return ARK_ROOT_RETURN; }
  bool adaptive_;
  double last_reset_t_ = 0.0;
  void* mem_ = nullptr;
};

}  // namespace

std::unique_ptr<FlowIntegrator> make_integrator(const IntegratorOptions& opt, int n, FlowContext* ctx) {
  if (opt.kind == IntegratorKind::accurate) {
    if (opt.accurate_backend == AccurateBackend::cvode) return std::make_unique<CvodeIntegrator>(opt, n, ctx);
    return std::make_unique<ErkIntegrator>(opt, n, ctx);
  }
  if (opt.fast_backend == FastBackend::native) return make_native_rk_integrator(opt, n, ctx);
  return std::make_unique<ErkIntegrator>(opt, n, ctx);
}

}  // namespace switchtune
