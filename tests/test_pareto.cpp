// The Pareto front and its knee (tuning/pareto.cpp) against hand-made sets
// and random sets' brute-force non-dominated set.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <set>
#include <vector>

#include "switchtune/tuning/pareto.hpp"
#include "switchtune/tuning/tuner.hpp"

namespace {

using namespace switchtune;
using namespace switchtune::tuning;

TEST(ParetoTest, HandMadeSetFrontAndKnee) {
  // An L-shaped front with a clear knee at (1, 1); dominated points, a duplicate and a NaN.
  const std::vector<Point2> p{{0.1, 10}, {1, 1}, {10, 0.1}, {2, 2}, {5, 5}, {1, 1}, {NAN, 0}, {0.5, 4}, {4, 0.5}, {10, 10}};
  const std::vector<std::size_t> f = pareto_front(p);
  EXPECT_EQ(f, (std::vector<std::size_t>{0, 7, 1, 8, 2}));
  EXPECT_EQ(knee(p, f), 1u);
  EXPECT_TRUE(dominated(p, {2, 2}));
  EXPECT_FALSE(dominated(p, {1, 1}));
  EXPECT_FALSE(dominated(p, {0.05, 20}));
  // One or two points: the smaller scaled sum.
  EXPECT_EQ(knee(p, {0}), 0u);
  const std::vector<Point2> two{{0, 1}, {0.5, 0.2}};
  EXPECT_EQ(knee(two, pareto_front(two)), 1u);
}

TEST(ParetoTest, RandomSetsFrontIsExactlyTheNonDominatedSet) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<Point2> p(1 + rng() % 60);
    for (auto& x : p) x = {std::round(u(rng) * 20) / 20, std::round(u(rng) * 20) / 20};  // ties on purpose
    const std::vector<std::size_t> f = pareto_front(p);
    std::vector<bool> on(p.size(), false);
    for (std::size_t i : f) on[i] = true;
    for (std::size_t i = 0; i < p.size(); ++i) {
      bool dup_earlier = false;
      for (std::size_t j = 0; j < i; ++j) dup_earlier |= p[j].track == p[i].track && p[j].chatter == p[i].chatter;
      EXPECT_EQ(on[i], !dominated(p, p[i]) && !dup_earlier) << "trial " << trial << " point " << i;
    }
    for (std::size_t k = 1; k < f.size(); ++k) {
      EXPECT_LT(p[f[k - 1]].track, p[f[k]].track);
      EXPECT_GT(p[f[k - 1]].chatter, p[f[k]].chatter);
    }
    const std::size_t kn = knee(p, f);
    EXPECT_TRUE(on[kn]);
  }
}

}  // namespace
