#include "switchtune/core/metrics.hpp"

#include <unsupported/Eigen/FFT>

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <sstream>

#include "switchtune/core/controller.hpp"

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

// Shortest stretch whose spectrum can tell power below the cut-off from power
// above it: the cut-off must lie at least kMinCutoffBins bins (of the stretch's
// own resolution fs / len) above DC. A Hann window's main lobe spans 2 bins
// either side and its side lobes fall off as 1/k^3 in amplitude (1e-6 of the
// power at 8 bins), so a slow component cannot leak across a cut-off 8 bins
// away; in a shorter stretch it would, whatever the signal.
constexpr double kMinCutoffBins = 8.0;

// Power of one settled stretch, total and above fc. The stretch is detrended
// (its least-squares line removed: a stretch of a slow torque is a piece of a
// ramp, and the jump between its ends would spread over every bin), tapered
// with a Hann window (the stretch's ends go to zero smoothly, so what is left
// of the slow motion stays at low frequencies), zero-padded to a smooth length
// N (the frequency grid is k fs / N) and transformed. One-sided power by
// Parseval: |X_k|^2 / N, counted twice for 0 < k < N/2 (for the mirrored bin
// N - k), once for DC and, if N is even, for the Nyquist bin N/2; so the total
// is the tapered stretch's energy and stretches of different lengths add up
// with their own weight. Stretches too short to resolve the cut-off
// (kMinCutoffBins) are left out of both sums.
void stretch_power(const double* x, std::size_t len, double fs, double fc, Eigen::FFT<double>& fft, double& total,
                   double& high) {
  if (len < 4 || static_cast<double>(len) < kMinCutoffBins * fs / fc) return;
  const double L = static_cast<double>(len), jm = 0.5 * (L - 1.0);
  double mean = 0.0;
  for (std::size_t j = 0; j < len; ++j) mean += x[j];
  mean /= L;
  double sxy = 0.0, sxx = 0.0;
  for (std::size_t j = 0; j < len; ++j) {
    const double d = static_cast<double>(j) - jm;
    sxy += d * (x[j] - mean);
    sxx += d * d;
  }
  const double slope = sxy / sxx;
  const std::size_t N = smooth_length(len);
  std::vector<double> xc(N, 0.0);
  const double two_pi = 2.0 * std::acos(-1.0);
  for (std::size_t j = 0; j < len; ++j) {
    const double d = static_cast<double>(j) - jm;
    const double hann = 0.5 * (1.0 - std::cos(two_pi * static_cast<double>(j) / (L - 1.0)));
    xc[j] = hann * (x[j] - mean - slope * d);
  }
  std::vector<std::complex<double>> X;
  fft.fwd(X, xc);
  for (std::size_t k = 0; k <= N / 2; ++k) {
    const double f = static_cast<double>(k) * fs / static_cast<double>(N);
    const double weight = (k == 0 || 2 * k == N) ? 1.0 : 2.0;
    const double p = weight * std::norm(X[k]) / static_cast<double>(N);
    total += p;
    if (f > fc) high += p;
  }
}
}  // namespace

Vec run_bound(const Trace& trace) {
  Vec b = Vec::Zero(trace.n);
  for (const Sample& s : trace.samples) b = b.cwiseMax(s.f.cwiseAbs());
  for (const Event& e : trace.events)
    if (e.f_plus.size() == b.size()) b = b.cwiseMax(e.f_plus.cwiseAbs());
  return b;
}

MetricsAccumulator::MetricsAccumulator(int n, int task_dim, double gamma, double epsilon, double control_rate_hz,
                                       const MetricsOptions& opt, std::vector<double> window_starts)
    : n_(n), d_(task_dim), gamma_(gamma), eps_(epsilon), rate_(control_rate_hz), opt_(opt), starts_(std::move(window_starts)),
      min_dist_(std::numeric_limits<double>::quiet_NaN()) {
  starts_.push_back(0.0);
  std::sort(starts_.begin(), starts_.end());
  for (auto* v : {&e2_, &e2s_, &emax_, &emaxs_, &tv_set_, &tv_ev_, &sw_set_, &sw_ev_, &tau2_, &taumax_, &fmax_})
    v->assign(n, 0.0);
  ub_enter_.assign(n, -1.0);
  ub_te_.assign(n, -1.0);
  ub_e0_.assign(n, 0.0);
  ub_excess_.assign(n, -std::numeric_limits<double>::infinity());
  ub_excess_t_.assign(n, -1.0);
  ub_count_.assign(n, 0);
  ub_ok_.assign(n, 0);
  tau_settled_.assign(n, {});
}

