#pragma once
/// @file guide.hpp
/// The environment: a chain of constraint faces in task space (SPEC sections
/// 2 and 8; docs/design/general-robots.md section 3). Face k is the plane (a
/// line when d = 2) phi_k(p) = n_k . (p - o_k) = 0, valid between its edge
/// guards: the forward edge towards face k + 1 (absent on the last face) and
/// the backward edge towards face k - 1 (absent on the first face). Switches
/// happen only at edges. Two builders:
///  - planar (d = 2), from GuideParameters::vertices_m: a polyline of
///    straight segments, the first and the last extending beyond their outer
///    vertices (rays). The paper's L-shaped guide with the corner at
///    (0.5, 1.2) is one instance.
///  - spatial (d = 3), from planes n . p = d (FaceChain::from_planes).
/// With no face at all (FaceChain::free_motion) the tool point moves freely
/// (m = 0 constraint rows, no guards).
/// The file keeps the name of the planar guide it generalises; `Guide` is an
/// alias of FaceChain.

#include <string>
#include <vector>

#include "switchtune/core/types.hpp"

namespace switchtune {

/// Contact mode of the end effector. Faces (segments) are 0-based here;
/// reports use sigma = segment + 1 for a face and sigma = segment + 1.5 for
/// the corner between face `segment` and `segment + 1` (both constraints
/// active). In free motion the one mode is {0, false}, with no active row.
struct Mode {
  int segment = 0;      ///< active face, or the one before the corner
  bool corner = false;  ///< held at the edge between `segment` and `segment + 1`
  /// The number written as "sigma" in traces and reports.
  double sigma() const { return segment + (corner ? 1.5 : 1.0); }
  bool operator==(const Mode&) const = default;
};

struct GuideParameters {
  std::vector<Vec2> vertices_m{Vec2(0.0, 1.2), Vec2(0.5, 1.2), Vec2(0.5, 2.0)};  ///< >= 2 distinct points
  double restitution = 0.0;             ///< e: must be 0 (plastic) on this bilateral guide; kept for the unilateral contact model to come
  double baumgarte_rate_per_s = 50.0;   ///< omega_b > 0: constraint drift decays like exp(-omega_b t)
  bool IsValid(std::string* why) const;
};

/// A plane n . p = offset_m of a spatial face chain (n need not be unit
/// length; the chain normalises it).
struct FacePlane {
  Eigen::Vector3d normal;
  double offset_m = 0.0;
};

/// One face of a chain in a d-dimensional task space (d = 2 or 3), in the
/// fixed-size types the arithmetic runs on.
template <int D>
struct Face {
  using Point = Eigen::Matrix<double, D, 1>;
  Point origin = Point::Zero();  ///< o_k, a point of the face
  Point normal = Point::Zero();  ///< n_k, unit
  /// Unit, in the face: the direction of travel towards the forward edge
  /// (on the last face: away from the backward edge). Planar: the segment's
  /// direction, vertex k to k + 1.
  Point tangent = Point::Zero();
  /// Unit, in the face: away from the backward edge (the direction the tool
  /// leaves an edge with when it enters this face from face k - 1). Equal to
  /// `tangent` on the planar builder and on the first face.
  Point entry_tangent = Point::Zero();
  Point forward_dir = Point::Zero();   ///< e_f: forward guard g0 = h_f - e_f . (p - o_k)
  double forward_limit = 0.0;   ///< h_f
  Point backward_dir = Point::Zero();  ///< e_b: backward guard g1 = h_b - e_b . (p - o_k)
  double backward_limit = 0.0;  ///< h_b
  bool has_forward = false, has_backward = false;

  /// phi_k(p) = n_k . (p - o_k) [m].
  double phi(const Point& p) const { return normal.dot(p - origin); }
  /// The forward edge guard, > 0 on the valid side.
  double forward_guard(const Point& p) const { return forward_limit - forward_dir.dot(p - origin); }
  /// The backward edge guard, > 0 on the valid side.
  double backward_guard(const Point& p) const { return backward_limit - backward_dir.dot(p - origin); }
};

/// Immutable chain of constraint faces.
class FaceChain {
 public:
  /// Planar builder (d = 2): segment k runs from vertex k to vertex k + 1,
  /// o_k = v_k, n_k = t_k rotated by +90 deg, forward edge {t_k, L_k},
  /// backward edge {-t_k, 0}.
  /// @throws InputError if the parameters are invalid.
  explicit FaceChain(GuideParameters p = {});

