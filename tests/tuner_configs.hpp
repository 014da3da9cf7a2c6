#pragma once
// Random --tune/--fix/--bounds configurations of the tuner and a synthetic
// trade-off, shared by the in-process properties of the tuner's answer
// (test_tuner.cpp) and the command line's (test_cli_tuner.cpp).
#include <cmath>
#include <cstdint>
#include <map>
#include <random>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "switchtune/tuning/pareto.hpp"
#include "switchtune/tuning/tuner.hpp"

namespace {

using namespace switchtune;
using namespace switchtune::tuning;
// A trade-off with a failing corner: tracking improves with gamma and kd and
// worsens with epsilon; chatter grows with gamma and kd and falls with
// epsilon; eta and MB shift both a little. gamma > 80 with epsilon < 3e-4 fails
// with a detailed message (as a simulation that went NaN would).
inline EvalFn tradeoff() {
  return [](const Gains& g, EvalRecord& r, Residuals* res) {
    if (g.gamma > 80.0 && g.epsilon < 3e-4) {
      r.status = "nan_state";
      r.reason = "state is NaN at t = 0.1234 s (joint 2), gamma " + num(g.gamma);
      return;
    }
    const double mb = g.mb.empty() ? 0.0 : g.mb[0];
    const double track = (1.0 + 30.0 * g.epsilon) / (g.gamma * std::pow(g.kd, 0.3)) * (1.0 + 0.01 * std::log1p(g.eta)) + 1e-4 * mb;
    const double chatter = std::sqrt(g.gamma) * std::pow(g.kd, 0.2) * (1.0 + 1e-3 / g.epsilon) * (1.0 + 0.002 * mb);
    r.status = "ok";
    r.metrics.e_rms_settled = {track, 0.5 * track};
    r.metrics.tv_tau = {chatter, 0.25 * chatter};
    r.metrics.hf_power_share = {0.0, 0.0};
    r.metrics.switch_rate = {0.0, 0.0};
    r.metrics.tau_max = {g.kd, 0.5 * g.kd};
    r.metrics.f_max = {1.0, 1.0};
    if (res) {
      res->tracking = {track, 0.5 * track};
      res->torque_increments = {chatter};
    }
  };
}

struct Config {
  std::vector<std::string> tune;                 // free parameters
  std::map<std::string, double> fixed;           // name -> value (every other parameter)
  std::map<std::string, std::pair<double, double>> bounds;  // free name -> [lo, hi]
  std::string text;                              // for messages
};

/// The default bounds (ParameterSpace::standard), restated here on purpose.
inline std::pair<double, double> default_bounds(const std::string& p) {
  if (p == "gamma") return {1.0, 100.0};
  if (p == "epsilon") return {1e-4, 0.1};
  if (p == "kd") return {1.0, 100.0};
  if (p == "eta") return {0.01, 100.0};
  return {0.0, 50.0};
}

/// A random configuration: which of gamma, epsilon, kd, eta, mb are tuned (at
/// least one), bounds narrowed at random, the rest fixed at a random value
/// inside the default range or at the paper's.
inline Config random_config(std::mt19937_64& rng) {
  const std::vector<std::string> names{"gamma", "epsilon", "kd", "eta", "mb"};
  const std::map<std::string, double> paper{{"gamma", 10.0}, {"epsilon", 0.01}, {"kd", 30.0}, {"eta", 1.0}, {"mb", 0.2}};
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Config c;
  while (c.tune.empty())
    for (const auto& n : names)
      if (u(rng) < 0.45) c.tune.push_back(n);
  for (const auto& n : names) {
    auto [lo, hi] = default_bounds(n);
    const bool log = n != "mb";
    auto at = [&](double f) { return log ? std::pow(10.0, std::log10(lo) + f * (std::log10(hi) - std::log10(lo))) : lo + f * (hi - lo); };
    const bool free = std::find(c.tune.begin(), c.tune.end(), n) != c.tune.end();
    if (free) {
      if (u(rng) < 0.6) {
        double a = u(rng), b = u(rng);
        if (a > b) std::swap(a, b);
        if (b - a < 0.1) b = std::min(1.0, a + 0.1), a = b - 0.1;
        c.bounds[n] = {at(a), at(b)};
      }
    } else {
      c.fixed[n] = u(rng) < 0.5 ? paper.at(n) : at(u(rng));
    }
  }
  std::ostringstream s;
  s << "--tune";
  for (const auto& t : c.tune) s << " " << t;
  for (const auto& [n, b] : c.bounds) s << " --bounds " << n << "=" << num(b.first) << ":" << num(b.second);
  for (const auto& [n, v] : c.fixed) s << " --fix " << n << "=" << num(v);
  c.text = s.str();
  return c;
}

inline ParameterSpace space_of(const Config& c) {
  ParameterSpace sp = ParameterSpace::standard(Gains{}, false);
  for (const auto& [n, b] : c.bounds) sp.set_bounds(n, b.first, b.second);
  for (const auto& [n, v] : c.fixed) sp.fix(n, v);
  return sp;
}

/// In the space of `c`: an independent statement of ParameterSpace::contains.
inline bool in_config(const Config& c, const Gains& g) {
  auto value = [&](const std::string& n) { return n == "gamma" ? g.gamma : n == "epsilon" ? g.epsilon : n == "kd" ? g.kd : n == "eta" ? g.eta : g.mb[0]; };
  if (g.mb.size() != 2 || g.mb[0] != g.mb[1]) return false;
  for (const std::string n : {"gamma", "epsilon", "kd", "eta", "mb"}) {
    if (auto f = c.fixed.find(n); f != c.fixed.end()) {
      if (value(n) != f->second) return false;
      continue;
    }
    const auto b = c.bounds.count(n) ? c.bounds.at(n) : default_bounds(n);
    if (!(value(n) >= b.first && value(n) <= b.second)) return false;
  }
  return true;
}

/// Indices of the non-dominated rows (finite track and chatter) among `ok`,
/// by brute force.
inline std::set<std::size_t> brute_front(const std::vector<Point2>& p, const std::vector<bool>& ok) {
  std::set<std::size_t> out;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (!ok[i] || !std::isfinite(p[i].track) || !std::isfinite(p[i].chatter)) continue;
    bool dom = false, dup = false;
    for (std::size_t j = 0; j < p.size() && !dom; ++j) {
      if (j == i || !ok[j] || !std::isfinite(p[j].track) || !std::isfinite(p[j].chatter)) continue;
      const bool le = p[j].track <= p[i].track && p[j].chatter <= p[i].chatter;
      dom = le && (p[j].track < p[i].track || p[j].chatter < p[i].chatter);
      dup = dup || (j < i && p[j].track == p[i].track && p[j].chatter == p[i].chatter);
    }
    if (!dom && !dup) out.insert(i);
  }
  return out;
}

inline TunerOptions options_of(const Config& c, std::uint64_t seed) {
  TunerOptions o;
  o.space = space_of(c);
  Gains paper;  // the scenario's own gains: the normalisers (may be outside the space)
  o.reference_gains = paper;
  o.max_evals = 60;
  o.grid_n = 5;
  o.sweep_n = 4;
  o.seed = seed;
  o.threads = 2;
  o.local_starts = 2;
  o.epsilon_constraint_runs = 2;
  return o;
}

}  // namespace
