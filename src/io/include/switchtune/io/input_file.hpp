#pragma once
/// @file input_file.hpp
/// Reading a file that came from somebody else (a scenario, a gains file, a
/// scenario set, a tuner's record file to resume from): untrusted input. It
/// must be a regular file of bounded size; a FIFO, a device or a directory is
/// refused without blocking, and a file that grows while it is read is
/// refused rather than read without end.

#include <cstddef>
#include <string>

namespace switchtune {

/// Largest input file (scenario, gains, scenario set, tuner summary) read [bytes].
inline constexpr std::size_t kMaxInputFileBytes = 4u << 20;

/// How a file is opened.
struct InputFileLimits {
  std::size_t max_bytes = kMaxInputFileBytes;
  bool follow_symlink = true;  ///< false: a symbolic link as the last component is refused
};

/// The text of an input file: a readable regular file of at most
/// `limits.max_bytes` (so not a directory, a device or a FIFO: the file is
/// opened non-blocking and checked on the open descriptor, so swapping it
/// for a FIFO after a check cannot block). `what` names it in messages
/// ("scenario file"). @throws InputError naming the path.
std::string read_input_file(const std::string& path, const std::string& what, const InputFileLimits& limits = {});

}  // namespace switchtune
