#include "summaries.hpp"

#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

namespace switchtune::reproduce {

namespace {

using json = nlohmann::json;

/// A JSON object of a summary file, with the file's name and the object's key
/// path for the errors.
class Reader {
 public:
  Reader(const json& j, const std::string& file, std::string path = "") : j_(j), file_(file), path_(std::move(path)) {
    if (!j_.is_object()) throw SummaryError(file_ + ": " + (path_.empty() ? std::string("not a JSON object") : "'" + path_ + "' is not an object"));
  }
  Reader object(const std::string& key) const { return Reader(at(key), file_, name(key)); }
  /// A number; null (what the programs write for a value that is not finite) is NaN.
  double number(const std::string& key) const { return number_of(at(key), name(key)); }
  int integer(const std::string& key) const {
    const json& v = at(key);
    if (!v.is_number()) throw mistyped(name(key), "a number");
    return v.get<int>();
  }
  bool flag(const std::string& key) const {
    const json& v = at(key);
    if (!v.is_boolean()) throw mistyped(name(key), "true or false");
    return v.get<bool>();
  }
  std::string text(const std::string& key) const {
    const json& v = at(key);
    if (!v.is_string()) throw mistyped(name(key), "a string");
    return v.get<std::string>();
  }
  std::vector<double> numbers(const std::string& key) const {
    std::vector<double> out;
    for (const json& x : array(key)) out.push_back(number_of(x, name(key) + "[]"));
    return out;
  }
  std::vector<std::string> texts(const std::string& key) const {
    std::vector<std::string> out;
    for (const json& x : array(key)) {
      if (!x.is_string()) throw mistyped(name(key) + "[]", "a string");
      out.push_back(x.get<std::string>());
    }
    return out;
  }
  /// A verdict as the programs write it ("VERIFIED", ...).
  Verdict verdict(const std::string& key) const {
    const std::optional<Verdict> v = parse_verdict(text(key));
    if (!v) throw mistyped(name(key), "VERIFIED, VIOLATED or INCONCLUSIVE");
    return *v;
  }
  /// An array of the verifier's check names.
  std::vector<Check> checks(const std::string& key) const {
    std::vector<Check> out;
    for (const std::string& s : texts(key)) {
      const std::optional<Check> c = parse_check(s);
      if (!c) throw mistyped(name(key) + "[]", "a check name of the verifier ('" + s + "')");
      out.push_back(*c);
    }
    return out;
  }
  /// The objects of the array `key`.
  std::vector<Reader> objects(const std::string& key) const {
    std::vector<Reader> out;
    const json& a = array(key);
    for (std::size_t i = 0; i < a.size(); ++i) out.emplace_back(a[i], file_, name(key) + "[" + std::to_string(i) + "]");
    return out;
  }
  /// The object `key`, or nullopt if it is null (the key must be there).
  std::optional<Reader> nullable_object(const std::string& key) const {
    if (at(key).is_null()) return std::nullopt;
    return object(key);
  }

