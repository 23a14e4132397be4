// The checkers the report tests rely on (report_checks.h) reject what they are meant to
// reject: broken markup, external references, malformed LaTeX tables, wrong numbers. A
// checker that passed everything would make those tests worthless.
#include <gtest/gtest.h>

#include "recap/reports/table.h"
#include "report_checks.h"

namespace {

using namespace recap::reports::testing;

class XmlCheck : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(XmllintAvailable())
        << "xmllint not found: install the Debian package libxml2-utils (scripts/install-deps)";
  }
};

TEST_F(XmlCheck, AcceptsPolyglotMarkup) {
  const std::string ok =
      "<!DOCTYPE html>\n<html xmlns=\"http://www.w3.org/1999/xhtml\" lang=\"en\"><head>"
      "<meta charset=\"utf-8\"/><title>t &amp; u</title>"
      "<style>/*<![CDATA[*/ a > b { } /*]]>*/</style></head><body><p>x<br/>y &lt; z &#39;</p>"
      "<svg xmlns=\"http://www.w3.org/2000/svg\" xmlns:xlink=\"http://www.w3.org/1999/xlink\">"
      "<use xlink:href=\"#a\"/></svg><input type=\"range\"/>"
      "<script>//<![CDATA[\nif (1 < 2 && 3 > 2) {}\n//]]></script></body></html>\n";
  EXPECT_EQ(XmlProblems(ok), "");
}

TEST_F(XmlCheck, RejectsBrokenMarkup) {
  const std::string head = "<!DOCTYPE html>\n<html><body>";
  const std::string tail = "</body></html>\n";
  for (const char* broken : {
           "<p>unclosed",                          // an element never closed
           "<p><b>crossed</p></b>",                // mismatched nesting
           "<p>a & b</p>",                         // a bare ampersand
           "<p>a &nbsp; b</p>",                    // an entity XML does not know
           "<meta charset=\"utf-8\">",             // a void element left open
           "<p>line<br>break</p>",                 //   likewise
           "<p class=x>unquoted</p>",              // an unquoted attribute
           "<p id=\"a\" id=\"b\">twice</p>",       // a repeated attribute
           "<script>if (1 < 2) {}</script>",       // script text without CDATA
           "<svg><use xlink:href=\"#a\"/></svg>",  // an undeclared prefix
       }) {
    EXPECT_NE(XmlProblems(head + broken + tail), "") << broken;
  }
  EXPECT_NE(XmlProblems("<html><body></body></html><p>after the root</p>"), "");
}

TEST(ExternalReferenceCheck, FlagsEveryWayToLoadSomething) {
  EXPECT_TRUE(
      ExternalReferences("<html xmlns=\"http://www.w3.org/1999/xhtml\"><a href=\"#x\">x</a>"
                         "<a href=\"figures/a.svg\">a</a><svg xmlns=\"http://www.w3.org/2000/svg\" "
                         "xmlns:xlink=\"http://www.w3.org/1999/xlink\"><use xlink:href=\"#p\"/>"
                         "<rect fill=\"url(#g)\"/></svg></html>")
          .empty());
  for (const char* bad : {
           "<img src=\"figures/a.png\"/>",
           "<script src=\"x.js\"></script>",
           "<a href=\"https://example.org/\">x</a>",
           "<a href=\"//cdn.example.org/x.css\">x</a>",
           "<a href=\"file:///etc/passwd\">x</a>",
           "<link rel=\"stylesheet\" href=\"style.css\"/>",
           "<style>@import 'x.css';</style>",
           "<div style=\"background: url(bg.png)\"></div>",
           "<use xlink:href=\"http://example.org/s.svg#a\"/>",
           "<iframe></iframe>",
           "<object data=\"x.svg\"></object>",
           "<p>see http://example.org</p>",
       }) {
    EXPECT_FALSE(ExternalReferences(std::string("<html>") + bad + "</html>").empty()) << bad;
  }
  const auto files = LinkedFiles(
      "<a href=\"#x\"></a><a href=\"tables/t.csv\"></a>"
      "<a href=\"https://e.org/\"></a>");
  ASSERT_EQ(files.size(), 1u);
  EXPECT_EQ(files[0], "tables/t.csv");
}

