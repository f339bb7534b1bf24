#include "jobs/runner/report_page.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>
#include <utility>
#include <vector>

#include "jobs/base/files.h"
#include "jobs/media/output.h"

namespace prosody::jobs {
namespace {

using nlohmann::json;

// A file name as a relative URL: unreserved characters kept, everything else percent-encoded, and
// only plain names (no folder, no "..") so that no link leaves the output folder.
std::string relativeUrl(const std::string& name) {
  if (name.empty() || name.find('/') != std::string::npos || name.find('\\') != std::string::npos || name == "." || name == "..") return {};
  std::string out;
  for (unsigned char c : name) {
    if (std::isalnum(c) || c == '-' || c == '_' || c == '.' || c == '~') {
      out += char(c);
    } else {
      char hex[4];
      std::snprintf(hex, sizeof(hex), "%%%02X", c);
      out += hex;
    }
  }
  return out;
}

std::string number(double v, const char* format = "%.2f") {
  char buf[64];
  std::snprintf(buf, sizeof(buf), format, v);
  return buf;
}

bool present(const std::filesystem::path& p) {
  std::error_code ec;
  return std::filesystem::exists(p, ec);
}

const json& field(const json& j, const char* key) {
  static const json kNull;
  return j.is_object() && j.contains(key) ? j.at(key) : kNull;
}
double num(const json& j, const char* key, double fallback = NAN) {
  const json& v = field(j, key);
  return v.is_number() ? v.get<double>() : fallback;
}
std::string str(const json& j, const char* key) {
  const json& v = field(j, key);
  return v.is_string() ? v.get<std::string>() : std::string();
}

// A table cell whose sort key is `value` (numbers sort as numbers; NaN, an absent value, last).
std::string cell(const std::string& html, const std::string& value, const char* cls = nullptr) {
  return std::string("<td") + (cls ? std::string(" class=\"") + cls + "\"" : "") + " data-value=\"" + htmlEscape(value) + "\">" + html + "</td>";
}
std::string numberCell(double v, const char* format = "%.2f") {
  if (std::isnan(v)) return cell("&ndash;", "");
  return cell(number(v, format), number(v, "%.6f"), "n");
}

// Why a line needs a look, most serious first; empty when it meets the targets.
std::vector<std::string> flagsOf(const json& line) {
  std::vector<std::string> flags;
  const std::string status = str(line, "status");
  if (status == "failed") flags.push_back("failed (exit " + std::to_string(int(num(line, "code", 0))) + ")");
  const json& checks = field(line, "checks");
  if (num(checks, "maxGesturesIn10s", 0) > 5)
    flags.push_back(std::to_string(int(num(checks, "maxGesturesIn10s"))) + " gestures in 10 s (at most 5)");
  const int pauses = int(num(checks, "pauses", 0)), neutral = int(num(checks, "pausesNeutral", 0));
  if (pauses > neutral)
    flags.push_back(std::to_string(pauses - neutral) + " of " + std::to_string(pauses) + " pauses not neutral within 1 s (worst " +
                    number(num(checks, "worstPauseDegrees", 0), "%.1f") + " deg)");
  // Against the actor's face: the issue's in-sync bar (within 60 ms, mouth r at least 0.5).
  const json& face = field(field(line, "review"), "face");
  const double offset = num(field(face, "lipSync"), "offsetMs"), mouth = num(face, "mouthCorrelation");
  if (std::isfinite(offset) && std::abs(offset) > 60.0)
    flags.push_back("mouth " + number(std::abs(offset), "%.0f") + " ms " + (offset > 0 ? "behind" : "ahead of") + " the actor's (at most 60)");
  if (std::isfinite(mouth) && mouth < 0.5) flags.push_back("mouth r " + number(mouth, "%.2f") + " against the actor's (at least 0.5)");
  if (face.is_object() && !str(face, "note").empty()) flags.push_back("actor not tracked: " + str(face, "note"));
  if (field(line, "warnings").is_array() && !field(line, "warnings").empty())
    flags.push_back(std::to_string(field(line, "warnings").size()) + " warning" + (field(line, "warnings").size() > 1 ? "s" : ""));
  return flags;
}

constexpr const char* kStyle = R"(
:root { font-family: system-ui, -apple-system, "Segoe UI", "DejaVu Sans", sans-serif; color: #1d1d22; background: #fafafc; }
body { margin: 24px; }
h1 { font-size: 22px; margin: 0 0 4px; }
.state { padding: 8px 12px; border-radius: 6px; display: inline-block; margin: 8px 0; }
.state-running { background: #fff4d6; } .state-interrupted { background: #ffe1dc; } .state-finished { background: #e3f4e6; }
dl.summary { display: grid; grid-template-columns: max-content auto; gap: 2px 16px; margin: 8px 0 16px; }
dl.summary dt { color: #666; } dl.summary dd { margin: 0; }
.controls { margin: 8px 0; display: flex; gap: 16px; align-items: center; }
table { border-collapse: collapse; background: #fff; font-size: 14px; }
th, td { padding: 4px 8px; border-bottom: 1px solid #e4e4ea; text-align: left; vertical-align: middle; }
th { position: sticky; top: 0; background: #f0f0f4; cursor: pointer; user-select: none; white-space: nowrap; }
th[aria-sort=ascending]::after { content: " \25B2"; } th[aria-sort=descending]::after { content: " \25BC"; }
td.n { text-align: right; font-variant-numeric: tabular-nums; }
.status-failed { color: #b3261e; font-weight: 600; } .status-done, .status-skipped { color: #1e6b34; }
.status-pending, .status-queued, .status-rendering { color: #8a6d00; }
.flags { color: #b3261e; font-size: 13px; }
img.thumb { width: 160px; height: auto; display: block; background: #ddd; }
tr.detail td { background: #fbfbfd; }
details summary { cursor: pointer; color: #2255aa; }
.media { display: flex; gap: 16px; flex-wrap: wrap; align-items: flex-start; margin: 8px 0; }
.media video { max-width: 720px; width: 100%; }
.media img { max-width: 900px; width: 100%; }
pre.error { white-space: pre-wrap; background: #fff0ee; padding: 8px; margin: 4px 0; }
)";

constexpr const char* kScript = R"(
(function () {
  var table = document.getElementById('lines');
  var heads = table.tHead.rows[0].cells;
  var key = -1, dir = 1;
  function value(body, i) {
    var c = body.rows[0].cells[i];
    var v = c.getAttribute('data-value');
    if (v === null) v = c.textContent;
    if (heads[i].getAttribute('data-sort') === 'number') return v === '' ? NaN : parseFloat(v);
    return v.toLowerCase();
  }
  function sortBy(i) {
    dir = key === i ? -dir : 1;
    key = i;
    var bodies = Array.prototype.slice.call(table.tBodies);
    bodies.sort(function (a, b) {
      var x = value(a, i), y = value(b, i);
      if (typeof x === 'number') {
        if (isNaN(x)) return isNaN(y) ? 0 : 1;
        if (isNaN(y)) return -1;
        return (x - y) * dir;
      }
      return x < y ? -dir : x > y ? dir : 0;
    });
    bodies.forEach(function (b) { table.appendChild(b); });
    for (var h = 0; h < heads.length; ++h) heads[h].removeAttribute('aria-sort');
    heads[i].setAttribute('aria-sort', dir > 0 ? 'ascending' : 'descending');
  }
  Array.prototype.forEach.call(heads, function (h, i) {
    if (!h.hasAttribute('data-sort')) return;
    h.tabIndex = 0;
    h.addEventListener('click', function () { sortBy(i); });
    h.addEventListener('keydown', function (e) { if (e.key === 'Enter') sortBy(i); });
  });
  var status = document.getElementById('status'), text = document.getElementById('filter');
  function filter() {
    var s = status.value, t = text.value.toLowerCase(), shown = 0;
    Array.prototype.forEach.call(table.tBodies, function (b) {
      var ok = (!s || b.getAttribute('data-status') === s) && (!t || b.textContent.toLowerCase().indexOf(t) >= 0);
      b.hidden = !ok;
      shown += ok ? 1 : 0;
    });
    document.getElementById('shown').textContent = shown;
  }
  status.addEventListener('change', filter);
  text.addEventListener('input', filter);
  Array.prototype.forEach.call(document.querySelectorAll('details[data-video]'), function (d) {
    d.addEventListener('toggle', function () {
      if (!d.open || d.querySelector('video')) return;
      var v = document.createElement('video');
      v.controls = true;
      v.preload = 'metadata';
      if (d.hasAttribute('data-poster')) v.poster = d.getAttribute('data-poster');
      v.src = d.getAttribute('data-video');
      var media = d.querySelector('.media');
      media.insertBefore(v, media.firstChild);
    });
  });
})();
)";

}  // namespace

std::string htmlEscape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&#39;"; break;
      default: out += c;
    }
  }
  return out;
}

namespace {

// Failed lines first (0), then lines with a flag (1), then the rest (2).
int lineRank(const json& l) {
  if (str(l, "status") == "failed") return 0;
  return flagsOf(l).empty() ? 2 : 1;
}

// What the page summarises: the lines by status, the dialogue's seconds and the devices used.
struct BakeSummary {
  std::map<std::string, int> byStatus;
  double dialogue = 0.0;
  std::string devices;
  size_t total = 0;
  int finished = 0;
};
BakeSummary summarise(const json& lines) {
  BakeSummary b;
  if (lines.is_array())
    for (const json& l : lines) {
      ++b.byStatus[str(l, "status")];
      b.dialogue += num(l, "audioSeconds", 0.0);
      const std::string d = str(l, "device");
      if (!d.empty() && b.devices.find(d) == std::string::npos) b.devices += (b.devices.empty() ? "" : ", ") + d;
    }
  b.total = lines.is_array() ? lines.size() : 0;
  b.finished = b.byStatus["done"] + b.byStatus["skipped"] + b.byStatus["failed"];
  return b;
}

// The header: the bake's state and its summary.
void writeHeader(std::ostringstream& h, const json& report, BakeSummary& b) {
  const std::string state = str(report, "state").empty() ? "finished" : str(report, "state");
  const std::string job = htmlEscape(std::filesystem::path(str(report, "job")).filename().string());
  h << "<!doctype html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
    << "<title>Prosody bake: " << job << "</title>\n<style>" << kStyle << "</style>\n</head>\n<body>\n<header>\n<h1>Bake of " << job << "</h1>\n";
  if (state == "running")
    h << "<p class=\"state state-running\" id=\"state\">Still running: " << b.finished << " of " << b.total
      << " lines finished. Reload the page for the rest; if no bake is running any more, it was killed: run it again to finish.</p>\n";
  else if (state == "interrupted")
    h << "<p class=\"state state-interrupted\" id=\"state\">Interrupted: " << b.finished << " of " << b.total
      << " lines finished; run the same bake again to finish the rest.</p>\n";
  else
    h << "<p class=\"state state-finished\" id=\"state\">Finished: " << b.finished << " of " << b.total << " lines.</p>\n";
  h << "<dl class=\"summary\">\n<dt>lines</dt><dd>" << b.byStatus["done"] << " done, " << b.byStatus["failed"] << " failed, " << b.byStatus["skipped"]
    << " skipped (up to date), " << (b.total - size_t(b.finished)) << " not finished</dd>\n"
    << "<dt>dialogue</dt><dd>" << number(b.dialogue, "%.1f") << " s</dd>\n";
  if (!std::isnan(num(report, "wallSeconds"))) h << "<dt>wall time</dt><dd>" << number(num(report, "wallSeconds"), "%.1f") << " s</dd>\n";
  const json& machine = field(report, "machine");
  if (machine.is_object())
    h << "<dt>machine</dt><dd>" << htmlEscape(str(machine, "host")) << ", " << int(num(machine, "cores", 0)) << " cores</dd>\n";
  if (!b.devices.empty()) h << "<dt>device</dt><dd>" << htmlEscape(b.devices) << "</dd>\n";
  h << "<dt>Prosody</dt><dd>" << htmlEscape(str(report, "version")) << "</dd>\n</dl>\n</header>\n";
}

// The status filter and the search box.
void writeControls(std::ostringstream& h, BakeSummary& b) {
  h << "<div class=\"controls\"><label>Status <select id=\"status\"><option value=\"\">all</option>";
  for (const char* s : {"failed", "done", "skipped", "rendering", "queued", "pending"})
    if (b.byStatus[s] > 0) h << "<option value=\"" << s << "\">" << s << " (" << b.byStatus[s] << ")</option>";
  h << "</select></label> <label>Find <input id=\"filter\" type=\"search\" placeholder=\"line, device, warning...\"></label> "
       "<span><span id=\"shown\">"
    << b.total << "</span> of " << b.total << " lines shown; click a column to sort</span></div>\n";

}

// A line's row of the table: its thumbnail, status, flags and measures.
void writeLineRow(std::ostringstream& h, const json& l, const std::string& thumb) {
  const std::string id = str(l, "id"), status = str(l, "status");
  const std::string eid = htmlEscape(id);
  const json& checks = field(l, "checks");
  const json& counts = field(checks, "counts");
  const json& review = field(l, "review");
  const std::vector<std::string> flags = flagsOf(l);
  std::string flagText;
  for (const std::string& f : flags) flagText += (flagText.empty() ? "" : "; ") + f;
  h << "<tbody data-status=\"" << htmlEscape(status) << "\" id=\"line-" << eid << "\"><tr class=\"row\">";
  if (!thumb.empty())
    h << "<td><img class=\"thumb\" loading=\"lazy\" alt=\"" << eid << "\" src=\"" << thumb << "\"></td>";
  else
    h << "<td></td>";
  h << cell(eid, id) << cell("<span class=\"status-" + htmlEscape(status) + "\">" + htmlEscape(status) + "</span>", status)
    << cell("<span class=\"flags\">" + htmlEscape(flagText) + "</span>", std::to_string(3 - std::min(3, lineRank(l))) + number(double(flags.size()), "%03.0f"))
    << numberCell(num(l, "audioSeconds")) << numberCell(num(l, "seconds"), "%.1f") << cell(htmlEscape(str(l, "device")), str(l, "device"))
    << numberCell(num(counts, "gesture", checks.is_object() ? 0.0 : NAN), "%.0f")
    << numberCell(num(counts, "nod", checks.is_object() ? 0.0 : NAN), "%.0f") << numberCell(num(checks, "maxGesturesIn10s"), "%.0f");
  if (checks.is_object())
    h << cell(std::to_string(int(num(checks, "pausesNeutral", 0))) + " / " + std::to_string(int(num(checks, "pauses", 0))),
              number(num(checks, "pauses", 0) - num(checks, "pausesNeutral", 0), "%.0f"), "n");
  else
    h << cell("&ndash;", "");
  h << numberCell(num(review, "motionCorrelation")) << numberCell(num(field(review, "bestLag"), "seconds"));
  const json& still = field(review, "stillness");
  if (still.is_object())
    h << cell(number(num(still, "render")) + " / " + number(num(still, "actor")), number(num(still, "render"), "%.6f"), "n");
  else
    h << cell("&ndash;", "");
  const json& face = field(review, "face");
  h << numberCell(num(field(face, "lipSync"), "offsetMs"), "%.0f") << numberCell(num(face, "mouthCorrelation"));
  const json& browRaises = field(field(face, "brows"), "raisesPer10s");
  if (browRaises.is_object())
    h << cell(number(num(browRaises, "render"), "%.1f") + " / " + number(num(browRaises, "actor"), "%.1f"), number(num(browRaises, "render"), "%.6f"), "n");
  else
    h << cell("&ndash;", "");
}

// A line's detail row: its video and review sheet when opened, the error, events, warnings and files.
void writeLineDetail(std::ostringstream& h, const json& l, const std::string& thumb, const std::filesystem::path& outDir) {
  constexpr int kColumns = 17;
  const std::string id = str(l, "id"), status = str(l, "status");
  const std::string eid = htmlEscape(id);
  const json& counts = field(field(l, "checks"), "counts");
  h << "</tr>\n<tr class=\"detail\"><td colspan=\"" << kColumns << "\"><details";
  // The files this line left, linked relatively; the video and the sheet shown when opened.
  std::string video, sheet, links;
  if (field(l, "outputs").is_array())
    for (const json& o : field(l, "outputs")) {
      if (!o.is_string()) continue;
      const std::string name = o.get<std::string>(), url = relativeUrl(name);
      if (url.empty() || !present(outDir / name)) continue;
      const std::string ext = std::filesystem::path(name).extension().string();
      if ((ext == ".mp4" || ext == ".mov") && video.empty()) video = url;
      if (name.size() > 11 && name.compare(name.size() - 11, 11, ".review.png") == 0) sheet = url;
      links += (links.empty() ? "" : " &middot; ") + std::string("<a href=\"") + url + "\">" + htmlEscape(name) + "</a>";
    }
  // The video element is made when the line is opened (the script below): five hundred of them
  // in the page cost Chromium over two seconds to lay out, even with preload="none".
  if (!video.empty()) {
    h << " data-video=\"" << video << "\"";
    if (!thumb.empty()) h << " data-poster=\"" << thumb << "\"";
  }
  h << "><summary>" << eid << ": "
    << (status == "failed" ? "the error" : video.empty() && sheet.empty() ? "files" : "video, review sheet and files") << "</summary>\n";
  if (status == "failed")
    h << "<pre class=\"error\">exit " << int(num(l, "code", 0)) << ": " << htmlEscape(str(l, "error")) << "</pre>\n";
  if (!video.empty() || !sheet.empty()) {
    h << "<div class=\"media\">";
    if (!sheet.empty()) h << "<img loading=\"lazy\" alt=\"review sheet of " << eid << "\" src=\"" << sheet << "\">";
    h << "</div>\n";
  }
  if (counts.is_object() && !counts.empty()) {
    h << "<p>events: ";
    const char* gap = "";
    for (const auto& [kind, n] : counts.items()) h << std::exchange(gap, ", ") << htmlEscape(kind) << " " << n.dump();
    h << "</p>\n";
  }
  if (field(l, "warnings").is_array())
    for (const json& w : field(l, "warnings"))
      if (w.is_string()) h << "<p class=\"flags\">warning: " << htmlEscape(w.get<std::string>()) << "</p>\n";
  if (!links.empty()) h << "<p>" << links << "</p>\n";
  h << "</details></td></tr></tbody>\n";
}

}  // namespace

std::string reportPageHtml(const json& report, const std::filesystem::path& outDir) {
  const json& lines = field(report, "lines");
  BakeSummary summary = summarise(lines);
  std::ostringstream h;
  writeHeader(h, report, summary);
  writeControls(h, summary);
  // Lines needing a look first (failed, then flagged), each group in job order.
  std::vector<size_t> order(summary.total);
  for (size_t i = 0; i < summary.total; ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return lineRank(lines[a]) < lineRank(lines[b]); });
  h << "<table id=\"lines\">\n<thead><tr><th>picture</th><th data-sort=\"text\">line</th><th data-sort=\"text\">status</th>"
       "<th data-sort=\"number\">needs a look</th><th data-sort=\"number\">duration (s)</th><th data-sort=\"number\">render (s)</th>"
       "<th data-sort=\"text\">device</th><th data-sort=\"number\">gestures</th><th data-sort=\"number\">nods</th>"
       "<th data-sort=\"number\">most gestures in 10 s</th><th data-sort=\"number\">pauses neutral</th>"
       "<th data-sort=\"number\">motion r vs actor</th><th data-sort=\"number\">best lag (s)</th>"
       "<th data-sort=\"number\">stillness render / actor</th><th data-sort=\"number\">lip sync vs actor (ms)</th>"
       "<th data-sort=\"number\">mouth r vs actor</th><th data-sort=\"number\">brow raises per 10 s render / actor</th></tr></thead>\n";
  for (size_t i : order) {
    const json& l = lines[i];
    const std::string id = str(l, "id");
    const std::string thumb = present(outDir / (id + ".thumb.png")) ? relativeUrl(id + ".thumb.png") : std::string();
    writeLineRow(h, l, thumb);
    writeLineDetail(h, l, thumb, outDir);
  }
  h << "</table>\n<script>" << kScript << "</script>\n</body>\n</html>\n";
  return h.str();
}

void writeReportPage(const std::filesystem::path& outDir, const json& report) {
  const std::string page = reportPageHtml(report, outDir);
  writeFileAtomically(outDir / "report.html", page.data(), page.size());
}

}  // namespace prosody::jobs
