// Starts a flight-software program against a reflective-memory block, as its own process or as a
// thread of the simulation (the embedded default), with no change to the program's code: a
// flight-software program is a C entry point `int NAME_main(int argc, char** argv)` (fsw/apps),
// compiled into an executable (whose main calls it) and into a library the simulator links. The
// program finds its block by the name it is given (--block NAME) either way.
//
// Thread mode runs the entry point on a std::thread; such a program must return rather than call
// exit() and keep no global state (the HAL keeps none). Process mode forks and execs the executable.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "fast/core/error.h"

namespace fast::rmem {

using FswMain = int (*)(int argc, char** argv);

enum class FswMode { kThread, kProcess };

struct FswLaunch {
  std::string name;  // for reports
  FswMode mode = FswMode::kThread;
  FswMain entry = nullptr;        // thread mode
  std::string program;            // process mode: path of the executable
  std::vector<std::string> args;  // argv[1..]
};

class FswInstance {
 public:
  // Process mode: fork, then in the child PR_SET_PDEATHSIG(SIGKILL) (checked against the parent's
  // pid, which may already have gone) and exec, so the process dies with the thread that started
  // it, even when that is killed by SIGKILL. Start it from a thread that lives as long as the run.
  static core::Result<std::unique_ptr<FswInstance>> Start(const FswLaunch& launch);
  // Waits for the program to end (stop the block first); a process still running after 2 s is
  // killed.
  ~FswInstance();
  FswInstance(const FswInstance&) = delete;
  FswInstance& operator=(const FswInstance&) = delete;

  const FswLaunch& launch() const { return launch_; }
  int pid() const { return pid_; }  // process mode; 0 for a thread
  // Non-blocking: has it ended? (reaps a process)
  bool Exited();
  // "" while running; else "exited with status N" or "killed by signal N".
  std::string Status();
  // Waits up to timeout_ns for the end; returns whether it ended.
  bool Wait(std::int64_t timeout_ns);
  // Sends a signal to the process (process mode).
  void Signal(int sig);
  int exit_code() const { return exit_code_; }

 private:
  explicit FswInstance(FswLaunch launch) : launch_(std::move(launch)) {}
  FswLaunch launch_;
  int pid_ = 0;
  std::thread thread_;
  std::atomic<bool> thread_done_{false};
  bool reaped_ = false;
  int wait_status_ = 0;
  int exit_code_ = -1;
  std::vector<std::string> argv_store_;
  std::vector<char*> argv_;
};

}  // namespace fast::rmem
