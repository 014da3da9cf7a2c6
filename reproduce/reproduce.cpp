// reproduce: one command regenerates the paper's simulation, its figures, the
// verifier's findings, the paper's gamma-epsilon tuning and a report.
// It runs the sibling programs (simulate, verifier, tuner) into DIR, draws the
// figures with gnuplot from their CSV files, and writes report.md and a
// self-contained report.html whose every number is read from those files.
// Exit codes: 0 done; 2 bad input; 4 DIR cannot be written (before any work);
// 5 a sub-run failed or its summary is unreadable (the report says which and
// why; the rest is produced);
// 6 gnuplot is missing (data files and the report are written, figures not).
#include <CLI/CLI.hpp>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <memory>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include "cli.hpp"
#include "figures.hpp"
#include "summaries.hpp"
#include "switchtune/io/output.hpp"
#include "switchtune/io/scenario.hpp"
#include "switchtune/io/plot.hpp"
#include "switchtune/io/strings.hpp"

using namespace switchtune;
using namespace switchtune::reproduce;
namespace fs = std::filesystem;
using cli::ExitCode;

namespace {

std::string q(const std::string& s) { return shell_quote(s); }

std::string fmt(double v, int digits = 4) {
  if (!std::isfinite(v)) return "n/a";
  char b[64];
  std::snprintf(b, sizeof b, "%.*g", digits, v);
  return b;
}
std::string pair(const std::vector<double>& a, int digits = 4) {
  std::string s = "(";
  for (std::size_t i = 0; i < a.size(); ++i) s += (i ? ", " : "") + fmt(a[i], digits);
  return s + ")";
}

struct SubRun {
  std::string what, command;
  int rc = -1;
  bool ok = false;
  std::string error;          // last stderr line on failure
  std::string summary_error;  // its summary file is there but unreadable (SummaryError)
  double wall_s = 0.0;
};

// SIGINT/SIGTERM: set by the handler (install_termination_cleanup + defer_termination);
// the run stops at the next safe point, ends the sub-run in progress and leaves
// the results folder as it was.
std::atomic<bool> g_stop{false};
std::atomic<int> g_signal{0};

/// Runs `sh -c 'exec CMD >LOG.out 2>LOG.err'` and waits; on a stop request the
/// sub-run is sent SIGTERM and waited for.
int run_shell(const std::string& cmd) {
  const std::string line = "exec " + cmd;
  const char* argv[] = {"/bin/sh", "-c", line.c_str(), nullptr};
  pid_t pid = 0;
  if (posix_spawn(&pid, "/bin/sh", nullptr, nullptr, const_cast<char* const*>(argv), environ) != 0) return -1;
  bool killed = false;
  for (;;) {
    int st = 0;
    const pid_t w = waitpid(pid, &st, 0);
    if (w == pid) return st;
    if (w < 0 && errno != EINTR) return -1;
    if (g_stop.load() && !killed) {
      kill(pid, SIGTERM);
      killed = true;
    }
  }
}

SubRun run(const std::string& what, const std::string& cmd, const std::string& log, const std::vector<int>& ok_codes,
           const std::string& shown) {
  SubRun r;
  r.what = what;
  r.command = shown;
  if (g_stop.load()) return r;
  std::fprintf(stderr, "reproduce: %s ...\n", what.c_str());
  const auto t0 = std::chrono::steady_clock::now();
  const int st = run_shell(cmd + " >" + q(log + ".out") + " 2>" + q(log + ".err"));
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.rc = st >= 0 && WIFEXITED(st) ? WEXITSTATUS(st) : 128 + (st >= 0 && WIFSIGNALED(st) ? WTERMSIG(st) : 0);
  if (r.rc == 130 || r.rc == 143) {
    // Interrupted with the terminal's Ctrl-C (the sub-run got it too) or by us.
    if (!g_stop.load()) g_signal.store(r.rc - 128);
    g_stop.store(true);
  }
  r.ok = std::find(ok_codes.begin(), ok_codes.end(), r.rc) != ok_codes.end();
  if (!r.ok) {
    std::ifstream in(log + ".err");
    for (std::string line; std::getline(in, line);)
      if (!line.empty()) r.error = line;
    std::fprintf(stderr, "reproduce: %s FAILED (exit %d): %s\n", what.c_str(), r.rc, printable(r.error).c_str());
  }
  return r;
}

std::string base64(const std::string& in) {
  static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((in.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const unsigned v = (static_cast<unsigned char>(in[i]) << 16) | (static_cast<unsigned char>(in[i + 1]) << 8) | static_cast<unsigned char>(in[i + 2]);
    out += t[(v >> 18) & 63], out += t[(v >> 12) & 63], out += t[(v >> 6) & 63], out += t[v & 63];
  }
  if (i + 1 == in.size()) {
    const unsigned v = static_cast<unsigned char>(in[i]) << 16;
    out += t[(v >> 18) & 63], out += t[(v >> 12) & 63], out += "==";
  } else if (i + 2 == in.size()) {
    const unsigned v = (static_cast<unsigned char>(in[i]) << 16) | (static_cast<unsigned char>(in[i + 1]) << 8);
    out += t[(v >> 18) & 63], out += t[(v >> 12) & 63], out += t[(v >> 6) & 63], out += '=';
  }
  return out;
}

std::string html_escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '<') o += "&lt;";
    else if (c == '>') o += "&gt;";
    else if (c == '&') o += "&amp;";
    else o += c;
  }
  return o;
}