bool MetricsAccumulator::settled(double t) const {
  // Samples come in time order: the cursor points at the last window start <= t.
  if (cursor_ > 0 && starts_[cursor_ - 1] > t) cursor_ = 0;
  while (cursor_ < starts_.size() && starts_[cursor_] <= t) ++cursor_;
  if (cursor_ == 0) return true;
  return !(t < starts_[cursor_ - 1] + opt_.settle_window_s);
}

void MetricsAccumulator::add_sample(const Sample& s) {
  const bool set = settled(s.t);
  if (K_ == 0) t_first_ = s.t;
  t_last_ = s.t;
  ++K_;
  // Entry by entry (exact whatever the vector type): the per-axis sums of the planar case are those of Vec2.
  const TaskVec ee = s.p - s.pd;
  for (int a = 0; a < d_; ++a) {
    ee2_[a] += ee[a] * ee[a];
    eemax_[a] = std::max(eemax_[a], std::abs(ee[a]));
    if (set) ee2s_[a] += ee[a] * ee[a];
  }
  phi_max_ = std::max(phi_max_, s.phi);
  const bool pair_settled = have_prev_ && set && prev_settled_;
  for (int i = 0; i < n_; ++i) {
    const double e = std::abs(s.e[i]);
    e2_[i] += e * e;
    emax_[i] = std::max(emax_[i], e);
    if (set) {
      e2s_[i] += e * e;
      emaxs_[i] = std::max(emaxs_[i], e);
    }
    tau2_[i] += s.tau[i] * s.tau[i];
    taumax_[i] = std::max(taumax_[i], std::abs(s.tau[i]));
    fmax_[i] = std::max(fmax_[i], std::abs(s.f[i]));
    if (have_prev_) {
      const double dtau = std::abs(s.tau[i] - prev_tau_[i]);
      const double flip = (sgn(s.se_meas[i]) != sgn(prev_se_[i])) ? 1.0 : 0.0;
      (pair_settled ? tv_set_ : tv_ev_)[i] += dtau;
      (pair_settled ? sw_set_ : sw_ev_)[i] += flip;
    }
    ultimate_bound(i, s.t, e, std::abs(s.de[i]), std::abs(s.s[i]));
    if (set) tau_settled_[i].push_back(s.tau[i]);
  }
  if (have_prev_) ++(pair_settled ? pairs_set_ : pairs_ev_);
  if (set) {
    if (!(have_prev_ && prev_settled_)) stretch_start_.push_back(nset_);
    ++nset_;
  }
  event_since_sample_ = false;
  prev_tau_ = s.tau;
  prev_se_ = s.se_meas;
  prev_settled_ = set;
  have_prev_ = true;
}

// Theorem 3's envelope (SPEC section 5). Inside the layer, from a time t_e
// on: q~' = -gamma q~ + s with |s| <= eps gives
//   |q~(t)| <= |q~(t_e)| exp(-gamma (t - t_e)) + eps/gamma  and  |q~'| <= gamma |q~| + eps.
// t_e is the first sample of each run of samples with |s_i| <= eps; a sample
// outside the layer ends the run, and so does any event (an impact or a
// reference vertex makes s jump between two samples, where it is not seen).
void MetricsAccumulator::ultimate_bound(int i, double t, double e, double de, double s_abs) {
  if (!(s_abs <= eps_)) {
    ub_te_[i] = -1.0;
    return;
  }
  if (ub_enter_[i] < 0.0) ub_enter_[i] = t;
  if (ub_te_[i] < 0.0 || event_since_sample_) {
    ub_te_[i] = t;
    ub_e0_[i] = e;
  }
  const double limit = eps_ / gamma_;
  const double envelope = ub_e0_[i] * std::exp(-gamma_ * (t - ub_te_[i])) + limit;
  const double excess = e - envelope;
  const double rate_excess = de - (gamma_ * e + eps_);
  ++ub_count_[i];
  if (excess <= kUltimateBoundTolerance * limit && rate_excess <= kUltimateBoundTolerance * eps_) ++ub_ok_[i];
  if (excess > ub_excess_[i]) {
    ub_excess_[i] = excess;
    ub_excess_t_[i] = t;
  }
}

void MetricsAccumulator::add_event(const Event& e) {
  event_since_sample_ = true;
  if (e.kind == EventKind::reference) {
    ++ref_events_;
    return;
  }
  ++switches_;
  for (int i = 0; i < n_ && i < e.f_plus.size(); ++i) fmax_[i] = std::max(fmax_[i], std::abs(e.f_plus[i]));
  if (rate_ > 0.0) {
    const double tk = std::round(e.t * rate_) / rate_;
    const double d = std::abs(e.t - tk);
    if (std::isnan(min_dist_) || d < min_dist_) min_dist_ = d;
  }
}

