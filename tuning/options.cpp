#include "switchtune/tuning/options.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string_view>
#include <utility>

#include "switchtune/io/evaluator_factory.hpp"
#include "switchtune/io/strings.hpp"
#include "switchtune/tuning/objective.hpp"

namespace switchtune::tuning {

namespace {

double parse_double(const std::string& opt, const std::string& text) {
  try {
    std::size_t pos = 0;
    const double v = std::stod(text, &pos);
    if (pos != text.size()) throw std::invalid_argument(text);
    return v;
  } catch (const std::exception&) {
    throw InputError(opt + ": " + text + ": expected a number");
  }
}

/// The field names that open the library's messages, and the tuner's words for them.
constexpr std::pair<std::string_view, std::string_view> kFlagOfField[] = {
    {"global_algorithm: ", "--algorithm: "},
    {"local_algorithm: ", "--local-algorithm: "},
    {"max_evals: ", "--max-evals: "},
    {"time_limit_s: ", "--time-limit: "},
    {"phases: ", "--phases: "},
    {"grid_n: ", "--grid: "},
    {"sweep_n: ", "--sweep: "},
    {"threads: ", "--threads: "},
    {"max_track: ", "--max-track: "},
    {"max_torque: ", "--max-torque: "},
    {"w_track, w_chatter: 0, 0: ", "--weights: track=0,chatter=0: "},
    {"w_track: ", "--weights: track="},
    {"w_chatter: ", "--weights: chatter="},
    {"kind: constrained: needs max_track ", "--objective: constrained: needs --max-track "},
    {"moea_algorithm: ", "--moea: "},
    {"moea_population: ", "--moea-population: "},
};

/// Errors of the parameter space name the option they came from.
template <class F>
void from(const std::string& opt, F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    throw InputError(opt + ": " + e.what());
  }
}

/// The budget, grid and sweep sizes: as given, else the defaults of
/// --paper-study and --quick.
struct Budget {
  long max_evals;
  int grid_n, sweep_n;
};

Budget budget_of(const TunerRequest& req) {
  Budget b{req.max_evals, req.grid_n, req.sweep_n};
  if (req.paper_study) {
    // 650 evaluations per sensor setting in all (docs/tuning.md, "Budget of the paper study"): the reference,
    // a 10 x 10 grid (the trade-off maps; the multi-objective stage starts from it), 2 x 3 sweeps of 15 points,
    // a 420-evaluation search, the 4 paper moves and up to 8 rounds of 4 sensitivity probes (1 + 100 + 90 + 420 + 4 + 32 = 647).
    if (!req.given_max_evals) b.max_evals = 420;
    if (!req.given_grid) b.grid_n = 10;
  }
  if (req.quick) {
    if (!req.given_max_evals) b.max_evals = 60;
    if (!req.given_grid) b.grid_n = 6;
    if (!req.given_sweep) b.sweep_n = 5;
  }
  return b;
}

/// The scenarios: the paper's two (--paper-study) or the one given, each with
/// its --set overrides and, under --robust, its robust set.
std::vector<TuningSetting> load_settings(const TunerRequest& req) {
  std::vector<TuningSetting> settings;
  if (req.paper_study) {
    if (!req.scenario_path.empty()) throw InputError("--paper-study: takes no scenario (it uses paper.yaml and paper-encoder.yaml)");
    for (const char* name : {"paper", "paper-encoder"}) {
      TuningSetting s;
      s.scenario = parse_scenario(embedded_scenario_yaml(name), std::string("<embedded ") + name + ".yaml>",
                                  std::vector<OverrideGroup>{{req.sets, "--set"}});
      s.label = sensors_label(s.scenario);
      settings.push_back(std::move(s));
    }
  } else {
    TuningSetting s;
    s.scenario = load_scenario(req.scenario_path, {{req.sets, "--set"}});
    s.label = sensors_label(s.scenario);
    settings.push_back(std::move(s));
  }
  if (!req.robust.empty()) {
    if (req.paper_study) throw InputError("--robust: not with --paper-study (the paper tuned on the nominal scenario)");
    for (TuningSetting& s : settings) {
      try {
        s.robust = load_robust_set(req.robust, s.scenario);
      } catch (const InputError& e) {
        throw InputError(std::string("--robust: ") + e.what());
      }
    }
  }
  return settings;
}

/// --bounds name=lower:upper, one after the other.
void apply_bounds(const TunerRequest& req, ParameterSpace& space) {
  for (const auto& b : req.bounds) {
    const auto eq = b.find('='), colon = b.find(':');
    if (eq == std::string::npos || colon == std::string::npos || colon < eq)
      throw InputError("--bounds: " + b + ": expected name=lower:upper, e.g. gamma=1:100");
    from("--bounds", [&] { (void)space.spec(b.substr(0, eq)); });
    const double lo = parse_double("--bounds " + b.substr(0, eq), b.substr(eq + 1, colon - eq - 1)),
                 hi = parse_double("--bounds " + b.substr(0, eq), b.substr(colon + 1));
    if (!std::isfinite(lo) || !std::isfinite(hi)) throw InputError("--bounds: " + b + ": the bounds must be finite numbers");
    // Within the gain's documented range (the table's rule): a space no gain
    // of which can be simulated is bad input, not a search of invalid points.
    if (const auto gp = gain_parameter(b.substr(0, eq), space.joints()))
      for (const double v : {lo, hi})
        if (const std::string_view rule = violated_rule(*gp->field, v); !rule.empty())
          throw InputError("--bounds: " + b + ": " + num(v) + ": " + std::string(rule) + " (the gain's range)");
    if (!(lo < hi))
      throw InputError("--bounds: " + b + ": " + (lo == hi ? "empty range (to fix a parameter use --fix " + b.substr(0, eq) + "=VALUE)"
                                                             : std::string("inverted range: lower > upper")));
    from("--bounds", [&] { space.set_bounds(b.substr(0, eq), lo, hi); });
  }
}

/// --fix name=value, each inside the (possibly widened) bounds.
void apply_fixes(const TunerRequest& req, ParameterSpace& space) {
  for (const auto& f : req.fixes) {
    const auto eq = f.find('=');
    if (eq == std::string::npos) throw InputError("--fix: " + f + ": expected name=value, e.g. kd=30");
    const ParameterSpec* psp = nullptr;
    from("--fix", [&] { psp = &space.spec(f.substr(0, eq)); });
    const ParameterSpec& ps = *psp;
    const double v = parse_double("--fix " + f.substr(0, eq), f.substr(eq + 1));
    if (!(v >= ps.lower && v <= ps.upper))
      throw InputError("--fix: " + f + ": outside the bounds [" + num(ps.lower) + ", " + num(ps.upper) + "] of " + ps.name +
                       " (widen them with --bounds " + ps.name + "=LOWER:UPPER)");
    space.fix(f.substr(0, eq), v);
  }
}

/// The parameter space: --tune (the rest fixed at the scenario's gains `ref`), --bounds, --fix.
ParameterSpace space_of(const TunerRequest& req, const Gains& ref) {
  std::vector<std::string> tune = split_list(req.paper_study && !req.given_tune ? std::string("gamma,epsilon") : req.tune_list, ',');
  if (req.given_tune && tune.empty())
    throw InputError("--tune: '" + req.tune_list + "': names no parameter; name some of gamma, epsilon, kd, eta, mb (or mb1, mb2, ...), "
                     "or leave --tune out for the default");
  bool per_joint = false;
  for (const auto& t : tune)
    if (t.rfind("mb", 0) == 0 && t != "mb") per_joint = true;
  ParameterSpace space = ParameterSpace::standard(ref, per_joint);
  for (const auto& t : tune) from("--tune", [&] { (void)space.spec(t); });  // unknown names: did-you-mean
  for (const ParameterSpec& p : std::vector<ParameterSpec>(space.all()))
    if (std::find(tune.begin(), tune.end(), p.name) == tune.end()) space.fix(p.name, p.value);
  apply_bounds(req, space);
  apply_fixes(req, space);
  std::string why;
  if (!space.IsValid(&why)) throw InputError("--bounds/--fix: " + why);
  return space;
}

/// The objective: --objective, --chatter-metric, --weights, the bounds and --require.
ObjectiveSpec objective_of(const TunerRequest& req) {
  ObjectiveSpec spec;
  std::string choices, why;
  if (!from_string(req.objective, spec.kind, &choices)) throw InputError("--objective: " + req.objective + ": choose one of " + choices);
  if (!from_string(req.chatter_metric, spec.chatter, &why)) throw InputError("--chatter-metric: " + req.chatter_metric + ": " + why);
  if (!req.weights.empty()) {
    if (split_list(req.weights, ',').empty())
      throw InputError("--weights: '" + req.weights + "': names no weight; expected track=W,chatter=W");
    for (const auto& w : split_list(req.weights, ',')) {
      const auto eq = w.find('=');
      const std::string k = eq == std::string::npos ? w : w.substr(0, eq);
      if (eq == std::string::npos || (k != "track" && k != "chatter"))
        throw InputError("--weights: " + w + ": expected track=W or chatter=W");
      (k == "track" ? spec.w_track : spec.w_chatter) = parse_double("--weights " + k, w.substr(eq + 1));
    }
  }
  if (req.given_max_track) spec.max_track = req.max_track;
  if (req.given_max_torque) spec.max_torque = req.max_torque;
  spec.require_verified = req.require == "verified";
  return spec;
}

/// What must match for --resume: the scenarios, the parameter space, the objective and the search options.
nlohmann::json resume_key_of(const TunerRequest& req, const ParameterSpace& space, const std::vector<TuningSetting>& settings) {
  nlohmann::json space_j = nlohmann::json::array();
  for (const ParameterSpec& p : space.all())
    space_j.push_back({{"name", p.name}, {"lower", p.lower}, {"upper", p.upper}, {"log", p.log_scale}, {"fixed", p.fixed}, {"value", p.value}});
  nlohmann::json scen = nlohmann::json::array();
  for (const TuningSetting& s : settings) scen.push_back({{"name", s.scenario.name}, {"hash", scenario_hash(s.scenario)}});
  return {{"scenarios", scen}, {"parameters", space_j}, {"objective", req.objective}, {"chatter_metric", req.chatter_metric},
          {"seed", req.seed}, {"algorithm", req.algorithm}, {"local_algorithm", req.local_alg}, {"moea", req.moea},
          {"moea_population", req.moea_population}, {"phases", req.phases},
          {"require", req.require},
          {"robust", req.robust.empty() ? nlohmann::json(nullptr) : nlohmann::json(fnv1a_hex(settings[0].robust->text))}};
}

/// --resume DIR: the records of DIR/evaluations.csv, if DIR/summary.json's resume key is `key`.
std::vector<EvalRecord> resumed_records(const std::string& dir, const nlohmann::json& key, int joints) {
  // Untrusted files: regular files of bounded size, no symbolic links (a
  // results folder the tuner wrote has none), opened without blocking.
  std::error_code ec;
  if (!std::filesystem::exists(dir + "/summary.json", ec) && !std::filesystem::is_symlink(dir + "/summary.json", ec))
    throw InputError("--resume: " + dir + ": no summary.json and evaluations.csv of a tuner run there");
  std::string summary_text, records_text;
  try {
    summary_text = read_input_file(dir + "/summary.json", "tuner summary", {kMaxInputFileBytes, false});
    records_text = read_input_file(dir + "/evaluations.csv", "tuner record file", {kMaxResumeRecordBytes, false});
  } catch (const InputError& e) {
    throw InputError(std::string("--resume: ") + e.what());
  }
  nlohmann::json old, digest;
  try {
    const nlohmann::json summary = nlohmann::json::parse(summary_text);
    old = summary.at("resume_key");
    digest = summary.at("evaluations_fnv1a");
  } catch (const std::exception& e) {
    throw InputError("--resume: " + dir + "/summary.json: not a tuner summary of this version (" + e.what() + ")");
  }
  for (auto it = key.begin(); it != key.end(); ++it)
    if (!old.contains(it.key()) || old[it.key()] != it.value())
      throw InputError("--resume: " + dir + ": differs in " + it.key() + ": was " +
                       (old.contains(it.key()) ? old[it.key()].dump() : "absent") + ", now " + it.value().dump());
  // The record file must be the one this summary was written with: a foreign
  // or edited evaluations.csv would change every output of the resumed run.
  if (!digest.is_string() || digest.get<std::string>() != fnv1a_hex(records_text))
    throw InputError("--resume: " + dir + "/evaluations.csv: changed since the tuner wrote it (FNV-1a " + fnv1a_hex(records_text) +
                     ", summary.json's evaluations_fnv1a " + digest.dump() + "); resume only from a results folder as the tuner left it");
  std::vector<EvalRecord> records = parse_records_csv(records_text, dir + "/evaluations.csv", joints);
  return records;
}

}  // namespace

