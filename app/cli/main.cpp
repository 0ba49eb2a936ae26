#include <iostream>

#include "commands.h"

int main(int argc, char** argv) {
  std::ios::sync_with_stdio(false);
  return surfwrap::cli::runCli(surfwrap::cli::Argv(argv + 1, argv + argc), std::cout, std::cerr);
}
