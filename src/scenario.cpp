#include "switchtune/scenario.hpp"

#include <algorithm>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

namespace switchtune {
namespace {

// ----- schema: every known field, by section -----
const std::map<std::string, std::vector<std::string>>& schema() {
  static const std::map<std::string, std::vector<std::string>> s{
      {"name", {}},
      {"robot", {"link_lengths_m", "masses_kg", "gravity_m_per_s2", "coriolis"}},
      {"environment", {"vertices_m", "restitution", "baumgarte_rate_per_s"}},
      {"reference", {"kind", "waypoints_m", "speed_m_per_s", "max_accel_m_per_s2", "elbow", "time_offset_s"}},
      {"controller",
       {"type", "gamma", "epsilon", "kd", "eta", "mb", "bhat0", "torque_limit_nm", "model_mass_scale",
        "model_length_scale", "model_coriolis"}},
      {"sensors", {"encoder_bits", "velocity", "velocity_filter_hz", "noise_std_rad", "seed"}},
      {"initial", {"q_rad", "dq_rad_per_s", "sigma"}},
      {"simulation",
       {"integrator", "control_rate_hz", "duration_s", "rtol", "atol", "fast_step_s", "fast_order",
        "max_events_per_instant"}},
      {"metrics", {"settle_window_s", "hf_cutoff_hz"}},
  };
  return s;
}


std::string did_you_mean(const std::string& key, const std::vector<std::string>& choices, const std::string& prefix) {
  std::string best;
  std::size_t bd = 1000;
  for (const auto& c : choices) {
    const std::size_t d = edit_distance(key, c);
    if (d < bd) bd = d, best = c;
  }
  if (!best.empty() && bd <= std::max<std::size_t>(2, key.size() / 3)) return " (did you mean '" + prefix + best + "'?)";
  return "";
}

std::string scalar_text(const YAML::Node& n) {
  if (!n.IsDefined() || n.IsNull()) return "null";
  if (n.IsScalar()) return n.Scalar();
  YAML::Emitter e;
  e << YAML::Flow << n;
  return e.c_str();
}

class Reader {
 public:
  Reader(std::string source, std::vector<std::pair<std::string, std::string>> overridden)
      : source_(std::move(source)), overridden_(std::move(overridden)) {}

  [[noreturn]] void fail(const std::string& field, const YAML::Node& value, const std::string& why) const {
    throw InputError(label(field) + ": " + field + ": " + scalar_text(value) + ": " + why);
  }
  /// The label of the last override that set the field (or its section, or a field inside it); else the file.
  std::string label(const std::string& field) const { return label_of(field, overridden_, source_); }
  static std::string label_of(const std::string& field, const std::vector<std::pair<std::string, std::string>>& ov,
                              const std::string& source) {
    for (auto it = ov.rbegin(); it != ov.rend(); ++it) {
      const std::string& k = it->first;
      if (k == field || k.rfind(field + ".", 0) == 0 || field.rfind(k + ".", 0) == 0) return it->second;
    }
    return source;
  }

