/// @file urdf.cpp
/// URDF -> ChainDescription with urdfdom, and our own mapping of the path
/// base_link -> tip_link (not kdl_parser, which pulls in roscpp:
/// design/general-robots.md section 2.5). urdfdom's console output is
/// captured, never printed; its first error goes into our message.

#include "switchtune/io/urdf.hpp"

#include <console_bridge/console.h>
#include <urdf_parser/urdf_parser.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <exception>
#include <limits>
#include <mutex>
#include <numbers>
#include <vector>

#include "switchtune/io/scenario.hpp"  // read_input_file

namespace switchtune {
namespace {

std::string quoted(const std::string& s) { return "'" + s + "'"; }

// urdfdom reports through console_bridge, whose handler and level are
// process-wide: one parse at a time swaps in a handler that keeps the errors
// (and drops warnings such as "no axis, defaulting to (1, 0, 0)").
class CapturedLog : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_ERROR && errors_.size() < 3) errors_.push_back(text);
  }
  // "Inertial: mass [nan] is not a float; Could not parse inertial element for Link [a]".
  std::string joined() const {
    std::string s;
    for (const std::string& e : errors_) s += (s.empty() ? "" : "; ") + e;
    return s;
  }

 private:
  std::vector<std::string> errors_;
};

std::mutex& console_mutex() {
  static std::mutex m;
  return m;
}

struct ParsedModel {
  urdf::ModelInterfaceSharedPtr model;
  std::string error;  // urdfdom's error messages; then model is null
};

ParsedModel parse_quietly(const std::string& text) {
  std::lock_guard<std::mutex> lock(console_mutex());
  CapturedLog captured;
  const console_bridge::LogLevel level = console_bridge::getLogLevel();
  console_bridge::setLogLevel(console_bridge::CONSOLE_BRIDGE_LOG_ERROR);
  console_bridge::useOutputHandler(&captured);
  ParsedModel r;
  try {
    r.model = urdf::parseURDF(text);
  } catch (const std::exception& e) {
    r.model.reset();
    r.error = e.what();
  }
  console_bridge::restorePreviousOutputHandler();
  console_bridge::setLogLevel(level);
  // urdfdom logs an error and still returns a model for some bad values (a
  // mass "nan" leaves the link massless): any error is a failure here.
  if (r.error.empty()) r.error = captured.joined();
  if (!r.error.empty()) r.model.reset();
  return r;
}

// Every number the chain is built from, checked before urdfdom sees the text,
// so that the message names the element and the value: urdfdom says "inertia
// element ixx is not a valid double" without the value, and takes some bad
// numbers without a word (1e999 is inf). Only <link>/<inertial> and <joint>
// are looked at; visual and collision never are.
void check_numbers(const TiXmlElement* el, const std::string& where, const std::vector<const char*>& attrs,
                   const std::string& source) {
  for (const char* a : attrs) {
    const char* v = el->Attribute(a);
    if (!v) continue;  // missing: urdfdom's default or its error
    const std::string text(v);
    const char* p = v;
    bool ok = true;
    int count = 0;
    while (ok) {
      while (*p == ' ' || *p == '\t' || *p == '\n' || *p == '\r') ++p;
      if (!*p) break;
      char* end = nullptr;
      const double x = std::strtod(p, &end);
      ok = end != p && std::isfinite(x) && (*end == '\0' || *end == ' ' || *end == '\t' || *end == '\n' || *end == '\r');
      p = end;
      ++count;
    }
    if (!ok || count == 0) {
      const std::string shown = text.size() > 40 ? text.substr(0, 40) + "..." : text;
      throw InputError(source + ": " + where + ": <" + el->ValueStr() + "> " + a + " \"" + shown + "\": not a finite number" +
                       (std::string(a) == "xyz" || std::string(a) == "rpy" ? " triple" : ""));
    }
  }
}