std::string GoodTable() {
  recap::reports::Table t("t", "A caption with 100% & more");
  t.AddColumn("name");
  t.AddColumn("value", "m/s");
  t.AddColumn("tiny");
  t.AddRow({recap::reports::Cell::Text("a_b"), recap::reports::Cell::Number(-1.23456, 3),
            recap::reports::Cell::Number(2.5e-12, 3)});
  t.AddRow({recap::reports::Cell::Text("c"), recap::reports::Cell::Missing(),
            recap::reports::Cell::Int(7)});
  return t.ToLatex();
}

TEST(LatexCheck, ReadsATableOfTheReport) {
  LatexTable t;
  std::string error;
  ASSERT_TRUE(ParseLatexTable(GoodTable(), &t, &error)) << error << "\n" << GoodTable();
  EXPECT_EQ(t.spec, "lS[table-format=-1.3]S[table-format=1]");
  ASSERT_EQ(t.rows.size(), 2u);
  EXPECT_EQ(t.Column("value [m/s]"), 1);
  ASSERT_NE(t.Row("a_b"), nullptr);
  EXPECT_EQ(CompareNumber("value", (*t.Row("a_b"))[1], -1.23456), "");
  EXPECT_EQ(CompareNumber("value", (*t.Row("a_b"))[1], -1.2347), "");  // also prints as -1.235
  EXPECT_NE(CompareNumber("value", (*t.Row("a_b"))[1], -1.2356), "");  // would be -1.236
  EXPECT_NE(CompareNumber("value", (*t.Row("a_b"))[1], 1.23456), "");  // sign
  EXPECT_EQ(CompareNumber("tiny", (*t.Row("a_b"))[2], 2.5e-12), "");
  EXPECT_NE(CompareNumber("tiny", (*t.Row("a_b"))[2], 2.6e-12), "");
  EXPECT_NE(CompareNumber("tiny", (*t.Row("a_b"))[2], 2.5e-11), "");  // exponent
  EXPECT_EQ(CompareNumber("missing", (*t.Row("c"))[1], NAN), "");
  EXPECT_NE(CompareNumber("missing", (*t.Row("c"))[1], 3.0), "");
  EXPECT_NE(CompareNumber("present", (*t.Row("c"))[2], NAN), "");
  EXPECT_EQ(CompareNumber("int", (*t.Row("c"))[2], 7), "");
  EXPECT_NE(CompareNumber("int", (*t.Row("c"))[2], 8), "");
  EXPECT_NE(CompareNumber("text", (*t.Row("c"))[0], 1.0), "");
}

TEST(LatexCheck, RejectsMalformedTables) {
  const std::string good = GoodTable();
  auto replaced = [&](const std::string& from, const std::string& to) {
    std::string s = good;
    const size_t p = s.find(from);
    EXPECT_NE(p, std::string::npos) << from;
    if (p != std::string::npos) s.replace(p, from.size(), to);
    return s;
  };
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"no \\end{tabular}", replaced("\\end{tabular}\n", "")},
      {"crossed environments",
       replaced("\\end{tabular}\n\\end{table}", "\\end{table}\n\\end{tabular}")},
      {"misspelt \\end", replaced("\\end{table}", "\\end{tabel}")},
      {"no \\toprule", replaced("\\toprule\n", "")},
      {"no \\midrule", replaced("\\midrule\n", "")},
      {"no \\bottomrule", replaced("\\bottomrule\n", "")},
      {"\\hline instead of \\midrule", replaced("\\midrule", "\\hline")},
      {"a missing cell", replaced("c & {--} & 7", "c & {--}")},
      {"an extra cell", replaced("c & {--} & 7", "c & {--} & 7 & 8")},
      {"an unescaped &", replaced("a\\_b", "a&b")},
      {"a row without \\\\", replaced("c & {--} & 7 \\\\", "c & {--} & 7")},
      {"a narrower spec",
       replaced("{lS[table-format=-1.3]S[table-format=1]}", "{lS[table-format=-1.3]}")},
      {"an unknown column type", replaced("S[table-format=1]}", "X}")},
      {"three header rows", replaced("\\midrule", "a & b & c \\\\\n\\midrule")},
      {"an unbalanced brace", replaced("\\label{tab:t}", "\\label{tab:t")},
      {"two tables in one", good + good},
  };
  for (const auto& [what, tex] : cases) {
    LatexTable t;
    std::string error;
    EXPECT_FALSE(ParseLatexTable(tex, &t, &error)) << what << ":\n" << tex;
  }
}

}  // namespace