/// The report, built once and rendered as markdown and as HTML.
class Report {
 public:
  void h(int level, const std::string& t) {
    md_ += std::string(level, '#') + " " + t + "\n\n";
    html_ += "<h" + std::to_string(level) + ">" + html_escape(t) + "</h" + std::to_string(level) + ">\n";
  }
  void p(const std::string& t) {
    md_ += t + "\n\n";
    html_ += "<p>" + inline_html(t) + "</p>\n";
  }
  void code(const std::string& t) {
    md_ += "```\n" + t + "\n```\n\n";
    html_ += "<pre>" + html_escape(t) + "</pre>\n";
  }
  void table(const std::vector<std::string>& head, const std::vector<std::vector<std::string>>& rows) {
    md_ += "|";
    for (const auto& c : head) md_ += " " + c + " |";
    md_ += "\n|";
    for (std::size_t k = 0; k < head.size(); ++k) md_ += "---|";
    md_ += "\n";
    html_ += "<table><tr>";
    for (const auto& c : head) html_ += "<th>" + inline_html(c) + "</th>";
    html_ += "</tr>\n";
    for (const auto& r : rows) {
      md_ += "|";
      html_ += "<tr>";
      for (const auto& c : r) md_ += " " + c + " |", html_ += "<td>" + inline_html(c) + "</td>";
      md_ += "\n";
      html_ += "</tr>\n";
    }
    md_ += "\n";
    html_ += "</table>\n";
  }
  /// A figure: `rel` relative to the report; `abs` its path, for embedding.
  void figure(const std::string& rel, const std::string& abs, const std::string& caption) {
    md_ += "![" + caption + "](" + rel + ")\n\n*" + caption + "*\n\n";
    std::string data;
    try {
      data = read_file(abs);
    } catch (const std::exception&) {
      html_ += "<p><em>missing figure " + html_escape(rel) + "</em></p>\n";
      return;
    }
    html_ += "<figure><img alt=\"" + html_escape(caption) + "\" src=\"data:image/png;base64," + base64(data) + "\"><figcaption>" +
             html_escape(caption) + "</figcaption></figure>\n";
  }
  std::string markdown() const { return md_; }
  std::string html(const std::string& title) const {
    return "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>" + html_escape(title) +
           "</title>\n<style>body{font-family:sans-serif;max-width:1100px;margin:2em auto;line-height:1.4}"
           "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;padding:3px 8px;text-align:left}"
           "img{max-width:100%}pre{background:#f4f4f4;padding:8px;overflow-x:auto}figure{margin:1.5em 0}</style>\n"
           "<script>window.addEventListener('load',function(){document.querySelectorAll('img').forEach(function(i){"
           "i.setAttribute('data-natural-width',i.naturalWidth);i.setAttribute('data-natural-height',i.naturalHeight);});"
           "document.body.setAttribute('data-loaded','1');});</script>\n</head><body>\n" +
           html_ + "</body></html>\n";
  }

 private:
  static std::string inline_html(const std::string& t) {
    // `code` and **bold** only.
    std::string o, s = html_escape(t);
    bool code = false, bold = false;
    for (std::size_t i = 0; i < s.size(); ++i) {
      if (s[i] == '\\' && i + 1 < s.size() && s[i + 1] == '|') {  // markdown's escaped table bar
        o += '|';
        ++i;
      } else if (s[i] == '`') {
        o += code ? "</code>" : "<code>";
        code = !code;
      } else if (!code && s.compare(i, 2, "**") == 0) {
        o += bold ? "</b>" : "<b>";
        bold = !bold;
        ++i;
      } else {
        o += s[i];
      }
    }
    return o;
  }
  std::string md_, html_;
};

