#include "view_command.h"

#include <fmt/format.h>
#include <pthread.h>
#include <signal.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>

#include "fast/telemetry/telemetry.h"
#include "fast/view/document.h"
#include "fast/view/report.h"
#include "fast/view/server.h"

namespace fast::apps {
namespace {

struct ViewArgs {
  std::string dir;
  int port = 0;
  std::string address = "127.0.0.1";
  std::string export_file;
};

int ViewMain(const ViewArgs& a) {
  const auto t0 = std::chrono::steady_clock::now();
  view::DocumentStats st;
  auto doc = view::BuildDocument(a.dir, &st);
  if (!doc.ok()) {
    std::fprintf(stderr, "fast view: %s\n", doc.error().message.c_str());
    return 1;
  }
  const double build_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!a.export_file.empty()) {
    auto w = telemetry::WriteFile(a.export_file, *doc);
    if (!w.ok()) {
      std::fprintf(stderr, "fast view: %s\n", w.message().c_str());
      return 1;
    }
    std::printf("wrote %s: %zu bytes, %zu frames, %zu series (built in %.3f s)\n", a.export_file.c_str(),
                st.bytes, st.frames, st.series, build_s);
    return 0;
  }
  if (!view::ViewerBuilt()) {
    std::fprintf(stderr, "fast view: %s; `fast view %s --export FILE.json` writes the run document\n",
                 view::kViewerNotBuilt, a.dir.c_str());
    return 1;
  }
  // SIGINT and SIGTERM are waited for here; the server's thread inherits the mask.
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  view::ServerOptions so;
  so.address = a.address;
  so.port = static_cast<std::uint16_t>(a.port);
  auto page = std::make_shared<const std::string>(view::ViewerHtml());
  auto document = std::make_shared<const std::string>(std::move(*doc));
  so.page = [page] { return page; };
  so.document = [document] { return document; };
  so.on_connect = [] { return std::string(R"({"type": "state", "run_state": "stopped", "t_s": 0})"); };
  auto server = view::Server::Start(std::move(so));
  if (!server.ok()) {
    std::fprintf(stderr, "fast view: %s\n", server.error().message.c_str());
    return 1;
  }
  std::printf("viewer: %s\n", (*server)->url().c_str());
  std::printf("run %s: %zu frames, %zu series, document %zu bytes (built in %.3f s); Ctrl-C stops\n",
              a.dir.c_str(), st.frames, st.series, st.bytes, build_s);
  std::fflush(stdout);
  int sig = 0;
  sigwait(&set, &sig);
  const auto c = (*server)->counters();
  std::fprintf(stderr,
               "fast view: stopped (%lld requests, %lld not found, %lld malformed; refused for their Host "
               "%lld, origin %lld, token %lld)\n",
               static_cast<long long>(c.requests), static_cast<long long>(c.not_found),
               static_cast<long long>(c.malformed), static_cast<long long>(c.bad_host),
               static_cast<long long>(c.forbidden), static_cast<long long>(c.unauthorized));
  return 0;
}

}  // namespace

void AddViewCommand(CLI::App& app) {
  auto a = std::make_shared<ViewArgs>();
  CLI::App* cmd = app.add_subcommand(
      "view", "Serve the viewer of a run directory (replay) on 127.0.0.1; prints the URL with its token");
  cmd->add_option("dir", a->dir, "Run directory written by fast run")
      ->required()
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--port", a->port, "TCP port (0: chosen)")
      ->check(CLI::Range(0, 65535))
      ->capture_default_str();
  cmd->add_option("--address", a->address, "Address to listen on (default loopback only)")
      ->capture_default_str();
  cmd->add_option("--export", a->export_file,
                  "Write the run document (fast-run-view/1 JSON) to this file and exit");
  cmd->callback([a] { std::exit(ViewMain(*a)); });
}

}  // namespace fast::apps
