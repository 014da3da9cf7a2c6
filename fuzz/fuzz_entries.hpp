#pragma once
/// @file fuzz_entries.hpp
/// The fuzzed input paths as plain functions, shared by the libFuzzer targets
/// (fuzz_scenario.cpp, fuzz_gains.cpp) and the corpus regression test
/// (tests/test_fuzz_corpus.cpp).
///
/// Both return kAccepted or kRejected. The only exception they catch is
/// InputError (the expected outcome of bad input): any other exception leaves
/// them, so libFuzzer reports it as a crash and the regression test fails.

#include <cstddef>
#include <cstdint>

namespace switchtune_fuzz {

/// Longer inputs are ignored (kRejected).
inline constexpr std::size_t kMaxFuzzInputBytes = 64u << 10;

inline constexpr int kAccepted = 0;  ///< parsed and built
inline constexpr int kRejected = 1;  ///< an InputError (or too long)

/// Scenario input: the bytes up to the first line "----" (or all of them) are
/// the scenario YAML; each following line is one `--set` override. Runs
/// parse_scenario with the overrides (as `simulate --set`), then build_system
/// and initial_state. Never simulates.
int fuzz_scenario_input(const std::uint8_t* data, std::size_t size);

/// Gains input: the text of a gains file. Runs parse_gains, then applies the
/// overrides it yields to the embedded paper scenario (as `verifier --gains`)
/// and runs build_system and initial_state.
int fuzz_gains_input(const std::uint8_t* data, std::size_t size);

}  // namespace switchtune_fuzz
