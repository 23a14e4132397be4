// The sections of `recap tune`, `recap estimate` and `recap montecarlo` folders, one file each:
//   tune_section.cc        tune.json, history.csv (convergence), landscape.csv (heat map)
//   estimate_section.cc    estimate.json (estimates against the truth), residuals.csv
//   montecarlo_section.cc  runs.csv and summary.json (outcomes, t_c, maps, sensitivity)
// Each reads the files it finds and shows what they hold; a missing file is a note. This
// header holds what they share (study_sections.cc).
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "document.h"

namespace recap::reports::internal {

// A file parsed as JSON.
nlohmann::json ReadJson(const std::filesystem::path& p);

// The folder's own name, also when it is given with a trailing slash ("results/tune/").
std::string FolderName(const std::filesystem::path& folder);

// A sampled or tuned key as an axis label: as written (no enhanced text) and in \texttt for
// LaTeX.
std::string KeyLabel(const std::string& key);

// Named x tics at 0, 1, 2, ... in both label forms, for a figure with one x position per
// named thing (a parameter, a sampled key).
class XTics {
 public:
  // The next tic (at index size()) and its LaTeX label.
  void Add(const std::string& plain, const std::string& latex);
  int size() const { return count_; }
  // gnuplot code setting the tics: `set xtics <options>(...)`, noenhanced for the plain
  // labels; `options` ends with a space when given ("rotate by -30 ").
  std::string Command(const std::string& options = "") const;

 private:
  std::string plain_, latex_;
  int count_ = 0;
};

}  // namespace recap::reports::internal
