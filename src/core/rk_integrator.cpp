// The fast mode's native fixed-step explicit Runge-Kutta stepper (issue 9).
//
// Why native: one paper cycle is ~4 170 fixed steps, each restarted because
// tau changes at every sample. ARKODE ERKStep spends more on the restart
// (ERKStepReset + arkInitialSetup), its vector operations and its root
// finding machinery than on the right-hand side. Here a restart is an
// assignment, the stages live in fixed-capacity Eigen vectors (no heap
// allocation after construction), the first stage of a step is the only RHS
// at the step's start (the FSAL stage of Bogacki-Shampine is evaluated only
// when a step needs its dense output), and a guard is evaluated once per step.
//
// Same semantics as the ERKStep integrator (src/core/integrator.cpp):
//  - the Butcher table is ARKODE's own default table of `fast_order`, read
//    from ERKStep itself once per order (3 = Bogacki-Shampine 4-2-3), so the
//    two agree to round-off between events;
//  - fixed step fast_step_s, the last one shortened to land exactly on t_stop;
//  - root direction -1 as SUNDIALS applies it: a guard fires in a step when it
//    goes from g > 0 at the step's start to g <= 0 at its end (SUNDIALS:
//    glo * ghi < 0 with rootdir * glo <= 0, or ghi == 0 with rootdir * glo <= 0;
//    a guard that is exactly 0 at a restart is inactive until it moves away);
//  - the crossing is located on the step's cubic Hermite interpolant (y and f
//    at both ends) with Boost.Math's TOMS 748 to a bracket of
//    100 u (|t| + |h|), SUNDIALS' own root tolerance; the root reported is the
//    bracket's end past the crossing (as SUNDIALS returns thi), the earliest
//    over the guards; roots[i] = -1 for every guard that has crossed there;
//  - the state at the root is an RK step of the same table from the step's
//    start to the root time (not the interpolant: measured closer to the
//    accurate mode, see the README).
#include <arkode/arkode_erkstep.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>

#include <array>
#include <boost/math/tools/toms748_solve.hpp>
#include <cmath>
#include <cstdint>
#include <limits>
#include <mutex>
#include <sstream>

#include "switchtune/core/integrator.hpp"

namespace switchtune {

namespace {

constexpr int kMaxStages = 13;        // Fehlberg 13-7-8, ARKODE's order-8 default
constexpr long kMaxStepsPerAdvance = 200000;  // as ERKStepSetMaxNumSteps in the ERKStep integrator
/// The state [q; dq]: fixed size N (4 for the paper's arm) or dynamic up to 2 kMaxJoints.
template <int N>
using FixedStateVec = Eigen::Matrix<double, N, 1, 0, (N == Eigen::Dynamic ? 2 * kMaxJoints : N), 1>;

struct Tableau {
  int stages = 0;   ///< stages of the table
  int used = 0;     ///< stages the solution needs (the last with b != 0, and those before it)
  int order = 0;
  double a[kMaxStages][kMaxStages] = {};
  double b[kMaxStages] = {};
  double c[kMaxStages] = {};
  std::string name;
  int flag = 0;       ///< < 0: could not be loaded
  std::string error;
};

int zero_rhs(sunrealtype, N_Vector, N_Vector ydot, void*) {
  N_VConst(0.0, ydot);
  return 0;
}
void silent(int, const char*, const char*, char*, void* data) { *static_cast<bool*>(data) = true; }

// ERKStep's default table of an order, exactly as ERKStep chooses it: set the
// order, take one step of a trivial problem, read the table back.
Tableau load_arkode_table(int order) {
  Tableau tb;
  auto fail = [&](int flag, const std::string& what) {
    tb.flag = flag < 0 ? flag : ARK_ILL_INPUT;
    tb.error = what;
    return tb;
  };
  SUNContext sctx = nullptr;
  if (SUNContext_Create(nullptr, &sctx) < 0) return fail(-1, "SUNContext_Create");
  N_Vector y = N_VNew_Serial(1, sctx);
  void* mem = y ? ERKStepCreate(zero_rhs, 0.0, y, sctx) : nullptr;
  bool said = false;
  int flag = mem ? 0 : -1;
  std::string what = mem ? "" : "ERKStepCreate";
  if (mem) {
    N_VConst(0.0, y);
    ERKStepSetErrHandlerFn(mem, silent, &said);
    if ((flag = ERKStepSetOrder(mem, order)) < 0) what = "ERKStepSetOrder";
    if (flag >= 0 && (flag = ERKStepSetFixedStep(mem, 1e-3)) < 0) what = "ERKStepSetFixedStep";
    sunrealtype t = 0.0;
    if (flag >= 0 && (flag = ERKStepEvolve(mem, 1e-3, y, &t, ARK_ONE_STEP)) < 0) what = "ERKStepEvolve";
    ARKodeButcherTable bt = nullptr;
    if (flag >= 0 && ((flag = ERKStepGetCurrentButcherTable(mem, &bt)) < 0 || !bt)) {
      what = "ERKStepGetCurrentButcherTable";
      flag = flag < 0 ? flag : -1;
    }
    if (flag >= 0) {
      if (bt->stages > kMaxStages) {
        flag = ARK_ILL_INPUT;
        what = "table with " + std::to_string(bt->stages) + " stages";
      } else {
        tb.stages = bt->stages;
        tb.order = bt->q;
        for (int i = 0; i < tb.stages; ++i) {
          tb.b[i] = bt->b[i];
          tb.c[i] = bt->c[i];
          for (int j = 0; j < tb.stages; ++j) tb.a[i][j] = bt->A[i][j];
          if (tb.b[i] != 0.0) tb.used = i + 1;
        }
        tb.name = "ARKODE default ERK table of order " + std::to_string(order) + " (" + std::to_string(tb.stages) +
                  " stages, order " + std::to_string(tb.order) + ")";
      }
    }
  }
  if (mem) ERKStepFree(&mem);
  if (y) N_VDestroy(y);
  SUNContext_Free(&sctx);
  if (flag < 0) return fail(flag, "SUNDIALS " + what + " failed for order " + std::to_string(order));
  return tb;
}

const Tableau& arkode_table(int order) {
  static std::array<Tableau, 9> tables;
  static std::array<std::once_flag, 9> once;
  std::call_once(once[order], [order] { tables[order] = load_arkode_table(order); });
  return tables[order];
}

std::string str(double v) {
  std::ostringstream s;
  s.precision(17);
  s << v;
  return s.str();
}

template <int N>
class NativeRk final : public FlowIntegrator {
  using SVec = FixedStateVec<N>;

