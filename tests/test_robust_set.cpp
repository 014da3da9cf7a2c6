// Robust sets (tuning/robust_set): the worst case over the members' metrics;
// the set file's errors name the file and the field (the tuner adds its flag).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "cli_support.hpp"
#include "switchtune/core/metrics.hpp"
#include "switchtune/io/scenario.hpp"
#include "switchtune/tuning/robust_set.hpp"

namespace {

using namespace switchtune;
using switchtune::tuning::worst_case;

Metrics random_member(std::mt19937_64& rng, int joints) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  auto vec = [&](std::size_t n) {
    std::vector<double> v(n);
    for (double& x : v) x = u(rng);
    return v;
  };
  Metrics m;
  for (const MetricField& f : kMetricFields)
    if (f.vec) m.*f.vec = vec(f.shape == MetricShape::per_joint ? static_cast<std::size_t>(joints) : 2u);
    else if (f.real) m.*f.real = u(rng);
  m.min_switch_sample_distance_s = u(rng) < 0.3 ? std::numeric_limits<double>::quiet_NaN() : u(rng);
  m.switch_count = static_cast<int>(rng() % 20);
  return m;
}

// The averaged metrics where lower is better come from the worst (largest)
// member, the held share from the smallest; everything else is as
// combine_phases has it (maxima are already worst cases; the settled share is
// the scenario's, not better or worse). The oracle lists the fields by hand.
TEST(RobustSetTest, WorstCaseTakesTheWorstMemberOfEveryAveragedMetric) {
  std::mt19937_64 rng(1812);
  for (int trial = 0; trial < 200; ++trial) {
    const int joints = 1 + static_cast<int>(rng() % 3), members = 1 + static_cast<int>(rng() % 4);
    std::vector<Metrics> ms;
    for (int k = 0; k < members; ++k) ms.push_back(random_member(rng, joints));
    const Metrics w = worst_case(ms), c = combine_phases(ms);
    for (auto f : {&Metrics::e_rms, &Metrics::e_rms_settled, &Metrics::ee_rms, &Metrics::ee_rms_settled, &Metrics::tv_tau,
                   &Metrics::hf_power_share, &Metrics::switch_rate, &Metrics::tv_tau_events, &Metrics::tv_tau_event_share,
                   &Metrics::switch_rate_events, &Metrics::tv_tau_total, &Metrics::tau_rms, &Metrics::ub_held_share}) {
      const bool smallest = f == &Metrics::ub_held_share;
      for (std::size_t i = 0; i < (w.*f).size(); ++i) {
        double want = (ms.front().*f)[i];
        for (const Metrics& m : ms) want = smallest ? std::min(want, (m.*f)[i]) : std::max(want, (m.*f)[i]);
        EXPECT_EQ((w.*f)[i], want) << "trial " << trial;
      }
    }
    for (auto f : {&Metrics::e_max, &Metrics::e_max_settled, &Metrics::ee_max, &Metrics::tau_max, &Metrics::f_max,
                   &Metrics::ub_t_enter, &Metrics::ub_excess, &Metrics::ub_excess_t})
      EXPECT_EQ(w.*f, c.*f) << "trial " << trial;
    EXPECT_EQ(w.settled_share, c.settled_share);
    EXPECT_EQ(w.switch_count, c.switch_count);
    EXPECT_TRUE(w.min_switch_sample_distance_s == c.min_switch_sample_distance_s ||
                (std::isnan(w.min_switch_sample_distance_s) && std::isnan(c.min_switch_sample_distance_s)));
  }
}

TEST(RobustSetTest, FileErrorsNameTheFileAndFieldNotAFlag) {
  switchtune_test::TempDir tmp;
  const Scenario base = load_scenario("", {});
  const std::string path = (tmp.path() / "set.yaml").string();
  const auto error_of = [&](const std::string& text) {
    switchtune_test::write_text(path, text);
    try {
      tuning::load_robust_set(path, base);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(error_of("aggregate: median\nmembers: [{name: a}]\n"), path + ": aggregate: median: choose one of mean | worst");
  EXPECT_EQ(error_of("members: []\n"), path + ": members: expected a list of 1 to 64 members");
  EXPECT_EQ(error_of("members: [{name: a, massscale: 2}]\n"),
            path + ": members[0].massscale: unknown field (name, set, mass_scale, initial_offset_m)");
  EXPECT_EQ(error_of("members: [a: [\n").rfind(path + ": malformed YAML: ", 0), 0u);
  const tuning::RobustSet ok = (switchtune_test::write_text(path, "members: [{name: a}, {name: b, mass_scale: 2}]\n"),
                                tuning::load_robust_set(path, base));
  ASSERT_EQ(ok.members.size(), 2u);
  EXPECT_EQ(ok.members[1].name, "b");
}

}  // namespace
