// tuner: recommended gains that trade tracking against chattering (SPEC section 7).
// Exit codes: 0 done; 1 --require verified and no candidate verified (results
// still written); 2 bad input (nothing written); 3 the reference gains did not
// simulate; 4 cannot write results (or the record file beside them); 130 interrupted
// (everything found so far written).
#include <CLI/CLI.hpp>
#include <unistd.h>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <sstream>

#include "switchtune/tuning/robust_set.hpp"
#include "switchtune/io/output.hpp"
#include "switchtune/io/scenario.hpp"
#include "switchtune/tuning/moea.hpp"
#include "switchtune/tuning/plots.hpp"
#include "switchtune/tuning/tuner.hpp"
#include "switchtune/verification/gains.hpp"
#include "switchtune/verification/verifier.hpp"

using namespace switchtune;
using namespace switchtune::tuning;
namespace fs = std::filesystem;

namespace {

std::atomic<bool> g_stop{false};
std::atomic<int> g_signal{0};
extern "C" void on_sigint(int sig) {
  g_signal.store(sig);
  g_stop.store(true);
}

std::uint64_t fnv1a(const std::string& s) {
  std::uint64_t h = 1469598103934665603ULL;
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ULL;
  return h;
}
std::string hex(std::uint64_t v) {
  char b[17];
  std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(v));
  return b;
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string p; std::getline(ss, p, sep);)
    if (!p.empty()) out.push_back(p);
  return out;
}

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

std::string sensors_label(const Scenario& sc) {
  return sc.sensors.encoder_bits == 0 && sc.sensors.velocity == VelocityEstimate::ideal && sc.sensors.noise_std_rad == 0.0
             ? "ideal"
             : "encoder";
}

nlohmann::json nanable(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

nlohmann::json record_json(const EvalRecord& r) {
  nlohmann::json j = {{"stage", r.stage}, {"gains", gains_json(r.gains)}, {"status", r.status},
                      {"track", nanable(r.track)}, {"chatter", nanable(r.chatter)}, {"objective", nanable(r.objective)},
                      {"feasible", r.feasible}, {"reason", r.reason},
                      {"e_rms_settled", r.metrics.e_rms_settled}, {"tv_tau", r.metrics.tv_tau},
                      {"hf_power_share", r.metrics.hf_power_share}, {"switch_rate", r.metrics.switch_rate},
                      {"tau_max", r.metrics.tau_max}, {"f_max", r.metrics.f_max},
                      {"min_switch_sample_distance_s", nanable(r.min_switch_sample_distance_s)}};
  if (!r.verdict.empty()) j["verdict_fast"] = r.verdict, j["failed_checks_fast"] = r.failed_checks;
  return j;
}

nlohmann::json rows_json(const std::vector<SensitivityRow>& rows) {
  nlohmann::json a = nlohmann::json::array();
  for (const SensitivityRow& s : rows)
    a.push_back({{"parameter", s.parameter}, {"factor", s.factor}, {"value", s.value}, {"requested", s.requested},
                 {"clamped", s.clamped}, {"d_track", nanable(s.d_track)},
                 {"d_chatter", nanable(s.d_chatter)}, {"d_tau_max", nanable(s.d_tau_max)}, {"d_f_max", nanable(s.d_f_max)}});
  return a;
}

struct Check {
  std::string verdict;
  std::vector<std::string> failed;
  std::string error;
  bool robust_active = false;  ///< the robust term acted on the checked trajectory (false: a VERIFIED is vacuous)
  /// The verdict as printed: a VERIFIED with the robust term silent is marked vacuous.
  std::string label() const { return verdict + (verdict == "VERIFIED" && !robust_active ? " (vacuous: the robust term never acted)" : ""); }
};

/// The verifier on the nominal trajectory with the accurate integrator.
Check verify_gains(const Scenario& base, const Gains& g, int trajectories) {
  Scenario sc = base;
  sc.controller = g.apply_to(sc.controller);
  sc.simulation.integrator.kind = IntegratorKind::accurate;
  VerifierOptions vo;
  vo.trajectories = trajectories;
  Check c;
  try {
    const VerificationReport rep = verify(sc, vo);
    std::string v(to_string(rep.verdict));
    for (auto& ch : v) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
    c.verdict = v;
    c.failed = rep.violated_checks;
    c.robust_active = rep.robust.active;
    for (const auto& n : rep.notes) c.error += (c.error.empty() ? "" : "; ") + n;
  } catch (const std::exception& e) {
    c.verdict = "INCONCLUSIVE";
    c.error = e.what();
  }
  return c;
}

std::string join(const std::vector<std::string>& v, const std::string& sep) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : sep) + x;
  return s;
}

/// How many of the judged candidates (those with a fast-trace verdict) failed each check.
std::map<std::string, long> failed_check_counts(const RecordStore& records, long& judged) {
  std::map<std::string, long> counts;
  judged = 0;
  for (const EvalRecord& r : records) {  // read back one at a time
    if (r.verdict.empty()) continue;
    ++judged;
    for (const auto& c : split(r.failed_checks, ';')) ++counts[c];
  }
  return counts;
}

struct Setting {
  double eval_duration_s = 0.0, cycles = 0.0;
  Scenario scenario;
  std::optional<RobustSet> robust;
  std::string label;  // ideal | encoder
  TuningRun run;
  Check rec_check, ref_check;
  std::size_t recommended = 0;  // after the verifier's veto under --require verified
  bool verified_found = false;
};

