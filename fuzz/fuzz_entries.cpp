#include "fuzz_entries.hpp"

#include <string>
#include <vector>

#include "switchtune/io/scenario.hpp"
#include "switchtune/core/types.hpp"
#include "switchtune/io/gains_file.hpp"

namespace switchtune_fuzz {

using namespace switchtune;

namespace {

/// Parse and build; InputError is the expected failure.
int parse_and_build(const std::string& yaml, const std::string& source, const std::vector<OverrideGroup>& groups) {
  try {
    const Scenario sc = parse_scenario(yaml, source, groups);
    const SystemModel sys = build_system(sc);
    const InitialState is = initial_state(sc);
    (void)sys;
    (void)is;
    return kAccepted;
  } catch (const InputError&) {
    return kRejected;
  }
}

}  // namespace

int fuzz_scenario_input(const std::uint8_t* data, std::size_t size) {
  if (size > kMaxFuzzInputBytes) return kRejected;
  const std::string input(reinterpret_cast<const char*>(data), size);
  std::string yaml = input;
  std::vector<std::string> sets;
  // The separator is a whole line "----" (at the start or after a newline).
  std::size_t sep = std::string::npos;
  for (std::size_t pos = 0; pos <= input.size();) {
    const std::size_t eol = input.find('\n', pos);
    const std::size_t end = eol == std::string::npos ? input.size() : eol;
    if (input.compare(pos, end - pos, "----") == 0) {
      sep = pos;
      break;
    }
    if (eol == std::string::npos) break;
    pos = eol + 1;
  }
  if (sep != std::string::npos) {
    yaml = input.substr(0, sep);
    std::size_t pos = input.find('\n', sep);
    pos = pos == std::string::npos ? input.size() : pos + 1;
    while (pos < input.size()) {  // one override per line; no empty line after a final newline
      const std::size_t eol = input.find('\n', pos);
      const std::size_t end = eol == std::string::npos ? input.size() : eol;
      sets.push_back(input.substr(pos, end - pos));
      pos = end + 1;
    }
  }
  return parse_and_build(yaml, "fuzz.yaml", {OverrideGroup{sets, "--set"}});
}

int fuzz_gains_input(const std::uint8_t* data, std::size_t size) {
  if (size > kMaxFuzzInputBytes) return kRejected;
  const std::string text(reinterpret_cast<const char*>(data), size);
  GainsFile g;
  try {
    g = parse_gains(text, "gains.yaml");
  } catch (const InputError&) {
    return kRejected;
  }
  return parse_and_build(embedded_paper_scenario_yaml(), "<embedded paper.yaml>", {OverrideGroup{g.overrides, g.path}});
}

}  // namespace switchtune_fuzz
