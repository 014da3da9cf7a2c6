// The gain table (core/gains.hpp): one list of the gains drives the parameter
// space, the validity rules, the record columns and the gains files.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <string>

#include "switchtune/core/gains.hpp"
#include "switchtune/tuning/parameter_space.hpp"

using namespace switchtune;

namespace {

double draw_value(std::mt19937_64& rng) {
  // Around every rule's edges: 0, +-1e9, tiny, negative, NaN, inf.
  static const double edges[] = {0.0, -0.0, 1e-300, -1e-300, 1e9, -1e9, std::nextafter(1e9, 2e9), -std::nextafter(1e9, 2e9),
                                 std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
                                 -std::numeric_limits<double>::infinity()};
  std::uniform_int_distribution<int> pick(0, 3);
  if (pick(rng) == 0) return edges[std::uniform_int_distribution<std::size_t>(0, std::size(edges) - 1)(rng)];
  return std::uniform_real_distribution<double>(-2.0, 2.0)(rng) * std::pow(10.0, std::uniform_int_distribution<int>(-6, 10)(rng));
}

}  // namespace

// One rule: a gain set passes gains_valid exactly when the controller accepts
// it (ControllerParameters::IsValid), over random values around every edge.
TEST(GainTable, GainsValidAgreesWithTheControllerRules) {
  std::mt19937_64 rng(7);
  for (int k = 0; k < 4000; ++k) {
    Gains g{draw_value(rng), draw_value(rng), draw_value(rng), draw_value(rng), {draw_value(rng), draw_value(rng)}};
    ControllerParameters p;
    p.mb = {0.2, 0.2};
    p.bhat0 = {0.0, 0.0};
    p = g.apply_to(p);
    std::string why_g, why_c;
    const bool ok_g = gains_valid(g, 2, &why_g), ok_c = p.IsValid(2, &why_c);
    ASSERT_EQ(ok_g, ok_c) << "gamma " << g.gamma << " eps " << g.epsilon << " kd " << g.kd << " eta " << g.eta << " mb "
                          << g.mb[0] << "," << g.mb[1] << ": gains_valid '" << why_g << "', IsValid '" << why_c << "'";
    if (!ok_g) {
      // Both name the same gain first.
      const std::string name = why_g.substr(0, why_g.find(':'));
      const std::string base = name.rfind("mb", 0) == 0 ? "mb" : name;
      EXPECT_NE(why_c.find("controller." + base), std::string::npos) << why_g << " / " << why_c;
    }
  }
}

// get(set(g, v)) == v for every parameter name of 1..4 joints; the other
// gains untouched; a shared MB sets every joint and reads the largest.
TEST(GainTable, ParameterSetGetRoundTrip) {
  std::mt19937_64 rng(11);
  for (int joints = 1; joints <= 4; ++joints) {
    std::vector<std::string> names;
    for (const GainField& f : kGainFields) {
      names.emplace_back(f.name);
      if (f.per_joint())
        for (int i = 1; i <= joints; ++i) names.push_back(std::string(f.name) + std::to_string(i));
    }
    for (int k = 0; k < 200; ++k) {
      Gains g{draw_value(rng), draw_value(rng), draw_value(rng), draw_value(rng), std::vector<double>(joints)};
      for (double& m : g.mb) m = std::uniform_real_distribution<double>(0.0, 5.0)(rng);
      const std::string& name = names[std::uniform_int_distribution<std::size_t>(0, names.size() - 1)(rng)];
      const auto p = gain_parameter(name, joints);
      ASSERT_TRUE(p.has_value()) << name;
      const double v = std::uniform_real_distribution<double>(0.0, 9.0)(rng);
      Gains h = g;
      p->set(h, v);
      EXPECT_EQ(p->get(h), v) << name;
      if (name == "mb") {
        for (double m : h.mb) EXPECT_EQ(m, v);
      }
      // Every other parameter unchanged.
      for (const std::string& other : names) {
        if (other == name || (other.rfind("mb", 0) == 0 && name.rfind("mb", 0) == 0)) continue;
        const double before = gain_parameter(other, joints)->get(g), after = gain_parameter(other, joints)->get(h);
        EXPECT_TRUE(after == before || (std::isnan(after) && std::isnan(before))) << other << " after " << name;
      }
    }
  }
}

TEST(GainTable, UnknownParameterNames) {
  for (const char* bad : {"", "gam", "gammas", "mb0", "mb3", "mb01", "mb-1", "mb1x", "MB", "mb99999", "kd1"})
    EXPECT_FALSE(gain_parameter(bad, 2).has_value()) << bad;
  EXPECT_TRUE(gain_parameter("mb2", 2).has_value());
}

// The standard parameter space is the table: one spec per scalar gain and
// one (shared) or n (per joint) for MB, with the table's bounds and scaling.
TEST(GainTable, StandardSpaceIsTheTable) {
  for (bool per_joint : {false, true}) {
    const Gains start{10, 0.01, 30, 1, {0.2, 0.3, 0.4}};
    const ParameterSpace ps = ParameterSpace::standard(start, per_joint);
    std::size_t k = 0;
    for (const GainField& f : kGainFields) {
      const int count = f.per_joint() && per_joint ? 3 : 1;
      for (int i = 0; i < count; ++i, ++k) {
        ASSERT_LT(k, ps.all().size());
        const ParameterSpec& s = ps.all()[k];
        EXPECT_EQ(s.name, std::string(f.name) + (f.per_joint() && per_joint ? std::to_string(i + 1) : ""));
        EXPECT_EQ(s.lower, f.lower);
        EXPECT_EQ(s.upper, f.upper);
        EXPECT_EQ(s.log_scale, f.log_scale);
      }
    }
    EXPECT_EQ(k, ps.all().size());
    EXPECT_EQ(ps.spec("mb" + std::string(per_joint ? "3" : "")).value, 0.4);
  }
}

// The rules themselves, at their edges (docs/scenario.md: gamma, epsilon, eta
// in (0, 1e9], kd in [-1e9, 1e9], mb in [0, 1e9]).
TEST(GainTable, RulesAtTheirEdges) {
  const double above = std::nextafter(1e9, 2e9), nan = std::numeric_limits<double>::quiet_NaN();
  struct Case {
    const char* name;
    double v;
    bool ok;
  };
  const Case cases[] = {{"gamma", 1e9, true},       {"gamma", above, false},  {"gamma", 0.0, false},   {"gamma", 1e-300, true},
                        {"epsilon", -1.0, false},   {"epsilon", nan, false},  {"eta", above, false},   {"eta", 5.0, true},
                        {"kd", -1e9, true},         {"kd", -above, false},    {"kd", 0.0, true},       {"kd", nan, false},
                        {"mb", 0.0, true},          {"mb", -0.0, true},       {"mb", -1e-300, false},  {"mb", 1e9, true},
                        {"mb", above, false},       {"mb", nan, false}};
  for (const Case& c : cases) {
    const auto p = gain_parameter(c.name, 2);
    ASSERT_TRUE(p);
    EXPECT_EQ(violated_rule(*p->field, c.v).empty(), c.ok) << c.name << " = " << c.v << ": " << violated_rule(*p->field, c.v);
  }
}
