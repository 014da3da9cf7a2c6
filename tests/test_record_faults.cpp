// The tuner when its record file fails (a full disk, a file-size limit, an
// I/O error), at every write of a run: in the studies, inside the NLopt and
// Ceres stages, in the private engines of the local starts (each with its own
// record file, run on worker threads when the scheduler gives them one).
// run_tuning must throw the RecordFileError with its message, never through
// NLopt or Ceres and never out of a thread (which would abort), and leave no
// file. The failures are injected by this test binary's own pwrite, which
// forwards to the C library's unless a failure is armed; a real file-size
// limit (EFBIG) is checked too.
#include <gtest/gtest.h>

#include <dlfcn.h>
#include <signal.h>
#include <sys/resource.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cmath>
#include <filesystem>
#include <string>

#include "cli_support.hpp"
#include "switchtune/tuning/tuner.hpp"

namespace {
std::atomic<long> g_writes{0};        // pwrite calls since the last reset
std::atomic<long> g_fail_at{0};       // fail the call with this number (1-based); 0: never
std::atomic<int> g_first_fd{-1};       // the file of a run's first write: the main engine's
std::atomic<bool> g_failed_private{false};  // a failure landed in another file: a private engine's
}  // namespace

// Interposes the C library's pwrite for this test binary (the record store's only write call).
extern "C" ssize_t pwrite(int fd, const void* buf, size_t n, off_t offset) {
  using Fn = ssize_t (*)(int, const void*, size_t, off_t);
  static const Fn real = reinterpret_cast<Fn>(dlsym(RTLD_NEXT, "pwrite"));
  const long k = ++g_writes;
  if (k == 1) g_first_fd = fd;
  if (k == g_fail_at.load()) {
    if (fd != g_first_fd.load()) g_failed_private = true;
    errno = ENOSPC;
    return -1;
  }
  return real(fd, buf, n, offset);
}

namespace {

using namespace switchtune;
using namespace switchtune::tuning;
using switchtune_test::TempDir;

// A smooth synthetic objective with its optimum inside the box, and residuals for Ceres.
EvalFn valley() {
  return [](const Gains& g, EvalRecord& r, Residuals* res) {
    const double a = std::log10(g.gamma / 20.0), b = std::log10(g.epsilon) + 2.0;
    r.status = "ok";
    r.metrics.e_rms_settled = {1.0 + a * a, b * b};
    r.metrics.tv_tau = {1.0 + b * b, 1.0};
    r.metrics.hf_power_share = r.metrics.switch_rate = {0.0, 0.0};
    r.metrics.tau_max = r.metrics.f_max = {2.0, 2.0};
    if (res) res->tracking = {a, b}, res->torque_increments = {b, 1.0};
  };
}

TunerOptions small_run(const std::string& dir) {
  TunerOptions o;
  for (const char* p : {"kd", "eta", "mb"}) o.space.fix(p, o.space.spec(p).value);
  o.grid_n = 3;
  o.sweep_n = 3;
  o.max_evals = 90;
  o.threads = 2;
  o.record_dir = dir;
  return o;
}

// What a run ends with: the RecordFileError's message, or how it ended otherwise.
std::string outcome_of(const TunerOptions& o, long* record_errors = nullptr) {
  try {
    const TuningRun run = run_tuning(valley(), o);
    return "finished with " + std::to_string(run.records.size()) + " records";
  } catch (const RecordFileError& e) {
    if (record_errors) ++*record_errors;
    return e.what();
  } catch (const std::exception& e) {
    return std::string("another error: ") + e.what();
  }
}

TEST(RecordFaultTest, AFailedWriteAnywhereEndsTheRunWithItsError) {
  TempDir tmp;
  const TunerOptions o = small_run(tmp.path().string());
  g_writes = 0;
  const TuningRun full = run_tuning(valley(), o);
  const long writes = g_writes.load();
  ASSERT_GT(writes, static_cast<long>(full.records.size())) << "the private engines write too";
  bool ceres = false, local = false;
  for (const StageReport& s : full.stages) {
    ceres = ceres || (s.name == "ceres" && s.evaluations > 0);
    local = local || (s.name == "local" && s.evaluations > 0);
  }
  ASSERT_TRUE(ceres && local) << "the run must reach the Ceres and the local stages";
  // Every write of the run fails once, in its own run.
  long failed = 0;
  for (long k = 1; k <= writes; ++k) {
    g_writes = 0;
    g_fail_at = k;
    const std::string outcome = outcome_of(o, &failed);
    g_fail_at = 0;
    EXPECT_EQ(outcome, o.record_dir + ": cannot write the tuner's record file: No space left on device") << "write " << k << " of " << writes;
  }
  EXPECT_EQ(failed, writes);
  EXPECT_TRUE(g_failed_private.load()) << "no failure landed in a private engine of the local starts";
  EXPECT_TRUE(std::filesystem::is_empty(tmp.path()));
}

TEST(RecordFaultTest, AFileSizeLimitIsTheSameError) {
  TempDir tmp;
  const TunerOptions o = small_run(tmp.path().string());
  struct sigaction ignore {}, old {};
  ignore.sa_handler = SIG_IGN;
  sigaction(SIGXFSZ, &ignore, &old);
  rlimit saved{};
  getrlimit(RLIMIT_FSIZE, &saved);
  rlimit lim = saved;
  lim.rlim_cur = 20'000;  // bytes: a few dozen rows
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &lim), 0);
  const std::string outcome = outcome_of(o);
  setrlimit(RLIMIT_FSIZE, &saved);
  sigaction(SIGXFSZ, &old, nullptr);
  EXPECT_EQ(outcome, o.record_dir + ": cannot write the tuner's record file: File too large");
}

}  // namespace
