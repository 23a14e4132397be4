// The checks of report.html and of the report folder as a whole (report_checks.h); the
// LaTeX ones are in latex_checks.cc.
#include "report_checks.h"

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "check_text.h"

namespace recap::reports::testing {
namespace {

namespace fs = std::filesystem;
using text::Context;
using text::IsSpace;

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// The quoted value that follows position `p` (just after `=`), or "" with *ok = false.
std::string QuotedValue(const std::string& s, size_t p, bool* ok) {
  while (p < s.size() && IsSpace(s[p])) ++p;
  *ok = false;
  if (p >= s.size() || (s[p] != '"' && s[p] != '\'')) return "";
  const char q = s[p];
  const size_t end = s.find(q, p + 1);
  if (end == std::string::npos) return "";
  *ok = true;
  return s.substr(p + 1, end - p - 1);
}

bool HasScheme(const std::string& v) {
  if (v.rfind("//", 0) == 0) return true;
  if (v.empty() || !std::isalpha(static_cast<unsigned char>(v[0]))) return false;
  for (char c : v) {
    if (c == ':') return true;
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '+' && c != '-' && c != '.') {
      return false;
    }
  }
  return false;
}

// Every value of an attribute `name` (e.g. "href"), matched after whitespace or ':' (so
// xlink:href counts as href).
std::vector<std::string> AttributeValues(const std::string& s, const std::string& name) {
  std::vector<std::string> out;
  const std::string key = name + "=";
  for (size_t p = 0; (p = s.find(key, p)) != std::string::npos; p += key.size()) {
    if (p == 0 || !(IsSpace(s[p - 1]) || s[p - 1] == ':')) continue;
    bool ok = false;
    std::string v = QuotedValue(s, p + key.size(), &ok);
    out.push_back(ok ? v : "<unquoted>");
  }
  return out;
}

// `html` without xmlns="..." and xmlns:prefix="..." declarations.
std::string WithoutNamespaceDeclarations(const std::string& html) {
  std::string s = html;
  for (size_t p = 0; (p = s.find("xmlns", p)) != std::string::npos;) {
    size_t q = p + 5;
    if (q < s.size() && s[q] == ':') {
      ++q;
      while (q < s.size() && (std::isalnum(static_cast<unsigned char>(s[q])) || s[q] == '-')) ++q;
    }
    if (q >= s.size() || s[q] != '=') {
      p = q;
      continue;
    }
    size_t r = q + 1;
    while (r < s.size() && IsSpace(s[r])) ++r;
    const size_t end =
        r < s.size() && (s[r] == '"' || s[r] == '\'') ? s.find(s[r], r + 1) : std::string::npos;
    if (end == std::string::npos) {
      p = q;
      continue;
    }
    s.erase(p, end + 1 - p);
  }
  return s;
}

}  // namespace