/// Where the paper gains lie against the front, in words (docs/tuning.md).
std::string paper_point_wording(const TuningRun& run) {
  char b[256];
  const bool in_space = run.reference < run.in_space.size() && run.in_space[run.reference];
  const std::string where = in_space ? "" : " (they lie outside the search space: the front holds only points inside it)";
  if (run.reference_on_front) return "are on the Pareto front" + where;
  if (!std::isfinite(run.reference_front_gap)) return "are not on the Pareto front (no comparable front point)" + where;
  if (run.reference_front_gap >= 0.0) {
    std::snprintf(b, sizeof b, "are not on the Pareto front but no front point beats them in both terms (gap %+.2f %%)",
                  100.0 * run.reference_front_gap);
  } else if (run.reference_within_front_tolerance) {
    std::snprintf(b, sizeof b, "are on the Pareto front within %.2f %% (a front point is %.2f %% better in both terms; tolerance %.3g %%)",
                  -100.0 * run.reference_front_gap, -100.0 * run.reference_front_gap, 100.0 * run.on_front_tolerance);
  } else {
    std::snprintf(b, sizeof b, "are not on the Pareto front: a front point is %.2f %% better in both terms", -100.0 * run.reference_front_gap);
  }
  return b + where;
}

void print_table(const Setting& s, bool require_verified) {
  const EvalRecord& rec = s.run.records[s.recommended];
  const EvalRecord& ref = s.run.records[s.run.reference];
  auto row = [](const char* name, const EvalRecord& r, const Check& c) {
    std::printf("  %-12s gamma %-9.4g eps %-9.4g kd %-8.4g eta %-8.4g mb [", name, r.gains.gamma, r.gains.epsilon, r.gains.kd, r.gains.eta);
    for (std::size_t i = 0; i < r.gains.mb.size(); ++i) std::printf("%s%.4g", i ? ", " : "", r.gains.mb[i]);
    std::printf("]\n  %-12s e_rms_settled [", "");
    for (std::size_t i = 0; i < r.metrics.e_rms_settled.size(); ++i) std::printf("%s%.3e", i ? ", " : "", r.metrics.e_rms_settled[i]);
    std::printf("] rad  tv_tau [");
    for (std::size_t i = 0; i < r.metrics.tv_tau.size(); ++i) std::printf("%s%.4g", i ? ", " : "", r.metrics.tv_tau[i]);
    std::printf("] N m/s  track %.4g  chatter %.4g\n  %-12s tau_max [", r.track, r.chatter, "");
    for (std::size_t i = 0; i < r.metrics.tau_max.size(); ++i) std::printf("%s%.4g", i ? ", " : "", r.metrics.tau_max[i]);
    std::printf("] N m  f_max [");
    for (std::size_t i = 0; i < r.metrics.f_max.size(); ++i) std::printf("%s%.4g", i ? ", " : "", r.metrics.f_max[i]);
    std::printf("] N m\n  %-12s verifier (accurate, nominal): %s%s%s\n", "", c.label().c_str(), c.failed.empty() ? "" : " — failed: ",
                join(c.failed, ", ").c_str());
  };
  std::printf("[%s] %s (%s)\n", s.label.c_str(), s.scenario.name.c_str(), s.run.recommendation_rule.c_str());
  row("recommended", rec, s.rec_check);
  if (!s.run.at_bound.empty())
    std::printf("  %-12s AT ITS BOUND: %s (the search space may be too small there; widen it with --bounds)\n", "",
                join(s.run.at_bound, ", ").c_str());
  row("paper gains", ref, s.ref_check);
  std::printf("  paper gains %s\n", paper_point_wording(s.run).c_str());
  if (s.run.knee != Engine::npos && std::isfinite(s.run.reference_knee_d_track))
    std::printf("  the knee against the paper gains: track %+.1f %%, chatter %+.1f %% (scaled distance %.3g)\n",
                100.0 * s.run.reference_knee_d_track, 100.0 * s.run.reference_knee_d_chatter, s.run.reference_to_knee);
  for (const std::string& n : s.run.notes) std::printf("  note: %s\n", n.c_str());
  auto front_pt = [&](const char* what, std::size_t i) {
    if (i == Engine::npos) return;
    const EvalRecord& r = s.run.records[i];
    std::printf("  %s: gamma %.4g eps %.4g -> track %.4g (%+.1f %%), chatter %.4g (%+.1f %%)\n", what, r.gains.gamma, r.gains.epsilon,
                r.track, 100.0 * (r.track / ref.track - 1.0), r.chatter, 100.0 * (r.chatter / ref.chatter - 1.0));
  };
  front_pt("on the front at no worse tracking, least chatter", s.run.same_track);
  front_pt("on the front at no more chatter, best tracking  ", s.run.same_chatter);
  if (!s.run.paper_moves.empty()) {
    std::printf("  moving the paper's gains (one at a time; relative change of track / chatter):\n");
    for (const SensitivityRow& r : s.run.paper_moves)
      std::printf("    %-8s x%-4g -> %-9.4g track %+8.1f %%  chatter %+8.1f %%\n", r.parameter.c_str(), r.factor, r.value,
                  100.0 * r.d_track, 100.0 * r.d_chatter);
  }
  if (require_verified && !s.verified_found) {
    std::printf("  NO candidate within the bounds verified: the recommendation above is the best unverified one, labelled %s.\n",
                s.rec_check.verdict.c_str());
    long judged = 0;
    const std::map<std::string, long> counts = failed_check_counts(s.run.records, judged);
    for (const auto& [c, k] : counts)
      std::printf("    %-22s failed on %ld of %ld candidates%s\n", c.c_str(), k, judged,
                  k == judged ? (c == "reference_continuity" ? " (the reference has velocity jumps: no gain set can pass; try a smoothed reference)" : " (every candidate)") : "");
  }
  if (!s.run.sensitivity.empty()) {
    std::printf("  sensitivity at the recommendation (relative change):\n    %-8s %6s %10s %10s %10s %10s\n", "param", "factor",
                "track", "chatter", "tau_max", "f_max");
    for (const SensitivityRow& r : s.run.sensitivity)
      std::printf("    %-8s %6.2f %+10.3f %+10.3f %+10.3f %+10.3f%s\n", r.parameter.c_str(), r.factor, r.d_track, r.d_chatter,
                  r.d_tau_max, r.d_f_max, r.clamped ? ("  (clamped to the bound " + num(r.value) + ")").c_str() : "");
  }
}

}  // namespace

