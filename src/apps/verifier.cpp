// verifier: switch-by-switch Lyapunov verification of a candidate gain set.
// Exit codes: 0 VERIFIED, 1 VIOLATED, 2 bad input, 3 a simulation failed,
// 4 cannot write results, 5 INCONCLUSIVE.
#include <CLI/CLI.hpp>

#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <iostream>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "switchtune/io/output.hpp"
#include "switchtune/io/scenario_yaml.hpp"
#include "switchtune/io/strings.hpp"
#include "switchtune/verification/falsify.hpp"
#include "switchtune/io/gains_file.hpp"
#include "switchtune/verification/verifier.hpp"
#include "switchtune/verification/report_json.hpp"

#include "cli.hpp"

using namespace switchtune;
using cli::ExitCode;

namespace {

std::string replay_yaml(const Scenario& sc, const std::string& why, const VerifierOptions& opt) {
  YAML::Emitter e;
  e << to_yaml(sc);
  std::string head = "# " + why + "\n# Replay: simulate THIS_FILE   or   verifier --scenario THIS_FILE --trajectories 0";
  if (opt.bound) {
    head += " --bound ";
    for (std::size_t i = 0; i < opt.bound->size(); ++i) head += (i ? "," : "") + std::to_string((*opt.bound)[i]);
  }
  return head + "\n" + e.c_str() + "\n";
}

// The trajectory that shows a violated check worst.
int worst_for(const VerificationReport& r, Check check) {
  int best = 0;
  double bv = -1e300;
  for (const TrajectoryReport& t : r.trajectories) {
    if (t.status != SimulationStatus::ok) continue;
    double v = -1e300;
    switch (check) {
      case Check::switch_delta_v: v = t.switch_max_dv; break;
      case Check::flow_rise: v = t.flow_max_rise; break;
      case Check::vdot_bound: v = t.vdot_max_excess; break;
      case Check::switch_sequence: v = t.sequence_max_rise; break;
      case Check::mb_ge_bound:
        for (std::size_t i = 0; i < t.bound.size(); ++i) v = std::max(v, t.bound[i] - r.assumptions.mb[i]);
        break;
      case Check::ultimate_bound:
        for (double x : t.ub_excess) v = std::max(v, std::isnan(x) ? 1e300 : x);  // never in the layer: worst
        break;
      case Check::kd_nonnegative:
      case Check::reference_continuity:
      case Check::plant_model_p1_p2:
      case Check::controller_model_p1_p2: v = (t.index == 0) ? 0.0 : -1e300; break;  // not per trajectory: the nominal one
    }
    if (v > bv) bv = v, best = t.index;
  }
  return best;
}

struct Options {
  std::string scenario_path, gains_path, out_dir;
  std::vector<std::string> sets;
  VerifierOptions vo;
  FalsifyOptions fo;
  int falsify_evals = 0;
  bool brief = false, quiet = false;
};

// The command line into `o`. @returns the exit code if the program should stop here.
std::optional<int> parse_options(int argc, char** argv, Options& o) {
  CLI::App app{"Verify the paper's common Lyapunov function across constraint switches for a gain set"};
  VerifierOptions& vo = o.vo;
  std::vector<double> bound;
  app.add_option("--scenario", o.scenario_path, "Scenario YAML (default: the embedded paper scenario)");
  app.add_option("--gains", o.gains_path, "Gains YAML (controller: {type, gamma, epsilon, kd, eta, mb}, source: ...)");
  app.add_option("--set", o.sets, "Override a scenario field (after the gains file): --set controller.gamma=20");
  app.add_option("--trajectories", vo.trajectories, "Perturbed trajectories besides the nominal one")->default_val(32);
  std::string seed = "1";
  app.add_option("--seed", seed, "Seed of the initial-state draws and of the falsification, in [0, 2^64 - 1]")->default_val("1");
  app.add_option("--falsify", o.falsify_evals, "Run an NLopt falsification with this many simulations");
  app.add_option("--mismatch", o.fo.mismatch, "Falsification: plant mass mismatch within +/- this fraction")->default_val(0.0);
  app.add_option("--tol", vo.tol_abs, "Absolute tolerance on V [J]")->default_val(1e-6);
  app.add_option("--tol-rel", vo.tol_rel, "Relative tolerance, times the kinetic part 1/2 z'Mz of V")->default_val(1e-6);
  app.add_option("--bound", bound, "B per joint used in V (default: each run's max |f_i|)")->delimiter(',');
  app.add_option("--box-position", vo.box_position_m, "Initial-state box: +/- offset along the start segment [m]")->default_val(0.02);
  app.add_option("--box-velocity", vo.box_velocity_m_per_s, "Initial-state box: +/- speed along the start segment [m/s]")->default_val(0.05);
  app.add_option("--threads", vo.threads, "Worker threads (0 = all cores); results do not depend on it")->default_val(0);
  app.add_option("--out", o.out_dir, "Results folder, replaced as a whole (default results/<scenario name>/verification)");
  app.add_flag("--brief", o.brief, "Print only the nominal trajectory's table (report.json has all)");
  app.add_flag("--quiet", o.quiet, "Print only the verdict line");
  if (auto rc = cli::parse(app, argc, argv)) return rc;
  if (auto rc = cli::parse_seed("--seed", seed, vo.seed)) return rc;
  if (app.count("--mismatch") && o.falsify_evals == 0)
    return cli::fail(ExitCode::bad_input, "--mismatch: only with --falsify (it sets the falsification's plant mass mismatch)");
  if (!bound.empty()) vo.bound = bound;
  o.fo.evaluations = o.falsify_evals;
  o.fo.seed = vo.seed;
  if (!o.quiet)
    o.fo.progress = [](long done, long budget, double worst) {
      if (done == budget || done % std::max(1L, budget / 10) == 0)
        std::fprintf(stderr, "falsify: %ld/%ld simulations, worst excess over tolerance so far %.4g J\n", done, budget, worst);
    };
  return cli::check_out_not_empty(app, o.out_dir);
}

// The scenario with the gains file and the --set overrides, the options
// checked against it; the results folder (by default from the scenario's
// name) is checked before any work. `gains_source` says where the gains came from.
std::optional<int> load_inputs(Options& o, Scenario& sc, std::string& gains_source) {
  try {
    std::vector<OverrideGroup> groups;
    if (!o.gains_path.empty()) {
      const GainsFile g = load_gains_file(o.gains_path);
      groups.push_back({g.overrides, o.gains_path});
      gains_source = o.gains_path + (g.source.empty() ? "" : " (" + g.source + ")");
    }
    groups.push_back({o.sets, "--set"});
    sc = load_scenario(o.scenario_path, groups);
    std::string why;
    if (!o.vo.IsValid(&why)) throw InputError(why);
    if (o.falsify_evals != 0 && !o.fo.IsValid(&why)) throw InputError(why);
    if (o.vo.bound && o.vo.bound->size() != static_cast<std::size_t>(sc.joints()))
      throw InputError("--bound: needs " + std::to_string(static_cast<std::size_t>(sc.joints())) + " entries (one per joint)");
  } catch (const InputError& e) {
    return cli::fail(ExitCode::bad_input, e.what());
  }
  if (o.out_dir.empty()) o.out_dir = "results/" + sc.name + "/verification";
  return cli::check_output_folder(o.out_dir);  // before any work
}

// The verification itself, with its progress and thread notes on stderr.
std::optional<int> run_verification(const Options& o, const Scenario& sc, VerificationReport& rep) {
  const VerifierOptions& vo = o.vo;
  if (!o.quiet)
    std::fprintf(stderr, "verifier: %d trajectories of %s (accurate integrator, %s threads)...\n", vo.trajectories + 1,
                 sc.name.c_str(), vo.threads ? std::to_string(vo.threads).c_str() : "all");
  try {
    rep = verify(sc, vo);
  } catch (const InputError& e) {
    return cli::fail(ExitCode::bad_input, e.what());
  }
  if (rep.threads_started < rep.threads_asked)
    std::fprintf(stderr, "verifier: warning: %d of %d worker threads could be started (a process thread or memory limit); "
                 "the started ones did the work, the results are the same\n", rep.threads_started, rep.threads_asked);
  return std::nullopt;
}

using Files = std::vector<std::pair<std::string, std::string>>;  // name, content

// One replayable counterexample-CHECK.yaml per violated check (its worst
// trajectory), each named in report.json's "counterexamples".
void add_counterexamples(const Scenario& sc, const VerificationReport& rep, const VerifierOptions& vo, nlohmann::json& j,
                         Files& files) {
  for (const Check id : rep.violated_checks) {
    const std::string check(to_string(id));
    const int w = worst_for(rep, id);
    Scenario cx = with_initial(sc, rep.trajectories[w].initial);
    cx.name = sc.name + "-" + check;
    const std::string file = "counterexample-" + check + ".yaml";
    files.emplace_back(file, replay_yaml(cx, "verifier counterexample for check '" + check + "' (trajectory " +
                                                 std::to_string(w) + " of " + sc.source + ")", vo));
    j["counterexamples"][check] = {{"file", file}, {"trajectory", w}};
  }
}

// --falsify: the search's state and the line it prints.
struct Falsification {
  std::string text;
  std::atomic<bool> stop{false};
  std::atomic<int> signal{0};
};

// The falsification: report.json's "falsification", falsified.yaml, and the
// printed line; a violation found turns a VERIFIED exit code into 1.
std::optional<int> run_falsification(Options& o, const Scenario& sc, nlohmann::json& j, Files& files, Falsification& f,
                                     ExitCode& rc) {
  FalsifyOptions& fo = o.fo;
  try {
    // SIGINT/SIGTERM during the search: stop it, write what was found (marked interrupted), exit 130/143.
    fo.stop = &f.stop;
    defer_termination(&f.stop, &f.signal);
    const FalsifyResult fr = falsify(sc, o.vo, fo);
    defer_termination(nullptr, nullptr);
    const bool found = fr.worst_score > 0.0;  // excess over the verifier's own tolerance
    j["falsification"] = {{"simulations", fr.simulations},
                          {"simulation_failures", fr.simulation_failures},
                          {"worst_score", fr.worst_score},
                          {"nominal_score", fr.score_nominal},
                          {"violation_found", found},
                          {"worst_initial", {{"q_rad", fr.worst.q_rad}, {"dq_rad_per_s", fr.worst.dq_rad_per_s}, {"bhat0", fr.worst.bhat0}}},
                          {"mass_scale", fr.mass_scale},
                          {"noise_seed", fr.noise_seed},
                          {"algorithms", fr.global_algorithm + " then " + fr.local_algorithm},
                          {"termination", fr.termination},
                          {"seed", fo.seed},
                          {"wall_time_s", fr.wall_time_s},
                          {"interrupted", fr.interrupted},
                          {"file", "falsified.yaml"}};
    files.emplace_back("falsified.yaml", replay_yaml(fr.worst_scenario, "worst case found by verifier --falsify " +
                                                                            std::to_string(o.falsify_evals) + " (score " +
                                                                            std::to_string(fr.worst_score) + " J over tolerance)", o.vo));
    char b[512];
    std::snprintf(b, sizeof b,
                  "falsification%s: %ld simulations (%d failed), worst excess over tolerance %.4g J (nominal %.4g J) -> %s; written to "
                  "falsified.yaml\n",
                  fr.interrupted ? " (interrupted)" : "", fr.simulations, fr.simulation_failures, fr.worst_score, fr.score_nominal,
                  found ? "VIOLATION FOUND" : "no violation above tolerance");
    f.text = b;
    if (found && rc == ExitCode::ok) rc = ExitCode::negative_verdict;
  } catch (const InputError& e) {
    return cli::fail(ExitCode::bad_input, e.what());
  }
  return std::nullopt;
}

// The verdict line (--quiet) or the whole text, then a failed trajectory's error.
void print_results(const Options& o, const Scenario& sc, const VerificationReport& rep, const Falsification& f, const Files& files) {
  const std::string text = report_text(sc, rep, !o.brief);
  if (o.quiet) std::cout << text.substr(0, text.find('\n')) << "\n";
  else std::cout << text << f.text << "wrote " << o.out_dir << "/{report.json,switches.csv"
                 << (files.size() > 2 ? ",counterexample-*.yaml" : "") << "}\n";
  if (rep.simulation_failed) {
    const TrajectoryReport& t = rep.trajectories[rep.failed_trajectory];
    std::cerr << "error: trajectory " << t.index << " failed: " << printable(t.message) << "\n";
  }
}

int run_main(int argc, char** argv) {
  install_termination_cleanup();  // SIGINT/SIGTERM: no temporary left behind, exit 130/143
  Options o;
  if (auto rc = parse_options(argc, argv, o)) return *rc;
  Scenario sc;
  std::string gains_source = "scenario";
  if (auto rc = load_inputs(o, sc, gains_source)) return *rc;
  VerificationReport rep;
  if (auto rc = run_verification(o, sc, rep)) return *rc;
  nlohmann::json j = report_json(sc, rep);
  j["gains_source"] = gains_source;
  Files files;
  add_counterexamples(sc, rep, o.vo, j, files);
  ExitCode rc = rep.verdict == Verdict::verified ? ExitCode::ok
                : rep.verdict == Verdict::violated ? ExitCode::negative_verdict
                                                   : ExitCode::incomplete;
  if (rep.simulation_failed) rc = ExitCode::simulation_failed;
  Falsification f;
  if (o.falsify_evals > 0)
    if (auto bad = run_falsification(o, sc, j, files, f, rc)) return *bad;
  files.emplace_back("report.json", j.dump(2) + "\n");
  files.emplace_back("switches.csv", switches_csv(rep));
  try {
    write_results_folder(o.out_dir, files);
  } catch (const std::exception& e) {
    return cli::fail(ExitCode::cannot_write, e.what());
  }
  print_results(o, sc, rep, f, files);
  if (f.stop.load()) {
    std::cerr << "verifier: interrupted; the falsification's findings so far are written (report.json: falsification.interrupted = true)\n";
    return cli::signal_code(f.signal.load() ? f.signal.load() : SIGINT);
  }
  return cli::code(rc);
}

}  // namespace

int main(int argc, char** argv) { return switchtune::guarded_main("verifier", argc, argv, run_main); }