 public:
  NativeRk(const IntegratorOptions& opt, int n, FlowContext* ctx) : n_(n), h_(opt.fast_step_s), ctx_(ctx) {
    auto setup_fail = [&](int flag, const std::string& why) {
      setup_.status = AdvanceStatus::failure;
      setup_.flag = flag;
      setup_.flag_name = "native RK set-up failed: " + why + " (SUNDIALS flag ARK_ILL_INPUT)";
    };
    if (n < 1 || n > kMaxJoints || (N != Eigen::Dynamic && 2 * n != N)) {
      setup_fail(ARK_ILL_INPUT, "state of " + std::to_string(n) + " joints");
      return;
    }
    if (opt.fast_order < 2 || opt.fast_order > 8) {
      setup_fail(ARK_ILL_INPUT, "fast_order " + std::to_string(opt.fast_order) + " is not in [2, 8]");
      return;
    }
    if (!(opt.fast_step_s > 0.0) || !std::isfinite(opt.fast_step_s)) {
      setup_fail(ARK_ILL_INPUT, "fast_step_s " + str(opt.fast_step_s) + " is not > 0");
      return;
    }
    tb_ = &arkode_table(opt.fast_order);
    if (tb_->flag < 0) {
      setup_.status = AdvanceStatus::failure;
      setup_.flag = tb_->flag;
      setup_.flag_name = "native RK set-up failed: " + tb_->error;
      return;
    }
    y_ = SVec::Zero(2 * n);
    y1_ = y_;
    ytmp_ = y_;
    f1_ = y_;
    for (SVec& k : k_) k = y_;
  }

  AdvanceResult setup_status() const override { return setup_; }

  AdvanceResult reset(double t, const StateVec& y) override {
    if (setup_.status == AdvanceStatus::failure) return setup_;
    AdvanceResult r;
    r.t = t;
    if (y.size() != 2 * n_ || !std::isfinite(t)) {
      r.status = AdvanceStatus::failure;
      r.flag = ARK_ILL_INPUT;
      r.flag_name = "ARK_ILL_INPUT (native RK: reset with a state of size " + std::to_string(y.size()) + ", t = " + str(t) + ")";
      return r;
    }
    // On a segment the guards depend on the state and the mode only: a reset
    // at the state the last step ended in (a new tau at a sample) keeps them.
    // A run starts at t = 0 (or before the last reset): never reuse guards
    // across runs (another run's guide may have left them).
    if (t <= 0.0 || t < t_) glo_valid_ = false;
    const bool same = glo_valid_ && !ctx_->mode.corner && ctx_->mode == glo_mode_ && y_.size() == y.size() &&
                      (y_.array() == y.array()).all();
    t_ = t;
    y_ = y;
    k0_known_ = false;
    if (!same) guard(y_, glo_);
    return r;
  }