void check_numbers(const std::string& text, const std::string& source) {
  TiXmlDocument doc;
  doc.Parse(text.c_str());
  const TiXmlElement* robot = doc.Error() ? nullptr : doc.RootElement();
  if (!robot) return;  // urdfdom says what is wrong
  const std::vector<const char*> xyz_rpy{"xyz", "rpy"};
  for (const TiXmlElement* l = robot->FirstChildElement("link"); l; l = l->NextSiblingElement("link")) {
    const std::string where = "link " + quoted(l->Attribute("name") ? l->Attribute("name") : "");
    for (const TiXmlElement* in = l->FirstChildElement("inertial"); in; in = in->NextSiblingElement("inertial")) {
      if (const TiXmlElement* o = in->FirstChildElement("origin")) check_numbers(o, where + ": <inertial>", xyz_rpy, source);
      if (const TiXmlElement* m = in->FirstChildElement("mass")) check_numbers(m, where + ": <inertial>", {"value"}, source);
      if (const TiXmlElement* i = in->FirstChildElement("inertia"))
        check_numbers(i, where + ": <inertial>", {"ixx", "ixy", "ixz", "iyy", "iyz", "izz"}, source);
    }
  }
  for (const TiXmlElement* j = robot->FirstChildElement("joint"); j; j = j->NextSiblingElement("joint")) {
    const std::string where = "joint " + quoted(j->Attribute("name") ? j->Attribute("name") : "");
    if (const TiXmlElement* o = j->FirstChildElement("origin")) check_numbers(o, where, xyz_rpy, source);
    if (const TiXmlElement* a = j->FirstChildElement("axis")) check_numbers(a, where, {"xyz"}, source);
    if (const TiXmlElement* l = j->FirstChildElement("limit")) check_numbers(l, where, {"lower", "upper", "effort", "velocity"}, source);
  }
}

// rpy of a urdfdom rotation (a quaternion), fixed-axis XYZ. Not
// urdf::Rotation::getRPY: it snaps the pitch to +-pi/2 within 0.26 degrees of
// it. This is KDL's Rotation::GetRPY on the rotation matrix, exact to rounding.
Eigen::Vector3d rpy_of(const urdf::Rotation& q) {
  const Eigen::Matrix3d r = Eigen::Quaterniond(q.w, q.x, q.y, q.z).normalized().toRotationMatrix();
  const double pitch = std::atan2(-r(2, 0), std::hypot(r(0, 0), r(1, 0)));
  if (std::abs(pitch) > std::numbers::pi / 2.0 - 1e-12) return {0.0, pitch, std::atan2(-r(0, 1), r(1, 1))};  // gimbal lock: roll folded into yaw
  return {std::atan2(r(2, 1), r(2, 2)), pitch, std::atan2(r(1, 0), r(0, 0))};
}

Eigen::Vector3d xyz_of(const urdf::Vector3& v) { return {v.x, v.y, v.z}; }

std::string joint_type_name(int t) {
  switch (t) {
    case urdf::Joint::REVOLUTE: return "revolute";
    case urdf::Joint::CONTINUOUS: return "continuous";
    case urdf::Joint::PRISMATIC: return "prismatic";
    case urdf::Joint::FLOATING: return "floating";
    case urdf::Joint::PLANAR: return "planar";
    case urdf::Joint::FIXED: return "fixed";
    default: return "unknown";
  }
}

// "no such link", with the nearest name if one is close (a typo).
std::string missing_link(const urdf::ModelInterface& m, const std::string& field, const std::string& name) {
  std::vector<urdf::LinkSharedPtr> links;
  m.getLinks(links);
  std::string best;
  std::size_t best_d = std::numeric_limits<std::size_t>::max();
  for (const auto& l : links) {
    const std::size_t d = edit_distance(name, l->name);
    if (d < best_d) best_d = d, best = l->name;
  }
  std::string msg = field + " " + quoted(name) + ": no such link in robot " + quoted(m.getName());
  if (!best.empty() && best_d <= std::max<std::size_t>(2, name.size() / 3)) msg += " (did you mean " + quoted(best) + "?)";
  return msg;
}

// The links from `l` up to the root, `l` first.
std::vector<urdf::LinkConstSharedPtr> ancestors(urdf::LinkConstSharedPtr l) {
  std::vector<urdf::LinkConstSharedPtr> up;
  for (; l; l = l->getParent()) up.push_back(l);
  return up;
}

