// `reproduce --quick`: every listed file is produced; each PNG is a valid image
// of the expected size and not blank; the numbers in report.md are those of the
// summary files; a figure's CSV matches the trace it came from; report.html
// opens in headless chromium with every figure loaded; bad output folder and a
// missing gnuplot / failed sub-run are reported as documented.
#include <gtest/gtest.h>

#include <sstream>
#include <zlib.h>

#include <nlohmann/json.hpp>

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <thread>
#include <cstdio>
#include <cstring>
#include <regex>
#include <set>

#include "cli_support.hpp"
#include "switchtune/tuning/objective.hpp"

namespace {

using namespace switchtune_test;
using json = nlohmann::json;

const std::string kReproduce = SWITCHTUNE_REPRODUCE_EXE;

/// One shared quick run for the whole suite (it takes ~15 s).
class ReproduceTest : public testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(fs::temp_directory_path() / ("switchtune-reproduce-" + std::to_string(::getpid())));
    fs::remove_all(*dir_);
    const std::string cmd = "'" + kReproduce + "' --quick --out '" + dir_->string() + "' >'" + dir_->string() + ".out' 2>'" +
                            dir_->string() + ".err'";
    const int st = std::system(cmd.c_str());
    rc_ = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    fs::remove_all(*dir_, ec);
    fs::remove(dir_->string() + ".out", ec);
    fs::remove(dir_->string() + ".err", ec);
    delete dir_;
  }
  static fs::path* dir_;
  static int rc_;
};
fs::path* ReproduceTest::dir_ = nullptr;
int ReproduceTest::rc_ = -1;

const std::vector<std::string> kFigures{"fig2_link1", "fig3_link2", "fig4_joint_errors", "fig5_ee_errors", "fig6_se",
                                        "fig7_bhat", "fig8_torques", "V_paper", "V_smoothed_vs_paper"};

TEST_F(ReproduceTest, QuickRunProducesEveryListedFile) {
  ASSERT_EQ(rc_, 0) << read_text(dir_->string() + ".err");
  const fs::path& d = *dir_;
  for (const char* f : {"report.md", "report.html"}) EXPECT_TRUE(fs::exists(d / f)) << f;
  for (const std::string& f : kFigures) {
    for (const char* ext : {".png", ".svg"}) EXPECT_TRUE(fs::exists(d / "figures" / (f + ext))) << f << ext;
    if (f != "V_smoothed_vs_paper") {
      EXPECT_TRUE(fs::exists(d / "figures" / (f + ".csv"))) << f;
    }
  }
  for (const char* n : {"paper", "paper-encoder", "paper-smoothed"}) {
    for (const char* f : {"simulation/trace.csv", "simulation/events.csv", "simulation/summary.json", "verification/report.json",
                          "verification/switches.csv"})
      EXPECT_TRUE(fs::exists(d / n / f)) << n << "/" << f;
  }
  for (const char* f : {"evaluations.csv", "pareto.csv", "sweep_gamma.csv", "sweep_epsilon.csv", "grid_gamma_epsilon.csv", "summary.json",
                        "pareto.png", "tradeoff_gamma.png", "tradeoff_epsilon.png", "grid_track.png", "grid_chatter.png"})
    EXPECT_TRUE(fs::exists(d / "tuning" / f)) << f;
}

// ----- PNG decoding (zlib) to check size and content -----
struct Image {
  unsigned w = 0, h = 0, channels = 0;
  std::vector<unsigned char> px;  // w*h*channels
};

std::uint32_t be32(const unsigned char* p) { return (std::uint32_t(p[0]) << 24) | (p[1] << 16) | (p[2] << 8) | p[3]; }

