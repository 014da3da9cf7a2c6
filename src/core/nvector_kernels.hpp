#pragma once
/// @file nvector_kernels.hpp
/// A SUNDIALS vector operation specialised for the 4-element state of a
/// 2-link arm. ARKODE's ERK stage and solution sums go through
/// N_VLinearCombination; the serial implementation's loops over a length it
/// does not know at compile time took 37 % of an accurate-mode cycle
/// (callgrind). This kernel keeps the four sums in registers and does the
/// same operations in the same order, so its results are bit for bit those of
/// N_VLinearCombination_Serial, which stays the yardstick (tests/test_fast_paths.cpp)
/// and handles every other case.

#include <nvector/nvector_serial.h>

namespace switchtune {

/// N_VLinearCombination of `nvec` serial vectors of length 4 (z = sum c_i X_i);
/// other lengths, nvec <= 2 and a z that is one of X[1..] go to
/// N_VLinearCombination_Serial.
int linear_combination_4(int nvec, sunrealtype* c, N_Vector* x, N_Vector z);

/// Installs linear_combination_4 in `v`'s operations if v has length 4 (its
/// clones inherit it). @returns whether it was installed.
bool use_small_vector_kernels(N_Vector v);

}  // namespace switchtune