std::string joined(const std::vector<std::string>& items) {
  std::string s;
  for (const std::string& x : items) s += (s.empty() ? "" : ", ") + x;
  return s;
}

struct Options {
  std::string out = "results/reproduce";
  bool quick = false;
  int threads = 0;
};

// The command line. @returns the exit code if the program should stop here.
std::optional<int> parse_options(int argc, char** argv, Options& o) {
  CLI::App app{"Reproduce the paper's simulation, figures, verification and gamma-epsilon tuning, with a report"};
  app.add_option("--out", o.out, "Output folder");
  app.add_flag("--quick", o.quick, "Coarse grid and small budgets (under 30 s)");
  app.add_option("--threads", o.threads, "Worker threads for the verifier and the tuner (0 = all cores)");
  if (auto rc = cli::parse(app, argc, argv)) return rc;
  if (o.threads < 0 || o.threads > 1024)
    return cli::fail(ExitCode::bad_input, "--threads: " + std::to_string(o.threads) + ": must be in [0, 1024]");
  return std::nullopt;
}

// What every phase reads.
struct Context {
  std::string out;     ///< the private folder everything is written into
  std::string target;  ///< the folder it then replaces
  bool quick = false;
  int threads = 0;
  bool have_gnuplot = false;
  /// A command as the report shows it: with the final folder's name.
  std::string shown(std::string c) const {
    for (std::size_t k; (k = c.find(out)) != std::string::npos;) c.replace(k, out.size(), target);
    return c;
  }
};

const std::vector<std::string> kScenarios{"paper", "paper-encoder", "paper-smoothed"};

// simulate and verifier on each scenario, then the tuner's paper study.
std::vector<SubRun> run_programs(const Context& c) {
  const std::string& out = c.out;
  const fs::path bin = fs::read_symlink("/proc/self/exe").parent_path();
  const std::string simulate = (bin / "simulate").string(), verifier = (bin / "verifier").string(), tuner = (bin / "tuner").string();
  const std::string th = std::to_string(c.threads);
  std::vector<SubRun> runs;
  fs::create_directories(out + "/logs");
  fs::create_directories(out + "/scenarios");
  for (const std::string& n : kScenarios) {
    write_files_atomically(out + "/scenarios", {{n + ".yaml", embedded_scenario_yaml(n)}});
    const std::string sc = out + "/scenarios/" + n + ".yaml";
    const std::string sim_cmd = q(simulate) + " " + q(sc) + " --out " + q(out + "/" + n + "/simulation");
    runs.push_back(run("simulate " + n, sim_cmd, out + "/logs/simulate-" + n, {0}, c.shown(sim_cmd)));
    const std::string ver_cmd = q(verifier) + " --scenario " + q(sc) + " --trajectories " + (c.quick ? "0" : "8") + " --threads " + th +
                                " --quiet --out " + q(out + "/" + n + "/verification");
    runs.push_back(run("verifier " + n, ver_cmd, out + "/logs/verifier-" + n, {0, 1, 5}, c.shown(ver_cmd)));
  }
  const std::string tun_cmd = q(tuner) + " --paper-study" + (c.quick ? " --quick" : "") + " --threads " + th + " --out " + q(out + "/tuning") +
                              (c.have_gnuplot ? "" : " --no-plots");
  runs.push_back(run("tuner --paper-study", tun_cmd, out + "/logs/tuner", {0, 1}, c.shown(tun_cmd)));
  return runs;
}

// ----- figures -----

struct Fig {
  std::string name, caption;
};

struct Figures {
  std::string dir;  ///< out/figures
  std::vector<Fig> drawn;
  std::vector<std::string> errors;
  std::optional<Csv> switches;  ///< paper/verification/switches.csv, which the report reads too
};

std::optional<Csv> try_csv(const std::string& path, Figures& f) {
  try {
    return read_csv(path);
  } catch (const std::exception& e) {
    f.errors.push_back(e.what());
    return std::nullopt;
  }
}

void figure(const Context& c, Figures& f, const std::string& name, const std::string& caption, const std::vector<Panel>& panels,
            const std::vector<Marker>& m, const std::vector<Label>& labels = {}) {
  if (!c.have_gnuplot) return;
  std::string msg;
  if (draw(f.dir, name, timeseries_script(name + ".csv", panels, m, labels), 1000, 330 * static_cast<int>(panels.size()) + 60, &msg))
    f.drawn.push_back({name, caption});
  else
    f.errors.push_back(msg);
}

