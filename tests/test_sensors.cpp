// The sensor model (sensors.cpp): encoder quantisation, the ideal sensor,
// backward-difference velocity and its first-order filter, seeded noise,
// parameter validation.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <string>
#include <vector>

#include "switchtune/core/sensors.hpp"
#include "switchtune/core/types.hpp"
#include "test_support.hpp"

namespace switchtune {
namespace {

using namespace switchtune_test;

TEST(SensorTest, EncoderQuantisation) {
  for (int bits : {8, 10, 16}) {
    SCOPED_TRACE(testing::Message() << bits << " bits");
    SensorParameters p;
    p.encoder_bits = bits;
    const SensorModel sm(p);
    const double res = 2.0 * std::numbers::pi / std::pow(2.0, bits);
    EXPECT_NEAR(p.resolution_rad(), res, 1e-18);
    double max_err = 0.0;
    for (int k = 0; k <= 2000; ++k) {
      const double a = -4.0 + 8.0 * k / 2000.0 + 1e-7 * k;  // not aligned with the grid
      const double qa = sm.quantise(a);
      const double err = std::abs(qa - a);
      max_err = std::max(max_err, err);
      ASSERT_LE(err, res / 2 * (1 + 1e-12)) << "angle " << a;
      const double cnt = qa / res;
      ASSERT_NEAR(cnt, std::round(cnt), 1e-6) << "angle " << a << ": not on the encoder grid";
    }
    EXPECT_GT(max_err, 0.4 * res);  // it really quantises
    // measure() applies the same quantisation per joint.
    SensorState st = sm.initial_state();
    Vec qm, dqm;
    const Vec q = V2(0.123456789, -2.3456789), dq = V2(0.5, -0.25);
    sm.measure(q, dq, 1e-3, st, qm, dqm);
    for (int i = 0; i < 2; ++i) {
      EXPECT_LE(std::abs(qm[i] - q[i]), res / 2 * (1 + 1e-12));
      EXPECT_NEAR(qm[i] / res, std::round(qm[i] / res), 1e-6);
    }
    ExpectVecNear(dqm, dq, 0.0, "ideal velocity passes through");
  }
}

TEST(SensorTest, IdealSensorIsIdentity) {
  const SensorModel sm(SensorParameters{});
  EXPECT_EQ(sm.parameters().resolution_rad(), 0.0);
  EXPECT_EQ(sm.quantise(0.123456789), 0.123456789);
  SensorState st = sm.initial_state();
  Vec qm, dqm;
  for (int k = 0; k < 5; ++k) {
    const Vec q = V2(0.1 * k + 0.0123, -0.3 * k), dq = V2(1.5 - k, 0.25 * k);
    sm.measure(q, dq, 1e-3, st, qm, dqm);
    ExpectVecNear(qm, q, 0.0, "q");
    ExpectVecNear(dqm, dq, 0.0, "dq");
  }
}

TEST(SensorTest, BackwardDifferenceVelocity) {
  SensorParameters p;
  p.encoder_bits = 12;
  p.velocity = VelocityEstimate::difference;
  const SensorModel sm(p);
  const double ts = 1e-3, res = p.resolution_rad();
  SensorState st = sm.initial_state();
  Vec qm, dqm, prev;
  for (int k = 0; k < 50; ++k) {
    const double t = k * ts;
    const Vec q = V2(0.3 * std::sin(2 * std::numbers::pi * 1.3 * t), -0.5 + 0.8 * t);
    const Vec dq = V2(99.0, 99.0);  // must be ignored by the difference estimate
    sm.measure(q, dq, ts, st, qm, dqm);
    for (int i = 0; i < 2; ++i) EXPECT_LE(std::abs(qm[i] - q[i]), res / 2 * (1 + 1e-12));
    if (k == 0) {
      ExpectVecNear(dqm, V2(0.0, 0.0), 0.0, "first sample: no previous sample");
    } else {
      // Velocities are multiples of res / ts ~ 1.5 rad/s: 1e-9 is far below one count.
      ExpectVecNear(dqm, Vec((qm - prev) / ts), 1e-9, "backward difference");
    }
    prev = qm;
  }
}

TEST(SensorTest, FirstOrderFilterFollowsDocumentedFormula) {
  SensorParameters p;
  p.velocity = VelocityEstimate::difference;
  p.velocity_filter_hz = 20.0;
  const SensorModel sm(p);
  const double ts = 1e-3;
  const double alpha = std::exp(-2.0 * std::numbers::pi * 20.0 * ts);
  // Ramp input q = q0 + c t: raw difference = c from sample 1 on, 0 at sample 0;
  // v_k = alpha v_{k-1} + (1 - alpha) raw_k, v_0 = 0  =>  v_k = c (1 - alpha^k).
  SensorState st = sm.initial_state();
  Vec qm, dqm;
  const Vec c = V2(0.5, -1.2), q0 = V2(0.1, 0.7);
  for (int k = 0; k < 60; ++k) {
    sm.measure(Vec(q0 + c * (k * ts)), V2(0.0, 0.0), ts, st, qm, dqm);
    // Raw differences carry round-off eps |q| / ts ~ 1e-13 per sample.
    ExpectVecNear(dqm, Vec(c * (1.0 - std::pow(alpha, k))), 1e-9, "filtered ramp velocity, sample " + std::to_string(k));
  }
  // General recursion on a quantised sine.
  p.encoder_bits = 10;
  const SensorModel sq(p);
  SensorState s2 = sq.initial_state();
  Vec v = V2(0.0, 0.0), prev;
  for (int k = 0; k < 60; ++k) {
    const Vec q = V2(std::sin(20.0 * k * ts), std::cos(13.0 * k * ts));
    sq.measure(q, V2(0.0, 0.0), ts, s2, qm, dqm);
    const Vec raw = (k == 0) ? V2(0.0, 0.0) : Vec((qm - prev) / ts);
    v = (k == 0) ? raw : Vec(alpha * v + (1.0 - alpha) * raw);
    ExpectVecNear(dqm, v, 1e-9, "filter recursion, sample " + std::to_string(k));
    prev = qm;
  }
}

std::vector<double> NoisySamples(std::uint64_t seed, int count) {
  SensorParameters p;
  p.noise_std_rad = 1e-3;
  p.seed = seed;
  const SensorModel sm(p);
  SensorState st = sm.initial_state();
  std::vector<double> out;
  Vec qm, dqm;
  for (int k = 0; k < count; ++k) {
    sm.measure(V2(0.5, -0.5), V2(0.0, 0.0), 1e-3, st, qm, dqm);
    out.push_back(qm[0] - 0.5);
    out.push_back(qm[1] + 0.5);
  }
  return out;
}

TEST(SensorTest, NoiseIsSeededAndReproducible) {
  const std::vector<double> a = NoisySamples(42, 2000), b = NoisySamples(42, 2000), c = NoisySamples(43, 2000);
  EXPECT_EQ(a, b);  // bitwise reproducible
  int same = 0;
  for (std::size_t i = 0; i < a.size(); ++i) same += (a[i] == c[i]);
  EXPECT_LT(same, 10) << "another seed must give another sequence";
  // Statistics of N = 4000 samples: the mean's standard error is 1e-3/63 = 1.6e-5
  // (tolerance 1e-4 ~ 6 sigma); the std's relative standard error is 1/sqrt(2N) = 1.1%
  // (tolerance 10%).
  double mean = 0.0, var = 0.0;
  for (double x : a) mean += x;
  mean /= static_cast<double>(a.size());
  for (double x : a) var += (x - mean) * (x - mean);
  var /= static_cast<double>(a.size() - 1);
  EXPECT_NEAR(mean, 0.0, 1e-4);
  EXPECT_NEAR(std::sqrt(var), 1e-3, 1e-4);
}

TEST(SensorTest, InvalidParametersRejected) {
  std::string why;
  EXPECT_TRUE(SensorParameters{}.IsValid(&why)) << why;
  SensorParameters p;
  p.encoder_bits = -1;
  EXPECT_FALSE(p.IsValid(&why));
  EXPECT_FALSE(why.empty());
  EXPECT_THROW(SensorModel{p}, InputError);
  p = {};
  p.noise_std_rad = -1e-3;
  EXPECT_FALSE(p.IsValid(&why));
  EXPECT_THROW(SensorModel{p}, InputError);
  p = {};
  p.velocity_filter_hz = -5.0;
  EXPECT_FALSE(p.IsValid(&why));
  EXPECT_THROW(SensorModel{p}, InputError);
}

}  // namespace
}  // namespace switchtune