  double number(const YAML::Node& n, const std::string& field) const {
    if (!n.IsScalar()) fail(field, n, "expected a number");
    try {
      return n.as<double>();
    } catch (const YAML::Exception&) {
      fail(field, n, "expected a number");
    }
  }
  long integer(const YAML::Node& n, const std::string& field) const {
    if (!n.IsScalar()) fail(field, n, "expected an integer");
    try {
      return n.as<long>();
    } catch (const YAML::Exception&) {
      fail(field, n, "expected an integer");
    }
  }
  std::string text(const YAML::Node& n, const std::string& field) const {
    if (!n.IsScalar()) fail(field, n, "expected a string");
    return n.Scalar();
  }
  std::vector<double> numbers(const YAML::Node& n, const std::string& field) const {
    if (!n.IsSequence()) fail(field, n, "expected a list of numbers");
    std::vector<double> v;
    for (std::size_t i = 0; i < n.size(); ++i) v.push_back(number(n[i], field + "[" + std::to_string(i) + "]"));
    return v;
  }
  /// A number (same for every joint) or a list of n numbers.
  std::vector<double> per_joint(const YAML::Node& n, const std::string& field, std::size_t joints) const {
    if (n.IsScalar()) return std::vector<double>(joints, number(n, field));
    return numbers(n, field);
  }
  std::vector<Vec2> points(const YAML::Node& n, const std::string& field) const {
    if (!n.IsSequence()) fail(field, n, "expected a list of [x, y] points");
    std::vector<Vec2> pts;
    for (std::size_t i = 0; i < n.size(); ++i) {
      const std::string f = field + "[" + std::to_string(i) + "]";
      const std::vector<double> xy = numbers(n[i], f);
      if (xy.size() != 2) fail(f, n[i], "expected a point [x, y]");
      pts.emplace_back(xy[0], xy[1]);
    }
    return pts;
  }
  template <class E>
  E choice(const YAML::Node& n, const std::string& field) const {
    const std::string s = text(n, field);
    E e{};
    std::string choices;
    if (!from_string(s, e, &choices)) fail(field, n, "unknown value; choose one of " + choices);
    return e;
  }

 private:
  std::string source_;
  std::vector<std::pair<std::string, std::string>> overridden_;
};

void apply_override(YAML::Node& root, const std::string& ov) {
  const auto eq = ov.find('=');
  if (eq == std::string::npos || eq == 0)
    throw InputError("--set: " + ov + ": expected key=value, e.g. controller.gamma=20");
  const std::string key = ov.substr(0, eq), value = ov.substr(eq + 1);
  std::vector<std::string> parts;
  std::stringstream ss(key);
  for (std::string p; std::getline(ss, p, '.');) parts.push_back(p);
  YAML::Node parsed;
  try {
    parsed = YAML::Load(value);
  } catch (const YAML::Exception& e) {
    throw InputError("--set: " + key + ": " + value + ": malformed value: " + e.msg);
  }
  if (parts.empty() || parts.size() > 2) throw InputError("--set: " + key + ": expected section.field (or section=map, or name=...)");
  if (parts.size() == 1) {
    root[parts[0]] = parsed;
    return;
  }
  YAML::Node sec = root[parts[0]];
  if (sec.IsDefined() && !sec.IsMap() && !sec.IsNull())
    throw InputError("--set: " + key + ": section '" + parts[0] + "' is not a map");
  root[parts[0]][parts[1]] = parsed;
}

void check_unknown(const YAML::Node& root, const Reader& rd) {
  const auto& sch = schema();
  std::vector<std::string> sections;
  for (const auto& [k, v] : sch) sections.push_back(k);
  for (const auto& kv : root) {
    const std::string sec = kv.first.as<std::string>();
    auto it = sch.find(sec);
    if (it == sch.end()) throw InputError(rd.label(sec) + ": " + sec + ": unknown section" + did_you_mean(sec, sections, ""));
    if (sec == "name") continue;
    if (!kv.second.IsMap()) {
      if (kv.second.IsNull()) continue;
      rd.fail(sec, kv.second, "expected a map of fields");
    }
    for (const auto& f : kv.second) {
      const std::string key = f.first.as<std::string>();
      if (std::find(it->second.begin(), it->second.end(), key) == it->second.end()) {
        const std::string full = sec + "." + key;
        throw InputError(rd.label(full) + ": " + full + ": unknown field" + did_you_mean(key, it->second, sec + "."));
      }
    }
  }
}

// Prefix an InputError raised by a parameter struct ("field: value: rule") with its source.
[[noreturn]] void rethrow_with_source(const InputError& e, const Reader& rd) {
  std::string msg = e.what();
  std::string field = msg.substr(0, msg.find(':'));
  const auto br = field.find('[');
  const std::string base = br == std::string::npos ? field : field.substr(0, br);
  throw InputError(rd.label(base) + ": " + msg);
}

}  // namespace

Scenario parse_scenario(const std::string& yaml_text, const std::string& source, const std::vector<std::string>& overrides) {
  return parse_scenario(yaml_text, source, std::vector<OverrideGroup>{OverrideGroup{overrides, "--set"}});
}

Scenario parse_scenario(const std::string& yaml_text, const std::string& source, const std::vector<OverrideGroup>& groups) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::ParserException& e) {
    throw InputError(source + ": line " + std::to_string(e.mark.line + 1) + ", column " + std::to_string(e.mark.column + 1) +
                     ": malformed YAML: " + e.msg);
  }
  if (root.IsNull()) root = YAML::Node(YAML::NodeType::Map);
  if (!root.IsMap()) throw InputError(source + ": the scenario must be a YAML map of sections");
  std::vector<std::pair<std::string, std::string>> overridden;
  for (const auto& g : groups)
    for (const auto& ov : g.overrides) {
      try {
        apply_override(root, ov);
      } catch (const InputError& e) {
        std::string m = e.what();
        if (g.label != "--set" && m.rfind("--set: ", 0) == 0) m = g.label + ": " + m.substr(7);
        throw InputError(m);
      }
      overridden.emplace_back(ov.substr(0, ov.find('=')), g.label);
    }
  const Reader rd(source, overridden);
  check_unknown(root, rd);

  Scenario sc;
  sc.source = source;
  sc.overridden_fields = overridden;
  if (root["name"]) sc.name = rd.text(root["name"], "name");
  const YAML::Node& croot = root;
  auto get = [&](const char* sec, const char* key) -> std::optional<YAML::Node> {
    const YAML::Node s = croot[sec];
    if (!s || !s.IsMap()) return std::nullopt;
    const YAML::Node v = s[key];
    if (!v) return std::nullopt;
    return v;
  };
  auto f = [](const char* sec, const char* key) { return std::string(sec) + "." + key; };
