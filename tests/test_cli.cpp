// The programs' command-line layer (src/apps/cli.{hpp,cpp}, library
// switchtune_cli): guarded_main lets no exception leave main; no message
// lets a value drive the terminal. The programs' own behaviour is tested
// through their processes (test_cli_*.cpp).
#include <gtest/gtest.h>

#include <new>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "cli.hpp"
#include "cli_support.hpp"
#include "test_support.hpp"

namespace {

using namespace switchtune_test;

// ---------------------------------------------------------------------------
// No exception leaves main
// ---------------------------------------------------------------------------

// Issue 10, class 1: no exception leaves main; an unexpected one is one line and exit 70.
TEST(MessageTest, NoExceptionLeavesMain) {
  auto run = [](int (*body)(int, char**)) {
    testing::internal::CaptureStderr();
    const int rc = switchtune::guarded_main("prog", 0, nullptr, body);
    return std::make_pair(rc, testing::internal::GetCapturedStderr());
  };
  auto [rc1, e1] = run([](int, char**) -> int { throw std::runtime_error("boom"); });
  EXPECT_EQ(rc1, switchtune::kExitInternalError);
  EXPECT_EQ(e1, "error: prog: internal error: boom (please report it with the command line)\n");
  auto [rc2, e2] = run([](int, char**) -> int { throw std::bad_alloc(); });
  EXPECT_EQ(rc2, 70);
  EXPECT_EQ(e2, "error: prog: internal error: out of memory\n");
  auto [rc3, e3] = run([](int, char**) -> int { throw 42; });
  EXPECT_EQ(rc3, 70);
  EXPECT_TRUE(matches(e3, "^error: prog: internal error: unknown exception"));
  auto [rc4, e4] = run([](int, char**) -> int { return 3; });
  EXPECT_EQ(rc4, 3);
  EXPECT_EQ(e4, "");
}

// Issue 22: values were echoed raw, so a scenario value holding ESC sequences
// set the terminal's title and colours. Every program's error message, and
// CLI11's own, now escapes them (io/strings.hpp printable).
TEST(MessageTest, NoValueInAMessageReachesTheTerminalRaw) {
  TempDir tmp;
  const std::string esc = "a\x1b]0;pwned\x07" "b\x1b[31m\r\xc2\x9b";  // OSC title, SGR colour, CR, 8-bit CSI as UTF-8
  const std::vector<std::pair<std::string, std::vector<std::string>>> runs{
      {SWITCHTUNE_SIMULATE_EXE, {"--set", "name=" + esc}},
      {SWITCHTUNE_SIMULATE_EXE, {(tmp / esc).string()}},
      {SWITCHTUNE_VERIFIER_EXE, {"--set", "controller.gamma=" + esc}},
      {SWITCHTUNE_TUNER_EXE, {"--fix", esc}},
      {SWITCHTUNE_TUNER_EXE, {"--no-such-option=" + esc}},
      {SWITCHTUNE_REPRODUCE_EXE, {"--quick", "--bogus=" + esc}},
  };
  for (const auto& [exe, args] : runs) {
    const CliResult r = run_command(exe, tmp, args);
    EXPECT_EQ(r.rc, 2) << exe << " " << r.err;
    for (char c : r.err) EXPECT_FALSE((static_cast<unsigned char>(c) < 0x20 && c != '\n') || c == 0x7f) << exe << ": " << r.err;
    EXPECT_EQ(r.err.find("\xc2\x9b"), std::string::npos) << exe << ": " << r.err;
    if (args[0] == "--set" || args[0] == "--fix") {
      EXPECT_NE(r.err.find("\\x1b]0;pwned\\x07b\\x1b[31m\\x0d\\u009b"), std::string::npos) << exe << ": the value is shown, escaped: " << r.err;
    }
  }
}

}  // namespace
