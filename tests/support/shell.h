#pragma once
// Runs a command line as a user would (stderr folded into stdout), for tests that drive the
// real binaries. A command that dies of a signal (a crash, an abort) fails the calling test
// whatever the test then checks of its status: `EXPECT_NE(status, 0)` must not pass on a
// segfault.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <string>

namespace pileflow::testing {

struct CommandResult {
  int status;       // exit status; 128 + signal number for a command killed by a signal
  std::string out;  // stdout and stderr together
  int signal = 0;   // the signal that ended the command, 0 if it exited
};

// Decodes a wait status from pclose/waitpid for `sh -c command`. The shell either dies of the
// child's signal itself (it exec'ed the command) or exits with 128 + the signal number (the
// POSIX shell's report of a child killed by a signal); both count as killed by that signal.
inline CommandResult decode_wait_status(int status, std::string out) {
  if (WIFSIGNALED(status)) return {128 + WTERMSIG(status), std::move(out), WTERMSIG(status)};
  if (!WIFEXITED(status)) return {127, std::move(out) + "\n(child neither exited nor was signalled)", 0};
  const int code = WEXITSTATUS(status);
  if (code > 128 && code < 128 + NSIG) return {code, std::move(out), code - 128};
  return {code, std::move(out), 0};
}

inline CommandResult shell(const std::string& command) {
  std::string out;
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  if (pipe == nullptr) return {127, "popen failed"};
  std::array<char, 4096> buf{};
  while (std::fgets(buf.data(), buf.size(), pipe) != nullptr) out += buf.data();
  CommandResult result = decode_wait_status(pclose(pipe), std::move(out));
  if (result.signal != 0) {
    ADD_FAILURE() << "command killed by signal " << result.signal << " (" << strsignal(result.signal)
                  << "): " << command << "\n" << result.out;
  }
  return result;
}

}  // namespace pileflow::testing