testing::AssertionResult decode_png(const std::string& bytes, Image& img) {
  const unsigned char* b = reinterpret_cast<const unsigned char*>(bytes.data());
  static const unsigned char sig[8] = {137, 80, 78, 71, 13, 10, 26, 10};
  if (bytes.size() < 33 || std::memcmp(b, sig, 8) != 0) return testing::AssertionFailure() << "not a PNG";
  std::string idat;
  int depth = 0, ctype = 0;
  for (std::size_t p = 8; p + 12 <= bytes.size();) {
    const std::uint32_t len = be32(b + p);
    const std::string type(bytes.data() + p + 4, 4);
    if (p + 12 + len > bytes.size()) return testing::AssertionFailure() << "truncated chunk " << type;
    if (type == "IHDR") {
      img.w = be32(b + p + 8), img.h = be32(b + p + 12), depth = b[p + 16], ctype = b[p + 17];
    } else if (type == "IDAT") {
      idat.append(bytes.data() + p + 8, len);
    } else if (type == "IEND") {
      break;
    }
    p += 12 + len;
  }
  if (depth != 8 || (ctype != 2 && ctype != 6)) return testing::AssertionFailure() << "unexpected depth/colour type " << depth << "/" << ctype;
  img.channels = ctype == 6 ? 4 : 3;
  const std::size_t stride = img.w * img.channels;
  std::vector<unsigned char> raw((stride + 1) * img.h);
  uLongf n = raw.size();
  if (uncompress(raw.data(), &n, reinterpret_cast<const Bytef*>(idat.data()), idat.size()) != Z_OK || n != raw.size())
    return testing::AssertionFailure() << "bad zlib stream";
  img.px.assign(stride * img.h, 0);
  for (unsigned y = 0; y < img.h; ++y) {
    const unsigned char f = raw[y * (stride + 1)];
    const unsigned char* in = &raw[y * (stride + 1) + 1];
    unsigned char* out = &img.px[y * stride];
    const unsigned char* up = y ? &img.px[(y - 1) * stride] : nullptr;
    for (std::size_t x = 0; x < stride; ++x) {
      const int a = x >= img.channels ? out[x - img.channels] : 0, u = up ? up[x] : 0, c = (up && x >= img.channels) ? up[x - img.channels] : 0;
      int v = in[x];
      if (f == 1) v += a;
      else if (f == 2) v += u;
      else if (f == 3) v += (a + u) / 2;
      else if (f == 4) {
        const int p = a + u - c, pa = std::abs(p - a), pb = std::abs(p - u), pc = std::abs(p - c);
        v += (pa <= pb && pa <= pc) ? a : (pb <= pc ? u : c);
      } else if (f != 0) {
        return testing::AssertionFailure() << "bad filter " << int(f);
      }
      out[x] = static_cast<unsigned char>(v);
    }
  }
  return testing::AssertionSuccess();
}

// A8: the paper study writes one gains file per sensor setting (and the
// scenario each was checked on), each naming its setting and verdict.
TEST_F(ReproduceTest, PaperStudyWritesAGainsFilePerSetting) {
  ASSERT_EQ(rc_, 0);
  const json t = json::parse(read_text(*dir_ / "tuning/summary.json"));
  ASSERT_EQ(t["settings"].size(), 2u);
  EXPECT_FALSE(fs::exists(*dir_ / "tuning/recommended_gains.yaml")) << "no unlabelled file: which setting would it be?";
  for (const json& st : t["settings"]) {
    const std::string label = st["sensors"].get<std::string>();
    const std::string g = read_text(*dir_ / ("tuning/recommended_gains_" + label + ".yaml"));
    EXPECT_NE(g.find("(switchtune tuner, " + label + " sensors)"), std::string::npos) << g;
    EXPECT_NE(g.find("verifier " + st["recommendation"]["verifier"]["verdict"].get<std::string>()), std::string::npos);
    char gamma[64];
    std::snprintf(gamma, sizeof gamma, "gamma: %.17g", st["recommendation"]["gains"]["gamma"].get<double>());
    EXPECT_NE(g.find(std::string(gamma) + "\n"), std::string::npos) << "this setting's recommendation: " << gamma;
    EXPECT_EQ(st["recommendation"]["verifier"]["gains_file"], "recommended_gains_" + label + ".yaml");
    EXPECT_TRUE(fs::exists(*dir_ / ("tuning/tuned_scenario_" + label + ".yaml")));
  }
  EXPECT_NE(read_text(*dir_ / "tuning/recommended_gains_ideal.yaml"), read_text(*dir_ / "tuning/recommended_gains_encoder.yaml"));
}

