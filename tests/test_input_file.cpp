// Untrusted input files (io/input_file.hpp): the text of a regular file as it
// is, the size limit at its exact boundary, and refusals that never block: a
// FIFO with no writer, a character device, a directory, a symbolic link when
// links are not followed, a missing file. Each message names the path.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>
#include <string>

#include "cli_support.hpp"
#include "switchtune/core/types.hpp"
#include "switchtune/io/input_file.hpp"

namespace {

using namespace switchtune;
using namespace switchtune_test;
namespace fs = std::filesystem;

std::string error_of(const std::string& path, const InputFileLimits& limits = {}) {
  try {
    read_input_file(path, "test file", limits);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(InputFileTest, ReadsARegularFileExactlyUpToItsLimit) {
  TempDir tmp;
  std::string text;
  for (int i = 0; i < 256; ++i) text += static_cast<char>(i);  // every byte value, NUL included
  write_text(tmp / "f", text);
  EXPECT_EQ(read_input_file((tmp / "f").string(), "test file"), text);
  EXPECT_EQ(read_input_file((tmp / "f").string(), "test file", {256, true}), text);
  EXPECT_EQ(error_of((tmp / "f").string(), {255, true}),
            (tmp / "f").string() + ": 256 bytes: larger than the limit of 255 bytes for a test file");
  write_text(tmp / "empty", "");
  EXPECT_EQ(read_input_file((tmp / "empty").string(), "test file"), "");
}

TEST(InputFileTest, RefusesWhatIsNotARegularFileWithoutBlocking) {
  TempDir tmp;
  const std::string fifo = (tmp / "fifo").string();
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const std::string not_regular = ": not a regular file (a test file must be a file, not a directory, a device or a FIFO)";
  EXPECT_EQ(error_of(fifo), fifo + not_regular);  // no writer: a blocking open would never return
  EXPECT_EQ(error_of("/dev/null"), "/dev/null" + not_regular);
  EXPECT_EQ(error_of(tmp.path().string()), tmp.path().string() + not_regular);
  EXPECT_EQ(error_of((tmp / "none").string()), (tmp / "none").string() + ": cannot open the test file");
  EXPECT_EQ(error_of(""), "(empty path): cannot open the test file");
}

TEST(InputFileTest, FollowsSymbolicLinksOnlyWhenAsked) {
  TempDir tmp;
  write_text(tmp / "f", "text");
  fs::create_symlink(tmp / "f", tmp / "link");
  fs::create_symlink("/dev/zero", tmp / "zero");
  EXPECT_EQ(read_input_file((tmp / "link").string(), "test file"), "text");
  EXPECT_EQ(error_of((tmp / "link").string(), {kMaxInputFileBytes, false}),
            (tmp / "link").string() + ": a symbolic link (a test file must be a file of its own)");
  EXPECT_EQ(error_of((tmp / "zero").string()),
            (tmp / "zero").string() + ": not a regular file (a test file must be a file, not a directory, a device or a FIFO)");
}

}  // namespace
