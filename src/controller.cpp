#include "switchtune/controller.hpp"

#include <cmath>
#include <sstream>

namespace switchtune {

double sgn(double x) { return (x > 0.0) ? 1.0 : (x < 0.0 ? -1.0 : 0.0); }
double sat(double x) { return x > 1.0 ? 1.0 : (x < -1.0 ? -1.0 : x); }

double boundary_layer_error(double s, double eps) {
  // Branch-wise (SPEC section 4): the algebraic form s - eps sat(s/eps) leaves
  // +-1e-19 of round-off inside the layer, and sgn of that residue would fire
  // the full Bhat term exactly where the boundary layer is meant to silence it.
  if (s > eps) return s - eps;
  if (s < -eps) return s + eps;
  return 0.0;
}

Vec boundary_layer_error(const Vec& s, double eps) {
  Vec se(s.size());
  for (int i = 0; i < s.size(); ++i) se[i] = boundary_layer_error(s[i], eps);
  return se;
}

bool ControllerParameters::IsValid(int n, std::string* why) const {
  auto bad = [&](const char* field, double v, const char* rule) {
    if (why) {
      std::ostringstream s;
      s << "controller." << field << ": " << v << ": " << rule;
      *why = s.str();
    }
    return false;
  };
  if (!(gamma > 0.0)) return bad("gamma", gamma, "must be > 0");
  if (!(gamma <= kMaxGain)) return bad("gamma", gamma, "must be <= 1e9");
  if (!(epsilon > 0.0)) return bad("epsilon", epsilon, "must be > 0");
  if (!(epsilon <= kMaxGain)) return bad("epsilon", epsilon, "must be <= 1e9");
  // kd < 0 breaks Theorems 1-3 but is accepted: the verifier must be able to show what fails.
  if (!(std::abs(kd) <= kMaxGain)) return bad("kd", kd, "must be in [-1e9, 1e9]");
  if (!(eta > 0.0)) return bad("eta", eta, "must be > 0");
  if (!(eta <= kMaxGain)) return bad("eta", eta, "must be <= 1e9");
  if (!(torque_limit_nm >= 0.0 && torque_limit_nm <= kMaxGain))
    return bad("torque_limit_nm", torque_limit_nm, "must be in [0, 1e9] (0 = no limit)");
  if (!(model_mass_scale > 0.0) || !std::isfinite(model_mass_scale))
    return bad("model_mass_scale", model_mass_scale, "must be > 0");
  if (!(model_length_scale > 0.0) || !std::isfinite(model_length_scale))
    return bad("model_length_scale", model_length_scale, "must be > 0");
  if (mb.size() != static_cast<std::size_t>(n)) {
    if (why) *why = "controller.mb: needs " + std::to_string(n) + " entries (one per joint), got " + std::to_string(mb.size());
    return false;
  }
  if (bhat0.size() != static_cast<std::size_t>(n)) {
    if (why)
      *why = "controller.bhat0: needs " + std::to_string(n) + " entries (one per joint), got " + std::to_string(bhat0.size());
    return false;
  }
  for (int i = 0; i < n; ++i) {
    if (!(mb[i] >= 0.0 && mb[i] <= kMaxGain)) {
      std::ostringstream s;
      s << "controller.mb[" << i << "]: " << mb[i] << ": must be in [0, 1e9]";
      if (why) *why = s.str();
      return false;
    }
    if (!(bhat0[i] >= 0.0 && bhat0[i] <= mb[i])) {
      std::ostringstream s;
      s << "controller.bhat0[" << i << "]: " << bhat0[i] << ": must be in [0, mb[" << i << "]] = [0, " << mb[i] << "]";
      if (why) *why = s.str();
      return false;
    }
  }
  return true;
}

namespace {
const ControllerParameters& validated(const ControllerParameters& p, int n) {
  std::string why;
  if (!p.IsValid(n, &why)) throw InputError(why);
  return p;
}
}  // namespace

ControlLaw::ControlLaw(ControllerParameters p, const PlanarArm& plant)
    : p_(validated(p, plant.dof())), model_(plant.scaled(p_.model_mass_scale, p_.model_length_scale, p_.model_coriolis)) {
  const int n = plant.dof();
  mb_ = Eigen::Map<const Eigen::VectorXd>(p_.mb.data(), n);
  bhat0_ = Eigen::Map<const Eigen::VectorXd>(p_.bhat0.data(), n);
}

Vec ControlLaw::initial_bound() const {
  switch (p_.type) {
    case ControllerType::sliding_mode: return mb_;
    case ControllerType::none: return Vec::Zero(mb_.size());
    default: return bhat0_;
  }
}

namespace {
// A * x for the model's n x n matrices: fixed-size for the paper's n = 2
// (Eigen's dynamic-size matrix-vector product costs more than the 4 products).
Vec times(const Mat& a, const Vec& x) {
  if (a.rows() == 2 && a.cols() == 2) return Vec(Eigen::Matrix2d(a) * Eigen::Vector2d(x));
  return a * x;
}
}  // namespace

ControlOutput ControlLaw::compute(const Vec& q, const Vec& dq, const JointReference& ref, const Vec& bhat) const {
  const int n = model_.dof();
  ControlOutput o;
  o.e = q - ref.q;
  o.de = dq - ref.dq;
  o.s = o.de + p_.gamma * o.e;
  o.se = o.s;
  if (p_.type == ControllerType::none) {
    o.tau = Vec::Zero(n);
    return o;
  }
  const Vec dqr = ref.dq - p_.gamma * o.e;   // eq. (12)
  const Vec ddqr = ref.ddq - p_.gamma * o.de;
  const ControlTerms mt = model_.control_terms(q, dq);
  const Mat& m = mt.M;
  const Mat& c = mt.C;
  const Vec& g = mt.G;
  Vec robust(n);
  if (p_.type == ControllerType::robust_adaptive) {
    o.se = boundary_layer_error(o.s, p_.epsilon);  // eq. (45)
    Vec esat(n);  // eps sat(s / eps), branch-wise: s inside the layer, eps sgn(s) outside
    for (int i = 0; i < n; ++i) esat[i] = (std::abs(o.s[i]) <= p_.epsilon) ? o.s[i] : p_.epsilon * sgn(o.s[i]);
    for (int i = 0; i < n; ++i) robust[i] = bhat[i] * sgn(o.se[i]);
    o.tau = times(c, esat + dqr) + times(m, ddqr) + g - robust - p_.kd * o.s;  // Theorem 3, eq. (46)
  } else {
    for (int i = 0; i < n; ++i) robust[i] = bhat[i] * sgn(o.s[i]);
    o.tau = times(c, dqr) + g + times(m, ddqr) - robust - p_.kd * o.s;  // eqs. (15), (31)
  }
  if (p_.torque_limit_nm > 0.0) o.tau = o.tau.cwiseMax(-p_.torque_limit_nm).cwiseMin(p_.torque_limit_nm);
  return o;
}

Vec ControlLaw::update_bound(const Vec& bhat, const ControlOutput& out, double ts) const {
  if (p_.type == ControllerType::robust_adaptive || p_.type == ControllerType::adaptive) {
    // eqs. (32)/(47): Bhat only grows, the projection stops it at MB.
    return (bhat + ts * p_.eta * out.se.cwiseAbs()).cwiseMin(mb_);
  }
  return bhat;
}

}  // namespace switchtune