#define ST_NUM(sec, key, dst) \
  if (auto n = get(sec, key)) dst = rd.number(*n, f(sec, key))
#define ST_INT(sec, key, dst) \
  if (auto n = get(sec, key)) dst = static_cast<decltype(dst)>(rd.integer(*n, f(sec, key)))
#define ST_CHOICE(sec, key, dst) \
  if (auto n = get(sec, key)) dst = rd.choice<decltype(dst)>(*n, f(sec, key))

  // robot
  if (auto n = get("robot", "link_lengths_m")) sc.robot.link_length_m = rd.numbers(*n, "robot.link_lengths_m");
  const std::size_t joints = sc.robot.link_length_m.size();
  if (auto n = get("robot", "masses_kg")) sc.robot.mass_kg = rd.per_joint(*n, "robot.masses_kg", joints);
  else sc.robot.mass_kg.resize(joints, 1.0);
  ST_NUM("robot", "gravity_m_per_s2", sc.robot.gravity_m_per_s2);
  ST_CHOICE("robot", "coriolis", sc.robot.coriolis);
  // environment
  if (auto n = get("environment", "vertices_m")) sc.environment.vertices_m = rd.points(*n, "environment.vertices_m");
  ST_NUM("environment", "restitution", sc.environment.restitution);
  ST_NUM("environment", "baumgarte_rate_per_s", sc.environment.baumgarte_rate_per_s);
  // reference
  ST_CHOICE("reference", "kind", sc.reference.kind);
  if (auto n = get("reference", "waypoints_m")) sc.reference.waypoints_m = rd.points(*n, "reference.waypoints_m");
  ST_NUM("reference", "speed_m_per_s", sc.reference.speed_m_per_s);
  ST_NUM("reference", "max_accel_m_per_s2", sc.reference.max_accel_m_per_s2);
  ST_CHOICE("reference", "elbow", sc.reference.elbow);
  ST_NUM("reference", "time_offset_s", sc.reference.time_offset_s);
  // controller
  ST_CHOICE("controller", "type", sc.controller.type);
  ST_NUM("controller", "gamma", sc.controller.gamma);
  ST_NUM("controller", "epsilon", sc.controller.epsilon);
  ST_NUM("controller", "kd", sc.controller.kd);
  ST_NUM("controller", "eta", sc.controller.eta);
  if (auto n = get("controller", "mb")) sc.controller.mb = rd.per_joint(*n, "controller.mb", joints);
  else sc.controller.mb.resize(joints, 0.2);
  if (auto n = get("controller", "bhat0")) sc.controller.bhat0 = rd.per_joint(*n, "controller.bhat0", joints);
  else sc.controller.bhat0.assign(joints, 0.0);
  ST_NUM("controller", "torque_limit_nm", sc.controller.torque_limit_nm);
  ST_NUM("controller", "model_mass_scale", sc.controller.model_mass_scale);
  ST_NUM("controller", "model_length_scale", sc.controller.model_length_scale);
  ST_CHOICE("controller", "model_coriolis", sc.controller.model_coriolis);
  // sensors
  ST_INT("sensors", "encoder_bits", sc.sensors.encoder_bits);
  ST_CHOICE("sensors", "velocity", sc.sensors.velocity);
  ST_NUM("sensors", "velocity_filter_hz", sc.sensors.velocity_filter_hz);
  ST_NUM("sensors", "noise_std_rad", sc.sensors.noise_std_rad);
  if (auto n = get("sensors", "seed")) {
    const long s = rd.integer(*n, "sensors.seed");
    if (s < 0) rd.fail("sensors.seed", *n, "must be >= 0");
    sc.sensors.seed = static_cast<std::uint64_t>(s);
  }
  // initial
  if (auto n = get("initial", "q_rad"); n && !n->IsNull()) sc.initial_q_rad = rd.numbers(*n, "initial.q_rad");
  if (auto n = get("initial", "dq_rad_per_s")) sc.initial_dq_rad_per_s = rd.per_joint(*n, "initial.dq_rad_per_s", joints);
  else sc.initial_dq_rad_per_s.assign(joints, 0.0);
  ST_INT("initial", "sigma", sc.initial_sigma);
  // simulation
  ST_CHOICE("simulation", "integrator", sc.simulation.integrator.kind);
  ST_NUM("simulation", "control_rate_hz", sc.simulation.control_rate_hz);
  ST_NUM("simulation", "duration_s", sc.simulation.duration_s);
  ST_NUM("simulation", "rtol", sc.simulation.integrator.rtol);
  ST_NUM("simulation", "atol", sc.simulation.integrator.atol);
  bool step_given = false;
  if (auto n = get("simulation", "fast_step_s"); n && !n->IsNull()) {
    sc.simulation.integrator.fast_step_s = rd.number(*n, "simulation.fast_step_s");
    step_given = true;
  }
  ST_INT("simulation", "fast_order", sc.simulation.integrator.fast_order);
  ST_INT("simulation", "max_events_per_instant", sc.simulation.max_events_per_instant);
  // metrics
  ST_NUM("metrics", "settle_window_s", sc.metrics.settle_window_s);
  ST_NUM("metrics", "hf_cutoff_hz", sc.metrics.hf_cutoff_hz);
