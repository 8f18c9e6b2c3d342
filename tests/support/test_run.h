// Test support (tests/support, never installed) for the view tests' run directories: a short real
// FCT run (scenarios/fct.yaml, 20 s, the formation sampled every 0.5 s, statistics from 5 s), run
// once per test binary.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <string>

#include "fast/run/run.h"
#include "fast/scenario/scenario.h"

namespace fast::view {

inline constexpr double kTestSettlingS = 5;

inline std::filesystem::path TestRunDir(const std::string& name) {
  return std::filesystem::temp_directory_path() /
         ("fast-view-test-" + std::to_string(::getpid()) + "-" + name);
}

inline scenario::FormationSpec TestScenario() {
  auto spec = scenario::LoadScenario(FAST_SOURCE_DIR "/scenarios/fct.yaml");
  if (!spec.ok()) return {};
  spec->telemetry.formation_rate_divider = 500;
  spec->formation.settling_s = kTestSettlingS;
  spec->duration_s = 20;
  return *spec;
}

inline core::Status MakeTestRun(const std::filesystem::path& dir) {
  const scenario::FormationSpec spec = TestScenario();
  if (spec.spacecraft.empty()) return core::Error{"scenarios/fct.yaml did not load"};
  run::RunOptions o;
  o.out_dir = dir;
  auto r = run::Run(spec, o);
  if (!r.ok()) return r.error();
  return {};
}

}  // namespace fast::view
