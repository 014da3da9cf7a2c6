#pragma once
/// @file parameter_space.hpp
/// The search space of a tuner (SPEC section 7), separate from the
/// controller's own parameters: which gains vary, their bounds and scaling,
/// which are fixed, and whether MB is one value for all joints or one per joint.
/// Parameter names are the scenario's keys: gamma, epsilon, kd, eta, and mb
/// (shared) or mb1, mb2, ... (per joint).

#include <string>
#include <vector>

#include "switchtune/core/evaluation.hpp"

namespace switchtune {

struct ParameterSpec {
  std::string name;          ///< scenario key: gamma, epsilon, kd, eta, mb, mb1, ...
  double lower = 0.0;        ///< bound in natural units
  double upper = 0.0;
  bool log_scale = false;    ///< search in log10 (needs lower > 0)
  bool fixed = false;        ///< not searched: value is used as it is
  double value = 0.0;        ///< the fixed value (or the start point)
};

class ParameterSpace {
 public:
  /// The default space for `joints` joints: gamma in [1, 100] log, epsilon in
  /// [1e-4, 0.1] log, kd in [1, 100] log, eta in [0.01, 100] log, mb in
  /// [0, 50] linear (shared, or mb1..mbn if `mb_per_joint`); start values
  /// from `start` (e.g. the paper's gains).
  static ParameterSpace standard(const Gains& start, bool mb_per_joint);

  /// @throws InputError naming the parameter if unknown (with a did-you-mean).
  ParameterSpec& spec(const std::string& name);
  const ParameterSpec& spec(const std::string& name) const;
  void set_bounds(const std::string& name, double lower, double upper);
  void fix(const std::string& name, double value);
  void set_log_scale(const std::string& name, bool on);
  const std::vector<ParameterSpec>& all() const { return specs_; }
  bool mb_per_joint() const { return mb_per_joint_; }
  int joints() const { return joints_; }
  /// Names of the searched (not fixed) parameters, in order.
  std::vector<std::string> free_names() const;
  int dimension() const { return static_cast<int>(free_names().size()); }

  /// Checks every spec: finite, lower <= upper, lower > 0 for log scaling,
  /// gamma/epsilon/eta > 0 and mb >= 0 over the whole box (the rules of the
  /// gain table, gains.hpp), fixed values inside
  /// their parameter's range. The message names the parameter.
  bool IsValid(std::string* why) const;

  /// Gains at a point x of the free parameters (natural units).
  Gains to_gains(const std::vector<double>& x) const;
  /// The free parameters of a gain set (natural units).
  std::vector<double> from_gains(const Gains& g) const;
  /// Natural units -> [0, 1]^d (log10 where log-scaled) and back.
  std::vector<double> to_unit(const std::vector<double>& x) const;
  std::vector<double> from_unit(const std::vector<double>& u) const;
  /// Start point of the free parameters (their `value`, clipped into the box).
  std::vector<double> start() const;
  /// Whether `g` lies in the space: every fixed parameter at its value
  /// exactly, every free one inside its bounds, a shared MB equal on every
  /// joint. What the front and the recommendation may hold (docs/tuning.md).
  bool contains(const Gains& g) const;
  /// `g` moved into the space: fixed parameters set to their values, free
  /// ones clipped into their bounds (a shared MB: the largest joint's, clipped).
  Gains project(const Gains& g) const;

 private:
  std::vector<ParameterSpec> specs_;
  bool mb_per_joint_ = false;
  int joints_ = 2;
  std::vector<const ParameterSpec*> free_specs() const;
  /// The gain a spec names (the table in gains.hpp).
  GainParameter parameter(const ParameterSpec& s) const;
};

}  // namespace switchtune
