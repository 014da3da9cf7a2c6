// Scenario parsing (library level) and the `simulate` command line: exit
// codes, the one-line error messages of bad input, result files and their
// columns, determinism of the written results.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <sys/wait.h>
#include <unistd.h>

#include <fcntl.h>
#include <signal.h>
#include <thread>
#include <chrono>
#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "switchtune/io/output.hpp"
#include "switchtune/io/scenario.hpp"
#include "switchtune/core/simulator.hpp"
#include "cli_support.hpp"

namespace {

using namespace switchtune;
using namespace switchtune_test;
namespace fs = std::filesystem;

// ---------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------

const std::string kSourceDir = SWITCHTUNE_SOURCE_DIR;
const std::string kSimulate = SWITCHTUNE_SIMULATE_EXE;

std::string paper_yaml() { return read_text(fs::path(kSourceDir) / "data/scenarios/paper.yaml"); }

/// `text` with the first occurrence of `from` replaced; empty if not found.
std::string replaced(const std::string& text, const std::string& from, const std::string& to) {
  const auto pos = text.find(from);
  if (pos == std::string::npos) return {};
  std::string out = text;
  out.replace(pos, from.size(), to);
  return out;
}

/// 1-based line number of the first line that equals `line`, 0 if none.
int line_of(const std::string& text, const std::string& line) {
  std::istringstream in(text);
  int n = 0;
  for (std::string l; std::getline(in, l);) {
    ++n;
    if (l == line) return n;
  }
  return 0;
}

/// Message of the InputError thrown by `f`; a marker if nothing or something else is thrown.
template <class F>
std::string input_error_of(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("<not an InputError: ") + e.what() + ">";
  }
  return "<no error>";
}

/// Run `simulate` with the arguments; stdout/stderr go to files in `tmp`.
CliResult run_simulate(const TempDir& tmp, const std::vector<std::string>& args) { return run_command(kSimulate, tmp, args); }