 private:
  std::string name(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }
  const json& at(const std::string& key) const {
    const auto it = j_.find(key);
    if (it == j_.end()) throw SummaryError(file_ + ": no key '" + name(key) + "'");
    return *it;
  }
  const json& array(const std::string& key) const {
    const json& v = at(key);
    if (!v.is_array()) throw mistyped(name(key), "an array");
    return v;
  }
  double number_of(const json& v, const std::string& what) const {
    if (v.is_null()) return std::numeric_limits<double>::quiet_NaN();
    if (!v.is_number()) throw mistyped(what, "a number");
    return v.get<double>();
  }
  SummaryError mistyped(const std::string& what, const std::string& expected) const {
    return SummaryError(file_ + ": '" + what + "' is not " + expected);
  }
  const json& j_;
  const std::string& file_;
  std::string path_;
};

json parse(const std::string& text, const std::string& file) {
  try {
    return json::parse(text);
  } catch (const json::exception& e) {
    throw SummaryError(file + ": not JSON: " + e.what());
  }
}

TunerPoint tuner_point(const Reader& r) {
  TunerPoint p;
  const Reader g = r.object("gains");
  p.gamma = g.number("gamma");
  p.epsilon = g.number("epsilon");
  p.track = r.number("track");
  p.chatter = r.number("chatter");
  p.e_rms_settled = r.numbers("e_rms_settled");
  p.tv_tau = r.numbers("tv_tau");
  p.tau_max = r.numbers("tau_max");
  p.f_max = r.numbers("f_max");
  p.verdict = r.object("verifier").verdict("verdict");
  return p;
}

std::optional<TunerNeighbour> tuner_neighbour(const Reader& pp, const std::string& key) {
  const std::optional<Reader> r = pp.nullable_object(key);
  if (!r) return std::nullopt;
  const Reader g = r->object("gains");
  return TunerNeighbour{r->number("track"), r->number("chatter"), g.number("gamma"), g.number("epsilon")};
}

TunerSetting tuner_setting(const Reader& st) {
  TunerSetting s;
  s.sensors = st.text("sensors");
  s.scenario_name = st.object("scenario").text("name");
  const Reader pp = st.object("paper_point"), rec = st.object("recommendation");
  s.paper = tuner_point(pp);
  s.recommended = tuner_point(rec);
  s.rule = rec.text("rule");
  s.at_bound = rec.texts("at_bound");
  s.wording = pp.text("wording");
  const Reader knee = pp.object("knee_vs_paper");
  s.knee_d_track = knee.number("d_track");
  s.knee_d_chatter = knee.number("d_chatter");
  s.scaled_distance_to_knee = pp.number("scaled_distance_to_knee");
  s.best_at_its_tracking = tuner_neighbour(pp, "best_at_its_tracking");
  s.best_at_its_chatter = tuner_neighbour(pp, "best_at_its_chatter");
  for (const Reader& mv : pp.objects("moves"))
    s.moves.push_back({mv.text("parameter"), mv.number("factor"), mv.number("value"), mv.number("d_track"), mv.number("d_chatter")});
  return s;
}

// The file at `path` if there is one.
std::optional<std::string> file_text(const std::string& path, const std::string& file) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return std::nullopt;
  std::ifstream in(path, std::ios::binary);
  if (!in) throw SummaryError(file + ": cannot be read");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// `parse` on the file at `path`, if there is one.
template <class T>
std::optional<T> read_with(T (*parse)(const std::string&, const std::string&), const std::string& path, const std::string& file) {
  const std::optional<std::string> text = file_text(path, file);
  if (!text) return std::nullopt;
  return parse(*text, file);
}

}  // namespace

SimulationSummary parse_simulation_summary(const std::string& text, const std::string& file) {
  const json j = parse(text, file);
  const Reader r(j, file);
  SimulationSummary s;
  const Reader c = r.object("scenario").object("controller");
  s.controller_type = c.text("type");
  for (const GainField& f : kGainFields) {
    if (f.per_joint()) s.gains.mb = c.numbers(std::string(f.name));
    else s.gains.*f.member = c.number(std::string(f.name));
  }
  const Reader m = r.object("metrics");
  s.e_rms_settled = m.numbers("e_rms_settled");
  s.e_max = m.numbers("e_max");
  s.tv_tau = m.numbers("tv_tau");
  s.switch_rate = m.numbers("switch_rate");
  s.tau_max = m.numbers("tau_max");
  s.f_max = m.numbers("f_max");
  return s;
}

VerifierSummary parse_verifier_report(const std::string& text, const std::string& file) {
  const json j = parse(text, file);
  const Reader r(j, file);
  VerifierSummary v;
  v.seed = r.object("options").number("seed");
  v.verdict = r.verdict("verdict");
  v.violated_checks = r.checks("violated_checks");
  const Reader mb = r.object("assumptions").object("mb_ge_bound");
  v.mb_ge_bound_holds = mb.flag("holds");
  v.mb = mb.numbers("mb");
  v.bound_max = mb.numbers("bound_max");
  const std::vector<Reader> trajectories = r.objects("trajectories");
  if (!trajectories.empty()) {
    v.nominal_reference_events.emplace();
    for (const Reader& e : trajectories[0].objects("reference_events"))
      v.nominal_reference_events->push_back({e.number("t"), e.integer("from_leg"), e.integer("to_leg"), e.number("v_minus"),
                                             e.number("v_plus"), e.number("dv"), e.number("dqd_jump")});
  }
  return v;
}

TunerSummary parse_tuner_summary(const std::string& text, const std::string& file) {
  const json j = parse(text, file);
  const Reader r(j, file);
  TunerSummary t;
  t.seed = r.object("resume_key").number("seed");
  for (const Reader& st : r.objects("settings")) t.settings.push_back(tuner_setting(st));
  return t;
}

std::optional<SimulationSummary> read_simulation_summary(const std::string& path, const std::string& file) {
  return read_with(parse_simulation_summary, path, file);
}

std::optional<VerifierSummary> read_verifier_report(const std::string& path, const std::string& file) {
  return read_with(parse_verifier_report, path, file);
}

std::optional<TunerSummary> read_tuner_summary(const std::string& path, const std::string& file) {
  return read_with(parse_tuner_summary, path, file);
}

}  // namespace switchtune::reproduce