std::string ReadFile(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string RunCommand(const std::string& command, int* status) {
  std::string out;
  FILE* p = popen(command.c_str(), "r");
  if (p == nullptr) {
    if (status) *status = -1;
    return out;
  }
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  const int st = pclose(p);
  if (status) *status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return out;
}

bool XmllintAvailable() {
  int status = 0;
  RunCommand("xmllint --version 2>&1", &status);
  return status == 0;
}

std::string XmlProblems(const std::string& text) {
  char name[] = "/tmp/recap-xmlcheck-XXXXXX";
  const int fd = mkstemp(name);
  if (fd < 0) return "cannot create a temporary file";
  close(fd);
  {
    std::ofstream out(name, std::ios::binary);
    out << text;
  }
  int status = 0;
  const std::string output =
      RunCommand(std::string("xmllint --noout --nonet '") + name + "' 2>&1", &status);
  std::remove(name);
  if (status == 0 && output.empty()) return "";
  return "xmllint status " + std::to_string(status) + ": " + output.substr(0, 3000);
}

std::vector<std::string> ExternalReferences(const std::string& html) {
  std::vector<std::string> found;
  const std::string s = WithoutNamespaceDeclarations(html);
  for (const std::string& v : AttributeValues(s, "src")) found.push_back("src=\"" + v + "\"");
  for (const std::string& v : AttributeValues(s, "href")) {
    if (v == "<unquoted>" || HasScheme(v)) found.push_back("href=\"" + v + "\"");
  }
  const std::string low = Lower(s);
  for (const char* tag : {"<link", "<iframe", "<object", "<embed", "<img", "<audio", "<video",
                          "<source", "<frame", "@import"}) {
    for (size_t p = 0; (p = low.find(tag, p)) != std::string::npos; ++p) {
      found.push_back(std::string(tag) + ": " + Context(s, p));
    }
  }
  for (size_t p = 0; (p = low.find("url(", p)) != std::string::npos; ++p) {
    size_t q = p + 4;
    while (q < low.size() && (IsSpace(low[q]) || low[q] == '"' || low[q] == '\'')) ++q;
    if (q >= low.size() || low[q] != '#') found.push_back("url(: " + Context(s, p));
  }
  for (const char* scheme : {"http:", "https:", "ftp:"}) {
    for (size_t p = 0; (p = low.find(scheme, p)) != std::string::npos; ++p) {
      found.push_back(std::string(scheme) + " " + Context(s, p));
    }
  }
  return found;
}

std::vector<std::string> LinkedFiles(const std::string& html) {
  std::vector<std::string> files;
  for (const std::string& v : AttributeValues(html, "href")) {
    if (!v.empty() && v[0] != '#' && v != "<unquoted>" && !HasScheme(v)) files.push_back(v);
  }
  return files;
}

std::vector<std::string> ReportFolderProblems(const fs::path& dir) {
  std::vector<std::string> problems;
  const fs::path html_path = dir / "report.html";
  if (!fs::is_regular_file(html_path)) return {"no " + html_path.string()};
  const std::string html = ReadFile(html_path);
  if (!XmllintAvailable()) {
    problems.push_back(
        "xmllint not found: install the Debian package libxml2-utils "
        "(scripts/install-deps does)");
  } else if (const std::string x = XmlProblems(html); !x.empty()) {
    problems.push_back("report.html is not well-formed: " + x);
  }
  for (const std::string& r : ExternalReferences(html)) {
    problems.push_back("report.html references outside itself: " + r);
  }
  std::vector<std::string> linked = LinkedFiles(html);
  for (const std::string& f : linked) {
    if (!fs::is_regular_file(dir / f)) problems.push_back("report.html links a missing file " + f);
  }
  const auto is_linked = [&](const std::string& f) {
    return std::find(linked.begin(), linked.end(), f) != linked.end();
  };
  const std::vector<std::pair<std::string, std::vector<std::string>>> kinds = {
      {"figures", {".svg", ".png", ".pdf", ".gp", ".dat"}},
      {"figures/latex", {".tex", ".pdf"}},
      {"tables", {".csv", ".md", ".tex"}},
      {"animation", {".gif", ".gp", ".dat"}}};
  if (!fs::is_regular_file(dir / "report.tex")) problems.push_back("no report.tex");
  if (!is_linked("report.tex")) problems.push_back("report.html does not link report.tex");
  for (const auto& [sub, exts] : kinds) {
    if (!fs::is_directory(dir / sub)) {
      if (sub == "animation") continue;  // only with --gif
      problems.push_back("no " + sub + "/ folder");
      continue;
    }
    for (const auto& e : fs::directory_iterator(dir / sub)) {
      const std::string rel = sub + "/" + e.path().filename().string();
      if (sub == "figures" && e.is_directory() && e.path().filename() == "latex") continue;
      if (sub == "figures/latex") {
        // The LaTeX version of figure NAME: NAME.tex (linked) and its graphic NAME.pdf.
        fs::path other = e.path();
        other.replace_extension(e.path().extension() == ".tex" ? ".pdf" : ".tex");
        if (!fs::is_regular_file(other)) {
          problems.push_back(rel + " has no " + other.filename().string() + " beside it");
        }
        if (e.path().extension() == ".tex") {
          if (!is_linked(rel)) problems.push_back("report.html does not link " + rel);
          const std::string stem = e.path().stem().string();
          if (!fs::is_regular_file(dir / "figures" / (stem + ".svg"))) {
            problems.push_back(rel + " is the LaTeX version of no figure");
          }
          const std::string tex = ReadFile(e.path());
          if (tex.find("\\includegraphics[width={") == std::string::npos ||
              tex.find("{" + stem + "}") == std::string::npos) {
            problems.push_back(rel + " does not include its graphic " + stem + ".pdf by name");
          }
        } else if (e.path().extension() != ".pdf") {
          problems.push_back("unexpected file " + rel);
        }
        continue;
      }
      if (!is_linked(rel)) problems.push_back("report.html does not link " + rel);
      const std::string ext = e.path().extension().string();
      if (std::find(exts.begin(), exts.end(), ext) == exts.end()) {
        problems.push_back("unexpected file " + rel);
        continue;
      }
      for (const std::string& x : exts) {
        fs::path sibling = e.path();
        sibling.replace_extension(x);
        if (!fs::is_regular_file(sibling)) {
          problems.push_back(rel + " has no " + sibling.filename().string() + " beside it");
        }
      }
      if (ext == ".tex") {
        LatexTable t;
        std::string error;
        if (!ParseLatexTable(ReadFile(e.path()), &t, &error)) {
          problems.push_back(rel + ": " + error);
        }
      }
      if (ext == ".svg") {
        // The figure is inline in the page too (not only linked).
        const std::string name = e.path().stem().string();
        if (html.find("<figure id=\"figure-" + name + "\">") == std::string::npos) {
          problems.push_back("report.html has no inline figure " + name);
        }
      }
    }
  }
  const std::string md = ReadFile(dir / "report.md");
  if (md.empty()) problems.push_back("no report.md");
  for (size_t p = 0; (p = md.find("](", p)) != std::string::npos; ++p) {
    const size_t close = md.find(')', p);
    const std::string f = md.substr(p + 2, close - p - 2);
    if (!HasScheme(f) && !fs::is_regular_file(dir / f)) {
      problems.push_back("report.md links a missing file " + f);
    }
  }
  return problems;
}

}  // namespace recap::reports::testing
