// Scenario parsing (io/scenario.cpp): the bad-input table (each bad line
// names its field and value), the embedded default and the shipped files,
// overrides, the resolved scenario's replay, the field table that drives the
// schema, parsing, to_yaml and docs, and the messages' true source.
#include <gtest/gtest.h>

#include <filesystem>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "switchtune/core/simulator.hpp"
#include "switchtune/io/scenario.hpp"
#include "switchtune/io/scenario_yaml.hpp"
#include "cli_support.hpp"
#include "scenario_bad_cases.hpp"
#include "test_support.hpp"

namespace {

using namespace switchtune;
using namespace switchtune_test;
namespace fs = std::filesystem;

const std::string kSourceDir = SWITCHTUNE_SOURCE_DIR;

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
  EXPECT_EQ(sc.robot.masses_kg, (std::vector<double>{1.0, 1.0}));
  EXPECT_EQ(sc.robot.link_lengths_m, (std::vector<double>{1.0, 1.0}));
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
  EXPECT_EQ(sc.robot.masses_kg, (std::vector<double>{0.0, 1.0}));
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

/// Keys to_yaml wrote ("section.field").
std::set<std::string> written_keys(const YAML::Node& y) {
  std::set<std::string> written;
  for (const auto& sec : y) {
    const std::string s = sec.first.Scalar();
    if (!sec.second.IsMap()) written.insert(s);
    else
      for (const auto& k : sec.second) written.insert(s + "." + k.first.Scalar());
  }
  return written;
}

/// The UR5e scenario, every optional field set (parsed, not built: the
/// posture joint does not fit this arm).
Scenario urdf_scenario_with_every_field() {
  return load_scenario_file(std::string(SWITCHTUNE_SOURCE_DIR) + "/data/scenarios/ur5e-table-wall.yaml",
                            {"reference.posture_joints=[1]", "reference.orientation_rpy_rad=[0, 0, 0]",
                             "robot.coordinates=relative"});
}

// The fields a scenario omits at their defaults: the URDF fields without a
// URDF, the analytic arm's with one, the numerical-IK fields when empty (so
// that the paper scenarios' YAML and hash stay what they were).
const std::set<std::string> kOmittedWithoutUrdf = {"robot.urdf",        "robot.base_link",
                                                   "robot.tip_link",    "robot.tool_offset_m",
                                                   "robot.coordinates", "robot.gravity_vector_m_per_s2",
                                                   "robot.urdf_fnv1a",  "reference.q_seed_rad",
                                                   "reference.orientation_rpy_rad", "reference.posture_joints",
                                                   "environment.faces"};
const std::set<std::string> kOmittedWithUrdf = {"robot.link_lengths_m", "robot.masses_kg", "robot.gravity_m_per_s2",
                                                "robot.coriolis"};

TEST(ScenarioFieldTableTest, ToYamlWritesExactlyTheTablesFields) {
  std::set<std::string> table;
  for (const auto& f : scenario_fields()) table.insert(f.key.empty() ? f.section : f.section + "." + f.key);
  EXPECT_EQ(table.size(), scenario_fields().size()) << "a field is listed twice";
  for (const auto& [sc, omitted] : {std::pair{load_default_scenario(), kOmittedWithoutUrdf},
                                    std::pair{urdf_scenario_with_every_field(), kOmittedWithUrdf}}) {
    SCOPED_TRACE(sc.source);
    std::set<std::string> want;
    std::set_difference(table.begin(), table.end(), omitted.begin(), omitted.end(), std::inserter(want, want.end()));
    EXPECT_EQ(written_keys(to_yaml(sc)), want);
  }
}

TEST(ScenarioFieldTableTest, EveryFieldIsReadFromItsKeyAndEveryNearMissGetsADidYouMean) {
  const YAML::Node plain = to_yaml(load_default_scenario()), urdf = to_yaml(urdf_scenario_with_every_field());
  for (const auto& f : scenario_fields()) {
    if (f.key.empty()) continue;
    const std::string full = f.section + "." + f.key;
    // The value written back under its own key parses (read and write agree on
    // the key and the type): from the paper scenario, or the URDF one for the
    // URDF fields (written with the others it needs).
    const bool plain_has = static_cast<bool>(plain[f.section][f.key]);
    const bool urdf_has = static_cast<bool>(urdf[f.section][f.key]);
    EXPECT_TRUE(plain_has || urdf_has) << full;
    if (plain_has) {
      YAML::Node one;
      one[f.section][f.key] = plain[f.section][f.key];
      EXPECT_NO_THROW((void)parse_scenario(YAML::Dump(one), "one.yaml")) << full;
    } else if (urdf_has) {
      YAML::Node one;
      one["robot"] = urdf["robot"];
      one["reference"] = urdf["reference"];
      one[f.section][f.key] = urdf[f.section][f.key];
      EXPECT_NO_THROW((void)parse_scenario(YAML::Dump(one), "one.yaml")) << full;
    }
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
// Messages: the true source of a value, a long value cut
// ---------------------------------------------------------------------------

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


// ---------------------------------------------------------------------------
// robot.urdf: a robot from a URDF file (issue 19)
// ---------------------------------------------------------------------------

const std::string kScenarioDir = std::string(SWITCHTUNE_SOURCE_DIR) + "/data/scenarios";
std::string paper_urdf_yaml() { return read_text(kScenarioDir + "/paper-urdf.yaml"); }

TEST(UrdfScenarioTest, LoadsTheChainRelativeToTheScenarioAndWritesItsResolvedPathAndHash) {
  const Scenario sc = load_scenario_file(kScenarioDir + "/paper-urdf.yaml");
  ASSERT_TRUE(sc.urdf.chain.has_value());
  EXPECT_EQ(sc.joints(), 2);
  EXPECT_EQ(sc.urdf.chain->coordinates(), JointCoordinates::absolute);
  EXPECT_TRUE(std::filesystem::path(sc.urdf.path).is_absolute()) << sc.urdf.path;
  EXPECT_EQ(std::filesystem::canonical(sc.urdf.path),
            std::filesystem::canonical(std::string(SWITCHTUNE_SOURCE_DIR) + "/data/robots/paper_2link.urdf"));
  EXPECT_EQ(sc.urdf.fnv1a, fnv1a_hex(read_text(sc.urdf.path)));
  // Written back and read again from anywhere: the same scenario (a tuned_scenario file).
  const Scenario again = parse_scenario(scenario_yaml(sc), "/tmp/elsewhere/tuned_scenario.yaml");
  EXPECT_EQ(scenario_hash(again), scenario_hash(sc));
  EXPECT_EQ(again.urdf.path, sc.urdf.path);
  // The paper scenarios' YAML does not change: no URDF field is written without a URDF.
  const std::string plain = scenario_yaml(load_default_scenario());
  EXPECT_EQ(plain.find("urdf"), std::string::npos);
  EXPECT_EQ(plain.find("q_seed_rad"), std::string::npos);
}

TEST(UrdfScenarioTest, BadUrdfFieldsNameTheFieldAndTheValue) {
  const std::string base = paper_urdf_yaml();
  const std::string src = kScenarioDir + "/bad.yaml";  // relative URDF paths resolve from data/scenarios
  const struct {
    const char *from, *to, *re;
  } cases[] = {
      {"  base_link: base\n", "", "bad\\.yaml: robot\\.base_link: required with robot\\.urdf"},
      {"  tip_link: link2\n", "  tip_link: nowhere\n", "bad\\.yaml: robot\\.urdf: .*nowhere"},
      {"  urdf: ../robots/paper_2link.urdf\n", "  urdf: ../robots/missing.urdf\n", "bad\\.yaml: robot\\.urdf: .*missing\\.urdf"},
      {"  coordinates: absolute\n", "  coordinates: polar\n", "bad\\.yaml: robot\\.coordinates: polar: unknown value"},
      {"  tool_offset_m: [0.0, 1.0, 0.0]\n", "  tool_offset_m: [0.0, 1.0]\n", "bad\\.yaml: robot\\.tool_offset_m: .*expected \\[x, y, z\\]"},
      {"  tool_offset_m: [0.0, 1.0, 0.0]\n", "  tool_offset_m: [0.0, 1e300, 0.0]\n", "bad\\.yaml: robot\\.tool_offset_m\\[1\\]: 1e\\+?300: must be finite"},
      {"  gravity_vector_m_per_s2: [0.0, -9.8, 0.0]\n", "  gravity_vector_m_per_s2: [0.0, -9.8, .nan]\n",
       "bad\\.yaml: robot\\.gravity_vector_m_per_s2\\[2\\]: nan: must be finite"},
      {"  coordinates: absolute\n", "  coordinates: absolute\n  link_lengths_m: [1, 1]\n",
       "bad\\.yaml: robot\\.link_lengths_m: .*not with robot\\.urdf"},
      {"  coordinates: absolute\n", "  coordinates: absolute\n  masses_kg: 2\n", "bad\\.yaml: robot\\.masses_kg: 2: not with robot\\.urdf"},
      {"  coordinates: absolute\n", "  coordinates: absolute\n  urdf_fnv1a: 0123456789abcdef\n",
       "bad\\.yaml: robot\\.urdf_fnv1a: 0123456789abcdef: .* has FNV-1a [0-9a-f]{16}: the URDF changed since this scenario was written"},
      {"  q_seed_rad: [-0.66, 1.15]\n", "  q_seed_rad: [-0.66, 1.15, 0]\n", "reference\\.q_seed_rad: 3 entries for a robot with 2 joints"},
      {"  q_seed_rad: [-0.66, 1.15]\n", "  q_seed_rad: [-0.66, 1.15]\n  orientation_rpy_rad: [0, 0, 0]\n",
       "reference\\.orientation_rpy_rad: the tool orientation is held only"},
      {"  speed_m_per_s: 0.24\n", "  speed_m_per_s: 0.24\n  elbow: negative\n",
       "reference\\.elbow: negative: .*q_seed_rad"},
      {"[0.5, 1.5], [0.5, 1.2]", "[0.5, 2.5], [0.5, 1.2]", "reference\\.waypoints_m: leg 1 at \\(.*unreachable"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.to);
    const std::string text = replaced(base, c.from, c.to);
    ASSERT_FALSE(text.empty()) << "no '" << c.from << "' in paper-urdf.yaml";
    const std::string msg = input_error_of([&] { (void)build_system(parse_scenario(text, src)); });
    EXPECT_TRUE(std::regex_search(msg, std::regex(c.re))) << msg;
  }
  // The controller model of a URDF robot can be mass-scaled, not length-scaled.
  EXPECT_NO_THROW((void)build_system(parse_scenario(base, src, {"controller.model_mass_scale=1.2"})));
  EXPECT_TRUE(std::regex_search(input_error_of([&] { (void)build_system(parse_scenario(base, src, {"controller.model_length_scale=1.1"})); }),
                                std::regex("controller\\.model_length_scale: 1\\.1: must be 1 for a URDF robot")));
  EXPECT_TRUE(std::regex_search(input_error_of([&] { (void)build_system(parse_scenario(base, src, {"controller.model_coriolis=paper_eq61"})); }),
                                std::regex("controller\\.model_coriolis: paper_eq61: a URDF robot has the Christoffel C only")));
}


TEST(UrdfScenarioTest, FacesMustFitTheRobotAndTheReference) {
  const std::string base = read_text(kScenarioDir + "/ur5e-table-wall.yaml");
  const std::string src = kScenarioDir + "/bad.yaml";
  const SystemModel ok = build_system(parse_scenario(base, src));
  EXPECT_EQ(ok.guide.dim(), 3);
  EXPECT_EQ(ok.guide.face_count(), 2);
  const struct {
    const char *from, *to, *re;
  } cases[] = {
      {"    - {normal: [1, 0, 0], offset_m: -0.6}   # the wall, x = -0.6\n",
       "    - {normal: [1, 0, 0], offset_m: -0.6}   # the wall, x = -0.6\n    - {normal: [0, 1, 0], offset_m: 0.5}\n",
       "environment\\.faces\\[2\\]: the tool never touches this face"},
      {"[-0.6, -0.15, 0.25], [-0.6, -0.15, 0.0]", "[-0.6, -0.15, 0.25], [-0.5, -0.15, 0.1]",
       "reference\\.waypoints_m: leg 2 leaves every face"},
      {"    - {normal: [1, 0, 0], offset_m: -0.6}", "    - {normal: [0, 0, 0], offset_m: -0.6}",
       "bad\\.yaml: environment\\.faces\\[1\\]\\.normal: .*must be finite and nonzero"},
      {"    - {normal: [1, 0, 0], offset_m: -0.6}", "    - {normal: [1, 0], offset_m: -0.6}",
       "bad\\.yaml: environment\\.faces\\[1\\]\\.normal: .*expected \\[x, y, z\\]"},
      {"    - {normal: [1, 0, 0], offset_m: -0.6}", "    - {normal: [1, 0, 0], offset: -0.6}",
       "bad\\.yaml: environment\\.faces\\[1\\]\\.offset: .*unknown key"},
      {"  faces:\n", "  vertices_m: [[0, 1.2], [0.5, 1.2]]\n  old_faces:\n", "environment\\.old_faces: unknown field"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.to);
    const std::string text = replaced(base, c.from, c.to);
    ASSERT_FALSE(text.empty()) << "no '" << c.from << "' in ur5e-table-wall.yaml";
    const std::string msg = input_error_of([&] { (void)build_system(parse_scenario(text, src)); });
    EXPECT_TRUE(std::regex_search(msg, std::regex(c.re))) << msg;
  }
  // A 3-D robot needs faces; a planar one cannot take them.
  const std::string no_faces = input_error_of([&] {
    (void)build_system(parse_scenario(base, src, {"environment.faces=[]"}));
  });
  EXPECT_TRUE(std::regex_search(no_faces, std::regex("environment\\.faces"))) << no_faces;
  const std::string planar = input_error_of([&] {
    (void)build_system(parse_scenario(paper_urdf_yaml(), src, {"environment.faces=[{normal: [0, 0, 1], offset_m: 0}]"}));
  });
  EXPECT_TRUE(std::regex_search(planar, std::regex("environment\\.faces: 3-D faces need a robot whose tool moves in 3-D"))) << planar;
}

}  // namespace
