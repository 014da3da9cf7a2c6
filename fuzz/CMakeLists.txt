# libFuzzer targets (SWITCHTUNE_FUZZ=ON, clang only). scripts/fuzz.sh configures
# build-fuzz/ so that every library is compiled with
# -fsanitize=fuzzer-no-link,address,undefined and builds just these two targets.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "SWITCHTUNE_FUZZ needs clang (libFuzzer), e.g. CXX=clang++-14; got ${CMAKE_CXX_COMPILER_ID}")
endif()
set(SWITCHTUNE_FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)
foreach(t scenario gains)
  add_executable(fuzz_${t} fuzz_${t}.cpp fuzz_entries.cpp)
  target_compile_options(fuzz_${t} PRIVATE -Wall -Wextra -Wpedantic ${SWITCHTUNE_FUZZ_FLAGS})
  target_link_options(fuzz_${t} PRIVATE ${SWITCHTUNE_FUZZ_FLAGS})
  target_link_libraries(fuzz_${t} PRIVATE switchtune_io switchtune_verification)
endforeach()
