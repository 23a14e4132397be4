// What the sections of tune, estimate and montecarlo folders share (study_sections.h).
#include "study_sections.h"

#include <fmt/core.h>

#include "recap/reports/csv.h"

namespace recap::reports::internal {

namespace fs = std::filesystem;

nlohmann::json ReadJson(const fs::path& p) { return nlohmann::json::parse(ReadTextFile(p)); }

std::string FolderName(const fs::path& folder) {
  fs::path p = folder.lexically_normal();
  if (p.filename().empty()) p = p.parent_path();
  if (p.filename().empty() || p.filename() == "." || p.filename() == "..") {
    p = fs::absolute(folder).lexically_normal();
    if (p.filename().empty()) p = p.parent_path();
  }
  return p.filename().string();
}

std::string KeyLabel(const std::string& key) {
  return L(key, "\\texttt{" + EscapeLatex(key) + "}") + " noenhanced";
}

void XTics::Add(const std::string& plain, const std::string& latex) {
  const char* sep = count_ ? ", " : "";
  plain_ += fmt::format("{}{} {}", sep, GnuplotString(plain), count_);
  latex_ += fmt::format("{}{} {}", sep, GnuplotString(latex), count_);
  ++count_;
}

std::string XTics::Command(const std::string& options) const {
  return IfTex(fmt::format("    set xtics {}({})", options, latex_),
               fmt::format("    set xtics noenhanced {}({})", options, plain_));
}

}  // namespace recap::reports::internal
