// Checks of a report's files, shared by the report tests: XML well-formedness of report.html
// (through xmllint), references to anything outside the report, the files the HTML names,
// and a reader of the LaTeX tables that checks their structure and parses their numbers.
// Each checker returns what is wrong ("" or empty when nothing), so the tests can also show
// that a broken input is rejected. report_checks.cc holds the HTML and folder checks,
// latex_checks.cc the LaTeX ones.
#pragma once

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

namespace recap::reports::testing {

std::string ReadFile(const std::filesystem::path& p);

// Runs a shell command; returns its stdout and stderr, and its exit status in *status.
std::string RunCommand(const std::string& command, int* status = nullptr);

// True when xmllint (Debian package libxml2-utils) can be run.
bool XmllintAvailable();
// What xmllint says about `text` as an XML document (--noout --nonet): "" when it is
// well-formed, its messages (or its exit status) otherwise. Namespace errors count too.
std::string XmlProblems(const std::string& text);

// Every reference in `html` that would load something from outside the file or the network:
// src= attributes, href= / xlink:href= values with a URL scheme or starting with //,
// <link>, <iframe>, <object>, <embed>, @import, url(...) other than url(#...), and any
// http:, https: or ftp: left once the xmlns declarations are removed.
std::vector<std::string> ExternalReferences(const std::string& html);
// The local files the HTML links (href= values that are neither #fragments nor URLs).
std::vector<std::string> LinkedFiles(const std::string& html);

// Everything wrong with the report folder `dir` as a whole: report.html not well-formed XML
// (or xmllint missing), an external reference, a linked file that does not exist, a file of
// figures/ or tables/ the HTML does not link, a figure without all of .svg .png .gp .dat or a
// table without all of .csv .md .tex, a LaTeX table that ParseLatexTable rejects, a figure
// file report.md names that does not exist. Empty when the folder is sound.
std::vector<std::string> ReportFolderProblems(const std::filesystem::path& dir);

// True when pdflatex can be run (Debian texlive-latex-base; scripts/install-deps --with-latex).
bool PdflatexAvailable();
// Compiles `dir`/report.tex with pdflatex (nonstop, halting on the first error) in `dir` and
// returns everything wrong: a failed run (with the log's error lines), no report.pdf, an
// Overfull \hbox (a table or figure wider than the text), a missing character or an
// undefined reference or control sequence. Empty when it compiled cleanly.
std::vector<std::string> PdflatexProblems(const std::filesystem::path& dir);

// A LaTeX table written by Table::ToLatex, split into cells.
struct LatexTable {
  std::string spec;                            // the tabular column spec, e.g. "lrr"
  std::vector<std::string> header;             // header cells (LaTeX source)
  std::vector<std::vector<std::string>> rows;  // body cells (LaTeX source)
  // The body row whose first cell, unescaped, is `label`; nullptr when none.
  const std::vector<std::string>* Row(const std::string& label) const;
  int Column(const std::string& header_text) const;  // by unescaped header; -1 when absent
};
// Parses `tex`; on any structural problem (unbalanced or mismatched \begin/\end, missing or
// misplaced \toprule, \midrule, \bottomrule, a row whose cell count differs from the column
// spec, a row without \\) returns false and says why in *error.
bool ParseLatexTable(const std::string& tex, LatexTable* table, std::string* error);

// LaTeX text back to plain text: \_ -> _, \% -> %, \textbackslash{} -> \, ``x'' -> "x", $ and
// braces dropped, \si{\newton\metre} -> N m (the result files' units), \mathrm{x} -> x,
// other macros -> their names (\theta_h -> theta_h).
std::string UnescapeLatex(const std::string& s);

// A number cell as printed: "12.345", "-0.125" (an S column), "\num{0.5}", "{\num{1.23e-5}}",
// "$-0.125$", "$1.23\times10^{-5}$"; NaN for "--", "{--}" or text. *tolerance is half a unit of the
// last printed digit (the rounding the table did).
double LatexNumber(const std::string& cell, double* tolerance);

// "" when |printed - value| is within the printed precision (a missing cell matches a
// non-finite value), else a message naming `what`.
std::string CompareNumber(const std::string& what, const std::string& cell, double value);

}  // namespace recap::reports::testing