ChainJoint chain_joint(const urdf::ModelInterface& m, const urdf::Joint& j, const std::string& source) {
  const std::string jn = source + ": joint " + quoted(j.name);
  if (j.type != urdf::Joint::REVOLUTE && j.type != urdf::Joint::CONTINUOUS && j.type != urdf::Joint::PRISMATIC &&
      j.type != urdf::Joint::FIXED)
    throw InputError(jn + ": type " + quoted(joint_type_name(j.type)) +
                     ": unsupported joint type (supported: revolute, continuous, prismatic, fixed)");
  if (j.mimic)
    throw InputError(jn + ": mimic of joint " + quoted(j.mimic->joint_name) +
                     ": unsupported (a mimic joint is no independent coordinate; supported: revolute, continuous, prismatic, fixed)");
  ChainJoint c;
  c.name = j.name;
  c.type = j.type == urdf::Joint::REVOLUTE     ? ChainJointType::revolute
           : j.type == urdf::Joint::CONTINUOUS ? ChainJointType::continuous
           : j.type == urdf::Joint::PRISMATIC  ? ChainJointType::prismatic
                                               : ChainJointType::fixed;
  c.origin_xyz_m = xyz_of(j.parent_to_joint_origin_transform.position);
  c.origin_rpy_rad = rpy_of(j.parent_to_joint_origin_transform.rotation);
  c.axis = xyz_of(j.axis);
  if (j.limits && c.type != ChainJointType::fixed) {
    ChainJointLimits lim{j.limits->lower, j.limits->upper, j.limits->velocity, j.limits->effort};
    if (c.type == ChainJointType::continuous) {
      lim.lower = -std::numeric_limits<double>::infinity();
      lim.upper = std::numeric_limits<double>::infinity();
    }
    c.limits = lim;
  }
  const urdf::LinkConstSharedPtr child = m.getLink(j.child_link_name);
  c.child.name = j.child_link_name;
  if (child && child->inertial) {
    const urdf::Inertial& in = *child->inertial;
    c.child.mass_kg = in.mass;
    c.child.com_xyz_m = xyz_of(in.origin.position);
    c.child.com_rpy_rad = rpy_of(in.origin.rotation);
    c.child.ixx = in.ixx;
    c.child.ixy = in.ixy;
    c.child.ixz = in.ixz;
    c.child.iyy = in.iyy;
    c.child.iyz = in.iyz;
    c.child.izz = in.izz;
  }
  return c;
}

}  // namespace

ChainDescription parse_urdf(const std::string& text, const std::string& source, const UrdfChainOptions& options) {
  check_numbers(text, source);
  const ParsedModel parsed = parse_quietly(text);
  if (!parsed.model)
    throw InputError(source + ": not a valid URDF" + (parsed.error.empty() ? std::string() : ": urdfdom: " + parsed.error));
  const urdf::ModelInterface& m = *parsed.model;

  const urdf::LinkConstSharedPtr base = m.getLink(options.base_link);
  if (!base) throw InputError(source + ": " + missing_link(m, "base_link", options.base_link));
  const urdf::LinkConstSharedPtr tip = m.getLink(options.tip_link);
  if (!tip) throw InputError(source + ": " + missing_link(m, "tip_link", options.tip_link));
  if (base == tip) throw InputError(source + ": tip_link " + quoted(tip->name) + " is base_link: the chain has no joints");

  // tip -> base through the parent joints; the tip is below the base iff the
  // base is one of the tip's ancestors.
  const std::vector<urdf::LinkConstSharedPtr> up = ancestors(tip);
  const auto at_base = std::find(up.begin(), up.end(), base);
  if (at_base == up.end()) {
    const std::vector<urdf::LinkConstSharedPtr> base_up = ancestors(base);
    std::string meet;
    for (const auto& l : up)
      if (std::find(base_up.begin(), base_up.end(), l) != base_up.end()) {
        meet = l->name;
        break;
      }
    throw InputError(source + ": tip_link " + quoted(tip->name) + " is not below base_link " + quoted(base->name) +
                     (meet.empty() ? std::string(" (they are in different trees)")
                                   : " (their paths to the root meet at link " + quoted(meet) + ")"));
  }

  ChainDescription d;
  d.source = source;
  d.robot_name = m.getName();
  d.base_link = base->name;
  d.tool_offset_m = options.tool_offset_m;
  d.gravity_m_per_s2 = options.gravity_m_per_s2;
  for (auto l = up.begin(); l != at_base; ++l) d.joints.push_back(chain_joint(m, *(*l)->parent_joint, source));
  std::reverse(d.joints.begin(), d.joints.end());

  std::string why;
  if (!d.IsValid(&why)) throw InputError(source + ": " + why);
  return d;
}

ChainDescription load_urdf_file(const std::string& path, const UrdfChainOptions& options) {
  return parse_urdf(read_input_file(path, "URDF file"), path, options);
}

}  // namespace switchtune
