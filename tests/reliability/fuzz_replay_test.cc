// Replays a libFuzzer target's corpus (tests/fuzz_corpus/<target>/: seeds and every crasher
// found and fixed) through its LLVMFuzzerTestOneInput, built with the ordinary compiler. The
// target aborts on a broken invariant and lets unexpected exceptions escape, so each file
// passing here, also in the ASan/UBSan pass of scripts/test, means no crash, leak or sanitizer
// report (docs/reliability.md).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

namespace recap::reliability {
namespace {

std::string ReadFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

std::vector<std::filesystem::path> CorpusFiles() {
  std::vector<std::filesystem::path> files;
  for (const auto& entry : std::filesystem::directory_iterator(RECAP_FUZZ_CORPUS)) {
    if (entry.is_regular_file()) files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

// RECAP_FUZZ_SUITE names the suite after the target (ScenarioFuzzerCorpus, ...): one ctest
// name per replayer.
TEST(RECAP_FUZZ_SUITE, HasSeeds) { EXPECT_GE(CorpusFiles().size(), 5u) << RECAP_FUZZ_CORPUS; }

TEST(RECAP_FUZZ_SUITE, EveryFileReplaysWithoutCrashOrUnexpectedException) {
  for (const std::filesystem::path& file : CorpusFiles()) {
    SCOPED_TRACE(file.string());
    const std::string data = ReadFile(file);
    EXPECT_NO_THROW(LLVMFuzzerTestOneInput(reinterpret_cast<const uint8_t*>(data.data()),
                                           data.size()));
  }
}

}  // namespace
}  // namespace recap::reliability
