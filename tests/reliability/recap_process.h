// Runs the real `recap` binary (RECAP_EXECUTABLE) in a folder, as a user would, and takes
// snapshots of a folder's files so that a test can prove a failed command wrote nothing.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace recap::reliability {

struct Outcome {
  int status = -1;  // exit status, or 128 + signal number
  std::string err;
};

inline std::string ReadFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

inline void WriteFile(const std::filesystem::path& path, const std::string& content) {
  std::filesystem::create_directories(path.parent_path());
  std::ofstream(path, std::ios::binary) << content;
}

// Starts `recap args...` in `cwd` with stdout to /dev/null and stderr to `err_path`.
inline pid_t StartRecap(const std::vector<std::string>& args, const std::filesystem::path& cwd,
                        const std::filesystem::path& err_path) {
  std::vector<std::string> storage = {RECAP_EXECUTABLE};
  storage.insert(storage.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& arg : storage) argv.push_back(arg.data());
  argv.push_back(nullptr);
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error(std::string("fork: ") + std::strerror(errno));
  if (pid == 0) {
    // Child: only async-signal-safe calls until exec.
    if (chdir(cwd.c_str()) != 0) _exit(127);
    const int in = open("/dev/null", O_RDONLY);
    const int out = open("/dev/null", O_WRONLY);
    const int err = open(err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (in < 0 || out < 0 || err < 0) _exit(127);
    dup2(in, STDIN_FILENO);
    dup2(out, STDOUT_FILENO);
    dup2(err, STDERR_FILENO);
    execv(RECAP_EXECUTABLE, argv.data());
    _exit(127);
  }
  return pid;
}

inline int WaitStatus(pid_t pid) {
  int wait_status = 0;
  while (waitpid(pid, &wait_status, 0) < 0 && errno == EINTR) {
  }
  return WIFEXITED(wait_status) ? WEXITSTATUS(wait_status) : 128 + WTERMSIG(wait_status);
}

inline Outcome RunRecap(const std::vector<std::string>& args, const std::filesystem::path& cwd) {
  const std::filesystem::path err_path =
      std::filesystem::temp_directory_path() /
      ("recap_reliability_err_" + std::to_string(getpid()) + ".txt");
  Outcome run;
  run.status = WaitStatus(StartRecap(args, cwd, err_path));
  run.err = ReadFile(err_path);
  std::filesystem::remove(err_path);
  return run;
}

// Every regular file under `root` (relative path -> content), and every folder (-> "<dir>").
using Snapshot = std::map<std::string, std::string>;
inline Snapshot TakeSnapshot(const std::filesystem::path& root) {
  Snapshot files;
  for (const auto& entry : std::filesystem::recursive_directory_iterator(root)) {
    const std::string rel = std::filesystem::relative(entry.path(), root).string();
    files[rel] = entry.is_directory() ? "<dir>" : ReadFile(entry.path());
  }
  return files;
}

// A fresh, empty folder for one test case.
inline std::filesystem::path FreshDirectory(const std::string& name) {
  const std::filesystem::path dir = std::filesystem::path(RECAP_BINARY_DIR) /
                                    "tests/reliability/work" / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

}  // namespace recap::reliability
