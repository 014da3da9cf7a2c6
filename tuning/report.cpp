#include "switchtune/tuning/report.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>

#include "switchtune/io/digest.hpp"
#include "switchtune/io/output.hpp"
#include "switchtune/io/json.hpp"
#include "switchtune/io/strings.hpp"
#include "switchtune/tuning/moea.hpp"
#include "switchtune/tuning/pareto.hpp"
#include "switchtune/tuning/plots.hpp"
#include "switchtune/io/gains_file.hpp"

namespace switchtune::tuning {

namespace {

nlohmann::json nanable(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

nlohmann::json record_json(const EvalRecord& r) {
  nlohmann::json j = {{"stage", r.stage}, {"gains", gains_json(r.gains)}, {"status", r.status},
                      {"track", nanable(r.track)}, {"chatter", nanable(r.chatter)}, {"objective", nanable(r.objective)},
                      {"feasible", r.feasible}, {"reason", r.reason},
                      {"e_rms_settled", r.metrics.e_rms_settled}, {"tv_tau", r.metrics.tv_tau},
                      {"hf_power_share", r.metrics.hf_power_share}, {"switch_rate", r.metrics.switch_rate},
                      {"tau_max", r.metrics.tau_max}, {"f_max", r.metrics.f_max},
                      {"min_switch_sample_distance_s", nanable(r.metrics.min_switch_sample_distance_s)}};
  if (r.verdict) j["verdict_fast"] = std::string(to_string(*r.verdict)), j["failed_checks_fast"] = joined(r.failed_checks, ";");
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

/// How many of the judged candidates (those with a fast-trace verdict) failed each check.
std::map<std::string, long> failed_check_counts(const RecordStore& records, long& judged) {
  std::map<std::string, long> counts;
  judged = 0;
  for (const EvalRecord& r : records) {  // read back one at a time
    if (!r.verdict) continue;
    ++judged;
    for (const Check c : r.failed_checks) ++counts[std::string(to_string(c))];
  }
  return counts;
}

}  // namespace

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

void print_table(std::FILE* out, const TuningSetting& s, bool require_verified) {
  const EvalRecord& rec = s.run.records[s.recommended];
  const EvalRecord& ref = s.run.records[s.run.reference];
  auto row = [out](const char* name, const EvalRecord& r, const VerifierCheck& c) {
    std::fprintf(out, "  %-12s", name);
    for (const GainField& f : kGainFields) {
      std::fprintf(out, " %.*s ", static_cast<int>(f.label.size()), f.label.data());
      if (!f.per_joint()) {
        std::fprintf(out, "%-9.4g", r.gains.*f.member);
        continue;
      }
      std::fprintf(out, "[");
      for (std::size_t i = 0; i < r.gains.mb.size(); ++i) std::fprintf(out, "%s%.4g", i ? ", " : "", r.gains.mb[i]);
      std::fprintf(out, "]");
    }
    std::fprintf(out, "\n  %-12s e_rms_settled [", "");
    for (std::size_t i = 0; i < r.metrics.e_rms_settled.size(); ++i) std::fprintf(out, "%s%.3e", i ? ", " : "", r.metrics.e_rms_settled[i]);
    std::fprintf(out, "] rad  tv_tau [");
    for (std::size_t i = 0; i < r.metrics.tv_tau.size(); ++i) std::fprintf(out, "%s%.4g", i ? ", " : "", r.metrics.tv_tau[i]);
    std::fprintf(out, "] N m/s  track %.4g  chatter %.4g\n  %-12s tau_max [", r.track, r.chatter, "");
    for (std::size_t i = 0; i < r.metrics.tau_max.size(); ++i) std::fprintf(out, "%s%.4g", i ? ", " : "", r.metrics.tau_max[i]);
    std::fprintf(out, "] N m  f_max [");
    for (std::size_t i = 0; i < r.metrics.f_max.size(); ++i) std::fprintf(out, "%s%.4g", i ? ", " : "", r.metrics.f_max[i]);
    std::fprintf(out, "] N m\n  %-12s verifier (accurate, nominal): %s%s%s\n", "", c.label().c_str(), c.failed.empty() ? "" : " — failed: ",
                joined(c.failed, ", ").c_str());
  };
  std::fprintf(out, "[%s] %s (%s)\n", s.label.c_str(), s.scenario.name.c_str(), s.run.recommendation_rule.c_str());
  row("recommended", rec, s.rec_check);
  if (!s.run.at_bound.empty())
    std::fprintf(out, "  %-12s AT ITS BOUND: %s (the search space may be too small there; widen it with --bounds)\n", "",
                join(s.run.at_bound, ", ").c_str());
  row("paper gains", ref, s.ref_check);
  std::fprintf(out, "  paper gains %s\n", paper_point_wording(s.run).c_str());
  if (s.run.knee != Engine::npos && std::isfinite(s.run.reference_knee_d_track))
    std::fprintf(out, "  the knee against the paper gains: track %+.1f %%, chatter %+.1f %% (scaled distance %.3g)\n",
                100.0 * s.run.reference_knee_d_track, 100.0 * s.run.reference_knee_d_chatter, s.run.reference_to_knee);
  for (const std::string& n : s.run.notes) std::fprintf(out, "  note: %s\n", n.c_str());
  auto front_pt = [&](const char* what, std::size_t i) {
    if (i == Engine::npos) return;
    const EvalRecord& r = s.run.records[i];
    std::fprintf(out, "  %s: gamma %.4g eps %.4g -> track %.4g (%+.1f %%), chatter %.4g (%+.1f %%)\n", what, r.gains.gamma, r.gains.epsilon,
                r.track, 100.0 * (r.track / ref.track - 1.0), r.chatter, 100.0 * (r.chatter / ref.chatter - 1.0));
  };
  front_pt("on the front at no worse tracking, least chatter", s.run.same_track);
  front_pt("on the front at no more chatter, best tracking  ", s.run.same_chatter);
  if (!s.run.paper_moves.empty()) {
    std::fprintf(out, "  moving the paper's gains (one at a time; relative change of track / chatter):\n");
    for (const SensitivityRow& r : s.run.paper_moves)
      std::fprintf(out, "    %-8s x%-4g -> %-9.4g track %+8.1f %%  chatter %+8.1f %%\n", r.parameter.c_str(), r.factor, r.value,
                  100.0 * r.d_track, 100.0 * r.d_chatter);
  }
  if (require_verified && !s.verified_found) {
    std::fprintf(out, "  NO candidate within the bounds verified: the recommendation above is the best unverified one, labelled %s.\n",
                std::string(to_string(s.rec_check.verdict)).c_str());
    long judged = 0;
    const std::map<std::string, long> counts = failed_check_counts(s.run.records, judged);
    for (const auto& [c, k] : counts)
      std::fprintf(out, "    %-22s failed on %ld of %ld candidates%s\n", c.c_str(), k, judged,
                  k == judged ? (c == "reference_continuity" ? " (the reference has velocity jumps: no gain set can pass; try a smoothed reference)" : " (every candidate)") : "");
  }
  if (!s.run.sensitivity.empty()) {
    std::fprintf(out, "  sensitivity at the recommendation (relative change):\n    %-8s %6s %10s %10s %10s %10s\n", "param", "factor",
                "track", "chatter", "tau_max", "f_max");
    for (const SensitivityRow& r : s.run.sensitivity)
      std::fprintf(out, "    %-8s %6.2f %+10.3f %+10.3f %+10.3f %+10.3f%s\n", r.parameter.c_str(), r.factor, r.d_track, r.d_chatter,
                  r.d_tau_max, r.d_f_max, r.clamped ? ("  (clamped to the bound " + num(r.value) + ")").c_str() : "");
  }
}

std::function<void(const Progress&)> progress_printer(std::FILE* out, const std::string& label, bool tty) {
  struct State {
    double last = -1.0, stage_t0 = 0.0;
    std::string stage_name;
  };
  auto st = std::make_shared<State>();  // one state for every copy of the function
  return [out, label, tty, st](const Progress& p) {
    double& last = st->last;
    double& stage_t0 = st->stage_t0;
    std::string& stage_name = st->stage_name;
    if (p.stage != stage_name) stage_name = p.stage, stage_t0 = p.elapsed_s;
    if (p.elapsed_s - last < (tty ? 0.2 : 2.0)) return;
    last = p.elapsed_s;
    // ETA of the stage from its own rate (stages with a budget only).
    const double stage_t = p.elapsed_s - stage_t0, eta = p.stage_budget > 0 && p.stage_done > 0
                                                              ? stage_t / p.stage_done * (p.stage_budget - p.stage_done) : -1.0;
    std::fprintf(out, "%stuner [%s] %-18s %ld/%s evaluations (total %ld), best %.4g, %.1f s%s%s", tty ? "\r" : "",
                 label.c_str(), p.stage.c_str(), p.stage_done, p.stage_budget < 0 ? "-" : std::to_string(p.stage_budget).c_str(),
                 p.total, p.best, p.elapsed_s, eta >= 0 ? (", stage ETA " + std::to_string(static_cast<int>(eta + 0.5)) + " s").c_str() : "",
                 tty ? "   " : "\n");
  };
}

std::vector<std::size_t> next_candidates(const TuningRun& run, std::size_t recommended, std::size_t most) {
  std::vector<std::size_t> cand;
  for (std::size_t i = 0; i < run.records.size(); ++i)
    if (run.in_space[i] && run.records.head(i).feasible && i != recommended) cand.push_back(i);
  std::stable_sort(cand.begin(), cand.end(),
                   [&](std::size_t a, std::size_t b) { return run.records.head(a).objective < run.records.head(b).objective; });
  if (cand.size() > most) cand.resize(most);
  return cand;
}

PlotSpec plot_spec(const std::vector<TuningSetting>& settings) {
  PlotSpec ps;
  ps.sensors.clear();
  for (const TuningSetting& s : settings)
    if (!s.run.records.empty()) ps.sensors.push_back(s.label);
  ps.sweep_epsilons = settings[0].run.sweep_epsilons;  // the curves inside the space (every setting has the same)
  ps.sweep_gammas = settings[0].run.sweep_gammas;
  return ps;
}

void print_results(std::FILE* out, const std::vector<TuningSetting>& settings, const TuningReport& report, const std::string& out_dir,
                   bool require_verified, bool no_plots) {
  for (const TuningSetting& s : settings)
    if (!s.run.records.empty()) print_table(out, s, require_verified);
  std::fprintf(out, "wrote %s/{evaluations.csv,pareto.csv,sweep_gamma.csv,sweep_epsilon.csv,grid_gamma_epsilon.csv,summary.json", out_dir.c_str());
  for (const std::string& name : report.gains_files) std::fprintf(out, ",%s", name.c_str());
  std::fprintf(out, "}%s\n", no_plots ? "" : " and figures");
  for (const auto& [label, cmd] : report.replays)
    std::fprintf(out, "the recorded verdict again [%s]: cd %s && %s\n", label.c_str(), shell_quote(out_dir).c_str(), cmd.c_str());
}

namespace {

/// The run as a whole: the tool, the resume key, the objective and the knee rule.
nlohmann::json summary_head(const ReportInputs& in) {
  const ObjectiveSpec& spec = in.spec;
  nlohmann::json summary;
  summary["tool"] = "switchtune tuner " + in.version;
  summary["resume_key"] = nlohmann::json::parse(in.resume_key);
  summary["objective"] = {{"kind", in.objective}, {"w_track", spec.w_track}, {"w_chatter", spec.w_chatter},
                          {"chatter_metric", in.chatter_metric}, {"max_track_rad", spec.max_track ? nlohmann::json(*spec.max_track) : nlohmann::json(nullptr)},
                          {"max_torque_nm", spec.max_torque ? nlohmann::json(*spec.max_torque) : nlohmann::json(nullptr)},
                          {"require_verified", spec.require_verified},
                          {"normalisation", "track = sum_i e_rms_settled_i / same at the scenario's own gains; chatter likewise"}};
  summary["knee_rule"] = "Pareto front of (track, chatter) over every feasible evaluation inside the search space (bounds and --fix), "
                         "after the last stage; on log10 of both terms (linear if a term is not positive), each axis divided by "
                         "max(the front's range, 1) (one decade, or one paper value), the knee is the front point farthest below the "
                         "chord between the two extremes (with one or two points: the smaller track + chatter). Recommended = knee, "
                         "unless weights or a tracking bound were given (then the lowest objective).";
  summary["interrupted"] = in.interrupted;
  return summary;
}

/// The rows of pareto.csv, the two sweep CSVs and the grid CSV, over every setting.
struct StudyRows {
  std::vector<EvalRecord> front, grid, sweep_gamma, sweep_epsilon;
  std::vector<std::vector<std::string>> front_extra, sweep_gamma_extra, sweep_epsilon_extra;
  void add(const TuningSetting& s) {
    for (std::size_t i : s.run.front) {
      front.push_back(s.run.records[i]);
      front_extra.push_back({i == s.run.knee ? "1" : "0", i == s.recommended ? "1" : "0", i == s.run.reference ? "1" : "0"});
    }
    for (std::size_t i : s.run.grid)
      if (i != Engine::npos) grid.push_back(s.run.records[i]);
    for (std::size_t k : s.run.sweep_gamma)
      if (k != Engine::npos) {
        sweep_gamma.push_back(s.run.records[k]);
        sweep_gamma_extra.push_back({num(s.run.records[k].gains.epsilon)});
      }
    for (std::size_t k : s.run.sweep_epsilon)
      if (k != Engine::npos) {
        sweep_epsilon.push_back(s.run.records[k]);
        sweep_epsilon_extra.push_back({num(s.run.records[k].gains.gamma)});
      }
  }
};

/// The search stages of one setting, what each found.
nlohmann::json stages_json(const std::vector<StageReport>& stages) {
  nlohmann::json st = nlohmann::json::array();
  for (const StageReport& r : stages)
    st.push_back({{"name", r.name}, {"algorithm", r.algorithm}, {"termination", r.termination}, {"evaluations", r.evaluations},
                  {"best_before", nanable(r.best_before)}, {"best_after", nanable(r.best_after)},
                  {"gain", nanable(r.best_before - r.best_after)}});
  return st;
}

/// The verifier's check of a gain set as summary.json writes it.
nlohmann::json check_json(const VerifierCheck& c) {
  return {{"verdict", std::string(to_string(c.verdict))}, {"failed_checks", check_names(c.failed)}, {"note", c.error},
          {"robust_term_active", c.robust_active}};
}

/// How well the front was found: its hypervolume in the front's log10 axes, from a fixed reference point.
nlohmann::json hypervolume_json(const TuningRun& run) {
  std::vector<Point2> fp;
  for (std::size_t i : run.front) fp.push_back({run.records.head(i).track, run.records.head(i).chatter});
  const Hypervolume hv = hypervolume_log10(fp);
  return {{"value", hv.value},
          {"axes", {"log10(track)", "log10(chatter)"}},
          {"reference_point", {hv.reference_point.track, hv.reference_point.chatter}},
          {"reference_point_terms", {kHypervolumeReference.track, kHypervolumeReference.chatter}},
          {"front_points_inside", hv.points},
          {"note", "pagmo::hypervolume of the Pareto front of normalised (track, chatter) in log10 axes; the "
                   "reference point is fixed (10 x the paper gains' terms), so runs compare"}};
}

/// The paper gains against the front: where they lie, the moves and the verifier's check.
nlohmann::json paper_point_json(const TuningSetting& s) {
  const TuningRun& run = s.run;
  nlohmann::json p = record_json(run.records[run.reference]);
  p["on_pareto_front"] = run.reference_on_front;
  p["scaled_distance_to_knee"] = nanable(run.reference_to_knee);
  p["knee_vs_paper"] = {{"d_track", nanable(run.reference_knee_d_track)}, {"d_chatter", nanable(run.reference_knee_d_chatter)}};
  p["in_search_space"] = static_cast<bool>(run.in_space[run.reference]);
  p["front_gap"] = nanable(run.reference_front_gap);
  p["on_front_within_tolerance"] = run.reference_within_front_tolerance;
  p["on_front_tolerance"] = run.on_front_tolerance;
  p["wording"] = "paper gains " + paper_point_wording(run);
  return p;
}

/// The gains file of one setting and the scenario it was checked on, with the
/// command that gives the recorded verdict again (paths inside the results folder).
struct SettingFiles {
  std::string gains_name, scenario_name, replay;
  std::string gains_text, scenario_text;
};

SettingFiles setting_files(const TuningSetting& s, const ReportInputs& in, bool many) {
  const ObjectiveSpec& spec = in.spec;
  SettingFiles f;
  f.gains_name = many ? "recommended_gains_" + s.label + ".yaml" : "recommended_gains.yaml";
  f.scenario_name = many ? "tuned_scenario_" + s.label + ".yaml" : "tuned_scenario.yaml";
  // Paths inside the results folder: the same files wherever --out is.
  f.replay = "verifier --scenario " + f.scenario_name + " --gains " + f.gains_name + " --trajectories 0";
  const EvalRecord& r = s.run.records[s.recommended];
  const std::string hash = scenario_hash(s.scenario);
  std::string src = "tuner " + in.version + ": " + in.objective + " objective (track=" + num(spec.w_track) +
                    ", chatter=" + num(spec.w_chatter) + ", " + in.chatter_metric + "), " + s.run.recommendation_rule +
                    ", scenario " + s.scenario.name + " (hash " + hash + "), seed " + std::to_string(in.seed) + ", " +
                    std::to_string(s.run.records.size()) + " evaluations; verifier " + s.rec_check.label();
  const std::string head = "# Recommended gains (switchtune tuner, " + s.label + " sensors).\n"
                           "# Checked: the verifier with the accurate integrator on the nominal trajectory only (no perturbed\n"
                           "# trajectories) of the tuned scenario " + f.scenario_name + " (hash " + hash + ", every --set applied),\n"
                           "# verdict " + s.rec_check.label() + ". The same check again, inside this results folder:\n"
                           "#   " + f.replay + "\n"
                           "# (more trajectories, e.g. --trajectories 32, is a stronger check than the one recorded).\n";
  f.gains_text = head + gains_yaml(std::string(to_string(s.scenario.controller.type)), r.gains, src);
  f.scenario_text = "# The scenario the tuner evaluated and verified (" + s.scenario.source + ", every --set applied).\n" +
                    scenario_yaml(s.scenario) + "\n";
  return f;
}

/// The recommendation of one setting: the record, its rule and the verifier's check.
nlohmann::json recommendation_json(const TuningSetting& s, const SettingFiles& f) {
  nlohmann::json rec = record_json(s.run.records[s.recommended]);
  rec["rule"] = s.run.recommendation_rule;
  rec["at_bound"] = s.run.at_bound;
  rec["verifier"] = check_json(s.rec_check);
  rec["verifier"]["integrator"] = "accurate";
  rec["verifier"]["trajectories"] = "nominal only";
  const bool written = s.run.records[s.recommended].ok();  // no files when every evaluation failed
  rec["verifier"]["replay"] = written ? nlohmann::json(f.replay) : nlohmann::json(nullptr);
  rec["verifier"]["gains_file"] = written ? nlohmann::json(f.gains_name) : nlohmann::json(nullptr);
  rec["verifier"]["scenario_file"] = written ? nlohmann::json(f.scenario_name) : nlohmann::json(nullptr);
  if (!written) rec["none_simulated"] = true;
  return rec;
}

/// summary.json's entry of one setting.
nlohmann::json setting_json(const TuningSetting& s, const ReportInputs& in, const SettingFiles& f) {
  const ObjectiveSpec& spec = in.spec;
  nlohmann::json j;
  j["sensors"] = s.label;
  j["scenario"] = {{"name", s.scenario.name}, {"source", s.scenario.source}, {"hash", scenario_hash(s.scenario)}};
  j["stages"] = stages_json(s.run.stages);
  j["evaluation"] = {{"integrator", "fast"}, {"duration_s", s.eval_duration_s}, {"whole_reference_cycles", s.cycles},
                     {"phases", in.phases}, {"final_check", "accurate integrator + verifier, nominal trajectory"}};
  if (s.robust) {
    nlohmann::json mem = nlohmann::json::array();
    for (const RobustMember& m : s.robust->members) mem.push_back(m.name);
    j["robust"] = {{"file", s.robust->path}, {"aggregate", s.robust->aggregate}, {"members", mem},
                   {"note", "metrics of every evaluation are the " + s.robust->aggregate + " over the members; the verifier checks the nominal scenario"}};
  }
  j["recommendation"] = recommendation_json(s, f);
  j["no_verified_candidate"] = spec.require_verified && !s.verified_found;
  if (spec.require_verified) {
    // Which checks the candidates failed (fast-trace verdicts of the search).
    long judged = 0;
    const std::map<std::string, long> counts = failed_check_counts(s.run.records, judged);
    j["candidates_judged"] = judged;
    j["failed_checks_over_candidates"] = counts;
  }
  const TuningRun& run = s.run;
  j["best_objective"] = record_json(run.records[run.best]);
  j["any_feasible"] = run.any_feasible;
  j["knee"] = run.front.empty() ? nlohmann::json(nullptr) : record_json(run.records[run.knee]);
  j["pareto_front_size"] = run.front.size();
  j["hypervolume"] = hypervolume_json(run);
  j["paper_point"] = paper_point_json(s);
  j["knee_space"] = run.knee_space;
  j["paper_point"]["moves"] = rows_json(run.paper_moves);
  j["paper_point"]["best_at_its_tracking"] = run.same_track == Engine::npos ? nlohmann::json(nullptr) : record_json(run.records[run.same_track]);
  j["paper_point"]["best_at_its_chatter"] = run.same_chatter == Engine::npos ? nlohmann::json(nullptr) : record_json(run.records[run.same_chatter]);
  j["paper_point"]["verifier"] = check_json(s.ref_check);
  j["sensitivity"] = rows_json(run.sensitivity);
  j["sensitivity_rounds"] = run.sensitivity_rounds;
  j["sensitivity_at_recommendation"] = run.sensitivity_at_recommendation;
  j["sensitivity_record_gains"] = run.sensitivity_record == Engine::npos ? nlohmann::json(nullptr)
                                                                         : gains_json(run.records[run.sensitivity_record].gains);
  j["notes"] = run.notes;
  j["evaluations"] = run.records.size();
  j["time_limited"] = run.time_limited;
  return j;
}

/// Everything that depends on how the run went (time, threads, resume) is here, and only here.
nlohmann::json timing_json(const std::vector<TuningSetting>& settings, const ReportInputs& in) {
  long total_evals = 0, total_sims = 0, total_reused = 0;
  for (const TuningSetting& s : settings) {
    total_reused += s.run.reused;
    if (s.run.records.empty()) continue;
    total_evals += static_cast<long>(s.run.records.size());
    total_sims += s.run.simulations;
  }
  return {{"wall_s", in.wall_s}, {"evaluations", total_evals}, {"simulations", total_sims}, {"reused_from_resume", total_reused},
          {"evaluations_per_s", in.wall_s > 0 ? total_sims / in.wall_s : 0.0}, {"threads", in.threads}};
}

}  // namespace

void stream_evaluations_csv(const std::vector<TuningSetting>& settings, const std::function<void(std::string_view)>& put) {
  const RecordShape shape{settings[0].scenario.joints(), robot_model(settings[0].scenario).task_dim()};
  std::vector<std::pair<const RecordStore*, std::size_t>> rows;
  for (const TuningSetting& s : settings)
    for (std::size_t i = 0; i < s.run.records.size(); ++i) rows.emplace_back(&s.run.records, i);
  stream_rows_csv(rows.size(), shape, [&](std::size_t k, std::string& out) { out += rows[k].first->row(rows[k].second); }, put);
}

TuningReport tuning_report(const std::vector<TuningSetting>& settings, const ReportInputs& in) {
  const int joints = settings[0].scenario.joints();
  const RecordShape shape{joints, robot_model(settings[0].scenario).task_dim()};
  nlohmann::json summary = summary_head(in);
  nlohmann::json sets_j = nlohmann::json::array();
  StudyRows rows;
  TuningReport out;
  std::vector<std::pair<std::string, std::string>> setting_texts;  // per setting: recommended gains and the tuned scenario
  for (const TuningSetting& s : settings) {
    if (s.run.records.empty()) continue;
    rows.add(s);
    const SettingFiles f = setting_files(s, in, settings.size() > 1);
    sets_j.push_back(setting_json(s, in, f));
    if (!s.run.records[s.recommended].ok()) continue;  // every evaluation failed: no gains to recommend
    setting_texts.emplace_back(f.gains_name, f.gains_text);
    setting_texts.emplace_back(f.scenario_name, f.scenario_text);
    out.replays.emplace_back(s.label, f.replay);
  }
  summary["settings"] = sets_j;
  summary["timing"] = timing_json(settings, in);
  Fnv1a digest;  // of evaluations.csv as the folder will hold it: a changed or foreign record file is refused by --resume
  stream_evaluations_csv(settings, [&](std::string_view piece) { digest.add(piece); });
  summary["evaluations_fnv1a"] = digest.hex();
  // evaluations.csv is streamed (stream_rows_csv, from the record files) into the folder.
  out.files = {{"pareto.csv", records_csv(rows.front, shape, {"knee", "recommended", "paper"}, rows.front_extra)},
               {"sweep_gamma.csv", records_csv(rows.sweep_gamma, shape, {"curve_epsilon"}, rows.sweep_gamma_extra)},
               {"sweep_epsilon.csv", records_csv(rows.sweep_epsilon, shape, {"curve_gamma"}, rows.sweep_epsilon_extra)},
               {"grid_gamma_epsilon.csv", records_csv(rows.grid, shape)},
               {"summary.json", summary.dump(2) + "\n"}};
  out.files.insert(out.files.end(), setting_texts.begin(), setting_texts.end());
  for (const auto& [name, content] : setting_texts) out.gains_files.push_back(name);
  return out;
}

}  // namespace switchtune::tuning
