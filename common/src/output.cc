#include "recap/common/output.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <stdio.h>  // renameat2, RENAME_EXCHANGE (glibc >= 2.28)

#include <atomic>
#include <chrono>
#include <thread>
#include <cerrno>
#include <cstring>
#include <ctime>
#include <fstream>
#include <random>
#include <stdexcept>
#include <system_error>

namespace recap::common {
namespace fs = std::filesystem;

namespace {

std::string UniqueSuffix() {
  static thread_local std::mt19937_64 rng(std::random_device{}() ^
                                          static_cast<std::uint64_t>(::getpid()));
  return fmt::format("{}-{}", ::getpid(), rng() % 1000000000ULL);
}

[[noreturn]] void Fail(const std::string& what, const fs::path& path, int err) {
  throw std::runtime_error(
      fmt::format("cannot {} '{}': {}", what, path.string(), std::strerror(err)));
}

void SyncDirectory(const fs::path& dir) {
  const int fd = ::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
}

std::atomic<bool> g_wait_for_locks{false};

// Reads the whole (small) lock file from the start.
std::string ReadHolder(int fd) {
  std::string text;
  char buf[512];
  for (off_t at = 0;;) {
    const ssize_t n = ::pread(fd, buf, sizeof buf, at);
    if (n <= 0) break;
    text.append(buf, static_cast<size_t>(n));
    at += n;
  }
  while (!text.empty() && (text.back() == '\n' || text.back() == '\0')) text.pop_back();
  return text;
}

// A file system without locks (a Lustre mounted without -o flock, an NFS without lockd
// answering) says so with one of these rather than EWOULDBLOCK.
bool LocksUnsupported(int err) { return err == ENOLCK || err == ENOSYS || err == EOPNOTSUPP; }

std::string CommandLine() {
  std::string text;
  std::ifstream in("/proc/self/cmdline", std::ios::binary);
  for (std::string arg; std::getline(in, arg, '\0');) {
    if (!text.empty()) text += ' ';
    text += arg.find(' ') == std::string::npos ? arg : "'" + arg + "'";
  }
  return text;
}

}  // namespace

void SetWaitForLocks(bool wait) { g_wait_for_locks.store(wait); }
bool WaitForLocks() { return g_wait_for_locks.load(); }

std::string FileLock::ThisProcess() {
  char host[256] = "?";
  ::gethostname(host, sizeof host - 1);
  static const std::time_t started = std::time(nullptr);  // first use: when the lock is taken
  std::tm utc{};
  ::gmtime_r(&started, &utc);
  char when[64];
  std::strftime(when, sizeof when, "%Y-%m-%d %H:%M:%S UTC", &utc);
  return fmt::format("host {}, pid {}, since {}: {}", host, ::getpid(), when, CommandLine());
}

fs::path FileLock::For(const fs::path& target) {
  fs::path p = target;
  if (p.filename().empty()) p = p.parent_path();  // "dir/" -> "dir"
  if (p.empty() || p.filename() == "." || p.filename() == "..") {
    p = fs::absolute(p.empty() ? fs::path(".") : p).lexically_normal();
    if (p.filename().empty()) p = p.parent_path();
  }
  return p.parent_path() / fmt::format(".{}.lock", p.filename().string());
}

std::string FileLock::HeldBy(const fs::path& lock_path) {
  const int fd = ::open(lock_path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return "";
  std::string holder;
  if (::flock(fd, LOCK_SH | LOCK_NB) == 0) {
    ::flock(fd, LOCK_UN);
  } else if (errno == EWOULDBLOCK) {
    holder = ReadHolder(fd);
    if (holder.empty()) holder = "another process (not recorded yet)";
  }
  ::close(fd);
  return holder;
}

FileLock::FileLock(fs::path lock_path, Mode mode, std::string subject)
    : path_(std::move(lock_path)), mode_(mode) {
  const int operation = mode == Mode::kExclusive ? LOCK_EX : LOCK_SH;
  bool told = false;
  // Pseudocode: open (create) the file; lock it; if its last holder removed it meanwhile
  // (the path is gone or names a new file), the lock is on a dead file: start again.
  for (;;) {
    fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ < 0) Fail("create the lock file", path_, errno);
    int locked = ::flock(fd_, operation | LOCK_NB);
    // A shared lock is refused only by an exclusive holder, and for a moment by the last
    // shared holder leaving (it takes the lock exclusively to remove the file): try a few
    // more times before calling the folder busy.
    for (int retry = 0; locked != 0 && errno == EWOULDBLOCK && mode == Mode::kShared &&
                        retry < 10;
         ++retry) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
      locked = ::flock(fd_, operation | LOCK_NB);
    }
    if (locked != 0) {
      const int err = errno;
      if (LocksUnsupported(err)) {
        fmt::print(stderr,
                   "recap: warning: cannot lock '{}' ({}): nothing stops a second process "
                   "from writing {} at the same time\n",
                   path_.string(), std::strerror(err), subject);
        ::close(fd_);
        ::unlink(path_.c_str());
        fd_ = -1;
        return;
      }
      if (err != EWOULDBLOCK) {
        ::close(fd_);
        Fail("lock", path_, err);
      }
      std::string holder = ReadHolder(fd_);
      if (holder.empty()) {
        holder = mode == Mode::kExclusive
                     ? "other recap processes sharing it (shards of a study, or one that has "
                       "not recorded itself yet)"
                     : "another process (not recorded yet)";
      }
      if (!WaitForLocks()) {
        ::close(fd_);
        fd_ = -1;
        throw FolderInUse(fmt::format(
            "{} is in use by {}; wait until it ends, or run with --wait-lock (or "
            "RECAP_WAIT_LOCK=1) to wait for it (lock file {})",
            subject, holder, path_.string()));
      }
      if (!told) fmt::print(stderr, "recap: waiting for {}, in use by {}\n", subject, holder);
      told = true;
      while (::flock(fd_, operation) != 0) {
        if (errno == EINTR) continue;
        const int e = errno;
        ::close(fd_);
        Fail("lock", path_, e);
      }
    }
    struct stat held {}, named {};
    if (::fstat(fd_, &held) == 0 && ::stat(path_.c_str(), &named) == 0 &&
        held.st_dev == named.st_dev && held.st_ino == named.st_ino) {
      break;
    }
    ::close(fd_);
  }
  // Exclusive: this process is the only holder and records itself. Shared: the only holders
  // are other shared ones, which record nothing, so a line left by a killed exclusive
  // holder is stale and goes.
  if (::ftruncate(fd_, 0) == 0 && mode == Mode::kExclusive) {
    const std::string line = ThisProcess() + "\n";
    if (::pwrite(fd_, line.data(), line.size(), 0) < 0) {
      // The lock holds without its description; a refused process says "not recorded".
    }
  }
}