  void known_derivative(const StateVec& f) override {
    if (f.size() != 2 * n_) return;
    k_[0] = f;
    k0_known_ = true;
  }

  AdvanceResult advance(double t_stop, StateVec& y) override {
    if (setup_.status == AdvanceStatus::failure) return setup_;
    AdvanceResult r;
    if (!(t_stop >= t_)) {
      r.status = AdvanceStatus::failure;
      r.flag = ARK_ILL_INPUT;
      r.flag_name = "ARK_ILL_INPUT (native RK: t_stop = " + str(t_stop) + " is before t = " + str(t_) + ")";
    }
    long taken = 0;
    while (r.status == AdvanceStatus::reached && t_ < t_stop) {
      if (++taken > kMaxStepsPerAdvance) {
        fail(r, ARK_TOO_MUCH_WORK, "ARK_TOO_MUCH_WORK (native RK: " + std::to_string(kMaxStepsPerAdvance) +
                                       " steps without reaching t = " + str(t_stop) + ")");
        break;
      }
      const double rem = t_stop - t_;
      const bool last = rem <= h_ * (1.0 + 1e-10);  // land exactly on t_stop, no sliver step
      const double h = last ? rem : h_;
      const double t1 = last ? t_stop : t_ + h;
      const bool k0 = k0_known_ ? k_[0].allFinite() : eval(y_, k_[0]);
      k0_known_ = false;
      if (!k0 || !step(y_, h, y1_)) {
        fail(r, ARK_RHSFUNC_FAIL, "ARK_RHSFUNC_FAIL (native RK: the right-hand side is not finite in the step from t = " +
                                      str(t_) + " s, h = " + str(h) + " s)");
        break;
      }
      if (!y1_.allFinite()) {
        fail(r, ARK_ERR_FAILURE, "ARK_ERR_FAILURE (native RK: the state after the step from t = " + str(t_) + " s, h = " +
                                     str(h) + " s is not finite)");
        break;
      }
      ++steps_;
      double ghi[kGuardCount];
      guard(y1_, ghi);
      bool crossed = false;
      for (int i = 0; i < kGuardCount; ++i) crossed = crossed || (glo_[i] > 0.0 && ghi[i] <= 0.0);
      if (crossed) {
        if (!locate_root(h, t1, ghi, r)) break;
        if (r.status == AdvanceStatus::root) break;
        continue;  // (not reached: a crossing always gives a root)
      }
      t_ = t1;
      y_ = y1_;
      for (int i = 0; i < kGuardCount; ++i) glo_[i] = ghi[i];
    }
    r.t = t_;
    y = y_;
    return r;
  }

  long steps() override { return steps_; }

 private:
  void fail(AdvanceResult& r, int flag, std::string what) {
    r.status = AdvanceStatus::failure;
    r.flag = flag;
    r.flag_name = std::move(what);
  }

  // f(y) = [dq; ddq] with the context's mode and held tau; false if not finite.
  bool eval(const SVec& y, SVec& f) {
    ++ctx_->rhs_evals;
    f.head(n_) = y.tail(n_);
    return constrained_acceleration(*ctx_->robot, *ctx_->guide, ctx_->mode, y.data(), y.data() + n_, ctx_->tau.data(),
                                    f.data() + n_) &&
           f.head(n_).allFinite();
  }

  // One RK step of size h from (t_, y0) with k_[0] = f(y0) given; result in y1.
  bool step(const SVec& y0, double h, SVec& y1) {
    const Tableau& tb = *tb_;
    for (int i = 1; i < tb.used; ++i) {
      ytmp_ = y0;
      for (int j = 0; j < i; ++j)
        if (tb.a[i][j] != 0.0) ytmp_ += (h * tb.a[i][j]) * k_[j];
      if (!eval(ytmp_, k_[i])) return false;
    }
    y1 = y0;
    for (int j = 0; j < tb.used; ++j)
      if (tb.b[j] != 0.0) y1 += (h * tb.b[j]) * k_[j];
    return true;
  }

  void guard(const SVec& y, double* g) {
    ++ctx_->guard_evals;
    glo_mode_ = ctx_->mode;
    glo_valid_ = true;
    const Vec q = y.head(n_), dq = y.tail(n_);
    guards(*ctx_->robot, *ctx_->guide, ctx_->mode, q, dq, ctx_->tau, g);
  }

