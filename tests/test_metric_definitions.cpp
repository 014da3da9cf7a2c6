// Issue 18: what the chattering and ultimate-bound metrics measure, on
// synthetic traces whose answer is known in closed form. Each test failed on
// the code before its fix (the comment says how it was seen).
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <iostream>
#include <vector>

#include "switchtune/metrics.hpp"
#include "switchtune/trace.hpp"

namespace {

using namespace switchtune;

const double kPi = std::acos(-1.0);

/// One joint sampled at 1 kHz over [0, duration]: tau(t) from `tau`, every
/// other field zero (s = 0 keeps q~ = 0, inside any layer).
Trace torque_trace(double duration, const std::function<double(long, double)>& tau) {
  Trace tr;
  tr.n = 1;
  const long K = std::lround(duration * 1000.0);
  for (long k = 0; k <= K; ++k) {
    Sample s;
    s.t = static_cast<double>(k) / 1000.0;
    s.q = s.dq = s.qd = s.dqd = s.ddqd = s.e = s.de = s.s = s.se = s.bhat = s.f = s.qm = s.dqm = s.se_meas = Vec::Zero(1);
    s.tau = Vec::Constant(1, tau(k, s.t));
    s.p = s.pd = Vec2::Zero();
    tr.samples.push_back(s);
  }
  return tr;
}

Event reference_event(double t) {
  Event e;
  e.t = t;
  e.kind = EventKind::reference;
  return e;
}

double hf_share(const Trace& tr, double cutoff_hz = 50.0) {
  MetricsOptions mo;
  mo.hf_cutoff_hz = cutoff_hz;
  return compute_metrics(tr, 10.0, 0.01, mo, 1000.0).hf_power_share[0];
}

// ---------------------------------------------------------------------------
// hf_power_share: detrended, Hann-tapered, one-sided weights
// ---------------------------------------------------------------------------

TEST(MetricHfShareTest, SmoothTorqueNotPeriodicOverTheStretchHasNoHighFrequencyPower) {
  // A slow ramp plus a 1.3 Hz sine over one settled stretch [0.1, 1.5] s:
  // nothing above 50 Hz. With the rectangular window of the old code the jump
  // between the stretch's ends leaked 1.4e-2 of the power above 50 Hz
  // (measured); detrended and tapered: 1.7e-12.
  const Trace tr = torque_trace(1.5, [](long, double t) { return 2.0 + 0.8 * t + 0.3 * std::sin(2.0 * kPi * 1.3 * t); });
  const double share = hf_share(tr);
  std::cout << "[ measured ] ramp + 1.3 Hz sine: hf share " << share << "\n";
  EXPECT_LT(share, 1e-9);
}

TEST(MetricHfShareTest, HighFrequencyComponentIsFoundAtItsPowerFraction) {
  // Ramp + 7.3 Hz sine of amplitude 1 (power 1/2) + 137 Hz sine of amplitude
  // 0.5 (power 1/8): the share above 50 Hz is 0.125 / 0.625 = 0.2; the ramp
  // is trend, not power. The old code counted the ramp's power: 0.158 (measured).
  const Trace tr = torque_trace(1.5, [](long, double t) {
    return 1.0 + 1.5 * t + std::sin(2.0 * kPi * 7.3 * t) + 0.5 * std::sin(2.0 * kPi * 137.0 * t + 0.4);
  });
  const double share = hf_share(tr);
  std::cout << "[ measured ] ramp + 7.3 Hz + 137 Hz: hf share " << share << " (expected 0.2)\n";
  EXPECT_NEAR(share, 0.2, 0.005);
}

TEST(MetricHfShareTest, NyquistBinIsCountedOnce) {
  // A 5 Hz sine of amplitude 1 (power 1/2) and an alternation +-1/sqrt(2)
  // at the Nyquist frequency (power 1/2, all in the single bin N/2): share
  // 0.5. The old code weighted every bin 1..N/2 alike, so the Nyquist bin
  // counted twice relative to the others: 0.667 (measured).
  const Trace tr = torque_trace(1.1, [](long k, double t) {
    return std::sin(2.0 * kPi * 5.0 * t) + (k % 2 ? 1.0 : -1.0) / std::sqrt(2.0);
  });
  const double share = hf_share(tr);
  std::cout << "[ measured ] 5 Hz + Nyquist alternation: hf share " << share << " (expected 0.5)\n";
  EXPECT_NEAR(share, 0.5, 0.005);
}

TEST(MetricHfShareTest, StretchTooShortToResolveTheCutoffIsLeftOut) {
  // Two settled stretches: [0.1, 1.0) with a 3 Hz sine and, after a
  // reference vertex at 1.0 s, [1.1, 1.16] (61 samples) with a 200 Hz sine.
  // The cut-off at 50 Hz is 3 bins of the short stretch above DC, inside the
  // reach of the Hann window's main lobe and first side lobes: the short
  // stretch is left out and the share is the long stretch's alone. (The old
  // code took every stretch of 4 samples or more.)
  auto tau = [](long, double t) { return t < 1.05 ? std::sin(2.0 * kPi * 3.0 * t) : std::sin(2.0 * kPi * 200.0 * t); };
  Trace both = torque_trace(1.16, tau);
  both.events.push_back(reference_event(1.0));
  const Trace first = torque_trace(0.999, tau);
  const double s_both = hf_share(both), s_first = hf_share(first);
  std::cout << "[ measured ] short stretch: share with it " << s_both << ", long stretch alone " << s_first << "\n";
  EXPECT_EQ(s_both, s_first);
  EXPECT_LT(s_first, 1e-9);
  // A cut-off of 140 Hz lies 8.5 bins above DC in the short stretch: it counts.
  EXPECT_GT(hf_share(both, 140.0), hf_share(first, 140.0) + 0.01);
}

}  // namespace
