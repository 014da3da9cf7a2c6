// The guide (guide.cpp): the geometry of the default L-shaped constraint.
#include <gtest/gtest.h>


#include "switchtune/core/guide.hpp"
#include "switchtune/core/types.hpp"
#include "test_support.hpp"

namespace switchtune {
namespace {

using namespace switchtune_test;

TEST(DynamicsTest, GuideGeometryOfDefaultL) {
  const Guide guide;
  ASSERT_EQ(guide.segment_count(), 2);
  // Tangent rotated by +90 deg: segment 0 (+x) -> (0, 1); segment 1 (+y) -> (-1, 0).
  EXPECT_NEAR((guide.normal(0) - Vec2(0, 1)).norm(), 0.0, 1e-15);
  EXPECT_NEAR((guide.normal(1) - Vec2(-1, 0)).norm(), 0.0, 1e-15);
  EXPECT_NEAR(guide.length(0), 0.5, 1e-15);
  EXPECT_NEAR(guide.length(1), 0.8, 1e-15);
  EXPECT_NEAR(guide.phi(0, Vec2(0.3, 1.25)), 0.05, 1e-15);     // y - y_c
  EXPECT_NEAR(guide.phi(1, Vec2(0.45, 1.5)), 0.05, 1e-15);     // -(x - x_c)
  EXPECT_NEAR(guide.arc(0, Vec2(0.3, 1.25)), 0.3, 1e-15);
  EXPECT_NEAR(guide.arc(1, Vec2(0.45, 1.5)), 0.3, 1e-15);
}

}  // namespace
}  // namespace switchtune
