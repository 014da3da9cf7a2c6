#include "switchtune/core/sensors.hpp"

#include <cmath>
#include <numbers>
#include <sstream>

namespace switchtune {

bool SensorParameters::IsValid(std::string* why) const {
  auto bad = [&](const char* field, double v, const char* rule) {
    if (why) {
      std::ostringstream s;
      s << "sensors." << field << ": " << v << ": " << rule;
      *why = s.str();
    }
    return false;
  };
  if (encoder_bits < 0 || encoder_bits > 52) return bad("encoder_bits", encoder_bits, "must be in [0, 52] (0 = ideal)");
  if (!(velocity_filter_hz >= 0.0) || !std::isfinite(velocity_filter_hz))
    return bad("velocity_filter_hz", velocity_filter_hz, "must be >= 0 (0 = no filter)");
  if (!(noise_std_rad >= 0.0) || !std::isfinite(noise_std_rad)) return bad("noise_std_rad", noise_std_rad, "must be >= 0");
  return true;
}

double SensorParameters::resolution_rad() const {
  return encoder_bits == 0 ? 0.0 : 2.0 * std::numbers::pi / std::ldexp(1.0, encoder_bits);
}

SensorModel::SensorModel(SensorParameters p) : p_(p) {
  std::string why;
  if (!p_.IsValid(&why)) throw InputError(why);
  res_ = p_.resolution_rad();
}

SensorState SensorModel::initial_state() const {
  SensorState st;
  st.rng.seed(p_.seed);
  st.noise = std::normal_distribution<double>(0.0, p_.noise_std_rad > 0.0 ? p_.noise_std_rad : 1.0);
  return st;
}

double SensorModel::quantise(double angle) const { return res_ == 0.0 ? angle : res_ * std::round(angle / res_); }

void SensorModel::measure(const Vec& q, const Vec& dq, double ts, SensorState& st, Vec& qm, Vec& dqm) const {
  const int n = static_cast<int>(q.size());
  qm.resize(n);
  if (p_.noise_std_rad > 0.0) {
    for (int i = 0; i < n; ++i) qm[i] = quantise(q[i] + st.noise(st.rng));
  } else {
    for (int i = 0; i < n; ++i) qm[i] = quantise(q[i]);
  }
  if (p_.velocity == VelocityEstimate::ideal) {
    dqm = dq;
    return;
  }
  Vec raw = st.primed ? Vec((qm - st.q_prev) / ts) : Vec(Vec::Zero(n));
  if (p_.velocity_filter_hz > 0.0) {
    // Discretised first-order low-pass (exact for a held input).
    const double alpha = std::exp(-2.0 * std::numbers::pi * p_.velocity_filter_hz * ts);
    st.v_filt = st.primed ? Vec(alpha * st.v_filt + (1.0 - alpha) * raw) : raw;
    dqm = st.v_filt;
  } else {
    dqm = raw;
  }
  st.q_prev = qm;
  st.primed = true;
}

}  // namespace switchtune