FileLock::~FileLock() {
  if (fd_ < 0) return;
  // The last holder removes the file, still holding the lock: a process that opened it
  // meanwhile finds it gone once it gets the lock, and starts again on a new file. A shared
  // holder is the last one if it can take the lock exclusively (the conversion may drop
  // the shared lock first: no matter, it is leaving).
  if (mode_ == Mode::kExclusive || ::flock(fd_, LOCK_EX | LOCK_NB) == 0) {
    if (::ftruncate(fd_, 0) != 0) {
      // Harmless: the file goes next.
    }
    ::unlink(path_.c_str());
  }
  ::close(fd_);  // releases the lock
}

void WriteFileAtomically(const fs::path& path, const std::string& content) {
  const fs::path tmp =
      path.parent_path() / fmt::format(".{}.tmp-{}", path.filename().string(), UniqueSuffix());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) Fail("create", tmp, errno);
  size_t done = 0;
  while (done < content.size()) {
    const ssize_t n = ::write(fd, content.data() + done, content.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      ::close(fd);
      ::unlink(tmp.c_str());
      Fail("write", tmp, err);
    }
    done += static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    Fail("flush", tmp, err);
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    Fail("rename into", path, err);
  }
  SyncDirectory(path.parent_path());
}

ResultDirectory::ResultDirectory(fs::path final_path, bool force)
    : final_(std::move(final_path)), force_(force) {
  if (final_.filename().empty()) final_ = final_.parent_path();  // "dir/" -> "dir"
  std::error_code ec;
  const fs::path parent = final_.has_parent_path() ? final_.parent_path() : fs::path(".");
  fs::create_directories(parent, ec);
  if (ec) Fail("create", parent, ec.value());
  lock_ = std::make_unique<FileLock>(FileLock::For(final_), FileLock::Mode::kExclusive,
                                     fmt::format("output folder '{}'", final_.string()));
  if (fs::exists(final_, ec) && !force_) {
    // A usage error (exit status 2, cli/commands.h), not an internal one.
    throw std::invalid_argument(fmt::format(
        "output folder '{}' already exists{}: choose another --out or pass --force to replace it",
        final_.string(), fs::is_directory(final_, ec) ? "" : " (as a file)"));
  }
  staging_ = parent / fmt::format(".{}.staging-{}", final_.filename().string(), UniqueSuffix());
  fs::create_directory(staging_, ec);
  if (ec) Fail("create", staging_, ec.value());
}

ResultDirectory::~ResultDirectory() {
  if (!committed_) {
    std::error_code ec;
    fs::remove_all(staging_, ec);
  }
}

void ResultDirectory::Commit() {
  SyncDirectory(staging_);
  std::error_code ec;
  fs::path old;
  if (fs::exists(final_, ec)) {
    if (!force_) {
      throw std::runtime_error(
          fmt::format("output folder '{}' appeared while writing", final_.string()));
    }
    // Swap the two folders in one step where the file system can: the final name always
    // holds a complete result, and a kill before the clean-up leaves the old one under the
    // staging name.
    if (::renameat2(AT_FDCWD, staging_.c_str(), AT_FDCWD, final_.c_str(), RENAME_EXCHANGE) == 0) {
      committed_ = true;
      SyncDirectory(final_.has_parent_path() ? final_.parent_path() : fs::path("."));
      fs::remove_all(staging_, ec);
      return;
    }
    // Otherwise move the old result aside first: a kill between the two renames leaves it
    // intact under the .replaced name, never a half-written folder under the final name.
    old = final_.parent_path() /
          fmt::format(".{}.replaced-{}", final_.filename().string(), UniqueSuffix());
    if (::rename(final_.c_str(), old.c_str()) != 0) Fail("move aside", final_, errno);
  }
  if (::rename(staging_.c_str(), final_.c_str()) != 0) {
    const int err = errno;
    if (!old.empty()) ::rename(old.c_str(), final_.c_str());
    Fail("rename into", final_, err);
  }
  committed_ = true;
  SyncDirectory(final_.has_parent_path() ? final_.parent_path() : fs::path("."));
  if (!old.empty()) fs::remove_all(old, ec);
}

}  // namespace recap::common
