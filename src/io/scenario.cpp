#include "switchtune/io/scenario_yaml.hpp"

#include "switchtune/core/gains.hpp"
#include "switchtune/io/digest.hpp"
#include "switchtune/io/integer_text.hpp"
#include "switchtune/io/number_format.hpp"
#include "switchtune/io/urdf.hpp"

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <type_traits>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

namespace switchtune {
namespace {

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

/// A value as it appears in a message: flow YAML, cut after 80 characters.
std::string scalar_text(const YAML::Node& n) {
  std::string t;
  if (!n.IsDefined() || n.IsNull()) {
    t = "null";
  } else if (n.IsScalar()) {
    t = n.Scalar();
  } else {
    YAML::Emitter e;
    e << YAML::Flow << n;
    t = e.c_str();
  }
  if (t.size() > 80) t = t.substr(0, 77) + "... (" + std::to_string(t.size()) + " characters)";
  return t;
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
    // A list element ("controller.mb[1]") belongs to its field.
    const std::string f = field.substr(0, field.find('['));
    for (auto it = ov.rbegin(); it != ov.rend(); ++it) {
      const std::string& k = it->first;
      if (k == f || k.rfind(f + ".", 0) == 0 || f.rfind(k + ".", 0) == 0) return it->second;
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
  /// An integer of type T, range-checked before narrowing (no silent wrap-around).
  template <class T>
  T integer(const YAML::Node& n, const std::string& field) const {
    if (!n.IsScalar()) fail(field, n, "expected an integer");
    // Decimal, whole, in T's range: no wrap (-1 is not 2^64 - 1), no clamp.
    T v{};
    if (const auto why = parse_integer(n.Scalar(), v)) {
      using L = std::numeric_limits<T>;
      if (why->starts_with("out of range"))
        fail(field, n, "out of the range of the integer type [" + std::to_string(L::min()) + ", " + std::to_string(L::max()) + "]");
      fail(field, n, *why);
    }
    return v;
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
  /// Points of 2 or 3 coordinates (Reference checks they agree with the robot).
  std::vector<TaskVec> task_points(const YAML::Node& n, const std::string& field) const {
    if (!n.IsSequence()) fail(field, n, "expected a list of [x, y] or [x, y, z] points");
    std::vector<TaskVec> pts;
    for (std::size_t i = 0; i < n.size(); ++i) {
      const std::string f = field + "[" + std::to_string(i) + "]";
      const std::vector<double> xs = numbers(n[i], f);
      if (xs.size() != 2 && xs.size() != 3) fail(f, n[i], "expected a point [x, y] or [x, y, z]");
      pts.emplace_back(Eigen::Map<const Eigen::VectorXd>(xs.data(), static_cast<Eigen::Index>(xs.size())));
    }
    return pts;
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

  /// Read a field into `dst` by its C++ type.
  template <class T>
  void read(const YAML::Node& n, const std::string& field, T& dst) const {
    if constexpr (std::is_same_v<T, double>) dst = number(n, field);
    else if constexpr (std::is_same_v<T, std::string>) dst = text(n, field);
    else if constexpr (std::is_enum_v<T>) dst = choice<T>(n, field);
    else if constexpr (std::is_integral_v<T>) dst = integer<T>(n, field);
    else if constexpr (std::is_same_v<T, std::vector<double>>) dst = numbers(n, field);
    else if constexpr (std::is_same_v<T, std::vector<Vec2>>) dst = points(n, field);
    else if constexpr (std::is_same_v<T, std::vector<TaskVec>>) dst = task_points(n, field);
    else if constexpr (std::is_same_v<T, std::vector<int>>) {
      if (!n.IsSequence()) fail(field, n, "expected a list of integers");
      dst.clear();
      for (std::size_t i = 0; i < n.size(); ++i) dst.push_back(integer<int>(n[i], field + "[" + std::to_string(i) + "]"));
    }
    else static_assert(sizeof(T) == 0, "no reader for this field type");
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
  if (parts.empty() || parts.size() > 2 || key.back() == '.' || std::any_of(parts.begin(), parts.end(), [](const std::string& p) { return p.empty(); }))
    throw InputError("--set: " + key + ": expected section.field (or section=map, or name=...)");
  if (parts.size() == 1) {
    root[parts[0]] = parsed;
    return;
  }
  YAML::Node sec = root[parts[0]];
  if (sec.IsDefined() && !sec.IsMap() && !sec.IsNull())
    throw InputError("--set: " + key + ": section '" + parts[0] + "' is not a map");
  root[parts[0]][parts[1]] = parsed;
}

// ----- the one table of scenario fields -----
// Every field a scenario may hold, in file order: its documentation (docs/scenario.md's
// tables are generated from it), how it is read, and how it is written back (to_yaml).
// The schema used for unknown-field checks and the did-you-mean comes from it too.

YAML::Node seq(const std::vector<double>& v) {
  YAML::Node n(YAML::NodeType::Sequence);
  for (double x : v) n.push_back(x);
  n.SetStyle(YAML::EmitterStyle::Flow);
  return n;
}
YAML::Node emit(double v) { return YAML::Node(v); }
YAML::Node emit(int v) { return YAML::Node(v); }
YAML::Node emit(std::uint64_t v) { return YAML::Node(v); }
YAML::Node emit(const std::string& v) { return YAML::Node(v); }
template <class E>
  requires std::is_enum_v<E>
YAML::Node emit(E v) {
  return YAML::Node(std::string(to_string(v)));
}
YAML::Node emit(const std::vector<double>& v) { return seq(v); }
YAML::Node emit(const std::vector<Vec2>& v) {
  YAML::Node n(YAML::NodeType::Sequence);
  for (const auto& p : v) n.push_back(seq({p.x(), p.y()}));
  n.SetStyle(YAML::EmitterStyle::Flow);
  return n;
}
YAML::Node emit(const std::vector<TaskVec>& v) {
  YAML::Node n(YAML::NodeType::Sequence);
  for (const auto& p : v) n.push_back(seq(std::vector<double>(p.data(), p.data() + p.size())));
  n.SetStyle(YAML::EmitterStyle::Flow);
  return n;
}
YAML::Node emit(const std::vector<int>& v) {
  YAML::Node n(YAML::NodeType::Sequence);
  for (int x : v) n.push_back(x);
  n.SetStyle(YAML::EmitterStyle::Flow);
  return n;
}
/// Not written (to_yaml skips it): a field at a default that keeps older files' hashes.
YAML::Node omitted() { return YAML::Node(YAML::NodeType::Undefined); }
YAML::Node emit(const std::optional<std::vector<double>>& v) {
  return v ? seq(*v) : YAML::Node(YAML::NodeType::Null);
}

/// "`a`\|`b`" from an enum's accepted names.
template <class E>
std::string choices_md() {
  E e{};
  std::string c, out;
  from_string("", e, &c);
  std::stringstream ss(c);
  for (std::string w; ss >> w;)
    if (w != "|") out += (out.empty() ? "`" : "\\|`") + w + "`";
  return out;
}

struct ParseState {
  std::size_t joints = 0;
  bool fast_step_given = false;
  const Reader* reader = nullptr;  // for the absent() callbacks' messages
};

struct Field {
  ScenarioFieldDoc doc;
  /// Called when the field is present.
  void (*read)(const Reader&, const YAML::Node&, const std::string& field, Scenario&, ParseState&);
  /// Called when it is absent (defaults that depend on other fields); may be null.
  void (*absent)(Scenario&, ParseState&);
  YAML::Node (*write)(const Scenario&);
};

#define ST_FIELD(sec, key, member, type, unit, range, meaning)                                                   \
  Field{{sec, key, type, unit, "", range, meaning},                                                                \
        [](const Reader& rd, const YAML::Node& n, const std::string& f, Scenario& sc, ParseState&) { rd.read(n, f, sc.member); }, \
        nullptr, [](const Scenario& sc) { return emit(sc.member); }}
#define ST_CHOICE(sec, key, member, range, meaning) \
  ST_FIELD(sec, key, member, choices_md<std::remove_cvref_t<decltype(Scenario{}.member)>>(), "–", range, meaning)
#define ST_PER_JOINT(sec, key, member, dflt, unit, default_text, range, meaning)                                 \
  Field{{sec, key, "number\\|list", unit, default_text, range, meaning},                                            \
        [](const Reader& rd, const YAML::Node& n, const std::string& f, Scenario& sc, ParseState& st) {            \
          sc.member = rd.per_joint(n, f, st.joints);                                                               \
        },                                                                                                         \
        [](Scenario& sc, ParseState& st) { sc.member.assign(st.joints, dflt); },                                   \
        [](const Scenario& sc) { return emit(sc.member); }}

/// Loads robot.urdf (if set) with the fields beside it into sc.urdf.chain and
/// sets the joint count; idempotent. Every problem names its field.
void load_urdf_robot(const Reader& rd, Scenario& sc, ParseState& st) {
  UrdfRobot& u = sc.urdf;
  if (u.path.empty() || u.chain) {
    if (!u.path.empty()) st.joints = static_cast<std::size_t>(u.chain->dof());
    return;
  }
  auto need = [&](const std::string& v, const char* key) {
    if (v.empty()) throw InputError(rd.label(std::string("robot.") + key) + ": robot." + key + ": required with robot.urdf");
  };
  need(u.base_link, "base_link");
  need(u.tip_link, "tip_link");
  auto vec3 = [&](const std::vector<double>& v, const char* key, double limit) {
    for (std::size_t i = 0; i < v.size(); ++i)
      if (!std::isfinite(v[i]) || std::abs(v[i]) > limit)
        throw InputError(rd.label(std::string("robot.") + key) + ": robot." + key + "[" + std::to_string(i) +
                         "]: " + number_text(v[i]) + ": must be finite, |x| <= " + number_text(limit));
    return Eigen::Vector3d(v[0], v[1], v[2]);
  };
  UrdfChainOptions o;
  o.base_link = u.base_link;
  o.tip_link = u.tip_link;
  o.tool_offset_m = vec3(u.tool_offset_m, "tool_offset_m", 1000.0);
  o.gravity_m_per_s2 = vec3(u.gravity_m_per_s2, "gravity_vector_m_per_s2", 1000.0);
  const std::string label = rd.label("robot.urdf") + ": robot.urdf: ";
  std::string text;
  try {
    text = read_input_file(u.path, "URDF file");
  } catch (const InputError& e) {
    throw InputError(label + e.what());
  }
  const std::string hash = fnv1a_hex(text);
  if (!u.fnv1a.empty() && u.fnv1a != hash)
    throw InputError(rd.label("robot.urdf_fnv1a") + ": robot.urdf_fnv1a: " + u.fnv1a + ": " + u.path +
                     " has FNV-1a " + hash + ": the URDF changed since this scenario was written");
  u.fnv1a = hash;
  try {
    u.chain = KdlChain(parse_urdf(text, u.path, o), u.coordinates);
  } catch (const InputError& e) {
    throw InputError(label + e.what());
  }
  st.joints = static_cast<std::size_t>(u.chain->dof());
}

/// A gain's valid range as the scenario docs write it (GainRule).
std::string gain_range_md(const GainField& g) {
  switch (g.rule) {
    case GainRule::positive: return "(0, 1e9]";
    case GainRule::any_sign: return "[−1e9, 1e9]";
    case GainRule::nonnegative: return "[0, 1e9]";
  }
  return {};
}
/// A scalar gain's row: key, unit and range from the gain table (core/gains.hpp).
#define ST_GAIN(gain, member, meaning) \
  ST_FIELD("controller", std::string(gain.name), member, "number", std::string(gain.unit), gain_range_md(gain), meaning)
static_assert(kGainFields[0].name == "gamma" && kGainFields[1].name == "epsilon" && kGainFields[2].name == "kd" &&
              kGainFields[3].name == "eta", "the controller rows below name their members");

const std::vector<Field>& fields() {
  static const std::vector<Field> t{
      Field{{"name", "", "string", "–", "", "1–64 of `A-Za-z0-9-_.`, not starting with `.`", "Run name. The default output folders are `results/<name>/simulation`, `…/verification` and `…/tuning`."},
            [](const Reader& rd, const YAML::Node& n, const std::string& f, Scenario& sc, ParseState&) {
              sc.name = rd.text(n, f);
              // The default output folder is results/<name>/: the name must stay inside it.
              const bool bad_char = std::any_of(sc.name.begin(), sc.name.end(), [](unsigned char c) {
                return !(std::isalnum(c) || c == '-' || c == '_' || c == '.');
              });
              if (sc.name.empty() || sc.name.size() > 64 || bad_char || sc.name.front() == '.')
                rd.fail(f, n, "must be 1-64 characters of letters, digits, '-', '_' and '.', not starting with '.' "
                              "(it names the folder results/<name>/)");
            },
            nullptr, [](const Scenario& sc) { return emit(sc.name); }},
      // robot: a URDF chain ...
      Field{{"robot", "urdf", "string or `null`", "–", "`null`",
             "a URDF file (≤ 4 MiB; only links, inertials and joints are read, no meshes); a relative path is relative "
             "to the scenario file's folder (to the working folder when given by --set)",
             "A serial robot from a URDF, evaluated with KDL (docs/robots.md). `null`: the paper's analytic planar arm "
             "of `link_lengths_m` and `masses_kg`."},
            [](const Reader& rd, const YAML::Node& n, const std::string& f, Scenario& sc, ParseState&) {
              if (n.IsNull()) return;
              const std::string path = rd.text(n, f);
              if (path.empty() || path.size() > 4096 || path.find('\0') != std::string::npos)
                rd.fail(f, n, "must name a file (1-4096 characters)");
              std::filesystem::path p(path);
              const std::string from = rd.label(f);
              if (p.is_relative() && from == sc.source && !sc.source.empty() && sc.source.front() != '<')
                p = std::filesystem::path(sc.source).parent_path() / p;
              std::error_code ec;
              const auto abs = std::filesystem::absolute(p, ec);
              sc.urdf.path = (ec ? p : abs.lexically_normal()).string();
            },
            nullptr, [](const Scenario& sc) { return sc.urdf.path.empty() ? omitted() : emit(sc.urdf.path); }},
      Field{{"robot", "base_link", "string", "–", "`\"\"`", "with `urdf`: a link of the URDF", "The fixed base; its frame is the world frame."},
            [](const Reader& rd, const YAML::Node& n, const std::string& f, Scenario& sc, ParseState&) { sc.urdf.base_link = rd.text(n, f); },
            nullptr, [](const Scenario& sc) { return sc.urdf.path.empty() ? omitted() : emit(sc.urdf.base_link); }},
      Field{{"robot", "tip_link", "string", "–", "`\"\"`", "with `urdf`: a link below `base_link`",
             "The last link of the chain (the joints between the two are the robot's)."},
            [](const Reader& rd, const YAML::Node& n, const std::string& f, Scenario& sc, ParseState&) { sc.urdf.tip_link = rd.text(n, f); },
            nullptr, [](const Scenario& sc) { return sc.urdf.path.empty() ? omitted() : emit(sc.urdf.tip_link); }},
      Field{{"robot", "tool_offset_m", "[x, y, z]", "m", "`[0, 0, 0]`", "with `urdf`: finite, each \\|·\\| ≤ 1000",
             "The tool point in `tip_link`'s frame: the point that slides on the constraints."},
            [](const Reader& rd, const YAML::Node& n, const std::string& f, Scenario& sc, ParseState&) {
              sc.urdf.tool_offset_m = rd.numbers(n, f);
              if (sc.urdf.tool_offset_m.size() != 3) rd.fail(f, n, "expected [x, y, z]");
            },
            nullptr, [](const Scenario& sc) { return sc.urdf.path.empty() ? omitted() : emit(sc.urdf.tool_offset_m); }},
      Field{{"robot", "coordinates", "`relative`\\|`absolute`", "–", "`relative`",
             "with `urdf`; `absolute` only for a planar chain (revolute joints about parallel axes of one sense)",
             "Joint coordinates of the whole run (state, controller, trace). `relative`: the URDF's joint angles. "
             "`absolute`: each angle from the base's zero direction, q_abs,i = q_rel,1 + … + q_rel,i (the paper's "
             "convention, SPEC §8)."},
            [](const Reader& rd, const YAML::Node& n, const std::string& f, Scenario& sc, ParseState&) {
              const std::string v = rd.text(n, f);
              if (v == "relative") sc.urdf.coordinates = JointCoordinates::relative;
              else if (v == "absolute") sc.urdf.coordinates = JointCoordinates::absolute;
              else rd.fail(f, n, "unknown value; choose one of relative | absolute");
            },
            nullptr,
            [](const Scenario& sc) {
              return sc.urdf.path.empty() ? omitted() : emit(std::string(to_string(sc.urdf.coordinates)));
            }},
      Field{{"robot", "gravity_vector_m_per_s2", "[gx, gy, gz]", "m/s²", "`[0, 0, -9.81]`",
             "with `urdf`: each entry in [−1000, 1000]", "Gravity in `base_link`'s frame (a URDF has none)."},
            [](const Reader& rd, const YAML::Node& n, const std::string& f, Scenario& sc, ParseState&) {
              sc.urdf.gravity_m_per_s2 = rd.numbers(n, f);
              if (sc.urdf.gravity_m_per_s2.size() != 3) rd.fail(f, n, "expected [gx, gy, gz]");
            },
            nullptr, [](const Scenario& sc) { return sc.urdf.path.empty() ? omitted() : emit(sc.urdf.gravity_m_per_s2); }},
      Field{{"robot", "urdf_fnv1a", "string", "–", "the file's", "with `urdf`: 16 hex digits",
             "FNV-1a of the URDF text. Written with every scenario a tool writes back (tuned_scenario.yaml); when "
             "given, the file must still have it (\"URDF changed since this scenario was written\")."},
            [](const Reader& rd, const YAML::Node& n, const std::string& f, Scenario& sc, ParseState&) { sc.urdf.fnv1a = rd.text(n, f); },
            nullptr, [](const Scenario& sc) { return sc.urdf.path.empty() ? omitted() : emit(sc.urdf.fnv1a); }},
      // ... or the analytic planar arm
      Field{{"robot", "link_lengths_m", "list", "m", "",
             "1–8 entries, each in (0, 1000]. The reference's closed-form IK needs **exactly 2**. Not with `urdf`.",
             "Link lengths l_i. Their count fixes n."},
            [](const Reader& rd, const YAML::Node& n, const std::string& f, Scenario& sc, ParseState& st) {
              load_urdf_robot(rd, sc, st);
              if (sc.urdf.chain) rd.fail(f, n, "not with robot.urdf (the URDF gives the links)");
              sc.robot.link_lengths_m = rd.numbers(n, f);
              st.joints = sc.robot.link_lengths_m.size();
            },
            [](Scenario& sc, ParseState& st) {
              load_urdf_robot(*st.reader, sc, st);
              if (!sc.urdf.chain) st.joints = sc.robot.link_lengths_m.size();
            },
            [](const Scenario& sc) { return sc.urdf.chain ? omitted() : emit(sc.robot.link_lengths_m); }},
      Field{{"robot", "masses_kg", "number\\|list", "kg", "1.0 per link",
             "n entries, each in [0, 1e6]; the tip mass (last entry) > 0, and M must be positive definite at a generic "
             "configuration (so not too many zero masses). Not with `urdf`.",
             "Point mass at the tip of link i."},
            [](const Reader& rd, const YAML::Node& n, const std::string& f, Scenario& sc, ParseState& st) {
              if (sc.urdf.chain) rd.fail(f, n, "not with robot.urdf (the URDF gives the masses)");
              sc.robot.masses_kg = rd.per_joint(n, f, st.joints);
            },
            [](Scenario& sc, ParseState& st) {
              if (!sc.urdf.chain) sc.robot.masses_kg.assign(st.joints, 1.0);
            },
            [](const Scenario& sc) { return sc.urdf.chain ? omitted() : emit(sc.robot.masses_kg); }},
      Field{{"robot", "gravity_m_per_s2", "number", "m/s²", "", "[−1000, 1000]. Not with `urdf` (see `gravity_vector_m_per_s2`).",
             "g, acting along −y."},
            [](const Reader& rd, const YAML::Node& n, const std::string& f, Scenario& sc, ParseState&) {
              if (sc.urdf.chain) rd.fail(f, n, "not with robot.urdf (use robot.gravity_vector_m_per_s2)");
              rd.read(n, f, sc.robot.gravity_m_per_s2);
            },
            nullptr, [](const Scenario& sc) { return sc.urdf.chain ? omitted() : emit(sc.robot.gravity_m_per_s2); }},
      Field{{"robot", "coriolis", choices_md<CoriolisModel>(), "–", "", "–. Not with `urdf` (Christoffel only).",
             "The plant's C. `paper_eq61` is eq. (61) as printed, with the wrong sign on (2,1), so it fails P2."},
            [](const Reader& rd, const YAML::Node& n, const std::string& f, Scenario& sc, ParseState&) {
              if (sc.urdf.chain) rd.fail(f, n, "not with robot.urdf (a URDF robot has the Christoffel C)");
              rd.read(n, f, sc.robot.coriolis);
            },
            nullptr, [](const Scenario& sc) { return sc.urdf.chain ? omitted() : emit(sc.robot.coriolis); }},
      // environment
      ST_FIELD("environment", "vertices_m", environment.vertices_m, "point list", "m",
               "≥ 2 finite points. Consecutive points must differ (≥ 1e-9 m).",
               "Guide polyline (see above). The default is the paper's L with its corner at (0.5, 1.2)."),
      Field{{"environment", "faces", "list of {normal: [x, y, z], offset_m: d}", "m", "`[]` = the planar guide",
             "≥ 1 face; each normal finite and nonzero (normalised), offset finite, \\|·\\| ≤ 1000; consecutive faces not "
             "parallel; every face carries at least one leg of the reference (both ends on it), and every leg lies on "
             "a face (\\|φ\\| ≤ 1e-9 m at both ends). Only for a robot whose tool moves in 3-D, which needs them.",
             "Constraint faces n·p = d in 3-D (docs/robots.md): face k switches to face k+1 where the tool crosses face "
             "k+1's plane. σ = k on face k, k.5 in the corner between faces k and k+1. Replaces `vertices_m`."},
            [](const Reader& rd, const YAML::Node& n, const std::string& f, Scenario& sc, ParseState&) {
              if (!n.IsSequence()) rd.fail(f, n, "expected a list of {normal: [x, y, z], offset_m: d}");
              if (n.size() > 64) rd.fail(f, n, "more than 64 faces");
              sc.faces.clear();
              for (std::size_t i = 0; i < n.size(); ++i) {
                const std::string fi = f + "[" + std::to_string(i) + "]";
                const YAML::Node& e = n[i];
                if (!e.IsMap()) rd.fail(fi, e, "expected {normal: [x, y, z], offset_m: d}");
                for (const auto& kv : e) {
                  const std::string k = kv.first.IsScalar() ? kv.first.Scalar() : std::string("?");
                  if (k != "normal" && k != "offset_m") rd.fail(fi + "." + k, kv.second, "unknown key (a face has normal and offset_m)");
                }
                if (!e["normal"]) rd.fail(fi + ".normal", e, "required");
                if (!e["offset_m"]) rd.fail(fi + ".offset_m", e, "required");
                const std::vector<double> nv = rd.numbers(e["normal"], fi + ".normal");
                if (nv.size() != 3) rd.fail(fi + ".normal", e["normal"], "expected [x, y, z]");
                const double nn = std::sqrt(nv[0] * nv[0] + nv[1] * nv[1] + nv[2] * nv[2]);
                if (!(nn > 0.0) || !std::isfinite(nn) || nn > 1e6)
                  rd.fail(fi + ".normal", e["normal"], "must be finite and nonzero (it is normalised)");
                const double d = rd.number(e["offset_m"], fi + ".offset_m");
                if (!std::isfinite(d) || std::abs(d) > 1000.0) rd.fail(fi + ".offset_m", e["offset_m"], "must be finite, |d| <= 1000");
                sc.faces.push_back(FacePlane{Eigen::Vector3d(nv[0], nv[1], nv[2]), d});
              }
              if (sc.faces.empty()) rd.fail(f, n, "needs at least one face (or leave it out for the planar guide)");
            },
            nullptr,
            [](const Scenario& sc) {
              if (sc.faces.empty()) return omitted();
              YAML::Node l(YAML::NodeType::Sequence);
              for (const FacePlane& fp : sc.faces) {
                YAML::Node m;
                m["normal"] = seq({fp.normal.x(), fp.normal.y(), fp.normal.z()});
                m["offset_m"] = fp.offset_m;
                m.SetStyle(YAML::EmitterStyle::Flow);
                l.push_back(m);
              }
              return l;
            }},
      ST_FIELD("environment", "restitution", environment.restitution, "number", "–", "0",
               "Impact at a switch: normal velocity after = −e × before. Only 0 (plastic) is accepted on the bilateral "
               "guide: with e > 0 the end effector would leave a guide that cannot be left (docs/model.md); restitution belongs "
               "to a unilateral contact model."),
      ST_FIELD("environment", "baumgarte_rate_per_s", environment.baumgarte_rate_per_s, "number", "1/s", "> 0, finite",
               "ω_b: constraint drift decays like exp(−ω_b t)."),
      // reference
      ST_CHOICE("reference", "kind", reference.kind, "–", "See below."),
      ST_FIELD("reference", "waypoints_m", reference.waypoints_m, "point list", "m",
               "≥ 2 points, consecutive ones distinct (≥ 1e-9 m); [x, y] for a planar robot, [x, y, z] otherwise. 2-link "
               "planar arm: every waypoint within reach [\\|l1−l2\\|, l1+l2], and every leg (sampled at 201 points) "
               "reachable with \\|sin(q1−q2)\\| ≥ 1e-3. Any other robot: every sample reached by the numerical IK "
               "(residual ≤ 1e-12 of the reach), within the joint limits, smallest singular value of the scaled "
               "Jacobian ≥ 1e-3.",
               "Straight legs between waypoints. If the last equals the first, the path repeats. Otherwise the reference "
               "stops at the last waypoint."),
      ST_FIELD("reference", "speed_m_per_s", reference.speed_m_per_s, "number", "m/s", "> 0, finite",
               "Cruise speed on every leg."),
      ST_FIELD("reference", "max_accel_m_per_s2", reference.max_accel_m_per_s2, "number", "m/s²",
               "> 0, finite (checked for both kinds)", "`smoothed` only: acceleration bound."),
      ST_CHOICE("reference", "elbow", reference.elbow, "–",
                "IK branch. `positive` means q2 − q1 > 0, which gives q(0) ≈ (−0.6590, 1.1490) rad at (0.3, 1.2)."),
      ST_FIELD("reference", "time_offset_s", reference.time_offset_s, "number", "s", "≥ 0",
               "The reference runs this far ahead of the simulation clock: qd(t) is the path at t + offset. An offset in "
               "[0, 1/control_rate) moves the vertices off the sample grid; the evaluator's phase averaging uses it "
               "(docs/evaluation.md)."),
      Field{{"reference", "q_seed_rad", "list", "rad", "`[]` = zeros",
             "numerical IK only (not the 2-link planar arm); n entries, finite; within the joint limits",
             "The configuration the inverse kinematics starts the path from: it picks the IK branch (elbow up or down, "
             "wrist flip). The path is then followed by continuation (docs/robots.md)."},
            [](const Reader& rd, const YAML::Node& n, const std::string& f, Scenario& sc, ParseState&) {
              sc.reference.q_seed_rad = rd.numbers(n, f);
            },
            nullptr, [](const Scenario& sc) { return sc.reference.q_seed_rad.empty() ? omitted() : emit(sc.reference.q_seed_rad); }},
      Field{{"reference", "orientation_rpy_rad", "[roll, pitch, yaw]", "rad", "`[]` = the orientation at `q_seed_rad`",
             "only for a URDF robot with n ≥ 6 on a 3-D path",
             "The tool orientation held along the whole path (URDF convention R = Rz(yaw) Ry(pitch) Rx(roll), in "
             "`base_link`'s frame)."},
            [](const Reader& rd, const YAML::Node& n, const std::string& f, Scenario& sc, ParseState&) {
              sc.reference.orientation_rpy_rad = rd.numbers(n, f);
            },
            nullptr,
            [](const Scenario& sc) {
              return sc.reference.orientation_rpy_rad.empty() ? omitted() : emit(sc.reference.orientation_rpy_rad);
            }},
      Field{{"reference", "posture_joints", "list of integers", "–", "`[]` = automatic",
             "numerical IK only; one distinct 0-based joint index per joint beyond the task's rows",
             "Redundant arms (more joints than the path's rows: 2 or 3 for the tool point, + 3 for the orientation when "
             "n ≥ 6): these joints are held at their `q_seed_rad` value, which makes the reference unique and periodic. "
             "Automatic: the joints that keep the Jacobian best conditioned at the seed."},
            [](const Reader& rd, const YAML::Node& n, const std::string& f, Scenario& sc, ParseState&) {
              rd.read(n, f, sc.reference.posture_joints);
            },
            nullptr,
            [](const Scenario& sc) { return sc.reference.posture_joints.empty() ? omitted() : emit(sc.reference.posture_joints); }},
      // controller
      ST_CHOICE("controller", "type", controller.type, "–",
                "`none`: τ = 0 (passive plant). `sliding_mode`: T1, which uses `mb` as the known bound B. `adaptive`: T2, "
                "B̂ adapts on \\|s\\|. `robust_adaptive`: T3, B̂ adapts on \\|s_ε\\| (the paper's choice)."),
      ST_GAIN(kGainFields[0], controller.gamma, "γ."),
      ST_GAIN(kGainFields[1], controller.epsilon, "ε: boundary-layer width, s_ε = s − ε sat(s/ε). Used by T3 only."),
      ST_GAIN(kGainFields[2], controller.kd,
              "Damping gain on s. Theorems 1–3 need kd ≥ 0; a negative kd is accepted so that `verifier` can show what "
              "breaks (its assumption check flags it)."),
      ST_GAIN(kGainFields[3], controller.eta,
              "η: adaptation gain, B̂_{k+1} = min(MB, B̂_k + T_s η \\|s_ε\\|). Used by T2 and T3."),
      ST_PER_JOINT("controller", std::string(kMbField.name), controller.mb, 0.2, std::string(kMbField.unit), "0.2 per joint",
                   "n entries, each in " + gain_range_md(kMbField), "MB_i: projection bound of B̂_i. For T1 it is the fixed known bound B."),
      ST_PER_JOINT("controller", "bhat0", controller.bhat0, 0.0, "N m", "0 per joint", "n entries, 0 ≤ bhat0_i ≤ mb_i",
                   "B̂_i(0) for T2 and T3. T1 starts at `mb`, and `none` uses 0."),
      ST_FIELD("controller", "torque_limit_nm", controller.torque_limit_nm, "number", "N m", "[0, 1e9]",
               "Clips \\|τ_i\\| to this value. 0 = no limit."),
      ST_FIELD("controller", "model_mass_scale", controller.model_mass_scale, "number", "–", "> 0",
               "Scales the masses of the controller's own model (mismatch studies)."),
      ST_FIELD("controller", "model_length_scale", controller.model_length_scale, "number", "–", "> 0",
               "Scales the link lengths of the controller's model."),
      ST_CHOICE("controller", "model_coriolis", controller.model_coriolis, "–", "The controller model's C."),
      // sensors
      ST_FIELD("sensors", "encoder_bits", sensors.encoder_bits, "integer", "bit", "[0, 52]",
               "Quantisation to 2^bits counts per revolution (resolution 2π/2^bits rad). 0 = ideal position."),
      ST_CHOICE("sensors", "velocity", sensors.velocity, "–",
                "`ideal`: the true dq. `difference`: backward difference of the measured positions, (q_k − q_{k−1})/T_s. "
                "The first sample gives 0."),
      ST_FIELD("sensors", "velocity_filter_hz", sensors.velocity_filter_hz, "number", "Hz", "≥ 0",
               "`difference` only: a first-order low-pass on the differenced velocity, α = exp(−2π f T_s), started at the "
               "first sample. 0 = no filter."),
      ST_FIELD("sensors", "noise_std_rad", sensors.noise_std_rad, "number", "rad", "≥ 0",
               "Standard deviation of Gaussian noise added to the position before quantisation."),
      ST_FIELD("sensors", "seed", sensors.seed, "integer", "–", "[0, 2^64 − 1]", "Seed of the noise generator."),
      // initial
      Field{{"initial", "q_rad", "list or `null`", "rad", "`null` = qd(0)",
             "n entries; the end effector within 1e-6 m of the constraint of `sigma`", "Initial absolute joint angles."},
            [](const Reader& rd, const YAML::Node& n, const std::string& f, Scenario& sc, ParseState&) {
              if (n.IsNull()) sc.initial_q_rad.reset();
              else sc.initial_q_rad = rd.numbers(n, f);
            },
            nullptr, [](const Scenario& sc) { return emit(sc.initial_q_rad); }},
      ST_PER_JOINT("initial", "dq_rad_per_s", initial_dq_rad_per_s, 0.0, "rad/s", "0 per joint",
                   "n entries; end-effector velocity tangent to the constraint (normal part ≤ 1e-6 m/s + 1e-9 of the speed)",
                   "Initial joint velocities."),
      ST_FIELD("initial", "sigma", initial_sigma, "integer", "–", "[1, number of segments]",
               "Initial segment. The corner mode (σ = k.5) cannot be chosen as the initial mode."),
      // simulation
      ST_CHOICE("simulation", "integrator", simulation.integrator.kind, "–",
                "`accurate`: ARKODE ERKStep, adaptive, order 8 (Fehlberg 13-7-8) with `rtol`/`atol`. `fast`: a native "
                "explicit RK of order `fast_order` (ARKODE's table) with a fixed step `fast_step_s`. Both find switches by "
                "root finding."),
      ST_FIELD("simulation", "control_rate_hz", simulation.control_rate_hz, "number", "Hz", "> 0",
               "Controller sample rate (zero-order hold). T_s = 1/rate."),
      ST_FIELD("simulation", "duration_s", simulation.duration_s, "number", "s", "> 0, and duration × rate in [1, 4e6] (a trace costs about 2.2 kB per sample)",
               "Simulated time: K = round(duration × rate) samples, trace rows 0..K. The default is two cycles of the "
               "`paper` reference."),
      ST_FIELD("simulation", "rtol", simulation.integrator.rtol, "number", "–", "[1e-14, 1)",
               "`accurate` only: relative tolerance."),
      ST_FIELD("simulation", "atol", simulation.integrator.atol, "number", "–", "> 0",
               "`accurate` only: absolute tolerance (a scalar)."),
      Field{{"simulation", "fast_step_s", "number or `null`", "s", "`null` = 1/`control_rate_hz`", "> 0",
             "`fast` only: fixed step, shortened to land on sample instants and events."},
            [](const Reader& rd, const YAML::Node& n, const std::string& f, Scenario& sc, ParseState& st) {
              if (n.IsNull()) return;
              sc.simulation.integrator.fast_step_s = rd.number(n, f);
              st.fast_step_given = true;
            },
            nullptr, [](const Scenario& sc) { return emit(sc.simulation.integrator.fast_step_s); }},
      ST_FIELD("simulation", "fast_order", simulation.integrator.fast_order, "integer", "–", "[2, 8]",
               "`fast` only: ERK order (ARKODE's default table of the order, 3 = Bogacki–Shampine)."),
      ST_FIELD("simulation", "max_events_per_instant", simulation.max_events_per_instant, "integer", "–", "≥ 2",
               "More switches than this within 1e-9 s stops the run with status `event_storm`."),
      // metrics
      ST_FIELD("metrics", "settle_window_s", metrics.settle_window_s, "number", "s", "≥ 0",
               "Samples within this time after the start and after every reference vertex are left out of the "
               "\"settled\" metrics (the windows come from the reference, so they are the same for every gain set; "
               "chattering is measured on the settled samples, the windows are reported apart as `*_events`)."),
      ST_FIELD("metrics", "hf_cutoff_hz", metrics.hf_cutoff_hz, "number", "Hz", "> 0",
               "τ power above this frequency counts as high-frequency chattering."),
  };
  return t;
}
#undef ST_GAIN
#undef ST_FIELD
#undef ST_CHOICE
#undef ST_PER_JOINT

/// Section names in file order.
std::vector<std::string> section_names() {
  std::vector<std::string> s;
  for (const auto& f : fields())
    if (std::find(s.begin(), s.end(), f.doc.section) == s.end()) s.push_back(f.doc.section);
  return s;
}
std::vector<std::string> keys_of(const std::string& section) {
  std::vector<std::string> k;
  for (const auto& f : fields())
    if (f.doc.section == section) k.push_back(f.doc.key);
  return k;
}

void check_unknown(const YAML::Node& root, const Reader& rd) {
  const std::vector<std::string> sections = section_names();
  for (const auto& kv : root) {
    if (!kv.first.IsScalar()) throw InputError(rd.label("") + ": a section name must be a plain string, not " + scalar_text(kv.first));
    const std::string sec = kv.first.Scalar();
    if (std::find(sections.begin(), sections.end(), sec) == sections.end())
      throw InputError(rd.label(sec) + ": " + sec + ": unknown section" + did_you_mean(sec, sections, ""));
    if (sec == "name") continue;
    if (!kv.second.IsMap()) {
      if (kv.second.IsNull()) continue;
      rd.fail(sec, kv.second, "expected a map of fields");
    }
    const std::vector<std::string> keys = keys_of(sec);
    for (const auto& f : kv.second) {
      if (!f.first.IsScalar())
        throw InputError(rd.label(sec) + ": " + sec + ": a field name must be a plain string, not " + scalar_text(f.first));
      const std::string key = f.first.Scalar();
      if (std::find(keys.begin(), keys.end(), key) == keys.end()) {
        const std::string full = sec + "." + key;
        throw InputError(rd.label(full) + ": " + full + ": unknown field" + did_you_mean(key, keys, sec + "."));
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
  check_yaml_keys(root, source);
  check_unknown(root, rd);

  Scenario sc;
  sc.source = source;
  sc.overridden_fields = overridden;
  ParseState st;
  for (const Field& fd : fields()) {
    const std::string full = fd.doc.key.empty() ? fd.doc.section : fd.doc.section + "." + fd.doc.key;
    // (yaml-cpp: Node::operator= assigns content, so the node is built in one expression.)
    const YAML::Node n = [&] {
      const YAML::Node& croot = root;
      const YAML::Node s = croot[fd.doc.section];
      if (fd.doc.key.empty() || !s || !s.IsMap()) return fd.doc.key.empty() ? s : YAML::Node(YAML::NodeType::Undefined);
      return YAML::Node(s[fd.doc.key]);
    }();
    st.reader = &rd;
    if (n.IsDefined()) fd.read(rd, n, full, sc, st);
    else if (fd.absent) fd.absent(sc, st);
  }
  const std::size_t joints = st.joints;
  auto get = [&](const char* sec, const char* key) -> std::optional<YAML::Node> {
    const YAML::Node& croot = root;
    const YAML::Node s = croot[sec];
    if (!s || !s.IsMap()) return std::nullopt;
    const YAML::Node v = s[key];
    if (!v) return std::nullopt;
    return v;
  };

  // Validate every value-level rule now, so a bad file fails before anything runs.
  std::string why;
  try {
    if (!sc.urdf.chain && !sc.robot.IsValid(&why)) throw InputError(why);
    if (!sc.environment.IsValid(&why)) throw InputError(why);
    if (!sc.reference.IsValid(&why)) throw InputError(why);
    if (!sc.controller.IsValid(static_cast<int>(joints), &why)) throw InputError(why);
    if (!sc.sensors.IsValid(&why)) throw InputError(why);
    if (!sc.simulation.IsValid(&why)) throw InputError(why);
    if (!sc.metrics.IsValid(&why)) throw InputError(why);
  } catch (const InputError& e) {
    rethrow_with_source(e, rd);
  }
  if (!st.fast_step_given) sc.simulation.integrator.fast_step_s = 1.0 / sc.simulation.control_rate_hz;
  const int segs = sc.face_count();
  if (sc.initial_sigma < 1 || sc.initial_sigma > segs)
    rd.fail("initial.sigma", YAML::Node(sc.initial_sigma), "must be a segment index in [1, " + std::to_string(segs) + "]");
  if (sc.initial_q_rad && sc.initial_q_rad->size() != joints)
    rd.fail("initial.q_rad", *get("initial", "q_rad"), "needs " + std::to_string(joints) + " entries");
  if (sc.initial_dq_rad_per_s.size() != joints)
    rd.fail("initial.dq_rad_per_s", get("initial", "dq_rad_per_s").value_or(YAML::Node()), "needs " + std::to_string(joints) + " entries");
  return sc;
}

Scenario load_scenario_file(const std::string& path, const std::vector<std::string>& overrides) {
  return parse_scenario(read_input_file(path, "scenario file"), path, overrides);
}

Scenario load_scenario(const std::string& path, const std::vector<OverrideGroup>& groups) {
  if (path.empty()) return parse_scenario(embedded_paper_scenario_yaml(), "<embedded paper.yaml>", groups);
  return parse_scenario(read_input_file(path, "scenario file"), path, groups);
}

Scenario load_default_scenario(const std::vector<std::string>& overrides) {
  return parse_scenario(embedded_paper_scenario_yaml(), "<embedded paper.yaml>", overrides);
}

namespace {
/// |phi| of a point on a face n.p = d (n normalised here) [m].
double face_distance(const FacePlane& f, const TaskVec& p) {
  const double nn = f.normal.norm();
  return std::abs(f.normal.dot(Eigen::Vector3d(p[0], p[1], p[2])) - f.offset_m) / nn;
}
}  // namespace

FaceChain face_chain(const Scenario& sc, const RobotModel& robot) {
  const int d = robot.task_dim();
  if (sc.faces.empty()) {
    if (d != 2)
      throw InputError("environment.faces: required: this robot's tool moves in 3-D (environment.vertices_m is the planar guide)");
    return FaceChain(sc.environment);
  }
  if (d != 3)
    throw InputError("environment.faces: 3-D faces need a robot whose tool moves in 3-D; this one's moves in the x-y plane "
                     "(use environment.vertices_m)");
  // Each face's valid side from the reference: a leg with both ends on the
  // face; every leg must lie on a face.
  const auto& w = sc.reference.waypoints_m;
  constexpr double kOnFace = 1e-9;
  std::vector<std::optional<Eigen::Vector3d>> inside(sc.faces.size());
  for (std::size_t j = 0; j + 1 < w.size(); ++j) {
    if (w[j].size() != 3 || w[j + 1].size() != 3) break;  // Reference reports the dimension
    bool on_some = false;
    for (std::size_t k = 0; k < sc.faces.size(); ++k) {
      if (face_distance(sc.faces[k], w[j]) > kOnFace || face_distance(sc.faces[k], w[j + 1]) > kOnFace) continue;
      on_some = true;
      if (!inside[k]) inside[k] = Eigen::Vector3d(0.5 * (w[j] + w[j + 1]));
    }
    if (!on_some) {
      double best = std::numeric_limits<double>::infinity();
      for (const FacePlane& f : sc.faces) best = std::min(best, std::max(face_distance(f, w[j]), face_distance(f, w[j + 1])));
      throw InputError("reference.waypoints_m: leg " + std::to_string(j) + " leaves every face of environment.faces (its ends are " +
                       number_text(best) + " m off the nearest face; both ends must be within 1e-9 m of one face)");
    }
  }
  std::vector<Eigen::Vector3d> pts;
  for (std::size_t k = 0; k < inside.size(); ++k) {
    if (!inside[k])
      throw InputError("environment.faces[" + std::to_string(k) + "]: the tool never touches this face (no leg of "
                       "reference.waypoints_m lies on it)");
    pts.push_back(*inside[k]);
  }
  return FaceChain::from_planes(sc.faces, pts, sc.environment.restitution, sc.environment.baumgarte_rate_per_s);
}

SystemModel build_system(const Scenario& sc) {
  try {
    const RobotModel robot = robot_model(sc);
    Guide guide = face_chain(sc, robot);
    Reference ref(sc.reference, robot);
    ControlLaw law(sc.controller, robot);
    SensorModel sensors(sc.sensors);
    return SystemModel{robot, guide, ref, law, sensors};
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

RobotModel robot_model(const Scenario& sc) {
  if (sc.urdf.chain) return RobotModel(*sc.urdf.chain);
  return RobotModel(PlanarArm(sc.robot));
}

InitialState initial_state(const Scenario& sc) {
  InitialState is;
  const int n = sc.joints();
  if (sc.initial_q_rad) is.q = Vec(Eigen::Map<const Eigen::VectorXd>(sc.initial_q_rad->data(), n));
  is.dq = Eigen::Map<const Eigen::VectorXd>(sc.initial_dq_rad_per_s.data(), n);
  is.mode = Mode{sc.initial_sigma - 1, false};
  return is;
}

std::string scenario_yaml(const Scenario& sc) {
  YAML::Emitter em;
  em << to_yaml(sc);
  return em.c_str();
}

std::string fnv1a_hex(std::string_view text) {
  Fnv1a h;
  h.add(text);
  return h.hex();
}

std::string scenario_hash(const Scenario& sc) { return fnv1a_hex(YAML::Dump(to_yaml(sc))); }

YAML::Node to_yaml(const Scenario& sc) {
  YAML::Node r;
  for (const Field& fd : fields()) {
    const YAML::Node v = fd.write(sc);
    if (!v.IsDefined()) continue;  // omitted()
    if (fd.doc.key.empty()) r[fd.doc.section] = v;
    else r[fd.doc.section][fd.doc.key] = v;
  }
  return r;
}

const std::vector<ScenarioFieldDoc>& scenario_fields() {
  static const std::vector<ScenarioFieldDoc> d = [] {
    std::vector<ScenarioFieldDoc> v;
    const nlohmann::json defaults = yaml_to_json(to_yaml(parse_scenario("", "<defaults>")));
    for (const Field& fd : fields()) {
      ScenarioFieldDoc doc = fd.doc;
      if (doc.default_value.empty()) {
        const nlohmann::json& j = doc.key.empty() ? defaults.at(doc.section) : defaults.at(doc.section).at(doc.key);
        doc.default_value = j.is_string() ? j.get<std::string>() : j.dump();
        doc.default_value.insert(doc.default_value.begin(), '`');
        doc.default_value.push_back('`');
      }
      v.push_back(std::move(doc));
    }
    return v;
  }();
  return d;
}

std::string scenario_fields_markdown(const std::string& section) {
  std::string md = "| field | type | unit | default | valid range | meaning |\n|---|---|---|---|---|---|\n";
  bool any = false;
  for (const auto& d : scenario_fields()) {
    if (d.section != section) continue;
    any = true;
    md += "| `" + (d.key.empty() ? d.section : d.key) + "` | " + d.type + " | " + d.unit + " | " + d.default_value + " | " +
          d.valid_range + " | " + d.meaning + " |\n";
  }
  if (!any) throw InputError("scenario section " + section + ": unknown");
  return md;
}

std::vector<std::string> scenario_sections() { return section_names(); }

std::string splice_scenario_field_tables(const std::string& doc) {
  std::string out = doc;
  for (const std::string& sec : section_names()) {
    const std::string begin = "<!-- BEGIN scenario_fields " + sec + " ", end = "<!-- END scenario_fields " + sec + " -->";
    const auto b = out.find(begin);
    const auto e = out.find(end);
    if (b == std::string::npos || e == std::string::npos || e < b)
      throw InputError("docs: no marker pair '" + begin + "...-->' / '" + end + "' for section " + sec);
    const auto body = out.find("-->\n", b);
    if (body == std::string::npos || body > e) throw InputError("docs: unterminated marker " + begin);
    out.replace(body + 4, e - (body + 4), scenario_fields_markdown(sec));
  }
  const auto stray = out.find("<!-- BEGIN scenario_fields ");
  for (auto p = stray; p != std::string::npos; p = out.find("<!-- BEGIN scenario_fields ", p + 1)) {
    const std::string name = out.substr(p + 27, out.find(' ', p + 27) - (p + 27));
    const auto secs = section_names();
    if (std::find(secs.begin(), secs.end(), name) == secs.end())
      throw InputError("docs: marker names an unknown section: " + name);
  }
  return out;
}

namespace {
// yaml-cpp resolves an alias to the very node of its anchor: `a: &x [*x]` is a
// list that holds itself, and ten aliases of ten aliases of ... are 10^k nodes
// to walk. Depth and node count are bounded here, before any other traversal.
void check_yaml_keys_at(const YAML::Node& node, const std::string& where, const std::string& path, int depth,
                        std::size_t& nodes) {
  auto here = [&] {  // a path of a cycle is long: cut like a value
    return where + ": " + (path.empty() ? std::string("") : (path.size() > 80 ? path.substr(0, 77) + "..." : path) + ": ");
  };
  if (++nodes > kMaxYamlNodes)
    throw InputError(here() + "more than " + std::to_string(kMaxYamlNodes) +
                     " lists, maps and values (aliases *name count with all they repeat)");
  if (!node.IsSequence() && !node.IsMap()) return;
  if (depth >= kMaxYamlDepth)
    throw InputError(here() + "nested deeper than " + std::to_string(kMaxYamlDepth) +
                     " levels (or an alias *name inside the node it names)");
  if (node.IsSequence()) {
    for (std::size_t i = 0; i < node.size(); ++i)
      check_yaml_keys_at(node[i], where, path + "[" + std::to_string(i) + "]", depth + 1, nodes);
    return;
  }
  std::set<std::string> seen;
  for (const auto& kv : node) {
    if (!kv.first.IsScalar()) {
      check_yaml_keys_at(kv.first, where, path, depth + 1, nodes);  // bounded before it is shown
      throw InputError(here() + "a key must be a plain string, not " + scalar_text(kv.first));
    }
    const std::string key = kv.first.Scalar();
    const std::string full = path.empty() ? key : path + "." + key;
    if (!seen.insert(key).second) throw InputError(where + ": " + full + ": duplicate key (each key may appear once)");
    check_yaml_keys_at(kv.second, where, full, depth + 1, nodes);
  }
}
}  // namespace

void check_yaml_keys(const YAML::Node& node, const std::string& where, const std::string& path) {
  std::size_t nodes = 0;
  check_yaml_keys_at(node, where, path, 0, nodes);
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
