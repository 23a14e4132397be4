// The one CSV reader/writer (recap/common/csv.h) on the cases of RFC 4180 and on what recap's
// files need: quotes, embedded commas and line breaks, CRLF, empty fields, torn last records,
// and malformed quoting reported at file:line:col.
#include <gtest/gtest.h>

#include <random>
#include <string>
#include <vector>

#include "recap/common/csv.h"
#include "recap/common/diagnostics.h"

namespace recap::common {
namespace {

using Fields = std::vector<std::string>;

std::vector<Fields> FieldsOf(const std::vector<CsvRecord>& records) {
  std::vector<Fields> out;
  for (const CsvRecord& r : records) out.push_back(r.fields);
  return out;
}

std::vector<Fields> Read(const std::string& text, const CsvReadOptions& options = {}) {
  return FieldsOf(ReadCsv(text, "t.csv", options));
}

// The Diagnostic of the ParseError that reading `text` throws.
Diagnostic ErrorOf(const std::string& text, const CsvReadOptions& options = {}) {
  try {
    ReadCsv(text, "runs.csv", options);
  } catch (const ParseError& e) {
    EXPECT_EQ(std::string(e.what()), e.diagnostic().ToString());
    return e.diagnostic();
  }
  ADD_FAILURE() << "no error for: " << text;
  return {};
}

TEST(CsvRead, PlainRecordsSplitAtCommasAndLineBreaks) {
  EXPECT_EQ(Read("a,b,c\n1,2,3\n"), (std::vector<Fields>{{"a", "b", "c"}, {"1", "2", "3"}}));
}

TEST(CsvRead, QuotedFieldsKeepCommasLineBreaksAndDoubledQuotes) {
  const auto rows =
      Read("id,message\n1,\"step failed, h = 0\"\n2,\"two\nlines\"\n3,\"say \"\"hi\"\"\"\n");
  ASSERT_EQ(rows.size(), 4u);
  EXPECT_EQ(rows[1], (Fields{"1", "step failed, h = 0"}));
  EXPECT_EQ(rows[2], (Fields{"2", "two\nlines"}));
  EXPECT_EQ(rows[3], (Fields{"3", "say \"hi\""}));
}

TEST(CsvRead, CrlfLineBreaksAreRecordEndsAndCrlfInQuotesIsKept) {
  EXPECT_EQ(Read("a,b\r\n1,2\r\n"), (std::vector<Fields>{{"a", "b"}, {"1", "2"}}));
  EXPECT_EQ(Read("a\r\n\"x\r\ny\"\r\n"), (std::vector<Fields>{{"a"}, {"x\r\ny"}}));
}

TEST(CsvRead, EmptyFieldsAreKeptWhereverTheyAre) {
  EXPECT_EQ(Read(",a,,\n\"\",,\"\"\n"),
            (std::vector<Fields>{{"", "a", "", ""}, {"", "", ""}}));
}

TEST(CsvRead, EmptyLinesAreSkippedAndTheLastLineBreakIsOptional) {
  const auto records = ReadCsv("a,b\n\n1,2\n\r\n3,4", "t.csv");
  ASSERT_EQ(records.size(), 3u);
  EXPECT_EQ(records[2].fields, (Fields{"3", "4"}));
  EXPECT_EQ(records[0].line, 1);
  EXPECT_EQ(records[1].line, 3);
  EXPECT_EQ(records[2].line, 5);
}

TEST(CsvRead, RecordLinesCountTheLineBreaksInsideQuotes) {
  const auto records = ReadCsv("h\n\"a\nb\nc\"\nnext\n", "t.csv");
  ASSERT_EQ(records.size(), 3u);
  EXPECT_EQ(records[1].line, 2);
  EXPECT_EQ(records[2].line, 5);
}

TEST(CsvRead, SpacesArePartOfAFieldUnlessTrimmed) {
  EXPECT_EQ(Read(" a , b \n"), (std::vector<Fields>{{" a ", " b "}}));
  CsvReadOptions trim;
  trim.trim = true;
  EXPECT_EQ(Read(" a ,\t b \n", trim), (std::vector<Fields>{{"a", "b"}}));
  EXPECT_EQ(Read("  \" a \" ,b\n", trim), (std::vector<Fields>{{" a ", "b"}}));
}

TEST(CsvRead, CommentLinesAreSkippedOnlyWhenAskedAndOnlyBetweenRecords) {
  CsvReadOptions comments;
  comments.comments = true;
  EXPECT_EQ(Read("# made by hand\na,b\n# note\n1,2\n", comments),
            (std::vector<Fields>{{"a", "b"}, {"1", "2"}}));
  EXPECT_EQ(Read("a\n\"x\n# not a comment\"\n", comments),
            (std::vector<Fields>{{"a"}, {"x\n# not a comment"}}));
  EXPECT_EQ(Read("#a,b\n"), (std::vector<Fields>{{"#a", "b"}}));
}

TEST(CsvRead, AQuoteInsideAnUnquotedFieldIsAnErrorAtItsLineAndColumn) {
  const Diagnostic d = ErrorOf("a,b\n1,ab\"c\n");
  EXPECT_EQ(d.file, "runs.csv");
  EXPECT_EQ(d.line, 2);
  EXPECT_EQ(d.column, 5);
  EXPECT_NE(d.message.find("double quote inside an unquoted field"), std::string::npos);
  EXPECT_EQ(d.ToString().rfind("runs.csv:2:5: ", 0), 0u) << d.ToString();
}

TEST(CsvRead, TextAfterAClosingQuoteIsAnErrorAtThatText) {
  const Diagnostic d = ErrorOf("a,b\n\"x\ny\"z,1\n");
  EXPECT_EQ(d.line, 3);
  EXPECT_EQ(d.column, 3);
  EXPECT_NE(d.message.find("after a closing double quote"), std::string::npos);
}

TEST(CsvRead, AQuoteThatNeverClosesIsAnErrorAtTheOpeningQuote) {
  const Diagnostic d = ErrorOf("a,b\n1,2\n3,\"open\n4,5\n");
  EXPECT_EQ(d.line, 3);
  EXPECT_EQ(d.column, 3);
  EXPECT_NE(d.message.find("never closed"), std::string::npos);
}

TEST(CsvCompleteRecords, ATornLastRecordIsLeftOutAndItsStartReturned) {
  const std::string whole = "a,b\n1,\"x, y\"\n";
  for (const std::string tail : {"2", "2,", "2,\"par", "2,\"part\n", "2,\"part\"\"\n"}) {
    const CsvCompleteRecords r = ReadCompleteCsvRecords(whole + tail, "runs.csv");
    EXPECT_EQ(r.records.size(), 2u) << tail;
    EXPECT_EQ(r.length, whole.size()) << tail;
  }
  const CsvCompleteRecords r = ReadCompleteCsvRecords(whole + "2,\"z\"\n", "runs.csv");
  EXPECT_EQ(r.records.size(), 3u);
  EXPECT_EQ(r.length, whole.size() + 6);
}

TEST(CsvCompleteRecords, MalformedQuotingBeforeTheEndIsStillAnError) {
  EXPECT_THROW(ReadCompleteCsvRecords("a,b\n1,x\"y\n2,3\n", "runs.csv"), ParseError);
}

TEST(CsvWrite, FieldsAreQuotedOnlyWhenTheyMustBe) {
  EXPECT_EQ(CsvField("1.5e-07"), "1.5e-07");
  EXPECT_EQ(CsvField("step failed, h = 0"), "\"step failed, h = 0\"");
  EXPECT_EQ(CsvField("say \"hi\""), "\"say \"\"hi\"\"\"");
  EXPECT_EQ(CsvField("a\nb"), "\"a\nb\"");
  EXPECT_EQ(CsvField("a\rb"), "\"a\rb\"");
  EXPECT_EQ(CsvField(""), "");
  EXPECT_EQ(CsvLine({"1", "", "x,y"}), "1,,\"x,y\"\n");
}

TEST(CsvRoundTrip, WhatTheWriterWritesTheReaderReadsBack) {
  const std::vector<Fields> rows = {
      {"sample", "message", "wall_time_s"},
      {"0", "", "0.5"},
      {"1", "CVODE: at t = 1.2, mxstep steps taken", "1"},
      {"2", "\"quoted\" and, comma\r\nand CRLF", ""},
      {"", ",", "\""},
  };
  std::string text;
  for (const Fields& f : rows) text += CsvLine(f);
  EXPECT_EQ(Read(text), rows);
  // Random fields over the characters that matter.
  std::mt19937 rng(7);
  const std::string alphabet = "ab ,\"\r\n#";
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<Fields> random(1 + rng() % 4, Fields(1 + rng() % 4));
    for (Fields& f : random) {
      for (std::string& s : f) {
        for (int k = rng() % 6; k > 0; --k) s += alphabet[rng() % alphabet.size()];
      }
      if (f.size() == 1 && f[0].empty()) f[0] = "x";  // an empty line is no record
    }
    std::string csv;
    for (const Fields& f : random) csv += CsvLine(f);
    ASSERT_EQ(Read(csv), random) << csv;
  }
}

TEST(Diagnostic, TheTextHoldsWhatIsKnownOfThePlace) {
  EXPECT_EQ((Diagnostic{"s.toml", 12, 5, "bad"}).ToString(), "s.toml:12:5: bad");
  EXPECT_EQ((Diagnostic{"s.toml", 12, 0, "bad"}).ToString(), "s.toml:12: bad");
  EXPECT_EQ((Diagnostic{"s.toml", 0, 0, "bad"}).ToString(), "s.toml: bad");
  EXPECT_EQ((Diagnostic{"", 0, 0, "bad"}).ToString(), "bad");
  const ParseError e({"x.csv", 2, 3, "m"});
  const std::invalid_argument& usage = e;  // exit status 2 in the CLI
  EXPECT_EQ(std::string(usage.what()), "x.csv:2:3: m");
}

}  // namespace
}  // namespace recap::common
