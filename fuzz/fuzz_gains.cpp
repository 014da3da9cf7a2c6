// libFuzzer target: gains file text (fuzz_entries.hpp).
#include <cstddef>
#include <cstdint>

#include "fuzz_entries.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  (void)switchtune_fuzz::fuzz_gains_input(data, size);
  return 0;
}
