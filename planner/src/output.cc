#include "recap/planner/output.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <unistd.h>

#include <stdio.h>  // renameat2, RENAME_EXCHANGE (glibc >= 2.28)

#include <cerrno>
#include <charconv>
#include <cstring>
#include <fstream>
#include <random>
#include <stdexcept>
#include <system_error>

namespace recap::planner {
namespace fs = std::filesystem;

namespace {

std::string UniqueSuffix() {
  static thread_local std::mt19937_64 rng(std::random_device{}() ^
                                          static_cast<std::uint64_t>(::getpid()));
  return fmt::format("{}-{}", ::getpid(), rng() % 1000000000ULL);
}

[[noreturn]] void Fail(const std::string& what, const fs::path& path, int err) {
  throw std::runtime_error(fmt::format("cannot {} '{}': {}", what, path.string(), std::strerror(err)));
}

void SyncDirectory(const fs::path& dir) {
  const int fd = ::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
}

}  // namespace

std::string FormatNumber(double value) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, value);
  return std::string(buf, r.ptr);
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
  if (fs::exists(final_, ec) && !force_) {
    // A usage error (exit status 2, cli/commands.h), not an internal one.
    throw std::invalid_argument(fmt::format(
        "output folder '{}' already exists{}: choose another --out or pass --force to replace it",
        final_.string(), fs::is_directory(final_, ec) ? "" : " (as a file)"));
  }
  const fs::path parent = final_.has_parent_path() ? final_.parent_path() : fs::path(".");
  fs::create_directories(parent, ec);
  if (ec) Fail("create", parent, ec.value());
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
      throw std::runtime_error(fmt::format("output folder '{}' appeared while writing", final_.string()));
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

}  // namespace recap::planner
