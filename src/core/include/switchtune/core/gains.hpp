#pragma once
/// @file gains.hpp
/// The controller gains a tuner varies, and the one table of them: each
/// gain's scenario key, unit, validity rule, the tuner's default search range
/// and scaling, and where it lives in `Gains`. The parameter space, the record
/// cache key, the CSV columns and the gains files are all driven by the table.

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "switchtune/core/controller.hpp"

namespace switchtune {

/// The controller gains a tuner varies (SPEC section 7). Everything else of
/// the controller (type, model, torque limit, Bhat(0)) stays the system's.
struct Gains {
  double gamma = 10.0;             ///< > 0 [1/s]
  double epsilon = 0.01;           ///< > 0 [rad/s]
  double kd = 30.0;                ///< [N m s/rad], any sign
  double eta = 1.0;                ///< > 0
  std::vector<double> mb{0.2, 0.2};  ///< MB_i >= 0 [N m], one per joint
  /// The gains of a controller's parameters.
  static Gains of(const ControllerParameters& p);
  /// `p` with these gains written in (Bhat(0) clipped into [0, MB]).
  ControllerParameters apply_to(ControllerParameters p) const;
};

/// A gain's validity rule (ControllerParameters::IsValid; every bound is kMaxGain).
enum class GainRule {
  positive,     ///< (0, 1e9]
  any_sign,     ///< [-1e9, 1e9] (kd: a negative kd breaks the theorems, the verifier shows what fails)
  nonnegative,  ///< [0, 1e9]
};

/// One gain of the table.
struct GainField {
  std::string_view name;  ///< scenario key under `controller:`
  std::string_view label;  ///< in printed tables and reports (the paper's short name)
  std::string_view unit;
  GainRule rule;
  double lower, upper;  ///< the tuner's default search bounds
  bool log_scale;       ///< the tuner's default scaling
  double Gains::*member;  ///< nullptr for mb (a vector, one value per joint)
  constexpr bool per_joint() const { return member == nullptr; }
};

/// The gains, in the order of every list of them (CSV columns, files, keys).
inline constexpr std::array<GainField, 5> kGainFields{{
    {"gamma", "gamma", "1/s", GainRule::positive, 1.0, 100.0, true, &Gains::gamma},
    {"epsilon", "eps", "rad/s", GainRule::positive, 1e-4, 0.1, true, &Gains::epsilon},
    {"kd", "kd", "N m s/rad", GainRule::any_sign, 1.0, 100.0, true, &Gains::kd},
    {"eta", "eta", "N m/rad", GainRule::positive, 0.01, 100.0, true, &Gains::eta},
    {"mb", "MB", "N m", GainRule::nonnegative, 0.0, 50.0, false, nullptr},
}};
/// MB, the one gain with a value per joint.
inline constexpr const GainField& kMbField = kGainFields[4];
static_assert(kGainFields[4].per_joint() && kGainFields[4].name == "mb");

/// The rule `v` breaks ("must be > 0", "must be <= 1e9", "must be in [-1e9,
/// 1e9]", "must be in [0, 1e9]"), or empty if it holds. NaN breaks every rule.
std::string_view violated_rule(const GainField& f, double v);

/// A tuner parameter: one gain of the table and, for MB, which joint. Names:
/// gamma, epsilon, kd, eta; mb (one value shared by every joint) or mb1,
/// mb2, ... (one joint each).
struct GainParameter {
  const GainField* field = nullptr;
  int joint = -1;  ///< MB: 0-based joint, or -1 for the shared value; -1 for a scalar gain
  /// The parameter's value in `g` (a shared MB: the largest joint's; NaN with no joints).
  double get(const Gains& g) const;
  /// `g` with the parameter set to `v` (a shared MB: every joint).
  void set(Gains& g, double v) const;
};
/// The parameter named `name` for `joints` joints, or nullopt if there is none
/// (an unknown name, mbK with K outside 1..joints).
std::optional<GainParameter> gain_parameter(std::string_view name, int joints);

/// Checks one gain set against the table's rules, naming the parameter
/// ("gamma: -1: must be > 0", "mb2: ..."). @returns false with `why` set if invalid.
bool gains_valid(const Gains& g, int joints, std::string* why);

}  // namespace switchtune
