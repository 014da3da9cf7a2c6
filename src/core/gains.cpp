#include "switchtune/core/gains.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace switchtune {

Gains Gains::of(const ControllerParameters& p) {
  Gains g;
  g.gamma = p.gamma;
  g.epsilon = p.epsilon;
  g.kd = p.kd;
  g.eta = p.eta;
  g.mb = p.mb;
  return g;
}

ControllerParameters Gains::apply_to(ControllerParameters p) const {
  p.gamma = gamma;
  p.epsilon = epsilon;
  p.kd = kd;
  p.eta = eta;
  p.mb = mb;
  // Bhat(0) must stay in [0, MB]: a smaller MB clips it.
  for (std::size_t i = 0; i < p.bhat0.size() && i < mb.size(); ++i) p.bhat0[i] = std::min(p.bhat0[i], mb[i]);
  return p;
}

std::string_view violated_rule(const GainField& f, double v) {
  switch (f.rule) {
    case GainRule::positive:
      if (!(v > 0.0)) return "must be > 0";
      if (!(v <= kMaxGain)) return "must be <= 1e9";
      return {};
    case GainRule::any_sign:
      return std::abs(v) <= kMaxGain ? std::string_view{} : "must be in [-1e9, 1e9]";
    case GainRule::nonnegative:
      return v >= 0.0 && v <= kMaxGain ? std::string_view{} : "must be in [0, 1e9]";
  }
  return "unknown rule";
}

double GainParameter::get(const Gains& g) const {
  if (!field->per_joint()) return g.*(field->member);
  if (joint >= 0) return g.mb[static_cast<std::size_t>(joint)];
  return g.mb.empty() ? std::numeric_limits<double>::quiet_NaN() : *std::max_element(g.mb.begin(), g.mb.end());
}

void GainParameter::set(Gains& g, double v) const {
  if (!field->per_joint()) g.*(field->member) = v;
  else if (joint >= 0) g.mb[static_cast<std::size_t>(joint)] = v;
  else std::fill(g.mb.begin(), g.mb.end(), v);
}

std::optional<GainParameter> gain_parameter(std::string_view name, int joints) {
  for (const GainField& f : kGainFields) {
    if (name == f.name) return GainParameter{&f, -1};
    if (f.per_joint() && name.substr(0, f.name.size()) == f.name) {
      const std::string_view k = name.substr(f.name.size());
      if (k.empty() || k.size() > 4 || k[0] == '0' ||
          !std::all_of(k.begin(), k.end(), [](char c) { return c >= '0' && c <= '9'; }))
        continue;
      const int joint = std::stoi(std::string(k));
      if (joint >= 1 && joint <= joints) return GainParameter{&f, joint - 1};
    }
  }
  return std::nullopt;
}

bool gains_valid(const Gains& g, int joints, std::string* why) {
  auto fmt = [](double v) {
    std::ostringstream s;
    s.precision(10);
    s << v;
    return s.str();
  };
  for (const GainField& f : kGainFields) {
    if (!f.per_joint()) {
      const std::string_view rule = violated_rule(f, g.*(f.member));
      if (rule.empty()) continue;
      if (why) *why = std::string(f.name) + ": " + fmt(g.*(f.member)) + ": " + std::string(rule);
      return false;
    }
    if (static_cast<int>(g.mb.size()) != joints) {
      if (why) *why = std::string(f.name) + ": needs " + std::to_string(joints) + " entries (one per joint), got " + std::to_string(g.mb.size());
      return false;
    }
    for (int i = 0; i < joints; ++i) {
      const std::string_view rule = violated_rule(f, g.mb[static_cast<std::size_t>(i)]);
      if (rule.empty()) continue;
      if (why) *why = std::string(f.name) + std::to_string(i + 1) + ": " + fmt(g.mb[static_cast<std::size_t>(i)]) + ": " + std::string(rule);
      return false;
    }
  }
  return true;
}

}  // namespace switchtune