// The paper's Figs. 2 to 8 from the paper scenario's trace.
void paper_figures(const Context& c, const Csv& trace, const std::vector<Marker>& m, Figures& f) {
  auto csv = [&](const std::string& name, const std::vector<std::string>& cols) {
    write_files_atomically(f.dir, {{name + ".csv", extract(trace, cols)}});
  };
  for (int j = 1; j <= 2; ++j) {
    const std::string J = std::to_string(j), name = "fig" + std::to_string(j + 1) + "_link" + J;
    csv(name, {"t", "q" + J, "qd" + J, "dq" + J, "dqd" + J});
    figure(c, f, name, "Fig. " + std::to_string(j + 1) + ": link " + J + " desired vs actual position and velocity (paper scenario, paper gains)",
           {{"Link " + J + " position", "q" + J + " [rad]", {{"qd" + J, "desired", true}, {"q" + J, "actual"}}},
            {"Link " + J + " velocity", "dq" + J + " [rad/s]", {{"dqd" + J, "desired", true}, {"dq" + J, "actual"}}}},
           m);
  }
  csv("fig4_joint_errors", {"t", "e1", "e2"});
  figure(c, f, "fig4_joint_errors", "Fig. 4: joint position errors q~ = q - qd", {{"Joint position errors", "q~ [rad]", {{"e1", "joint 1"}, {"e2", "joint 2"}}}}, m);
  {
    // End-effector errors x - xd, y - yd, computed from the trace's columns.
    std::string e = "t,ex,ey\n";
    for (std::size_t i = 0; i < trace.rows.size(); ++i)
      e += trace.text(i, "t") + "," + number_text(trace.num(i, "x") - trace.num(i, "xd"), 17) + "," + number_text(trace.num(i, "y") - trace.num(i, "yd"), 17) + "\n";
    write_files_atomically(f.dir, {{"fig5_ee_errors.csv", e}});
    figure(c, f, "fig5_ee_errors", "Fig. 5: end-effector errors x - xd and y - yd", {{"End-effector errors", "[m]", {{"ex", "x - xd"}, {"ey", "y - yd"}}}}, m);
  }
  csv("fig6_se", {"t", "se1", "se2"});
  figure(c, f, "fig6_se", "Fig. 6: modified filtered errors s_eps = s - eps sat(s/eps)", {{"Modified filtered errors", "s_eps [rad/s]", {{"se1", "joint 1"}, {"se2", "joint 2"}}}}, m);
  csv("fig7_bhat", {"t", "Bhat1", "Bhat2"});
  figure(c, f, "fig7_bhat", "Fig. 7: adaptive bound estimates B^ per link (projected onto [0, MB])", {{"Adaptive bounds", "B^ [N m]", {{"Bhat1", "link 1"}, {"Bhat2", "link 2"}}}}, m);
  csv("fig8_torques", {"t", "tau1", "tau2"});
  figure(c, f, "fig8_torques", "Fig. 8: joint torques", {{"Torques", "tau [N m]", {{"tau1", "joint 1"}, {"tau2", "joint 2"}}}}, m);
}

// V(t) with every switch's Delta V (impact and reference shares) from the
// verifier, and beside it V(t) with the smoothed reference if that ran.
void lyapunov_figures(const Context& c, const Csv& trace, const std::vector<Marker>& m, const std::optional<Csv>& trace_s,
                      const std::optional<Csv>& events_s, Figures& f) {
  write_files_atomically(f.dir, {{"V_paper.csv", extract(trace, {"t", "V"})}});
  std::vector<Label> labels;
  if (const auto& sw = f.switches)
    for (std::size_t i = 0; i < sw->rows.size(); ++i)
      if (sw->text(i, "trajectory") == "0")
        labels.push_back({sw->num(i, "t") + 0.06, 0.05,
                          "dV " + fmt(sw->num(i, "dV"), 2) + " (imp " + fmt(sw->num(i, "dV_impact"), 2) + ", ref " + fmt(sw->num(i, "dV_reference"), 2) + ")"});
  figure(c, f, "V_paper", "Lyapunov function V(t), paper reference; red lines: switches with their Delta V (impact and reference shares)",
         {{"V(t), paper reference", "V [J]", {{"V", "V"}}}}, m, labels);
  if (trace_s && events_s) {
    write_files_atomically(f.dir, {{"V_smoothed.csv", extract(*trace_s, {"t", "V"})}});
    Panel a{"V(t), paper reference (velocity jumps at the vertices)", "V [J]", {{"V", "paper", false, "V_paper.csv"}}, m};
    Panel b{"V(t), smoothed reference (paper-smoothed.yaml)", "V [J]", {{"V", "smoothed", false, "V_smoothed.csv"}}, markers_of(*events_s)};
    figure(c, f, "V_smoothed_vs_paper", "V(t) with the smoothed reference beside the paper reference", {a, b}, m);
  }
}

