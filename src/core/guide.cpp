#include "switchtune/core/guide.hpp"

#include <Eigen/Geometry>

#include <cmath>
#include <sstream>

namespace switchtune {

namespace {
/// The checks every builder shares: restitution and Baumgarte rate.
bool common_valid(double restitution, double baumgarte_rate_per_s, std::string* why) {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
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

std::string str3(const Eigen::Vector3d& v) {
  std::ostringstream s;
  s << "(" << v.x() << ", " << v.y() << ", " << v.z() << ")";
  return s.str();
}

std::string face_name(std::size_t k) { return "environment.faces[" + std::to_string(k) + "]"; }

/// v projected into the plane of unit normal n, normalised.
Eigen::Vector3d in_plane(const Eigen::Vector3d& v, const Eigen::Vector3d& n) {
  const Eigen::Vector3d w = v - v.dot(n) * n;
  return w / w.norm();
}
}  // namespace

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
  return common_valid(restitution, baumgarte_rate_per_s, why);
}

FaceChain::FaceChain(GuideParameters p) : p_(std::move(p)), dim_(2) {
  std::string why;
  if (!p_.IsValid(&why)) throw InputError(why);
  const std::size_t segs = p_.vertices_m.size() - 1;
  for (std::size_t j = 0; j < segs; ++j) {
    const Vec2 d = p_.vertices_m[j + 1] - p_.vertices_m[j];
    Face<2> f;
    f.origin = p_.vertices_m[j];
    f.tangent = d / d.norm();
    f.entry_tangent = f.tangent;
    f.normal = Vec2(-f.tangent.y(), f.tangent.x());
    // g0 = L_k - t_k . (p - v_k), g1 = 0 - (-t_k) . (p - v_k) = t_k . (p - v_k):
    // the segment's arc coordinate against its length, as the polyline guide had them.
    f.forward_dir = f.tangent;
    f.forward_limit = d.norm();
    f.backward_dir = -f.tangent;
    f.backward_limit = 0.0;
    f.has_forward = j + 1 < segs;
    f.has_backward = j > 0;
    f2_.push_back(f);
  }
}

FaceChain FaceChain::from_planes(const std::vector<FacePlane>& faces, const std::vector<Eigen::Vector3d>& inside_m,
                                 double restitution, double baumgarte_rate_per_s) {
  GuideParameters p;
  p.vertices_m.clear();
  p.restitution = restitution;
  p.baumgarte_rate_per_s = baumgarte_rate_per_s;
  std::string why;
  if (!common_valid(restitution, baumgarte_rate_per_s, &why)) throw InputError(why);
  if (inside_m.size() != faces.size())
    throw InputError("environment.faces: " + std::to_string(faces.size()) + " faces but " +
                     std::to_string(inside_m.size()) + " points inside them (one per face)");
  FaceChain fc(3, std::move(p));
  const std::size_t m = faces.size();
  // Unit normals and origins first: the edges need the neighbours'.
  for (std::size_t k = 0; k < m; ++k) {
    const Eigen::Vector3d& n = faces[k].normal;
    const double len = n.norm();
    if (!n.allFinite() || !(len > 0.0) || !std::isfinite(len))
      throw InputError(face_name(k) + ".normal: " + str3(n) + ": must be nonzero and finite");
    if (!std::isfinite(faces[k].offset_m)) {
      std::ostringstream s;
      s << face_name(k) << ".offset_m: " << faces[k].offset_m << ": not finite";
      throw InputError(s.str());
    }
    Face<3> f;
    f.normal = n / len;
    f.origin = (faces[k].offset_m / len) * f.normal;
    if (k > 0 && fc.f3_[k - 1].normal.cross(f.normal).norm() <= 1e-9)
      throw InputError(face_name(k) + ".normal: " + str3(n) + ": parallel to " + face_name(k - 1) + ".normal " +
                       str3(faces[k - 1].normal) + " (consecutive faces must meet at an edge)");
    const Eigen::Vector3d& x = inside_m[k];
    if (!x.allFinite()) throw InputError(face_name(k) + ": point " + str3(x) + " inside the face: not finite");
    if (const double off = std::abs(f.phi(x)); !(off <= 1e-6)) {
      std::ostringstream s;
      s << face_name(k) << ": point " << str3(x) << " inside the face is " << off << " m off it (at most 1e-6 m)";
      throw InputError(s.str());
    }
    fc.f3_.push_back(f);
  }
  // Edge guards e . (o_other - p) = h - e . (p - o_k), h = e . (o_other - o_k),
  // e = +-n_other with the sign that makes the guard > 0 at the face's point.
  auto edge = [&](std::size_t k, std::size_t other, Eigen::Vector3d& e, double& h) {
    const Face<3>& f = fc.f3_[k];
    const Face<3>& g = fc.f3_[other];
    e = g.normal;
    h = e.dot(g.origin - f.origin);
    const double at = h - e.dot(inside_m[k] - f.origin);
    if (!(std::abs(at) > 1e-9))
      throw InputError(face_name(k) + ": point " + str3(inside_m[k]) + " inside the face lies on its edge with " +
                       face_name(other) + " (give a point of the face away from its edges)");
    if (at < 0.0) {
      e = -e;
      h = -h;
    }
  };
  for (std::size_t k = 0; k < m; ++k) {
    Face<3>& f = fc.f3_[k];
    f.has_forward = k + 1 < m;
    f.has_backward = k > 0;
    if (f.has_forward) edge(k, k + 1, f.forward_dir, f.forward_limit);
    if (f.has_backward) edge(k, k - 1, f.backward_dir, f.backward_limit);
    if (f.has_backward) f.entry_tangent = in_plane(-f.backward_dir, f.normal);
    if (f.has_forward) {
      f.tangent = in_plane(f.forward_dir, f.normal);
    } else if (f.has_backward) {
      f.tangent = f.entry_tangent;
    } else {
      // A single face: any direction in it (the axis least along the normal).
      Eigen::Index i;
      f.normal.cwiseAbs().minCoeff(&i);
      f.tangent = in_plane(Eigen::Vector3d::Unit(i), f.normal);
    }
    if (!f.has_backward) f.entry_tangent = f.tangent;
  }
  return fc;
}

FaceChain FaceChain::free_motion(int d, double baumgarte_rate_per_s) {
  if (d != 2 && d != 3) throw InputError("environment: free motion in " + std::to_string(d) + " dimensions (2 or 3)");
  GuideParameters p;
  p.vertices_m.clear();
  p.baumgarte_rate_per_s = baumgarte_rate_per_s;
  std::string why;
  if (!common_valid(p.restitution, p.baumgarte_rate_per_s, &why)) throw InputError(why);
  return FaceChain(d, std::move(p));
}

int FaceChain::segment_containing(const Vec2& p, double tol) const {
  int best = -1;
  double best_d = tol;
  for (int k = 0; k < segment_count(); ++k) {
    const double u = arc(k, p);
    const bool before_ok = (k == 0) || u >= -tol;
    const bool after_ok = (k == segment_count() - 1) || u <= length(k) + tol;
    const double d = std::abs(phi(k, p));
    if (before_ok && after_ok && d <= best_d) {
      best = k;
      best_d = d;
    }
  }
  return best;
}

}  // namespace switchtune
