// The fuzz corpora as a regression test: every file under fuzz/corpus/<target>/
// (the seeds) and fuzz/regressions/<target>/ (minimised findings of
// scripts/fuzz.sh) goes through the same entry as the libFuzzer target
// (fuzz/fuzz_entries.hpp). Each must return normally: the entries catch only
// InputError, so any other exception fails the test here (a crash or a
// sanitizer report fails it under scripts/test-sanitizers.sh).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <functional>
#include <filesystem>
#include <string>
#include <vector>

#include "cli_support.hpp"
#include "fuzz_entries.hpp"
#include "switchtune/io/scenario.hpp"
#include "switchtune/io/gains_file.hpp"
#include "test_support.hpp"

namespace {

namespace fs = std::filesystem;
using switchtune_test::read_text;

const fs::path kFuzzDir = fs::path(SWITCHTUNE_SOURCE_DIR) / "fuzz";

/// Regular files of `dir` (none if it does not exist), sorted.
std::vector<fs::path> files_in(const fs::path& dir) {
  std::vector<fs::path> v;
  if (!fs::is_directory(dir)) return v;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file()) v.push_back(e.path());
  std::sort(v.begin(), v.end());
  return v;
}

using Entry = int (*)(const std::uint8_t*, std::size_t);

/// Runs every file of the target's corpus and regressions; returns the number
/// of files per outcome {accepted, rejected}. Fails on an escaping exception
/// or an unknown return code.
std::pair<int, int> run_all(const std::string& target, Entry entry) {
  int accepted = 0, rejected = 0;
  for (const char* sub : {"corpus", "regressions"}) {
    for (const fs::path& p : files_in(kFuzzDir / sub / target)) {
      SCOPED_TRACE(p.string());
      const std::string bytes = read_text(p);
      int rc = -1;
      EXPECT_NO_THROW(rc = entry(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size()));
      EXPECT_TRUE(rc == switchtune_fuzz::kAccepted || rc == switchtune_fuzz::kRejected) << rc;
      accepted += rc == switchtune_fuzz::kAccepted;
      rejected += rc == switchtune_fuzz::kRejected;
    }
  }
  return {accepted, rejected};
}

TEST(FuzzCorpusTest, ScenarioCorpusAndRegressionsReturnNormally) {
  const auto [accepted, rejected] = run_all("scenario", switchtune_fuzz::fuzz_scenario_input);
  // The corpus holds both valid scenarios (data/scenarios/) and bad ones.
  EXPECT_GE(accepted, 3);
  EXPECT_GE(rejected, 3);
}

TEST(FuzzCorpusTest, GainsCorpusAndRegressionsReturnNormally) {
  const auto [accepted, rejected] = run_all("gains", switchtune_fuzz::fuzz_gains_input);
  EXPECT_GE(accepted, 1);
  EXPECT_GE(rejected, 3);
}

TEST(FuzzCorpusTest, EntriesSplitOverridesAndCapTheLength) {
  using switchtune_fuzz::fuzz_scenario_input;
  auto run = [](const std::string& s) { return fuzz_scenario_input(reinterpret_cast<const std::uint8_t*>(s.data()), s.size()); };
  EXPECT_EQ(run(""), switchtune_fuzz::kAccepted);  // all defaults
  EXPECT_EQ(run("----\ncontroller.gamma=20\n"), switchtune_fuzz::kAccepted);
  EXPECT_EQ(run("----\ncontroller.gamma=-1\n"), switchtune_fuzz::kRejected);  // the override line is applied
  EXPECT_EQ(run("controller:\n  gamma: 5\n----\ncontroller.gamma=-1"), switchtune_fuzz::kRejected);
  EXPECT_EQ(run("controller:\n  gamma: -1\n----\ncontroller.gamma=5\n"), switchtune_fuzz::kAccepted);  // later wins
  EXPECT_EQ(run("a----\n"), switchtune_fuzz::kRejected);  // not a separator line: YAML "a----" is not a map
  EXPECT_EQ(run(std::string(switchtune_fuzz::kMaxFuzzInputBytes + 1, ' ')), switchtune_fuzz::kRejected);
}

// Findings of scripts/fuzz.sh (issue 10), with their messages. yaml-cpp makes an
// alias the very node of its anchor: `&a [*a]` holds itself (this overflowed the
// stack in check_yaml_keys), and aliases of aliases expand exponentially (a
// 430-byte file took minutes).
using switchtune_test::input_error_of;

TEST(FuzzFindingTest, AliasCyclesDeepNestingAndAliasExpansionAreInputErrors) {
  using switchtune::parse_gains;
  using switchtune::parse_scenario;
  using switchtune_test::matches;
  EXPECT_TRUE(matches(input_error_of([] { (void)parse_scenario("a: &a [*a]\n", "c.yaml"); }),
                      "^c\\.yaml: a[\\[\\]0]{70,}\\.\\.\\.: nested deeper than 64 levels \\(or an alias \\*name inside the node it names\\)$"));
  EXPECT_TRUE(matches(input_error_of([] { (void)parse_scenario("controller: &c\n  kd: *c\n", "c.yaml"); }),
                      "^c\\.yaml: controller[.kd]{60,}: nested deeper than 64 levels"));
  EXPECT_TRUE(matches(input_error_of([] { (void)parse_scenario("? &k [*k]\n: 1\n", "c.yaml"); }), "^c\\.yaml: [\\[\\]0.]+: nested deeper than 64"));
  EXPECT_TRUE(matches(input_error_of([] { (void)parse_gains("controller:\n  mb: &m [*m]\n", "g.yaml"); }),
                      "^g\\.yaml: controller\\.mb[\\[\\]0.]+: nested deeper than 64 levels"));
  const std::string deep = "controller:\n  mb: " + std::string(100, '[') + std::string(100, ']') + "\n";
  EXPECT_TRUE(matches(input_error_of([&] { (void)parse_scenario(deep, "d.yaml"); }), "^d\\.yaml: controller\\.mb[\\[\\]0.]+: nested deeper than 64"));
  std::string laughs = "a0: &a0 [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]\n";
  for (int i = 1; i < 7; ++i) {
    laughs += "a" + std::to_string(i) + ": &a" + std::to_string(i) + " [";
    for (int j = 0; j < 10; ++j) laughs += (j ? ", *a" : "*a") + std::to_string(i - 1);
    laughs += "]\n";
  }
  EXPECT_TRUE(matches(input_error_of([&] { (void)parse_scenario(laughs, "l.yaml"); }),
                      "^l\\.yaml: a4(\\[[0-9]\\])+: more than 100000 lists, maps and values \\(aliases \\*name count with all they repeat\\)$"));
  // Aliases that stay within the limits still work.
  const switchtune::Scenario sc = parse_scenario("robot:\n  masses_kg: &m [1.0, 1.0]\ncontroller:\n  mb: *m\n", "ok.yaml");
  EXPECT_EQ(sc.controller.mb, (std::vector<double>{1.0, 1.0}));
}

}  // namespace
