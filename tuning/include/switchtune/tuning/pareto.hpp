#pragma once
/// @file pareto.hpp
/// The non-dominated set of (tracking, chattering) points and its knee.
///
/// Both coordinates are minimised. A point dominates another if it is no
/// worse in both and better in one. Knee rule: scale each coordinate by the
/// front's own range, but by no less than kMinAxisRange (one decade on the
/// tuner's log10 axes, one paper value on linear ones), and take the point
/// farthest below the straight line through the two extreme points (the
/// "maximum distance to the chord" rule); with one or two points, the one with
/// the smaller track + chatter (the tuner's terms are both normalised by the
/// paper gains). The floor keeps a front that spans 1 % of one term from
/// weighing that 1 % as much as decades of the other.

#include <cstddef>
#include <utility>
#include <vector>

namespace switchtune::tuning {

/// The smallest range an axis is scaled by (knee, scaled_distance).
inline constexpr double kMinAxisRange = 1.0;

struct Point2 {
  double track = 0.0, chatter = 0.0;
};

/// Indices of the non-dominated points among those with finite coordinates,
/// sorted by increasing track (ties: chatter, then index). Exact duplicates
/// keep the lowest index only.
std::vector<std::size_t> pareto_front(const std::vector<Point2>& pts);
/// Index (into `pts`) of the knee of `front` (as returned by pareto_front). @pre front non-empty.
std::size_t knee(const std::vector<Point2>& pts, const std::vector<std::size_t>& front);
/// Distance of `p` from `q` in the front's scaled coordinates (each axis
/// divided by max(the front's range, kMinAxisRange)).
double scaled_distance(const std::vector<Point2>& pts, const std::vector<std::size_t>& front, const Point2& p, const Point2& q);
/// Whether `p` is dominated by any finite point of `pts`.
bool dominated(const std::vector<Point2>& pts, const Point2& p);

}  // namespace switchtune::tuning
