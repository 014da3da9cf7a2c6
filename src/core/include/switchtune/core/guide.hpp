#pragma once
/// @file guide.hpp
/// The environment: a bilateral guide shaped as a polyline of straight
/// segments (SPEC section 2). The paper's L-shaped guide with the corner at
/// (0.5, 1.2) is one instance. Segment k runs from vertex k to vertex k+1; the
/// first and the last segment extend beyond their outer vertices (rays), so
/// switches happen only at interior vertices ("corners").

#include <string>
#include <vector>

#include "switchtune/core/types.hpp"

namespace switchtune {

/// Contact mode of the end effector. Segments are 0-based here; reports use
/// sigma = segment + 1 for a segment and sigma = segment + 1.5 for the corner
/// between segment and segment + 1 (both constraints active).
struct Mode {
  int segment = 0;      ///< active segment, or the one before the corner
  bool corner = false;  ///< held at the vertex between `segment` and `segment + 1`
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

/// Immutable guide geometry.
class Guide {
 public:
  /// @throws InputError if the parameters are invalid.
  explicit Guide(GuideParameters p = {});
  const GuideParameters& parameters() const { return p_; }
  int segment_count() const { return static_cast<int>(tangent_.size()); }
  /// Unit tangent of segment k (from vertex k to k+1).
  const Vec2& tangent(int k) const { return tangent_[k]; }
  /// Unit normal of segment k (tangent rotated by +90 deg: D_sigma of SPEC section 2 up to sign).
  const Vec2& normal(int k) const { return normal_[k]; }
  double length(int k) const { return length_[k]; }
  const Vec2& vertex(int j) const { return p_.vertices_m[j]; }
  /// phi_k(p) = n_k . (p - v_k) [m].
  double phi(int k, const Vec2& p) const { return normal_[k].dot(p - p_.vertices_m[k]); }
  /// Arc coordinate of p along segment k, measured from vertex k [m].
  double arc(int k, const Vec2& p) const { return tangent_[k].dot(p - p_.vertices_m[k]); }
  /// Index of the segment that contains p (closest, with |phi| <= tol), or -1.
  int segment_containing(const Vec2& p, double tol) const;
  /// Number of active constraint rows in a mode.
  int rows(const Mode& m) const { return m.corner ? 2 : 1; }
  /// Normal of active row r of mode m.
  const Vec2& row_normal(const Mode& m, int r) const { return normal_[m.segment + r]; }
  /// phi of active row r of mode m.
  double row_phi(const Mode& m, int r, const Vec2& p) const { return phi(m.segment + r, p); }

 private:
  GuideParameters p_;
  std::vector<Vec2> tangent_, normal_;
  std::vector<double> length_;
};

}  // namespace switchtune
