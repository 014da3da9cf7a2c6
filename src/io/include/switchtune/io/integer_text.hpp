#pragma once
/// @file integer_text.hpp
/// An integer read from text strictly: decimal digits with an optional sign,
/// the whole text, in the range of the target type. Nothing wraps (-1 is not
/// 2^64 - 1 for an unsigned seed) and nothing clamps (2^64 is not 2^64 - 1):
/// what does not fit is refused with the type's range. Header-only.

#include <charconv>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <system_error>

namespace switchtune {

/// Reads `text` into `out`. @returns nullopt on success, else why not
/// ("expected an integer", "must be >= 0", "out of range [0, 18446744073709551615]").
template <class T>
std::optional<std::string> parse_integer(std::string_view text, T& out) {
  static_assert(std::numeric_limits<T>::is_integer);
  using L = std::numeric_limits<T>;
  std::string_view digits = text;
  if (!digits.empty() && digits.front() == '+') digits.remove_prefix(1);  // YAML and shells allow "+5"
  if (digits.empty() || digits.front() == '+') return "expected an integer";
  if (!L::is_signed && digits.front() == '-') {
    const std::string_view rest = digits.substr(1);
    const bool number = !rest.empty() && rest.find_first_not_of("0123456789") == std::string_view::npos;
    if (number && rest.find_first_not_of('0') != std::string_view::npos) return std::string("must be >= 0");
    if (!number) return "expected an integer";
    out = 0;  // "-0"
    return std::nullopt;
  }
  T v{};
  const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), v);
  if (ec == std::errc::result_out_of_range && end == digits.data() + digits.size())
    return "out of range [" + std::to_string(L::min()) + ", " + std::to_string(L::max()) + "]";
  if (ec != std::errc() || end != digits.data() + digits.size()) return "expected an integer";
  out = v;
  return std::nullopt;
}

}  // namespace switchtune
