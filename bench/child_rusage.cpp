// child_rusage RESULT_FILE PROGRAM [ARGS...]: run PROGRAM (fork + execv; the
// same stdin, stdout and stderr), wait for it (wait4) and write one line to
// RESULT_FILE: "<exited 1|0> <exit status or signal> <ru_maxrss KiB>".
// Exit 0 when the line was written (whatever PROGRAM did), 1 otherwise.
//
// The whole-program peak RSS benchmarks (bench_tuner) start programs through
// this helper because a child's ru_maxrss is not its own: posix_spawn (vfork)
// lends the child the parent's address space until exec, and Linux keeps the
// peak of that space in the child's ru_maxrss; fork copies the parent's
// anonymous memory, with the same effect. A child of the benchmark process
// would report at least the benchmark process's peak. This helper is small, so
// the program it forks starts from < 1 MiB and reports its own peak.
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: child_rusage RESULT_FILE PROGRAM [ARGS...]\n");
    return 1;
  }
  const pid_t pid = fork();
  if (pid < 0) {
    std::fprintf(stderr, "child_rusage: fork: %s\n", std::strerror(errno));
    return 1;
  }
  if (pid == 0) {
    execv(argv[2], argv + 2);
    std::fprintf(stderr, "child_rusage: cannot run %s: %s\n", argv[2], std::strerror(errno));
    _exit(127);
  }
  int status = 0;
  rusage ru{};
  pid_t w;
  while ((w = wait4(pid, &status, 0, &ru)) < 0 && errno == EINTR) {
  }
  if (w < 0) {
    std::fprintf(stderr, "child_rusage: wait4: %s\n", std::strerror(errno));
    return 1;
  }
  std::FILE* f = std::fopen(argv[1], "w");
  if (!f) {
    std::fprintf(stderr, "child_rusage: %s: %s\n", argv[1], std::strerror(errno));
    return 1;
  }
  const bool exited = WIFEXITED(status);
  std::fprintf(f, "%d %d %ld\n", exited ? 1 : 0, exited ? WEXITSTATUS(status) : WTERMSIG(status), ru.ru_maxrss);
  return std::fclose(f) == 0 ? 0 : 1;
}
