#pragma once
// Runs `surfwrap ARGS...` in-process for the CLI tests: exit code, stdout and stderr.
#include <sstream>
#include <string>
#include <vector>

#include "commands.h"

namespace surfwrap::testing {

struct CliRun {
  int code;
  std::string out, err;
};

inline CliRun runSurfwrap(const std::vector<std::string>& args) {
  std::ostringstream out, err;
  const int code = cli::runCli(args, out, err);
  return {code, out.str(), err.str()};
}

}  // namespace surfwrap::testing
