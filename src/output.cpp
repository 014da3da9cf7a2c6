#include "switchtune/output.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstring>

namespace switchtune {
namespace {

void put(std::ostringstream& os, double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  os << buf;
}

void cols(std::ostringstream& os, const char* name, int n) {
  for (int i = 1; i <= n; ++i) os << ',' << name << i;
}

}  // namespace

std::string trace_csv(const Trace& tr) {
  const int n = tr.n;
  std::ostringstream os;
  os << "t,sigma";
  const char* names[] = {"q", "dq", "qd", "dqd", "ddqd", "e", "s", "se", "Bhat", "tau", "f", "qm", "dqm", "sem"};
  for (const char* nm : names) cols(os, nm, n);
  os << ",lambda,lambda2,x,y,xd,yd,phi,V\n";
  for (const Sample& s : tr.samples) {
    put(os, s.t);
    os << ',';
    put(os, s.sigma);
    const Vec* vs[] = {&s.q, &s.dq, &s.qd, &s.dqd, &s.ddqd, &s.e, &s.s, &s.se, &s.bhat, &s.tau, &s.f, &s.qm, &s.dqm, &s.se_meas};
    for (const Vec* v : vs)
      for (int i = 0; i < n; ++i) {
        os << ',';
        put(os, (*v)[i]);
      }
    for (double x : {s.lambda[0], s.lambda[1], s.p.x(), s.p.y(), s.pd.x(), s.pd.y(), s.phi, s.V}) {
      os << ',';
      put(os, x);
    }
    os << '\n';
  }
  return os.str();
}

std::string events_csv(const Trace& tr) {
  const int n = tr.n;
  std::ostringstream os;
  os << "t,kind,from,to";
  for (const char* nm : {"dq%d_minus", "dq%d_plus", "dqd%d_minus", "dqd%d_plus"})
    for (int i = 1; i <= n; ++i) {
      char buf[32];
      std::snprintf(buf, sizeof buf, nm, i);
      os << ',' << buf;
    }
  os << '\n';
  for (const Event& e : tr.events) {
    put(os, e.t);
    os << ',' << to_string(e.kind) << ',';
    put(os, e.from);
    os << ',';
    put(os, e.to);
    for (const Vec* v : {&e.dq_minus, &e.dq_plus, &e.dqd_minus, &e.dqd_plus})
      for (int i = 0; i < n; ++i) {
        os << ',';
        put(os, (*v)[i]);
      }
    os << '\n';
  }
  return os.str();
}

nlohmann::json metrics_json(const Metrics& m) {
  nlohmann::json j;
  j["e_rms"] = m.e_rms;
  j["e_max"] = m.e_max;
  j["e_rms_settled"] = m.e_rms_settled;
  j["e_max_settled"] = m.e_max_settled;
  j["ee_rms"] = m.ee_rms;
  j["ee_max"] = m.ee_max;
  j["ee_rms_settled"] = m.ee_rms_settled;
  j["tv_tau"] = m.tv_tau;
  j["hf_power_share"] = m.hf_power_share;
  j["switch_rate"] = m.switch_rate;
  j["tv_tau_events"] = m.tv_tau_events;
  j["tv_tau_event_share"] = m.tv_tau_event_share;
  j["switch_rate_events"] = m.switch_rate_events;
  j["tv_tau_total"] = m.tv_tau_total;
  j["tau_rms"] = m.tau_rms;
  j["tau_max"] = m.tau_max;
  j["f_max"] = m.f_max;
  j["constraint_residual_max"] = m.constraint_residual_max;
  j["ultimate_bound"] = {{"t_enter", m.ub_t_enter}, {"held_share_settled", m.ub_held_share}};
  j["switch_count"] = m.switch_count;
  j["reference_event_count"] = m.reference_event_count;
  j["settled_share"] = m.settled_share;
  j["duration_s"] = m.duration_s;
  // NaN (no switch) is written as null.
  if (std::isnan(m.min_switch_sample_distance_s)) j["min_switch_sample_distance_s"] = nullptr;
  else j["min_switch_sample_distance_s"] = m.min_switch_sample_distance_s;
  j["phases"] = m.phases;
  return j;
}

nlohmann::json summary_json(const Scenario& sc, const SimulationResult& res, const Metrics& m, const Vec& bound) {
  nlohmann::json j;
  j["scenario"] = yaml_to_json(to_yaml(sc));
  j["scenario_source"] = sc.source;
  j["status"] = std::string(to_string(res.status));
  j["metrics"] = metrics_json(m);
  j["lyapunov_bound"] = std::vector<double>(bound.data(), bound.data() + bound.size());
  nlohmann::json ev = nlohmann::json::array();
  for (const Event& e : res.trace.events) {
    auto v = [](const Vec& x) { return std::vector<double>(x.data(), x.data() + x.size()); };
    ev.push_back({{"t", e.t},
                  {"kind", std::string(to_string(e.kind))},
                  {"from", e.from},
                  {"to", e.to},
                  {"q", v(e.q)},
                  {"dq_minus", v(e.dq_minus)},
                  {"dq_plus", v(e.dq_plus)},
                  {"dqd_minus", v(e.dqd_minus)},
                  {"dqd_plus", v(e.dqd_plus)}});
  }
  j["events"] = ev;
  j["integrator"] = {{"kind", std::string(to_string(sc.simulation.integrator.kind))},
                     {"steps", res.stats.steps},
                     {"rhs_evals", res.stats.rhs_evals},
                     {"guard_evals", res.stats.guard_evals},
                     {"resets", res.stats.resets},
                     {"wall_time_s", res.stats.wall_time_s}};
  return j;
}

namespace {
// Temporary files being written, so that a SIGINT/SIGTERM handler can remove them.
constexpr int kMaxTemps = 256;
char g_temps[kMaxTemps][4096];
std::atomic<int> g_temp_count{0};

void register_temp(const std::string& path) {
  const int k = g_temp_count.load();
  if (k >= kMaxTemps || path.size() >= sizeof g_temps[0]) return;
  std::memcpy(g_temps[k], path.c_str(), path.size() + 1);
  g_temp_count.store(k + 1);
}
void clear_temps() { g_temp_count.store(0); }

extern "C" void remove_temps_and_exit(int sig) {
  const int n = g_temp_count.load();
  for (int k = 0; k < n; ++k) ::unlink(g_temps[k]);  // async-signal-safe
  _exit(128 + sig);
}
}  // namespace

void install_termination_cleanup() {
  struct sigaction sa {};
  sa.sa_handler = remove_temps_and_exit;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

void write_files_atomically(const std::string& dir, const std::vector<std::pair<std::string, std::string>>& files) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw std::runtime_error(dir + ": cannot create the output folder: " + ec.message());
  std::vector<std::pair<std::string, fs::path>> staged;
  auto cleanup = [&] {
    std::error_code ignored;  // never overwrite the reason of the failure
    for (auto& [tmp, fin] : staged) fs::remove(tmp, ignored);
    clear_temps();
  };
  for (const auto& [name, content] : files) {
    const fs::path fin = fs::path(dir) / name;
    // A fresh, unique temporary (mkstemp opens it O_CREAT|O_EXCL: a planted file or link is never followed).
    std::string tmpl = (fs::path(dir) / ("." + name + ".XXXXXX")).string();
    const int fd = ::mkstemp(tmpl.data());
    if (fd < 0) {
      const std::string why = std::strerror(errno);
      cleanup();
      throw std::runtime_error(fin.string() + ": cannot create a temporary file: " + why);
    }
    register_temp(tmpl);
    staged.emplace_back(tmpl, fin);
    std::size_t done = 0;
    while (done < content.size()) {
      const ssize_t w = ::write(fd, content.data() + done, content.size() - done);
      if (w < 0 && errno == EINTR) continue;
      if (w <= 0) {
        const std::string why = std::strerror(w < 0 ? errno : EIO);
        ::close(fd);
        cleanup();
        throw std::runtime_error(fin.string() + ": write failed: " + why);
      }
      done += static_cast<std::size_t>(w);
    }
    if (::fchmod(fd, 0644) != 0 || ::fsync(fd) != 0 || ::close(fd) != 0) {
      const std::string why = std::strerror(errno);
      cleanup();
      throw std::runtime_error(fin.string() + ": write failed: " + why);
    }
  }
  for (auto& [tmp, fin] : staged) {
    if (::rename(tmp.c_str(), fin.c_str()) != 0) {
      const std::string why = std::strerror(errno);
      cleanup();
      throw std::runtime_error(fin.string() + ": rename failed: " + why);
    }
  }
  clear_temps();
}

}  // namespace switchtune
