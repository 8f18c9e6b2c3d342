#include "server_command.h"

#include <unistd.h>

#include <csignal>
#include <iostream>
#include <memory>
#include <thread>

#include "fast/hydra/client.h"
#include "fast/hydra/demo.h"
#include "fast/hydra/net.h"
#include "fast/hydra/pps.h"
#include "fast/hydra/server.h"

namespace fast::apps {
namespace {

std::atomic<bool> g_stop{false};

// The first SIGINT/SIGTERM asks for a clean stop; a second one ends the process at once, whatever
// it is doing (only async-signal-safe calls here).
extern "C" void OnStopSignal(int sig) {
  if (g_stop.exchange(true)) {
    _exit(128 + sig);
  }
}

void InstallStopHandler() {
  struct sigaction sa {};
  sa.sa_handler = OnStopSignal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

void Check(int code) {
  if (code != 0) {
    throw CLI::RuntimeError(code);
  }
}

struct DemoArgs {
  std::string mode;
  std::string transport = "auto";
  int lease_ms = 200;
  bool quiet = false;
  hydra::DemoOptions options;
};

struct CtlArgs {
  std::string command;
  std::string server = "127.0.0.1:7400";
  std::string token_file;
};

}  // namespace

void AddServerCommands(CLI::App& app) {
  {
    auto opts = std::make_shared<hydra::ServerOptions>();
    auto pps_ms = std::make_shared<int>(1000);
    struct HeadPps {
      std::string run;
      std::size_t consumers = 0;
      int period_ms = 1000;
    };
    auto head = std::make_shared<HeadPps>();
    CLI::App* sub = app.add_subcommand("server",
                                       "Run the HYDRA server: matches Services, watches liveliness, "
                                       "broadcasts PPS and run control");
    sub->add_option("--listen", opts->listen, "address:port to listen on (loopback unless told)")
        ->capture_default_str();
    sub->add_option("--pps-period-ms", *pps_ms, "PPS broadcast period in ms (0: off)")->capture_default_str();
    sub->add_option("--dds-domain", opts->dds_domain, "DDS domain for dds links")->capture_default_str();
    sub->add_option("--token-file", opts->token_file,
                    "Write the run token (which clients need to declare Services and control the run) "
                    "to this file, mode 0600; give it to clients on other hosts as FAST_HYDRA_TOKEN_FILE "
                    "or its content as FAST_HYDRA_TOKEN");
    sub->add_option("--max-clients", opts->max_clients, "Connections the server accepts at once")
        ->capture_default_str()
        ->check(CLI::PositiveNumber);
    sub->add_option("--max-services-per-client", opts->max_services_per_client,
                    "Services one client may declare")
        ->capture_default_str()
        ->check(CLI::PositiveNumber);
    sub->add_option("--pps-run", head->run,
                    "Be the head node of this real-time run: send its spacecraft processes the PPS "
                    "(Service RUN.pps; fast spacecraft --mode realtime --run RUN)");
    sub->add_option("--pps-consumers", head->consumers,
                    "With --pps-run: start the pulses (pulse 0 is true time 0) once this many spacecraft "
                    "processes listen")
        ->capture_default_str();
    sub->add_option("--pps-run-period-ms", head->period_ms,
                    "With --pps-run: the pulse period (the scenario's)")
        ->capture_default_str();
    sub->callback([opts, pps_ms, head] {
      InstallStopHandler();
      hydra::ServerOptions o = *opts;
      o.pps_period_ns = std::int64_t{*pps_ms} * 1'000'000;
      // The head node's PPS: a client of this server, in this process, once the server listens.
      std::thread pps;
      if (!head->run.empty()) {
        std::string address = o.listen;
        if (address.rfind("0.0.0.0:", 0) == 0) address = "127.0.0.1:" + address.substr(8);
        pps = std::thread([head, address] {
          std::unique_ptr<hydra::Client> client;
          for (int attempt = 0; attempt < 200 && !g_stop.load() && !client; ++attempt) {
            hydra::ClientOptions co;
            co.name = head->run + ".head";
            co.server = address;
            co.lease_ns = 2'000'000'000;
            co.connect_timeout_ns = 1'000'000'000;
            auto c = hydra::Client::Connect(co);
            if (c.ok()) {
              client = std::move(*c);
            } else {
              std::this_thread::sleep_for(std::chrono::milliseconds(50));
            }
          }
          if (!client) {
            std::cerr << "fast server: the head node's PPS could not join the server at " << address << '\n';
            return;
          }
          hydra::PpsSourceOptions po;
          po.service = head->run + ".pps";
          po.period_ns = std::int64_t{head->period_ms} * 1'000'000;
          po.consumers = head->consumers;
          po.consumers_timeout_ns = 600'000'000'000;
          auto src = hydra::PpsSource::Start(*client, po);
          if (!src.ok()) {
            std::cerr << "fast server: PPS source: " << src.error().message << '\n';
            return;
          }
          const std::int64_t epoch = (*src)->WaitEpoch(600'000'000'000);
          if (epoch != 0)
            std::cout << "head node: PPS of run '" << head->run << "' from epoch " << epoch
                      << " ns (CLOCK_REALTIME)\n"
                      << std::flush;
          if (const std::string why = (*src)->setup_message(); !why.empty()) std::cerr << why << '\n';
          while (!g_stop.load()) std::this_thread::sleep_for(std::chrono::milliseconds(20));
          (*src)->Stop();
        });
      }
      const int code = hydra::RunServer(o, g_stop, std::cout);
      g_stop.store(true);
      if (pps.joinable()) pps.join();
      Check(code);
    });
  }
  {
    auto args = std::make_shared<DemoArgs>();
    CLI::App* sub =
        app.add_subcommand("hydra-demo", "Provide or consume a demo Service through the HYDRA server");
    sub->add_option("mode", args->mode, "provide or consume")
        ->required()
        ->check(CLI::IsMember({"provide", "consume"}));
    sub->add_option("--server", args->options.server, "server address:port")->capture_default_str();
    sub->add_option("--name", args->options.name, "client name (unique)")->required();
    sub->add_option("--service", args->options.service, "Service name")->capture_default_str();
    sub->add_option("--spacecraft", args->options.spacecraft, "spacecraft id of the Service")
        ->capture_default_str();
    sub->add_option("--rate-hz", args->options.rate_hz, "publication rate")->capture_default_str();
    sub->add_option("--count", args->options.count, "stop after this many samples (0: run until stopped)")
        ->capture_default_str();
    sub->add_option("--transport", args->transport, "auto, inproc, shm or dds")->capture_default_str();
    sub->add_option("--type-version", args->options.type_version, "data type version")->capture_default_str();
    sub->add_option("--lease-ms", args->lease_ms, "liveliness lease")->capture_default_str();
    sub->add_flag("--quiet", args->quiet, "do not print data lines");
    sub->callback([args] {
      InstallStopHandler();
      hydra::DemoOptions o = args->options;
      auto t = hydra::ParseTransport(args->transport);
      if (!t.ok()) {
        std::cerr << t.error().message << '\n';
        throw CLI::RuntimeError(2);
      }
      o.transport = t.value();
      o.lease_ns = std::int64_t{args->lease_ms} * 1'000'000;
      o.print_data = !args->quiet;
      Check(args->mode == "provide" ? hydra::RunDemoProvider(o, g_stop, std::cout)
                                    : hydra::RunDemoConsumer(o, g_stop, std::cout));
    });
  }
  {
    auto args = std::make_shared<CtlArgs>();
    CLI::App* sub =
        app.add_subcommand("hydra-ctl", "Send run control (start, pause, stop) to every HYDRA client");
    sub->add_option("command", args->command, "start, pause or stop")
        ->required()
        ->check(CLI::IsMember({"start", "pause", "stop"}));
    sub->add_option("--server", args->server, "server address:port")->capture_default_str();
    sub->add_option("--token-file", args->token_file,
                    "File holding the run token (fast server --token-file); default $FAST_HYDRA_TOKEN, "
                    "$FAST_HYDRA_TOKEN_FILE or the server's file for this user on this host");
    sub->callback([args] {
      auto state = hydra::ParseRunCommand(args->command);
      hydra::ClientOptions co;
      co.name = "hydra-ctl-" + std::to_string(getpid());
      co.server = args->server;
      if (!args->token_file.empty()) {
        auto t = hydra::ReadTokenFile(args->token_file);
        if (!t.ok()) {
          std::cerr << t.error().message << '\n';
          throw CLI::RuntimeError(1);
        }
        co.token = *t;
      }
      auto c = hydra::Client::Connect(co);
      if (!c.ok()) {
        std::cerr << c.error().message << '\n';
        throw CLI::RuntimeError(1);
      }
      if (auto st = c.value()->RequestRunControl(state.value()); !st.ok()) {
        std::cerr << st.message() << '\n';
        throw CLI::RuntimeError(1);
      }
      // Wait for the broadcast to come back (then every connected client has been sent it) or a
      // refusal (no run token).
      auto refusal = [&]() -> std::string {
        for (const auto& e : c.value()->Events()) {
          if (e.kind == hydra::PeerEvent::Kind::kRefused && e.service.empty()) return e.message;
        }
        return "";
      };
      for (int i = 0; i < 500 && c.value()->run_state() != state.value() && refusal().empty(); ++i) {
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
      }
      if (const std::string why = refusal(); !why.empty()) {
        std::cerr << "the server refused: " << why << '\n';
        throw CLI::RuntimeError(1);
      }
      if (c.value()->run_state() != state.value()) {
        std::cerr << "no run-control broadcast came back from the server\n";
        throw CLI::RuntimeError(1);
      }
      std::cout << "run state " << hydra::ToString(state.value()) << '\n';
    });
  }
}

}  // namespace fast::apps