  // Cubic Hermite interpolant of the step [t_, t_ + h] at t_ + s h (y_, y1_, k_[0] = f(y_), f1_ = f(y1_)).
  void hermite(double s, double h, SVec& out) const {
    const double s2 = s * s, s3 = s2 * s;
    const double h00 = 2 * s3 - 3 * s2 + 1, h10 = s3 - 2 * s2 + s, h01 = -2 * s3 + 3 * s2, h11 = s3 - s2;
    out = h00 * y_ + h01 * y1_ + (h * h10) * k_[0] + (h * h11) * f1_;
  }

  // A guard crossed in the step [t_, t1]: find the earliest crossing, move
  // there (state by an RK step from t_), report the root.
  bool locate_root(double h, double t1, const double* ghi, AdvanceResult& r) {
    if (!eval(y1_, f1_)) {
      fail(r, ARK_RHSFUNC_FAIL, "ARK_RHSFUNC_FAIL (native RK: the right-hand side is not finite at t = " + str(t1) + " s)");
      return false;
    }
    const double t0 = t_;
    const double ttol = 100.0 * std::numeric_limits<double>::epsilon() * (std::abs(t1) + std::abs(h));
    double t_root = t1;
    SVec yi = y_;
    try {
      for (int i = 0; i < kGuardCount; ++i) {
        if (!(glo_[i] > 0.0 && ghi[i] <= 0.0)) continue;
        if (ghi[i] == 0.0) continue;  // the root is t1 itself
        auto g_at = [&](double t) {
          hermite((t - t0) / h, h, yi);
          double g[kGuardCount];
          guard(yi, g);
          return g[i];
        };
        std::uintmax_t iters = 100;
        const auto tol = [ttol](double a, double b) { return std::abs(b - a) <= ttol; };
        const std::pair<double, double> br = boost::math::tools::toms748_solve(g_at, t0, t1, glo_[i], ghi[i], tol, iters);
        if (iters >= 100 && !tol(br.first, br.second)) {
          fail(r, ARK_RTFUNC_FAIL, "ARK_RTFUNC_FAIL (native RK: the guard crossing in [" + str(t0) + ", " + str(t1) +
                                       "] s was not located in 100 iterations)");
          return false;
        }
        t_root = std::min(t_root, br.second);
      }
    } catch (const std::exception& e) {
      fail(r, ARK_RTFUNC_FAIL, std::string("ARK_RTFUNC_FAIL (native RK: guard root finding failed: ") + e.what() + ")");
      return false;
    }
    // Which guards have crossed by t_root (on the interpolant, as the root finder saw them).
    double groot[kGuardCount];
    hermite((t_root - t0) / h, h, yi);
    guard(yi, groot);
    for (int i = 0; i < kGuardCount; ++i) r.roots[i] = (glo_[i] > 0.0 && ghi[i] <= 0.0 && groot[i] <= 0.0) ? -1 : 0;
    if (t_root == t1) {
      for (int i = 0; i < kGuardCount; ++i) r.roots[i] = (glo_[i] > 0.0 && ghi[i] <= 0.0) ? -1 : 0;
      y_ = y1_;
    } else {
      // k_[0] = f(y_) still holds (same state, same tau): step from t_ to t_root.
      if (!step(y_, t_root - t0, yi) || !yi.allFinite()) {
        fail(r, ARK_RHSFUNC_FAIL, "ARK_RHSFUNC_FAIL (native RK: the step to the root at t = " + str(t_root) + " s is not finite)");
        return false;
      }
      y_ = yi;
    }
    t_ = t_root;
    guard(y_, glo_);
    r.status = AdvanceStatus::root;
    return true;
  }

  int n_;
  double h_;
  FlowContext* ctx_;
  const Tableau* tb_ = nullptr;
  AdvanceResult setup_;
  double t_ = 0.0;
  SVec y_, y1_, ytmp_, f1_;
  std::array<SVec, kMaxStages> k_;
  double glo_[kGuardCount] = {0.0, 0.0};  ///< guards at (t_, y_)
  Mode glo_mode_;                         ///< the mode they were evaluated in
  bool glo_valid_ = false;
  bool k0_known_ = false;                 ///< k_[0] = f(y_) given by known_derivative
  long steps_ = 0;
};

}  // namespace

std::unique_ptr<FlowIntegrator> make_native_rk_integrator(const IntegratorOptions& opt, int n, FlowContext* ctx) {
  if (n == 2) return std::make_unique<NativeRk<4>>(opt, n, ctx);  // fixed-size vectors for the paper's arm
  return std::make_unique<NativeRk<Eigen::Dynamic>>(opt, n, ctx);
}

}  // namespace switchtune
