#include "fast/rmem/fsw_host.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

extern char** environ;

namespace fast::rmem {
namespace {

std::int64_t NowNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

void SleepNs(std::int64_t ns) {
  timespec ts{static_cast<time_t>(ns / 1'000'000'000), static_cast<long>(ns % 1'000'000'000)};
  nanosleep(&ts, nullptr);
}

}  // namespace

core::Result<std::unique_ptr<FswInstance>> FswInstance::Start(const FswLaunch& launch) {
  std::unique_ptr<FswInstance> f(new FswInstance(launch));
  f->argv_store_.push_back(launch.mode == FswMode::kProcess ? launch.program : launch.name);
  for (const auto& a : launch.args) f->argv_store_.push_back(a);
  for (auto& a : f->argv_store_) f->argv_.push_back(a.data());
  f->argv_.push_back(nullptr);
  if (launch.mode == FswMode::kThread) {
    if (launch.entry == nullptr)
      return core::Error{fmt::format("flight software '{}': no entry point", launch.name)};
    FswInstance* self = f.get();
    f->thread_ = std::thread([self] {
      self->exit_code_ = self->launch_.entry(static_cast<int>(self->argv_.size() - 1), self->argv_.data());
      self->thread_done_.store(true, std::memory_order_release);
    });
    return f;
  }
  auto fail = [&](int e) {
    return core::Error{fmt::format("flight software '{}': cannot start {}: {}", launch.name, launch.program,
                                   std::strerror(e))};
  };
  // fork, not posix_spawn: the child must ask for SIGKILL at its parent's death before it execs
  // (PR_SET_PDEATHSIG survives execve of a binary that is not set-id), so a run killed by SIGKILL
  // takes its flight software with it: `fast fsw` and qemu-ppc alike (user-mode qemu runs the
  // PowerPC program in its own process). A pipe closed on exec carries an exec failure's errno.
  int err_pipe[2];
  if (pipe2(err_pipe, O_CLOEXEC) != 0) return fail(errno);
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid < 0) {
    const int e = errno;
    close(err_pipe[0]);
    close(err_pipe[1]);
    return fail(e);
  }
  if (pid == 0) {
    // Only async-signal-safe calls between fork and exec (the parent has threads).
    close(err_pipe[0]);
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    // The parent may have died before the prctl took effect: then nobody would kill us.
    if (getppid() != parent) _exit(127);
    execve(launch.program.c_str(), f->argv_.data(), environ);
    const int e = errno;
    (void)!write(err_pipe[1], &e, sizeof e);
    _exit(127);
  }
  close(err_pipe[1]);
  int child_errno = 0;
  ssize_t n;
  do {
    n = read(err_pipe[0], &child_errno, sizeof child_errno);
  } while (n < 0 && errno == EINTR);
  close(err_pipe[0]);
  if (n == static_cast<ssize_t>(sizeof child_errno)) {
    waitpid(pid, nullptr, 0);
    return fail(child_errno);
  }
  f->pid_ = pid;
  return f;
}

FswInstance::~FswInstance() {
  if (launch_.mode == FswMode::kThread) {
    if (thread_.joinable()) thread_.join();
    return;
  }
  if (!Wait(2'000'000'000)) {
    Signal(SIGKILL);
    Wait(5'000'000'000);
  }
}

bool FswInstance::Exited() {
  if (launch_.mode == FswMode::kThread) return thread_done_.load(std::memory_order_acquire);
  if (reaped_) return true;
  int st = 0;
  const pid_t r = waitpid(pid_, &st, WNOHANG);
  if (r == pid_) {
    reaped_ = true;
    wait_status_ = st;
    exit_code_ = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
    return true;
  }
  if (r < 0 && errno == ECHILD) {
    reaped_ = true;  // someone else reaped it
    return true;
  }
  return false;
}

std::string FswInstance::Status() {
  if (!Exited()) return "";
  if (launch_.mode == FswMode::kThread) return fmt::format("returned {}", exit_code_);
  if (WIFSIGNALED(wait_status_)) return fmt::format("killed by signal {}", WTERMSIG(wait_status_));
  return fmt::format("exited with status {}", exit_code_);
}

bool FswInstance::Wait(std::int64_t timeout_ns) {
  const std::int64_t deadline = NowNs() + timeout_ns;
  while (!Exited()) {
    if (NowNs() >= deadline) return false;
    SleepNs(1'000'000);
  }
  if (launch_.mode == FswMode::kThread && thread_.joinable()) thread_.join();
  return true;
}

void FswInstance::Signal(int sig) {
  if (launch_.mode == FswMode::kProcess && pid_ > 0 && !reaped_) kill(pid_, sig);
}

}  // namespace fast::rmem