Figures draw_figures(const Context& c) {
  Figures f;
  f.dir = c.out + "/figures";
  fs::create_directories(f.dir);
  const auto trace = try_csv(c.out + "/paper/simulation/trace.csv", f);
  const auto events = try_csv(c.out + "/paper/simulation/events.csv", f);
  const auto trace_s = try_csv(c.out + "/paper-smoothed/simulation/trace.csv", f);
  const auto events_s = try_csv(c.out + "/paper-smoothed/simulation/events.csv", f);
  f.switches = try_csv(c.out + "/paper/verification/switches.csv", f);
  if (trace && events) {
    const std::vector<Marker> m = markers_of(*events);
    paper_figures(c, *trace, m, f);
    lyapunov_figures(c, *trace, m, trace_s, events_s, f);
  }
  return f;
}

// ----- the sub-runs' summaries -----

/// The summaries the report reads; nullopt where a sub-run wrote none or
/// where it is unreadable (then its SubRun holds the error).
struct Summaries {
  std::map<std::string, std::optional<SimulationSummary>> simulation;  ///< by scenario
  std::map<std::string, std::optional<VerifierSummary>> verifier;      ///< by scenario
  std::optional<TunerSummary> tuner;
  std::set<std::string> unreadable;  ///< files (relative to the results folder) that are there but unreadable
};

// Reads the summary `file` (relative to `out`) of the sub-run `what` with
// `read`; an unreadable one is marked on that sub-run and on stderr.
template <class Read>
auto read_summary(const std::string& out, const std::string& file, const std::string& what, std::vector<SubRun>& runs, Summaries& s,
                  Read read) -> decltype(read(out, file)) {
  try {
    return read(out + "/" + file, file);
  } catch (const SummaryError& e) {
    s.unreadable.insert(file);
    for (SubRun& r : runs)
      if (r.what == what) r.summary_error = e.what();
    std::fprintf(stderr, "reproduce: %s: summary unreadable: %s\n", what.c_str(), printable(e.what()).c_str());
    return std::nullopt;
  }
}

Summaries read_summaries(const std::string& out, std::vector<SubRun>& runs) {
  Summaries s;
  for (const std::string& n : kScenarios) {
    s.simulation[n] = read_summary(out, n + "/simulation/summary.json", "simulate " + n, runs, s, read_simulation_summary);
    s.verifier[n] = read_summary(out, n + "/verification/report.json", "verifier " + n, runs, s, read_verifier_report);
  }
  s.tuner = read_summary(out, "tuning/summary.json", "tuner --paper-study", runs, s, read_tuner_summary);
  return s;
}

// Why a summary is not in the report: not written, or unreadable.
std::string absent(const Summaries& s, const std::string& file, const std::string& what) {
  return (s.unreadable.count(file) ? what + " unreadable" : "no " + what) + " (see the run table)";
}

// ----- the report: every number read from the files -----

void report_head(const Context& c, const Summaries& s, const std::vector<SubRun>& runs, Report& R) {
  R.h(1, "switchtune: reproduction of Jasim & Plapper, robust adaptive control with switched constraints");
  std::string seeds;
  if (const auto& pver = s.verifier.at("paper")) seeds += "verifier seed " + fmt(pver->seed);
  if (s.tuner) seeds += std::string(seeds.empty() ? "" : ", ") + "tuner seed " + fmt(s.tuner->seed);
  R.p("Generated by `reproduce" + std::string(c.quick ? " --quick" : "") + "` (switchtune " + SWITCHTUNE_VERSION + "; " +
      (seeds.empty() ? std::string("no seeds recorded") : seeds) + "). Every number below is read from the result files in this folder.");
  R.h(2, "What was run");
  std::string cmds;
  for (const SubRun& r : runs) cmds += r.command + "\n";
  R.code(cmds);
  std::vector<std::vector<std::string>> rows;
  for (const SubRun& r : runs) {
    const bool unreadable = r.ok && !r.summary_error.empty();
    const std::string result = unreadable ? "**summary unreadable**" : (r.ok ? "ok" : "**FAILED**");
    rows.push_back({r.what, result, std::to_string(r.rc), fmt(r.wall_s, 3) + " s", unreadable ? r.summary_error : r.error});
  }
  R.table({"run", "result", "exit code", "wall time", "error"}, rows);
}

