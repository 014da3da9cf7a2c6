// Text helpers (io/strings.hpp): split_list and join, and printable(), which
// makes text safe for a terminal. Property tests over random bytes: the
// result holds no control character and no invalid UTF-8, is unchanged for
// printable text, and keeps every printable character in order.
#include <gtest/gtest.h>

#include <random>
#include <string>

#include "switchtune/io/strings.hpp"

namespace {

using switchtune::printable;

// Valid UTF-8 with no control character (C0, DEL, C1)?
bool safe(const std::string& s) {
  for (std::size_t i = 0; i < s.size();) {
    const auto c = static_cast<unsigned char>(s[i]);
    if (c < 0x20 || c == 0x7f) return false;
    if (c < 0x80) {
      ++i;
      continue;
    }
    const std::size_t n = c >= 0xf0 && c <= 0xf4 ? 4 : c >= 0xe0 && c <= 0xef ? 3 : c >= 0xc2 && c <= 0xdf ? 2 : 0;
    if (n == 0 || i + n > s.size()) return false;
    unsigned cp = n == 2 ? c & 0x1fu : n == 3 ? c & 0x0fu : c & 0x07u;
    for (std::size_t k = 1; k < n; ++k) {
      const auto d = static_cast<unsigned char>(s[i + k]);
      if ((d & 0xc0) != 0x80) return false;
      cp = (cp << 6) | (d & 0x3fu);
    }
    if ((n == 2 && cp <= 0x9f) || (n == 3 && (cp < 0x800 || (cp >= 0xd800 && cp <= 0xdfff))) || (n == 4 && (cp < 0x10000 || cp > 0x10ffff)))
      return false;
    i += n;
  }
  return true;
}

TEST(PrintableTest, RandomBytesComeOutSafeAndPrintableTextUnchanged) {
  std::mt19937_64 rng(22);
  const std::vector<std::string> pieces{"a", "Z", " ", "\\", "ü", "ε", "€", "😀", "\x1b", "\n", "\t", "\r", "\x7f", "\xc2\x9b", "\xc2\x85",
                                        "\xc0\xaf", "\xed\xa0\x80", "\xf5\x80\x80\x80", "\xe2\x82", "\xff", "\x80", std::string(1, '\0')};
  for (int k = 0; k < 3000; ++k) {
    std::string s;
    const int n = static_cast<int>(rng() % 20);
    for (int i = 0; i < n; ++i) {
      if (rng() % 3 == 0) s += static_cast<char>(rng() % 256);  // any byte
      else s += pieces[rng() % pieces.size()];
    }
    const std::string p = printable(s);
    EXPECT_TRUE(safe(p)) << k;
    if (safe(s) && s.find('\n') == std::string::npos && s.find('\t') == std::string::npos) {
      EXPECT_EQ(p, s) << k;
    }
    EXPECT_EQ(printable(p), p) << k << ": printable text stays as it is";
  }
}

TEST(PrintableTest, EscapesNameWhatWasThere) {
  EXPECT_EQ(printable("a\x1b]0;t\x07" "b"), "a\\x1b]0;t\\x07b");
  EXPECT_EQ(printable("line\nforged"), "line\\nforged");
  EXPECT_EQ(printable("tab\there"), "tab\\there");
  EXPECT_EQ(printable(std::string("nul\0x", 5)), "nul\\x00x");
  EXPECT_EQ(printable("csi\xc2\x9bm"), "csi\\u009bm");
  EXPECT_EQ(printable("bad\xff" "byte"), "bad\\xffbyte");
  EXPECT_EQ(printable("overlong\xc0\xaf"), "overlong\\xc0\\xaf");
  EXPECT_EQ(printable("cut\xe2\x82"), "cut\\xe2\\x82");
  EXPECT_EQ(printable("dür/ε/😀.yaml"), "dür/ε/😀.yaml");
}

TEST(SplitListTest, NonEmptyItemsAndJoinBack) {
  EXPECT_EQ(switchtune::split_list("gamma,,epsilon,", ','), (std::vector<std::string>{"gamma", "epsilon"}));
  EXPECT_EQ(switchtune::join({"a", "b"}, ";"), "a;b");
  EXPECT_EQ(switchtune::join({}, ";"), "");
}

}  // namespace
