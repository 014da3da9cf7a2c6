#pragma once
/// @file verdict.hpp
/// The verifier's verdict and the names of its checks, as values that travel
/// between modules (the verifier gives them, the tuner ranks and reports them,
/// reproduce reads them back); text only when written or read.

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace switchtune {

enum class Verdict { verified, violated, inconclusive };

/// "VERIFIED", "VIOLATED", "INCONCLUSIVE": the verdict as every output writes it.
constexpr std::string_view to_string(Verdict v) {
  switch (v) {
    case Verdict::verified: return "VERIFIED";
    case Verdict::violated: return "VIOLATED";
    case Verdict::inconclusive: return "INCONCLUSIVE";
  }
  return "?";
}

/// The verdict `to_string` writes as `text`; nullopt for any other text.
constexpr std::optional<Verdict> parse_verdict(std::string_view text) {
  for (Verdict v : {Verdict::verified, Verdict::violated, Verdict::inconclusive})
    if (to_string(v) == text) return v;
  return std::nullopt;
}

/// The verifier's checks (docs/verification.md): four on each simulated
/// trajectory, six on the assumptions of the theorems. The order is the order
/// in which a report lists the violated ones.
enum class Check {
  switch_delta_v,          ///< V does not rise across a constraint switch
  flow_rise,               ///< V's flow share between events does not rise
  vdot_bound,              ///< the flow share plus kd*int(s_eps's_eps) does not rise (sampled dV/dt <= -kd s_eps's_eps)
  switch_sequence,         ///< V just after successive switches does not rise
  mb_ge_bound,             ///< MB_i >= B_i, the largest constraint-force bound
  kd_nonnegative,          ///< kd >= 0
  ultimate_bound,          ///< inside the layer |s_i| <= eps, Theorem 3's envelope on q~ and q~' holds
  reference_continuity,    ///< the reference's joint velocity has no jump
  plant_model_p1_p2,       ///< the plant's M is SPD and M' - 2C skew (P1, P2)
  controller_model_p1_p2,  ///< the same for the controller's model
};

inline constexpr std::array<Check, 10> kChecks = {
    Check::switch_delta_v, Check::flow_rise,      Check::vdot_bound,           Check::switch_sequence,   Check::mb_ge_bound,
    Check::kd_nonnegative, Check::ultimate_bound, Check::reference_continuity, Check::plant_model_p1_p2, Check::controller_model_p1_p2};

/// The check's name as every output writes it ("switch_delta_v", ...).
constexpr std::string_view to_string(Check c) {
  switch (c) {
    case Check::switch_delta_v: return "switch_delta_v";
    case Check::flow_rise: return "flow_rise";
    case Check::vdot_bound: return "vdot_bound";
    case Check::switch_sequence: return "switch_sequence";
    case Check::mb_ge_bound: return "mb_ge_bound";
    case Check::kd_nonnegative: return "kd_nonnegative";
    case Check::ultimate_bound: return "ultimate_bound";
    case Check::reference_continuity: return "reference_continuity";
    case Check::plant_model_p1_p2: return "plant_model_p1_p2";
    case Check::controller_model_p1_p2: return "controller_model_p1_p2";
  }
  return "?";
}

/// The check `to_string` names `text`; nullopt for any other text.
constexpr std::optional<Check> parse_check(std::string_view text) {
  for (Check c : kChecks)
    if (to_string(c) == text) return c;
  return std::nullopt;
}

/// The checks' names, in the given order.
inline std::vector<std::string> check_names(const std::vector<Check>& checks) {
  std::vector<std::string> names;
  for (Check c : checks) names.emplace_back(to_string(c));
  return names;
}

/// The checks' names joined by `sep`, in the given order ("" for none).
inline std::string joined(const std::vector<Check>& checks, std::string_view sep) {
  std::string s;
  for (std::size_t i = 0; i < checks.size(); ++i) (s += i ? sep : "") += to_string(checks[i]);
  return s;
}

}  // namespace switchtune
