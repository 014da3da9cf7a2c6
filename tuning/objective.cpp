#include "switchtune/tuning/objective.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <functional>
#include <iterator>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <numeric>
#include <sstream>

#include "switchtune/io/csv.hpp"
#include "switchtune/io/number_format.hpp"

namespace switchtune::tuning {

std::string_view to_string(ChatterMetric m) {
  switch (m) {
    case ChatterMetric::tv_tau: return "tv_tau";
    case ChatterMetric::hf_power_share: return "hf_power_share";
  }
  return "?";
}
std::string_view to_string(ObjectiveKind k) { return k == ObjectiveKind::weighted ? "weighted" : "constrained"; }
bool from_string(std::string_view s, ChatterMetric& out, std::string* why) {
  for (ChatterMetric m : {ChatterMetric::tv_tau, ChatterMetric::hf_power_share})
    if (s == to_string(m)) return out = m, true;
  if (why) {
    // A count of sign changes per second moves in steps as the gains move (a
    // scan over epsilon sees a few levels and flat stretches between them):
    // the local and least-squares stages would see no slope, and a grid
    // would rank points by ties. SPEC section 5: metrics the tuner optimises
    // must be continuous in the gains.
    *why = s == "switch_rate" ? "not a tuning objective: the switching rate counts sign changes of s_eps, so it is "
                                "piecewise constant in the gains (SPEC section 5 asks for objectives continuous in "
                                "them; it is still reported with every evaluation); choose one of tv_tau | hf_power_share"
                              : "choose one of tv_tau | hf_power_share";
  }
  return false;
}
bool from_string(std::string_view s, ObjectiveKind& out, std::string* choices) {
  for (ObjectiveKind k : {ObjectiveKind::weighted, ObjectiveKind::constrained})
    if (s == to_string(k)) return out = k, true;
  if (choices) *choices = "weighted | constrained";
  return false;
}

bool ObjectiveSpec::IsValid(std::string* why) const {
  auto bad = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (!(w_track >= 0.0) || !std::isfinite(w_track)) return bad("w_track: " + num(w_track) + ": must be >= 0 and finite");
  if (!(w_chatter >= 0.0) || !std::isfinite(w_chatter))
    return bad("w_chatter: " + num(w_chatter) + ": must be >= 0 and finite");
  if (w_track + w_chatter <= 0.0) return bad("w_track, w_chatter: 0, 0: at least one weight must be > 0");
  if (max_track && (!(*max_track > 0.0) || !std::isfinite(*max_track)))
    return bad("max_track: " + num(*max_track) + ": must be > 0 [rad]");
  if (max_torque && (!(*max_torque > 0.0) || !std::isfinite(*max_torque)))
    return bad("max_torque: " + num(*max_torque) + ": must be > 0 [N m]");
  if (kind == ObjectiveKind::constrained && !max_track)
    return bad("kind: constrained: needs max_track (the tracking bound, mean settled RMS error [rad])");
  return true;
}

double track_sum(const Metrics& m) { return std::accumulate(m.e_rms_settled.begin(), m.e_rms_settled.end(), 0.0); }
double chatter_sum(const Metrics& m, ChatterMetric c) {
  const std::vector<double>& v =
      c == ChatterMetric::tv_tau ? m.tv_tau : m.hf_power_share;
  return std::accumulate(v.begin(), v.end(), 0.0);
}

void score(const ObjectiveSpec& spec, EvalRecord& r) {
  if (!r.ok()) {
    r.track = r.chatter = std::nan("");
    r.objective = 1e6;
    r.feasible = false;
    // The failure's own message stays (a fresh one is prefixed once): scoring
    // again, after a resume or a new normaliser, must not lose it.
    const std::string prefix = "simulation " + r.status;
    if (r.reason.rfind(prefix, 0) != 0) r.reason = r.reason.empty() ? prefix : prefix + ": " + r.reason;
    return;
  }
  r.reason.clear();
  const double ts = track_sum(r.metrics), cs = chatter_sum(r.metrics, spec.chatter);
  r.track = ts / spec.ref_track;
  r.chatter = cs / spec.ref_chatter;
  const double base = spec.kind == ObjectiveKind::weighted ? spec.w_track * r.track + spec.w_chatter * r.chatter : r.chatter;
  double pen = 0.0;
  std::vector<std::string> why;
  const double n = static_cast<double>(std::max<std::size_t>(1, r.metrics.e_rms_settled.size()));
  if (spec.max_track && ts / n > *spec.max_track) {
    pen += spec.penalty * (1.0 + (ts / n - *spec.max_track) / *spec.max_track);
    why.push_back("tracking " + num(ts / n) + " rad > max_track " + num(*spec.max_track));
  }
  if (spec.max_torque) {
    double tm = 0.0;
    for (double t : r.metrics.tau_max) tm = std::max(tm, t);
    if (tm > *spec.max_torque) {
      pen += spec.penalty * (1.0 + (tm - *spec.max_torque) / *spec.max_torque);
      why.push_back("max |tau| " + num(tm) + " N m > max_torque " + num(*spec.max_torque));
    }
  }
  if (spec.require_verified && r.verdict != Verdict::verified) {
    const double checks = r.failed_checks.empty() ? 1.0 : static_cast<double>(r.failed_checks.size());
    pen += spec.penalty * checks;
    why.push_back("not verified (" + (r.verdict ? std::string(to_string(*r.verdict)) : std::string("no verdict")) +
                  (r.failed_checks.empty() ? "" : ": " + joined(r.failed_checks, ";")) + ")");
  }
  r.objective = base + pen;
  r.feasible = why.empty() && std::isfinite(base);
  for (std::size_t i = 0; i < why.size(); ++i) r.reason += (i ? "; " : "") + why[i];
  if (!std::isfinite(base)) r.reason = "non-finite objective", r.objective = 1e6;
}

std::string num(double v) { return number_text(v); }

// ----- the columns of evaluations.csv: one table for writing and reading -----
namespace {

double parse_num(const std::string& s, bool& ok) {
  if (s == "nan") return std::nan("");
  if (s == "inf") return INFINITY;
  if (s == "-inf") return -INFINITY;
  double v = 0.0;
  const auto res = std::from_chars(s.data(), s.data() + s.size(), v);
  ok = ok && res.ec == std::errc() && res.ptr == s.data() + s.size();
  return v;
}

struct Column {
  std::string name;
  std::function<std::string(const EvalRecord&)> get;
  std::function<void(EvalRecord&, const std::string&, bool&)> set;
  std::string expected = "a number";  ///< what `set` accepts, for the message when it refuses
};

// The metric vectors, in the table's (and the columns') order; bit k of the empty mask is the k-th.
constexpr std::size_t kMetricVectors =
    static_cast<std::size_t>(std::count_if(std::begin(kMetricFields), std::end(kMetricFields), [](const MetricField& f) { return f.is_vector(); }));
static_assert(kMetricVectors <= 32, "empty_metric_vectors' mask has 32 bits");

/// v[i], or NaN past the end (a failed run has no metric values).
double value_at(const std::vector<double>& v, std::size_t i) { return i < v.size() ? v[i] : std::nan(""); }

/// A metric's columns: name1..nameN (per joint), name_x, name_y (per axis), or
/// name. Setting a vector's element makes room for the row's values (a
/// missing one reads as NaN).
void metric_columns(std::vector<Column>& c, const MetricField& f, RecordShape shape) {
  const int joints = shape.joints;
  const auto vector_columns = [&](std::size_t size, auto suffix) {
    for (std::size_t i = 0; i < size; ++i)
      c.push_back({std::string(f.name) + suffix(i), [m = f.vec, i](const EvalRecord& r) { return num(value_at(r.metrics.*m, i)); },
                   [m = f.vec, i, size](EvalRecord& r, const std::string& s, bool& ok) {
                     auto& v = r.metrics.*m;
                     if (v.size() < size) v.resize(size, std::nan(""));
                     v[i] = parse_num(s, ok);
                   }});
  };
  switch (f.shape) {
    case MetricShape::per_joint:
      return vector_columns(static_cast<std::size_t>(joints), [](std::size_t i) { return std::to_string(i + 1); });
    case MetricShape::per_axis:
      return vector_columns(static_cast<std::size_t>(shape.axes), [](std::size_t a) { return std::string(a == 0 ? "_x" : a == 1 ? "_y" : "_z"); });
    case MetricShape::real:
      c.push_back({std::string(f.name), [m = f.real](const EvalRecord& r) { return num(r.metrics.*m); },
                   [m = f.real](EvalRecord& r, const std::string& s, bool& ok) { r.metrics.*m = parse_num(s, ok); }});
      return;
    case MetricShape::count:
      c.push_back({std::string(f.name), [m = f.count](const EvalRecord& r) { return std::to_string(r.metrics.*m); },
                   [m = f.count](EvalRecord& r, const std::string& s, bool& ok) {
                     const double v = parse_num(s, ok);  // a count: an integer an int holds (1e300 must not wrap)
                     ok = ok && v >= 0.0 && v <= std::numeric_limits<int>::max() && v == std::floor(v);
                     r.metrics.*m = ok ? static_cast<int>(v) : 0;
                   },
                   "a count (an integer in [0, 2147483647])"});
      return;
  }
}

std::vector<Column> make_columns(RecordShape shape) {
  const int joints = shape.joints;
  std::vector<Column> c;
  auto text = [&](std::string name, std::string EvalRecord::*m) {
    c.push_back({name, [m](const EvalRecord& r) { return csv_quote(r.*m); }, [m](EvalRecord& r, const std::string& s, bool&) { r.*m = s; }});
  };
  // `ref` makes room for the value when it sets (a missing per-joint value reads as NaN); `get` only reads.
  auto real_rw = [&](std::string name, std::function<double(const EvalRecord&)> get, std::function<double&(EvalRecord&)> ref) {
    c.push_back({name, [get](const EvalRecord& r) { return num(get(r)); },
                 [ref](EvalRecord& r, const std::string& s, bool& ok) { ref(r) = parse_num(s, ok); }});
  };
  auto real = [&](std::string name, std::function<double&(EvalRecord&)> ref) {
    real_rw(name, [ref](const EvalRecord& r) { return ref(const_cast<EvalRecord&>(r)); }, ref);  // scalars only: never resizes
  };
  text("stage", &EvalRecord::stage);
  text("sensors", &EvalRecord::sensors);
  for (const GainField& f : kGainFields) {  // the gain table's order: gamma, epsilon, kd, eta, mb1..mbn
    if (!f.per_joint()) {
      real(std::string(f.name), [m = f.member](EvalRecord& r) -> double& { return r.gains.*m; });
      continue;
    }
    for (int i = 0; i < joints; ++i)
      real_rw(
          std::string(f.name) + std::to_string(i + 1), [i](const EvalRecord& r) { return value_at(r.gains.mb, static_cast<std::size_t>(i)); },
          [i](EvalRecord& r) -> double& {
            if (static_cast<int>(r.gains.mb.size()) <= i) r.gains.mb.resize(i + 1, 0.0);
            return r.gains.mb[i];
          });
  }
  text("status", &EvalRecord::status);
  for (const MetricField& f : kMetricFields) metric_columns(c, f, shape);
  real("track", [](EvalRecord& r) -> double& { return r.track; });
  real("chatter", [](EvalRecord& r) -> double& { return r.chatter; });
  real("objective", [](EvalRecord& r) -> double& { return r.objective; });
  c.push_back({"feasible", [](const EvalRecord& r) { return std::string(r.feasible ? "1" : "0"); },
               [](EvalRecord& r, const std::string& s, bool& ok) {
                 ok = ok && (s == "0" || s == "1");
                 r.feasible = s == "1";
               },
               "0 or 1"});
  text("reason", &EvalRecord::reason);
  c.push_back({"verdict", [](const EvalRecord& r) { return r.verdict ? std::string(to_string(*r.verdict)) : std::string(); },
               [](EvalRecord& r, const std::string& s, bool& ok) {
                 r.verdict = parse_verdict(s);
                 ok = ok && (s.empty() || r.verdict);
               },
               "VERIFIED, VIOLATED, INCONCLUSIVE or empty"});
  c.push_back({"failed_checks", [](const EvalRecord& r) { return joined(r.failed_checks, ";"); },
               [](EvalRecord& r, const std::string& s, bool& ok) {
                 r.failed_checks.clear();
                 for (std::size_t b = 0; b < s.size();) {  // "" is none; every piece between ';' must be a name
                   const std::size_t e = std::min(s.find(';', b), s.size());
                   const std::optional<Check> c = parse_check(std::string_view(s).substr(b, e - b));
                   ok = ok && c;
                   if (c) r.failed_checks.push_back(*c);
                   b = e + 1;
                   if (e + 1 == s.size()) ok = false;  // a trailing ';'
                 }
               },
               "the verifier's check names separated by ';'"});
  return c;
}

/// The columns for a shape, made once per shape (the tuner's record store
/// formats and parses a row per evaluation).
const std::vector<Column>& columns(RecordShape shape) {
  static std::mutex m;
  static std::map<RecordShape, std::unique_ptr<const std::vector<Column>>> made;
  const std::lock_guard<std::mutex> lock(m);
  auto& c = made[shape];
  if (!c) c = std::make_unique<const std::vector<Column>>(make_columns(shape));
  return *c;
}

void append_row(std::string& out, const std::vector<Column>& cols, const EvalRecord& r) {
  for (std::size_t k = 0; k < cols.size(); ++k) {
    if (k) out += ',';
    out += cols[k].get(r);
  }
}

/// The record of one row's fields; `where` starts the message ("FILE: line N").
EvalRecord parse_fields(const std::vector<std::string>& f, const std::vector<Column>& cols, int joints, const std::string& where) {
  if (f.size() < cols.size())
    throw InputError(where + ": " + std::to_string(f.size()) + " fields, expected " + std::to_string(cols.size()));
  EvalRecord r;
  r.gains.mb.assign(joints, 0.0);
  for (std::size_t k = 0; k < cols.size(); ++k) {
    bool ok = true;
    cols[k].set(r, f[k], ok);
    if (!ok) throw InputError(where + ", column " + cols[k].name + ": " + f[k] + ": not " + cols[k].expected);
  }
  return r;
}

/// A record read back for --resume holds what the tuner writes: a known
/// status and sensor setting, and gains that keep the gain table's rules
/// (unless the record says they were refused: status "invalid").
void check_record(const EvalRecord& r, const std::string& where) {
  static const std::vector<std::string> statuses = [] {
    std::vector<std::string> s{"invalid"};
    for (SimulationStatus st : {SimulationStatus::ok, SimulationStatus::integrator_failure, SimulationStatus::nan_state,
                                SimulationStatus::singular_configuration, SimulationStatus::event_storm})
      s.emplace_back(to_string(st));
    return s;
  }();
  if (std::find(statuses.begin(), statuses.end(), r.status) == statuses.end())
    throw InputError(where + ", column status: " + r.status + ": not a status the tuner writes");
  if (r.sensors != "ideal" && r.sensors != "encoder") throw InputError(where + ", column sensors: " + r.sensors + ": not ideal or encoder");
  if (r.status == "invalid") return;
  for (const GainField& f : kGainFields) {
    const std::vector<double> values = f.per_joint() ? r.gains.mb : std::vector<double>{r.gains.*f.member};
    for (std::size_t i = 0; i < values.size(); ++i)
      if (const std::string_view rule = violated_rule(f, values[i]); !rule.empty())
        throw InputError(where + ", column " + std::string(f.name) + (f.per_joint() ? std::to_string(i + 1) : "") + ": " + num(values[i]) + ": " +
                         std::string(rule));
  }
}

}  // namespace

std::uint32_t empty_metric_vectors(const Metrics& m) {
  std::uint32_t mask = 0;
  std::size_t k = 0;
  for (const MetricField& f : kMetricFields)
    if (f.is_vector() && (m.*f.vec).empty()) mask |= 1u << k++;
    else if (f.is_vector()) ++k;
  return mask;
}

void clear_metric_vectors(Metrics& m, std::uint32_t mask) {
  std::size_t k = 0;
  for (const MetricField& f : kMetricFields)
    if (f.is_vector() && (mask & (1u << k++))) (m.*f.vec).clear();
}

std::string record_row(const EvalRecord& r, RecordShape shape) {
  std::string out;
  append_row(out, columns(shape), r);
  return out;
}

EvalRecord parse_record_row(const std::string& line, RecordShape shape, const std::string& where) {
  return parse_fields(split_csv_line(line), columns(shape), shape.joints, where);
}

void stream_rows_csv(std::size_t count, RecordShape shape, const std::function<void(std::size_t, std::string&)>& row,
                     const std::function<void(std::string_view)>& put, const std::vector<std::string>& extra_columns,
                     const std::vector<std::vector<std::string>>& extra_values, std::size_t rows_per_piece) {
  const std::vector<Column>& cols = columns(shape);
  rows_per_piece = std::max<std::size_t>(rows_per_piece, 1);
  std::string out;
  out.reserve(std::min(count, rows_per_piece) * 900 + 1000);
  for (std::size_t k = 0; k < cols.size(); ++k) out += (k ? "," : "") + cols[k].name;
  for (const auto& e : extra_columns) out += "," + e;
  out += '\n';
  for (std::size_t r = 0; r < count; ++r) {
    row(r, out);
    if (r < extra_values.size())
      for (const auto& v : extra_values[r]) out += "," + csv_quote(v);
    out += '\n';
    if ((r + 1) % rows_per_piece == 0 && r + 1 < count) {
      put(out);
      out.clear();
    }
  }
  put(out);
}

std::string records_csv(const std::vector<EvalRecord>& records, RecordShape shape, const std::vector<std::string>& extra_columns,
                        const std::vector<std::vector<std::string>>& extra_values) {
  const std::vector<Column>& cols = columns(shape);
  std::string out;
  stream_rows_csv(
      records.size(), shape, [&](std::size_t r, std::string& o) { append_row(o, cols, records[r]); },
      [&out](std::string_view p) { out += p; }, extra_columns, extra_values, std::max<std::size_t>(records.size(), 1));
  return out;
}

std::vector<EvalRecord> parse_records_csv(const std::string& text, const std::string& source, RecordShape shape) {
  const std::vector<Column>& cols = columns(shape);
  std::vector<EvalRecord> out;
  std::stringstream ss(text);
  std::string line;
  if (!std::getline(ss, line)) throw InputError(source + ": empty file (expected the evaluations.csv header)");
  const std::vector<std::string> head = split_csv_line(line);
  if (head.size() < cols.size()) throw InputError(source + ": line 1: header has " + std::to_string(head.size()) + " columns, expected " + std::to_string(cols.size()));
  for (std::size_t k = 0; k < cols.size(); ++k)
    if (head[k] != cols[k].name)
      throw InputError(source + ": line 1: column " + std::to_string(k + 1) + " is '" + head[k] + "', expected '" + cols[k].name + "'");
  for (int ln = 2; std::getline(ss, line); ++ln) {
    if (line.empty()) continue;
    const std::string where = source + ": line " + std::to_string(ln);
    out.push_back(parse_fields(split_csv_line(line), cols, shape.joints, where));
    check_record(out.back(), where);
  }
  return out;
}

}  // namespace switchtune::tuning