  /// Spatial builder (d = 3) from planes n_k . p = d_k, each normalised
  /// (n_k / |n_k|, d_k / |n_k|), with o_k = d_k n_k (the plane's point
  /// closest to the base). The forward edge of face k is face k + 1's plane
  /// and the backward edge of face k + 1 is face k's plane. Sign rule: each
  /// edge guard is e . (o_other - p), e = +-n_other, with the sign that makes
  /// it > 0 at `inside_m[k]`, one point per face, on face k (within 1e-6 m)
  /// and inside its valid region (e.g. the midpoint of a reference leg on
  /// it). One point per face is needed: a path start on face 0 lies on face
  /// 0's plane, which is face 1's backward edge, and cannot tell which half
  /// of face 1 is valid (the wall going up from the table or down past its
  /// edge). Tangents: t_k = normalize(e_f - (e_f . n_k) n_k); entry tangent
  /// normalize(-e_b + (e_b . n_k) n_k); the last face's t_k is its entry
  /// tangent; a single face gets any unit vector in its plane.
  /// @throws InputError naming `environment.faces[k]` and the value: a normal
  /// zero or not finite, an offset not finite, consecutive faces parallel, a
  /// point off its face or on one of its edges; or the sizes of the two lists
  /// differ; or restitution / baumgarte_rate_per_s as GuideParameters.
  static FaceChain from_planes(const std::vector<FacePlane>& faces, const std::vector<Eigen::Vector3d>& inside_m,
                               double restitution = 0.0, double baumgarte_rate_per_s = 50.0);

  /// No face: free motion of the tool point in d dimensions (d = 2 or 3).
  /// @throws InputError if d is not 2 or 3 or baumgarte_rate_per_s is invalid.
  static FaceChain free_motion(int d, double baumgarte_rate_per_s = 50.0);

  /// The planar builder's parameters (vertices_m empty for a chain built
  /// from planes or for free motion).
  const GuideParameters& parameters() const { return p_; }
  double restitution() const { return p_.restitution; }
  double baumgarte_rate_per_s() const { return p_.baumgarte_rate_per_s; }

  /// Dimension d of the task space the faces live in.
  int dim() const { return dim_; }
  int face_count() const { return dim_ == 2 ? static_cast<int>(f2_.size()) : static_cast<int>(f3_.size()); }
  /// Face k in the fixed-size types of dimension D; D must be dim().
  template <int D>
  const Face<D>& face(int k) const {
    if constexpr (D == 2) return f2_[k];
    else return f3_[k];
  }
  /// Number of active constraint rows in a mode (0 in free motion).
  int rows(const Mode& m) const { return face_count() == 0 ? 0 : (m.corner ? 2 : 1); }

  // --- the planar (d = 2) view, as the polyline guide had it ---
  int segment_count() const { return face_count(); }
  /// Unit tangent of segment k (from vertex k to k+1).
  const Vec2& tangent(int k) const { return f2_[k].tangent; }
  /// Unit normal of segment k (tangent rotated by +90 deg: D_sigma of SPEC section 2 up to sign).
  const Vec2& normal(int k) const { return f2_[k].normal; }
  /// Length of segment k (its forward guard's limit).
  double length(int k) const { return f2_[k].forward_limit; }
  const Vec2& vertex(int j) const { return p_.vertices_m[j]; }
  /// phi_k(p) = n_k . (p - v_k) [m].
  double phi(int k, const Vec2& p) const { return f2_[k].phi(p); }
  /// Arc coordinate of p along segment k, measured from vertex k [m].
  double arc(int k, const Vec2& p) const { return f2_[k].tangent.dot(p - f2_[k].origin); }
  /// Index of the segment that contains p (closest, with |phi| <= tol), or -1.
  int segment_containing(const Vec2& p, double tol) const;
  /// Normal of active row r of mode m.
  const Vec2& row_normal(const Mode& m, int r) const { return f2_[m.segment + r].normal; }
  /// phi of active row r of mode m.
  double row_phi(const Mode& m, int r, const Vec2& p) const { return phi(m.segment + r, p); }

 private:
  FaceChain(int dim, GuideParameters p) : p_(std::move(p)), dim_(dim) {}
  GuideParameters p_;
  int dim_ = 2;
  std::vector<Face<2>> f2_;
  std::vector<Face<3>> f3_;
};

/// The planar guide's name before the face chain (design commit 4).
using Guide = FaceChain;

}  // namespace switchtune