void report_simulations(const Summaries& s, Report& R) {
  if (const auto& p = s.simulation.at("paper")) {
    std::string gains;
    for (const GainField& f : kGainFields)
      gains += (gains.empty() ? "" : ", ") + std::string(f.label) + " = " + (f.per_joint() ? pair(p->gains.mb) : fmt(p->gains.*f.member));
    R.h(2, "The paper's simulation (" + p->controller_type + ": " + gains + ")");
  } else
    R.h(2, "The paper's simulation");
  std::vector<std::vector<std::string>> rows;
  for (const std::string& n : kScenarios) {
    const auto& m = s.simulation.at(n);
    if (!m) {
      const std::string why = s.unreadable.count(n + "/simulation/summary.json") ? "unreadable" : "n/a";
      rows.push_back({n, why, "n/a", "n/a", "n/a", "n/a", "n/a"});
      continue;
    }
    rows.push_back({n, pair(m->e_rms_settled), pair(m->e_max), pair(m->tv_tau), pair(m->switch_rate), pair(m->tau_max), pair(m->f_max)});
  }
  R.table({"scenario", "settled e_rms [rad]", "e_max [rad]", "tv_tau [N m/s]", "sgn(s_eps) switch rate [1/s]", "max \\|tau\\| [N m]", "B = max \\|f\\| [N m]"}, rows);
}

void report_verifier(const Summaries& s, const std::optional<Csv>& sw, Report& R) {
  R.h(2, "The verifier (SPEC section 6)");
  for (const std::string& n : kScenarios) {
    const auto& v = s.verifier.at(n);
    if (!v) {
      R.p("**" + n + "**: " + absent(s, n + "/verification/report.json", "verifier report") + ".");
      continue;
    }
    const std::string checks = joined(v->violated_checks, ", ");
    R.p("**" + n + "**: " + std::string(to_string(v->verdict)) + (checks.empty() ? "" : " (failed: " + checks + ")") + ". MB = " + pair(v->mb) +
        " N m against the largest bound B = " + pair(v->bound_max) + " N m.");
  }
  if (sw) {
    std::vector<std::vector<std::string>> rows;
    for (std::size_t i = 0; i < sw->rows.size(); ++i)
      if (sw->text(i, "trajectory") == "0")
        rows.push_back({fmt(sw->num(i, "t"), 6), sw->text(i, "sigma_from") + " -> " + sw->text(i, "sigma_to"), fmt(sw->num(i, "V_minus"), 7),
                        fmt(sw->num(i, "V_plus"), 7), fmt(sw->num(i, "dV"), 3), fmt(sw->num(i, "dV_impact"), 3), fmt(sw->num(i, "dV_reference"), 3),
                        sw->text(i, "violated") == "1" ? "**rises**" : "ok"});
    R.p("Switches of the paper scenario's nominal trajectory (from `paper/verification/switches.csv`; accurate integrator, as every "
        "verifier table here):");
    R.table({"t [s]", "sigma", "V- [J]", "V+ [J]", "dV [J]", "dV impact", "dV reference", "check"}, rows);
  }
  // The reference events that are not switches (velocity jumps of qd at the
  // path's vertices): their jumps of V are often larger than the switches'.
  const auto& v = s.verifier.at("paper");
  if (v && v->nominal_reference_events) {
    std::vector<std::vector<std::string>> rows;
    for (const ReferenceEventRow& e : *v->nominal_reference_events)
      rows.push_back({fmt(e.t, 6), std::to_string(e.from_leg) + " -> " + std::to_string(e.to_leg), fmt(e.v_minus, 7), fmt(e.v_plus, 7),
                      fmt(e.dv, 3), fmt(e.dqd_jump, 3)});
    if (!rows.empty()) {
      R.p("Reference events of the same trajectory that are not switches (velocity jumps of qd at the path's vertices; each with "
          "its own jump of V, not counted as flow; from `paper/verification/report.json`):");
      R.table({"t [s]", "leg", "V- [J]", "V+ [J]", "dV [J]", "\\|dqd jump\\| [rad/s]"}, rows);
    }
  }
}

std::vector<std::string> point_row(const std::string& label, const TunerPoint& p) {
  return {label, fmt(p.gamma), fmt(p.epsilon), pair(p.e_rms_settled), pair(p.tv_tau), fmt(p.track), fmt(p.chatter), pair(p.tau_max),
          pair(p.f_max), std::string(to_string(p.verdict))};
}