#undef ST_NUM
#undef ST_INT
#undef ST_CHOICE

  // Validate every value-level rule now, so a bad file fails before anything runs.
  std::string why;
  try {
    if (!sc.robot.IsValid(&why)) throw InputError(why);
    if (!sc.environment.IsValid(&why)) throw InputError(why);
    if (!sc.reference.IsValid(&why)) throw InputError(why);
    if (!sc.controller.IsValid(static_cast<int>(joints), &why)) throw InputError(why);
    if (!sc.sensors.IsValid(&why)) throw InputError(why);
    if (!sc.simulation.IsValid(&why)) throw InputError(why);
    if (!sc.metrics.IsValid(&why)) throw InputError(why);
  } catch (const InputError& e) {
    rethrow_with_source(e, rd);
  }
  if (!step_given) sc.simulation.integrator.fast_step_s = 1.0 / sc.simulation.control_rate_hz;
  const int segs = static_cast<int>(sc.environment.vertices_m.size()) - 1;
  if (sc.initial_sigma < 1 || sc.initial_sigma > segs)
    rd.fail("initial.sigma", YAML::Node(sc.initial_sigma), "must be a segment index in [1, " + std::to_string(segs) + "]");
  if (sc.initial_q_rad && sc.initial_q_rad->size() != joints)
    rd.fail("initial.q_rad", *get("initial", "q_rad"), "needs " + std::to_string(joints) + " entries");
  if (sc.initial_dq_rad_per_s.size() != joints)
    rd.fail("initial.dq_rad_per_s", get("initial", "dq_rad_per_s").value_or(YAML::Node()), "needs " + std::to_string(joints) + " entries");
  return sc;
}

