#pragma once
// Bad scenario texts shared by the library-level tests (test_scenario.cpp)
// and the simulate command line's (test_cli_simulate.cpp): each a line of
// data/scenarios/paper.yaml replaced, with the message it must give.
#include <filesystem>
#include <ostream>
#include <sstream>
#include <string>
#include <utility>

#include "cli_support.hpp"

namespace switchtune_test {

inline std::string paper_yaml() { return read_text(std::filesystem::path(SWITCHTUNE_SOURCE_DIR) / "data/scenarios/paper.yaml"); }

/// `text` with the first occurrence of `from` replaced; empty if not found.
inline std::string replaced(const std::string& text, const std::string& from, const std::string& to) {
  const auto pos = text.find(from);
  if (pos == std::string::npos) return {};
  std::string out = text;
  out.replace(pos, from.size(), to);
  return out;
}

/// 1-based line number of the first line that equals `line`, 0 if none.
inline int line_of(const std::string& text, const std::string& line) {
  std::istringstream in(text);
  int n = 0;
  for (std::string l; std::getline(in, l);) {
    ++n;
    if (l == line) return n;
  }
  return 0;
}

// ---------------------------------------------------------------------------
// Bad input, shared by the library-level and the CLI tests
// ---------------------------------------------------------------------------

struct BadCase {
  const char* name;
  const char* from;  ///< a line of paper.yaml ...
  const char* to;    ///< ... replaced by this
  const char* regex; ///< the message must contain a match (source file is "bad.yaml")
  bool at_build;     ///< rejected by build_system (geometry), not by parse_scenario
};

inline const BadCase kBadCases[] = {
    {"malformed_yaml", "  eta: 1\n", "  eta: 1: 2\n", "bad\\.yaml: line @LINE@, column [0-9]+: malformed YAML", false},
    {"unknown_field", "  gamma: 10\n", "  gama: 10\n",
     "bad\\.yaml: controller\\.gama: unknown field.*did you mean 'controller\\.gamma'", false},
    {"unknown_section", "controller:\n", "controler:\n", "bad\\.yaml: controler: unknown section.*did you mean 'controller'",
     false},
    {"wrong_type", "  gamma: 10\n", "  gamma: abc\n", "bad\\.yaml: controller\\.gamma: abc: expected a number", false},
    {"wrong_type_list", "  gamma: 10\n", "  gamma: [10, 2]\n", "bad\\.yaml: controller\\.gamma: \\[10, 2\\]: expected a number",
     false},
    {"gamma_zero", "  gamma: 10\n", "  gamma: 0\n", "bad\\.yaml: controller\\.gamma: 0: must be > 0", false},
    {"gamma_negative", "  gamma: 10\n", "  gamma: -3\n", "bad\\.yaml: controller\\.gamma: -3: must be > 0", false},
    {"epsilon_zero", "  epsilon: 0.01\n", "  epsilon: 0\n", "bad\\.yaml: controller\\.epsilon: 0: must be > 0", false},
    {"epsilon_negative", "  epsilon: 0.01\n", "  epsilon: -0.01\n", "bad\\.yaml: controller\\.epsilon: -0\\.01: must be > 0",
     false},
    {"negative_mass", "  masses_kg: [1.0, 1.0]\n", "  masses_kg: [-1.0, 1.0]\n",
     "bad\\.yaml: robot\\.masses_kg\\[0\\]: -1: must be in \\[0, 1e\\+06\\] kg", false},
    {"zero_tip_mass", "  masses_kg: [1.0, 1.0]\n", "  masses_kg: [1.0, 0.0]\n",
     "bad\\.yaml: robot\\.masses_kg\\[1\\]: 0: the tip mass must be > 0", false},
    {"zero_control_rate", "  control_rate_hz: 1000\n", "  control_rate_hz: 0\n",
     "bad\\.yaml: simulation\\.control_rate_hz: 0: must be > 0", false},
    {"restitution_above_1", "  restitution: 0.0\n", "  restitution: 1.5\n",
     "bad\\.yaml: environment\\.restitution: 1\\.5: must be 0 on the bilateral guide", false},
    {"restitution_negative", "  restitution: 0.0\n", "  restitution: -0.1\n",
     "bad\\.yaml: environment\\.restitution: -0\\.1: must be 0 on the bilateral guide", false},
    // Issue 6, defect 6: e > 0 on the bilateral guide is not physical.
    {"restitution_half_on_bilateral_guide", "  restitution: 0.0\n", "  restitution: 0.5\n",
     "bad\\.yaml: environment\\.restitution: 0\\.5: must be 0 on the bilateral guide \\(e > 0 needs a unilateral contact model", false},
    // Issue 10 (first part): duplicate keys, names that leave results/, no control sample, memory limit, non-finite tolerances.
    {"duplicate_key", "  gamma: 10\n", "  gamma: 10\n  gamma: 20\n", "bad\\.yaml: controller\\.gamma: duplicate key", false},
    {"duplicate_section", "controller:\n", "controller:\n  kd: 30\ncontroller:\n", "bad\\.yaml: controller: duplicate key", false},
    {"name_leaves_results", "name: paper\n", "name: ../../x\n", "bad\\.yaml: name: \\.\\./\\.\\./x: must be 1-64 characters", false},
    {"name_with_slash", "name: paper\n", "name: a/b\n", "bad\\.yaml: name: a/b: must be 1-64 characters", false},
    {"no_control_sample", "  duration_s: 8.3333\n", "  duration_s: 0.0001\n",
     "bad\\.yaml: simulation\\.duration_s: 0\\.0001: with control_rate_hz = 1000 that is 0\\.1 control samples .*a run needs at least 1", false},
    {"too_many_samples", "  duration_s: 8.3333\n", "  duration_s: 1e6\n",
     "bad\\.yaml: simulation\\.duration_s: 1e\\+06: with control_rate_hz = 1000 that is 1e\\+09 control samples .*the limit is 4000000 \\(the trace would need about 2200 GB\\)", false},
    // Issue 10, class 6: a too-high control rate is the rate's fault, not the duration's.
    {"control_rate_too_high", "  control_rate_hz: 1000\n", "  control_rate_hz: 1e9\n",
     "bad\\.yaml: simulation\\.control_rate_hz: 1e\\+09: with duration_s = 8\\.3333 that is 8\\.3333e\\+09 control samples .*the limit is 4000000", false},
    // Issue 10, class 2: absurd magnitudes and non-finite values are refused, not run.
    {"gravity_absurd", "  gravity_m_per_s2: 9.8\n", "  gravity_m_per_s2: 1e300\n",
     "bad\\.yaml: robot\\.gravity_m_per_s2: 1e\\+300: must be in \\[-1000, 1000\\] m/s\\^2", false},
    {"gravity_infinite", "  gravity_m_per_s2: 9.8\n", "  gravity_m_per_s2: .inf\n", "bad\\.yaml: robot\\.gravity_m_per_s2: inf: must be in", false},
    {"mass_absurd", "  masses_kg: [1.0, 1.0]\n", "  masses_kg: [1e300, 1.0]\n", "bad\\.yaml: robot\\.masses_kg\\[0\\]: 1e\\+300: must be in \\[0, 1e\\+06\\] kg",
     false},
    {"link_absurd", "  link_lengths_m: [1.0, 1.0]\n", "  link_lengths_m: [1e9, 1.0]\n",
     "bad\\.yaml: robot\\.link_lengths_m\\[0\\]: 1e\\+09: must be in \\(0, 1000\\] m", false},
    {"kd_absurd", "  kd: 30\n", "  kd: 1e300\n", "bad\\.yaml: controller\\.kd: 1e\\+300: must be in \\[-1e9, 1e9\\]", false},
    {"gamma_nan", "  gamma: 10\n", "  gamma: .nan\n", "bad\\.yaml: controller\\.gamma: nan: must be > 0", false},
    {"mb_absurd", "  mb: [0.2, 0.2]\n", "  mb: [0.2, 1e20]\n", "bad\\.yaml: controller\\.mb\\[1\\]: 1e\\+20: must be in \\[0, 1e9\\]", false},
    {"negative_seed", "  velocity: ideal\n", "  velocity: ideal\n  seed: -1\n", "bad\\.yaml: sensors\\.seed: -1: must be >= 0", false},
    {"seed_beyond_2_64", "  velocity: ideal\n", "  velocity: ideal\n  seed: 18446744073709551616\n",
     "bad\\.yaml: sensors\\.seed: 18446744073709551616: out of the range of the integer type \\[0, 18446744073709551615\\]", false},
    {"seed_not_decimal", "  velocity: ideal\n", "  velocity: ideal\n  seed: 12abc\n", "bad\\.yaml: sensors\\.seed: 12abc: expected an integer", false},
    {"atol_infinite", "  integrator: accurate\n", "  integrator: accurate\n  atol: .inf\n", "bad\\.yaml: simulation\\.atol: inf: must be > 0 and finite",
     false},
    {"fast_order_out_of_range", "  integrator: accurate\n", "  integrator: accurate\n  fast_order: 9\n",
     "bad\\.yaml: simulation\\.fast_order: 9: must be in \\[2, 8\\]", false},
    {"bhat0_above_mb", "  mb: [0.2, 0.2]\n", "  mb: [0.2, 0.2]\n  bhat0: [-1, 0]\n", "bad\\.yaml: controller\\.bhat0\\[0\\]: -1: must be in \\[0, mb\\[0\\]\\]",
     false},
    {"name_empty", "name: paper\n", "name: ''\n", "bad\\.yaml: name: : must be 1-64 characters", false},
    {"name_hidden", "name: paper\n", "name: .hidden\n", "bad\\.yaml: name: \\.hidden: must be 1-64 characters", false},
    // Issue 10, class 1: valid-but-unusual YAML is an input error, never an abort.
    {"non_string_key", "  gamma: 10\n", "  ? [a, b]\n  : 1\n  gamma: 10\n", "bad\\.yaml: controller: a key must be a plain string, not \\[a, b\\]", false},
    {"non_string_key_top_level", "name: paper\n", "name: paper\n? {a: 1}\n: 1\n", "bad\\.yaml: a key must be a plain string, not \\{a: 1\\}", false},
    {"alias_cycle", "  mb: [0.2, 0.2]\n", "  mb: &m [0.2, *m]\n", "bad\\.yaml: controller\\.mb.*nested deeper than 64 levels", false},
    {"alias_blowup", "name: paper\n",
     "name: paper\nx0: &a [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]\nx1: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a, *a]\nx2: &c [*b, *b, *b, *b, *b, *b, *b, *b, *b, *b]\n"
     "x3: &d [*c, *c, *c, *c, *c, *c, *c, *c, *c, *c]\nx4: &e [*d, *d, *d, *d, *d, *d, *d, *d, *d, *d]\n",
     "bad\\.yaml: x4.*: more than 100000 lists, maps and values", false},
    {"deep_nesting", "  gamma: 10\n", "  gamma: [[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[1]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]\n",
     "bad\\.yaml: controller\\.gamma.*nested deeper than 64 levels", false},
    // Issue 10, class 6: a huge bad value is cut in the message.
    {"long_value", "  gamma: 10\n",
     "  gamma: xxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxx\n",
     "bad\\.yaml: controller\\.gamma: x{77}\\.\\.\\. \\(116 characters\\): expected a number$", false},
    {"encoder_bits_wraps", "  encoder_bits: 0\n", "  encoder_bits: 4294967300\n",
     "bad\\.yaml: sensors\\.encoder_bits: 4294967300: out of the range of the integer type", false},
    {"unknown_controller_type", "  type: robust_adaptive\n", "  type: pid\n",
     "bad\\.yaml: controller\\.type: pid: unknown value.*robust_adaptive", false},
    {"waypoint_out_of_reach", "  waypoints_m: [[0.3, 1.2], [0.5, 1.2], [0.5, 1.5], [0.5, 1.2], [0.3, 1.2]]\n",
     "  waypoints_m: [[0.3, 1.2], [3, 0], [0.3, 1.2]]\n", "bad\\.yaml: reference\\.waypoints_m\\[1\\]: \\(3, 0\\): out of reach",
     true},
};

inline void PrintTo(const BadCase& c, std::ostream* os) { *os << c.name; }

/// The bad scenario text and the regex for a case (line number filled in).
inline std::pair<std::string, std::string> bad_text(const BadCase& c) {
  const std::string base = paper_yaml();
  std::string text = replaced(base, c.from, c.to);
  std::string re = c.regex;
  const auto at = re.find("@LINE@");
  if (at != std::string::npos) {
    std::string broken = c.to;
    broken.pop_back();  // the line without '\n'
    re.replace(at, 6, std::to_string(line_of(text, broken)));
  }
  return {text, re};
}

}  // namespace switchtune_test
