#include "switchtune/core/controller.hpp"

#include "switchtune/core/gains.hpp"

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
  // The gains' rules are the table's (gains.hpp); kd < 0 breaks Theorems 1-3
  // but is accepted: the verifier must be able to show what fails.
  const Gains gains = Gains::of(*this);
  for (const GainField& f : kGainFields) {
    if (f.per_joint()) continue;  // mb: per joint, below
    const std::string_view rule = violated_rule(f, gains.*(f.member));
    if (!rule.empty()) return bad(std::string(f.name).c_str(), gains.*(f.member), std::string(rule).c_str());
  }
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
    if (const std::string_view rule = violated_rule(kMbField, mb[i]); !rule.empty()) {
      std::ostringstream s;
      s << "controller.mb[" << i << "]: " << mb[i] << ": " << rule;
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

ControlLaw::ControlLaw(ControllerParameters p, const RobotModel& plant)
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
// The torque of Theorems 1-3 from the model's M, G and products C(q, dq) w
// (`c_times(w)`), for any vector and matrix types: Vec/Mat for n joints,
// Vector2d/Matrix2d for the paper's arm (Eigen's dynamic-size products cost
// more than the fixed-size ones).
template <class V, class M, class CTimes>
V law_torque(const ControllerParameters& p, const V& e, const V& de, const V& s, const V& se, const V& dqd, const V& ddqd,
             const V& bhat, const M& m, const CTimes& c_times, const V& g) {
  const V dqr = dqd - p.gamma * e;  // eq. (12)
  const V ddqr = ddqd - p.gamma * de;
  V robust = s;
  if (p.type == ControllerType::robust_adaptive) {
    V esat = s;  // eps sat(s / eps), branch-wise: s inside the layer, eps sgn(s) outside
    for (int i = 0; i < s.size(); ++i) esat[i] = (std::abs(s[i]) <= p.epsilon) ? s[i] : p.epsilon * sgn(s[i]);
    for (int i = 0; i < s.size(); ++i) robust[i] = bhat[i] * sgn(se[i]);
    return c_times(V(esat + dqr)) + m * ddqr + g - robust - p.kd * s;  // Theorem 3, eq. (46)
  }
  for (int i = 0; i < s.size(); ++i) robust[i] = bhat[i] * sgn(s[i]);
  return c_times(dqr) + g + m * ddqr - robust - p.kd * s;  // eqs. (15), (31)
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
  if (p_.type == ControllerType::robust_adaptive) o.se = boundary_layer_error(o.s, p_.epsilon);  // eq. (45)
  if (const PlanarArm* arm = model_.planar_arm(); arm && n == 2) {
    // The paper's arm: M, C and G in fixed-size types from one sin/cos per joint.
    using V2 = Eigen::Vector2d;
    Eigen::Matrix2d m, c;
    V2 g;
    arm->control_terms_2(q, dq, m, c, g);
    const auto c_times = [&c](const V2& w) { return V2(c * w); };
    o.tau = law_torque<V2>(p_, V2(o.e), V2(o.de), V2(o.s), V2(o.se), V2(ref.dq), V2(ref.ddq), V2(bhat), m, c_times, g);
  } else {
    const auto c_times = [&](const Vec& w) { return model_.coriolis_times(q, dq, w); };
    o.tau = law_torque<Vec>(p_, o.e, o.de, o.s, o.se, ref.dq, ref.ddq, bhat, model_.mass_matrix(q), c_times,
                            model_.gravity(q));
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
