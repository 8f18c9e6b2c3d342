// The report (RUN_DIR/report.html, web/PROTOCOL.md section 1): the bundled viewer page with the run
// document inlined, readable from a file with no server. The page (web/, bundled at build time into
// viewer.html) is embedded in the binary; without Node.js at build time it is absent, and a report
// is then a plain page with the summary and a note saying so.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

#include "fast/core/error.h"

namespace fast::view {

// The embedded viewer.html (empty when the web bundle was not built).
std::string_view ViewerHtml();
bool ViewerBuilt();
// What to tell a user when it was not built.
inline constexpr const char* kViewerNotBuilt =
    "the viewer page was not built (web/ is bundled at build time with Node.js and npm; install them "
    "(scripts/setup) and rebuild)";

// The document made safe inside a <script> element: "</" becomes "<\/" and "<!--" becomes
// "\u003c!--" ('<' only occurs inside JSON strings, where both are the same characters).
std::string EscapeForScript(std::string_view json);
// `html` with <script type="application/json" id="fast-run">DOCUMENT</script> placed before its
// first <script (else before </body>, else at the end).
std::string InlineDocument(std::string_view html, std::string_view document);
// The page a report falls back on when the viewer was not built: the summary and the document.
std::string FallbackReportHtml(std::string_view summary_json);

// Builds the document of the run directory and writes RUN_DIR/report.html from `html` (default: the
// embedded viewer, or the fallback page when it was not built).
core::Status WriteReport(const std::filesystem::path& run_dir);
core::Status WriteReport(const std::filesystem::path& run_dir, std::string_view html);

}  // namespace fast::view