Scenario load_scenario_file(const std::string& path, const std::vector<std::string>& overrides) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open the scenario file");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_scenario(ss.str(), path, overrides);
}

Scenario load_scenario(const std::string& path, const std::vector<OverrideGroup>& groups) {
  if (path.empty()) return parse_scenario(embedded_paper_scenario_yaml(), "<embedded paper.yaml>", groups);
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open the scenario file");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_scenario(ss.str(), path, groups);
}

Scenario load_default_scenario(const std::vector<std::string>& overrides) {
  return parse_scenario(embedded_paper_scenario_yaml(), "<embedded paper.yaml>", overrides);
}

SystemModel build_system(const Scenario& sc) {
  try {
    PlanarArm arm(sc.robot);
    Guide guide(sc.environment);
    Reference ref(sc.reference, arm);
    ControlLaw law(sc.controller, arm);
    SensorModel sensors(sc.sensors);
    return SystemModel{arm, guide, ref, law, sensors};
  } catch (const InputError& e) {
    throw InputError(with_source(sc, e.what()));
  }
}

std::string source_of(const Scenario& sc, const std::string& field) {
  return Reader::label_of(field, sc.overridden_fields, sc.source);
}

std::string with_source(const Scenario& sc, const std::string& msg) {
  std::string field = msg.substr(0, msg.find(':'));
  field = field.substr(0, field.find('['));
  return source_of(sc, field) + ": " + msg;
}

InitialState initial_state(const Scenario& sc) {
  InitialState is;
  const int n = static_cast<int>(sc.robot.link_length_m.size());
  if (sc.initial_q_rad) is.q = Vec(Eigen::Map<const Eigen::VectorXd>(sc.initial_q_rad->data(), n));
  is.dq = Eigen::Map<const Eigen::VectorXd>(sc.initial_dq_rad_per_s.data(), n);
  is.mode = Mode{sc.initial_sigma - 1, false};
  return is;
}

namespace {
YAML::Node seq(const std::vector<double>& v) {
  YAML::Node n(YAML::NodeType::Sequence);
  for (double x : v) n.push_back(x);
  n.SetStyle(YAML::EmitterStyle::Flow);
  return n;
}
YAML::Node pts(const std::vector<Vec2>& v) {
  YAML::Node n(YAML::NodeType::Sequence);
  for (const auto& p : v) n.push_back(seq({p.x(), p.y()}));
  n.SetStyle(YAML::EmitterStyle::Flow);
  return n;
}
}  // namespace

