#include "switchtune/core/guide.hpp"

#include <cmath>
#include <sstream>

namespace switchtune {

bool GuideParameters::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (vertices_m.size() < 2) return fail("environment.vertices_m: needs at least 2 points");
  for (std::size_t j = 0; j < vertices_m.size(); ++j) {
    if (!vertices_m[j].allFinite()) return fail("environment.vertices_m[" + std::to_string(j) + "]: not finite");
    if (j > 0 && (vertices_m[j] - vertices_m[j - 1]).norm() < 1e-9)
      return fail("environment.vertices_m[" + std::to_string(j) + "]: repeats the previous vertex");
  }
  // SPEC section 2: on a bilateral guide only the plastic impact is physical;
  // with e > 0 the end effector would leave a guide that cannot be left and
  // the Baumgarte term, not physics, would pull it back.
  if (!(restitution == 0.0)) {
    std::ostringstream s;
    s << "environment.restitution: " << restitution
      << ": must be 0 on the bilateral guide (e > 0 needs a unilateral contact model, SPEC section 2)";
    return fail(s.str());
  }
  if (!(baumgarte_rate_per_s > 0.0) || !std::isfinite(baumgarte_rate_per_s)) {
    std::ostringstream s;
    s << "environment.baumgarte_rate_per_s: " << baumgarte_rate_per_s << ": must be > 0";
    return fail(s.str());
  }
  return true;
}

Guide::Guide(GuideParameters p) : p_(std::move(p)) {
  std::string why;
  if (!p_.IsValid(&why)) throw InputError(why);
  for (std::size_t j = 0; j + 1 < p_.vertices_m.size(); ++j) {
    const Vec2 d = p_.vertices_m[j + 1] - p_.vertices_m[j];
    length_.push_back(d.norm());
    tangent_.push_back(d / d.norm());
    normal_.push_back(Vec2(-tangent_.back().y(), tangent_.back().x()));
  }
}

int Guide::segment_containing(const Vec2& p, double tol) const {
  int best = -1;
  double best_d = tol;
  for (int k = 0; k < segment_count(); ++k) {
    const double u = arc(k, p);
    const bool before_ok = (k == 0) || u >= -tol;
    const bool after_ok = (k == segment_count() - 1) || u <= length_[k] + tol;
    const double d = std::abs(phi(k, p));
    if (before_ok && after_ok && d <= best_d) {
      best = k;
      best_d = d;
    }
  }
  return best;
}

}  // namespace switchtune