namespace {
int run_main(int argc, char** argv) {
  CLI::App app{"Tune gamma, epsilon, kd, eta, MB: tracking vs chattering, Pareto front, verifier-checked recommendation"};
  std::string scenario_path, tune_list = "gamma,epsilon,kd,eta,mb", objective = "weighted", weights, algorithm = "GN_DIRECT_L",
                             local_alg = "LN_BOBYQA", chatter_metric = "tv_tau", require, robust, resume_dir, out_dir, moea = "nsga2";
  std::vector<std::string> fixes, bounds, sets;
  double max_track = 0.0, max_torque = 0.0, time_limit = 0.0;
  long max_evals = 600;
  long long seed = 1;
  int threads = 0, phases = 1, grid_n = 20, sweep_n = 15, moea_population = 32;
  bool paper_study = false, quick = false, no_plots = false;
  app.add_option("scenario", scenario_path, "Scenario YAML (default: the embedded paper scenario)");
  app.add_option("--tune", tune_list, "Parameters to tune (gamma,epsilon,kd,eta,mb or mb1,mb2)");
  app.add_option("--fix", fixes, "Fix a parameter: --fix kd=30");
  app.add_option("--bounds", bounds, "Bounds: --bounds gamma=1:100");
  app.add_option("--objective", objective, "weighted | constrained");
  app.add_option("--weights", weights, "Weights of the weighted objective: track=1,chatter=1 (given: recommend the best objective)");
  app.add_option("--chatter-metric", chatter_metric, "tv_tau | hf_power_share (switch_rate is reported, not optimised)");
  app.add_option("--max-track", max_track, "Tracking bound: mean settled RMS joint error [rad]");
  app.add_option("--max-torque", max_torque, "Hard constraint: max |tau_i| [N m]");
  app.add_option("--robust", robust, "Scenario set YAML: evaluate every candidate on its members, by mean or worst case");
  app.add_option("--require", require, "'verified': the verifier's verdict is a hard constraint");
  app.add_option("--max-evals", max_evals, "Search budget (distinct evaluations of global + local + Ceres + MOEA + epsilon-constraint; default 600, 450 with --paper-study)");
  app.add_option("--time-limit", time_limit, "Wall-time limit for the whole run [s] (0 = none)");
  app.add_option("--algorithm", algorithm, "Global NLopt algorithm: GN_DIRECT_L | GN_CRS2_LM | GN_ISRES");
  app.add_option("--local-algorithm", local_alg, "Local NLopt algorithm: LN_BOBYQA | LN_SBPLX | LN_COBYLA");
  app.add_option("--moea", moea, "Multi-objective stage (pagmo2) for the Pareto front: nsga2 | moead | nspso | none");
  app.add_option("--moea-population", moea_population, "Population of the multi-objective stage (NSGA-II: a multiple of 4)");
  app.add_option("--seed", seed, "Seed (same seed, same files at any --threads)");
  app.add_option("--threads", threads, "Worker threads (0 = all cores)");
  app.add_option("--phases", phases, "Reference phase offsets averaged per evaluation (docs/evaluation.md)");
  app.add_option("--grid", grid_n, "gamma-epsilon grid size per axis (default 20; 10 with --paper-study)");
  app.add_option("--sweep", sweep_n, "Points per sweep curve");
  app.add_option("--set", sets, "Override a scenario field: --set controller.kd=40");
  app.add_option("--resume", resume_dir, "Continue from DIR/evaluations.csv (same scenario, parameters and seed)");
  app.add_option("--out", out_dir, "Output folder (default results/<scenario>/tuning, or results/paper-study/tuning)");
  app.add_flag("--paper-study", paper_study, "The paper's own tuning: gamma and epsilon only, ideal sensors and 20-bit encoders");
  app.add_flag("--quick", quick, "Small budget and grid (first contact, tests)");
  app.add_flag("--no-plots", no_plots, "Do not draw figures");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  }

