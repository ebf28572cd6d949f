// Runs the numfrac executable (NUMFRAC_EXECUTABLE, set by tests/CMakeLists.txt) as a user would, for the tests of
// the command line: its exit status and what it printed.
#pragma once

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <string>

namespace numfrac::testing {

struct CommandResult {
  int status = -1;     // the exit status, or 128 + the signal that ended it
  std::string output;  // stdout and stderr together
};

// `numfrac ARGUMENTS` through the shell (arguments are shell words).
inline CommandResult run_numfrac(const std::string& arguments) {
  const std::string command = std::string(NUMFRAC_EXECUTABLE) + " " + arguments + " 2>&1";
  CommandResult r;
  FILE* pipe = popen(command.c_str(), "r");
  if (!pipe) return r;
  std::array<char, 4096> buffer;
  while (fgets(buffer.data(), buffer.size(), pipe)) r.output += buffer.data();
  const int raw = pclose(pipe);
  r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : 128 + WTERMSIG(raw);
  return r;
}

}  // namespace numfrac::testing
