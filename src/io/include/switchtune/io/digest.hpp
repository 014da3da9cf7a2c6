#pragma once
/// @file digest.hpp
/// 64-bit FNV-1a, fed piece by piece: the content hash that names a scenario
/// (scenario_hash) and lets the tuner see that a record file changed since
/// it wrote it. It catches accidents (a foreign or edited file), not an
/// adversary: anybody can compute it. Header-only.

#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>

namespace switchtune {

class Fnv1a {
 public:
  void add(std::string_view bytes) {
    for (unsigned char c : bytes) h_ = (h_ ^ c) * 1099511628211ULL;
  }
  /// The hash so far, as 16 hex digits.
  std::string hex() const {
    char b[17];
    std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(h_));
    return b;
  }

 private:
  std::uint64_t h_ = 1469598103934665603ULL;
};

}  // namespace switchtune