TEST_F(ReproduceTest, EveryFigureIsAValidNonBlankImageOfTheExpectedSize) {
  ASSERT_EQ(rc_, 0);
  // Sizes: 1000 wide, 330 per panel + 60 high (two panels for figs 2, 3 and the V comparison).
  for (const std::string& f : kFigures) {
    Image img;
    ASSERT_TRUE(decode_png(read_text(*dir_ / "figures" / (f + ".png")), img)) << f;
    const unsigned panels = (f == "fig2_link1" || f == "fig3_link2" || f == "V_smoothed_vs_paper") ? 2 : 1;
    EXPECT_EQ(img.w, 1000u) << f;
    EXPECT_EQ(img.h, 330u * panels + 60u) << f;
    // More than a few colours in the plot area (the central 60 % of the image).
    std::set<std::uint32_t> colours;
    for (unsigned y = img.h / 5; y < img.h * 4 / 5; ++y)
      for (unsigned x = img.w / 5; x < img.w * 4 / 5; ++x) {
        const unsigned char* p = &img.px[(y * img.w + x) * img.channels];
        colours.insert((std::uint32_t(p[0]) << 16) | (p[1] << 8) | p[2]);
      }
    EXPECT_GT(colours.size(), 3u) << f << " looks blank";
  }
  for (const char* f : {"pareto", "tradeoff_gamma", "grid_chatter"}) {
    Image img;
    ASSERT_TRUE(decode_png(read_text(*dir_ / "tuning" / (std::string(f) + ".png")), img)) << f;
    EXPECT_EQ(img.w, 1280u) << f << ": two panels, ideal and encoder";
    EXPECT_EQ(img.h, 480u) << f;
  }
}

std::string fmt4(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.4g", v);
  return b;
}

TEST_F(ReproduceTest, ReportNumbersAreThoseOfTheSummaryFiles) {
  ASSERT_EQ(rc_, 0);
  const std::string md = read_text(*dir_ / "report.md");
  for (const char* n : {"paper", "paper-encoder", "paper-smoothed"}) {
    const json s = json::parse(read_text(*dir_ / n / "simulation/summary.json"));
    const json& m = s["metrics"];
    for (const char* k : {"e_rms_settled", "tv_tau", "f_max"}) {
      const std::string cell = "(" + fmt4(m[k][0].get<double>()) + ", " + fmt4(m[k][1].get<double>()) + ")";
      EXPECT_NE(md.find("| " + std::string(n) + " |"), std::string::npos);
      EXPECT_NE(md.find(cell), std::string::npos) << n << " " << k << " " << cell;
    }
    const json v = json::parse(read_text(*dir_ / n / "verification/report.json"));
    EXPECT_NE(md.find("**" + std::string(n) + "**: " + v["verdict"].get<std::string>()), std::string::npos) << n;
  }
  const json t = json::parse(read_text(*dir_ / "tuning/summary.json"));
  for (const json& st : t["settings"]) {
    char b[64];
    std::snprintf(b, sizeof b, "%.3g", st["paper_point"]["scaled_distance_to_knee"].get<double>());
    EXPECT_NE(md.find("The " + st["paper_point"]["wording"].get<std::string>() + "."), std::string::npos);
    EXPECT_NE(md.find(std::string("(scaled distance ") + b + ")."), std::string::npos) << b;
    EXPECT_NE(md.find("| recommended (" + st["recommendation"]["rule"].get<std::string>() + ") | " +
                      fmt4(st["recommendation"]["gains"]["gamma"].get<double>()) + " |"),
              std::string::npos);
  }
  // The switch table comes from switches.csv: every nominal switch's row, with
  // its time, sigma, V-, V+ and dV as the file has them.
  std::istringstream sw(read_text(*dir_ / "paper/verification/switches.csv"));
  std::string line;
  std::getline(sw, line);
  const std::vector<std::string> head = switchtune::split_csv_line(line);
  auto col = [&](const std::string& n) { return static_cast<std::size_t>(std::find(head.begin(), head.end(), n) - head.begin()); };
  auto g = [](const std::string& v, int digits) {
    char b[64];
    std::snprintf(b, sizeof b, "%.*g", digits, std::stod(v));
    return std::string(b);
  };
  int nominal = 0;
  while (std::getline(sw, line)) {
    const std::vector<std::string> f = switchtune::split_csv_line(line);
    if (f.empty() || f[col("trajectory")] != "0") continue;
    ++nominal;
    const std::string row = "| " + g(f[col("t")], 6) + " | " + f[col("sigma_from")] + " -> " + f[col("sigma_to")] + " | " +
                            g(f[col("V_minus")], 7) + " | " + g(f[col("V_plus")], 7) + " | " + g(f[col("dV")], 3) + " |";
    EXPECT_NE(md.find(row), std::string::npos) << row;
  }
  EXPECT_GE(nominal, 2) << "the paper run switches at least twice";
  // The reference events that are not switches, with their own jumps of V.
  const json rep = json::parse(read_text(*dir_ / "paper/verification/report.json"));
  int events = 0;
  for (const json& e : rep["trajectories"][0]["reference_events"]) {
    char t[32];
    std::snprintf(t, sizeof t, "%.6g", e["t"].get<double>());
    const std::string row = "| " + std::string(t) + " | " + std::to_string(e["from_leg"].get<int>()) + " -> " +
                            std::to_string(e["to_leg"].get<int>()) + " | ";
    char b[96];
    std::snprintf(b, sizeof b, "%.7g | %.7g | %.3g |", e["v_minus"].get<double>(), e["v_plus"].get<double>(), e["dv"].get<double>());
    EXPECT_NE(md.find(row + b), std::string::npos) << row + b;
    ++events;
  }
  EXPECT_GE(events, 1) << "the paper's reference has vertices apart from the switches";
  EXPECT_NE(md.find("the verdicts in its tables are the verifier's with the accurate integrator"), std::string::npos);
}

