#include "fast/view/report.h"

#include <fmt/format.h>

#include "fast/telemetry/telemetry.h"
#include "fast/view/document.h"

extern "C" const char fast_viewer_html_begin[];
extern "C" const char fast_viewer_html_end[];

namespace fast::view {

std::string_view ViewerHtml() {
  return {fast_viewer_html_begin, static_cast<std::size_t>(fast_viewer_html_end - fast_viewer_html_begin)};
}

bool ViewerBuilt() {
  return !ViewerHtml().empty();
}

std::string EscapeForScript(std::string_view json) {
  std::string out;
  out.reserve(json.size() + 64);
  for (std::size_t i = 0; i < json.size(); ++i) {
    const char c = json[i];
    if (c == '<' && i + 1 < json.size() && json[i + 1] == '/') {
      out += "<\\/";
      ++i;
    } else if (c == '<' && json.substr(i, 4) == "<!--") {
      out += "\\u003c";
    } else {
      out += c;
    }
  }
  return out;
}

std::string InlineDocument(std::string_view html, std::string_view document) {
  const std::string tag =
      "<script type=\"application/json\" id=\"fast-run\">" + EscapeForScript(document) + "</script>\n";
  std::size_t at = html.find("<script");
  if (at == std::string_view::npos) at = html.find("</body>");
  if (at == std::string_view::npos) at = html.size();
  std::string out;
  out.reserve(html.size() + tag.size());
  out.append(html.substr(0, at));
  out += tag;
  out.append(html.substr(at));
  return out;
}

std::string FallbackReportHtml(std::string_view summary_json) {
  std::string esc;
  for (char c : summary_json) {
    if (c == '<')
      esc += "&lt;";
    else if (c == '&')
      esc += "&amp;";
    else
      esc += c;
  }
  return fmt::format(
      "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>FAST run report</title></head>\n"
      "<body>\n<h1>FAST run report</h1>\n<p>The plots and the 3D view are missing: {}.</p>\n"
      "<h2>summary.json</h2>\n<pre>{}</pre>\n</body></html>\n",
      kViewerNotBuilt, esc);
}

core::Status WriteReport(const std::filesystem::path& run_dir, std::string_view html) {
  auto run = ReadRun(run_dir);
  if (!run.ok()) return run.error();
  auto doc = BuildDocument(*run);
  if (!doc.ok()) return doc.error();
  const std::string page =
      html.empty() ? InlineDocument(FallbackReportHtml(run->summary_json), *doc) : InlineDocument(html, *doc);
  return telemetry::WriteFile(run_dir / "report.html", page);
}

core::Status WriteReport(const std::filesystem::path& run_dir) {
  return WriteReport(run_dir, ViewerHtml());
}

}  // namespace fast::view
