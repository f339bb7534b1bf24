// A bake's review page: report.html beside report.json, one static file a director opens in a
// browser from the output folder (file://, no server, no network). A summary, then a table of every
// line (thumbnail, status, duration, device, event counts and the review numbers; sortable by any
// column, filterable by status and text), lines outside the method's targets flagged and failures
// first, and per line its video, review sheet, warnings or error. Every asset is referenced
// relatively, so the folder can be zipped or copied to a share as it is.
#pragma once

#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

namespace prosody::jobs {

// The page for a report (report.json's document, with "state": "running", "finished" or
// "interrupted"), reading each line's event log, sheet, video and thumbnail from `outDir`.
std::string reportPageHtml(const nlohmann::json& report, const std::filesystem::path& outDir);

// Writes outDir/report.html atomically.
void writeReportPage(const std::filesystem::path& outDir, const nlohmann::json& report);

// Text as HTML: & < > " ' escaped, so a transcript or an error message shows as written.
std::string htmlEscape(const std::string& text);

}  // namespace prosody::jobs
