#include "switchtune/io/input_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "switchtune/core/types.hpp"

namespace switchtune {

namespace {

/// Closes the descriptor on every way out.
struct Fd {
  int fd = -1;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
};

}  // namespace

std::string read_input_file(const std::string& path, const std::string& what, const InputFileLimits& limits) {
  const std::string cannot = path + ": cannot open the " + what;
  if (path.empty()) throw InputError("(empty path): cannot open the " + what);
  // O_NONBLOCK: opening a FIFO with no writer returns at once (and a FIFO is
  // refused below); O_NOCTTY: a terminal never becomes ours.
  const int flags = O_RDONLY | O_NONBLOCK | O_NOCTTY | O_CLOEXEC | (limits.follow_symlink ? 0 : O_NOFOLLOW);
  Fd f{::open(path.c_str(), flags)};
  if (f.fd < 0) {
    const int e = errno;
    if (e == ELOOP && !limits.follow_symlink) throw InputError(path + ": a symbolic link (a " + what + " must be a file of its own)");
    if (e == ENOENT || e == ENOTDIR) throw InputError(cannot);
    throw InputError(cannot + ": " + std::strerror(e));
  }
  struct stat st {};
  if (::fstat(f.fd, &st) != 0) throw InputError(cannot + ": " + std::strerror(errno));
  if (!S_ISREG(st.st_mode))
    throw InputError(path + ": not a regular file (a " + what + " must be a file, not a directory, a device or a FIFO)");
  const auto size = static_cast<std::size_t>(st.st_size);
  if (size > limits.max_bytes)
    throw InputError(path + ": " + std::to_string(size) + " bytes: larger than the limit of " + std::to_string(limits.max_bytes) +
                     " bytes for a " + what);
  // A regular file does not block: back to blocking reads. Read at most one
  // byte beyond the limit, so a file that grows meanwhile is caught.
  ::fcntl(f.fd, F_SETFL, ::fcntl(f.fd, F_GETFL) & ~O_NONBLOCK);
  std::string text(size + 1, '\0');
  std::size_t got = 0;
  while (got < text.size()) {
    const ssize_t n = ::read(f.fd, text.data() + got, text.size() - got);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw InputError(cannot + ": " + std::strerror(errno));
    if (n == 0) break;
    got += static_cast<std::size_t>(n);
    if (got > limits.max_bytes)
      throw InputError(path + ": grew beyond the limit of " + std::to_string(limits.max_bytes) + " bytes for a " + what + " while read");
    if (got == text.size()) text.resize(std::min(text.size() * 2, limits.max_bytes + 1), '\0');
  }
  text.resize(got);
  return text;
}

}  // namespace switchtune