Metrics MetricsAccumulator::finish() const {
  Metrics m;
  const int n = n_;
  auto resize = [n](std::vector<double>& v) { v.assign(n, 0.0); };
  for (auto* v : {&m.e_rms, &m.e_max, &m.e_rms_settled, &m.e_max_settled, &m.tv_tau, &m.hf_power_share, &m.switch_rate,
                  &m.tv_tau_events, &m.tv_tau_event_share, &m.switch_rate_events, &m.tv_tau_total, &m.tau_rms,
                  &m.tau_max, &m.f_max, &m.ub_held_share})
    resize(*v);
  m.ub_t_enter.assign(n, -1.0);
  m.ub_excess.assign(n, std::nan(""));
  m.ub_excess_t.assign(n, -1.0);
  m.ee_rms.assign(d_, 0.0);
  m.ee_max.assign(d_, 0.0);
  m.ee_rms_settled.assign(d_, 0.0);
  m.switch_count = switches_;
  m.reference_event_count = ref_events_;
  m.min_switch_sample_distance_s = min_dist_;
  if (K_ == 0) return m;
  const double T = t_last_ - t_first_;
  const double ts = K_ > 1 ? T / static_cast<double>(K_ - 1) : 0.0;
  const double fs = ts > 0.0 ? 1.0 / ts : 1.0;
  m.duration_s = T;
  m.settled_share = static_cast<double>(nset_) / static_cast<double>(K_);
  m.constraint_residual_max = phi_max_;
  const double dK = static_cast<double>(K_), dS = std::max<double>(1.0, static_cast<double>(nset_));
  const double t_set = static_cast<double>(pairs_set_) * ts, t_ev = static_cast<double>(pairs_ev_) * ts;
  auto per_s = [](double sum, double t) { return t > 0.0 ? sum / t : 0.0; };
  for (int a = 0; a < d_; ++a) {
    m.ee_rms[a] = std::sqrt(ee2_[a] / dK);
    m.ee_max[a] = eemax_[a];
    m.ee_rms_settled[a] = std::sqrt(ee2s_[a] / dS);
  }
  Eigen::FFT<double> fft;
  for (int i = 0; i < n; ++i) {
    m.e_rms[i] = std::sqrt(e2_[i] / dK);
    m.e_max[i] = emax_[i];
    m.e_rms_settled[i] = std::sqrt(e2s_[i] / dS);
    m.e_max_settled[i] = emaxs_[i];
    m.tau_rms[i] = std::sqrt(tau2_[i] / dK);
    m.tau_max[i] = taumax_[i];
    m.f_max[i] = fmax_[i];
    m.tv_tau[i] = per_s(tv_set_[i], t_set);
    m.tv_tau_events[i] = per_s(tv_ev_[i], t_ev);
    m.tv_tau_total[i] = per_s(tv_set_[i] + tv_ev_[i], T);
    const double tv_all = tv_set_[i] + tv_ev_[i];
    m.tv_tau_event_share[i] = tv_all > 0.0 ? tv_ev_[i] / tv_all : 0.0;
    m.switch_rate[i] = per_s(sw_set_[i], t_set);
    m.switch_rate_events[i] = per_s(sw_ev_[i], t_ev);
    m.ub_t_enter[i] = ub_enter_[i];
    m.ub_held_share[i] = ub_count_[i] ? static_cast<double>(ub_ok_[i]) / static_cast<double>(ub_count_[i]) : 0.0;
    m.ub_excess[i] = ub_count_[i] ? ub_excess_[i] : std::nan("");
    m.ub_excess_t[i] = ub_count_[i] ? ub_excess_t_[i] : -1.0;
    double total = 0.0, high = 0.0;
    const std::vector<double>& x = tau_settled_[i];
    for (std::size_t j = 0; j < stretch_start_.size(); ++j) {
      const std::size_t b = stretch_start_[j], e = (j + 1 < stretch_start_.size()) ? stretch_start_[j + 1] : x.size();
      stretch_power(x.data() + b, e - b, fs, opt_.hf_cutoff_hz, fft, total, high);
    }
    m.hf_power_share[i] = total > 0.0 ? high / total : 0.0;
  }
  return m;
}

