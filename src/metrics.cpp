#include "switchtune/metrics.hpp"

#include <unsupported/Eigen/FFT>

#include <algorithm>
#include <cmath>
#include <complex>
#include <sstream>

#include "switchtune/controller.hpp"

namespace switchtune {

bool MetricsOptions::IsValid(std::string* why) const {
  std::ostringstream s;
  if (!(settle_window_s >= 0.0) || !std::isfinite(settle_window_s)) {
    s << "metrics.settle_window_s: " << settle_window_s << ": must be >= 0";
  } else if (!(hf_cutoff_hz > 0.0) || !std::isfinite(hf_cutoff_hz)) {
    s << "metrics.hf_cutoff_hz: " << hf_cutoff_hz << ": must be > 0";
  } else {
    return true;
  }
  if (why) *why = s.str();
  return false;
}

namespace {
// Smallest 2^a 3^b 5^c >= n: KissFFT is fast for these; a length with a
// large prime factor (8334 = 2 * 3^2 * 463) costs ten times more.
std::size_t smooth_length(std::size_t n) {
  for (std::size_t m = n;; ++m) {
    std::size_t r = m;
    for (std::size_t p : {2u, 3u, 5u})
      while (r % p == 0) r /= p;
    if (r == 1) return m;
  }
}

double hf_share(const std::vector<double>& x, double fs, double fc) {
  if (x.size() < 4) return 0.0;
  double mean = 0.0;
  for (double v : x) mean += v;
  mean /= static_cast<double>(x.size());
  // Mean removed, zero-padded to a smooth length (the frequency grid is
  // k fs / N of the padded length).
  const std::size_t N = smooth_length(x.size());
  std::vector<double> xc(N, 0.0);
  for (std::size_t i = 0; i < x.size(); ++i) xc[i] = x[i] - mean;
  Eigen::FFT<double> fft;
  std::vector<std::complex<double>> X;
  fft.fwd(X, xc);
  double total = 0.0, high = 0.0;
  for (std::size_t k = 1; k <= N / 2; ++k) {
    const double f = static_cast<double>(k) * fs / static_cast<double>(N);
    const double p = std::norm(X[k]);
    total += p;
    if (f > fc) high += p;
  }
  return total > 0.0 ? high / total : 0.0;
}
}  // namespace

Vec run_bound(const Trace& trace) {
  Vec b = Vec::Zero(trace.n);
  for (const Sample& s : trace.samples) b = b.cwiseMax(s.f.cwiseAbs());
  for (const Event& e : trace.events)
    if (e.f_plus.size() == b.size()) b = b.cwiseMax(e.f_plus.cwiseAbs());
  return b;
}

Metrics compute_metrics(const Trace& tr, double gamma, double eps, const MetricsOptions& opt) {
  Metrics m;
  const int n = tr.n;
  const std::size_t K = tr.samples.size();
  if (K == 0) return m;
  const double T = tr.samples.back().t - tr.samples.front().t;
  const double fs = K > 1 ? (K - 1) / T : 1.0;
  m.duration_s = T;
  // Settled mask: leave out [t_event, t_event + window) for every event.
  std::vector<char> settled(K, 1);
  for (const Event& ev : tr.events) {  // events are in time order, samples too
    if (ev.kind == EventKind::constraint_switch) ++m.switch_count;
    else ++m.reference_event_count;
    auto it = std::lower_bound(tr.samples.begin(), tr.samples.end(), ev.t,
                               [](const Sample& s, double t) { return s.t < t; });
    for (; it != tr.samples.end() && it->t < ev.t + opt.settle_window_s; ++it) settled[it - tr.samples.begin()] = 0;
  }
  std::size_t nset = 0;
  for (char c : settled) nset += c;
  m.settled_share = static_cast<double>(nset) / K;

  auto resize = [n](std::vector<double>& v) { v.assign(n, 0.0); };
  for (auto* v : {&m.e_rms, &m.e_max, &m.e_rms_settled, &m.e_max_settled, &m.tv_tau, &m.hf_power_share, &m.switch_rate,
                  &m.tau_rms, &m.tau_max, &m.f_max, &m.ub_held_share})
    resize(*v);
  m.ub_t_enter.assign(n, -1.0);
  m.ee_rms.assign(2, 0.0);
  m.ee_max.assign(2, 0.0);
  m.ee_rms_settled.assign(2, 0.0);
  std::vector<std::size_t> ub_count(n, 0), ub_ok(n, 0);
  for (std::size_t k = 0; k < K; ++k) {
    const Sample& s = tr.samples[k];
    const Vec2 ee = s.p - s.pd;
    for (int a = 0; a < 2; ++a) {
      m.ee_rms[a] += ee[a] * ee[a];
      m.ee_max[a] = std::max(m.ee_max[a], std::abs(ee[a]));
      if (settled[k]) m.ee_rms_settled[a] += ee[a] * ee[a];
    }
    m.constraint_residual_max = std::max(m.constraint_residual_max, s.phi);
    for (int i = 0; i < n; ++i) {
      const double e = std::abs(s.e[i]);
      m.e_rms[i] += e * e;
      m.e_max[i] = std::max(m.e_max[i], e);
      if (settled[k]) {
        m.e_rms_settled[i] += e * e;
        m.e_max_settled[i] = std::max(m.e_max_settled[i], e);
      }
      m.tau_rms[i] += s.tau[i] * s.tau[i];
      m.tau_max[i] = std::max(m.tau_max[i], std::abs(s.tau[i]));
      if (k + 1 < K) {
        m.tv_tau[i] += std::abs(tr.samples[k + 1].tau[i] - s.tau[i]);
        if (sgn(tr.samples[k + 1].se_meas[i]) != sgn(s.se_meas[i])) m.switch_rate[i] += 1.0;
      }
      if (m.ub_t_enter[i] < 0.0 && std::abs(s.s[i]) <= eps) m.ub_t_enter[i] = s.t;
      if (m.ub_t_enter[i] >= 0.0 && settled[k]) {
        ++ub_count[i];
        if (e <= eps / gamma && std::abs(s.de[i]) <= 2.0 * eps) ++ub_ok[i];
      }
    }
  }
  const Vec bound = run_bound(tr);
  m.f_max.assign(bound.data(), bound.data() + n);
  const double dK = static_cast<double>(K), dS = std::max<double>(1.0, static_cast<double>(nset));
  for (int a = 0; a < 2; ++a) {
    m.ee_rms[a] = std::sqrt(m.ee_rms[a] / dK);
    m.ee_rms_settled[a] = std::sqrt(m.ee_rms_settled[a] / dS);
  }
  for (int i = 0; i < n; ++i) {
    m.e_rms[i] = std::sqrt(m.e_rms[i] / dK);
    m.e_rms_settled[i] = std::sqrt(m.e_rms_settled[i] / dS);
    m.tau_rms[i] = std::sqrt(m.tau_rms[i] / dK);
    m.tv_tau[i] /= T;
    m.switch_rate[i] /= T;
    m.ub_held_share[i] = ub_count[i] ? static_cast<double>(ub_ok[i]) / ub_count[i] : 0.0;
    std::vector<double> x(K);
    for (std::size_t k = 0; k < K; ++k) x[k] = tr.samples[k].tau[i];
    m.hf_power_share[i] = hf_share(x, fs, opt.hf_cutoff_hz);
  }
  return m;
}

}  // namespace switchtune