  std::vector<Setting> settings;
  TunerOptions base;
  std::string resume_key_text;
  nlohmann::json resume_key;
  try {
    if (app.count("--out") && out_dir.empty())
      throw InputError("--out: empty path: name a folder, or leave --out out for the default results/<scenario>/tuning");
    if (!require.empty() && require != "verified") throw InputError("--require: " + require + ": the only requirement is 'verified'");
    if (seed < 0) throw InputError("--seed: " + std::to_string(seed) + ": must be >= 0");
    if (paper_study) {
      // 650 evaluations per sensor setting in all (docs/tuning.md, "Budget of the paper study"): the reference,
      // a 10 x 10 grid (the trade-off maps; the multi-objective stage starts from it), 2 x 3 sweeps of 15 points,
      // a 420-evaluation search, the 4 paper moves and up to 8 rounds of 4 sensitivity probes (1 + 100 + 90 + 420 + 4 + 32 = 647).
      if (!app.count("--max-evals")) max_evals = 420;
      if (!app.count("--grid")) grid_n = 10;
    }
    if (quick) {
      if (!app.count("--max-evals")) max_evals = 60;
      if (!app.count("--grid")) grid_n = 6;
      if (!app.count("--sweep")) sweep_n = 5;
    }
    // Scenarios.
    if (paper_study) {
      if (!scenario_path.empty()) throw InputError("--paper-study: takes no scenario (it uses paper.yaml and paper-encoder.yaml)");
      for (const char* name : {"paper", "paper-encoder"}) {
        Setting s;
        s.scenario = parse_scenario(embedded_scenario_yaml(name), std::string("<embedded ") + name + ".yaml>",
                                    std::vector<OverrideGroup>{{sets, "--set"}});
        s.label = sensors_label(s.scenario);
        settings.push_back(std::move(s));
      }
    } else {
      Setting s;
      s.scenario = load_scenario(scenario_path, {{sets, "--set"}});
      s.label = sensors_label(s.scenario);
      settings.push_back(std::move(s));
    }
    if (!robust.empty()) {
      if (paper_study) throw InputError("--robust: not with --paper-study (the paper tuned on the nominal scenario)");
      for (Setting& s : settings) s.robust = load_robust_set(robust, s.scenario);
    }
    const Scenario& sc0 = settings[0].scenario;
    const int joints = static_cast<int>(sc0.robot.link_length_m.size());
    const Gains ref = Gains::of(sc0.controller);
    // Parameter space.
    std::vector<std::string> tune = split(paper_study && !app.count("--tune") ? std::string("gamma,epsilon") : tune_list, ',');
    bool per_joint = false;
    for (const auto& t : tune)
      if (t.rfind("mb", 0) == 0 && t != "mb") per_joint = true;
    ParameterSpace space = ParameterSpace::standard(ref, per_joint);
    // Errors of the parameter space name the option they came from.
    auto from = [](const std::string& opt, auto&& f) {
      try {
        f();
      } catch (const InputError& e) {
        throw InputError(opt + ": " + e.what());
      }
    };
    for (const auto& t : tune) from("--tune", [&] { (void)space.spec(t); });  // unknown names: did-you-mean
    for (const ParameterSpec& p : std::vector<ParameterSpec>(space.all()))
      if (std::find(tune.begin(), tune.end(), p.name) == tune.end()) space.fix(p.name, p.value);
    for (const auto& b : bounds) {
      const auto eq = b.find('='), colon = b.find(':');
      if (eq == std::string::npos || colon == std::string::npos || colon < eq)
        throw InputError("--bounds: " + b + ": expected name=lower:upper, e.g. gamma=1:100");
      from("--bounds", [&] { (void)space.spec(b.substr(0, eq)); });
      const double lo = parse_double("--bounds " + b.substr(0, eq), b.substr(eq + 1, colon - eq - 1)),
                   hi = parse_double("--bounds " + b.substr(0, eq), b.substr(colon + 1));
      if (!(lo < hi))
        throw InputError("--bounds: " + b + ": " + (lo == hi ? "empty range (to fix a parameter use --fix " + b.substr(0, eq) + "=VALUE)"
                                                               : std::string("inverted range: lower > upper")));
      from("--bounds", [&] { space.set_bounds(b.substr(0, eq), lo, hi); });
    }
    for (const auto& f : fixes) {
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
    std::string why;
    if (!space.IsValid(&why)) throw InputError("--bounds/--fix: " + why);
    // Objective.
    ObjectiveSpec spec;
    std::string choices;
    if (!from_string(objective, spec.kind, &choices)) throw InputError("--objective: " + objective + ": choose one of " + choices);
    if (!from_string(chatter_metric, spec.chatter, &why)) throw InputError("--chatter-metric: " + chatter_metric + ": " + why);
    if (!weights.empty()) {
      for (const auto& w : split(weights, ',')) {
        const auto eq = w.find('=');
        const std::string k = eq == std::string::npos ? w : w.substr(0, eq);
        if (eq == std::string::npos || (k != "track" && k != "chatter"))
          throw InputError("--weights: " + w + ": expected track=W or chatter=W");
        (k == "track" ? spec.w_track : spec.w_chatter) = parse_double("--weights " + k, w.substr(eq + 1));
      }
    }
    if (app.count("--max-track")) spec.max_track = max_track;
    if (app.count("--max-torque")) spec.max_torque = max_torque;
    spec.require_verified = require == "verified";
    base.space = space;
    base.objective = spec;
    base.user_weights = !weights.empty() || spec.max_track.has_value();
    base.global_algorithm = algorithm;
    base.local_algorithm = local_alg;
    base.moea_algorithm = moea;
    base.moea_population = moea_population;
    base.max_evals = max_evals;
    base.time_limit_s = time_limit;
    base.seed = static_cast<std::uint64_t>(seed);
    base.threads = threads;
    base.phases = phases;
    base.grid_n = grid_n;
    base.sweep_n = sweep_n;
    base.reference_gains = ref;
    base.stop = &g_stop;
    if (!base.IsValid(&why)) throw InputError(why);
    (void)joints;
    // Output folder and the resume key (what must match for --resume).
    if (out_dir.empty()) out_dir = resume_dir.empty() ? "results/" + (paper_study ? std::string("paper-study") : sc0.name) + "/tuning" : resume_dir;
    nlohmann::json space_j = nlohmann::json::array();
    for (const ParameterSpec& p : space.all())
      space_j.push_back({{"name", p.name}, {"lower", p.lower}, {"upper", p.upper}, {"log", p.log_scale}, {"fixed", p.fixed}, {"value", p.value}});
    nlohmann::json scen = nlohmann::json::array();
    for (const Setting& s : settings) scen.push_back({{"name", s.scenario.name}, {"hash", hex(fnv1a(YAML::Dump(to_yaml(s.scenario))))}});
    resume_key = {{"scenarios", scen}, {"parameters", space_j}, {"objective", objective}, {"chatter_metric", chatter_metric},
                  {"seed", seed}, {"algorithm", algorithm}, {"local_algorithm", local_alg}, {"moea", moea},
                  {"moea_population", moea_population}, {"phases", phases},
                  {"require", require},
                  {"robust", robust.empty() ? nlohmann::json(nullptr) : nlohmann::json(hex(fnv1a(settings[0].robust->text)))}};
    if (!resume_dir.empty()) {
      std::ifstream sj(resume_dir + "/summary.json"), ev(resume_dir + "/evaluations.csv");
      if (!sj || !ev) throw InputError("--resume: " + resume_dir + ": no summary.json and evaluations.csv of a tuner run there");
      nlohmann::json old;
      try {
        old = nlohmann::json::parse(sj).at("resume_key");
      } catch (const std::exception& e) {
        throw InputError("--resume: " + resume_dir + "/summary.json: not a tuner summary (" + e.what() + ")");
      }
      for (auto it = resume_key.begin(); it != resume_key.end(); ++it)
        if (!old.contains(it.key()) || old[it.key()] != it.value())
          throw InputError("--resume: " + resume_dir + ": differs in " + it.key() + ": was " +
                           (old.contains(it.key()) ? old[it.key()].dump() : "absent") + ", now " + it.value().dump());
      std::stringstream ss;
      ss << ev.rdbuf();
      base.resume = std::make_shared<const std::vector<EvalRecord>>(parse_records_csv(ss.str(), resume_dir + "/evaluations.csv", joints));
    }
    // Can the folder be written (and replaced as a whole)? Check before any work.
    // The evaluations are kept in an unlinked file (RecordStore) beside the
    // results, on the disk they go to: the nearest existing folder above --out.
    try {
      base.record_dir = check_results_folder(out_dir);
    } catch (const std::exception& e) {
      std::cerr << "error: --out: " << e.what() << "\n";
      return 4;
    }
  } catch (const InputError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 2;
  }

  std::signal(SIGINT, on_sigint);
  std::signal(SIGTERM, on_sigint);
  const bool tty = isatty(fileno(stderr));
  const auto wall0 = std::chrono::steady_clock::now();
  int rc = 0;
  for (Setting& s : settings) {
    TunerOptions o = base;
    o.sensors = s.label;
    double last = -1.0, stage_t0 = 0.0;
    std::string stage_name;
    o.progress = [&, label = s.label](const Progress& p) {
      if (p.stage != stage_name) stage_name = p.stage, stage_t0 = p.elapsed_s;
      if (p.elapsed_s - last < (tty ? 0.2 : 2.0)) return;
      last = p.elapsed_s;
      // ETA of the stage from its own rate (stages with a budget only).
      const double stage_t = p.elapsed_s - stage_t0, eta = p.stage_budget > 0 && p.stage_done > 0
                                                                ? stage_t / p.stage_done * (p.stage_budget - p.stage_done) : -1.0;
      std::fprintf(stderr, "%stuner [%s] %-18s %ld/%s evaluations (total %ld), best %.4g, %.1f s%s%s", tty ? "\r" : "",
                   label.c_str(), p.stage.c_str(), p.stage_done, p.stage_budget < 0 ? "-" : std::to_string(p.stage_budget).c_str(),
                   p.total, p.best, p.elapsed_s, eta >= 0 ? (", stage ETA " + std::to_string(static_cast<int>(eta + 0.5)) + " s").c_str() : "",
                   tty ? "   " : "\n");
    };
    if (base.objective.require_verified)
      o.verdict = [sys_sc = s.scenario](const Evaluation& e, const Gains& g, EvalRecord& r) {
        Scenario sc = sys_sc;
        sc.controller = g.apply_to(sc.controller);
        const SystemModel sys = build_system(sc);
        Trace tr = *e.trace;
        VerificationReport rep;
        rep.trajectories.push_back(check_lyapunov(sys, sc.simulation, sc.metrics, tr, VerifierOptions{}));
        assess(sys, sc.controller, rep);
        std::string v(to_string(rep.verdict));
        for (auto& ch : v) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
        r.verdict = v;
        r.failed_checks = join(rep.violated_checks, ";");
      };
    try {
      Scenario sc = s.scenario;
      sc.simulation.integrator.kind = IntegratorKind::fast;
      {
        // Whole reference cycles, so that the run does not end inside a leg (SPEC section 7).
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
          evs.emplace_back(build_system(ms), ms.simulation, initial_state(ms), ms.metrics);
          names.push_back(m.name);
        }
        s.run = run_tuning(robust_function(evs, names, s.robust->aggregate, o), o);
      } else {
        const Evaluator ev(build_system(sc), sc.simulation, initial_state(sc), sc.metrics);
        s.run = run_tuning(ev, o);
      }
    } catch (const InputError& e) {
      std::cerr << (tty ? "\n" : "") << "error: " << e.what() << "\n";
      return 2;
    } catch (const RecordFileError& e) {
      std::cerr << (tty ? "\n" : "") << "error: " << e.what() << "\n";
      return 4;
    }
    if (tty) std::fprintf(stderr, "\n");
    if (s.run.threads_started > 0)
      std::fprintf(stderr, "tuner [%s] warning: %d of %d worker threads could be started (a process thread or memory limit); "
                   "the started ones did the work, the results are the same\n", s.label.c_str(), s.run.threads_started, s.run.threads_asked);
    if (!s.run.records[s.run.reference].ok()) {
      std::cerr << "error: " << s.scenario.source << ": the scenario's own gains did not simulate: " << s.run.records[s.run.reference].reason << "\n";
      rc = 3;
    }
    // The verifier (accurate integrator) on the recommendation and on the paper's gains.
    std::fprintf(stderr, "tuner [%s] verifying the recommendation and the paper's gains (accurate integrator)...\n", s.label.c_str());
    s.recommended = s.run.recommended;
    s.rec_check = verify_gains(s.scenario, s.run.records[s.recommended].gains, 0);
    s.ref_check = verify_gains(s.scenario, s.run.records[s.run.reference].gains, 0);
    s.verified_found = s.rec_check.verdict == "VERIFIED";
    if (base.objective.require_verified && !s.verified_found) {
      // Try the next best candidates the fast trace called verified.
      std::vector<std::size_t> cand;
      for (std::size_t i = 0; i < s.run.records.size(); ++i)
        if (s.run.in_space[i] && s.run.records.head(i).feasible && i != s.recommended) cand.push_back(i);
      std::stable_sort(cand.begin(), cand.end(),
                       [&](std::size_t a, std::size_t b) { return s.run.records.head(a).objective < s.run.records.head(b).objective; });
      for (std::size_t k = 0; k < cand.size() && k < 5; ++k) {
        const Check c = verify_gains(s.scenario, s.run.records[cand[k]].gains, 0);
        if (c.verdict == "VERIFIED") {
          s.recommended = cand[k], s.rec_check = c, s.verified_found = true;
          break;
        }
      }
      if (!s.verified_found) rc = std::max(rc, 1);
    }
    if (g_stop.load()) break;
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();

  // ----- outputs (all written together, atomically) -----
  const int joints = static_cast<int>(settings[0].scenario.robot.link_length_m.size());
  std::vector<EvalRecord> front_rows, grid_rows, sg_rows, se_rows;
  std::vector<std::vector<std::string>> front_extra, sg_extra, se_extra;
  nlohmann::json summary;
  summary["tool"] = "switchtune tuner " + std::string(SWITCHTUNE_VERSION);
  summary["resume_key"] = resume_key;
  summary["objective"] = {{"kind", objective}, {"w_track", base.objective.w_track}, {"w_chatter", base.objective.w_chatter},
                          {"chatter_metric", chatter_metric}, {"max_track_rad", base.objective.max_track ? nlohmann::json(*base.objective.max_track) : nlohmann::json(nullptr)},
                          {"max_torque_nm", base.objective.max_torque ? nlohmann::json(*base.objective.max_torque) : nlohmann::json(nullptr)},
                          {"require_verified", base.objective.require_verified},
                          {"normalisation", "track = sum_i e_rms_settled_i / same at the scenario's own gains; chatter likewise"}};
  summary["knee_rule"] = "Pareto front of (track, chatter) over every feasible evaluation inside the search space (bounds and --fix), "
                         "after the last stage; on log10 of both terms (linear if a term is not positive), each axis divided by "
                         "max(the front's range, 1) (one decade, or one paper value), the knee is the front point farthest below the "
                         "chord between the two extremes (with one or two points: the smaller track + chatter). Recommended = knee, "
                         "unless weights or a tracking bound were given (then the lowest objective).";
  summary["interrupted"] = g_stop.load();
  nlohmann::json sets_j = nlohmann::json::array();
  long total_evals = 0, total_sims = 0;
  std::vector<std::pair<std::string, std::string>> gains_files;  // per setting: recommended gains and the tuned scenario
  std::vector<std::pair<std::string, std::string>> replays;      // per setting: the verifier command of the recorded verdict
  for (const Setting& s : settings) {
    if (s.run.records.empty()) continue;
    total_evals += static_cast<long>(s.run.records.size());
    total_sims += s.run.simulations;
    for (std::size_t i : s.run.front) {
      front_rows.push_back(s.run.records[i]);
      front_extra.push_back({i == s.run.knee ? "1" : "0", i == s.recommended ? "1" : "0", i == s.run.reference ? "1" : "0"});
    }
    for (std::size_t i : s.run.grid)
      if (i != Engine::npos) grid_rows.push_back(s.run.records[i]);
    for (std::size_t k = 0; k < s.run.sweep_gamma.size(); ++k)
      if (s.run.sweep_gamma[k] != Engine::npos) {
        sg_rows.push_back(s.run.records[s.run.sweep_gamma[k]]);
        sg_extra.push_back({num(s.run.records[s.run.sweep_gamma[k]].gains.epsilon)});
      }
    for (std::size_t k = 0; k < s.run.sweep_epsilon.size(); ++k)
      if (s.run.sweep_epsilon[k] != Engine::npos) {
        se_rows.push_back(s.run.records[s.run.sweep_epsilon[k]]);
        se_extra.push_back({num(s.run.records[s.run.sweep_epsilon[k]].gains.gamma)});
      }
    nlohmann::json j;
    j["sensors"] = s.label;
    j["scenario"] = {{"name", s.scenario.name}, {"source", s.scenario.source}, {"hash", hex(fnv1a(YAML::Dump(to_yaml(s.scenario))))}};
    nlohmann::json st = nlohmann::json::array();
    for (const StageReport& r : s.run.stages)
      st.push_back({{"name", r.name}, {"algorithm", r.algorithm}, {"termination", r.termination}, {"evaluations", r.evaluations},
                    {"best_before", nanable(r.best_before)}, {"best_after", nanable(r.best_after)},
                    {"gain", nanable(r.best_before - r.best_after)}});
    j["stages"] = st;
    j["evaluation"] = {{"integrator", "fast"}, {"duration_s", s.eval_duration_s}, {"whole_reference_cycles", s.cycles},
                       {"phases", phases}, {"final_check", "accurate integrator + verifier, nominal trajectory"}};
    if (s.robust) {
      nlohmann::json mem = nlohmann::json::array();
      for (const RobustMember& m : s.robust->members) mem.push_back(m.name);
      j["robust"] = {{"file", s.robust->path}, {"aggregate", s.robust->aggregate}, {"members", mem},
                     {"note", "metrics of every evaluation are the " + s.robust->aggregate + " over the members; the verifier checks the nominal scenario"}};
    }
    j["recommendation"] = record_json(s.run.records[s.recommended]);
    j["recommendation"]["rule"] = s.run.recommendation_rule;
    j["recommendation"]["at_bound"] = s.run.at_bound;
    j["recommendation"]["verifier"] = {{"verdict", s.rec_check.verdict}, {"failed_checks", s.rec_check.failed}, {"note", s.rec_check.error},
                                       {"robust_term_active", s.rec_check.robust_active},
                                       {"integrator", "accurate"}, {"trajectories", "nominal only"}};
    j["no_verified_candidate"] = base.objective.require_verified && !s.verified_found;
    if (base.objective.require_verified) {
      // Which checks the candidates failed (fast-trace verdicts of the search).
      long judged = 0;
      const std::map<std::string, long> counts = failed_check_counts(s.run.records, judged);
      j["candidates_judged"] = judged;
      j["failed_checks_over_candidates"] = counts;
    }
    j["best_objective"] = record_json(s.run.records[s.run.best]);
    j["any_feasible"] = s.run.any_feasible;
    j["knee"] = s.run.front.empty() ? nlohmann::json(nullptr) : record_json(s.run.records[s.run.knee]);
    j["pareto_front_size"] = s.run.front.size();
    {
      // How well the front was found: its hypervolume in the front's log10 axes, from a fixed reference point.
      std::vector<Point2> fp;
      for (std::size_t i : s.run.front) fp.push_back({s.run.records.head(i).track, s.run.records.head(i).chatter});
      const Hypervolume hv = hypervolume_log10(fp);
      j["hypervolume"] = {{"value", hv.value},
                          {"axes", {"log10(track)", "log10(chatter)"}},
                          {"reference_point", {hv.reference_point.track, hv.reference_point.chatter}},
                          {"reference_point_terms", {kHypervolumeReference.track, kHypervolumeReference.chatter}},
                          {"front_points_inside", hv.points},
                          {"note", "pagmo::hypervolume of the Pareto front of normalised (track, chatter) in log10 axes; the "
                                   "reference point is fixed (10 x the paper gains' terms), so runs compare"}};
    }
    j["paper_point"] = record_json(s.run.records[s.run.reference]);
    j["paper_point"]["on_pareto_front"] = s.run.reference_on_front;
    j["paper_point"]["scaled_distance_to_knee"] = nanable(s.run.reference_to_knee);
    j["paper_point"]["knee_vs_paper"] = {{"d_track", nanable(s.run.reference_knee_d_track)},
                                         {"d_chatter", nanable(s.run.reference_knee_d_chatter)}};
    j["paper_point"]["in_search_space"] = static_cast<bool>(s.run.in_space[s.run.reference]);
    j["paper_point"]["front_gap"] = nanable(s.run.reference_front_gap);
    j["paper_point"]["on_front_within_tolerance"] = s.run.reference_within_front_tolerance;
    j["paper_point"]["on_front_tolerance"] = s.run.on_front_tolerance;
    j["paper_point"]["wording"] = "paper gains " + paper_point_wording(s.run);
    j["knee_space"] = s.run.knee_space;
    j["paper_point"]["moves"] = rows_json(s.run.paper_moves);
    j["paper_point"]["best_at_its_tracking"] = s.run.same_track == Engine::npos ? nlohmann::json(nullptr) : record_json(s.run.records[s.run.same_track]);
    j["paper_point"]["best_at_its_chatter"] = s.run.same_chatter == Engine::npos ? nlohmann::json(nullptr) : record_json(s.run.records[s.run.same_chatter]);
    j["paper_point"]["verifier"] = {{"verdict", s.ref_check.verdict}, {"failed_checks", s.ref_check.failed}, {"note", s.ref_check.error},
                                    {"robust_term_active", s.ref_check.robust_active}};
    j["sensitivity"] = rows_json(s.run.sensitivity);
    j["sensitivity_rounds"] = s.run.sensitivity_rounds;
    j["sensitivity_at_recommendation"] = s.run.sensitivity_at_recommendation;
    j["sensitivity_record_gains"] = s.run.sensitivity_record == Engine::npos ? nlohmann::json(nullptr)
                                                                             : gains_json(s.run.records[s.run.sensitivity_record].gains);
    j["notes"] = s.run.notes;
    j["evaluations"] = s.run.records.size();
    j["time_limited"] = s.run.time_limited;
    {
      // The gains file of this setting, and the scenario it was checked on,
      // with the command that gives the recorded verdict again.
      const bool many = settings.size() > 1;
      const std::string gname = many ? "recommended_gains_" + s.label + ".yaml" : "recommended_gains.yaml";
      const std::string sname = many ? "tuned_scenario_" + s.label + ".yaml" : "tuned_scenario.yaml";
      // Paths inside the results folder: the same files wherever --out is.
      const std::string replay = "verifier --scenario " + sname + " --gains " + gname + " --trajectories 0";
      const EvalRecord& r = s.run.records[s.recommended];
      const std::string hash = hex(fnv1a(YAML::Dump(to_yaml(s.scenario))));
      std::string src = "tuner " + std::string(SWITCHTUNE_VERSION) + ": " + objective + " objective (track=" + num(base.objective.w_track) +
                        ", chatter=" + num(base.objective.w_chatter) + ", " + chatter_metric + "), " + s.run.recommendation_rule +
                        ", scenario " + s.scenario.name + " (hash " + hash + "), seed " + std::to_string(seed) + ", " +
                        std::to_string(s.run.records.size()) + " evaluations; verifier " + s.rec_check.label();
      const std::string head = "# Recommended gains (switchtune tuner, " + s.label + " sensors).\n"
                               "# Checked: the verifier with the accurate integrator on the nominal trajectory only (no perturbed\n"
                               "# trajectories) of the tuned scenario " + sname + " (hash " + hash + ", every --set applied),\n"
                               "# verdict " + s.rec_check.label() + ". The same check again, inside this results folder:\n"
                               "#   " + replay + "\n"
                               "# (more trajectories, e.g. --trajectories 32, is a stronger check than the one recorded).\n";
      gains_files.emplace_back(gname, head + gains_yaml(std::string(to_string(s.scenario.controller.type)), r.gains, src));
      YAML::Emitter em;
      em << to_yaml(s.scenario);
      gains_files.emplace_back(sname, "# The scenario the tuner evaluated and verified (" + s.scenario.source + ", every --set applied).\n" +
                                          std::string(em.c_str()) + "\n");
      j["recommendation"]["verifier"]["replay"] = replay;
      replays.emplace_back(s.label, replay);
      j["recommendation"]["verifier"]["gains_file"] = gname;
      j["recommendation"]["verifier"]["scenario_file"] = sname;
    }
    sets_j.push_back(j);
  }
  summary["settings"] = sets_j;
  // Everything that depends on how the run went (time, threads, resume) is here, and only here.
  long total_reused = 0;
  for (const Setting& s : settings) total_reused += s.run.reused;
  summary["timing"] = {{"wall_s", wall}, {"evaluations", total_evals}, {"simulations", total_sims}, {"reused_from_resume", total_reused},
                       {"evaluations_per_s", wall > 0 ? total_sims / wall : 0.0}, {"threads", threads}};
  // evaluations.csv is streamed (stream_rows_csv, from the record files) into the folder below.
  std::vector<std::pair<std::string, std::string>> files{
      {"pareto.csv", records_csv(front_rows, joints, {"knee", "recommended", "paper"}, front_extra)},
      {"sweep_gamma.csv", records_csv(sg_rows, joints, {"curve_epsilon"}, sg_extra)},
      {"sweep_epsilon.csv", records_csv(se_rows, joints, {"curve_gamma"}, se_extra)},
      {"grid_gamma_epsilon.csv", records_csv(grid_rows, joints)},
      {"summary.json", summary.dump(2) + "\n"}};
  files.insert(files.end(), gains_files.begin(), gains_files.end());
  // The data, then the figures drawn from it, into a private folder that then
  // replaces the results folder as a whole.
  try {
    ResultsFolder folder(out_dir);
    // Every setting's rows, as the record files hold them (no record in memory).
    std::vector<std::pair<const RecordStore*, std::size_t>> rows;
    for (const Setting& s : settings)
      for (std::size_t i = 0; i < s.run.records.size(); ++i) rows.emplace_back(&s.run.records, i);
    folder.write_streamed("evaluations.csv", [&](const ResultsFolder::PieceWriter& put) {
      stream_rows_csv(rows.size(), joints, [&](std::size_t k, std::string& out) { out += rows[k].first->row(rows[k].second); }, put);
    });
    for (const auto& [name, content] : files) folder.write(name, content);
    if (!no_plots) {
      std::string msg;
      PlotSpec ps;
      ps.sensors.clear();
      for (const Setting& s : settings)
        if (!s.run.records.empty()) ps.sensors.push_back(s.label);
      ps.sweep_epsilons = settings[0].run.sweep_epsilons;  // the curves inside the space (every setting has the same)
      ps.sweep_gammas = settings[0].run.sweep_gammas;
      if (!draw_tuning_plots(folder.staging(), ps, &msg)) std::cerr << "warning: " << msg << "\n";
    }
    folder.commit();
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 4;
  }
  for (const Setting& s : settings)
    if (!s.run.records.empty()) print_table(s, base.objective.require_verified);
  std::printf("wrote %s/{evaluations.csv,pareto.csv,sweep_gamma.csv,sweep_epsilon.csv,grid_gamma_epsilon.csv,summary.json", out_dir.c_str());
  for (const auto& [name, content] : gains_files) std::printf(",%s", name.c_str());
  std::printf("}%s\n", no_plots ? "" : " and figures");
  for (const auto& [label, cmd] : replays)
    std::printf("the recorded verdict again [%s]: cd %s && %s\n", label.c_str(), tuning::shell_quote(out_dir).c_str(), cmd.c_str());
  if (g_stop.load()) {
    std::fprintf(stderr, "tuner: interrupted; everything found so far is written (summary.json: interrupted = true)\n");
    return 128 + (g_signal.load() ? g_signal.load() : SIGINT);  // 130 for SIGINT, 143 for SIGTERM
  }
  return rc;
}

/// The record file can also fail after the search, when a record is read back
/// (an I/O error): that is exit 4 as well, with nothing written.
int run_main_records(int argc, char** argv) {
  try {
    return run_main(argc, argv);
  } catch (const RecordFileError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 4;
  }
}
}  // namespace

int main(int argc, char** argv) { return switchtune::guarded_main("tuner", argc, argv, run_main_records); }