Metrics compute_metrics(const Trace& tr, double gamma, double eps, const MetricsOptions& opt, double control_rate_hz) {
  std::vector<double> starts;
  for (const Event& ev : tr.events)
    if (ev.kind == EventKind::reference) starts.push_back(ev.t);
  double rate = control_rate_hz;
  if (!(rate > 0.0) && tr.samples.size() > 1)
    rate = static_cast<double>(tr.samples.size() - 1) / (tr.samples.back().t - tr.samples.front().t);
  MetricsAccumulator acc(tr.n, tr.d, gamma, eps, rate, opt, std::move(starts));
  // In time order, as the simulator streams them: an event between two
  // samples (t_k < t_e <= t_k+1) comes before sample k+1.
  std::vector<const Event*> events;
  for (const Event& e : tr.events) events.push_back(&e);
  std::stable_sort(events.begin(), events.end(), [](const Event* a, const Event* b) { return a->t < b->t; });
  std::size_t ev = 0;
  for (const Sample& s : tr.samples) {
    for (; ev < events.size() && events[ev]->t <= s.t; ++ev) acc.add_event(*events[ev]);
    acc.add_sample(s);
  }
  for (; ev < events.size(); ++ev) acc.add_event(*events[ev]);
  return acc.finish();
}

namespace {

// Metrics has exactly the table's members: a structured binding of another count does not compile.
[[maybe_unused]] void every_member_is_in_the_table(const Metrics& m) {
  [[maybe_unused]] const auto& [a1, a2, a3, a4, a5, a6, a7, a8, a9, a10, a11, a12, a13, a14, a15, a16, a17, a18, a19, a20, a21, a22, a23, a24,
               a25, a26, a27, a28] = m;
}
static_assert(std::size(kMetricFields) == 28, "a Metrics member without its row in kMetricFields (or a row too many)");

// One vector field over the runs, element by element; `pick(out, run value)` -> whether the run's value wins.
template <class Pick>
void combine_vector(Metrics& m, const std::vector<Metrics>& runs, const MetricField& f, Pick pick) {
  std::vector<double>& out = m.*f.vec;
  for (std::size_t i = 0; i < out.size(); ++i)
    for (const Metrics& r : runs)
      if (pick(out[i], (r.*f.vec)[i])) out[i] = (r.*f.vec)[i];
}

void combine_mean(Metrics& m, const std::vector<Metrics>& runs, const MetricField& f) {
  const double P = static_cast<double>(runs.size());
  if (f.is_vector()) {
    std::vector<double>& out = m.*f.vec;
    for (std::size_t i = 0; i < out.size(); ++i) {
      double s = 0.0;
      for (const Metrics& r : runs) s += (r.*f.vec)[i];
      out[i] = s / P;
    }
    return;
  }
  double s = 0.0;
  for (const Metrics& r : runs) s += r.*f.real;
  m.*f.real = s / P;
}

void combine_largest(Metrics& m, const std::vector<Metrics>& runs, const MetricField& f) {
  if (f.is_vector()) return combine_vector(m, runs, f, [](double cur, double v) { return v > cur; });
  for (const Metrics& r : runs) {
    if (f.real) m.*f.real = std::max(m.*f.real, r.*f.real);
    else m.*f.count = std::max(m.*f.count, r.*f.count);
  }
}

// The largest envelope excess of any run, with its time (the field after it
// in the table); NaN (nothing in the layer) in every run stays NaN.
void combine_excess(Metrics& m, const std::vector<Metrics>& runs, const MetricField& f, const MetricField& time) {
  std::vector<double>& out = m.*f.vec;
  for (std::size_t i = 0; i < out.size(); ++i)
    for (const Metrics& r : runs)
      if (!std::isnan((r.*f.vec)[i]) && (std::isnan(out[i]) || (r.*f.vec)[i] > out[i])) {
        out[i] = (r.*f.vec)[i];
        (m.*time.vec)[i] = (r.*time.vec)[i];
      }
}

}  // namespace

Metrics combine_phases(const std::vector<Metrics>& runs) {
  Metrics m = runs.front();
  for (std::size_t k = 0; k < std::size(kMetricFields); ++k) {
    const MetricField& f = kMetricFields[k];
    switch (f.combine) {
      case MetricCombine::mean: combine_mean(m, runs, f); break;
      case MetricCombine::largest: combine_largest(m, runs, f); break;
      case MetricCombine::first: break;
      case MetricCombine::smallest_known:
        for (const Metrics& r : runs)
          if (!std::isnan(r.*f.real) && (std::isnan(m.*f.real) || r.*f.real < m.*f.real)) m.*f.real = r.*f.real;
        break;
      case MetricCombine::latest_entry:  // -1 (never) in any run means never
        combine_vector(m, runs, f, [](double cur, double v) { return cur >= 0.0 && (v < 0.0 || v > cur); });
        break;
      case MetricCombine::largest_excess: combine_excess(m, runs, f, kMetricFields[k + 1]); break;
      case MetricCombine::excess_time: break;  // set with its excess
      case MetricCombine::run_count: m.*f.count = static_cast<int>(runs.size()); break;
    }
  }
  return m;
}

}  // namespace switchtune
