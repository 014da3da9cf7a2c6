#pragma once
/// @file strings.hpp
/// Lists in a line of text: the items of a separated list, and the other way
/// round; text made safe to print on a terminal. Header-only, no I/O.

#include <cstdio>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

namespace switchtune {

/// The non-empty items of a `sep`-separated list ("gamma,epsilon", "a;b").
inline std::vector<std::string> split_list(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string p; std::getline(ss, p, sep);)
    if (!p.empty()) out.push_back(p);
  return out;
}

/// The items of `v` with `sep` between them ("a;b"); empty for none.
inline std::string join(const std::vector<std::string>& v, const std::string& sep) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : sep) + x;
  return s;
}

/// `text` safe to print on a terminal: every control character (C0, DEL, and
/// the C1 range U+0080-U+009F, which some terminals take for ESC-sequences)
/// and every byte that is not part of valid UTF-8 is written as an escape
/// (\n, \t, \xNN, \u00NN); printable UTF-8 (a path with an umlaut) is
/// kept. A value in a message can then neither move the cursor, set the
/// title, nor forge a line of its own.
inline std::string printable(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  auto hex = [&](const char* format, unsigned v) {
    char b[8];
    std::snprintf(b, sizeof b, format, v);
    out += b;
  };
  for (std::size_t i = 0; i < text.size();) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c == '\n') out += "\\n", ++i;
    else if (c == '\t') out += "\\t", ++i;
    else if (c < 0x20 || c == 0x7f) hex("\\x%02x", c), ++i;
    else if (c < 0x80) out += static_cast<char>(c), ++i;
    else {
      // One UTF-8 sequence: its length from the lead byte, continuation bytes
      // 10xxxxxx, no overlong form, no surrogate, at most U+10FFFF.
      const std::size_t n = c >= 0xf0 && c <= 0xf4 ? 4 : c >= 0xe0 && c <= 0xef ? 3 : c >= 0xc2 && c <= 0xdf ? 2 : 0;
      unsigned cp = n == 2 ? c & 0x1fu : n == 3 ? c & 0x0fu : c & 0x07u;
      bool valid = n > 0 && i + n <= text.size();
      for (std::size_t k = 1; valid && k < n; ++k) {
        const auto d = static_cast<unsigned char>(text[i + k]);
        valid = (d & 0xc0) == 0x80;
        cp = (cp << 6) | (d & 0x3fu);
      }
      valid = valid && !(n == 3 && (cp < 0x800 || (cp >= 0xd800 && cp <= 0xdfff))) && !(n == 4 && (cp < 0x10000 || cp > 0x10ffff));
      if (!valid) hex("\\x%02x", c), ++i;
      else if (cp <= 0x9f) hex("\\u%04x", cp), i += n;  // C1 controls
      else out.append(text.substr(i, n)), i += n;
    }
  }
  return out;
}

}  // namespace switchtune
