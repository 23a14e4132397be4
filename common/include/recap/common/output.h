// Writing results so that nothing is lost or half-written.
//
// ResultDirectory stages every file of a result in a hidden sibling folder and renames it
// into place in Commit(): a failure or a kill before Commit leaves the previous result (or
// none), never a mixture. An existing folder is replaced only with `force`.
//
//   ResultDirectory out("results/paper", /*force=*/false);   // throws if it exists
//   WriteFile(out.Path("summary.json"), text);
//   out.Commit();
//
// Locks. A result folder is written by one process at a time: ResultDirectory (and the
// study folders of recap::studies) hold a FileLock on `.NAME.lock` beside the folder while
// they write. The lock is flock(2) on that file, so it belongs to the open file and dies
// with the process, however it ends (SIGKILL included). The last holder removes the file
// when it is done; one left behind by a killed holder is harmless and never blocks the next
// run. The file holds the holder's host, pid, start time and command line, for the message
// that refuses a second writer:
//
//   FileLock lock(FileLock::For("results/x"), FileLock::Mode::kExclusive, "results/x");
//   // throws FolderInUse (a std::invalid_argument: exit status 2) naming the holder, or,
//   // after SetWaitForLocks(true), prints that it waits and blocks until the holder ends.
//
// The lock sits beside the folder, not in it, because the folder is replaced by a rename on
// Commit, removed by --force, or does not exist yet. Pitfalls: the locks are advisory (only
// recap takes them); a flock belongs to the open file, so a child that inherits the
// descriptor holds it too (ours is O_CLOEXEC; a test that takes the lock itself must do
// the same, or the recap it starts waits for itself); on NFS Linux turns flock into a POSIX (fcntl)
// lock that the server arbitrates between nodes (NFSv4, or NFSv3 with lockd), unless the file
// system is mounted with `nolock` or `local_lock=flock`, where it only protects against processes
// on the same node (docs/reliability.md). A file system that refuses locks (ENOLCK, ENOSYS,
// EOPNOTSUPP: a Lustre without -o flock) gets a warning on stderr and no lock.
#pragma once

#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>

namespace recap::common {

// Writes `content` to a temporary file beside `path`, flushes it and renames it over `path`.
// Throws std::runtime_error with the path and the system's reason on failure.
void WriteFileAtomically(const std::filesystem::path& path, const std::string& content);

// A folder (or shard) held by another process: a usage error (exit status 2).
class FolderInUse : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

// Whether a FileLock that is taken waits for its holder instead of refusing: a process-wide
// policy (like the umask) that only the command line sets (--wait-lock, RECAP_WAIT_LOCK).
void SetWaitForLocks(bool wait);
bool WaitForLocks();

class FileLock {
 public:
  enum class Mode {
    kExclusive,  // the only writer; writes its holder line into the lock file
    kShared,     // one of several cooperating writers (the shards of a study folder)
  };
  // Creates `lock_path` if needed and locks it. `subject` names what is locked in messages
  // ("results/x"). Throws FolderInUse when held (unless WaitForLocks()), std::runtime_error
  // when the file cannot be created.
  FileLock(std::filesystem::path lock_path, Mode mode, std::string subject);
  ~FileLock();  // the last holder removes the lock file; unlocks
  FileLock(const FileLock&) = delete;
  FileLock& operator=(const FileLock&) = delete;

  // `.NAME.lock` beside `target` (a folder or a file; a trailing slash is ignored).
  static std::filesystem::path For(const std::filesystem::path& target);
  // The holder line of a lock file that some process holds now, or "" when nobody holds it
  // (probed with a non-blocking shared lock, released at once).
  static std::string HeldBy(const std::filesystem::path& lock_path);
  // "host node7, pid 4242, since 2026-12-16 14:55:03 UTC: recap montecarlo s.toml ..."
  static std::string ThisProcess();

 private:
  std::filesystem::path path_;
  int fd_ = -1;
  Mode mode_ = Mode::kExclusive;
};

class ResultDirectory {
 public:
  // Takes the folder's FileLock (exclusive) first, then throws std::invalid_argument (a
  // usage error) if `final_path` exists and !force, std::runtime_error if it cannot be
  // created. The lock is released by the destructor, after the staging folder is gone.
  ResultDirectory(std::filesystem::path final_path, bool force);
  ~ResultDirectory();  // removes the staging folder unless committed
  ResultDirectory(const ResultDirectory&) = delete;
  ResultDirectory& operator=(const ResultDirectory&) = delete;

  // Where to write `name` before Commit.
  std::filesystem::path Path(const std::string& name) const { return staging_ / name; }
  const std::filesystem::path& final_path() const { return final_; }
  void Commit();

 private:
  std::filesystem::path final_, staging_;
  bool force_ = false, committed_ = false;
  std::unique_ptr<FileLock> lock_;
};

}  // namespace recap::common
