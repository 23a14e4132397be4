#include "recap/reports/gnuplot.h"

#include <fcntl.h>
#include <fmt/core.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <sstream>
#include <vector>

namespace recap::reports {
namespace {

std::string MissingMessage(const std::string& program) {
  return fmt::format(
      "gnuplot not found (tried '{}'): recap report draws its figures with gnuplot; install "
      "the Debian package gnuplot-nox (scripts/install-deps does) or pass its path",
      program);
}

}  // namespace

bool GnuplotAvailable(const std::string& program) {
  if (program.find('/') != std::string::npos) return access(program.c_str(), X_OK) == 0;
  const char* path = std::getenv("PATH");
  std::istringstream dirs(path ? path : "/usr/bin:/bin");
  std::string dir;
  while (std::getline(dirs, dir, ':')) {
    if (dir.empty()) dir.push_back('.');
    if (access((dir + "/" + program).c_str(), X_OK) == 0) return true;
  }
  return false;
}

void RunGnuplot(const std::filesystem::path& script, const std::filesystem::path& directory,
                const GnuplotOptions& options) {
  if (!GnuplotAvailable(options.program)) throw GnuplotError(MissingMessage(options.program));
  int err_pipe[2], exec_pipe[2];
  if (pipe2(err_pipe, O_CLOEXEC) != 0 || pipe2(exec_pipe, O_CLOEXEC) != 0) {
    throw GnuplotError(fmt::format("gnuplot: pipe: {}", std::strerror(errno)));
  }
  const std::string dir = directory.string(), file = script.string();
  const pid_t pid = fork();
  if (pid < 0) throw GnuplotError(fmt::format("gnuplot: fork: {}", std::strerror(errno)));
  if (pid == 0) {
    // Child: only async-signal-safe calls until exec.
    const int null_fd = open("/dev/null", O_RDONLY);
    if (null_fd >= 0) dup2(null_fd, STDIN_FILENO);
    dup2(err_pipe[1], STDOUT_FILENO);
    dup2(err_pipe[1], STDERR_FILENO);
    int code = 0;
    if (chdir(dir.c_str()) != 0) {
      code = errno;
    } else {
      char* argv[] = {const_cast<char*>(options.program.c_str()), const_cast<char*>(file.c_str()),
                      nullptr};
      execvp(argv[0], argv);
      code = errno;
    }
    [[maybe_unused]] ssize_t n = write(exec_pipe[1], &code, sizeof code);
    _exit(127);
  }
  close(err_pipe[1]);
  close(exec_pipe[1]);

  std::string output;
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::duration<double>(options.timeout_s);
  bool timed_out = false;
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) {
      timed_out = true;
      break;
    }
    pollfd p{err_pipe[0], POLLIN, 0};
    const int r = poll(&p, 1, static_cast<int>(std::min<long long>(left.count(), 1000)));
    if (r < 0 && errno == EINTR) continue;
    if (r > 0) {
      char buf[4096];
      const ssize_t n = read(err_pipe[0], buf, sizeof buf);
      if (n <= 0) break;  // EOF: the child closed its output (it exited)
      if (output.size() < 16384) output.append(buf, static_cast<size_t>(n));
    }
  }
  if (timed_out) kill(pid, SIGKILL);
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  int exec_errno = 0;
  const ssize_t got = read(exec_pipe[0], &exec_errno, sizeof exec_errno);
  close(err_pipe[0]);
  close(exec_pipe[0]);
  if (got == static_cast<ssize_t>(sizeof exec_errno)) {
    if (exec_errno == ENOENT) throw GnuplotError(MissingMessage(options.program));
    throw GnuplotError(fmt::format("cannot start {} in {}: {}", options.program, dir,
                                   std::strerror(exec_errno)));
  }
  if (timed_out) {
    throw GnuplotError(fmt::format("gnuplot {} (in {}) did not finish within {} s and was killed",
                                   file, dir, options.timeout_s));
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    throw GnuplotError(fmt::format("gnuplot {} (in {}) failed (status {}): {}", file, dir,
                                   WIFEXITED(status) ? WEXITSTATUS(status) : -1, output));
  }
}

}  // namespace recap::reports