YAML::Node to_yaml(const Scenario& sc) {
  YAML::Node r;
  r["name"] = sc.name;
  auto s = [](std::string_view v) { return std::string(v); };
  r["robot"]["link_lengths_m"] = seq(sc.robot.link_length_m);
  r["robot"]["masses_kg"] = seq(sc.robot.mass_kg);
  r["robot"]["gravity_m_per_s2"] = sc.robot.gravity_m_per_s2;
  r["robot"]["coriolis"] = s(to_string(sc.robot.coriolis));
  r["environment"]["vertices_m"] = pts(sc.environment.vertices_m);
  r["environment"]["restitution"] = sc.environment.restitution;
  r["environment"]["baumgarte_rate_per_s"] = sc.environment.baumgarte_rate_per_s;
  r["reference"]["kind"] = s(to_string(sc.reference.kind));
  r["reference"]["waypoints_m"] = pts(sc.reference.waypoints_m);
  r["reference"]["speed_m_per_s"] = sc.reference.speed_m_per_s;
  r["reference"]["max_accel_m_per_s2"] = sc.reference.max_accel_m_per_s2;
  r["reference"]["elbow"] = s(to_string(sc.reference.elbow));
  r["reference"]["time_offset_s"] = sc.reference.time_offset_s;
  r["controller"]["type"] = s(to_string(sc.controller.type));
  r["controller"]["gamma"] = sc.controller.gamma;
  r["controller"]["epsilon"] = sc.controller.epsilon;
  r["controller"]["kd"] = sc.controller.kd;
  r["controller"]["eta"] = sc.controller.eta;
  r["controller"]["mb"] = seq(sc.controller.mb);
  r["controller"]["bhat0"] = seq(sc.controller.bhat0);
  r["controller"]["torque_limit_nm"] = sc.controller.torque_limit_nm;
  r["controller"]["model_mass_scale"] = sc.controller.model_mass_scale;
  r["controller"]["model_length_scale"] = sc.controller.model_length_scale;
  r["controller"]["model_coriolis"] = s(to_string(sc.controller.model_coriolis));
  r["sensors"]["encoder_bits"] = sc.sensors.encoder_bits;
  r["sensors"]["velocity"] = s(to_string(sc.sensors.velocity));
  r["sensors"]["velocity_filter_hz"] = sc.sensors.velocity_filter_hz;
  r["sensors"]["noise_std_rad"] = sc.sensors.noise_std_rad;
  r["sensors"]["seed"] = sc.sensors.seed;
  if (sc.initial_q_rad) r["initial"]["q_rad"] = seq(*sc.initial_q_rad);
  else r["initial"]["q_rad"] = YAML::Node(YAML::NodeType::Null);
  r["initial"]["dq_rad_per_s"] = seq(sc.initial_dq_rad_per_s);
  r["initial"]["sigma"] = sc.initial_sigma;
  r["simulation"]["integrator"] = s(to_string(sc.simulation.integrator.kind));
  r["simulation"]["control_rate_hz"] = sc.simulation.control_rate_hz;
  r["simulation"]["duration_s"] = sc.simulation.duration_s;
  r["simulation"]["rtol"] = sc.simulation.integrator.rtol;
  r["simulation"]["atol"] = sc.simulation.integrator.atol;
  r["simulation"]["fast_step_s"] = sc.simulation.integrator.fast_step_s;
  r["simulation"]["fast_order"] = sc.simulation.integrator.fast_order;
  r["simulation"]["max_events_per_instant"] = sc.simulation.max_events_per_instant;
  r["metrics"]["settle_window_s"] = sc.metrics.settle_window_s;
  r["metrics"]["hf_cutoff_hz"] = sc.metrics.hf_cutoff_hz;
  return r;
}

nlohmann::json yaml_to_json(const YAML::Node& n) {
  switch (n.Type()) {
    case YAML::NodeType::Null:
    case YAML::NodeType::Undefined: return nullptr;
    case YAML::NodeType::Sequence: {
      nlohmann::json a = nlohmann::json::array();
      for (const auto& e : n) a.push_back(yaml_to_json(e));
      return a;
    }
    case YAML::NodeType::Map: {
      nlohmann::json o = nlohmann::json::object();
      for (const auto& kv : n) o[kv.first.as<std::string>()] = yaml_to_json(kv.second);
      return o;
    }
    case YAML::NodeType::Scalar: {
      const std::string& s = n.Scalar();
      if (n.Tag() == "!") return s;  // quoted
      if (s == "true" || s == "false") return s == "true";
      long long i;
      double d;
      if (YAML::convert<long long>::decode(n, i) && s.find_first_of(".eE") == std::string::npos) return i;
      if (YAML::convert<double>::decode(n, d)) return d;
      return s;
    }
  }
  return nullptr;
}

}  // namespace switchtune
