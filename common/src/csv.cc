#include "recap/common/csv.h"

#include <utility>

namespace recap::common {
namespace {

bool IsBlank(char c) { return c == ' ' || c == '\t'; }

// Pseudocode: at each record start skip empty (and, with `comments`, '#') lines; read fields
// until a line break outside quotes. A quoted field runs to the quote not followed by
// another; "" inside it is one quote. Line and column follow every byte for the errors.
class Parser {
 public:
  Parser(std::string_view text, const std::string& source, const CsvReadOptions& options)
      : text_(text), source_(source), options_(options) {}

  // Reads every record; with `torn_tail`, a last record without its line break (or inside
  // an open quote at the end) is left out instead of read or refused. Returns the length of
  // the complete records.
  size_t Run(bool torn_tail, const std::function<void(const CsvRecord&)>& record) {
    size_t complete = 0;
    while (i_ < text_.size()) {
      if (AtLineBreak()) {
        SkipLineBreak();
        continue;
      }
      if (options_.comments && text_[i_] == '#') {
        while (i_ < text_.size() && text_[i_] != '\n') ++i_;
        if (i_ < text_.size()) SkipLineBreak();
        continue;
      }
      const size_t start = i_;
      CsvRecord r;
      r.line = line_;
      bool closed = true;  // false: the text ended inside a quoted field
      for (;;) {
        std::string field;
        if (!Field(&field, torn_tail)) {
          closed = false;
          break;
        }
        r.fields.push_back(std::move(field));
        if (i_ < text_.size() && text_[i_] == ',') {
          ++i_;
          continue;
        }
        break;
      }
      const bool terminated = closed && i_ < text_.size();
      if (torn_tail && !terminated) return start;
      if (terminated) SkipLineBreak();
      record(r);
      complete = i_;
    }
    return torn_tail ? complete : text_.size();
  }

 private:
  bool AtLineBreak() const {
    return text_[i_] == '\n' ||
           (text_[i_] == '\r' && (i_ + 1 == text_.size() || text_[i_ + 1] == '\n'));
  }
  bool AtFieldEnd() const { return i_ == text_.size() || text_[i_] == ',' || AtLineBreak(); }
  void SkipLineBreak() {
    i_ += text_[i_] == '\r' && i_ + 1 < text_.size() ? 2 : 1;
    NewLine();
  }
  void NewLine() {
    ++line_;
    line_start_ = i_;
  }
  int Column(size_t at) const { return static_cast<int>(at - line_start_) + 1; }
  [[noreturn]] void Fail(int line, size_t at, std::string message) const {
    throw ParseError({source_, line, Column(at), std::move(message)});
  }

  // One field from i_ to before its ',' or line break. False when the text ends inside
  // quotes and `torn_tail` (otherwise that is an error).
  bool Field(std::string* field, bool torn_tail) {
    if (options_.trim) {
      while (i_ < text_.size() && IsBlank(text_[i_])) ++i_;
    }
    if (i_ < text_.size() && text_[i_] == '"') {
      const int open_line = line_;
      const size_t open_at = i_;
      const size_t open_line_start = line_start_;
      ++i_;
      for (;;) {
        if (i_ == text_.size()) {
          if (torn_tail) return false;
          line_start_ = open_line_start;
          Fail(open_line, open_at,
               "this quoted field is never closed (its closing double quote is missing)");
        }
        const char c = text_[i_++];
        if (c == '"') {
          if (i_ < text_.size() && text_[i_] == '"') {
            *field += '"';
            ++i_;
            continue;
          }
          break;
        }
        *field += c;
        if (c == '\n') NewLine();
      }
      if (options_.trim) {
        while (i_ < text_.size() && IsBlank(text_[i_])) ++i_;
      }
      if (!AtFieldEnd()) {
        Fail(line_, i_,
             "text after a closing double quote (only a comma or the end of the line may "
             "follow; a double quote inside a quoted field is written twice: \"\")");
      }
      return true;
    }
    const size_t start = i_;
    while (!AtFieldEnd()) {
      if (text_[i_] == '"') {
        Fail(line_, i_,
             "a double quote inside an unquoted field (put the field in double quotes and "
             "write the quote twice: \"\")");
      }
      ++i_;
    }
    field->assign(text_.substr(start, i_ - start));
    if (options_.trim) {
      while (!field->empty() && IsBlank(field->back())) field->pop_back();
    }
    return true;
  }

  std::string_view text_;
  const std::string& source_;
  const CsvReadOptions& options_;
  size_t i_ = 0, line_start_ = 0;
  int line_ = 1;
};

}  // namespace

void ForEachCsvRecord(std::string_view text, const std::string& source,
                      const CsvReadOptions& options,
                      const std::function<void(const CsvRecord&)>& record) {
  Parser(text, source, options).Run(false, record);
}

std::vector<CsvRecord> ReadCsv(std::string_view text, const std::string& source,
                               const CsvReadOptions& options) {
  std::vector<CsvRecord> records;
  ForEachCsvRecord(text, source, options,
                   [&records](const CsvRecord& r) { records.push_back(r); });
  return records;
}

CsvCompleteRecords ReadCompleteCsvRecords(std::string_view text, const std::string& source,
                                          const CsvReadOptions& options) {
  CsvCompleteRecords out;
  out.length = Parser(text, source, options)
                   .Run(true, [&out](const CsvRecord& r) { out.records.push_back(r); });
  return out;
}

std::string CsvField(std::string_view text) {
  if (text.find_first_of(",\"\r\n") == std::string_view::npos) return std::string(text);
  std::string quoted = "\"";
  for (char c : text) {
    if (c == '"') quoted += '"';
    quoted += c;
  }
  quoted += '"';
  return quoted;
}

std::string CsvLine(const std::vector<std::string>& fields) {
  std::string line;
  for (size_t i = 0; i < fields.size(); ++i) {
    if (i) line += ',';
    line += CsvField(fields[i]);
  }
  line += '\n';
  return line;
}

}  // namespace recap::common