std::vector<std::string> split(const std::string& line, char sep) {
  std::vector<std::string> out;
  std::string cur;
  std::istringstream in(line);
  while (std::getline(in, cur, sep)) out.push_back(cur);
  if (!line.empty() && line.back() == sep) out.emplace_back();
  return out;
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

bool dir_is_empty_or_missing(const fs::path& p) { return !fs::exists(p) || fs::is_empty(p); }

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

const BadCase kBadCases[] = {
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

void PrintTo(const BadCase& c, std::ostream* os) { *os << c.name; }

/// The bad scenario text and the regex for a case (line number filled in).
std::pair<std::string, std::string> bad_text(const BadCase& c) {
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

class ScenarioBadInputTest : public testing::TestWithParam<BadCase> {};

TEST_P(ScenarioBadInputTest, ParseOrBuildThrowsInputErrorNamingFieldAndValue) {
  const BadCase& c = GetParam();
  const auto [text, re] = bad_text(c);
  ASSERT_FALSE(text.empty()) << "paper.yaml no longer contains '" << c.from << "'";
  if (!c.at_build) {
    const std::string msg = input_error_of([&] { (void)parse_scenario(text, "bad.yaml"); });
    EXPECT_TRUE(matches(msg, re));
    EXPECT_EQ(msg.find('\n'), std::string::npos) << "one line: " << msg;
  } else {
    Scenario sc;
    ASSERT_NO_THROW(sc = parse_scenario(text, "bad.yaml"));
    const std::string msg = input_error_of([&] { (void)build_system(sc); });
    EXPECT_TRUE(matches(msg, re));
  }
}

INSTANTIATE_TEST_SUITE_P(ScenarioTest, ScenarioBadInputTest, testing::ValuesIn(kBadCases),
                         [](const testing::TestParamInfo<BadCase>& i) { return std::string(i.param.name); });

// ---------------------------------------------------------------------------
// Scenario parsing
// ---------------------------------------------------------------------------

TEST(ScenarioTest, EmbeddedDefaultIsThePaperScenario) {
  const Scenario sc = load_default_scenario();
  EXPECT_EQ(sc.name, "paper");
  EXPECT_EQ(sc.controller.type, ControllerType::robust_adaptive);
  EXPECT_EQ(sc.controller.gamma, 10.0);
  EXPECT_EQ(sc.controller.epsilon, 0.01);
  EXPECT_EQ(sc.controller.kd, 30.0);
  EXPECT_EQ(sc.controller.eta, 1.0);
  EXPECT_EQ(sc.controller.mb, (std::vector<double>{0.2, 0.2}));
  EXPECT_EQ(sc.robot.mass_kg, (std::vector<double>{1.0, 1.0}));
  EXPECT_EQ(sc.robot.link_length_m, (std::vector<double>{1.0, 1.0}));
  EXPECT_EQ(sc.robot.gravity_m_per_s2, 9.8);
  ASSERT_EQ(sc.environment.vertices_m.size(), 3u);
  EXPECT_TRUE(sc.environment.vertices_m[1] == Vec2(0.5, 1.2));
  EXPECT_EQ(sc.reference.speed_m_per_s, 0.24);
  EXPECT_EQ(sc.simulation.control_rate_hz, 1000.0);
  EXPECT_EQ(sc.simulation.duration_s, 8.3333);
  EXPECT_EQ(sc.simulation.integrator.kind, IntegratorKind::accurate);
  EXPECT_EQ(sc.initial_sigma, 1);
  EXPECT_FALSE(sc.initial_q_rad.has_value());
  // The embedded text is the file in data/scenarios.
  EXPECT_EQ(std::string(embedded_paper_scenario_yaml()), paper_yaml());
}

TEST(ScenarioTest, ShippedScenarioFilesParseAndBuild) {
  for (const char* f : {"paper.yaml", "paper-smoothed.yaml", "paper-encoder.yaml"}) {
    SCOPED_TRACE(f);
    const std::string path = kSourceDir + "/data/scenarios/" + f;
    Scenario sc;
    ASSERT_NO_THROW(sc = load_scenario_file(path));
    EXPECT_EQ(sc.source, path);
    EXPECT_NO_THROW((void)build_system(sc));
  }
  EXPECT_EQ(load_scenario_file(kSourceDir + "/data/scenarios/paper-smoothed.yaml").reference.kind, ReferenceKind::smoothed);
  EXPECT_EQ(load_scenario_file(kSourceDir + "/data/scenarios/paper-encoder.yaml").sensors.encoder_bits, 20);
}

TEST(ScenarioTest, OverridesChangeValuesAndAreNamedInErrors) {
  const Scenario sc = load_default_scenario({"controller.gamma=20", "initial.q_rad=[0.1, 0.2]", "initial.sigma=2",
                                             "robot.masses_kg=[0, 1]", "simulation.integrator=fast"});
  EXPECT_EQ(sc.controller.gamma, 20.0);
  ASSERT_TRUE(sc.initial_q_rad.has_value());
  EXPECT_EQ(*sc.initial_q_rad, (std::vector<double>{0.1, 0.2}));
  EXPECT_EQ(sc.initial_sigma, 2);
  EXPECT_EQ(sc.robot.mass_kg, (std::vector<double>{0.0, 1.0}));
  EXPECT_EQ(sc.simulation.integrator.kind, IntegratorKind::fast);
  const InitialState is = initial_state(sc);
  EXPECT_EQ(is.mode.segment, 1);

  // A bad override is labelled "--set", not the file.
  EXPECT_TRUE(matches(input_error_of([] { (void)load_default_scenario({"controller.gamma=-1"}); }),
                      "^--set: controller\\.gamma: -1: must be > 0$"));
  EXPECT_TRUE(matches(input_error_of([] { (void)load_default_scenario({"controller.gama=3"}); }),
                      "^--set: controller\\.gama: unknown field.*did you mean 'controller\\.gamma'"));
  EXPECT_TRUE(matches(input_error_of([] { (void)load_default_scenario({"controller.gamma"}); }),
                      "^--set: controller\\.gamma: expected key=value"));
  EXPECT_TRUE(matches(input_error_of([] { (void)load_default_scenario({"initial.sigma=3"}); }),
                      "initial\\.sigma: 3: must be a segment index in \\[1, 2\\]"));
  EXPECT_TRUE(matches(input_error_of([] { (void)load_default_scenario({"simulation.rtol=0"}); }),
                      "^--set: simulation\\.rtol: 0: must be in \\[1e-14, 1\\)"));
  // An error in the file itself still names the file.
  EXPECT_TRUE(matches(input_error_of([] { (void)parse_scenario("controller:\n  eta: 0\n", "k.yaml"); }),
                      "^k\\.yaml: controller\\.eta: 0: must be > 0$"));
  EXPECT_TRUE(matches(input_error_of([] { (void)load_scenario_file("/nonexistent/x.yaml"); }),
                      "^/nonexistent/x\\.yaml: cannot open the scenario file"));
}

TEST(ScenarioTest, ResolvedScenarioReplaysToTheSameScenario) {
  const Scenario sc = load_default_scenario({"controller.gamma=12.5", "controller.type=adaptive", "sensors.encoder_bits=16"});
  const std::string dumped = YAML::Dump(to_yaml(sc));
  Scenario back;
  ASSERT_NO_THROW(back = parse_scenario(dumped, "replay.yaml")) << dumped;
  EXPECT_EQ(YAML::Dump(to_yaml(back)), dumped);
  EXPECT_EQ(back.controller.gamma, 12.5);
  EXPECT_EQ(back.controller.type, ControllerType::adaptive);
  EXPECT_EQ(back.sensors.encoder_bits, 16);
}

// ---------------------------------------------------------------------------
// The one table of scenario fields drives the schema, parsing, to_yaml, the
// did-you-mean and docs/scenario.md.
// ---------------------------------------------------------------------------

TEST(ScenarioFieldTableTest, DocsTablesAreTheGeneratedOnes) {
  const std::string doc = read_text(fs::path(kSourceDir) / "docs/scenario.md");
  std::string want;
  ASSERT_NO_THROW(want = splice_scenario_field_tables(doc));
  EXPECT_EQ(doc, want) << "docs/scenario.md is out of date: run build/bin/scenario_docs docs/scenario.md";
  for (const auto& f : scenario_fields()) {
    const std::string cell = "| `" + (f.key.empty() ? f.section : f.key) + "` | ";
    EXPECT_NE(doc.find(cell), std::string::npos) << f.section << "." << f.key;
  }
}

TEST(ScenarioFieldTableTest, ToYamlWritesExactlyTheTablesFields) {
  const YAML::Node y = to_yaml(load_default_scenario());
  std::set<std::string> written, table;
  for (const auto& sec : y) {
    const std::string s = sec.first.Scalar();
    if (!sec.second.IsMap()) written.insert(s);
    else
      for (const auto& k : sec.second) written.insert(s + "." + k.first.Scalar());
  }
  for (const auto& f : scenario_fields()) table.insert(f.key.empty() ? f.section : f.section + "." + f.key);
  EXPECT_EQ(written, table);
  EXPECT_EQ(table.size(), scenario_fields().size()) << "a field is listed twice";
}

TEST(ScenarioFieldTableTest, EveryFieldIsReadFromItsKeyAndEveryNearMissGetsADidYouMean) {
  const Scenario dflt = load_default_scenario();
  const YAML::Node dumped = to_yaml(dflt);
  for (const auto& f : scenario_fields()) {
    if (f.key.empty()) continue;
    const std::string full = f.section + "." + f.key;
    // The default value written back under its own key parses (read and write agree on the key and the type).
    YAML::Node one;
    one[f.section][f.key] = dumped[f.section][f.key];
    EXPECT_NO_THROW((void)parse_scenario(YAML::Dump(one), "one.yaml")) << full;
    // A typo one letter off is rejected with the right suggestion.
    YAML::Node typo;
    typo[f.section][f.key + "x"] = 1;
    const std::string msg = input_error_of([&] { (void)parse_scenario(YAML::Dump(typo), "t.yaml"); });
    EXPECT_NE(msg.find("unknown field (did you mean '" + full + "'?)"), std::string::npos) << msg;
  }
}

TEST(ScenarioFieldTableTest, IntegersAreRangeCheckedBeforeNarrowing) {
  EXPECT_TRUE(matches(input_error_of([] { (void)parse_scenario("sensors:\n  encoder_bits: 4294967300\n", "w.yaml"); }),
                      "^w\\.yaml: sensors\\.encoder_bits: 4294967300: out of the range"));
  EXPECT_TRUE(matches(input_error_of([] { (void)parse_scenario("sensors:\n  seed: -1\n", "w.yaml"); }),
                      "^w\\.yaml: sensors\\.seed: -1: must be >= 0$"));
  EXPECT_EQ(parse_scenario("sensors:\n  seed: 9223372036854775807\n", "w.yaml").sensors.seed, 9223372036854775807ULL);
}

TEST(ScenarioFieldTableTest, NonStringKeysAreInputErrorsNotCrashes) {
  for (const char* text : {"? [a, b]\n: 1\n", "controller:\n  ? [a, b]\n  : 1\n", "? {x: 1}\n: 2\n"}) {
    const std::string msg = input_error_of([&] { (void)parse_scenario(text, "k.yaml"); });
    EXPECT_NE(msg.find("must be a plain string"), std::string::npos) << text << " -> " << msg;
  }
}

// ---------------------------------------------------------------------------
// The simulate CLI
// ---------------------------------------------------------------------------

class CliBadInputTest : public testing::TestWithParam<BadCase> {};

TEST_P(CliBadInputTest, ExitCode2OneLineMessageAndNoFiles) {
  const BadCase& c = GetParam();
  TempDir tmp;
  const auto [text, re] = bad_text(c);
  ASSERT_FALSE(text.empty());
  write_text(tmp / "bad.yaml", text);
  const fs::path out = tmp / "out";
  const CliResult r = run_simulate(tmp, {(tmp / "bad.yaml").string(), "--out", out.string(), "--quiet"});
  EXPECT_EQ(r.rc, 2) << r.err;
  const auto lines = lines_of(r.err);
  ASSERT_EQ(lines.size(), 1u) << "stderr: " << r.err;
  EXPECT_TRUE(matches(lines[0], "^error: " + std::regex_replace((tmp / "").string(), std::regex("[.^$|()\\[\\]{}*+?\\\\]"),
                                                                  "\\$&") +
                                    re));
  EXPECT_TRUE(dir_is_empty_or_missing(out)) << "bad input must not write results";
}

INSTANTIATE_TEST_SUITE_P(CliTest, CliBadInputTest, testing::ValuesIn(kBadCases),
                         [](const testing::TestParamInfo<BadCase>& i) { return std::string(i.param.name); });

TEST(CliTest, BadOverridesAndArgumentsGiveExitCode2) {
  TempDir tmp;
  const fs::path out = tmp / "out";
  struct Case {
    std::vector<std::string> args;
    const char* regex;
  };
  const std::vector<Case> cases{
      {{"--set", "controller.gamma=-1"}, "^error: --set: controller\\.gamma: -1: must be > 0$"},
      {{"--set", "controller.gama=3"}, "^error: --set: controller\\.gama: unknown field.*did you mean 'controller\\.gamma'"},
      {{"--set", "simulation.control_rate_hz=0"}, "^error: --set: simulation\\.control_rate_hz: 0: must be > 0$"},
      {{"--set", "environment.restitution=1.5"}, "^error: --set: environment\\.restitution: 1\\.5: must be 0 on the bilateral guide \\(e > 0 needs a unilateral contact model, SPEC section 2\\)$"},
      {{"--set", "simulation.rtol=1e-30"}, "^error: --set: simulation\\.rtol: 1e-30: must be in \\[1e-14, 1\\)$"},
      {{"--set", "initial.q_rad=[0.5,0.5]"}, "^error: --set: initial\\.q_rad: \\(0\\.5, 0\\.5\\): puts the end effector at .* m off the constraint of sigma = 1"},
      {{"--set", "initial.dq_rad_per_s=[1,0]"}, "^error: --set: initial\\.dq_rad_per_s: \\(1, 0\\): moves the end effector off the constraint"},
      {{"--set", "controller.type=pid"}, "^error: --set: controller\\.type: pid: unknown value"},
      {{(tmp / "missing.yaml").string()}, "missing\\.yaml: cannot open the scenario file"},
      {{"--bogus-option"}, "bogus-option"},
  };
  for (const Case& c : cases) {
    std::vector<std::string> args = c.args;
    args.insert(args.end(), {"--out", out.string(), "--quiet"});
    const CliResult r = run_simulate(tmp, args);
    SCOPED_TRACE(args.front() + " " + (args.size() > 1 ? args[1] : ""));
    EXPECT_EQ(r.rc, 2) << r.err;
    const auto lines = lines_of(r.err);
    if (args.front() == "--bogus-option") {
      EXPECT_TRUE(matches(r.err, c.regex));  // CLI11's own message (two lines, with a --help hint)
    } else {
      ASSERT_EQ(lines.size(), 1u) << r.err;
      EXPECT_TRUE(matches(lines[0], c.regex));
    }
    EXPECT_TRUE(dir_is_empty_or_missing(out));
  }
}

TEST(CliTest, OutputFilesHaveDocumentedColumnsAndSummary) {
  TempDir tmp;
  const fs::path out = tmp / "out";
  const CliResult r = run_simulate(tmp, {"--out", out.string(), "--quiet"});
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_TRUE(r.out.empty()) << "--quiet prints nothing: " << r.out;
  EXPECT_TRUE(r.err.empty()) << r.err;
  for (const char* f : {"trace.csv", "events.csv", "summary.json"}) EXPECT_TRUE(fs::is_regular_file(out / f)) << f;
  // No temporary files left behind by the atomic write: only the results-folder marker is hidden,
  // and no staging folder is left beside the results folder.
  for (const auto& e : fs::directory_iterator(out))
    if (e.path().filename() != switchtune::kResultsMarker) {
      EXPECT_NE(e.path().filename().string().front(), '.') << "left over: " << e.path();
    }
  EXPECT_TRUE(fs::is_regular_file(out / switchtune::kResultsMarker));
  for (const auto& e : fs::directory_iterator(tmp.path())) EXPECT_NE(e.path().filename().string().front(), '.') << "left over: " << e.path();

  // trace.csv
  const auto trace = lines_of(read_text(out / "trace.csv"));
  ASSERT_GE(trace.size(), 2u);
  EXPECT_EQ(trace[0].rfind("t,sigma,q1,q2,dq1,dq2,qd1", 0), 0u) << trace[0];
  const auto cols = split(trace[0], ',');
  for (const char* c : {"t", "sigma", "q1", "q2", "dq1", "dq2", "qd1", "qd2", "e1", "e2", "s1", "s2", "se1", "se2", "Bhat1",
                        "Bhat2", "tau1", "tau2", "f1", "f2", "lambda", "x", "y", "xd", "yd", "V"})
    EXPECT_NE(std::find(cols.begin(), cols.end(), c), cols.end()) << "trace.csv has no column " << c;
  EXPECT_EQ(trace.size(), 1u + 8334u) << "one row per control sample, t = 0 .. 8.333 s";
  for (std::size_t i = 1; i < trace.size(); ++i)
    ASSERT_EQ(split(trace[i], ',').size(), cols.size()) << "row " << i;
  EXPECT_EQ(std::stod(split(trace.back(), ',')[0]), 8.333);

  // events.csv
  const auto events = lines_of(read_text(out / "events.csv"));
  ASSERT_GE(events.size(), 1u);
  EXPECT_EQ(events[0].rfind("t,kind,from,to,dq1_minus,", 0), 0u) << events[0];
  const auto ecols = split(events[0], ',');
  for (const char* c : {"dq1_minus", "dq2_minus", "dq1_plus", "dq2_plus", "dqd1_minus", "dqd2_minus", "dqd1_plus", "dqd2_plus"})
    EXPECT_NE(std::find(ecols.begin(), ecols.end(), c), ecols.end()) << "events.csv has no column " << c;

  // summary.json
  nlohmann::json j;
  ASSERT_NO_THROW(j = nlohmann::json::parse(read_text(out / "summary.json")));
  ASSERT_TRUE(j.contains("scenario"));
  EXPECT_EQ(j["scenario"]["controller"]["gamma"].get<double>(), 10.0);
  EXPECT_EQ(j["scenario"]["controller"]["epsilon"].get<double>(), 0.01);
  EXPECT_EQ(j["scenario"]["controller"]["type"], "robust_adaptive");
  EXPECT_EQ(j["scenario"]["simulation"]["duration_s"].get<double>(), 8.3333);
  ASSERT_TRUE(j.contains("metrics"));
  const auto& m = j["metrics"];
  for (const char* k : {"e_rms", "e_max", "e_rms_settled", "ee_rms", "tv_tau", "hf_power_share", "switch_rate", "tau_rms",
                        "tau_max", "f_max"}) {
    ASSERT_TRUE(m.contains(k)) << "metrics." << k;
    EXPECT_TRUE(m[k].is_array()) << k;
    EXPECT_EQ(m[k].size(), 2u) << k;
  }
  ASSERT_TRUE(m.contains("constraint_residual_max"));
  EXPECT_LE(m["constraint_residual_max"].get<double>(), 1e-8);
  // The paper run with ideal sensors does not chatter in its settled stretches: measured hf share
  // (8.7e-6, 2.1e-6), real power of the impact transients' tails at the start of the stretches
  // (it falls off as ~1/f with the cut-off, and to 1e-9 if the first 0.1 s of each stretch is
  // dropped). 1e-4 is ten times that and a hundredth of what the untapered FFT's edge leakage
  // reported (0.0128, 0.0166) before issue 18.
  for (double s : m["hf_power_share"].get<std::vector<double>>()) {
    EXPECT_GE(s, 0.0);
    EXPECT_LT(s, 1e-4);
  }
  ASSERT_TRUE(j.contains("events"));
  ASSERT_TRUE(j["events"].is_array());
  EXPECT_EQ(j["events"].size(), events.size() - 1) << "summary.json and events.csv list the same events";
  int n_switch = 0;
  for (const auto& e : j["events"]) n_switch += e["kind"] == "switch";
  EXPECT_EQ(n_switch, 4);
  ASSERT_TRUE(j.contains("integrator"));
  for (const char* k : {"steps", "rhs_evals", "wall_time_s"}) ASSERT_TRUE(j["integrator"].contains(k)) << k;
  EXPECT_GT(j["integrator"]["steps"].get<long>(), 0);
  EXPECT_GE(j["integrator"]["rhs_evals"].get<long>(), j["integrator"]["steps"].get<long>());
  EXPECT_GE(j["integrator"]["wall_time_s"].get<double>(), 0.0);
  EXPECT_EQ(j["status"], "ok");
}

TEST(CliTest, SetOverrideChangesResolvedScenario) {
  TempDir tmp;
  const fs::path out = tmp / "out";
  const CliResult r = run_simulate(
      tmp, {"--set", "controller.gamma=20", "--set", "simulation.duration_s=0.3", "--out", out.string(), "--quiet"});
  ASSERT_EQ(r.rc, 0) << r.err;
  const auto j = nlohmann::json::parse(read_text(out / "summary.json"));
  EXPECT_EQ(j["scenario"]["controller"]["gamma"].get<double>(), 20.0);
  EXPECT_EQ(j["scenario"]["simulation"]["duration_s"].get<double>(), 0.3);
  EXPECT_EQ(lines_of(read_text(out / "trace.csv")).size(), 1u + 301u);

  // Not quiet: a short report on stdout naming the folder.
  const CliResult loud = run_simulate(tmp, {"--set", "simulation.duration_s=0.1", "--out", (tmp / "loud").string()});
  ASSERT_EQ(loud.rc, 0) << loud.err;
  EXPECT_NE(loud.out.find((tmp / "loud").string()), std::string::npos) << loud.out;
}

TEST(CliTest, TwoRunsGiveByteIdenticalResults) {
  TempDir tmp;
  const fs::path a = tmp / "a", b = tmp / "b";
  ASSERT_EQ(run_simulate(tmp, {"--out", a.string(), "--quiet"}).rc, 0);
  ASSERT_EQ(run_simulate(tmp, {"--out", b.string(), "--quiet"}).rc, 0);
  for (const char* f : {"trace.csv", "events.csv"}) {
    const std::string ta = read_text(a / f), tb = read_text(b / f);
    EXPECT_FALSE(ta.empty()) << f;
    EXPECT_TRUE(ta == tb) << f << " differs between two runs";
  }
  auto ja = nlohmann::json::parse(read_text(a / "summary.json"));
  auto jb = nlohmann::json::parse(read_text(b / "summary.json"));
  ASSERT_TRUE(ja["integrator"].contains("wall_time_s"));
  ja["integrator"].erase("wall_time_s");
  jb["integrator"].erase("wall_time_s");
  EXPECT_EQ(ja.dump(), jb.dump());
}

TEST(CliTest, ScenarioFileArgumentIsUsedAndNamedInResults) {
  TempDir tmp;
  const std::string path = kSourceDir + "/data/scenarios/paper-smoothed.yaml";
  const fs::path out = tmp / "out";
  const CliResult r = run_simulate(tmp, {path, "--set", "simulation.duration_s=0.5", "--out", out.string(), "--quiet"});
  ASSERT_EQ(r.rc, 0) << r.err;
  const auto j = nlohmann::json::parse(read_text(out / "summary.json"));
  EXPECT_EQ(j["scenario"]["name"], "paper-smoothed");
  EXPECT_EQ(j["scenario"]["reference"]["kind"], "smoothed");
  EXPECT_EQ(j["scenario_source"], path);
}

TEST(CliTest, UnwritableOutputGivesExitCode4) {
  TempDir tmp;
  write_text(tmp / "a_file", "x");
  const CliResult r = run_simulate(
      tmp, {"--set", "simulation.duration_s=0.05", "--out", (tmp / "a_file" / "sub").string(), "--quiet"});
  EXPECT_EQ(r.rc, 4) << r.err;
  EXPECT_TRUE(matches(r.err, "^error: .*a_file/sub"));
}

// Simulation failures: exit code 3 and a message saying what and when.
struct FailCase {
  const char* name;
  std::vector<std::string> sets;
  const char* regex;
};

void PrintTo(const FailCase& c, std::ostream* os) { *os << c.name; }

class CliSimulationFailureTest : public testing::TestWithParam<FailCase> {};

TEST_P(CliSimulationFailureTest, ExitCode3WithTimeAndNoFiles) {
  const FailCase& c = GetParam();
  TempDir tmp;
  const fs::path out = tmp / "out";
  std::vector<std::string> args;
  for (const auto& s : c.sets) args.insert(args.end(), {"--set", s});
  args.insert(args.end(), {"--set", "simulation.duration_s=0.5", "--out", out.string(), "--quiet"});
  const CliResult r = run_simulate(tmp, args);
  EXPECT_EQ(r.rc, 3) << "stderr (first 400 chars): " << r.err.substr(0, 400);
  // SUNDIALS may print its own diagnostics; our message is one line of them.
  bool found = false;
  for (const auto& l : lines_of(r.err)) found = found || matches(l, c.regex);
  EXPECT_TRUE(found) << "no line of stderr matches /" << c.regex << "/; stderr (first 400 chars): " << r.err.substr(0, 400);
  EXPECT_TRUE(dir_is_empty_or_missing(out)) << "a failed simulation must not write results";
}

const FailCase kFailCases[] = {
    // kd s overflows to inf at the first sample (s ~ 1e300): the torque is not finite.
    // (Initial velocities tangent to the guide at the paper's start: J^-1 (v, 0).)
    {"infinite_torque", {"controller.kd=1e9", "initial.dq_rad_per_s=[9.386354481796214e299, 6.299920028007711e299]"},
     "^error: .*simulation failed \\(nan_state\\): .*at t = 0(\\.0*)? s"},
    // C(q, dq) dq overflows in the first right-hand side evaluation.
    {"overflowing_velocity", {"initial.dq_rad_per_s=[9.386354481796214e199, 6.299920028007711e199]"},
     "^error: .*simulation failed \\(integrator_failure\\): .*at t = 0 s"},
    // kd = 1e9 (the largest gain accepted): the explicit method is unstable at 1 ms and the state overflows.
    {"absurd_gain_fast", {"controller.kd=1e9", "simulation.integrator=fast"},
     "^error: .*simulation failed \\(integrator_failure\\): .*at t = [0-9.e-]+ s"},
    // A tiny absolute tolerance is valid input; with atol = 1e-300 and rtol at its
    // lower limit CVODE still integrates, so tolerances below round-off are
    // rejected as bad input instead (simulation.rtol in [1e-14, 1), see CliBadInput).
    // Stretched arm on the guide (x = 1.6 on y = 1.2): J is singular at the start.
    {"singular_start", {"initial.q_rad=[0.927295218,0.927295218]"},
     "^error: .*simulation failed \\(singular_configuration\\): singular configuration reached at t = 0"},
    // Same with CVODE: its step size underflows to h = 0 and the state cannot advance.
    {"absurd_gain_accurate", {"controller.kd=1e9"}, "^error: .*simulation failed \\((integrator_failure|nan_state)\\): .*at t = "},
};

INSTANTIATE_TEST_SUITE_P(CliTest, CliSimulationFailureTest, testing::ValuesIn(kFailCases),
                         [](const testing::TestParamInfo<FailCase>& i) { return std::string(i.param.name); });

}  // namespace

// ---------------------------------------------------------------------------
// Issue 10 (first part): write failures give the OS's reason; SIGTERM while
// writing leaves no temporary file and exits 143.
// ---------------------------------------------------------------------------
namespace {

TEST(AtomicWriteTest, RenameFailureNamesTheReasonAndLeavesNoTemporary) {
  TempDir tmp;
  fs::create_directories(tmp / "out/trace.csv/inside");  // a non-empty folder where the file should go
  std::string msg;
  try {
    switchtune::write_files_atomically((tmp / "out").string(), {{"summary.json", "{}"}, {"trace.csv", "t\n0\n"}});
  } catch (const std::runtime_error& e) {
    msg = e.what();
  }
  EXPECT_TRUE(matches(msg, "trace\\.csv: rename failed: (Is a directory|Directory not empty)$")) << msg;
  EXPECT_EQ(msg.find("Success"), std::string::npos);
  for (const auto& e : fs::directory_iterator(tmp / "out"))
    EXPECT_NE(e.path().filename().string().rfind(".", 0), 0u) << "temporary left: " << e.path();
  std::string msg2;
  try {
    switchtune::write_files_atomically((tmp / "out/summary.json/x").string(), {{"a", "b"}});
  } catch (const std::runtime_error& e) {
    msg2 = e.what();
  }
  EXPECT_TRUE(matches(msg2, "cannot create the output folder: Not a directory")) << msg2;
}

TEST(MessageTest, TrueSourceOfAListElementAnEmptyFieldAndALongValue) {
  // An error in a --set list element is --set's, not the file's.
  EXPECT_TRUE(matches(input_error_of([] { (void)load_default_scenario({"controller.mb=[0.2,abc]"}); }),
                      "^--set: controller\\.mb\\[1\\]: abc: expected a number$"));
  EXPECT_TRUE(matches(input_error_of([] { (void)load_default_scenario({"controller.=1"}); }),
                      "^--set: controller\\.: expected section\\.field"));
  // A huge bad value is cut in the message.
  const std::string big(1 << 20, 'x');
  const std::string msg = input_error_of([&] { (void)parse_scenario("controller:\n  gamma: " + big + "\n", "b.yaml"); });
  EXPECT_LT(msg.size(), 300u) << msg.size();
  EXPECT_TRUE(matches(msg, "^b\\.yaml: controller\\.gamma: x{77}\\.\\.\\. \\(1048576 characters\\): expected a number$")) << msg.substr(0, 200);
  // The cut is at 80 characters: 80 stay whole, 81 are cut.
  const auto bad_value = [](std::size_t n) {
    return input_error_of([n] { (void)parse_scenario("controller:\n  gamma: " + std::string(n, 'y') + "\n", "b.yaml"); });
  };
  EXPECT_EQ(bad_value(80), "b.yaml: controller.gamma: " + std::string(80, 'y') + ": expected a number");
  EXPECT_EQ(bad_value(81), "b.yaml: controller.gamma: " + std::string(77, 'y') + "... (81 characters): expected a number");
}

// Issue 10, class 1: no exception leaves main; an unexpected one is one line and exit 70.
TEST(MessageTest, NoExceptionLeavesMain) {
  auto run = [](int (*body)(int, char**)) {
    testing::internal::CaptureStderr();
    const int rc = switchtune::guarded_main("prog", 0, nullptr, body);
    return std::make_pair(rc, testing::internal::GetCapturedStderr());
  };
  auto [rc1, e1] = run([](int, char**) -> int { throw std::runtime_error("boom"); });
  EXPECT_EQ(rc1, switchtune::kExitInternalError);
  EXPECT_EQ(e1, "error: prog: internal error: boom (please report it with the command line)\n");
  auto [rc2, e2] = run([](int, char**) -> int { throw std::bad_alloc(); });
  EXPECT_EQ(rc2, 70);
  EXPECT_EQ(e2, "error: prog: internal error: out of memory\n");
  auto [rc3, e3] = run([](int, char**) -> int { throw 42; });
  EXPECT_EQ(rc3, 70);
  EXPECT_TRUE(matches(e3, "^error: prog: internal error: unknown exception"));
  auto [rc4, e4] = run([](int, char**) -> int { return 3; });
  EXPECT_EQ(rc4, 3);
  EXPECT_EQ(e4, "");
}

TEST(ResourceLimitTest, AbsurdReferenceSpeedIsRefusedBeforeRunning) {
  TempDir tmp;
  const CliResult r = run_command(kSimulate, tmp, {"--set", "reference.speed_m_per_s=1e6", "--set", "simulation.integrator=fast", "--out",
                                                   (tmp / "o").string()});
  EXPECT_EQ(r.rc, 2) << r.err;
  EXPECT_TRUE(matches(r.err, "^error: --set: reference\\.speed_m_per_s: 1e\\+06: the run would hold more than 1000000 reference vertex events"))
      << r.err;
  EXPECT_FALSE(fs::exists(tmp / "o"));
}

TEST(SignalTest, SigtermWhileWritingLeavesNoTemporaryAndExits143) {
  TempDir tmp;
  bool caught = false;
  for (int attempt = 0; attempt < 4 && !caught; ++attempt) {
    const fs::path out = tmp / ("o" + std::to_string(attempt));
    const std::string dur = std::to_string(150 * (attempt + 1));
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      const int devnull = ::open("/dev/null", O_WRONLY);
      dup2(devnull, 1), dup2(devnull, 2);
      execl(kSimulate.c_str(), kSimulate.c_str(), "--set", "simulation.integrator=fast", "--set", ("simulation.duration_s=" + dur).c_str(),
            "--out", out.c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
    // Wait for the staging folder of the write phase (beside the results folder), then SIGTERM.
    bool sent = false;
    const std::string staging_prefix = ".o" + std::to_string(attempt) + ".new.";
    for (int k = 0; k < 60000 && !sent; ++k) {
      int st = 0;
      if (waitpid(pid, &st, WNOHANG) == pid) break;  // finished before we saw it: try a longer run
      std::error_code ec;
      for (const auto& e : fs::directory_iterator(tmp.path(), ec))
        if (e.path().filename().string().rfind(staging_prefix, 0) == 0 && fs::exists(e.path() / "trace.csv", ec)) {
          kill(pid, SIGTERM);
          sent = true;
          int st2 = 0;
          waitpid(pid, &st2, 0);
          ASSERT_TRUE(WIFEXITED(st2));
          EXPECT_EQ(WEXITSTATUS(st2), 143);
          EXPECT_FALSE(fs::exists(out)) << "a results folder appeared";
          for (const auto& f : fs::directory_iterator(tmp.path()))
            if (f.path().filename().string().rfind(staging_prefix, 0) == 0) ADD_FAILURE() << "left behind: " << f.path();
          caught = true;
          break;
        }
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
    if (!sent) {
      kill(pid, SIGKILL);
      waitpid(pid, nullptr, 0);
    }
  }
  EXPECT_TRUE(caught) << "never caught the write phase";
}

}  // namespace