TEST_F(ReproduceTest, FigureCsvMatchesTheTraceItCameFrom) {
  ASSERT_EQ(rc_, 0);
  auto lines = [](const std::string& s) {
    std::vector<std::vector<std::string>> out;
    std::stringstream ss(s);
    for (std::string l; std::getline(ss, l);) {
      std::vector<std::string> f;
      std::stringstream ls(l);
      for (std::string c; std::getline(ls, c, ',');) f.push_back(c);
      out.push_back(f);
    }
    return out;
  };
  const auto tr = lines(read_text(*dir_ / "paper/simulation/trace.csv"));
  auto col = [&](const std::string& name) {
    for (std::size_t k = 0; k < tr[0].size(); ++k)
      if (tr[0][k] == name) return k;
    ADD_FAILURE() << name;
    return std::size_t(0);
  };
  const auto f4 = lines(read_text(*dir_ / "figures/fig4_joint_errors.csv"));
  ASSERT_EQ(f4.size(), tr.size());
  EXPECT_EQ(f4[0], (std::vector<std::string>{"t", "e1", "e2"}));
  for (std::size_t i = 1; i < tr.size(); ++i) {
    EXPECT_EQ(f4[i][0], tr[i][col("t")]);
    EXPECT_EQ(f4[i][1], tr[i][col("e1")]);
    ASSERT_EQ(f4[i][2], tr[i][col("e2")]) << i;
  }
  const auto f5 = lines(read_text(*dir_ / "figures/fig5_ee_errors.csv"));
  ASSERT_EQ(f5.size(), tr.size());
  for (std::size_t i = 1; i < tr.size(); ++i) {
    ASSERT_NEAR(std::stod(f5[i][1]), std::stod(tr[i][col("x")]) - std::stod(tr[i][col("xd")]), 1e-15) << i;
    ASSERT_NEAR(std::stod(f5[i][2]), std::stod(tr[i][col("y")]) - std::stod(tr[i][col("yd")]), 1e-15) << i;
  }
}

TEST_F(ReproduceTest, HtmlReportLoadsEveryFigureInHeadlessChromium) {
  ASSERT_EQ(rc_, 0);
  ASSERT_EQ(std::system("command -v chromium >/dev/null 2>&1"), 0) << "chromium is missing: scripts/setup.sh installs the Debian package";
  TempDir tmp;
  const std::string html = read_text(*dir_ / "report.html");
  long imgs = 0;
  for (std::size_t p = html.find("<img "); p != std::string::npos; p = html.find("<img ", p + 1)) ++imgs;
  ASSERT_GE(imgs, 14) << "nine run figures and five tuning figures";
  EXPECT_EQ(html.find("src=\"figures/"), std::string::npos) << "self-contained: images are embedded";
  const std::string cmd = "chromium --headless --no-sandbox --disable-gpu --virtual-time-budget=5000 --dump-dom 'file://" +
                          (*dir_ / "report.html").string() + "' >'" + (tmp / "dom.html").string() + "' 2>/dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  const std::string dom = read_text(tmp / "dom.html");
  EXPECT_NE(dom.find("data-loaded=\"1\""), std::string::npos) << "the load handler ran";
  const std::regex re("data-natural-width=\"(\\d+)\"");
  long loaded = 0;
  for (auto it = std::sregex_iterator(dom.begin(), dom.end(), re); it != std::sregex_iterator(); ++it)
    if (std::stol((*it)[1]) > 0) ++loaded;
  EXPECT_EQ(loaded, imgs) << "every <img> has a non-zero natural width";
}