std::string with_flag(const std::string& message) {
  for (const auto& [field, flag] : kFlagOfField)
    if (message.starts_with(field)) return std::string(flag) + message.substr(field.size());
  return message;
}

std::string sensors_label(const Scenario& sc) {
  return sc.sensors.encoder_bits == 0 && sc.sensors.velocity == VelocityEstimate::ideal && sc.sensors.noise_std_rad == 0.0
             ? "ideal"
             : "encoder";
}

TunerSetup prepare_tuning(const TunerRequest& req, const std::atomic<bool>* stop) {
  if (!req.require.empty() && req.require != "verified") throw InputError("--require: " + req.require + ": the only requirement is 'verified'");
  const Budget budget = budget_of(req);
  TunerSetup setup;
  setup.settings = load_settings(req);
  const Scenario& sc0 = setup.settings[0].scenario;
  const Gains ref = Gains::of(sc0.controller);
  TunerOptions& base = setup.base;
  base.space = space_of(req, ref);
  base.objective = objective_of(req);
  base.user_weights = !req.weights.empty() || base.objective.max_track.has_value();
  base.global_algorithm = req.algorithm;
  base.local_algorithm = req.local_alg;
  base.moea_algorithm = req.moea;
  base.moea_population = req.moea_population;
  base.max_evals = budget.max_evals;
  base.time_limit_s = req.time_limit;
  base.seed = req.seed;
  base.threads = req.threads;
  base.phases = req.phases;
  base.grid_n = budget.grid_n;
  base.sweep_n = budget.sweep_n;
  base.reference_gains = ref;
  base.stop = stop;
  std::string why;
  if (!base.IsValid(&why)) throw InputError(with_flag(why));
  // Output folder and the resume key (what must match for --resume).
  setup.out_dir = req.out_dir;
  if (setup.out_dir.empty())
    setup.out_dir = req.resume_dir.empty() ? "results/" + (req.paper_study ? std::string("paper-study") : sc0.name) + "/tuning" : req.resume_dir;
  const nlohmann::json resume_key = resume_key_of(req, base.space, setup.settings);
  if (!req.resume_dir.empty())
    base.resume = std::make_shared<const std::vector<EvalRecord>>(
        resumed_records(req.resume_dir, resume_key, sc0.joints()));
  setup.resume_key = resume_key.dump();
  return setup;
}

TuningRun run_setting(TuningSetting& s, const TunerOptions& o) {
  Scenario sc = s.scenario;
  sc.simulation.integrator.kind = IntegratorKind::fast;
  {
    const SystemModel sys = build_system(sc);
    const double c = sys.reference.cycle_duration_s(), n = std::floor(sc.simulation.duration_s / c + 1e-3);
    if (sys.reference.closed() && n >= 1.0) sc.simulation.duration_s = n * c;
    s.eval_duration_s = sc.simulation.duration_s;
    s.cycles = sys.reference.closed() ? n : 0.0;
  }
  if (s.robust) {
    std::vector<Evaluator> evs;
    std::vector<std::string> names;
    for (const RobustMember& m : s.robust->members) {
      Scenario ms = m.scenario;
      ms.simulation.integrator.kind = IntegratorKind::fast;
      evs.push_back(make_evaluator(ms));
      names.push_back(m.name);
    }
    return run_tuning(robust_function(evs, names, s.robust->aggregate, o), o);
  }
  const Evaluator ev = make_evaluator(sc);
  return run_tuning(ev, o);
}

}  // namespace switchtune::tuning
