// tuner: recommended gains that trade tracking against chattering (SPEC section 7).
// Exit codes (cli.hpp, README): 0 done; 1 --require verified and no candidate
// verified (results still written); 2 bad input (nothing written); 3 the
// reference gains did not simulate; 4 cannot write results (or the record file
// beside them); 130/143 interrupted (everything found so far written).
#include <CLI/CLI.hpp>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <iostream>
#include <memory>

#include "switchtune/io/output.hpp"
#include "switchtune/io/scenario.hpp"
#include "switchtune/io/strings.hpp"
#include "switchtune/tuning/options.hpp"
#include "switchtune/tuning/plots.hpp"
#include "switchtune/tuning/report.hpp"
#include "switchtune/tuning/robust_set.hpp"
#include "switchtune/tuning/tuner.hpp"
#include "switchtune/verification/verifier.hpp"

#include "cli.hpp"

using namespace switchtune;
using namespace switchtune::tuning;
using cli::ExitCode;

namespace {

std::atomic<bool> g_stop{false};
std::atomic<int> g_signal{0};
extern "C" void on_sigint(int sig) {
  g_signal.store(sig);
  g_stop.store(true);
}

/// The verifier on the nominal trajectory with the accurate integrator.
VerifierCheck verify_gains(const Scenario& base, const Gains& g) {
  Scenario sc = base;
  sc.controller = g.apply_to(sc.controller);
  sc.simulation.integrator.kind = IntegratorKind::accurate;
  VerifierOptions vo;
  vo.trajectories = 0;
  VerifierCheck c;
  try {
    const VerificationReport rep = verify(sc, vo);
    c.verdict = rep.verdict;
    c.failed = rep.violated_checks;
    c.robust_active = rep.robust.active;
    for (const auto& n : rep.notes) c.error += (c.error.empty() ? "" : "; ") + n;
  } catch (const std::exception& e) {
    c.verdict = Verdict::inconclusive;
    c.error = e.what();
  }
  return c;
}

void add_options(CLI::App& app, TunerRequest& r) {
  app.add_option("scenario", r.scenario_path, "Scenario YAML (default: the embedded paper scenario)");
  app.add_option("--tune", r.tune_list, "Parameters to tune (gamma,epsilon,kd,eta,mb or mb1,mb2)");
  app.add_option("--fix", r.fixes, "Fix a parameter: --fix kd=30");
  app.add_option("--bounds", r.bounds, "Bounds: --bounds gamma=1:100");
  app.add_option("--objective", r.objective, "weighted | constrained");
  app.add_option("--weights", r.weights, "Weights of the weighted objective: track=1,chatter=1 (given: recommend the best objective)");
  app.add_option("--chatter-metric", r.chatter_metric, "tv_tau | hf_power_share (switch_rate is reported, not optimised)");
  app.add_option("--max-track", r.max_track, "Tracking bound: mean settled RMS joint error [rad]");
  app.add_option("--max-torque", r.max_torque, "Hard constraint: max |tau_i| [N m]");
  app.add_option("--robust", r.robust, "Scenario set YAML: evaluate every candidate on its members, by mean or worst case");
  app.add_option("--require", r.require, "'verified': the verifier's verdict is a hard constraint");
  app.add_option("--max-evals", r.max_evals, "Search budget (distinct evaluations of global + local + Ceres + MOEA + epsilon-constraint; default 600, 450 with --paper-study)");
  app.add_option("--time-limit", r.time_limit, "Wall-time limit for the whole run [s] (0 = none)");
  app.add_option("--algorithm", r.algorithm, "Global NLopt algorithm: GN_DIRECT_L | GN_CRS2_LM | GN_ISRES");
  app.add_option("--local-algorithm", r.local_alg, "Local NLopt algorithm: LN_BOBYQA | LN_SBPLX | LN_COBYLA");
  app.add_option("--moea", r.moea, "Multi-objective stage (pagmo2) for the Pareto front: nsga2 | moead | nspso | none");
  app.add_option("--moea-population", r.moea_population, "Population of the multi-objective stage (NSGA-II: a multiple of 4)");
  app.add_option("--seed", r.seed_text, "Seed in [0, 2^64 - 1] (same seed, same files at any --threads)");
  app.add_option("--threads", r.threads, "Worker threads (0 = all cores)");
  app.add_option("--phases", r.phases, "Reference phase offsets averaged per evaluation (docs/evaluation.md)");
  app.add_option("--grid", r.grid_n, "gamma-epsilon grid size per axis (default 20; 10 with --paper-study)");
  app.add_option("--sweep", r.sweep_n, "Points per sweep curve");
  app.add_option("--set", r.sets, "Override a scenario field: --set controller.kd=40");
  app.add_option("--resume", r.resume_dir, "Continue from DIR/evaluations.csv (same scenario, parameters and seed)");
  app.add_option("--out", r.out_dir, "Output folder (default results/<scenario>/tuning, or results/paper-study/tuning)");
  app.add_flag("--paper-study", r.paper_study, "The paper's own tuning: gamma and epsilon only, ideal sensors and 20-bit encoders");
  app.add_flag("--quick", r.quick, "Small budget and grid (first contact, tests)");
  app.add_flag("--no-plots", r.no_plots, "Do not draw figures");
}

/// Under --require verified: the verifier's checks on each candidate's fast trace.
void verdict_on_fast_trace(const Scenario& scenario, TunerOptions& o) {
  o.verdict = [sys_sc = scenario](const Evaluation& e, const Gains& g, EvalRecord& r) {
    Scenario sc = sys_sc;
    sc.controller = g.apply_to(sc.controller);
    const SystemModel sys = build_system(sc);
    Trace tr = *e.trace;
    VerificationReport rep;
    rep.trajectories.push_back(check_lyapunov(sys, sc.simulation, sc.metrics, tr, VerifierOptions{}));
    assess(sys, sc.controller, rep);
    r.verdict = rep.verdict;
    r.failed_checks = rep.violated_checks;
  };
}

/// The verifier (accurate integrator) on the recommendation and on the paper's
/// gains; under --require verified, the next best candidates until one verifies.
void verify_recommendation(TuningSetting& s, bool require_verified) {
  std::fprintf(stderr, "tuner [%s] verifying the recommendation and the paper's gains (accurate integrator)...\n", s.label.c_str());
  s.recommended = s.run.recommended;
  s.rec_check = verify_gains(s.scenario, s.run.records[s.recommended].gains);
  s.ref_check = verify_gains(s.scenario, s.run.records[s.run.reference].gains);
  s.verified_found = s.rec_check.verdict == Verdict::verified;
  if (!require_verified || s.verified_found) return;
  // Try the next best candidates the fast trace called verified.
  for (std::size_t i : next_candidates(s.run, s.recommended, 5)) {
    const VerifierCheck c = verify_gains(s.scenario, s.run.records[i].gains);
    if (c.verdict == Verdict::verified) {
      s.recommended = i, s.rec_check = c, s.verified_found = true;
      return;
    }
  }
}

/// Every setting's search and checks. @returns the exit code so far (ok,
/// negative_verdict, simulation_failed), or a final one (bad_input, cannot_write) in `stop_code`.
int run_settings(TunerSetup& setup, std::optional<int>& stop_code) {
  const bool tty = isatty(fileno(stderr));
  int rc = cli::code(ExitCode::ok);
  for (TuningSetting& s : setup.settings) {
    TunerOptions o = setup.base;
    o.sensors = s.label;
    o.progress = progress_printer(stderr, s.label, tty);
    if (setup.base.objective.require_verified) verdict_on_fast_trace(s.scenario, o);
    try {
      s.run = run_setting(s, o);
    } catch (const InputError& e) {
      if (tty) std::cerr << "\n";
      stop_code = cli::fail(ExitCode::bad_input, e.what());
      return rc;
    } catch (const RecordFileError& e) {
      if (tty) std::cerr << "\n";
      stop_code = cli::fail(ExitCode::cannot_write, e.what());
      return rc;
    }
    if (tty) std::fprintf(stderr, "\n");
    if (s.run.threads_started > 0)
      std::fprintf(stderr, "tuner [%s] warning: %d of %d worker threads could be started (a process thread or memory limit); "
                   "the started ones did the work, the results are the same\n", s.label.c_str(), s.run.threads_started, s.run.threads_asked);
    if (!s.run.records[s.run.reference].ok()) {
      std::cerr << "error: " << printable(s.scenario.source + ": the scenario's own gains did not simulate: " + s.run.records[s.run.reference].reason)
                << "\n";
      rc = cli::code(ExitCode::simulation_failed);
    }
    verify_recommendation(s, setup.base.objective.require_verified);
    if (setup.base.objective.require_verified && !s.verified_found) rc = std::max(rc, cli::code(ExitCode::negative_verdict));
    if (!s.run.records[s.recommended].ok()) {  // every in-space evaluation failed: nothing to recommend
      std::cerr << "error: " << printable(s.scenario.source + ": [" + s.label + "] no gain set in the search space simulated (" +
                                          std::to_string(s.run.records.size()) + " evaluations; e.g. " +
                                          s.run.records[s.recommended].reason +
                                          "): nothing is recommended and no recommended_gains file is written; "
                                          "change --bounds (evaluations.csv has every failure)")
                << "\n";
      rc = std::max(rc, cli::code(ExitCode::simulation_failed));
    }
    if (g_stop.load()) break;
  }
  return rc;
}

/// evaluations.csv (streamed from the record files), the report's files and
/// the figures, into a folder that then replaces the results folder whole.
void write_results(const TunerSetup& setup, const TuningReport& report, bool no_plots) {
  const std::vector<TuningSetting>& settings = setup.settings;
  ResultsFolder folder(setup.out_dir);
  folder.write_streamed("evaluations.csv", [&](const ResultsFolder::PieceWriter& put) { stream_evaluations_csv(settings, put); });
  for (const auto& [name, content] : report.files) folder.write(name, content);
  if (!no_plots) {
    std::string msg;
    if (!draw_tuning_plots(folder.staging(), plot_spec(settings), &msg)) std::cerr << "warning: " << printable(msg) << "\n";
  }
  folder.commit();
}

int run_main(int argc, char** argv) {
  CLI::App app{"Tune gamma, epsilon, kd, eta, MB: tracking vs chattering, Pareto front, verifier-checked recommendation"};
  TunerRequest req;
  add_options(app, req);
  if (auto rc = cli::parse(app, argc, argv)) return *rc;
  if (auto rc = cli::parse_seed("--seed", req.seed_text, req.seed)) return *rc;
  req.given_tune = app.count("--tune") > 0, req.given_max_evals = app.count("--max-evals") > 0, req.given_grid = app.count("--grid") > 0,
  req.given_sweep = app.count("--sweep") > 0, req.given_max_track = app.count("--max-track") > 0,
  req.given_max_torque = app.count("--max-torque") > 0, req.given_out = app.count("--out") > 0;
  TunerSetup setup;
  try {
    if (req.given_out && req.out_dir.empty())
      throw InputError("--out: empty path: name a folder, or leave --out out for the default results/<scenario>/tuning");
    setup = prepare_tuning(req, &g_stop);
    // Can the folder be written (and replaced as a whole)? Check before any work.
    // The evaluations are kept in an unlinked file (RecordStore) beside the
    // results, on the disk they go to: the nearest existing folder above --out.
    try {
      setup.base.record_dir = check_results_folder(setup.out_dir);
    } catch (const std::exception& e) {
      return cli::fail(ExitCode::cannot_write, std::string("--out: ") + e.what());
    }
  } catch (const InputError& e) {
    return cli::fail(ExitCode::bad_input, e.what());
  }
  std::signal(SIGINT, on_sigint);
  std::signal(SIGTERM, on_sigint);
  const auto wall0 = std::chrono::steady_clock::now();
  std::optional<int> stop_code;
  const int rc = run_settings(setup, stop_code);
  if (stop_code) return *stop_code;
  ReportInputs in{SWITCHTUNE_VERSION, req.objective, req.chatter_metric, setup.base.objective, req.seed, req.phases, req.threads,
                  setup.resume_key, g_stop.load(), std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count()};
  const TuningReport report = tuning_report(setup.settings, in);
  try {
    write_results(setup, report, req.no_plots);
  } catch (const std::exception& e) {
    return cli::fail(ExitCode::cannot_write, e.what());
  }
  print_results(stdout, setup.settings, report, setup.out_dir, setup.base.objective.require_verified, req.no_plots);
  if (g_stop.load()) {
    std::fprintf(stderr, "tuner: interrupted; everything found so far is written (summary.json: interrupted = true)\n");
    return cli::signal_code(g_signal.load() ? g_signal.load() : SIGINT);  // 130 for SIGINT, 143 for SIGTERM
  }
  return rc;
}

/// The record file can also fail after the search, when a record is read back
/// (an I/O error): that is exit 4 as well, with nothing written.
int run_main_records(int argc, char** argv) {
  try {
    return run_main(argc, argv);
  } catch (const RecordFileError& e) {
    return cli::fail(ExitCode::cannot_write, e.what());
  }
}

}  // namespace

int main(int argc, char** argv) { return switchtune::guarded_main("tuner", argc, argv, run_main_records); }