void report_tuning_setting(const TunerSetting& st, Report& R) {
  const std::string label = st.sensors == "ideal" ? "ideal sensors" : "20-bit encoders, differenced velocity";
  R.h(3, label + " (" + st.scenario_name + ")");
  R.table({"gains", "gamma", "eps", "settled e_rms [rad]", "tv_tau [N m/s]", "track", "chatter", "tau_max [N m]", "f_max [N m]", "verifier"},
          {point_row("paper", st.paper), point_row("recommended (" + st.rule + ")", st.recommended)});
  // The tuner's own wording (on the front, within x %, or x % inside it) and the knee per term.
  std::string where = "The " + st.wording + ".";
  if (!std::isnan(st.knee_d_track))
    where += " The knee against the paper's point: track " + fmt(100.0 * st.knee_d_track, 3) + " %, chatter " +
             fmt(100.0 * st.knee_d_chatter, 3) + " % (scaled distance " + fmt(st.scaled_distance_to_knee, 3) + ").";
  if (!st.at_bound.empty()) where += " The recommendation sits at its bound: " + joined(st.at_bound) + ".";
  if (const auto& b = st.best_at_its_tracking)
    where += " At no worse tracking the front reaches chatter " + fmt(b->chatter) + " (gamma " + fmt(b->gamma) + ", eps " + fmt(b->epsilon) + ");";
  if (const auto& b = st.best_at_its_chatter)
    where += " at no more chatter it reaches track " + fmt(b->track) + " (gamma " + fmt(b->gamma) + ", eps " + fmt(b->epsilon) + ").";
  R.p(where);
  std::vector<std::vector<std::string>> rows;
  for (const TunerMove& mv : st.moves)
    rows.push_back({mv.parameter + " x" + fmt(mv.factor), fmt(mv.value), fmt(100.0 * mv.d_track, 3) + " %", fmt(100.0 * mv.d_chatter, 3) + " %"});
  R.table({"move", "value", "track change", "chatter change"}, rows);
}

void report_tuning(const Summaries& s, Report& R) {
  R.h(2, "The paper's tuning: where the paper's (gamma, eps) lies");
  R.p("The tuner searches with the fast integrator (ERK 3, h = 1 ms, whole reference cycles); the verdicts in its tables are the "
      "verifier's with the accurate integrator on the nominal trajectory.");
  if (!s.tuner) {
    R.p(s.unreadable.count("tuning/summary.json") ? "Tuner summary unreadable (see the run table)." : "No tuner summary (see the run table).");
    return;
  }
  for (const TunerSetting& st : s.tuner->settings) report_tuning_setting(st, R);
}

void report_figures(const Context& c, const Figures& f, Report& R) {
  R.h(2, "Figures");
  for (const Fig& x : f.drawn) R.figure("figures/" + x.name + ".png", f.dir + "/" + x.name + ".png", x.caption);
  for (const auto& [name, cap] : std::vector<std::pair<std::string, std::string>>{
           {"pareto", "Tracking vs chattering: every evaluation, the Pareto front, the knee (= the recommendation) and the paper's gains; left ideal sensors, right 20-bit encoders"},
           {"tradeoff_gamma", "Tracking (solid) and chattering (dashed) against gamma at several eps"},
           {"tradeoff_epsilon", "Tracking (solid) and chattering (dashed) against eps at several gamma"},
           {"grid_track", "The gamma-eps grid: tracking term"},
           {"grid_chatter", "The gamma-eps grid: chattering term"}})
    if (fs::exists(c.out + "/tuning/" + name + ".png")) R.figure("tuning/" + name + ".png", c.out + "/tuning/" + name + ".png", cap);
}

// The switches at which V rises on the nominal trajectory, and which share
// raises it per switch direction, as the data says.
std::string switch_rises(const std::optional<Csv>& sw, std::string* why) {
  std::string rises;
  bool impact_up_21 = false, ref_up_12 = false, impact_down_12 = false;
  if (sw)
    for (std::size_t i = 0; i < sw->rows.size(); ++i) {
      if (sw->text(i, "trajectory") != "0") continue;
      if (sw->text(i, "violated") == "1")
        rises += std::string(rises.empty() ? "" : "; ") + sw->text(i, "sigma_from") + " -> " + sw->text(i, "sigma_to") + " at t = " +
                 fmt(sw->num(i, "t"), 5) + " s: dV = " + fmt(sw->num(i, "dV"), 3) + " J (impact " + fmt(sw->num(i, "dV_impact"), 3) +
                 ", reference jump " + fmt(sw->num(i, "dV_reference"), 3) + ")";
      const bool to1 = sw->text(i, "sigma_from") == "2" && sw->text(i, "sigma_to") == "1";
      const bool to2 = sw->text(i, "sigma_from") == "1" && sw->text(i, "sigma_to") == "2";
      impact_up_21 |= to1 && sw->num(i, "dV_impact") > 0;
      ref_up_12 |= to2 && sw->num(i, "dV_reference") > 0 && sw->num(i, "dV") > 0;
      impact_down_12 |= to2 && sw->num(i, "dV_impact") < 0;
    }
  if (impact_up_21) *why += " At the 2 -> 1 switches the plastic impact itself raises V (it removes the velocity the reference still asks for).";
  if (ref_up_12) *why += std::string(" At the 1 -> 2 switches the reference's velocity jump at the corner raises V") +
                         (impact_down_12 ? " more than the impact lowers it." : ".");
  return rises;
}

