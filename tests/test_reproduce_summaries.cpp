// reproduce's typed readers of the sub-runs' summaries (reproduce/summaries.hpp):
// they read what simulate, verifier and tuner write today, and a summary with
// a key removed is a SummaryError naming the file and the key, not a silent "n/a".
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <functional>
#include <string>

#include "../reproduce/summaries.hpp"
#include "cli_support.hpp"

namespace {

using namespace switchtune_test;
using namespace switchtune::reproduce;
using switchtune::Check;
using switchtune::Verdict;
using json = nlohmann::json;

/// One run of each program for the whole suite (a few seconds): the files the
/// readers must read.
class ReproduceSummariesTest : public testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(fs::temp_directory_path() / ("switchtune-summaries-" + std::to_string(::getpid())));
    fs::remove_all(*dir_);
    fs::create_directories(*dir_);
    auto run = [](const std::string& exe, const std::string& args) {
      const std::string cmd = quoted(exe) + " " + args + " >/dev/null 2>&1";
      return std::system(cmd.c_str());
    };
    run(SWITCHTUNE_SIMULATE_EXE, "--quiet --out " + quoted((*dir_ / "simulation").string()));
    run(SWITCHTUNE_VERIFIER_EXE, "--trajectories 0 --quiet --out " + quoted((*dir_ / "verification").string()));
    run(SWITCHTUNE_TUNER_EXE, "--quick --no-plots --threads 2 --out " + quoted((*dir_ / "tuning").string()));
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    fs::remove_all(*dir_, ec);
    delete dir_;
  }
  static std::string text(const std::string& file) { return read_text(*dir_ / file); }
  static fs::path* dir_;
};
fs::path* ReproduceSummariesTest::dir_ = nullptr;

/// `text` (JSON) without the key at `path` (a JSON pointer).
std::string without(const std::string& text, const std::string& path) {
  json j = json::parse(text);
  const json::json_pointer p(path);
  j[p.parent_pointer()].erase(p.back());
  return j.dump(2);
}

/// What `parse` throws for `text`; empty if it does not throw.
std::string error_of(const std::function<void()>& parse) {
  try {
    parse();
  } catch (const SummaryError& e) {
    return e.what();
  }
  return "";
}

TEST_F(ReproduceSummariesTest, ReadsWhatTheProgramsWrite) {
  const SimulationSummary s = parse_simulation_summary(text("simulation/summary.json"), "simulation/summary.json");
  EXPECT_EQ(s.controller_type, "robust_adaptive");
  EXPECT_EQ(s.gains.gamma, 10.0);
  EXPECT_EQ(s.gains.mb.size(), 2u);
  EXPECT_EQ(s.e_rms_settled.size(), 2u);
  EXPECT_EQ(s.f_max.size(), 2u);
  const VerifierSummary v = parse_verifier_report(text("verification/report.json"), "verification/report.json");
  EXPECT_EQ(v.verdict, Verdict::violated);
  EXPECT_FALSE(v.violated_checks.empty());
  EXPECT_EQ(v.mb.size(), 2u);
  ASSERT_TRUE(v.nominal_reference_events.has_value());
  EXPECT_FALSE(v.nominal_reference_events->empty());
  const TunerSummary t = parse_tuner_summary(text("tuning/summary.json"), "tuning/summary.json");
  EXPECT_EQ(t.seed, 1.0);
  ASSERT_EQ(t.settings.size(), 1u);
  EXPECT_EQ(t.settings[0].paper.gamma, 10.0);
  EXPECT_FALSE(t.settings[0].moves.empty());
}

TEST_F(ReproduceSummariesTest, AMissingKeyIsALoudErrorNamingFileAndKey) {
  const std::string sim = text("simulation/summary.json"), ver = text("verification/report.json"), tun = text("tuning/summary.json");
  EXPECT_EQ(error_of([&] { parse_simulation_summary(without(sim, "/metrics/tv_tau"), "paper/simulation/summary.json"); }),
            "paper/simulation/summary.json: no key 'metrics.tv_tau'");
  EXPECT_EQ(error_of([&] { parse_verifier_report(without(ver, "/verdict"), "paper/verification/report.json"); }),
            "paper/verification/report.json: no key 'verdict'");
  EXPECT_EQ(error_of([&] { parse_verifier_report(without(ver, "/assumptions/mb_ge_bound/bound_max"), "r.json"); }),
            "r.json: no key 'assumptions.mb_ge_bound.bound_max'");
  EXPECT_EQ(error_of([&] { parse_tuner_summary(without(tun, "/settings/0/paper_point/verifier/verdict"), "tuning/summary.json"); }),
            "tuning/summary.json: no key 'settings[0].paper_point.verifier.verdict'");
  EXPECT_EQ(error_of([&] { parse_tuner_summary(without(tun, "/settings/0/recommendation/rule"), "tuning/summary.json"); }),
            "tuning/summary.json: no key 'settings[0].recommendation.rule'");
}

TEST_F(ReproduceSummariesTest, AMistypedValueOrNoJsonIsALoudError) {
  json j = json::parse(text("verification/report.json"));
  j["verdict"] = 3;
  EXPECT_EQ(error_of([&] { parse_verifier_report(j.dump(), "r.json"); }), "r.json: 'verdict' is not a string");
  j["verdict"] = "verified";  // a verdict is written in capitals: any other text is not one
  EXPECT_EQ(error_of([&] { parse_verifier_report(j.dump(), "r.json"); }), "r.json: 'verdict' is not VERIFIED, VIOLATED or INCONCLUSIVE");
  j["verdict"] = "VIOLATED";
  j["violated_checks"] = {"flow_rise", "flow_rises"};
  EXPECT_EQ(error_of([&] { parse_verifier_report(j.dump(), "r.json"); }),
            "r.json: 'violated_checks[]' is not a check name of the verifier ('flow_rises')");
  j["violated_checks"] = {"flow_rise", "mb_ge_bound"};
  EXPECT_EQ(parse_verifier_report(j.dump(), "r.json").violated_checks, (std::vector<Check>{Check::flow_rise, Check::mb_ge_bound}));
  EXPECT_TRUE(matches(error_of([&] { parse_tuner_summary("{ truncated", "tuning/summary.json"); }), "^tuning/summary.json: not JSON"));
}

// What the programs legitimately leave out stays legitimate: no file (a
// sub-run that wrote nothing) is nullopt, a null number (not finite) is NaN,
// a null front neighbour is nullopt.
TEST_F(ReproduceSummariesTest, WhatASubRunLegitimatelyLeavesOutIsNotAnError) {
  EXPECT_FALSE(read_tuner_summary((*dir_ / "no-such-folder/summary.json").string(), "no-such-folder/summary.json").has_value());
  json j = json::parse(text("tuning/summary.json"));
  j["settings"][0]["paper_point"]["knee_vs_paper"]["d_track"] = nullptr;
  j["settings"][0]["paper_point"]["best_at_its_tracking"] = nullptr;
  const TunerSummary t = parse_tuner_summary(j.dump(), "tuning/summary.json");
  EXPECT_TRUE(std::isnan(t.settings[0].knee_d_track));
  EXPECT_FALSE(t.settings[0].best_at_its_tracking.has_value());
}

}  // namespace
