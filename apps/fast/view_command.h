// `fast view RUN_DIR [--port N] [--address A] [--export FILE.json]`: serves the viewer of a finished
// run (web/PROTOCOL.md: GET / the page, GET /api/run the run document) on 127.0.0.1 unless given an
// address, prints "viewer: http://ADDRESS:PORT/?token=TOKEN" (the page and document need the token:
// src/fast/view/server.h) and serves until Ctrl-C. --export writes the run
// document to FILE.json and exits (no server, no viewer page needed).
#pragma once

#include <CLI/CLI.hpp>

namespace fast::apps {

void AddViewCommand(CLI::App& app);

}  // namespace fast::apps
