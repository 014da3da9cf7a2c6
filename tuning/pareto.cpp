#include "switchtune/tuning/pareto.hpp"

#include <algorithm>
#include <cmath>

namespace switchtune::tuning {

namespace {
bool finite(const Point2& p) { return std::isfinite(p.track) && std::isfinite(p.chatter); }
bool dominates(const Point2& a, const Point2& b) {
  return a.track <= b.track && a.chatter <= b.chatter && (a.track < b.track || a.chatter < b.chatter);
}
}  // namespace

std::vector<std::size_t> pareto_front(const std::vector<Point2>& pts) {
  std::vector<std::size_t> idx;
  for (std::size_t i = 0; i < pts.size(); ++i)
    if (finite(pts[i])) idx.push_back(i);
  std::sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) {
    if (pts[a].track != pts[b].track) return pts[a].track < pts[b].track;
    if (pts[a].chatter != pts[b].chatter) return pts[a].chatter < pts[b].chatter;
    return a < b;
  });
  // Sweep in increasing track: a point is on the front iff its chatter is
  // strictly below every chatter seen so far (equal track and chatter: the first only).
  std::vector<std::size_t> front;
  double best = INFINITY;
  for (std::size_t i : idx)
    if (pts[i].chatter < best) {
      front.push_back(i);
      best = pts[i].chatter;
    }
  return front;
}

bool dominated(const std::vector<Point2>& pts, const Point2& p) {
  for (const Point2& q : pts)
    if (finite(q) && dominates(q, p)) return true;
  return false;
}

namespace {
struct Scale {
  double t0, c0, tr, cr;
};
Scale scale_of(const std::vector<Point2>& pts, const std::vector<std::size_t>& front) {
  double tmin = INFINITY, tmax = -INFINITY, cmin = INFINITY, cmax = -INFINITY;
  for (std::size_t i : front) {
    tmin = std::min(tmin, pts[i].track), tmax = std::max(tmax, pts[i].track);
    cmin = std::min(cmin, pts[i].chatter), cmax = std::max(cmax, pts[i].chatter);
  }
  // A range below one unit counts as one (kMinAxisRange): a front that spans
  // 1 % of chatter is not stretched to the size of one spanning decades.
  return {tmin, cmin, std::max(tmax - tmin, kMinAxisRange), std::max(cmax - cmin, kMinAxisRange)};
}
}  // namespace

std::size_t knee(const std::vector<Point2>& pts, const std::vector<std::size_t>& front) {
  const Scale s = scale_of(pts, front);
  auto X = [&](std::size_t i) { return (pts[i].track - s.t0) / s.tr; };
  auto Y = [&](std::size_t i) { return (pts[i].chatter - s.c0) / s.cr; };
  if (front.size() <= 2) {
    std::size_t best = front.front();
    for (std::size_t i : front)  // scaling maps two points to (0,1) and (1,0): compare the raw sums
      if (pts[i].track + pts[i].chatter < pts[best].track + pts[best].chatter) best = i;
    return best;
  }
  // Chord from the first (lowest track) to the last (lowest chatter) point.
  const std::size_t a = front.front(), b = front.back();
  const double dx = X(b) - X(a), dy = Y(b) - Y(a), len = std::hypot(dx, dy);
  std::size_t best = front[1];
  double bd = -1.0;
  for (std::size_t k = 1; k + 1 < front.size(); ++k) {
    const std::size_t i = front[k];
    // Signed distance below the chord (towards the origin) is positive for a convex knee.
    const double d = (dx * (Y(i) - Y(a)) - dy * (X(i) - X(a))) / len;
    const double below = -d;
    if (below > bd) bd = below, best = i;
  }
  return best;
}

double scaled_distance(const std::vector<Point2>& pts, const std::vector<std::size_t>& front, const Point2& p, const Point2& q) {
  const Scale s = scale_of(pts, front);
  return std::hypot((p.track - q.track) / s.tr, (p.chatter - q.chatter) / s.cr);
}

}  // namespace switchtune::tuning