void report_differences(const Summaries& s, const std::optional<Csv>& sw, Report& R) {
  R.h(2, "Where this differs from the paper's text");
  std::string why;
  const std::string rises = switch_rises(sw, &why);
  R.p("The paper claims the common Lyapunov function does not increase across switches. On the nominal trajectory it **rises** at " +
      (rises.empty() ? std::string("no switch") : rises) + "." + why);
  if (const auto& v = s.verifier.at("paper"))
    R.p(std::string(v->mb_ge_bound_holds ? "MB >= B holds" : "**MB >= B does not hold**") + ": MB = " + pair(v->mb) +
        " N m, while the run's constraint-torque bound is B = " + pair(v->bound_max) + " N m (just after the impacts). The verdict is " +
        std::string(to_string(v->verdict)) + ".");
  if (const auto& vs = s.verifier.at("paper-smoothed")) {
    const std::string checks = joined(vs->violated_checks, ", ");
    R.p("With the smoothed reference (no velocity jumps) the verdict is " + std::string(to_string(vs->verdict)) + (checks.empty() ? "" : " (failed: " + checks + ")") +
        "; see README for the gains with which it verifies.");
  }
}

Report build_report(const Context& c, const std::vector<SubRun>& runs, const Summaries& s, const Figures& f, double wall) {
  Report R;
  report_head(c, s, runs, R);
  report_simulations(s, R);
  report_verifier(s, f.switches, R);
  report_tuning(s, R);
  report_figures(c, f, R);
  report_differences(s, f.switches, R);
  R.p("Total wall time " + fmt(wall, 3) + " s.");
  if (!f.errors.empty()) {
    std::string e;
    for (const auto& x : f.errors) e += x + "\n";
    R.h(2, "Figure problems");
    R.code(e);
  }
  if (!c.have_gnuplot) R.p("**gnuplot was not found** (install the Debian package gnuplot-nox): no figures; the data files are written.");
  return R;
}

int run_main(int argc, char** argv) {
  install_termination_cleanup();
  defer_termination(&g_stop, &g_signal);  // stop at the next safe point, leave the results folder as it was
  Options o;
  if (auto rc = parse_options(argc, argv, o)) return *rc;
  // Everything goes into a private folder beside the target, which then
  // replaces the target as a whole. It must be writable before any work.
  std::unique_ptr<ResultsFolder> folder;
  try {
    folder = std::make_unique<ResultsFolder>(o.out);
  } catch (const std::exception& e) {
    return cli::fail(ExitCode::cannot_write, std::string("--out: ") + e.what());
  }
  Context c{folder->staging(), o.out, o.quick, o.threads, false};
  auto interrupted = [&] {
    folder->discard();
    std::fprintf(stderr, "reproduce: interrupted; %s is left as it was\n", c.target.c_str());
    return cli::signal_code(g_signal.load() ? g_signal.load() : SIGINT);
  };
  const auto wall0 = std::chrono::steady_clock::now();
  c.have_gnuplot = gnuplot_available();
  std::vector<SubRun> runs = run_programs(c);
  if (g_stop.load()) return interrupted();
  const Figures f = draw_figures(c);
  const Summaries s = read_summaries(c.out, runs);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  const Report R = build_report(c, runs, s, f, wall);
  if (g_stop.load()) return interrupted();
  try {
    folder->write("report.md", R.markdown());
    folder->write("report.html", R.html("switchtune reproduction"));
    folder->commit();
  } catch (const std::exception& e) {
    return cli::fail(ExitCode::cannot_write, e.what());
  }
  std::printf("wrote %s/report.md and %s/report.html (%.1f s)\n", c.target.c_str(), c.target.c_str(), wall);
  bool failed = false;
  for (const SubRun& r : runs) failed |= !r.ok || !r.summary_error.empty();
  if (!c.have_gnuplot)
    return cli::fail(ExitCode::tool_missing,
                     "gnuplot not found: install the Debian package gnuplot-nox (data files and the report are written, no figures)");
  if (failed || !f.errors.empty()) return cli::code(ExitCode::incomplete);
  return cli::code(ExitCode::ok);
}

}  // namespace

int main(int argc, char** argv) { return switchtune::guarded_main("reproduce", argc, argv, run_main); }
