// report.html and report.md from the sections.
#include <fmt/core.h>

#include <cctype>

#include "document.h"

namespace recap::reports::internal {
namespace {

// `code` spans of paragraph text become <code>; everything else is escaped.
std::string InlineHtml(const std::string& text) {
  std::string out;
  bool code = false;
  for (char c : text) {
    if (c == '`') {
      out += code ? "</code>" : "<code>";
      code = !code;
    } else {
      out += EscapeHtml(std::string(1, c));
    }
  }
  if (code) out += "</code>";
  return out;
}

constexpr const char* kCss = R"css(
body { font-family: sans-serif; max-width: 1100px; margin: 0 auto; padding: 1em 2em;
       color: #222; line-height: 1.45; }
h1 { font-size: 1.6em; }
h2 { border-bottom: 1px solid #ccc; padding-bottom: .2em; margin-top: 2em; }
nav ul { columns: 2; } code { background: #f3f3f3; padding: 0 .25em; }
figure { margin: 1.5em 0; } figure .svg svg { width: 100%; height: auto; max-width: 900px; }
figcaption { font-size: .92em; color: #444; } .files a { margin-right: .6em; }
table.data { border-collapse: collapse; margin: 1em 0; font-size: .9em; }
table.data caption { text-align: left; font-weight: bold; padding-bottom: .3em; }
table.data th { border-top: 2px solid #222; border-bottom: 1px solid #222; padding: .2em .6em; }
table.data td { padding: .15em .6em; } table.data td.num { text-align: right;
  font-variant-numeric: tabular-nums; }
table.data tbody tr:last-child td { border-bottom: 2px solid #222; }
.player { border: 1px solid #ccc; padding: .5em; max-width: 900px; }
.player svg.stage { width: 100%; height: 460px; background: #fbfbfb; }
.player .controls { display: flex; gap: .6em; align-items: center; }
.player .slider { flex: 1; } .note { font-size: .9em; color: #555; }
)css";

// The player: every .player div carries its frames as JSON; a frame is
// [t, base corners (4 x,y), arm 1 points, arm 2 points, target x, y, angle, contact 1, 2].
// `#selftest` in the URL clicks Next frame and Play and writes the frame into
// document.title after a second, so a headless browser can check the controls work.
constexpr const char* kJs = R"js(
(function () {
  function setup(div) {
    var frames = JSON.parse(div.querySelector('script.frames').textContent);
    var links = div.getAttribute('data-links').split(',').map(Number);
    var svg = div.querySelector('svg');
    var el = function (c) { return svg.querySelector('.' + c); };
    var base = el('base'), arms = [el('arm1'), el('arm2')], tips = [el('tip1'), el('tip2')];
    var target = el('target'), mark = el('mark');
    var rt = Number(target.getAttribute('r'));
    var play = div.querySelector('button.play');
    var step = div.querySelector('button.step');
    var slider = div.querySelector('input.slider');
    var label = div.querySelector('output.label');
    var frame = 0, timer = null;
    function pts(f, start, count) {
      var s = [];
      for (var i = 0; i < count; i++) s.push(f[start + 2 * i] + ',' + (-f[start + 2 * i + 1]));
      return s.join(' ');
    }
    function show(n) {
      frame = Math.max(0, Math.min(frames.length - 1, n));
      var f = frames[frame], k = 1;
      base.setAttribute('points', pts(f, k, 4)); k += 8;
      for (var a = 0; a < 2; a++) {
        var n1 = links[a] + 1;
        arms[a].setAttribute('points', pts(f, k, n1));
        var tx = f[k + 2 * (n1 - 1)], ty = f[k + 2 * (n1 - 1) + 1];
        tips[a].setAttribute('cx', tx); tips[a].setAttribute('cy', -ty);
        k += 2 * n1;
      }
      var cx = f[k], cy = f[k + 1], ang = f[k + 2];
      target.setAttribute('cx', cx); target.setAttribute('cy', -cy);
      mark.setAttribute('x1', cx); mark.setAttribute('y1', -cy);
      mark.setAttribute('x2', cx + rt * Math.cos(ang));
      mark.setAttribute('y2', -(cy + rt * Math.sin(ang)));
      for (var c = 0; c < 2; c++)
        tips[c].setAttribute('fill', f[k + 3 + c] ? '#6b1d20' : '#c44e52');
      slider.value = frame;
      label.textContent =
          't = ' + f[0].toFixed(2) + ' s (frame ' + frame + ' of ' + (frames.length - 1) + ')';
      div.setAttribute('data-frame', frame);
    }
    function stop() {
      if (timer) { clearInterval(timer); timer = null; }
      play.textContent = 'Play';
    }
    play.addEventListener('click', function () {
      if (timer) { stop(); return; }
      if (frame >= frames.length - 1) show(0);
      play.textContent = 'Pause';
      timer = setInterval(function () {
        if (frame >= frames.length - 1) { stop(); return; }
        show(frame + 1);
      }, 40);
    });
    step.addEventListener('click', function () { stop(); show(frame + 1); });
    slider.addEventListener('input', function () { stop(); show(Number(slider.value)); });
    show(0);
    return { play: play, step: step, frame: function () { return frame; } };
  }
  var players = [];
  document.querySelectorAll('.player').forEach(function (d) { players.push(setup(d)); });
  if (location.hash === '#selftest' && players.length) {
    var p = players[0];
    p.step.click();
    p.play.click();
    setTimeout(function () { document.title = 'recap-selftest frame=' + p.frame(); }, 1000);
  }
})();
)js";

}  // namespace

std::string RenderHtml(const std::string& title, const std::string& subtitle,
                       const std::vector<Section>& sections) {
  // Polyglot markup: the page parses the same as HTML and as XML (XHTML), so an XML parser
  // (xmllint in the tests) can check that it is well-formed. Void elements are self-closed,
  // the style and script bodies sit in CDATA sections hidden from HTML by comments, and the
  // inline SVG figures keep their namespace declarations.
  std::string h =
      "<!DOCTYPE html>\n<html xmlns=\"http://www.w3.org/1999/xhtml\" lang=\"en\" "
      "xml:lang=\"en\">\n<head>\n<meta charset=\"utf-8\"/>\n";
  h += "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\"/>\n";
  h += "<title>" + EscapeHtml(title) + "</title>\n<style>/*<![CDATA[*/" + kCss +
       "/*]]>*/</style>\n</head>\n<body>\n";
  h += "<header>\n<h1>" + EscapeHtml(title) + "</h1>\n<p>" + InlineHtml(subtitle) +
       " Figures: figures/ (SVG and PNG for screens, PDF and LaTeX of one column for papers, "
       "the gnuplot script and data each); tables: tables/ (CSV, Markdown, LaTeX); every "
       "table and figure in one LaTeX document: <a href=\"report.tex\">report.tex</a>.</p>\n"
       "</header>\n";
  h += "<nav>\n<ul>\n";
  for (const Section& s : sections) {
    h += "<li><a href=\"#" + EscapeHtml(s.id) + "\">" + EscapeHtml(s.title) + "</a></li>\n";
  }
  h += "</ul>\n</nav>\n<main>\n";
  for (const Section& s : sections) {
    h += "<section id=\"" + EscapeHtml(s.id) + "\">\n<h2>" + EscapeHtml(s.title) + "</h2>\n";
    for (const Block& b : s.blocks) {
      switch (b.kind) {
        case Block::Kind::kParagraph:
          h += "<p>" + InlineHtml(b.text) + "</p>\n";
          break;
        case Block::Kind::kHtml:
          h += b.text;
          break;
        case Block::Kind::kTable: {
          h += b.table->ToHtml();
          const std::string n = EscapeHtml(b.table->name());
          h += "<p class=\"files\">Table files: <a href=\"tables/" + n + ".csv\">CSV</a>" +
               "<a href=\"tables/" + n + ".md\">Markdown</a><a href=\"tables/" + n +
               ".tex\">LaTeX</a></p>\n";
          break;
        }
        case Block::Kind::kFigure: {
          const Figure& f = b.figure;
          const std::string n = EscapeHtml(f.name);
          h += "<figure id=\"figure-" + n + "\">\n<div class=\"svg\">\n" + f.svg +
               "\n</div>\n<figcaption><strong>" + EscapeHtml(f.title) + ".</strong> " +
               InlineHtml(f.caption) + "<br/><span class=\"files\">Files: " +
               "<a href=\"figures/" + n + ".svg\">SVG</a><a href=\"figures/" + n +
               ".png\">PNG</a><a href=\"figures/" + n + ".pdf\">PDF</a>" +
               "<a href=\"figures/latex/" + n + ".tex\">LaTeX</a>" +
               "<a href=\"figures/" + n + ".gp\">gnuplot script</a>" +
               "<a href=\"figures/" + n + ".dat\">data</a></span></figcaption>\n</figure>\n";
          break;
        }
      }
    }
    h += "</section>\n";
  }
  h += "</main>\n<script>//<![CDATA[" + std::string(kJs) + "//]]></script>\n</body>\n</html>\n";
  return h;
}

std::string RenderMarkdown(const std::string& title, const std::string& subtitle,
                           const std::vector<Section>& sections) {
  std::string m = "# " + title + "\n\n" + subtitle +
                  " Figures are in `figures/` (SVG, PNG, one-column PDF and LaTeX in "
                  "`figures/latex/`, the gnuplot script and its data); tables in `tables/` (CSV, "
                  "Markdown, LaTeX); `report.tex` puts every table and figure in one LaTeX "
                  "document (`pdflatex report.tex`).\n";
  for (const Section& s : sections) {
    m += "\n## " + s.title + "\n";
    for (const Block& b : s.blocks) {
      switch (b.kind) {
        case Block::Kind::kParagraph:
          m += "\n" + b.text + "\n";
          break;
        case Block::Kind::kHtml:
          if (!b.markdown.empty()) m += "\n" + b.markdown + "\n";
          break;
        case Block::Kind::kTable:
          m += "\n**" + b.table->caption() + "** (`tables/" + b.table->name() + ".csv`)\n\n" +
               b.table->ToMarkdown();
          break;
        case Block::Kind::kFigure:
          m += "\n![" + b.figure.title + "](figures/" + b.figure.name + ".svg)\n\n**" +
               b.figure.title + ".** " + b.figure.caption + " (`figures/" + b.figure.name +
               ".png`, `.pdf`, `.gp`, `.dat`, `figures/latex/" + b.figure.name + ".tex`)\n";
          break;
      }
    }
  }
  return m;
}

namespace {

// Paragraph text as LaTeX: `code` spans in \texttt, the few non-ASCII symbols the report
// writes as math, everything else escaped.
std::string LatexText(const std::string& text) {
  static const std::pair<const char*, const char*> kSymbols[] = {
      {"θ", "$\\theta$"}, {"ω", "$\\omega$"}, {"τ", "$\\tau$"}, {"ρ", "$\\rho$"},
      {"σ", "$\\sigma$"}, {"μ", "$\\mu$"},    {"φ", "$\\phi$"}, {"±", "$\\pm$"},
      {"×", "$\\times$"}, {"°", "$^\\circ$"}, {"≤", "$\\le$"},  {"≥", "$\\ge$"},
      {"–", "--"},        {"—", "---"}};
  std::string out, run;
  bool code = false;
  auto flush = [&] {
    if (code) {
      // Paths and names may break after '/', '-' and '.'.
      std::string code_text;
      for (char c : EscapeLatex(run)) {
        code_text += c;
        if (c == '/' || c == '-' || c == '.') code_text += "\\allowbreak{}";
      }
      out += fmt::format("\\texttt{{{}}}", code_text);
    } else {
      // A symbol with a subscript (t_c, t_max, k_h: one or two letters, '_', letters or
      // digits) is set as math, $t_{c}$; the rest is escaped text.
      size_t done = 0;
      for (size_t u = run.find('_'); u != std::string::npos; u = run.find('_', u + 1)) {
        size_t a = u;
        while (a > done && std::isalpha(static_cast<unsigned char>(run[a - 1]))) --a;
        size_t b = u + 1;
        while (b < run.size() && std::isalnum(static_cast<unsigned char>(run[b]))) ++b;
        const bool word_start = a == 0 || !std::isalnum(static_cast<unsigned char>(run[a - 1]));
        if (u - a < 1 || u - a > 2 || b == u + 1 || !word_start || a < done) continue;
        out += EscapeLatex(run.substr(done, a - done));
        const std::string sub = run.substr(u + 1, b - u - 1);
        out += fmt::format("${}_{{{}}}$", run.substr(a, u - a),
                           sub.size() > 1 ? fmt::format("\\mathrm{{{}}}", sub) : sub);
        done = b;
      }
      out += EscapeLatex(run.substr(done));
    }
    run.clear();
  };
  for (size_t i = 0; i < text.size();) {
    if (text[i] == '`') {
      flush();
      code = !code;
      ++i;
      continue;
    }
    if (static_cast<unsigned char>(text[i]) >= 0x80) {
      bool known = false;
      for (const auto& [utf8, tex] : kSymbols) {
        const size_t n = std::char_traits<char>::length(utf8);
        if (text.compare(i, n, utf8) == 0) {
          flush();
          out += tex;
          i += n;
          known = true;
          break;
        }
      }
      if (!known) {  // a byte of a character LaTeX would not know: skipped
        ++i;
      }
      continue;
    }
    run += text[i++];
  }
  flush();
  return out;
}

// "Figure 9: time histories" -> "Time histories": the document numbers its own figures (the
// caption says which of the paper's it is).
std::string WithoutFigureNumber(const std::string& title) {
  if (title.rfind("Figure ", 0) != 0 || title.find(": ") == std::string::npos) return title;
  std::string t = title.substr(title.find(": ") + 2);
  if (!t.empty()) t[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(t[0])));
  return t;
}

}  // namespace

std::string RenderLatex(const std::string& title, const std::string& subtitle,
                        const std::vector<Section>& sections) {
  std::string t =
      "% recap report: every table and figure of the report in one LaTeX document.\n"
      "% Compile in this folder: pdflatex report.tex (twice for the references). It needs\n"
      "% booktabs, siunitx and rotating (Debian: texlive-latex-recommended, texlive-science;\n"
      "% scripts/install-deps --with-latex). In a paper of your own, copy the preamble lines\n"
      "% and \\input the tables/*.tex and figures/latex/*.tex you want.\n"
      "\\documentclass{article}\n"
      "\\usepackage{graphicx}\n"
      "\\usepackage{booktabs}\n"
      "\\usepackage{siunitx}\n"
      "\\usepackage{rotating}\n"
      "\\graphicspath{{figures/latex/}}\n"
      "\\sisetup{per-mode=symbol}\n"
      "\\sloppy\n"
      "\\title{" + LatexText(title) + "}\n\\date{}\n"
      "\\begin{document}\n\\maketitle\n\n" + LatexText(subtitle) + "\n";
  for (const Section& s : sections) {
    t += fmt::format("\n\\section{{{}}}\n", LatexText(s.title));
    for (const Block& b : s.blocks) {
      switch (b.kind) {
        case Block::Kind::kParagraph:
          t += fmt::format("\n{}\n", LatexText(b.text));
          break;
        case Block::Kind::kHtml:
          if (!b.markdown.empty()) t += fmt::format("\n{}\n", LatexText(b.markdown));
          break;
        case Block::Kind::kTable:
          t += "\n\\input{tables/" + b.table->name() + ".tex}\n";
          break;
        case Block::Kind::kFigure:
          t += "\n\\begin{figure}[htbp]\n\\centering\n\\input{figures/latex/" + b.figure.name +
               ".tex}\n\\caption{" + LatexText(WithoutFigureNumber(b.figure.title)) + ". " +
               LatexText(b.figure.caption) + "}\n\\label{fig:" + b.figure.name +
               "}\n\\end{figure}\n";
          break;
      }
    }
    t += "\n\\clearpage\n";
  }
  t += "\\end{document}\n";
  return t;
}

}  // namespace recap::reports::internal
