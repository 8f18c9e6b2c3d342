// report.html: the document inlined into the page, "</" escaped so the JSON cannot close its script.
#include "fast/view/report.h"

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "fast/view/document.h"
#include "test_run.h"

namespace fast::view {
namespace {

namespace fs = std::filesystem;

std::size_t Count(const std::string& s, const std::string& what) {
  std::size_t n = 0;
  for (auto at = s.find(what); at != std::string::npos; at = s.find(what, at + 1)) ++n;
  return n;
}

TEST(EscapeForScript, ClosingTagsAndCommentOpenersCannotAppear) {
  EXPECT_EQ(EscapeForScript(R"({"a": "x</script><b>", "c": "<!--"})"),
            R"({"a": "x<\/script><b>", "c": "\u003c!--"})");
  EXPECT_EQ(EscapeForScript("</</"), "<\\/<\\/");
  EXPECT_EQ(EscapeForScript("a < b"), "a < b");
  // Still the same JSON.
  const YAML::Node n = YAML::Load(EscapeForScript(R"({"a": "x</script>", "c": "<!--"})"));
  EXPECT_EQ(n["a"].as<std::string>(), "x</script>");
  EXPECT_EQ(n["c"].as<std::string>(), "<!--");
}

TEST(InlineDocument, BeforeThePagesOwnScript) {
  const std::string page =
      "<html><head><style>p{}</style></head><body><div id=v></div>\n"
      "<script>main()</script></body></html>";
  EXPECT_EQ(InlineDocument(page, R"({"s": "</script>"})"),
            "<html><head><style>p{}</style></head><body><div id=v></div>\n"
            "<script type=\"application/json\" id=\"fast-run\">{\"s\": \"<\\/script>\"}</script>\n"
            "<script>main()</script></body></html>");
  // No script: before </body>; no body either: at the end.
  EXPECT_EQ(InlineDocument("<body>x</body>", "{}"),
            "<body>x<script type=\"application/json\" id=\"fast-run\">{}</script>\n</body>");
  EXPECT_EQ(InlineDocument("x", "{}"), "x<script type=\"application/json\" id=\"fast-run\">{}</script>\n");
}

TEST(WriteReport, TheRunsDocumentInlinedInThePage) {
  const fs::path dir = TestRunDir("report");
  auto r = MakeTestRun(dir);
  ASSERT_TRUE(r.ok()) << r.message();
  const std::string page =
      "<!DOCTYPE html><html><body><canvas></canvas><script>/*viewer*/</script></body></html>";
  auto w = WriteReport(dir, page);
  ASSERT_TRUE(w.ok()) << w.message();
  std::ifstream in(dir / "report.html");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string html = ss.str();
  const std::string open = "<script type=\"application/json\" id=\"fast-run\">";
  const auto at = html.find(open);
  ASSERT_NE(at, std::string::npos);
  EXPECT_EQ(html.substr(0, at), "<!DOCTYPE html><html><body><canvas></canvas>");
  // Exactly two script closings: the document's and the page's.
  EXPECT_EQ(Count(html, "</script>"), 2u);
  const auto end = html.find("</script>", at);
  const std::string json = html.substr(at + open.size(), end - at - open.size());
  auto doc = BuildDocument(dir);
  ASSERT_TRUE(doc.ok());
  EXPECT_EQ(json, EscapeForScript(*doc));
  EXPECT_EQ(html.substr(end), "</script>\n<script>/*viewer*/</script></body></html>");
  const YAML::Node n = YAML::Load(json);
  EXPECT_EQ(n["format"].as<std::string>(), "fast-run-view/1");
  // Without a viewer page: the fallback says why, and still carries the summary and the document.
  ASSERT_TRUE(WriteReport(dir, "").ok());
  std::ifstream in2(dir / "report.html");
  std::stringstream s2;
  s2 << in2.rdbuf();
  EXPECT_NE(s2.str().find(kViewerNotBuilt), std::string::npos);
  EXPECT_NE(s2.str().find(open), std::string::npos);
  EXPECT_NE(s2.str().find("telemetry_sha256"), std::string::npos);
  std::error_code ec;
  fs::remove_all(dir, ec);
}

TEST(ViewerHtml, EmbeddedPageOrNothing) {
  const std::string_view v = ViewerHtml();
  if (!ViewerBuilt()) {
    EXPECT_TRUE(v.empty());
    GTEST_SKIP() << "the web bundle was not built";
  }
  EXPECT_NE(v.find("<html"), std::string_view::npos);
  // A page that fetches its document needs no document of its own.
  EXPECT_EQ(v.find("id=\"fast-run\">{"), std::string_view::npos);
}

}  // namespace
}  // namespace fast::view
