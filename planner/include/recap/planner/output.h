// Writing results so that nothing is lost or half-written.
//
// ResultDirectory stages every file of a result in a hidden sibling folder and renames it
// into place in Commit(): a failure or a kill before Commit leaves the previous result (or
// none), never a mixture. An existing folder is replaced only with `force`.
//
//   ResultDirectory out("results/paper", /*force=*/false);   // throws if it exists
//   WriteFile(out.Path("summary.json"), text);
//   out.Commit();
#pragma once

#include <filesystem>
#include <string>

namespace recap::planner {

// Writes `content` to a temporary file beside `path`, flushes it and renames it over `path`.
// Throws std::runtime_error with the path and the system's reason on failure.
void WriteFileAtomically(const std::filesystem::path& path, const std::string& content);

// Lexically sane number formatting for CSV/JSON: shortest round-trip representation.
std::string FormatNumber(double value);

class ResultDirectory {
 public:
  // Throws std::invalid_argument (a usage error) if `final_path` exists and !force,
  // std::runtime_error if it cannot be created.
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
};

}  // namespace recap::planner
