// The HTML report renders in headless Chromium (Debian package chromium): a screenshot is
// taken and is not blank, and the capture player's controls work (a scripted click advances
// the frame). Skipped when chromium is not installed.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <string>

namespace {

namespace fs = std::filesystem;

const char* kChromium = "/usr/bin/chromium";

std::string RunCommand(const std::string& command) {
  std::string out;
  FILE* p = popen(command.c_str(), "r");
  if (p == nullptr) return out;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  pclose(p);
  return out;
}

std::string Chromium(const fs::path& profile) {
  return std::string(kChromium) +
         " --headless --no-sandbox --disable-gpu --disable-background-networking"
         " --disable-component-update --disable-sync --no-first-run --user-data-dir=" +
         profile.string();
}

class BrowserTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("recap-browser-" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    const std::string cmd = std::string(RECAP_BINARY) + " simulate " + RECAP_SOURCE_DIR +
                            "/scenarios/paper-simulation.toml --set run.t_max=8 --quiet --report"
                            " --out " + (dir_ / "run").string();
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  void SetUp() override {
    if (!fs::exists(kChromium)) GTEST_SKIP() << "chromium not installed";
  }
  static fs::path Report() { return dir_ / "run" / "report" / "report.html"; }
  static fs::path dir_;
};

fs::path BrowserTest::dir_;

TEST_F(BrowserTest, ScreenshotOfTheReportIsNotBlank) {
  const fs::path shot = dir_ / "report.png", blank = dir_ / "blank.png";
  RunCommand(Chromium(dir_ / "profile1") + " --window-size=1200,900 --screenshot=" + shot.string() +
      " file://" + Report().string() + " 2>/dev/null");
  RunCommand(Chromium(dir_ / "profile2") +
             " --window-size=1200,900 --screenshot=" + blank.string() + " about:blank 2>/dev/null");
  ASSERT_TRUE(fs::exists(shot));
  ASSERT_TRUE(fs::exists(blank));
  // A blank page compresses to almost nothing; text, tables and figures do not.
  EXPECT_GT(fs::file_size(shot), 4 * fs::file_size(blank))
      << fs::file_size(shot) << " vs blank " << fs::file_size(blank);
}

TEST_F(BrowserTest, PlayerControlsAdvanceTheFrame) {
  // #selftest makes the page click "next frame" and "play" and write the frame it reached
  // into the title; the virtual time budget lets its one-second timer fire.
  const std::string dom = RunCommand(Chromium(dir_ / "profile3") +
                              " --virtual-time-budget=3000 --dump-dom 'file://" +
                              Report().string() + "#selftest' 2>/dev/null");
  std::smatch m;
  ASSERT_TRUE(std::regex_search(dom, m, std::regex("recap-selftest frame=([0-9]+)")))
      << dom.substr(0, 500);
  EXPECT_GT(std::stoi(m[1]), 0);
}

}  // namespace
