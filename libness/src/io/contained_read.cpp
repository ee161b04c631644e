// SPDX-License-Identifier: MIT
// CheckReadInChild: fork, run the read in the child, classify how the child ended.
#include "libness/src/io/contained_read.hpp"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <thread>

#include "ness/error.hpp"

namespace ness::io {

void CheckReadInChild(const std::string& path,
                      const std::string& what,
                      const std::function<void()>& read,
                      double timeout_seconds) {
#ifdef FUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION
  // Under a fuzzer (fuzz/, docs/reliability.md section Fuzzing) a crash must reach the fuzzer,
  // and a child's coverage would not: the caller's in-process read runs unguarded.
  (void)path, (void)what, (void)read, (void)timeout_seconds;
  return;
#endif
  const pid_t child = fork();
  if (child < 0) return;  // no process to spare: the in-process read runs unguarded
  if (child == 0) {
    // The default actions: a crash ends the child by its signal (a sanitizer's handler would
    // turn it into an exit status instead).
    for (int sig : {SIGSEGV, SIGBUS, SIGABRT, SIGFPE, SIGILL}) signal(sig, SIG_DFL);
    int code = 0;
    try {
      read();
    } catch (...) {
      code = 1;
    }
    _exit(code);  // no atexit handlers, no destructors of the parent's objects
  }
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_seconds);
  int status = 0;
  auto wait_delay = std::chrono::microseconds(200);
  for (;;) {
    const pid_t done = waitpid(child, &status, WNOHANG);
    if (done == child) break;
    if (done < 0) return;  // reaped elsewhere (a SIGCHLD handler): nothing to classify
    if (std::chrono::steady_clock::now() > deadline) {
      kill(child, SIGKILL);
      waitpid(child, &status, 0);
      throw IoError(path + ": " + what + ": reading it took longer than " +
                    std::to_string(static_cast<int>(timeout_seconds)) +
                    " s (a damaged file?); the reader was stopped");
    }
    std::this_thread::sleep_for(wait_delay);
    if (wait_delay < std::chrono::milliseconds(20)) wait_delay *= 2;
  }
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    throw IoError(path + ": " + what + ": damaged file: the reader crashed on it (signal " +
                  std::to_string(sig) + ", " + strsignal(sig) + ")");
  }
}

}  // namespace ness::io
