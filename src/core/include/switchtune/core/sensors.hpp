#pragma once
/// @file sensors.hpp
/// Joint sensors (SPEC section 4, "sensors decide chattering"): optional
/// seeded Gaussian position noise, encoder quantisation, and velocity either
/// ideal or by backward difference of the measured positions with an optional
/// first-order low-pass filter.

#include <cstdint>
#include <random>
#include <string>

#include "switchtune/core/types.hpp"

namespace switchtune {

struct SensorParameters {
  int encoder_bits = 0;                ///< counts per revolution = 2^bits; 0 = ideal position
  VelocityEstimate velocity = VelocityEstimate::ideal;  ///< ideal or backward difference
  double velocity_filter_hz = 0.0;     ///< first-order filter cut-off on the differenced velocity [Hz]; 0 = none
  double noise_std_rad = 0.0;          ///< Gaussian noise added to the position before quantisation [rad]
  std::uint64_t seed = 1;              ///< noise seed
  bool IsValid(std::string* why) const;
  /// Encoder resolution [rad]; 0 if ideal.
  double resolution_rad() const;
};

/// Mutable sensor memory (previous sample, filter state, noise generator).
struct SensorState {
  Vec q_prev, v_filt;
  bool primed = false;
  std::mt19937_64 rng;
  std::normal_distribution<double> noise;  ///< N(0, noise_std_rad), kept so that its cached deviate is used
};

class SensorModel {
 public:
  /// @throws InputError on invalid parameters.
  explicit SensorModel(SensorParameters p);
  const SensorParameters& parameters() const { return p_; }
  SensorState initial_state() const;
  /// Measure at one control sample of period ts. At the first sample the
  /// differenced velocity is 0 (no previous sample) and the filter starts there.
  void measure(const Vec& q, const Vec& dq, double ts, SensorState& st, Vec& q_meas, Vec& dq_meas) const;
  /// Quantise one angle to the encoder grid (identity if ideal).
  double quantise(double angle) const;

 private:
  SensorParameters p_;
  double res_ = 0.0;
};

}  // namespace switchtune