TEST(ReproduceCliTest, UnwritableOutputExits4BeforeAnyWork) {
  TempDir tmp;
  write_text(tmp / "file", "x");
  const CliResult r = run_command(kReproduce, tmp, {"--quick", "--out", (tmp / "file" / "sub").string()});
  EXPECT_EQ(r.rc, 4);
  EXPECT_TRUE(matches(r.err, "^error: --out: .*file/sub: cannot create the output folder: .*file is not a folder\n$")) << r.err;
  EXPECT_EQ(read_text(tmp / "file"), "x");
}

TEST(ReproduceCliTest, MissingGnuplotAndAFailedSubRunAreReportedAndTheRestIsWritten) {
  TempDir tmp;
  const fs::path out = tmp / "r";
  // reproduce runs the programs beside it: a copy of it beside the real simulate
  // and verifier and a tuner that fails, as a sub-run can.
  fs::create_directories(tmp / "bin");
  fs::copy_file(kReproduce, tmp / "bin" / "reproduce");
  const fs::path real_bin = fs::path(kReproduce).parent_path();
  fs::create_symlink(real_bin / "simulate", tmp / "bin" / "simulate");
  fs::create_symlink(real_bin / "verifier", tmp / "bin" / "verifier");
  write_text(tmp / "bin" / "tuner", "#!/bin/sh\necho 'error: --out: planted failure' >&2\nexit 4\n");
  fs::permissions(tmp / "bin" / "tuner", fs::perms::owner_all);
  // No gnuplot on PATH (the sub-programs are called by absolute path).
  const std::string cmd = "PATH=/nonexistent '" + (tmp / "bin" / "reproduce").string() + "' --quick --out '" + out.string() + "' >'" +
                          (tmp / "o").string() + "' 2>'" + (tmp / "e").string() + "'";
  const int st = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(st));
  EXPECT_EQ(WEXITSTATUS(st), 6);
  const std::string err = read_text(tmp / "e");
  EXPECT_NE(err.find("gnuplot not found: install the Debian package gnuplot-nox"), std::string::npos) << err;
  EXPECT_TRUE(fs::exists(out / "paper/simulation/trace.csv"));
  EXPECT_TRUE(fs::exists(out / "paper/verification/report.json"));
  EXPECT_TRUE(fs::exists(out / "report.md"));
  EXPECT_FALSE(fs::exists(out / "figures/fig2_link1.png"));
  const std::string md = read_text(out / "report.md");
  EXPECT_TRUE(matches(md, "\\| tuner --paper-study \\| \\*\\*FAILED\\*\\* \\| 4 \\| [0-9.]+ s \\| error: --out: planted failure")) << md.substr(0, 3000);
  EXPECT_EQ(md.find(".r.new."), std::string::npos) << "the report names the results folder, not the staging folder";
  EXPECT_NE(md.find("gnuplot was not found"), std::string::npos);
}

TEST(ReproduceCliTest, SigtermStopsTheRunAndLeavesTheResultsFolderAsItWas) {
  TempDir tmp;
  const fs::path out = tmp / "r", err = tmp / "err.txt";
  // SIGTERM once the second sub-run is under way.
  const int st = signal_when_stderr_shows(kReproduce, {"--quick", "--out", out.string()}, err, "reproduce: verifier paper ...", SIGTERM);
  ASSERT_NE(st, -1) << read_text(err);
  ASSERT_TRUE(WIFEXITED(st));
  EXPECT_EQ(WEXITSTATUS(st), 143) << read_text(err);
  EXPECT_NE(read_text(err).find("reproduce: interrupted;"), std::string::npos) << read_text(err);
  EXPECT_FALSE(fs::exists(out)) << "no results folder from an interrupted run";
  for (const auto& e : fs::directory_iterator(tmp.path()))
    EXPECT_NE(e.path().filename().string().front(), '.') << "left behind: " << e.path();
}

}  // namespace
