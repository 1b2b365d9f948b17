#pragma once
// Runs a command line as a user would (stderr folded into stdout), for tests that drive the
// real binaries.
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <string>

namespace pileflow::testing {

struct CommandResult {
  int status;       // exit status
  std::string out;  // stdout and stderr together
};

inline CommandResult shell(const std::string& command) {
  std::string out;
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  if (pipe == nullptr) return {127, "popen failed"};
  std::array<char, 4096> buf{};
  while (std::fgets(buf.data(), buf.size(), pipe) != nullptr) out += buf.data();
  const int status = pclose(pipe);
  return {WEXITSTATUS(status), out};
}

}  // namespace pileflow::testing
